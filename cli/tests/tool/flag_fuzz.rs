//! Every subcommand's numeric flags at 0, negative, NaN and 1e300, and its path flags at a
//! directory, under a missing parent, in a place that cannot be written and at its own input,
//! on a point scene and a platform scene: each ends within seconds with success, a documented
//! fault code, or a refusal (exit 1 or 2) that names the flag or the path; none panics, aborts
//! or hangs.

use crate::common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The exit codes a command may end with (`parallel-npd --help`), signals aside.
const DOCUMENTED: [i32; 9] = [0, 1, 2, 10, 11, 12, 13, 14, 15];

/// Runs the tool in `dir` with `args`, killed after `limit`: (exit code, stderr).
fn run_bounded(dir: &Path, args: &[String], limit: Duration) -> (Option<i32>, String) {
    let mut child = common::command_in(Some(dir))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Ok(Some(_)) = child.try_wait() {
            let out = child.wait_with_output().expect("its output");
            return (
                out.status.code(),
                String::from_utf8_lossy(&out.stderr).into(),
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    (None, format!("still running after {limit:?}"))
}

/// One command line: the base arguments with `flag` set to `value`.
fn case(base: &[&str], flag: &str, value: &str) -> Vec<String> {
    let mut args: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    match args.iter().position(|a| a == flag) {
        Some(i) => args[i + 1] = value.to_string(),
        None => args.extend([flag.to_string(), value.to_string()]),
    }
    args
}

/// A number in `message` with more than 12 significant digits (float noise, or a huge value in
/// full) that the arguments did not write.
fn long_number(message: &str, args: &str) -> Option<String> {
    message
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .map(|t| t.trim_matches('.'))
        .filter(|t| !t.is_empty() && !args.contains(*t))
        .find(|t| t.trim_start_matches(['0', '.']).replace('.', "").len() > 12)
        .map(str::to_string)
}

/// Every case of `base` with its numeric `flags` and path `paths` mutated: the failures.
fn fuzz(dir: &Path, base: &[&str], flags: &[&str], paths: &[&str], own_input: &str) -> Vec<String> {
    let mut cases = Vec::new();
    for flag in flags {
        for v in ["0", "-1", "nan", "1e300", "1e-300"] {
            cases.push((case(base, flag, v), flag.to_string()));
        }
    }
    std::fs::create_dir_all(dir.join("a_directory")).unwrap();
    for flag in paths {
        for v in [
            "a_directory",
            "missing/parent/out.x",
            "/proc/version/out.x",
            own_input,
        ] {
            cases.push((case(base, flag, v), flag.to_string()));
        }
    }
    let mut failures = Vec::new();
    for (k, (args, flag)) in cases.into_iter().enumerate() {
        // `{k}` in an argument: this case's own (a sweep's output directory).
        let args: Vec<String> = args
            .iter()
            .map(|a| a.replace("{k}", &k.to_string()))
            .collect();
        let (code, err) = run_bounded(dir, &args, Duration::from_secs(30));
        let shown = args.join(" ");
        match code {
            Some(c) if DOCUMENTED.contains(&c) => {
                let value = args.last().cloned().unwrap_or_default();
                let parent = Path::new(&value).parent().map(|p| p.display().to_string());
                let name = flag.trim_start_matches('-');
                let named = err.contains(name)
                    || err.contains(&name.replace('-', "_"))
                    || err.contains(&value)
                    || parent.is_some_and(|p| !p.is_empty() && err.contains(&p));
                if (c == 1 || c == 2) && !named {
                    failures.push(format!("{shown}: exit {c} without naming {flag}: {err}"));
                }
                if let Some(n) = long_number(&err, &shown) {
                    failures.push(format!("{shown}: a number not fit to read, {n}: {err}"));
                }
                if err.contains("panicked") {
                    failures.push(format!("{shown}: {err}"));
                }
            }
            other => failures.push(format!("{shown}: exit {other:?}: {err}")),
        }
    }
    failures
}

#[test]
fn every_subcommand_survives_hostile_flags_on_both_kinds() {
    let (mut failures, mut scene_dirs) = (Vec::new(), Vec::new());
    for scene in ["tuned", "four_rrr"] {
        let dir = common::scratch("flag_fuzz", scene);
        scene_dirs.push(dir.clone());
        let shown = Command::new(env!("CARGO_BIN_EXE_parallel-npd"))
            .args(["show", scene])
            .output()
            .unwrap();
        std::fs::write(dir.join("scene.toml"), &shown.stdout).unwrap();
        let run = ["run", "scene.toml", "--duration", "0.05", "--no-outputs"];
        failures.extend(fuzz(
            &dir,
            &run,
            &["--duration", "--record-every", "--max-output", "--accuracy"],
            &["--csv", "--rrd", "--plots"],
            "scene.toml",
        ));
        let compare = ["compare", "scene.toml", "--duration", "0.05"];
        failures.extend(fuzz(
            &dir,
            &compare,
            &["--duration", "--max-dx", "--accuracy"],
            &["--rrd"],
            "scene.toml",
        ));
        let check = ["check", "scene.toml", "--duration", "0.05"];
        failures.extend(fuzz(&dir, &check, &["--duration"], &[], "scene.toml"));
        let collect = ["collect", "scene.toml", "--poses", "12", "--out", "rig.csv"];
        failures.extend(fuzz(
            &dir,
            &collect,
            &[
                "--poses",
                "--seed",
                "--camera-noise",
                "--encoder-noise",
                "--candidates",
                "--region",
                "--settle",
            ],
            &["--out"],
            "scene.toml",
        ));
        let elbows = [
            "collect",
            "scene.toml",
            "--poses",
            "12",
            "--elbows",
            "--out",
            "rig.csv",
        ];
        failures.extend(fuzz(
            &dir,
            &elbows,
            &["--elbow-noise", "--elbow-offsets"],
            &["--out"],
            "scene.toml",
        ));
        for (made, data) in [(&collect[..], "rig.csv"), (&elbows[..], "elbows.csv")] {
            let mut made = made.to_vec();
            *made.last_mut().unwrap() = data;
            let collected = Command::new(env!("CARGO_BIN_EXE_parallel-npd"))
                .current_dir(&dir)
                .args(&made)
                .output()
                .unwrap();
            assert!(collected.status.success());
            let identify = ["identify", "kinematics", data, "--scene", "scene.toml"];
            failures.extend(fuzz(
                &dir,
                &identify,
                &[
                    "--hold-out",
                    "--camera-noise",
                    "--encoder-noise",
                    "--elbow-noise",
                ],
                &["--write"],
                data,
            ));
        }
        let log = [
            "run",
            "scene.toml",
            "--duration",
            "0.3",
            "--no-outputs",
            "--model",
            "analytic",
            "--record-every",
            "1",
            "--csv",
            "log.csv",
        ];
        assert!(
            Command::new(env!("CARGO_BIN_EXE_parallel-npd"))
                .current_dir(&dir)
                .args(log)
                .output()
                .unwrap()
                .status
                .success()
        );
        let dynamics = ["identify", "dynamics", "log.csv", "--scene", "scene.toml"];
        failures.extend(fuzz(
            &dir,
            &dynamics,
            &["--window", "--hold-out"],
            &["--write"],
            "log.csv",
        ));
        let excite = [
            "excite",
            "scene.toml",
            "--harmonics",
            "2",
            "--starts",
            "1",
            "--iterations",
            "30",
            "--samples",
            "20",
            "--out",
            "excite.toml",
        ];
        failures.extend(fuzz(
            &dir,
            &excite,
            &[
                "--harmonics",
                "--period",
                "--region",
                "--margin",
                "--torque-limit",
                "--samples",
                "--starts",
                "--iterations",
                "--duration",
            ],
            &["--out"],
            "scene.toml",
        ));
    }
    let dir = common::scratch("flag_fuzz", "sweep");
    let sweep = [
        "sweep",
        "payload",
        "--samples",
        "2",
        "--duration",
        "0.05",
        "--out",
        "s{k}",
    ];
    failures.extend(fuzz(
        &dir,
        &sweep,
        &[
            "--samples",
            "--duration",
            "--threads",
            "--record-worst",
            "--max-output",
            "--seed",
            "--accuracy",
        ],
        &["--out"],
        "payload",
    ));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // No case wrote over its scene file.
    for dir in scene_dirs {
        let text = std::fs::read_to_string(dir.join("scene.toml")).unwrap_or_default();
        assert!(
            text.starts_with("description"),
            "{}: overwritten",
            dir.display()
        );
    }
}
