//! `parallel-npd`: run, compare and check scenes, sweeps and the task suite.

fn main() {
    parallel_npd_cli::main()
}
