//! Helpers for the tests that run the `parallel-npd` binary: a command, a
//! scratch directory, and a signal sent to a running child.

// Each test binary uses a part of these helpers.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Child, Command};

/// The binary, run from `dir` (the repository root when `None`).
pub fn command_in(dir: Option<&std::path::Path>) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_parallel-npd"));
    match dir {
        Some(d) => c.current_dir(d),
        None => c.current_dir(repo()),
    };
    c
}

/// The repository root (the workspace, where `scenes/` and `sweeps/` are).
pub fn repo() -> PathBuf {
    let cli = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    cli.parent().map_or(cli.clone(), PathBuf::from)
}

/// An empty scratch directory `parallel_npd_{prefix}_{pid}_{name}` in the system's temp dir.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "parallel_npd_{prefix}_{}_{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Sends `signal` (`TERM`, `INT`, ...) to `child`.
pub fn send_signal(child: &Child, signal: &str) {
    let kill = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status();
    assert!(kill.unwrap().success(), "kill -{signal} failed");
}
