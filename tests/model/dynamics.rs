//! Dynamics identities of eq. (8): Properties 1 and 2, the kinetic energy against an independent
//! computation from link velocities, energy conservation under RK4, RK4's order, and Dopri5.

use crate::common;
use common::{PRESETS, random_states};
use nalgebra::{Matrix2, Vector2};
use parallel_npd::model::{
    Dopri5, OdeSystem, Rk4, forward_dynamics, mechanical_energy, task_space_at,
};
use parallel_npd::robot::{Configuration, ModelError, Robot};

#[test]
fn property_1_inertia_is_symmetric_positive_definite() {
    for name in PRESETS {
        let robot = Robot::preset(name).unwrap();
        for (x, v) in random_states(name, 200, 11) {
            let m = task_space_at(&robot, &x, &v).unwrap().0.m;
            assert!(
                (m - m.transpose()).norm() < 1e-12 * m.norm(),
                "{name}: M not symmetric"
            );
            let lo = m.symmetric_eigenvalues().min();
            assert!(lo > 0.0, "{name}: M not positive definite at {x}");
        }
    }
}

#[test]
fn property_2_m_dot_minus_2c_is_skew_symmetric() {
    for name in PRESETS {
        let robot = Robot::preset(name).unwrap();
        for (x, v) in random_states(name, 200, 12) {
            let h = 1e-6;
            let mp = task_space_at(&robot, &(x + h * v), &v).unwrap().0.m;
            let mm = task_space_at(&robot, &(x - h * v), &v).unwrap().0.m;
            let m_dot = (mp - mm) / (2.0 * h);
            let c = task_space_at(&robot, &x, &v).unwrap().0.c;
            let n = m_dot - 2.0 * c;
            let sym = n + n.transpose();
            assert!(
                sym.norm() < 1e-6 * (m_dot.norm() + c.norm()),
                "{name}: N + N^T = {sym}"
            );
            assert!((m_dot - c - c.transpose()).norm() < 1e-6 * (m_dot.norm() + c.norm()));
        }
    }
}

/// Kinetic energy summed link by link from centre-of-mass velocities and angular rates, with
/// joint rates from finite differences of the inverse kinematics: independent of M-bar and W.
fn kinetic_energy_from_links(robot: &Robot, x: &Vector2<f64>, v: &Vector2<f64>) -> f64 {
    let h = 1e-6;
    let q0 = robot.ik(x).unwrap();
    let mut qp = robot.ik(&(x + h * v)).unwrap();
    let mut qm = robot.ik(&(x - h * v)).unwrap();
    qp.unwrap_near(&q0);
    qm.unwrap_near(&q0);
    let com = |q: &Configuration, i: usize| {
        let br = &robot.branches()[i];
        let (t, p) = (q.theta(i), q.phi(i));
        let u1 = Vector2::new(t.cos(), t.sin());
        let u12 = Vector2::new((t + p).cos(), (t + p).sin());
        (
            br.base_point() + br.a_c * u1,
            br.base_point() + br.a * u1 + br.b_c * u12,
        )
    };
    let mut t = 0.5 * robot.payload_mass() * v.norm_squared();
    for (i, br) in robot.branches().iter().enumerate() {
        let (c1p, c2p) = com(&qp, i);
        let (c1m, c2m) = com(&qm, i);
        let w1 = (qp.theta(i) - qm.theta(i)) / (2.0 * h);
        let w2 = w1 + (qp.phi(i) - qm.phi(i)) / (2.0 * h);
        let (v1, v2) = ((c1p - c1m) / (2.0 * h), (c2p - c2m) / (2.0 * h));
        t += 0.5 * br.m1 * v1.norm_squared() + 0.5 * br.i1 * w1 * w1;
        t += 0.5 * br.m2 * v2.norm_squared() + 0.5 * br.i2 * w2 * w2;
    }
    t
}

#[test]
fn task_space_kinetic_energy_matches_link_by_link_sum() {
    for name in PRESETS {
        let mut robot = Robot::preset(name).unwrap();
        robot = robot.with_payload_mass(0.3).unwrap();
        for (x, v) in random_states(name, 50, 13) {
            let m = task_space_at(&robot, &x, &v).unwrap().0.m;
            let t_task = 0.5 * v.dot(&(m * v));
            let t_links = kinetic_energy_from_links(&robot, &x, &v);
            assert!(
                (t_task - t_links).abs() < 1e-7 * t_links,
                "{name}: {t_task} vs {t_links}"
            );
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential() {
    for name in PRESETS {
        let mut robot = Robot::preset(name).unwrap();
        robot = robot.with_payload_mass(0.2).unwrap();
        for (x, _) in random_states(name, 50, 14) {
            let zero = Vector2::zeros();
            let g = task_space_at(&robot, &x, &zero).unwrap().0.g;
            let h = 1e-6;
            let mut fd = Vector2::zeros();
            for j in 0..2 {
                let mut e = Vector2::zeros();
                e[j] = h;
                fd[j] = (mechanical_energy(&robot, &(x + e), &zero).unwrap()
                    - mechanical_energy(&robot, &(x - e), &zero).unwrap())
                    / (2.0 * h);
            }
            assert!(
                (g - fd).norm() < 1e-6 * g.norm(),
                "{name}: G = {g}, dU/dX = {fd}"
            );
        }
    }
}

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
        let q = sys.robot.ik(&Vector2::new(y[0], y[1]));
        if q.map(|q| sys.robot.singularity(&q).distance() < 1e-3)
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

/// Passive and active joint friction (the description's `damping`) dissipates exactly its
/// power: `dE/dt = -(d_a sum theta_i'^2 + d_p sum phi_i'^2)` along free motion, on every preset.
#[test]
fn joint_friction_dissipates_exactly_its_power() {
    use parallel_npd::model::OpenLoop;
    use parallel_npd::robot::JointDamping;
    for name in PRESETS {
        let robot = common::edited(Robot::preset(name).unwrap(), |d| {
            d.gravity = [0.0, 0.0];
            d.damping = JointDamping {
                active: 0.02,
                passive: 0.05,
            };
        })
        .unwrap();
        for (x, v) in random_states(name, 10, 11) {
            let q = robot.ik(&x).unwrap();
            let qd = robot.joint_rates(&q, &v).unwrap();
            let n = robot.n();
            let power = -(0..n)
                .map(|i| {
                    robot.damping().active * qd.theta(i).powi(2)
                        + robot.damping().passive * qd.phi(i).powi(2)
                })
                .sum::<f64>();
            // dE/dt by a central difference of two short RK4 runs, forwards and backwards.
            let h = 1e-5;
            let zero = [0.0; 8];
            let mut system = OpenLoop::new(&robot, &zero[..n]);
            let mut rk = Rk4::new(4);
            let mut fwd = [x[0], x[1], v[0], v[1]];
            rk.step(&mut system, 0.0, &mut fwd, h).unwrap();
            let mut back = [x[0], x[1], v[0], v[1]];
            rk.step(&mut system, 0.0, &mut back, -h).unwrap();
            let e = |y: &[f64; 4]| {
                mechanical_energy(&robot, &Vector2::new(y[0], y[1]), &Vector2::new(y[2], y[3]))
                    .unwrap()
            };
            let de_dt = (e(&fwd) - e(&back)) / (2.0 * h);
            assert!(power < 0.0);
            assert!(
                (de_dt - power).abs() <= 1e-6 * power.abs(),
                "{name}: dE/dt = {de_dt:e} against the friction power {power:e}"
            );
        }
    }
}
