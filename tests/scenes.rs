//! Every shipped scene validates and runs briefly on both models; bad scene input gets an error
//! that names the place.

use parallel_npd::scene::{self, SceneError};
use std::path::Path;

fn shipped() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir("scenes")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    assert!(v.len() >= 10, "expected the shipped scenes, found {v:?}");
    v
}

#[test]
fn every_shipped_scene_checks_and_runs_briefly() {
    for path in shipped() {
        let p = scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (te, ee) = p.run_engine(0.2).unwrap();
        let (ta, ea) = p.run_analytic(0.2).unwrap();
        if path.ends_with("baseline_zero_torque.toml") {
            // Falls: both runs stop with a diagnostic near 0.1 s and keep what they recorded.
            assert!(
                ee.is_some() && ea.is_some(),
                "zero torque must end at a singularity"
            );
            assert!(te.samples.len() > 5 && ta.samples.len() > 5);
            continue;
        }
        assert!(
            ee.is_none() && ea.is_none(),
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
}

#[test]
fn the_paper_scene_uses_the_papers_numbers() {
    let p = scene::load(Path::new("scenes/paper.toml")).unwrap();
    let (g, net, _) = p.neural_gains().unwrap().unwrap();
    assert_eq!(g.kp[(0, 0)], 15.0);
    assert_eq!(g.kd[(0, 0)], 0.5);
    assert_eq!(g.kv[(0, 0)], 0.2);
    assert_eq!((g.kappa1, g.kappa2, g.mu), (0.1, 0.3, 0.001));
    assert_eq!(net.neurons(), 8);
    assert_eq!(p.x0, nalgebra::Vector2::new(0.147, 0.218));
    assert!(p.warnings.is_empty());
}

fn err(text: &str) -> SceneError {
    scene::parse(text, "test.toml").unwrap_err()
}

fn paper_with(from: &str, to: &str) -> String {
    let s = std::fs::read_to_string("scenes/paper.toml").unwrap();
    assert!(s.contains(from), "{from}");
    s.replacen(from, to, 1)
}

#[test]
fn syntax_and_type_errors_give_file_line_and_column() {
    match err(&paper_with("kp = 15.0", "kp = \"fifteen\"")) {
        SceneError::Syntax { file, line, .. } => {
            assert_eq!(file, "test.toml");
            assert!(line > 10);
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
    let p = scene::parse(&paper_with("mu = 0.001", "mu = 5.0"), "t.toml").unwrap();
    assert!(
        p.warnings.iter().any(|w| w.contains("eq. (21)")),
        "{:?}",
        p.warnings
    );
}
