//! Disturbances on both models, on every kind of robot from one body (the paper robot under
//! PD + gravity and the neural PD; the 3-RRR platform under its neural PD): a force pulse and a
//! force step on the end effector (the platform's origin), a payload picked up mid-run. Each
//! moves the robot, and the engine and the analytic model agree on it within the bands of the
//! agreement cases.

use crate::common;
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::Trace;
use parallel_npd::scene::{self, Prepared, SceneRobot};

fn scene_with<R: SceneRobot<D>, const D: usize>(
    file: &str,
    extra: &str,
) -> Result<Prepared<R, D>, scene::SceneError> {
    let path = format!("{}/scenes/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).unwrap() + "\n" + extra;
    scene::parse_as::<R, D>(&text, file)
}

use common::max_dx;
use parallel_npd::runner::{ModelKind, RunOutcome};

/// The response to the disturbance on each model (disturbed minus undisturbed run), over
/// `duration` s: (largest difference between the engine's and the analytic model's response,
/// largest analytic response). Comparing responses keeps the approach, where the two models
/// differ most (7.3e-5 m for PD + gravity, 1.4e-4 m for the neural PD here), out of it.
fn measure<R: SceneRobot<D>, const D: usize>(file: &str, extra: &str, duration: f64) -> (f64, f64) {
    let run = |extra: &str| {
        let p = scene_with::<R, D>(file, extra).unwrap();
        let RunOutcome {
            trace: e, stop: fe, ..
        } = p.run(ModelKind::Engine, duration).unwrap();
        let RunOutcome {
            trace: a, stop: fa, ..
        } = p.run(ModelKind::Analytic, duration).unwrap();
        assert!(fe.is_finished() && fa.is_finished(), "{fe:?} {fa:?}");
        (e, a)
    };
    let ((e, a), (e0, a0)) = (run(extra), run(""));
    let response = |d: &Trace<D>, c: &Trace<D>| -> Vec<[f64; 2]> {
        d.samples
            .iter()
            .zip(&c.samples)
            .map(|(p, q)| [p.x[0] - q.x[0], p.x[1] - q.x[1]])
            .collect()
    };
    let (re, ra) = (response(&e, &e0), response(&a, &a0));
    let agree = re
        .iter()
        .zip(&ra)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max);
    (agree, max_dx(&a, &a0))
}

const PULSE: &str =
    "[[disturbance]]\nkind = \"force\"\nstart = 1.0\nduration = 0.05\nforce = [3.0, 0.0]\n";
const STEP: &str = "[[disturbance]]\nkind = \"force\"\nstart = 1.0\nforce = [0.0, -2.0]\n";
const PICK: &str = "[[disturbance]]\nkind = \"payload\"\nstart = 1.0\nmass = 0.3\n";

/// The response to `extra` on the paper robot (the scene `point`) and on the 3-RRR under its
/// neural PD, each against its measured `(agreement, response)`, m.
fn check(what: &str, (point, extra, duration): (&str, &str, f64), measured: [(f64, f64); 2]) {
    let got = [
        measure::<Robot, 2>(point, extra, duration),
        measure::<PlatformRobot, 3>("platform/three_rrr_step.toml", extra, duration),
    ];
    for ((agree, moved), (want_agree, want_moved)) in got.into_iter().zip(measured) {
        common::assert_band(
            &format!("{what}: engine - analytic (m)"),
            agree,
            want_agree,
            3.0,
        );
        common::assert_band(&format!("{what}: response (m)"), moved, want_moved, 3.0);
    }
}

#[test]
fn a_force_pulse_on_both_models() {
    check(
        "pulse",
        ("baseline_pd_gravity_tuned.toml", PULSE, 2.0),
        [(9.8e-6, 1.59e-3), (1.08e-5, 5.3e-5)],
    );
}

#[test]
fn a_force_step_on_both_models() {
    // PD + gravity holds a 2 N step with Kp = 400 N/m: a 5 mm offset.
    check(
        "step",
        ("baseline_pd_gravity_tuned.toml", STEP, 2.0),
        [(7.5e-6, 4.95e-3), (1.12e-5, 5.7e-5)],
    );
}

#[test]
fn a_payload_picked_up_on_both_models() {
    check(
        "payload",
        ("tuned.toml", PICK, 4.0),
        [(1.42e-5, 6.76e-4), (1.09e-5, 9.0e-5)],
    );
}

#[test]
fn bad_disturbances_name_the_field() {
    let cases = [
        (
            "[[disturbance]]\nkind = \"force\"\nstart = 1.0\n",
            "`disturbance[0].force`: missing",
        ),
        (
            "[[disturbance]]\nkind = \"payload\"\nstart = 1.0\nmass = -1.0\n",
            "`disturbance[0].mass`: must be finite and > 0, got -1",
        ),
        (
            "[[disturbance]]\nkind = \"force\"\nstart = -1.0\nforce = [1.0, 0.0]\n",
            "`disturbance[0].start`: must be finite and >= 0",
        ),
        (
            "[[disturbance]]\nkind = \"force\"\nstart = 1.0\nduration = 0.0\nforce = [1.0, 0.0]\n",
            "`disturbance[0].duration`: must be finite and > 0",
        ),
    ];
    for (extra, needle) in cases {
        let err = scene_with::<Robot, 2>("tuned.toml", extra)
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{err}");
        let err = scene_with::<PlatformRobot, 3>("platform/four_rrr.toml", extra)
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{err}");
    }
}
