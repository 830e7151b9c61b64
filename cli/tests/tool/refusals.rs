//! What a user could destroy or be misled by with the tool, each refused on a point scene and
//! a platform scene alike: an output over its own scene file or over another output.

use crate::common;

use std::path::Path;
use std::process::Output;

/// The two kinds' shipped scenes every check runs on.
const SCENES: [&str; 2] = ["tuned", "four_rrr"];

fn run_in(dir: &Path, args: &[&str]) -> Output {
    common::command_in(Some(dir))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `name`'s scene written to `file` in `dir`, its own `[outputs]` replaced by `outputs`.
fn scene_file(dir: &Path, name: &str, file: &str, outputs: &str) -> String {
    let shown = run_in(dir, &["show", name]);
    let text = String::from_utf8_lossy(&shown.stdout).into_owned();
    let body = text
        .split("\n[outputs]")
        .next()
        .unwrap_or(&text)
        .to_string();
    let written = format!("{body}\n{outputs}");
    std::fs::write(dir.join(file), &written).unwrap();
    written
}

#[test]
fn an_output_onto_its_own_scene_file_is_refused_and_the_file_kept() {
    for name in SCENES {
        let dir = common::scratch("refusals", &format!("self_{name}"));
        let kept = scene_file(&dir, name, "self.toml", "");
        let o = run_in(
            &dir,
            &[
                "run",
                "self.toml",
                "--duration",
                "0.05",
                "--csv",
                "self.toml",
            ],
        );
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("the CSV would be written to `self.toml`, which is the scene file"),
            "{name}: {}",
            stderr(&o)
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("self.toml")).unwrap(),
            kept
        );
        // The same from the scene's own `[outputs]`, spelled through `./`.
        let kept = scene_file(&dir, name, "o9.toml", "[outputs]\ncsv = \"./o9.toml\"\n");
        let o = run_in(&dir, &["run", "o9.toml", "--duration", "0.05"]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("which is the scene file too"),
            "{}",
            stderr(&o)
        );
        assert_eq!(std::fs::read_to_string(dir.join("o9.toml")).unwrap(), kept);
    }
}

#[test]
fn two_outputs_in_one_file_are_refused_before_anything_is_written() {
    for name in SCENES {
        let dir = common::scratch("refusals", &format!("same_{name}"));
        let args = ["run", name, "--duration", "0.05", "--no-outputs"];
        let o = run_in(
            &dir,
            &[&args[..], &["--csv", "same.x", "--rrd", "same.x"]].concat(),
        );
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("the recording would be written to `same.x`, which is the CSV"),
            "{name}: {}",
            stderr(&o)
        );
        assert!(!dir.join("same.x").exists(), "{name}: a file was written");
        scene_file(
            &dir,
            name,
            "both.toml",
            "[outputs]\ncsv = \"out/a.x\"\nrrd = \"./out/a.x\"\n",
        );
        let o = run_in(&dir, &["run", "both.toml", "--duration", "0.05"]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
    }
}

/// A two-law sweep of `scene` (shipped, copied beside it) in `dir`, split in two shards:
/// the shards' directories.
fn two_law_shards(dir: &Path, scene: &str) -> Vec<std::path::PathBuf> {
    let text = std::fs::read_to_string(common::repo().join(scene)).unwrap();
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let plan = "description = \"two laws\"\nscene = \"scene.toml\"\nsamples = 4\nseed = 3\n\
        duration = 0.2\n\n[[laws]]\nname = \"neural_pd\"\n\n[[laws]]\nname = \"ctc\"\n\
        controller = { law = \"computed_torque\", omega = 28.0, zeta = 1.0 }\n\n[[vary]]\n\
        param = \"estimate.relative_error\"\ndist = \"uniform\"\nlo = -0.05\nhi = 0.05\n";
    std::fs::write(dir.join("sweep.toml"), plan).unwrap();
    (1..=2)
        .map(|k| {
            let out = dir.join(format!("shard{k}"));
            let shard = format!("{k}/2");
            let args = ["sweep", "sweep.toml", "--shard", &shard, "--out"];
            let o = common::command_in(Some(dir))
                .args(args)
                .arg(&out)
                .output()
                .unwrap();
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            // Finished: the lock names no process any more.
            let lock = std::fs::read_to_string(out.join(".lock")).unwrap_or_default();
            assert_eq!(lock, "", "{scene}");
            out
        })
        .collect()
}

fn merge(dir: &Path, out: &Path, shards: &[std::path::PathBuf]) -> Output {
    common::command_in(Some(dir))
        .arg("merge")
        .arg("--out")
        .arg(out)
        .args(shards)
        .output()
        .unwrap()
}

#[test]
fn merge_refuses_a_finished_sweep_a_missing_shard_and_an_edit_on_any_law() {
    for scene in ["scenes/tuned.toml", "scenes/platform/four_rrr_step.toml"] {
        let dir = common::scratch("refusals", &format!("merge_{}", scene.len()));
        let shards = two_law_shards(&dir, scene);
        let merged = dir.join("merged");
        assert_eq!(merge(&dir, &merged, &shards).status.code(), Some(0));
        // Onto a finished sweep (the merged one, or a shard): refused, its rows kept.
        let rows = std::fs::read_to_string(merged.join("samples.csv")).unwrap();
        let o = merge(&dir, &merged, &shards);
        assert_eq!(o.status.code(), Some(2), "{scene}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("holds a sweep already"),
            "{}",
            stderr(&o)
        );
        assert_eq!(
            std::fs::read_to_string(merged.join("samples.csv")).unwrap(),
            rows
        );
        // A shard directory that is not there: bad input, named.
        let gone = [shards[0].clone(), dir.join("no_such_shard")];
        let o = merge(&dir, &dir.join("m2"), &gone);
        assert_eq!(o.status.code(), Some(2), "{scene}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("no_such_shard is not a directory"),
            "{}",
            stderr(&o)
        );
        // The second law's row of a sample edited: found.
        let file = shards[0].join("samples.csv");
        let text = std::fs::read_to_string(&file).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let value = header
            .iter()
            .position(|c| *c == "estimate.relative_error")
            .unwrap();
        let law = header.iter().position(|c| *c == "law").unwrap();
        let edited: Vec<String> = text
            .lines()
            .map(|l| {
                let mut cells: Vec<String> = l.split(',').map(String::from).collect();
                if cells.get(law).is_some_and(|c| c == "ctc") {
                    cells[value] = "0.01".into();
                }
                cells.join(",")
            })
            .collect();
        std::fs::write(&file, edited.join("\n") + "\n").unwrap();
        let o = merge(&dir, &dir.join("m3"), &shards);
        assert_eq!(o.status.code(), Some(2), "{scene}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("(ctc): its drawn values"),
            "{}",
            stderr(&o)
        );
        // A resumed shard whose rows carry a field too many, or a word for a number: refused
        // with the line and the column, nothing copied.
        let partial = shards[1].join("samples.partial.csv");
        let rows = std::fs::read_to_string(shards[1].join("samples.csv")).unwrap();
        let _ = std::fs::remove_file(shards[1].join("samples.csv"));
        for (edit, says) in [
            (format!("{},9", rows.lines().nth(1).unwrap()), "line 2: "),
            (
                rows.lines().nth(1).unwrap().replacen(",0.", ",abc", 1),
                "holds `abc",
            ),
        ] {
            let mut lines: Vec<String> = rows.lines().map(String::from).collect();
            lines[1] = edit;
            std::fs::write(&partial, lines.join("\n") + "\n").unwrap();
            let o = common::command_in(Some(&dir))
                .args(["sweep", "sweep.toml", "--shard", "2/2", "--resume", "--out"])
                .arg(&shards[1])
                .output()
                .unwrap();
            assert_eq!(o.status.code(), Some(2), "{scene}: {}", stderr(&o));
            assert!(stderr(&o).contains(says), "{scene}: {}", stderr(&o));
            assert!(
                !shards[1].join("samples.csv").exists(),
                "{scene}: rows copied"
            );
        }
    }
}

#[test]
fn a_run_that_blows_up_exits_with_its_fault_and_its_csv_has_each_time_once() {
    for (name, kp) in [
        ("tuned", "kp = 1e300"),
        ("four_rrr", "kp = [1e300, 1e300, 1e300]"),
    ] {
        let dir = common::scratch("refusals", &format!("nan_{name}"));
        let text = scene_file(&dir, name, "s.toml", "");
        let edited: Vec<String> = text
            .lines()
            .map(|l| match l.starts_with("kp = ") {
                true => kp.to_string(),
                false => l.to_string(),
            })
            .collect();
        std::fs::write(dir.join("s.toml"), edited.join("\n")).unwrap();
        let o = run_in(
            &dir,
            &["run", "s.toml", "--duration", "0.2", "--csv", "s.csv"],
        );
        // The f32 engine meets a non-finite state first (12); the f64 engine keeps the numbers
        // finite long enough for the loop to open first (14): each says so.
        let says = match o.status.code() {
            Some(12) => "non-finite",
            Some(14) => "loop-closure gap",
            other => panic!("{name}: exit {other:?}: {}", stderr(&o)),
        };
        assert!(stderr(&o).contains(says), "{name}: {}", stderr(&o));
        let csv = std::fs::read_to_string(dir.join("s.csv")).unwrap();
        let mut seen = std::collections::HashSet::new();
        for row in csv.lines().skip(1) {
            let key: Vec<&str> = row.split(',').take(2).collect();
            assert!(seen.insert(key.clone()), "{name}: {key:?} twice in\n{csv}");
        }
        assert!(seen.len() >= 2, "{name}: {csv}");
    }
}

#[test]
fn the_settle_column_is_the_scenes_tube() {
    for name in SCENES {
        let dir = common::scratch("refusals", &format!("tube_{name}"));
        let text = scene_file(&dir, name, "s.toml", "");
        let wide = match text.contains("\ntube = ") {
            true => text.replacen("\ntube = ", "\ntube = 0.05 #", 1).replacen(
                "\nangle_tube = ",
                "\nangle_tube = 0.05 #",
                1,
            ),
            false => format!("{text}\n[metrics]\ntube = 0.05\n"),
        };
        std::fs::write(dir.join("wide.toml"), wide).unwrap();
        let table = |file: &str| {
            let o = run_in(&dir, &["run", file, "--duration", "3", "--no-outputs"]);
            assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
            String::from_utf8_lossy(&o.stdout).into_owned()
        };
        let (narrow, wide) = (table("s.toml"), table("wide.toml"));
        assert!(narrow.contains("settle 1 mm"), "{name}: {narrow}");
        assert!(wide.contains("settle 50 mm"), "{name}: {wide}");
        let settle = |t: &str| {
            t.lines().nth(2).map(|l| {
                l.split_whitespace()
                    .nth(if name == "tuned" { 3 } else { 5 })
                    .unwrap_or_default()
                    .to_string()
            })
        };
        assert_ne!(settle(&narrow), settle(&wide), "{name}:\n{narrow}\n{wide}");
    }
}

#[test]
fn a_scene_that_shows_a_limit_says_so_with_its_result() {
    let dir = common::scratch("refusals", "note");
    let o = run_in(&dir, &["run", "paper", "--duration", "0.2", "--no-outputs"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("note: with the paper's gains the law cannot carry"),
        "{text}"
    );
    let o = run_in(
        &dir,
        &[
            "run",
            "paper",
            "--duration",
            "0.2",
            "--no-outputs",
            "--json",
        ],
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["note"].as_str().is_some_and(|n| n.contains("71 mm")),
        "{v}"
    );
    let o = run_in(&dir, &["check", "paper", "--duration", "0"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("note: "));
}

#[test]
fn sweep_help_lists_every_parameter_with_its_unit() {
    let o = run_in(&common::repo(), &["sweep", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    for p in &parallel_npd::sweep::PARAMS {
        let line = help
            .lines()
            .find(|l| l.split_whitespace().next() == Some(p.name));
        let line = line.unwrap_or_else(|| panic!("{} missing from\n{help}", p.name));
        assert!(line.contains(p.unit), "{line}");
        assert_eq!(
            line.contains("(platform robots)"),
            p.platform_only,
            "{line}"
        );
    }
}
