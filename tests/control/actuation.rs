//! Drives between command and joint: the lag's step response and the rate limit against their
//! closed forms, Remark 6's inner damping loop (a no-op when the law runs every step; engine
//! and analytic model agreeing when it runs slower), bad settings named.

use crate::common;

use nalgebra::Vector2;
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, DriveModel, Observation, StaticLaw, Target,
};
use parallel_npd::robot::Robot;
use parallel_npd::runner::{ModelKind, RunOutcome};
use parallel_npd::scene;

/// 0 N m before `t = 0.1` s, then 1 N m on every actuator.
struct StepCommand;
impl StaticLaw for StepCommand {
    fn actuators(&self) -> usize {
        3
    }
    fn torque(&self, obs: &Observation, tau: &mut [f64]) -> Result<(), ControlError> {
        tau.iter_mut()
            .for_each(|t| *t = if obs.t < 0.1 { 0.0 } else { 1.0 });
        Ok(())
    }
}

/// The applied torque of actuator 1 at every 1 ms step over 0.3 s.
fn applied(actuation: DriveModel) -> Vec<(f64, f64)> {
    let robot = Robot::paper();
    let x = Vector2::new(0.147, 0.218);
    let target = Target::fixed(x).unwrap();
    let mut control = ControlLoop::new(Controller::fixed(StepCommand), target.clone(), None)
        .unwrap()
        .with_actuation(actuation)
        .unwrap();
    (0..300)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let obs = Observation::of(&robot, t, x, Vector2::zeros(), &target).unwrap();
            control.sample(&obs).unwrap();
            (t, control.actuate(None, 1e-3)[0])
        })
        .collect()
}

#[test]
fn the_lag_follows_a_step_as_1_minus_exp() {
    let lag = 0.02;
    for (t, tau) in applied(DriveModel::new(Some(lag), None, None).unwrap()) {
        // The applied torque over the step from t: k steps after the command changed.
        let expected = if t < 0.1 - 1e-12 {
            0.0
        } else {
            let k = ((t - 0.1) / 1e-3).round() + 1.0;
            1.0 - (-k * 1e-3 / lag).exp()
        };
        assert!(
            (tau - expected).abs() < 1e-12,
            "t = {t}: {tau} vs {expected}"
        );
    }
}

#[test]
fn the_rate_limit_turns_a_step_into_a_ramp() {
    let rate = 20.0; // N m/s: 1 N m takes 50 ms
    for (t, tau) in applied(DriveModel::new(None, Some(rate), None).unwrap()) {
        let k = ((t - 0.1) / 1e-3).round() + 1.0;
        let expected = if t < 0.1 - 1e-12 {
            0.0
        } else {
            (rate * k * 1e-3).min(1.0)
        };
        assert!(
            (tau - expected).abs() < 1e-12,
            "t = {t}: {tau} vs {expected}"
        );
    }
}

fn tuned_with(extra: &str, period: f64) -> Result<scene::Prepared, scene::SceneError> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/tuned.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replace(
        "control_period = 0.001",
        &format!("control_period = {period}"),
    );
    scene::parse_as::<Robot, 2>(&(text + "\n" + extra), "tuned.toml")
}

const INNER: &str = "[actuation]\ninner_damping = true\n";

#[test]
fn inner_damping_changes_nothing_when_the_law_runs_every_step() {
    let plain = tuned_with("", 0.001).unwrap();
    let inner = tuned_with(INNER, 0.001).unwrap();
    for (a, b) in [
        (
            plain.run(ModelKind::Analytic, 0.5).unwrap().trace,
            inner.run(ModelKind::Analytic, 0.5).unwrap().trace,
        ),
        (
            plain.run(ModelKind::Engine, 0.5).unwrap().trace,
            inner.run(ModelKind::Engine, 0.5).unwrap().trace,
        ),
    ] {
        for (p, q) in a.samples.iter().zip(&b.samples) {
            assert_eq!((p.x, &p.tau), (q.x, &q.tau));
        }
    }
}

#[test]
fn remark_6_inner_damping_at_a_slow_control_period_on_both_models() {
    // The law at 100 Hz, the damping in the drive at 1 kHz.
    let p = tuned_with(INNER, 0.01).unwrap();
    let RunOutcome {
        trace: e, stop: fe, ..
    } = p.run(ModelKind::Engine, 3.0).unwrap();
    let RunOutcome {
        trace: a, stop: fa, ..
    } = p.run(ModelKind::Analytic, 3.0).unwrap();
    assert!(fe.is_finished() && fa.is_finished(), "{fe:?} {fa:?}");
    let d = common::max_dx(&e, &a);
    let last = a.samples.last().unwrap().error_norm();
    eprintln!("inner damping at 100 Hz: engine - analytic {d:e} m, final error {last:e} m");
    assert!((AGREE / 3.0..3.0 * AGREE).contains(&d), "{d}");
    assert!(last < 1e-3, "{last}");
}

/// Measured here (`cargo test --release --test control -- --nocapture`). At a 10 ms control
/// period the models integrate the weights differently (RK4 stages on the analytic model, one
/// Euler step per period in the engine plugin): 1.43e-3 m without the inner loop as well.
const AGREE: f64 = 1.48e-3;

#[test]
fn bad_actuation_is_a_clear_error() {
    let err = tuned_with("[actuation]\nlag = 0.0\n", 0.001)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`actuation.lag`: must be finite and > 0, got 0"),
        "{err}"
    );
    let err = tuned_with("[actuation]\nrate_limit = -1.0\n", 0.001)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`actuation.rate_limit`: must be finite and > 0"),
        "{err}"
    );
    let zero = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/baseline_zero_torque.toml"
    ))
    .unwrap();
    let err = scene::parse_as::<Robot, 2>(&(zero + "\n" + INNER), "z.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`actuation.inner_damping`: the `zero_torque` law has no Kd"),
        "{err}"
    );
}
