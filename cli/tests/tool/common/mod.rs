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

/// Runs the tool in `dir`: (exit code, stdout, stderr).
pub fn tool(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let out = command_in(Some(dir)).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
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

/// `samples.csv` of `dir` without its `wall_s` column (the only one that differs between runs).
pub fn samples_without_wall_time(dir: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let wall = header.iter().position(|c| *c == "wall_s").unwrap();
    std::iter::once(header.join(","))
        .chain(lines.map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(wall);
            cells.join(",")
        }))
        .collect()
}

/// Every line of `text` after the header has the header's cells, each a number or empty.
pub fn complete_rows(text: &str) -> usize {
    let mut lines = text.lines();
    let width = lines.next().map_or(0, |h| h.split(',').count());
    assert!(width > 10, "no header in {text:?}");
    let mut n = 0;
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), width, "a cut row: {line:?}");
        for c in &cells[1..] {
            assert!(
                c.is_empty() || c.parse::<f64>().is_ok(),
                "a cut number: {c:?} in {line:?}"
            );
        }
        n += 1;
    }
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "the file ends inside a row"
    );
    n
}

/// [`complete_rows`] of a file a SIGKILL may have cut: the kernel ends a write of a killed
/// process at a page boundary, so the last line may be cut there (readers drop it); every line
/// before it is whole.
pub fn complete_rows_before_a_cut(text: &str) -> usize {
    let whole = match text.rfind('\n') {
        Some(end) => &text[..=end],
        None => "",
    };
    if whole.is_empty() {
        0
    } else {
        complete_rows(whole)
    }
}

/// The temporary files (`*.tmp`) in `dir`: none may stay after a command ends.
pub fn temporaries(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| n.ends_with(".tmp"))
                .collect()
        })
        .unwrap_or_default()
}

/// Waits (at most 20 s) until `path` exists: a command started in the background got that far.
pub fn wait_for(path: &std::path::Path) {
    let start = std::time::Instant::now();
    while !path.exists() && start.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The scene file at `file` (relative to the repository) with its `[outputs]` (its last
/// section, or none) set to `outputs`.
pub fn with_outputs(file: &str, outputs: &str) -> String {
    let text = std::fs::read_to_string(repo().join(file)).unwrap();
    let start = text.find("[outputs]").unwrap_or(text.len());
    format!("{}[outputs]\n{outputs}\n", &text[..start])
}
