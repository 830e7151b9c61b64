//! Disturbances on both models: a force pulse and a force step on the end effector, a payload
//! picked up mid-run. Each moves the robot, and the engine and the analytic model agree on it
//! within the bands of the existing agreement cases.

use parallel_npd::robot::Robot;
use crate::common;

use parallel_npd::runner::Trace;
use parallel_npd::scene::{self, Prepared};

fn scene_with(file: &str, extra: &str) -> Result<Prepared, scene::SceneError> {
    let path = format!("{}/scenes/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).unwrap() + "\n" + extra;
    scene::parse_as::<Robot, 2>(&text, file)
}

use common::max_dx;
use parallel_npd::runner::{ModelKind, RunOutcome};

/// The response to the disturbance on each model (disturbed minus undisturbed run), over
/// `duration` s: (largest difference between the engine's and the analytic model's response,
/// largest analytic response). Comparing responses keeps the approach, where the two models
/// differ most (7.3e-5 m for PD + gravity, 1.4e-4 m for the neural PD here), out of it.
fn measure(file: &str, extra: &str, duration: f64) -> (f64, f64) {
    let run = |extra: &str| {
        let p = scene_with(file, extra).unwrap();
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
    let response = |d: &Trace, c: &Trace| -> Vec<[f64; 2]> {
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

fn within(measured: f64, value: f64) -> bool {
    (measured / 3.0..3.0 * measured).contains(&value)
}

const PULSE: &str =
    "[[disturbance]]\nkind = \"force\"\nstart = 1.0\nduration = 0.05\nforce = [3.0, 0.0]\n";
const STEP: &str = "[[disturbance]]\nkind = \"force\"\nstart = 1.0\nforce = [0.0, -2.0]\n";
const PICK: &str = "[[disturbance]]\nkind = \"payload\"\nstart = 1.0\nmass = 0.3\n";

#[test]
fn a_force_pulse_on_both_models() {
    let (agree, moved) = measure("baseline_pd_gravity_tuned.toml", PULSE, 2.0);
    eprintln!("pulse: engine - analytic {agree:e} m, pushed {moved:e} m");
    assert!(within(AGREE_PULSE, agree), "{agree}");
    assert!(within(MOVED_PULSE, moved), "{moved}");
}

#[test]
fn a_force_step_on_both_models() {
    let (agree, moved) = measure("baseline_pd_gravity_tuned.toml", STEP, 2.0);
    eprintln!("step: engine - analytic {agree:e} m, pushed {moved:e} m");
    assert!(within(AGREE_STEP, agree), "{agree}");
    // PD + gravity holds a 2 N step with Kp = 400 N/m: a 5 mm offset.
    assert!(within(MOVED_STEP, moved), "{moved}");
}

#[test]
fn a_payload_picked_up_on_both_models() {
    let (agree, moved) = measure("tuned.toml", PICK, 4.0);
    eprintln!("payload: engine - analytic {agree:e} m, sagged {moved:e} m");
    assert!(within(AGREE_PICK, agree), "{agree}");
    assert!(within(MOVED_PICK, moved), "{moved}");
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
        let err = scene_with("tuned.toml", extra).unwrap_err().to_string();
        assert!(err.contains(needle), "{err}");
    }
}

// Measured here (`cargo test --release --test disturbances -- --nocapture`).
const AGREE_PULSE: f64 = 9.8e-6;
const MOVED_PULSE: f64 = 1.59e-3;
const AGREE_STEP: f64 = 7.5e-6;
const MOVED_STEP: f64 = 4.95e-3;
const AGREE_PICK: f64 = 1.42e-5;
const MOVED_PICK: f64 = 6.76e-4;
