//! Drives between command and joint: the lag's step response and the rate limit against their
//! closed forms, Remark 6's inner damping loop (a no-op when the law runs every step; engine
//! and analytic model agreeing when it runs slower), bad settings named.

use crate::common;

use nalgebra::Vector2;
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, DriveModel, Observation, StaticLaw, Target,
};
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::{ModelKind, RunOutcome};
use parallel_npd::scene::{self, SceneRobot};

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
    with_period::<Robot, 2>("scenes/tuned.toml", extra, period)
}

/// The scene at `file` with its control period set to `period` s and `extra` tables added.
fn with_period<R: SceneRobot<D>, const D: usize>(
    file: &str,
    extra: &str,
    period: f64,
) -> Result<scene::Prepared<R, D>, scene::SceneError> {
    let text = std::fs::read_to_string(file).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("control_period"))
        .map(|l| format!("{l}\n"))
        .collect();
    let text = text.replacen(
        "[simulation]\n",
        &format!("[simulation]\ncontrol_period = {period}\n"),
        1,
    );
    scene::parse_as::<R, D>(&(text + "\n" + extra), file)
}

const INNER: &str = "[actuation]\ninner_damping = true\n";

/// A point and a platform neural PD scene.
const POINT: &str = "scenes/tuned.toml";
const PLATFORM: &str = "scenes/platform/four_rrr_step.toml";

fn inner_damping_is_a_no_op_at_every_step<R: SceneRobot<D>, const D: usize>(file: &str) {
    let plain = with_period::<R, D>(file, "", 0.001).unwrap();
    let inner = with_period::<R, D>(file, INNER, 0.001).unwrap();
    for model in [ModelKind::Analytic, ModelKind::Engine] {
        let a = plain.run(model, 0.5).unwrap().trace;
        let b = inner.run(model, 0.5).unwrap().trace;
        for (p, q) in a.samples.iter().zip(&b.samples) {
            assert_eq!((p.x, &p.tau), (q.x, &q.tau), "{file} {model:?}");
        }
    }
}

#[test]
fn inner_damping_changes_nothing_when_the_law_runs_every_step() {
    inner_damping_is_a_no_op_at_every_step::<Robot, 2>(POINT);
    inner_damping_is_a_no_op_at_every_step::<PlatformRobot, 3>(PLATFORM);
}

/// The law at 100 Hz, the damping in the drive at 1 kHz, for 3 s on both models: how far
/// apart they end up, m (and both settle). On the platform PD + gravity: its tuned neural PD
/// (Kp = 2000 N/m) needs the 1 kHz loop.
fn inner_damping_at_100_hz<R: SceneRobot<D>, const D: usize>(file: &str) -> f64 {
    let p = with_period::<R, D>(file, INNER, 0.01).unwrap();
    let p = if file == PLATFORM {
        let mut s = p.scene().clone();
        s.controller =
            toml::from_str("law = \"pd_gravity\"\nkp = [400.0, 400.0, 0.64]\nkd = 0.5").unwrap();
        scene::Prepared::new(s).unwrap()
    } else {
        p
    };
    let RunOutcome {
        trace: e, stop: fe, ..
    } = p.run(ModelKind::Engine, 3.0).unwrap();
    let RunOutcome {
        trace: a, stop: fa, ..
    } = p.run(ModelKind::Analytic, 3.0).unwrap();
    assert!(
        fe.is_finished() && fa.is_finished(),
        "{file}: {fe:?} {fa:?}"
    );
    let d = common::max_dx(&e, &a);
    let last = a.samples.last().unwrap().error_norm();
    eprintln!("{file}: inner damping at 100 Hz: engine - analytic {d:e} m, final error {last:e} m");
    assert!(last < 1e-3, "{file}: {last}");
    d
}

#[test]
fn remark_6_inner_damping_at_a_slow_control_period_on_both_models() {
    // At a 10 ms control period the models integrate the weights differently (RK4 stages on
    // the analytic model, one Euler step per period in the engine plugin): measured 1.48e-3 m
    // on the paper robot (1.43e-3 m without the inner loop as well); PD + gravity on the
    // 4-RRR, whose law has no state of its own: 1.6e-5 m, the engine's own error.
    common::assert_band(
        "paper",
        inner_damping_at_100_hz::<Robot, 2>(POINT),
        1.48e-3,
        3.0,
    );
    common::assert_band(
        "4-RRR",
        inner_damping_at_100_hz::<PlatformRobot, 3>(PLATFORM),
        1.6e-5,
        3.0,
    );
}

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
