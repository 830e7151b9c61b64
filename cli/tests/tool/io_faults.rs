//! I/O faults end a command when they happen, with the path and the operating system's error:
//! a full disk (a small tmpfs, where the machine lets the tests mount one) under a CSV, a
//! recording and a sweep; a sweep's directory removed while it runs, each on a point and a
//! platform scene or sweep. What was written stays whole, and no temporary file is left.

use crate::common;

use common::{command_in, complete_rows, scratch, temporaries, wait_for};
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// A 256 KiB tmpfs, unmounted when dropped; None (with a note) where mounting is not allowed.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(name: &str) -> Option<Self> {
        let dir = scratch("io_faults", name);
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
            .arg(&dir)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("note: cannot mount a tmpfs here; the full-disk case is not run");
            return None;
        }
        Some(Self(dir))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

fn timed(args: &[&str], path: &Path) -> (Output, Duration) {
    let start = Instant::now();
    let out = command_in(None).args(args).arg(path).output().unwrap();
    (out, start.elapsed())
}

fn no_temporaries(dir: &Path) {
    let mut left = temporaries(dir);
    left.extend(
        std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.starts_with(".parallel_npd_probe")),
    );
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_full_disk_stops_a_run_when_it_happens_with_the_path_and_the_reason() {
    let Some(disk) = SmallDisk::mount("full") else {
        return;
    };
    // 600 s of simulation: about 20 s of work; the disk fills in well under a second.
    for scene in ["tuned", "four_rrr"] {
        fill_the_disk_with_a_run(&disk, scene);
    }
    for sweep in ["payload", "platform_four_rrr"] {
        fill_the_disk_with_a_sweep(&disk, sweep);
    }
}

fn fill_the_disk_with_a_run(disk: &SmallDisk, scene: &str) {
    let run = ["run", scene, "--no-outputs", "--duration", "600"];
    for (flag, file) in [("--csv", "run.csv"), ("--rrd", "run.rrd")] {
        let path = disk.0.join(file);
        let mut args = run.to_vec();
        args.push(flag);
        let (out, took) = timed(&args, &path);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{scene} {flag}: {err}");
        assert!(
            err.contains(&disk.0.display().to_string()) && err.contains("No space left"),
            "{scene} {flag}: {err}"
        );
        assert_eq!(err.matches("No space left").count(), 1, "said twice: {err}");
        assert!(
            took < Duration::from_secs(10),
            "{flag}: stopped after {took:?}"
        );
        if flag == "--csv" {
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(complete_rows(&text) > 100);
        }
        no_temporaries(&disk.0);
        std::fs::remove_file(&path).unwrap();
    }
}

fn fill_the_disk_with_a_sweep(disk: &SmallDisk, name: &str) {
    let out_dir = disk.0.join(format!("sweep_{name}"));
    let sweep = [
        "sweep",
        name,
        "--samples",
        "3000",
        "--duration",
        "0.05",
        "--out",
    ];
    let (out, _) = timed(&sweep, &out_dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("samples.partial.csv") && err.contains("No space left"),
        "{err}"
    );
    let partial = std::fs::read_to_string(out_dir.join("samples.partial.csv")).unwrap();
    assert!(
        partial.ends_with('\n'),
        "the partial file ends inside a row"
    );
    no_temporaries(&out_dir);
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn a_sweep_whose_directory_is_removed_stops_at_once_naming_it() {
    for name in ["payload", "platform_four_rrr"] {
        a_vanished_directory_stops_the_sweep(name);
    }
}

fn a_vanished_directory_stops_the_sweep(name: &str) {
    let dir = scratch("io_faults", &format!("vanish_{name}"));
    let out = dir.join("out");
    let mut child = command_in(None)
        .args(["sweep", name, "--samples", "60000", "--duration", "0.05"])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&out.join("samples.partial.csv"));
    std::thread::sleep(Duration::from_millis(200));
    std::fs::remove_dir_all(&out).unwrap();
    let removed = Instant::now();
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("samples.partial.csv") && err.contains("it is gone"),
        "{err}"
    );
    // 60,000 samples take about 17 s on two cores: it stopped when it found the file gone.
    assert!(
        removed.elapsed() < Duration::from_secs(4),
        "{:?}",
        removed.elapsed()
    );
}
