//! Killed at any moment, a run's CSV holds only complete rows; two runs writing one CSV: the
//! second is refused; a sweep's directory is locked, its rows checked against its fingerprint
//! and its plan, a resume of another sweep's directory refused; numbers are finite and outputs
//! bounded and kept inside. Every check on a point and a platform scene or sweep alike.

use crate::common;

use common::{command_in, scratch};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// A shipped scene of each kind.
const SCENES: [&str; 2] = ["tuned", "four_rrr"];
/// A shipped sweep of each kind, with a law of its own.
const SWEEPS: [(&str, &str); 2] = [
    ("payload", "pd_exact_gravity"),
    ("platform_four_rrr", "neural_pd"),
];

#[test]
fn sigkill_at_any_moment_leaves_only_complete_rows() {
    for scene in SCENES {
        sigkill_leaves_complete_rows(scene);
    }
}

fn sigkill_leaves_complete_rows(scene: &str) {
    let dir = scratch("integrity", &format!("kill_{scene}"));
    let mut rows_seen = 0;
    // Kill after different times: before the first write, during, and late.
    for (k, wait_ms) in [150u64, 500, 900, 1600].iter().enumerate() {
        let csv = dir.join(format!("run{k}.csv"));
        let mut child = command_in(None)
            .args([
                "run",
                scene,
                "--model",
                "engine",
                "--duration",
                "300",
                "--no-outputs",
            ])
            .args(["--record-every", "1", "--csv"])
            .arg(&csv)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(*wait_ms) {
            std::thread::sleep(Duration::from_millis(10));
        }
        common::send_signal(&child, "KILL");
        let _ = child.wait();
        let text = std::fs::read_to_string(&csv).unwrap_or_default();
        if !text.is_empty() {
            rows_seen += common::complete_rows_before_a_cut(&text);
        }
    }
    assert!(
        rows_seen > 100,
        "{scene}: the runs wrote {rows_seen} rows before they were killed"
    );
}

#[test]
fn a_second_run_writing_the_same_csv_is_refused() {
    for scene in SCENES {
        a_second_writer_is_refused(scene);
    }
}

fn a_second_writer_is_refused(scene: &str) {
    let dir = scratch("integrity", &format!("two_writers_{scene}"));
    let csv = dir.join("shared.csv");
    let mut first = command_in(None)
        .args([
            "run",
            scene,
            "--model",
            "engine",
            "--duration",
            "300",
            "--no-outputs",
            "--csv",
        ])
        .arg(&csv)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !(csv.exists() && std::fs::metadata(&csv).map_or(0, |m| m.len()) > 0)
        && start.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = command_in(None)
        .args([
            "run",
            scene,
            "--model",
            "analytic",
            "--duration",
            "1",
            "--no-outputs",
            "--csv",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    common::send_signal(&first, "TERM");
    let _ = first.wait();
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(1), "{err}");
    assert!(
        err.contains("shared.csv") && err.contains("another run is writing this file"),
        "{err}"
    );
    // The first run's rows are intact, none of the second's among them.
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(common::complete_rows(&text) > 0);
    assert!(!text.contains("\nanalytic,"));
}

#[test]
fn a_device_or_a_huge_file_is_refused_at_once() {
    let dir = scratch("integrity", "inputs");
    let zero = dir.join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; 5 * 1024 * 1024]).unwrap();
    let sweep = dir.join("sweep.toml");
    std::fs::write(&sweep, "description = \"x\"\nscene = \"zero.toml\"\n").unwrap();
    for (args, expected) in [
        (
            vec!["check".to_string(), zero.display().to_string()],
            "not a regular file",
        ),
        (
            vec!["check".to_string(), big.display().to_string()],
            "larger than 4194304 bytes",
        ),
        (
            vec![
                "sweep".into(),
                sweep.display().to_string(),
                "--out".into(),
                dir.join("out").display().to_string(),
                "--allow-root".into(),
                "/dev".into(),
            ],
            "not a regular file",
        ),
    ] {
        let start = Instant::now();
        let out = command_in(None).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{args:?} took {:?}",
            start.elapsed()
        );
    }
}

#[test]
fn a_second_sweep_on_a_directory_in_use_is_refused_with_the_holder_named() {
    for (name, _) in SWEEPS {
        a_locked_directory_is_refused(name);
    }
}

fn a_locked_directory_is_refused(name: &str) {
    let dir = scratch("integrity", &format!("locked_{name}"));
    let out = dir.join("out");
    let mut first = command_in(None)
        .args([
            "sweep",
            name,
            "--samples",
            "5000",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    common::wait_for(&out.join("sweep.json"));
    let second = command_in(None)
        .args(["sweep", name, "--samples", "5000", "--resume", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let merge = command_in(None)
        .args(["merge", "--out"])
        .arg(&out)
        .arg(dir.join("no_such_shard"))
        .output()
        .unwrap();
    common::send_signal(&first, "TERM");
    let _ = first.wait();
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{name}: {err}");
    let holder = format!("(process {})", first.id());
    assert!(
        err.contains("is in use by another sweep") && err.contains(&holder),
        "{name}: {err}"
    );
    assert_ne!(merge.status.code(), Some(0));
    // Once the first has ended, the directory is free: the resume runs (briefly: a signal).
    let resumed = command_in(None)
        .args([
            "sweep",
            name,
            "--samples",
            "5000",
            "--resume",
            "--duration",
            "0.01",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&resumed.stderr);
    assert!(!err.contains("is in use"), "{err}");
}

fn sweep(name: &str, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    command_in(None)
        .args([
            "sweep",
            name,
            "--samples",
            "6",
            "--duration",
            "0.3",
            "--threads",
            "1",
        ])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn a_resume_that_finds_a_sample_missing_keeps_every_other_one() {
    for (name, _) in SWEEPS {
        a_missing_sample_is_run_again(name);
    }
}

fn a_missing_sample_is_run_again(name: &str) {
    let dir = scratch("integrity", &format!("resume_missing_{name}"));
    let clean = dir.join("clean");
    assert!(sweep(name, &clean, &[]).status.success());
    let damaged = dir.join("damaged");
    assert!(sweep(name, &damaged, &[]).status.success());
    // Cut sample 3's rows out of the finished file.
    let text = std::fs::read_to_string(damaged.join("samples.csv")).unwrap();
    let kept: Vec<&str> = text.lines().filter(|l| !l.starts_with("3,")).collect();
    std::fs::write(damaged.join("samples.csv"), kept.join("\n") + "\n").unwrap();
    let out = sweep(name, &damaged, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        common::samples_without_wall_time(&damaged),
        common::samples_without_wall_time(&clean)
    );
}

#[test]
fn a_damaged_or_foreign_shard_is_refused_naming_what_is_wrong() {
    for (name, law) in SWEEPS {
        a_damaged_shard_is_refused(name, law);
    }
}

fn a_damaged_shard_is_refused(name: &str, law: &str) {
    let dir = scratch("integrity", &format!("merge_damaged_{name}"));
    let shards: Vec<_> = (1..=2).map(|k| dir.join(format!("s{k}"))).collect();
    for (k, s) in shards.iter().enumerate() {
        assert!(
            sweep(name, s, &["--shard", &format!("{}/2", k + 1)])
                .status
                .success()
        );
    }
    let merge = |out: &str| {
        command_in(None)
            .args(["merge", "--out"])
            .arg(dir.join(out))
            .args(&shards)
            .output()
            .unwrap()
    };
    let csv = shards[1].join("samples.csv");
    let good = std::fs::read_to_string(&csv).unwrap();
    let cases: [(&str, String, &str); 4] = [
        (
            "cut",
            good.lines()
                .take(good.lines().count() - 1)
                .collect::<Vec<_>>()
                .join("\n")
                + "\n",
            "are missing or incomplete",
        ),
        (
            "law",
            good.replacen(&format!(",{law},"), ",renamed,", 1),
            "is not one of this sweep's",
        ),
        ("values", edit_first_value(&good), "are not this sweep's"),
        (
            "fingerprint",
            other_fingerprint(&good),
            "written by another sweep",
        ),
    ];
    for (case, text, expected) in cases {
        std::fs::write(&csv, &text).unwrap();
        let out = merge(case);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {case}: {err}");
        assert!(
            err.contains(expected) && err.contains("s2"),
            "{name}: {case}: {err}"
        );
    }
    std::fs::write(&csv, good).unwrap();
    assert!(merge("ok").status.success());
}

/// The first data row as another sweep (its fingerprint changed) would have written it.
fn other_fingerprint(text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    assert_eq!(cells[2].len(), 16, "the sweep column: {cells:?}");
    cells[2] = "0123456789abcdef".into();
    lines[1] = cells.join(",");
    lines.join("\n") + "\n"
}

/// The first data row with its first swept value changed in its last digits.
fn edit_first_value(text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    let v: f64 = cells[4].parse().unwrap();
    cells[4] = (v * (1.0 + 1e-12)).to_string();
    lines[1] = cells.join(",");
    lines.join("\n") + "\n"
}

#[test]
fn numbers_must_be_finite_and_a_sweep_past_max_output_does_not_start() {
    for args in [
        vec!["run", "tuned", "--max-output", "nan"],
        vec!["run", "four_rrr", "--max-output", "nan"],
        vec!["compare", "tuned", "--duration", "inf"],
        vec!["compare", "four_rrr", "--duration", "inf"],
        vec!["check", "tuned", "--duration", "NaN"],
        vec!["check", "three_rrr", "--duration", "NaN"],
        vec!["sweep", "payload", "--duration=-inf"],
        vec!["sweep", "platform_four_rrr", "--duration=-inf"],
    ] {
        let out = command_in(None).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("is not a finite number"), "{args:?}: {err}");
    }
    let dir = scratch("integrity", "max_output");
    let start = Instant::now();
    let out = command_in(None)
        .args([
            "sweep",
            "payload",
            "--samples",
            "10000000",
            "--max-output",
            "1e8",
            "--out",
        ])
        .arg(dir.join("never"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("would take about 1.76e10 bytes (10000000 samples x 4 laws)"),
        "{err}"
    );
    assert!(!dir.join("never").exists() && start.elapsed() < Duration::from_secs(5));
    let out = command_in(None)
        .args([
            "sweep",
            "platform_four_rrr",
            "--samples",
            "10000000",
            "--max-output",
            "1e8",
            "--out",
        ])
        .arg(dir.join("never_platform"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("bytes (10000000 samples x 1 laws)"), "{err}");
    assert!(!dir.join("never_platform").exists());
}

#[test]
fn a_scene_output_that_leaves_through_a_link_is_refused() {
    for file in ["scenes/tuned.toml", "scenes/platform/four_rrr.toml"] {
        an_output_through_a_link_is_refused(file);
    }
}

fn an_output_through_a_link_is_refused(file: &str) {
    let name = file.replace('/', "_");
    let dir = scratch("integrity", &format!("link_{name}"));
    let elsewhere = scratch("integrity", &format!("elsewhere_{name}"));
    std::os::unix::fs::symlink(&elsewhere, dir.join("out")).unwrap();
    let text = common::with_outputs(file, "csv = \"out/run.csv\"");
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let out = command_in(Some(&dir))
        .args(["run", "scene.toml", "--duration", "0.05"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{file}: {err}");
    assert!(
        err.contains("`outputs.csv`") && err.contains("through a symbolic link"),
        "{file}: {err}"
    );
    assert!(!elsewhere.join("run.csv").exists());
}

/// The platform sweep resumed in the point sweep's finished directory, and the reverse: refused
/// (exit 2), the directory as it was.
#[test]
fn a_resume_of_another_kinds_sweep_directory_is_refused() {
    let dir = scratch("integrity", "foreign_resume");
    let [(point, _), (platform, _)] = SWEEPS;
    for (first, second) in [(point, platform), (platform, point)] {
        let out = dir.join(format!("{first}_dir"));
        assert!(sweep(first, &out, &[]).status.success(), "{first}");
        let before = std::fs::read_to_string(out.join("summary.json")).unwrap();
        let rows = common::samples_without_wall_time(&out);
        let o = sweep(second, &out, &["--resume"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{second} in {first}'s: {err}");
        assert!(err.contains("holds another sweep"), "{err}");
        assert_eq!(
            std::fs::read_to_string(out.join("summary.json")).unwrap(),
            before
        );
        assert_eq!(common::samples_without_wall_time(&out), rows);
    }
}

/// A resume after the base scene changed: the sweep's fingerprint is another, refused.
#[test]
fn a_resume_after_the_scene_changed_is_refused() {
    for (file, from, to) in [
        ("tuned.toml", "kv = 20.0", "kv = 21.0"),
        ("platform/four_rrr.toml", "kv = 200.0", "kv = 201.0"),
    ] {
        let dir = scratch("integrity", &format!("changed_{}", file.replace('/', "_")));
        let scene = dir.join("scene.toml");
        let text = std::fs::read_to_string(common::repo().join("scenes").join(file)).unwrap();
        std::fs::write(&scene, &text).unwrap();
        let plan = dir.join("sweep.toml");
        std::fs::write(
            &plan,
            "description = \"x\"\nscene = \"scene.toml\"\nsamples = 4\nduration = 0.2\n\
             [[vary]]\nparam = \"controller.mu\"\ndist = \"uniform\"\nlo = 1.0\nhi = 3.0\n",
        )
        .unwrap();
        let out = dir.join("out");
        let run = |extra: &[&str]| {
            command_in(None)
                .arg("sweep")
                .arg(&plan)
                .args(extra)
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap()
        };
        assert!(run(&[]).status.success(), "{file}");
        assert!(text.contains(from), "{file} has {from}");
        std::fs::write(&scene, text.replacen(from, to, 1)).unwrap();
        let o = run(&["--resume"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(err.contains("holds another sweep"), "{file}: {err}");
    }
}

/// Rows a resume finds that no run of this sweep wrote (an id out of range, a negative or
/// repeated id, a word for a number, an extra field) are refused naming the row.
#[test]
fn a_resume_refuses_rows_this_sweep_did_not_write() {
    for (name, _) in SWEEPS {
        let dir = scratch("integrity", &format!("rows_{name}"));
        let out = dir.join("out");
        assert!(sweep(name, &out, &[]).status.success(), "{name}");
        let csv = out.join("samples.csv");
        let good = std::fs::read_to_string(&csv).unwrap();
        let first = good.lines().nth(1).unwrap().to_string();
        let with_id = |id: &str| first.replacen(first.split(',').next().unwrap(), id, 1);
        for (case, row) in [
            ("id 999999", with_id("999999")),
            ("id -3", with_id("-3")),
            ("the same row twice", first.clone()),
            ("a word", with_id("abc")),
            ("an extra field", format!("{first},1")),
        ] {
            std::fs::write(&csv, format!("{good}{row}\n")).unwrap();
            let o = sweep(name, &out, &["--resume"]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{name}: {case}: {err}");
            assert!(err.contains("samples.csv"), "{name}: {case}: {err}");
        }
        std::fs::write(&csv, good).unwrap();
    }
}
