//! Redundancy: the internal-force part of the torque (its null-space component of S^T) is
//! reported, and a constant null-space preload strains the loops without moving the end
//! effector, on both models.

use crate::common;

use parallel_npd::runner::Trace;
use parallel_npd::scene::{self, Prepared};

fn scene_with(extra: &str, duration: f64) -> Prepared {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/baseline_pd_gravity_tuned.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let text = text
        .replace("kd = 0.5\n", &format!("kd = 0.5\n{extra}\n"))
        .replace("duration = 10.0", &format!("duration = {duration}"));
    scene::parse(&text, "test.toml").unwrap()
}

use common::max_dx;
use parallel_npd::runner::ModelKind;

/// The smallest and largest internal force after the first control sample.
fn internal_range(t: &Trace) -> (f64, f64) {
    t.samples
        .iter()
        .skip(1)
        .fold((f64::INFINITY, 0.0), |(lo, hi), s| {
            (lo.min(s.internal_force), hi.max(s.internal_force))
        })
}

#[test]
fn a_preload_moves_nothing_and_is_the_internal_force_on_the_analytic_model() {
    let with = |extra: &str, sampling: &str| {
        let mut p = scene_with(extra, 2.0);
        if sampling == "continuous" {
            let mut s = p.scene().clone();
            s.simulation.control = parallel_npd::runner::ControlSampling::Continuous;
            p = parallel_npd::scene::Prepared::new(s).unwrap();
        }
        p.run(ModelKind::Analytic, 2.0).unwrap().trace
    };
    let plain = with("", "continuous");
    let loaded = with("preload = 0.5", "continuous");
    // PD + gravity commands the minimum-norm torque: no internal part of its own.
    let (_, hi) = internal_range(&plain);
    assert!(hi < 1e-12, "{hi}");
    let (lo, hi) = internal_range(&loaded);
    assert!(
        (lo - 0.5).abs() < 1e-12 && (hi - 0.5).abs() < 1e-12,
        "{lo} {hi}"
    );
    // eq. (8) sees only S^T tau: with the law evaluated at every RK4 stage the paths agree to
    // round-off.
    let d = max_dx(&plain, &loaded);
    assert!(d < 1e-12, "{d}");
    // Held over each step (zero-order hold), the preload is exact only at the sample instant:
    // the path moves by a first-order amount (measured 5.0e-6 m over 2 s).
    let d = max_dx(&with("", "zoh"), &with("preload = 0.5", "zoh"));
    assert!((1.7e-6..1.5e-5).contains(&d), "{d}");
}

#[test]
fn a_preload_moves_nothing_and_is_the_internal_force_on_the_engine() {
    let plain = scene_with("", 2.0)
        .run(ModelKind::Engine, 2.0)
        .unwrap()
        .trace;
    let loaded = scene_with("preload = 0.5", 2.0)
        .run(ModelKind::Engine, 2.0)
        .unwrap()
        .trace;
    // The engine's measured joint rates are not exactly S X' (its loops close to solver
    // tolerance), so the damping term has an internal part of its own, about 1e-3 N m.
    let (_, own) = internal_range(&plain);
    assert!(own < 3e-3, "{own}");
    let (lo, hi) = internal_range(&loaded);
    assert!(
        (lo - 0.5).abs() < 3e-3 && (hi - 0.5).abs() < 3e-3,
        "{lo} {hi}"
    );
    let d = max_dx(&plain, &loaded);
    // As on the analytic model with the torque held over each step (measured 3.8e-6 m).
    assert!((1.3e-6..1.2e-5).contains(&d), "{d}");
}

#[test]
fn a_robot_without_redundancy_has_no_preload() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/five_bar.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replacen("[controller]\n", "[controller]\npreload = 0.5\n", 1);
    let err = scene::parse(&text, "five_bar.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`controller.preload`: a robot with 2 branches has no internal forces"),
        "{err}"
    );
}
