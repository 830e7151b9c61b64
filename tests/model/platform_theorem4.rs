//! Theorem 4 for platform robots, in the scaled coordinates `(x, y, L psi)`: the shipped
//! tuned gains satisfy the bound (21) on `mu` with both `gamma` of (28) positive on both
//! presets; `k_Delta` (17) is zero with exact kinematics and grows in proportion to the error of
//! the estimate; the Lyapunov function (22) falls along a model run to a set point.

use nalgebra::{DMatrix, Matrix3, Vector3};
use parallel_npd::analysis::{
    PlatformState, fit_platform_ideal_weights, platform_lyapunov, platform_theorem4,
};
use parallel_npd::control::{PlatformNeuralPd, PlatformNeuralPdGains, PlatformTarget, RbfNetwork};
use parallel_npd::robot::PlatformRobot;
use parallel_npd::runner::{PlatformRunSettings, run_platform_model};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn tuned(k: usize) -> PlatformNeuralPdGains {
    PlatformNeuralPdGains {
        kp: Matrix3::from_diagonal(&Vector3::new(2000.0, 2000.0, 4.0)),
        kd: DMatrix::identity(k, k),
        kv: DMatrix::identity(9, 9) * 200.0,
        kappa1: 0.001,
        kappa2: 0.001,
        mu: 5.0,
    }
}

/// The robot with every link, centre of mass and attachment radius scaled by `1 + e`.
fn scaled(robot: &PlatformRobot, e: f64) -> Result<PlatformRobot, Box<dyn std::error::Error>> {
    let mut d = robot.description().clone();
    for b in &mut d.branches {
        b.links.a *= 1.0 + e;
        b.links.b *= 1.0 + e;
        b.attach = [b.attach[0] * (1.0 + e), b.attach[1] * (1.0 + e)];
    }
    Ok(PlatformRobot::new(d)?)
}

#[test]
fn the_tuned_gains_satisfy_the_bound_on_mu() -> TestResult {
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        let r = platform_theorem4(&robot, &robot, &tuned(robot.k()), &Vector3::zeros(), 1.0)?;
        eprintln!("k = {}: {r:?}", robot.k());
        assert!(
            r.mu_satisfies_21 && r.gamma_p > 0.0 && r.gamma_d > 0.0,
            "{r:?}"
        );
        assert_eq!(r.k_delta, 0.0);
        // Kp scaled: diag(2000, 2000, 4 / L^2) with L = 0.04 m (3-RRR) or 0.042 m (4-RRR).
        assert!((r.lambda_min_kp - 2000.0).abs() < 1e-9, "{r:?}");
    }
    Ok(())
}

#[test]
fn k_delta_grows_with_the_kinematic_error() -> TestResult {
    let robot = PlatformRobot::three_rrr();
    let x = Vector3::new(0.005, -0.003, 0.05);
    let at = |e: f64| -> Result<f64, Box<dyn std::error::Error>> {
        let est = scaled(&robot, e)?;
        Ok(platform_theorem4(&robot, &est, &tuned(3), &x, 1.0)?.k_delta)
    };
    let (small, large) = (at(0.02)?, at(0.04)?);
    eprintln!("k_Delta: {small} at 2 %, {large} at 4 %");
    assert!(
        small > 0.0 && (1.8..2.2).contains(&(large / small)),
        "{small} {large}"
    );
    Ok(())
}

#[test]
fn the_lyapunov_function_falls_along_a_run_to_a_set_point() -> TestResult {
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        let k = robot.k();
        let network = RbfNetwork::diagonal(2 * k, 8, 10.0, 5.0, k)?;
        let law = PlatformNeuralPd::new(tuned(k), network.clone(), robot.clone())?;
        let x_d = Vector3::new(0.01, -0.005, 0.05);
        let target = PlatformTarget::fixed(x_d)?;
        let run = run_platform_model(
            &robot,
            &law,
            &target,
            &PlatformRunSettings::new(Vector3::zeros(), 3.0),
        )?;
        assert!(run.fault.is_none());
        let poses: Vec<_> = run.samples.iter().step_by(50).map(|s| s.x).collect();
        let ideal = fit_platform_ideal_weights(&robot, &network, &poses)?;
        let kv_inverse = DMatrix::identity(9, 9) / 200.0;
        let gains = tuned(k);
        // (the whole of V, its tracking part without the weights' term)
        let v = |i: usize| -> Result<(f64, f64), Box<dyn std::error::Error>> {
            let s = &run.samples[i];
            let state = PlatformState {
                x: s.x,
                xdot: s.xdot,
                x_d,
                v_hat: &s.state,
            };
            let l = platform_lyapunov(&robot, &robot, &gains, &state, &ideal, &kv_inverse)?;
            let tracking = l.kinetic + l.potential + l.cross;
            Ok((tracking + l.weights, tracking))
        };
        let values: Vec<(f64, f64)> = (0..run.samples.len())
            .step_by(100)
            .map(v)
            .collect::<Result<_, _>>()?;
        eprintln!("k = {k}: (V, tracking part) every 0.1 s {values:?}");
        // V never rises (to rounding); the tracking part falls to the weights' floor.
        let rises = values
            .windows(2)
            .filter(|w| w[1].0 > w[0].0 * (1.0 + 1e-12))
            .count();
        assert_eq!(rises, 0, "{values:?}");
        assert!(values.iter().all(|v| v.0 > 0.0 && v.1 >= 0.0), "{values:?}");
        let (first, last) = (values[0].1, values[values.len() - 1].1);
        assert!(last < 1e-6 * first, "tracking part {first} -> {last}");
    }
    Ok(())
}
