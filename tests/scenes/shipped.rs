//! Every shipped scene validates and runs briefly on both models; bad scene input gets an error
//! that names the place.

use crate::common;
use parallel_npd::robot::{PlatformRobot, Robot};

use parallel_npd::runner::{ModelKind, RunOutcome};
use parallel_npd::scene::{self, SceneError, SceneRobot};
use std::path::Path;

/// Every shipped scene file of either kind (`scenes/` and `scenes/platform/`).
fn shipped() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = ["scenes", "scenes/platform"]
        .iter()
        .flat_map(|d| std::fs::read_dir(d).unwrap().flatten())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    assert!(v.len() >= 25, "expected the shipped scenes, found {v:?}");
    v
}

#[test]
fn every_shipped_scene_checks_and_runs_briefly() {
    for path in shipped() {
        let any = scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        parallel_npd::for_any_scene!(&any, p => runs_briefly(p, &path));
    }
}

/// Runs `p` for 0.2 s on both models: both finish (the zero-torque scene falls into a
/// singularity on both, keeping what it recorded) and agree within 0.5 mm (0.5 mrad).
fn runs_briefly<R: SceneRobot<D>, const D: usize>(p: &scene::Prepared<R, D>, path: &Path) {
    let RunOutcome {
        trace: te,
        stop: ee,
        ..
    } = p.run(ModelKind::Engine, 0.2).unwrap();
    let RunOutcome {
        trace: ta,
        stop: ea,
        ..
    } = p.run(ModelKind::Analytic, 0.2).unwrap();
    if path.ends_with("baseline_zero_torque.toml") {
        assert!(
            !ee.is_finished() && !ea.is_finished(),
            "zero torque must end at a singularity"
        );
        assert!(te.samples.len() > 5 && ta.samples.len() > 5);
        return;
    }
    assert!(
        ee.is_finished() && ea.is_finished(),
        "{}: {ee:?} {ea:?}",
        path.display()
    );
    assert!(te.samples.len() > 10 && ta.samples.len() > 10);
    let a = parallel_npd::verify::compare_traces(&te, &ta);
    assert!(
        a.max_dx_m < 0.5e-3,
        "{}: engine and analytic differ by {} m",
        path.display(),
        a.max_dx_m
    );
}

#[test]
fn the_paper_scene_uses_the_papers_numbers() {
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/paper.toml")).unwrap();
    let (g, net, _) = p.neural_gains().unwrap().unwrap();
    assert_eq!(g.kp[(0, 0)], 15.0);
    assert_eq!(g.kd[(0, 0)], 0.5);
    assert_eq!(g.kv[(0, 0)], 0.2);
    assert_eq!((g.kappa1, g.kappa2, g.mu), (0.1, 0.3, 0.001));
    assert_eq!(net.neurons(), 8);
    assert_eq!(p.x0(), nalgebra::Vector2::new(0.147, 0.218));
    assert!(p.warnings().is_empty());
}

fn err(text: &str) -> SceneError {
    scene::parse_as::<Robot, 2>(text, "test.toml").unwrap_err()
}

fn paper_with(from: &str, to: &str) -> String {
    let s = std::fs::read_to_string("scenes/paper.toml").unwrap();
    assert!(s.contains(from), "{from}");
    s.replacen(from, to, 1)
}

#[test]
fn syntax_and_type_errors_give_file_line_and_column() {
    let text = paper_with("kp = 15.0", "kp = \"fifteen\"");
    match err(&text) {
        SceneError::Syntax {
            file,
            line,
            col,
            reason,
        } => {
            assert_eq!(file, "test.toml");
            // At the value, with the field's path and what was expected.
            let at = text.lines().nth(line - 1).unwrap();
            assert!(
                at[col - 1..].starts_with("\"fifteen\""),
                "{at} at column {col}"
            );
            assert_eq!(
                reason,
                "controller.kp: expected a number or a list of numbers, found the string \"fifteen\""
            );
        }
        e => panic!("{e}"),
    }
    let e = err(&paper_with("x = [0.147, 0.218]", "x = [0.147]")).to_string();
    assert_eq!(
        e,
        "`initial.x`: a point robot's task coordinates are 2 values [x, y] (m, m), got 1"
    );
    match err(&paper_with("neurons = 8", "neurons = \"eight\"")) {
        SceneError::Syntax { reason, .. } => {
            assert!(
                reason.starts_with("controller.network.neurons: expected a whole number"),
                "{reason}"
            );
        }
        e => panic!("{e}"),
    }
    match err(&paper_with("mu = 0.001", "mu = 0.001\nmuu = 3")) {
        SceneError::Syntax { reason, line, .. } => {
            assert!(reason.contains("muu"), "{reason}");
            assert!(line > 10);
        }
        e => panic!("{e}"),
    }
    assert!(matches!(err(""), SceneError::Syntax { .. }));
    assert!(matches!(err("\u{0}\u{1}junk"), SceneError::Syntax { .. }));
}

#[test]
fn semantic_errors_name_the_field_and_the_reason() {
    let cases = [
        (
            paper_with("x = [0.147, 0.218]", "x = [0.5, 0.5]"),
            "initial.x",
            "unreachable",
        ),
        (
            paper_with("x = [0.1, 0.24]", "x = [0.9, 0.24]"),
            "target.x",
            "unreachable",
        ),
        (
            paper_with("kp = 15.0", "kp = -15.0"),
            "controller.kp",
            "positive",
        ),
        (
            paper_with("kd = 0.5", "kd = [0.5, 0.5]"),
            "controller.kd",
            "3 entries",
        ),
        (
            paper_with("control_period = 0.001", "control_period = 0.0015"),
            "simulation.control_period",
            "multiple",
        ),
        (
            paper_with("dt = 0.001", "dt = -0.001"),
            "simulation.dt",
            "> 0",
        ),
        (
            paper_with("preset = \"paper\"", "preset = \"hexapod\""),
            "robot.preset",
            "unknown preset",
        ),
        (
            paper_with("law = \"neural_pd\"", "law = \"bogus\""),
            "controller.law",
            "`bogus` is not a law: expected one of neural_pd, pd_gravity",
        ),
        (
            paper_with("mu = 0.001", "mu = nan"),
            "controller.mu",
            "finite",
        ),
    ];
    for (text, path, reason) in cases {
        match err(&text) {
            SceneError::Field { path: p, reason: r } => {
                assert_eq!(p, path, "{r}");
                assert!(r.contains(reason), "{path}: {r}");
            }
            e => panic!("{path}: {e}"),
        }
    }
}

#[test]
fn a_mu_that_violates_eq_21_is_a_warning() {
    let p = scene::parse_as::<Robot, 2>(&paper_with("mu = 0.001", "mu = 5.0"), "t.toml").unwrap();
    assert!(
        p.warnings().iter().any(|w| w.contains("eq. (21)")),
        "{:?}",
        p.warnings()
    );
}

/// The schedule scene run past both of its switches: the engine follows the analytic model
/// through each set point change, and each set point is reached in turn.
#[test]
fn a_schedule_is_followed_past_its_switch_times_on_both_models() {
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/schedule.toml")).unwrap();
    let RunOutcome {
        trace: te,
        stop: ee,
        ..
    } = p.run(ModelKind::Engine, 10.0).unwrap();
    let RunOutcome {
        trace: ta,
        stop: ea,
        ..
    } = p.run(ModelKind::Analytic, 10.0).unwrap();
    assert!(ee.is_finished() && ea.is_finished());
    let a = parallel_npd::verify::compare_traces(&te, &ta);
    assert_eq!(a.samples, 1001);
    eprintln!("schedule: {}", serde_json::to_string(&a).unwrap());
    // The 5 cm jumps of X_d with Kp = 400 are violent: the engine lags the model by ~0.17 mm
    // right after each switch and catches up.
    common::assert_band("schedule: max |dX| (m)", a.max_dx_m, SCHEDULE_DX, 3.0);
    for (t, x_d) in [
        (3.99, [0.1, 0.24]),
        (7.99, [0.15, 0.25]),
        (10.0, [0.12, 0.2]),
    ] {
        for trace in [&te, &ta] {
            let s = trace
                .samples
                .iter()
                .find(|s| (s.t - t).abs() < 5e-3)
                .unwrap();
            assert_eq!(
                s.x_d,
                nalgebra::Vector2::from(x_d),
                "{} at {t} s",
                trace.model
            );
            assert!(
                s.error_norm() < 2e-3,
                "{} at {t} s: {} m",
                trace.model,
                s.error_norm()
            );
        }
    }
}
const SCHEDULE_DX: f64 = 1.7e-4;

#[test]
fn the_scene_selects_continuous_or_held_control_on_the_analytic_model() {
    continuous_or_held::<Robot, 2>("scenes/tuned.toml");
    continuous_or_held::<PlatformRobot, 3>("scenes/platform/four_rrr_step.toml");
}

/// `control = "zoh"` is the default; `continuous` evaluates the law at every RK4 stage and so
/// moves the robot differently; a word that is neither is refused.
fn continuous_or_held<R: SceneRobot<D>, const D: usize>(file: &str) {
    let text = std::fs::read_to_string(file).unwrap();
    let continuous = text.replace("[simulation]", "[simulation]\ncontrol = \"continuous\"");
    let held = text.replace("[simulation]", "[simulation]\ncontrol = \"zoh\"");
    let run = |t: &str| {
        scene::parse_as::<R, D>(t, file)
            .unwrap()
            .run(ModelKind::Analytic, 1.0)
            .unwrap()
            .trace
    };
    let (c, z, default) = (run(&continuous), run(&held), run(&text));
    assert_eq!(z.samples, default.samples, "{file}: zoh is the default");
    let d = parallel_npd::verify::compare_traces(&c, &z);
    assert!(
        d.max_dx_m > 1e-8,
        "{file}: the modes must differ ({} m)",
        d.max_dx_m
    );
    let bad = text.replace("[simulation]", "[simulation]\ncontrol = \"sometimes\"");
    assert!(scene::parse_as::<R, D>(&bad, file).is_err());
}

/// Every `.toml` under `dir` (recursively), as repository paths.
fn toml_files(dir: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![std::path::PathBuf::from(dir)];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p.display().to_string().replace('\\', "/"));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_scene_sweep_and_suite_file_is_shipped_as_it_is_on_disk() {
    use parallel_npd::scene::Shipped;
    let mut files = toml_files("scenes");
    files.extend(toml_files("sweeps"));
    files.sort();
    let mut shipped: Vec<String> = Shipped::all()
        .iter()
        .map(|s| s.path().to_string())
        .collect();
    shipped.sort();
    assert_eq!(
        files, shipped,
        "the shipped list in src/scene/catalog.rs is out of date"
    );
    for s in Shipped::all() {
        assert_eq!(
            s.text(),
            std::fs::read_to_string(s.path()).unwrap(),
            "{}",
            s.path()
        );
        assert!(!s.description().is_empty(), "{}: no description", s.path());
    }
}

#[test]
fn a_name_resolves_to_the_shipped_file_and_a_path_wins_over_a_name() {
    use parallel_npd::scene::{Kind, Source};
    let by_name = Source::resolve("tuned", Kind::Scene).unwrap();
    assert!(matches!(by_name, Source::Shipped(s) if s.path() == "scenes/tuned.toml"));
    // A name both a scene and a sweep have means the one of the kind asked for.
    let sweep = Source::resolve("camera", Kind::Sweep).unwrap();
    assert!(matches!(sweep, Source::Shipped(s) if s.path() == "sweeps/camera.toml"));
    // The repository path names a shipped file from anywhere; here it exists on disk: the
    // file wins.
    let file = Source::resolve("scenes/tuned.toml", Kind::Scene).unwrap();
    assert!(matches!(file, Source::File(_)), "{file:?}");
    let e = Source::resolve("no_such_scene", Kind::Scene).unwrap_err();
    assert!(
        e.to_string()
            .contains("no shipped scene of that name (shipped: baseline_augmented_pd"),
        "{e}"
    );
    assert!(
        Source::resolve("gains", Kind::Scene).is_err(),
        "a sweep is not a scene"
    );
    // A shipped scene prepares exactly like its file.
    let a = scene::open_as::<Robot, 2>(&by_name).unwrap();
    let b = scene::load_as::<Robot, 2>(Path::new("scenes/tuned.toml")).unwrap();
    assert_eq!(a.scene(), b.scene());
    assert_eq!(a.text(), b.text());
}

#[test]
fn a_shipped_sweep_and_suite_read_their_scenes_from_the_shipped_set() {
    use parallel_npd::scene::{Kind, Source};
    let sweep = Source::resolve("kinematic_uncertainty", Kind::Sweep).unwrap();
    // `scene = "../scenes/tuned.toml"` from `sweeps/`.
    let base = sweep.beside("../scenes/tuned.toml").unwrap();
    assert!(matches!(base, Source::Shipped(s) if s.path() == "scenes/tuned.toml"));
    assert!(sweep.beside("../../etc/passwd").is_err());
    assert!(sweep.beside("missing.toml").is_err());
    let key = sweep.key();
    assert_eq!(key, "shipped:sweeps/kinematic_uncertainty.toml");
    assert_eq!(Source::from_key(&key), sweep);
    let suite = Source::resolve("suite", Kind::Suite).unwrap();
    let robot = suite.beside("../tuned.toml").unwrap();
    assert!(matches!(robot, Source::Shipped(s) if s.path() == "scenes/tuned.toml"));
}

#[test]
fn a_list_longer_or_shorter_than_its_field_is_refused_not_cut() {
    for file in ["scenes/tuned.toml", "scenes/platform/four_rrr.toml"] {
        let text = std::fs::read_to_string(file).unwrap();
        let with = |extra: &str| format!("{text}\n{extra}\n");
        // The line in `[robot]`, in place of the scene's own of that key if it has one.
        let in_robot = |line: &str| {
            let key = format!("{} =", line.split(' ').next().unwrap_or_default());
            match text.lines().find(|l| l.starts_with(&key)) {
                Some(own) => text.replacen(own, line, 1),
                None => text.replacen("[robot]\n", &format!("[robot]\n{line}\n"), 1),
            }
        };
        for (scene, says) in [
            (in_robot("gravity = [0.0, -9.8, 1.0]"), "robot.gravity"),
            (in_robot("gravity = [0.0]"), "robot.gravity"),
            (
                in_robot("base_pose = { translation = [0.1, 0.2, 0.3], angle = 0.0 }"),
                "robot.base_pose.translation",
            ),
            (
                with(
                    "[[disturbance]]\nkind = \"force\"\nstart = 0.1\nforce = [1.0, 0.0, 0.0, 0.0]",
                ),
                "disturbance[0].force",
            ),
        ] {
            let e = scene::parse(&scene, "test.toml")
                .err()
                .map(|e| e.to_string());
            let e = e.unwrap_or_default();
            assert!(
                e.contains(says) && e.contains("exactly 2 numbers"),
                "{file}: {e}"
            );
        }
    }
}
