//! Inverse dynamics of the closed chain: its torques give back the acceleration they were
//! computed for, and driven open loop by them along a minimum-jerk path the analytic model
//! follows the path to round-off and the engine within its first-order error.

use crate::common;
use parallel_npd::prelude::*;

use common::{PRESETS, Rng, assert_band, random_states};
use nalgebra::Vector2;
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, Observation, StaticLaw, Target, Trajectory,
};
use parallel_npd::engine::BasePose;
use parallel_npd::model::{Resolution, forward_dynamics, inverse_dynamics};
use parallel_npd::robot::{JointDamping, Robot};
use parallel_npd::runner::{AnalyticSim, ControlSampling, EngineConfig, EngineSim, Simulation};

/// `|X''(tau) - a| / (1 + |a|)` at `(x, v)` for torques from the inverse dynamics of `a`.
fn round_trip<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (x, v): (&nalgebra::SVector<f64, D>, &nalgebra::SVector<f64, D>),
    a: &nalgebra::SVector<f64, D>,
    res: &Resolution,
) -> f64 {
    let mut tau = vec![0.0; robot.n()];
    inverse_dynamics(robot, (x, v, a), res, &mut tau).unwrap();
    let back = forward_dynamics(robot, x, v, &tau).unwrap();
    (back - a).norm() / (1.0 + a.norm())
}

#[test]
fn the_torques_of_the_inverse_dynamics_give_back_their_acceleration_on_a_platform() {
    use parallel_npd::robot::PlatformRobot;
    let mut rng = Rng::new(22);
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        // Joint damping and a payload in the model: every term of eq. (8) takes part.
        let robot = robot
            .with_damping(JointDamping {
                active: 0.01,
                passive: 0.02,
            })
            .unwrap()
            .with_added_payload(0.1)
            .unwrap();
        let res = Resolution::new(robot.n()).unwrap();
        for (x, v) in common::random_platform_states(&mut rng, 20, 0.01) {
            let a = nalgebra::Vector3::new(
                rng.uniform(-3.0, 3.0),
                rng.uniform(-3.0, 3.0),
                rng.uniform(-30.0, 30.0),
            );
            let e = round_trip(&robot, (&x, &v), &a, &res);
            assert!(e < 1e-10, "{} branches: {e:e}", robot.n());
        }
    }
}

#[test]
fn the_torques_of_the_inverse_dynamics_give_back_their_acceleration() {
    let mut rng = Rng::new(21);
    for name in PRESETS {
        // Joint damping and a payload in the model: every term of eq. (8) takes part.
        let robot = common::edited(Robot::preset(name).unwrap(), |d| {
            d.damping = JointDamping {
                active: 0.01,
                passive: 0.02,
            };
        })
        .unwrap()
        .with_payload_mass(0.1)
        .unwrap();
        let res = Resolution::new(robot.n()).unwrap();
        for (x, v) in random_states(name, 20, 4) {
            let a = Vector2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
            let mut tau = vec![0.0; robot.n()];
            inverse_dynamics(&robot, (&x, &v, &a), &res, &mut tau).unwrap();
            let back = forward_dynamics(&robot, &x, &v, &tau).unwrap();
            assert!(
                (back - a).norm() < 1e-10 * (1.0 + a.norm()),
                "{name}: {back} vs {a}"
            );
        }
    }
}

/// The path's own torques, whatever is measured: eq. (8) at the reference `(X_d, X_d', X_d'')`.
struct Feedforward {
    robot: Robot,
    resolution: Resolution,
}

impl StaticLaw for Feedforward {
    fn actuators(&self) -> usize {
        self.robot.n()
    }
    fn torque(&self, obs: &Observation, tau: &mut [f64]) -> Result<(), ControlError> {
        let r = &obs.reference;
        inverse_dynamics(
            &self.robot,
            (&r.x, &r.xdot, &r.xddot),
            &self.resolution,
            tau,
        )
        .map_err(|e| ControlError::Setting {
            field: "feedforward",
            reason: e.to_string(),
        })
    }
}

fn path() -> Trajectory {
    Trajectory::min_jerk(
        Vector2::new(0.147, 0.218),
        Vector2::new(0.1, 0.24),
        0.2,
        1.0,
    )
    .unwrap()
}

fn feedforward(robot: &Robot) -> ControlLoop {
    let law = Feedforward {
        robot: robot.clone(),
        resolution: Resolution::new(robot.n()).unwrap(),
    };
    ControlLoop::new(Controller::fixed(law), Target::path(path()), None).unwrap()
}

/// The largest `|X - X_d|` of a run up to `until` s, m.
fn tracking_error(trace: &parallel_npd::runner::Trace, until: f64) -> f64 {
    trace
        .samples
        .iter()
        .filter(|s| s.t <= until + 1e-9)
        .map(|s| s.error_norm())
        .fold(0.0, f64::max)
}

/// The analytic model under the path's own torques at step `dt`.
fn analytic(dt: f64, sampling: ControlSampling) -> parallel_npd::runner::Trace {
    let robot = Robot::paper();
    let x0 = path().reference(0.0).x;
    let mut sim = AnalyticSim::new(
        robot.clone(),
        feedforward(&robot),
        x0,
        Vector2::zeros(),
        dt,
        1,
    )
    .unwrap()
    .with_sampling(sampling)
    .unwrap();
    let run = sim.run(1.5, (1e-2 / dt).round() as usize).unwrap();
    assert!(run.stop.is_finished(), "{:?}", run.stop);
    run.trace
}

#[test]
fn driven_open_loop_along_a_path_the_analytic_model_follows_it_to_round_off() {
    // RK4 of the exact torques, re-evaluated at every stage: its fourth-order truncation at
    // 1 ms (measured 6.7e-10 m over the whole 1.5 s), round-off at 0.1 ms (1.1e-13 m).
    let coarse = tracking_error(&analytic(1e-3, ControlSampling::Continuous), 1.5);
    let fine = tracking_error(&analytic(1e-4, ControlSampling::Continuous), 1.5);
    assert_band(
        "analytic, dt = 1 ms: max |X - X_d| (m)",
        coarse,
        6.7e-10,
        3.0,
    );
    assert_band(
        "analytic, dt = 0.1 ms: max |X - X_d| (m)",
        fine,
        1.1e-13,
        3.0,
    );
}

#[test]
fn driven_open_loop_along_a_path_the_engine_follows_it_within_its_first_order_error() {
    let robot = Robot::paper();
    let x0 = path().reference(0.0).x;
    let mut sim = EngineSim::new(
        robot.clone(),
        feedforward(&robot),
        x0,
        Vector2::zeros(),
        BasePose::default(),
        EngineConfig::default(),
    )
    .unwrap();
    let run = sim.run(1.5, 10).unwrap();
    assert!(run.stop.is_finished(), "{:?}", run.stop);
    // The torque held over each 1 ms step (the engine's scheme) and the engine's first-order
    // error, over the start of the motion: 4.8 um by 0.3 s, the size of the engine's agreement
    // band with feedback (4.3 um for PD + gravity over 2 s). Without feedback nothing corrects
    // the error, and the hanging robot is unstable under its own torques: it grows about tenfold
    // every 0.4 s (0.55 mm at 1 s, 26 mm at 1.5 s), as it does for the analytic model held over
    // the same steps (0.2 mm at 1.5 s). Tracking the path needs feedback: computed torque.
    let early = tracking_error(&run.trace, 0.3);
    assert_band(
        "engine, open loop, t <= 0.3 s: max |X - X_d| (m)",
        early,
        4.8e-6,
        3.0,
    );
    let zoh = tracking_error(&analytic(1e-3, ControlSampling::Zoh), 1.5);
    let late = tracking_error(&run.trace, 1.5);
    assert_band(
        "analytic held per step, 1.5 s: max |X - X_d| (m)",
        zoh,
        2.0e-4,
        3.0,
    );
    assert_band(
        "engine, open loop, 1.5 s: max |X - X_d| (m)",
        late,
        2.6e-2,
        3.0,
    );
}
