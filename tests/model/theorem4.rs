//! Theorem 4, each check written once and run on every kind of robot (in the scaled
//! coordinates `(x, y, L psi)` of a platform): tuned gains satisfy the bound (21) on `mu` with
//! both `gamma` of (28) positive; `k_Delta` (17) is zero with exact kinematics and grows in
//! proportion to the error of the estimate; the Lyapunov function (22) never rises along a
//! model run to a set point and its tracking part falls to the weights' floor.

use nalgebra::{DMatrix, SMatrix, SVector, Vector2, Vector3};
use parallel_npd::analysis::{LyapunovState, Theorem4Report, fit_ideal_weights, lyapunov};
use parallel_npd::control::{ControlLoop, Controller, NeuralPd, NeuralPdGains, RbfNetwork, Target};
use parallel_npd::prelude::*;
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::AnalyticSim;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// What the checks need of a kind: tuned gains, a start and a set point near it, and the robot
/// with every length scaled by `1 + e` (a kinematic estimate off by `e`).
trait Tuned<const D: usize>: Mechanism<D> {
    fn gains(&self) -> NeuralPdGains<D>;
    fn start_and_set_point(&self) -> (SVector<f64, D>, SVector<f64, D>);
    fn scaled(&self, e: f64) -> Self;
}

impl Tuned<2> for Robot {
    fn gains(&self) -> NeuralPdGains<2> {
        // The tuned scene's gains (`scenes/tuned.toml`).
        NeuralPdGains {
            kp: SMatrix::identity() * 400.0,
            kd: DMatrix::identity(self.n(), self.n()) * 0.5,
            kv: DMatrix::identity(9, 9) * 20.0,
            kappa1: 0.1,
            kappa2: 0.3,
            mu: 2.0,
        }
    }
    fn start_and_set_point(&self) -> (Vector2<f64>, Vector2<f64>) {
        (Vector2::new(0.147, 0.218), Vector2::new(0.14, 0.222))
    }
    fn scaled(&self, e: f64) -> Self {
        let mut d = self.description().clone();
        for b in &mut d.branches {
            b.a *= 1.0 + e;
            b.b *= 1.0 + e;
        }
        Robot::new(d).unwrap()
    }
}

impl Tuned<3> for PlatformRobot {
    fn gains(&self) -> NeuralPdGains<3> {
        // The platform scenes' gains (`scenes/platform/three_rrr.toml`).
        NeuralPdGains {
            kp: SMatrix::from_diagonal(&Vector3::new(2000.0, 2000.0, 4.0)),
            kd: DMatrix::identity(self.n(), self.n()),
            kv: DMatrix::identity(9, 9) * 200.0,
            kappa1: 0.001,
            kappa2: 0.001,
            mu: 5.0,
        }
    }
    fn start_and_set_point(&self) -> (Vector3<f64>, Vector3<f64>) {
        (Vector3::zeros(), Vector3::new(0.01, -0.005, 0.05))
    }
    fn scaled(&self, e: f64) -> Self {
        let mut d = self.description().clone();
        for b in &mut d.branches {
            b.links.a *= 1.0 + e;
            b.links.b *= 1.0 + e;
            b.attach = [b.attach[0] * (1.0 + e), b.attach[1] * (1.0 + e)];
        }
        PlatformRobot::new(d).unwrap()
    }
}

/// The report with exact kinematics at the start.
fn exact_report<R: Tuned<D>, const D: usize>(robot: &R) -> Theorem4Report {
    let (x0, _) = robot.start_and_set_point();
    Theorem4Report::at(robot, robot, &robot.gains(), &x0, 1.0).unwrap()
}

#[test]
fn the_tuned_gains_satisfy_the_bound_on_mu() {
    let reports = [
        ("paper", exact_report(&Robot::paper()), 400.0),
        // Kp scaled: diag(2000, 2000, 4 / L^2) with L = 0.04 m (3-RRR) or 0.042 m (4-RRR).
        ("3-RRR", exact_report(&PlatformRobot::three_rrr()), 2000.0),
        ("4-RRR", exact_report(&PlatformRobot::four_rrr()), 2000.0),
    ];
    for (name, r, kp) in reports {
        eprintln!("{name}: {r:?}");
        assert!(
            r.mu_satisfies_21 && r.gamma_p > 0.0 && r.gamma_d > 0.0,
            "{name}: {r:?}"
        );
        assert_eq!(r.k_delta, 0.0, "{name}");
        assert!((r.lambda_min_kp - kp).abs() < 1e-9, "{name}: {r:?}");
    }
}

/// `k_Delta` at the start with lengths off by 2 % and by 4 %.
fn k_delta_growth<R: Tuned<D>, const D: usize>(robot: &R) -> (f64, f64) {
    let (x0, _) = robot.start_and_set_point();
    let at = |e: f64| {
        Theorem4Report::at(robot, &robot.scaled(e), &robot.gains(), &x0, 1.0)
            .unwrap()
            .k_delta
    };
    (at(0.02), at(0.04))
}

#[test]
fn k_delta_grows_in_proportion_to_the_kinematic_error() {
    for (name, (small, large)) in [
        ("paper", k_delta_growth(&Robot::paper())),
        ("3-RRR", k_delta_growth(&PlatformRobot::three_rrr())),
        ("4-RRR", k_delta_growth(&PlatformRobot::four_rrr())),
    ] {
        eprintln!("{name}: k_Delta {small} at 2 %, {large} at 4 %");
        assert!(
            small > 0.0 && (1.8..2.2).contains(&(large / small)),
            "{name}"
        );
    }
}

/// `(V, its tracking part)` every 0.1 s of a 3 s analytic run from the start to the set point.
fn lyapunov_along_a_run<R: Tuned<D>, const D: usize>(
    robot: &R,
) -> Result<Vec<(f64, f64)>, Box<dyn std::error::Error>> {
    let m = robot.n();
    let network = RbfNetwork::diagonal(2 * m, 8, 10.0, 5.0, m)?;
    let gains = robot.gains();
    let law = NeuralPd::new(gains.clone(), network.clone(), robot.clone())?;
    let (x0, x_d) = robot.start_and_set_point();
    let control = ControlLoop::new(Controller::adaptive(law), Target::fixed(x_d)?, None)?;
    let mut sim = AnalyticSim::new(robot.clone(), control, x0, SVector::zeros(), 1e-3, 1)?;
    let run = sim.run(3.0, 1)?;
    assert!(run.fault().is_none(), "{:?}", run.stop);
    let samples = &run.trace.samples;
    let poses: Vec<_> = samples.iter().step_by(50).map(|s| s.x).collect();
    let ideal = fit_ideal_weights(robot, &network, &poses)?;
    let kv_inverse = gains.kv.clone().try_inverse().unwrap();
    samples
        .iter()
        .step_by(100)
        .map(|s| {
            let state = LyapunovState {
                x: s.x,
                xdot: s.xdot,
                x_d,
                v_hat: &s.weights,
            };
            let l = lyapunov((robot, robot), &gains, &state, &ideal, &kv_inverse)?;
            let tracking = l.kinetic + l.potential + l.cross;
            Ok((tracking + l.weights, tracking))
        })
        .collect()
}

#[test]
fn the_lyapunov_function_falls_along_a_run_to_a_set_point() -> TestResult {
    for (name, values, floor) in [
        ("paper", lyapunov_along_a_run(&Robot::paper())?, 1e-3),
        (
            "3-RRR",
            lyapunov_along_a_run(&PlatformRobot::three_rrr())?,
            1e-6,
        ),
        (
            "4-RRR",
            lyapunov_along_a_run(&PlatformRobot::four_rrr())?,
            1e-6,
        ),
    ] {
        eprintln!("{name}: (V, tracking part) every 0.1 s {values:?}");
        // V never rises (to rounding); the tracking part falls to the weights' floor.
        let rises = values
            .windows(2)
            .filter(|w| w[1].0 > w[0].0 * (1.0 + 1e-12))
            .count();
        assert_eq!(rises, 0, "{name}: {values:?}");
        assert!(values.iter().all(|v| v.0 > 0.0 && v.1 >= 0.0), "{name}");
        let (first, last) = (values[0].1, values[values.len() - 1].1);
        assert!(
            last < floor * first,
            "{name}: tracking part {first} -> {last}"
        );
    }
    Ok(())
}
