//! The `parallel-npd` tool, run as a user runs it: its subcommands, exit codes and messages,
//! what it writes and keeps when it is stopped or killed, on point and platform scenes. One test
//! binary (the tool and the library linked once); one module per subject.

mod common;

mod behaves;
mod calibrate;
mod cli;
mod custom_law;
mod dynamics;
mod flag_fuzz;
mod integrity;
mod interrupt;
mod io_faults;
mod kill_resume;
mod kinds;
mod refusals;
mod suite;
mod sweep;
