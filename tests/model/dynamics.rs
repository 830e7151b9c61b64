//! The point robots' dynamics in motion: energy kept by RK4 along a sprung swing with and
//! without gravity, RK4's order, Dopri5 against fine RK4, and the collapse under gravity alone
//! (the identities of every kind are in `identities.rs`).

use crate::common;
use common::PRESETS;
use nalgebra::{Matrix2, Vector2};
use parallel_npd::model::{
    Dopri5, OdeSystem, Rk4, forward_dynamics, mechanical_energy, task_space_at,
};
use parallel_npd::prelude::*;
use parallel_npd::robot::{Configuration, ModelError, Robot};

/// `(X, X')` under `tau_a = -K (q_a - q_a0)`, optionally with gravity switched off.
struct Swing {
    robot: Robot,
    k: f64,
    qa0: Configuration,
    reference: Configuration,
}

impl Swing {
    fn spring_torque(&self, x: &Vector2<f64>) -> Result<([f64; 8], f64), ModelError> {
        let mut q = self.robot.ik(x)?;
        q.unwrap_near(&self.reference);
        let mut tau = [0.0; 8];
        let mut pot = 0.0;
        for (i, t) in tau.iter_mut().enumerate().take(self.robot.n()) {
            let d = q.theta(i) - self.qa0.theta(i);
            *t = -self.k * d;
            pot += 0.5 * self.k * d * d;
        }
        Ok((tau, pot))
    }
    fn energy(&self, y: &[f64]) -> f64 {
        let x = Vector2::new(y[0], y[1]);
        let v = Vector2::new(y[2], y[3]);
        mechanical_energy(&self.robot, &x, &v).unwrap() + self.spring_torque(&x).unwrap().1
    }
}

impl OdeSystem for Swing {
    type Error = ModelError;
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ModelError> {
        let x = Vector2::new(y[0], y[1]);
        let v = Vector2::new(y[2], y[3]);
        let (tau, _) = self.spring_torque(&x)?;
        let a = forward_dynamics(&self.robot, &x, &v, &tau[..self.robot.n()])?;
        dy.copy_from_slice(&[v[0], v[1], a[0], a[1]]);
        Ok(())
    }
}

fn swing(name: &str, gravity: bool, k: f64, v0: Vector2<f64>) -> (Swing, Vec<f64>) {
    let mut robot = Robot::preset(name).unwrap();
    if !gravity {
        robot = robot.with_gravity([0.0, 0.0]).unwrap();
    }
    let x0 = Robot::preset_home(name).unwrap();
    let qa0 = robot.ik(&x0).unwrap();
    (
        Swing {
            robot,
            k,
            qa0,
            reference: qa0,
        },
        vec![x0[0], x0[1], v0[0], v0[1]],
    )
}

/// Runs 1 s at `dt` with RK4; returns (max |E - E0| / scale, swing amplitude in m).
fn energy_drift(sys: &mut Swing, mut y: Vec<f64>, dt: f64) -> (f64, f64) {
    let e0 = sys.energy(&y);
    let x0 = Vector2::new(y[0], y[1]);
    let mut rk = Rk4::new(4);
    let (mut worst, mut amp, mut kin_max) = (0.0f64, 0.0f64, 0.0f64);
    let steps = (1.0 / dt).round() as usize;
    for k in 0..steps {
        rk.step(sys, k as f64 * dt, &mut y, dt).unwrap();
        let mut q = sys.robot.ik(&Vector2::new(y[0], y[1])).unwrap();
        q.unwrap_near(&sys.reference);
        sys.reference = q;
        worst = worst.max((sys.energy(&y) - e0).abs());
        amp = amp.max((Vector2::new(y[0], y[1]) - x0).norm());
        let (ts, _) = task_space_at(
            &sys.robot,
            &Vector2::new(y[0], y[1]),
            &Vector2::new(y[2], y[3]),
        )
        .unwrap();
        let v = Vector2::new(y[2], y[3]);
        kin_max = kin_max.max(0.5 * v.dot(&(ts.m * v)));
    }
    // Relative to the energy that actually moves: the largest kinetic energy of the run.
    (worst / kin_max, amp)
}

#[test]
fn energy_is_conserved_without_gravity_and_torque() {
    for name in PRESETS {
        let (mut sys, y) = swing(name, false, 0.0, Vector2::new(0.015, -0.01));
        let (drift, amp) = energy_drift(&mut sys, y, 1e-4);
        assert!(amp > 0.01, "{name}: the robot must move (moved {amp} m)");
        eprintln!("{name}: drift {drift:e}, amplitude {amp} m");
        assert!(drift <= 1e-9, "{name}: relative energy drift {drift:e}");
    }
}

#[test]
fn energy_is_conserved_with_gravity_and_an_active_joint_spring() {
    for name in PRESETS {
        let (mut sys, y) = swing(name, true, 8.0, Vector2::zeros());
        let (drift, amp) = energy_drift(&mut sys, y, 1e-4);
        assert!(amp > 0.01, "{name}: the robot must swing (moved {amp} m)");
        eprintln!("{name}: drift {drift:e}, amplitude {amp} m");
        assert!(drift <= 1e-9, "{name}: relative energy drift {drift:e}");
    }
}

#[test]
fn rk4_converges_at_fourth_order() {
    let run = |dt: f64| {
        let (mut sys, mut y) = swing("paper", true, 3.0, Vector2::new(0.02, 0.0));
        let mut rk = Rk4::new(4);
        let steps = (0.2 / dt).round() as usize;
        for k in 0..steps {
            rk.step(&mut sys, k as f64 * dt, &mut y, dt).unwrap();
        }
        Vector2::new(y[0], y[1])
    };
    let (a, b, c) = (run(4e-3), run(2e-3), run(1e-3));
    let ratio = (a - b).norm() / (b - c).norm();
    assert!(
        (12.0..20.0).contains(&ratio),
        "self-convergence ratio {ratio} (16 expected)"
    );
}

#[test]
fn dopri5_matches_fine_rk4() {
    let (mut sys, y0) = swing("paper", true, 3.0, Vector2::new(0.02, 0.0));
    let mut y = y0.clone();
    let mut dp = Dopri5::new(4, 1e-11, 1e-13);
    let steps = dp.integrate(&mut sys, 0.0, 0.3, &mut y).unwrap();
    assert!(steps > 10);
    let (mut sys2, mut y2) = swing("paper", true, 3.0, Vector2::new(0.02, 0.0));
    let mut rk = Rk4::new(4);
    for k in 0..3000 {
        rk.step(&mut sys2, k as f64 * 1e-4, &mut y2, 1e-4).unwrap();
    }
    let d = (Vector2::new(y[0], y[1]) - Vector2::new(y2[0], y2[1])).norm();
    assert!(d < 1e-9, "Dopri5 vs RK4: {d:e} m");
}

#[test]
fn the_paper_robot_collapses_under_gravity_alone() {
    // The motivation for the spring above: without torque the robot falls into a singularity.
    let (mut sys, mut y) = swing("paper", true, 0.0, Vector2::zeros());
    let mut rk = Rk4::new(4);
    let mut failed_at = None;
    for k in 0..5000 {
        if rk.step(&mut sys, k as f64 * 1e-4, &mut y, 1e-4).is_err() {
            failed_at = Some(k as f64 * 1e-4);
            break;
        }
        let x = Vector2::new(y[0], y[1]);
        if sys
            .robot
            .ik(&x)
            .map(|q| sys.robot.singularity_at(&q, &x).distance() < 1e-3)
            .unwrap_or(true)
        {
            failed_at = Some(k as f64 * 1e-4);
            break;
        }
    }
    let t = failed_at.expect("should reach a singularity");
    assert!(t < 0.5, "reached a singularity at {t} s");
    let _ = Matrix2::<f64>::zeros();
}
