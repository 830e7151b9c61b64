//! Nothing lost, on a point and a platform scene alike: a run stopped by SIGTERM or SIGINT
//! ends at the next step with every output complete up to there, the summary saying so, and
//! exit code 143 or 130; scene outputs are written where the scene says and may not escape the
//! working directory; a run whose outputs would be too large does not start.

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common;
use common as cli;

fn bin() -> Command {
    cli::command_in(None)
}

fn tmp(name: &str) -> PathBuf {
    cli::scratch("int", name)
}

/// The largest `sim_time` (s) in a recording, read to its end with rerun's decoder.
fn last_time_in_rrd(path: &Path) -> f64 {
    let reader = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut last = 0i64;
    for msg in DecoderApp::decode_lazy(reader) {
        if let LogMsg::ArrowMsg(_, arrow) = msg.expect("a valid rrd message") {
            let chunk = Chunk::from_arrow_msg(&arrow).expect("a valid chunk");
            if let Some(col) = chunk.timelines().get(&"sim_time".into()) {
                last = last.max(col.times_raw().iter().copied().max().unwrap_or(0));
            }
        }
    }
    last as f64 * 1e-9
}

/// A scene of each kind.
const SCENES: [&str; 2] = ["scenes/paper.toml", "scenes/platform/four_rrr.toml"];

fn interrupted_run(scene: &str, signal: &str, expected_code: i32) {
    let dir = tmp(&format!("{signal}_{}", scene.replace('/', "_")));
    let (csv, rrd) = (dir.join("r.csv"), dir.join("r.rrd"));
    let child = bin()
        .args([
            "run",
            scene,
            "--model",
            "engine",
            "--duration",
            "2000",
            "--json",
        ])
        .arg("--csv")
        .arg(&csv)
        .arg("--rrd")
        .arg(&rrd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    // Rows are on disk while the run goes (flushed at least once a second).
    let rows_before = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert!(rows_before > 10, "only {rows_before} CSV lines after 2.5 s");
    cli::send_signal(&child, signal);
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(expected_code),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["interrupted"], true);
    let reached = json["time_reached_s"].as_f64().unwrap();
    assert!(reached > 1.0 && reached < 1900.0, "time reached {reached}");
    // The CSV's last row is the time reached; the recording reads back to its end.
    let text = std::fs::read_to_string(&csv).unwrap();
    let last_t: f64 = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (last_t - reached).abs() < 1e-6,
        "last row at {last_t} s, run reached {reached} s"
    );
    let rrd_t = last_time_in_rrd(&rrd);
    assert!(
        (rrd_t - reached).abs() < 1e-3,
        "recording ends at {rrd_t} s, run at {reached} s"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigterm_stops_the_run_with_every_output_complete() {
    for scene in SCENES {
        interrupted_run(scene, "TERM", 143);
    }
}

#[test]
fn sigint_stops_the_run_with_every_output_complete() {
    for scene in SCENES {
        interrupted_run(scene, "INT", 130);
    }
}

#[test]
fn a_run_whose_outputs_would_be_too_large_does_not_start() {
    for scene in SCENES {
        too_large_does_not_start(scene);
    }
}

fn too_large_does_not_start(scene: &str) {
    let dir = tmp(&format!("size_{}", scene.replace('/', "_")));
    let o = bin()
        .args(["run", scene, "--duration", "100000", "--rrd"])
        .arg(dir.join("big.rrd"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--max-output") && err.contains("bytes"),
        "{err}"
    );
    assert!(!dir.join("big.rrd").exists(), "nothing written");
    // A generous limit lets the same request through the check (a short run here).
    let o = bin()
        .args([
            "run",
            scene,
            "--duration",
            "0.1",
            "--max-output",
            "1e6",
            "--rrd",
        ])
        .arg(dir.join("small.rrd"))
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenes_outputs_are_written_where_it_says_and_may_not_escape() {
    for scene in ["scenes/tuned.toml", "scenes/platform/four_rrr.toml"] {
        outputs_stay_where_they_are_told(scene);
    }
}

fn outputs_stay_where_they_are_told(scene: &str) {
    let dir = tmp(&format!("scene_out_{}", scene.replace('/', "_")));
    let mine = cli::with_outputs(
        scene,
        "rrd = \"res/t.rrd\"\ncsv = \"res/t.csv\"\nplots = \"res\"",
    );
    std::fs::write(dir.join("scene.toml"), &mine).unwrap();
    let o = cli::command_in(Some(&dir))
        .args(["run", "scene.toml", "--duration", "0.2"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in [
        "res/t.rrd",
        "res/t.csv",
        "res/scene_fig3_error.png",
        "res/scene_fig4_path.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} not written");
    }
    assert!(!dir.join("res/scene_fig3_error.partial.png").exists());
    for bad in ["../escape.rrd", "/tmp/abs.rrd", "a/../../b.rrd"] {
        let escaping = cli::with_outputs(scene, &format!("rrd = \"{bad}\""));
        std::fs::write(dir.join("bad.toml"), escaping).unwrap();
        let o = cli::command_in(Some(&dir))
            .args(["run", "bad.toml", "--duration", "0.1"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{scene}: {bad}: {err}");
        assert!(
            err.contains("outputs.rrd") && err.contains("working directory"),
            "{scene}: {err}"
        );
    }
    // A path on the command line is the user's own choice.
    let o = cli::command_in(Some(&dir))
        .args(["run", "scene.toml", "--duration", "0.1", "--csv"])
        .arg(dir.join("abs.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(dir.join("abs.csv").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_stops_on_sigterm_and_reports_what_both_runs_reached() {
    // Stopped within the engine's run: no sample of both models, so no verdict of agreement.
    for scene in ["scenes/paper.toml", "scenes/platform/four_rrr.toml"] {
        for json in [true, false] {
            let mut args = vec!["compare", scene, "--duration", "2000"];
            if json {
                args.push("--json");
            }
            let child = bin()
                .args(&args)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            std::thread::sleep(Duration::from_millis(1500));
            cli::send_signal(&child, "TERM");
            let out = child.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(143), "{scene}: {err}");
            if json {
                let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
                assert_eq!(v["interrupted"], true, "{v}");
                assert_eq!(v["verdict"], "incomplete", "{v}");
                assert_eq!(v["compared_s"], 0.0, "{v}");
            } else {
                let text = String::from_utf8_lossy(&out.stdout);
                assert!(text.contains("over 0 s of 2000 s (0 samples)"), "{text}");
                assert!(
                    text.contains("verdict: incomplete: no sample reached by both models"),
                    "{text}"
                );
            }
        }
    }
}

/// Entity paths of a recording's own (not blueprint) data and how many time points each has.
fn entity_times(path: &Path) -> std::collections::BTreeMap<String, usize> {
    let reader = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut out = std::collections::BTreeMap::new();
    for msg in DecoderApp::decode_lazy(reader) {
        let msg = msg.expect("a valid rrd message");
        if msg.store_id().kind() != rerun::StoreKind::Recording {
            continue;
        }
        if let LogMsg::ArrowMsg(_, arrow) = msg {
            let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
            let n = chunk
                .timelines()
                .get(&"sim_time".into())
                .map_or(0, |c| c.times_raw().len());
            *out.entry(chunk.entity_path().to_string()).or_insert(0) += n;
        }
    }
    out
}

#[test]
fn compare_records_both_runs_and_their_difference() {
    let dir = tmp("compare_rrd");
    let rrd = dir.join("cmp.rrd");
    let o = bin()
        .args(["compare", "scenes/swing.toml", "--duration", "0.5", "--rrd"])
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let times = entity_times(&rrd);
    let get = |k: &str| {
        times
            .iter()
            .find(|(p, _)| p.trim_start_matches('/') == k)
            .map(|(_, n)| *n)
    };
    assert_eq!(get("plots/difference/norm"), Some(51), "{times:?}");
    assert_eq!(get("plots/error/engine/norm"), Some(51));
    assert_eq!(get("plots/error/analytic/norm"), Some(51));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn saturation_and_stops_are_events_on_the_timeline() {
    let dir = tmp("events");
    let rrd = dir.join("sat.rrd");
    let o = bin()
        .args([
            "run",
            "scenes/saturated.toml",
            "--model",
            "engine",
            "--duration",
            "0.5",
            "--rrd",
        ])
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let times = entity_times(&rrd);
    let events = times
        .iter()
        .find(|(p, _)| p.trim_start_matches('/') == "events");
    assert!(
        events.is_some_and(|(_, n)| *n >= 1),
        "no saturation event in {times:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
