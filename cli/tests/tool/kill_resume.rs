//! A sweep killed (SIGKILL) at many moments and resumed each time, once by two resumes at
//! once, ends with exactly the samples of one uninterrupted run, and no temporary file.

use crate::common;

use common::{command_in, samples_without_wall_time, scratch, temporaries};
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::Duration;

const SWEEP: [&str; 8] = [
    "sweep",
    "payload",
    "--samples",
    "1200",
    "--duration",
    "0.3",
    "--threads",
    "2",
];

fn start(out: &Path) -> Child {
    command_in(None)
        .args(SWEEP)
        .args(["--resume", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Moments from a fixed linear congruential sequence: spread over the run, the same on
/// every machine.
fn moments(n: usize) -> Vec<Duration> {
    let mut x: u64 = 12345;
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            Duration::from_millis(20 + (x >> 33) % 400)
        })
        .collect()
}

#[test]
fn a_sweep_killed_and_resumed_at_many_moments_equals_one_uninterrupted_run() {
    let dir = scratch("kill_resume", "many");
    let clean = dir.join("clean");
    let done = command_in(None)
        .args(SWEEP)
        .arg("--out")
        .arg(&clean)
        .output()
        .unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let out = dir.join("killed");
    for (i, at) in moments(10).into_iter().enumerate() {
        let mut children = vec![start(&out)];
        if i == 4 {
            children.push(start(&out));
        }
        std::thread::sleep(at);
        for mut c in children {
            let _ = c.kill();
            let o = c.wait_with_output().unwrap();
            // Killed, finished, or refused because the other holds the directory.
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(
                o.status.code().is_none()
                    || o.status.success()
                    || err.contains("is in use by another sweep"),
                "{err}"
            );
        }
    }
    let last = start(&out).wait_with_output().unwrap();
    assert!(
        last.status.success(),
        "{}",
        String::from_utf8_lossy(&last.stderr)
    );
    assert_eq!(
        samples_without_wall_time(&out),
        samples_without_wall_time(&clean)
    );
    assert!(!out.join("samples.partial.csv").exists());
    assert_eq!(temporaries(&out), Vec::<String>::new());
}
