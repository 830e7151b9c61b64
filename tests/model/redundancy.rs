//! Redundancy, on every kind of robot from one body (the paper robot and the 4-RRR platform
//! under PD + gravity): the internal-force part of the torque (its null-space
//! component of S^T) is reported, and a constant null-space preload strains the loops without
//! moving the end effector, on both models; a robot without redundancy has no preload.

use crate::common::{self, max_dx};
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::{ControlSampling, ModelKind, Trace};
use parallel_npd::scene::{self, Prepared, SceneRobot};

const POINT: &str = "scenes/baseline_pd_gravity_tuned.toml";
const PLATFORM: &str = "scenes/platform/four_rrr.toml";

/// The scene at `path` with `extra` added to its controller, sampled `sampling`; a neural PD
/// becomes PD + gravity with its `Kp` and `Kd` (the neural PD's weights have an internal part
/// of their own).
fn scene_with<R: SceneRobot<D>, const D: usize>(
    path: &str,
    extra: &str,
    sampling: ControlSampling,
) -> Prepared<R, D> {
    let text = std::fs::read_to_string(path).unwrap();
    let text: String = text
        .replacen("[controller]\n", &format!("[controller]\n{extra}\n"), 1)
        .replace("law = \"neural_pd\"", "law = \"pd_gravity\"")
        .lines()
        .filter(|l| {
            !["kv", "kappa", "mu ", "network"]
                .iter()
                .any(|k| l.starts_with(k))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let p = scene::parse_as::<R, D>(&text, "test.toml").unwrap();
    let mut s = p.scene().clone();
    s.simulation.control = sampling;
    Prepared::new(s).unwrap()
}

/// The smallest and largest internal force after the first control sample.
fn internal_range<const D: usize>(t: &Trace<D>) -> (f64, f64) {
    t.samples
        .iter()
        .skip(1)
        .fold((f64::INFINITY, 0.0), |(lo, hi), s| {
            (lo.min(s.internal_force), hi.max(s.internal_force))
        })
}

/// Runs of 2 s without and with a preload of 0.5 N m on `model`, sampled `sampling`.
fn plain_and_loaded<R: SceneRobot<D>, const D: usize>(
    path: &str,
    model: ModelKind,
    sampling: ControlSampling,
) -> (Trace<D>, Trace<D>) {
    let run = |extra| {
        scene_with::<R, D>(path, extra, sampling)
            .run(model, 2.0)
            .unwrap()
            .trace
    };
    (run(""), run("preload = 0.5"))
}

/// On the analytic model: the law alone has no internal part, the preload is exactly 0.5 N m,
/// the path moves by nothing with the law evaluated at every RK4 stage and by a first-order
/// amount (returned, m) with the torque held over each step.
fn check_analytic<R: SceneRobot<D>, const D: usize>(path: &str) -> f64 {
    let (plain, loaded) =
        plain_and_loaded::<R, D>(path, ModelKind::Analytic, ControlSampling::Continuous);
    // PD + gravity commands the minimum-norm torque: no internal part of its own.
    let (_, hi) = internal_range(&plain);
    assert!(hi < 1e-12, "{path}: {hi}");
    let (lo, hi) = internal_range(&loaded);
    assert!(
        (lo - 0.5).abs() < 1e-12 && (hi - 0.5).abs() < 1e-12,
        "{path}: {lo} {hi}"
    );
    // eq. (8) sees only S^T tau: the paths agree to round-off.
    let d = max_dx(&plain, &loaded);
    assert!(d < 1e-12, "{path}: {d}");
    let (plain, loaded) = plain_and_loaded::<R, D>(path, ModelKind::Analytic, ControlSampling::Zoh);
    max_dx(&plain, &loaded)
}

#[test]
fn a_preload_moves_nothing_and_is_the_internal_force_on_the_analytic_model() {
    // Held over each step, the preload is exact only at the sample instant: measured 5.0e-6 m
    // (point) and 5.9e-7 m (4-RRR) over 2 s.
    common::assert_band("point", check_analytic::<Robot, 2>(POINT), 5.0e-6, 3.0);
    common::assert_band(
        "4-RRR",
        check_analytic::<PlatformRobot, 3>(PLATFORM),
        5.9e-7,
        3.0,
    );
}

/// On the engine: the law's own internal part (below `own`, N m), the preload to within it,
/// and how far the path moves (returned, m).
fn check_engine<R: SceneRobot<D>, const D: usize>(path: &str, own: f64) -> f64 {
    let (plain, loaded) = plain_and_loaded::<R, D>(path, ModelKind::Engine, ControlSampling::Zoh);
    // The engine's measured joint rates are not exactly S X' (its loops close to solver
    // tolerance), so the damping term has an internal part of its own.
    let (_, seen) = internal_range(&plain);
    assert!(seen < own, "{path}: {seen}");
    let (lo, hi) = internal_range(&loaded);
    assert!(
        (lo - 0.5).abs() < own && (hi - 0.5).abs() < own,
        "{path}: {lo} {hi}"
    );
    max_dx(&plain, &loaded)
}

#[test]
fn a_preload_moves_nothing_and_is_the_internal_force_on_the_engine() {
    // As on the analytic model with the torque held over each step: measured 3.8e-6 m (point)
    // and 6.1e-7 m (4-RRR).
    common::assert_band("point", check_engine::<Robot, 2>(POINT, 3e-3), 3.8e-6, 3.0);
    common::assert_band(
        "4-RRR",
        check_engine::<PlatformRobot, 3>(PLATFORM, 3e-3),
        6.1e-7,
        3.0,
    );
}

#[test]
fn a_robot_without_redundancy_has_no_preload() {
    for (path, n) in [
        ("scenes/five_bar.toml", 2),
        ("scenes/platform/three_rrr.toml", 3),
    ] {
        let text = std::fs::read_to_string(path).unwrap();
        let text = text.replacen("[controller]\n", "[controller]\npreload = 0.5\n", 1);
        let err = scene::parse(&text, "test.toml").unwrap_err().to_string();
        assert!(
            err.contains(&format!(
                "`controller.preload`: a robot with {n} branches and {n} task coordinates has no \
                 internal forces"
            )),
            "{path}: {err}"
        );
    }
}
