//! The model's identities, each written once against [`Mechanism`] and checked on every kind of
//! robot (the point presets with a payload; the platform presets and random 3-, 4- and
//! 5-branch platforms): `W` and `S` as derivatives of the inverse kinematics and `W'` as the
//! rate of `W` (eqs. 4-6), Property 1 (`M` symmetric positive definite), Property 2
//! (`M' = C + C^T`), the kinetic energy against a body-by-body sum, `G` as the gradient of the
//! potential, energy kept by RK4 without torques (to fourth order in dt), the work of constant
//! torques, the power of joint friction, and the regressor `Y theta = M X_r'' + C X_r' + G`.
//!
//! Each bound brackets the value measured here (noted beside it) within about 3x either way
//! for both kinds.

use crate::common::{self, PRESETS, Rng, random_platform_robot, random_platform_states};
use nalgebra::{SMatrix, SVector, Vector2, Vector3};
use parallel_npd::model::{
    DynamicParameters, OpenLoop, Regressor, Rk4, mechanical_energy, parameter_count,
    potential_energy, task_space_at,
};
use parallel_npd::prelude::*;
use parallel_npd::robot::{Configuration, JointDamping, PlatformRobot, Robot};

type State<const D: usize> = (SVector<f64, D>, SVector<f64, D>);

/// A robot and states of it.
struct Case<R, const D: usize> {
    name: String,
    robot: R,
    states: Vec<State<D>>,
}

/// What a test needs of a kind beyond [`Mechanism`]: its cases, and its end effector's kinetic
/// energy computed from its own description (not from the model).
trait Kind<const D: usize>: Mechanism<D> {
    fn cases() -> Vec<Case<Self, D>>;
    fn end_effector_kinetic(&self, x: &SVector<f64, D>, xdot: &SVector<f64, D>) -> f64;
    /// Home, and a twist to coast with.
    fn home_and_twist(&self) -> State<D>;
}

impl Kind<2> for Robot {
    fn cases() -> Vec<Case<Self, 2>> {
        PRESETS
            .iter()
            .enumerate()
            .map(|(i, name)| Case {
                name: name.to_string(),
                robot: Robot::preset(name)
                    .unwrap()
                    .with_added_payload(0.3)
                    .unwrap(),
                states: common::random_states(name, 30, 20 + i as u64),
            })
            .collect()
    }
    fn end_effector_kinetic(&self, _x: &Vector2<f64>, xdot: &Vector2<f64>) -> f64 {
        0.5 * self.payload_mass() * xdot.norm_squared()
    }
    fn home_and_twist(&self) -> State<2> {
        let home = PRESETS
            .iter()
            .find(|n| Robot::preset(n).unwrap().branches() == self.branches())
            .map(|n| Robot::preset_home(n).unwrap())
            .unwrap();
        (home, Vector2::new(0.1, -0.07))
    }
}

impl Kind<3> for PlatformRobot {
    fn cases() -> Vec<Case<Self, 3>> {
        let mut rng = Rng::new(7);
        let mut out = Vec::new();
        for (name, robot) in [
            ("3-RRR", PlatformRobot::three_rrr()),
            ("4-RRR", PlatformRobot::four_rrr()),
        ] {
            let states = random_platform_states(&mut rng, 15, 0.01);
            out.push(Case {
                name: name.into(),
                robot,
                states,
            });
        }
        for k in [3, 4, 5] {
            for j in 0..5 {
                let states = random_platform_states(&mut rng, 1, 0.05);
                let robot = random_platform_robot(&mut rng, k, &states[0].0);
                out.push(Case {
                    name: format!("random {k} branches #{j}"),
                    robot,
                    states,
                });
            }
        }
        out
    }
    fn end_effector_kinetic(&self, x: &Vector3<f64>, xdot: &Vector3<f64>) -> f64 {
        let p = self.platform();
        let vc = self.platform_point_velocity(&Vector2::from(p.com), x, xdot);
        0.5 * (p.mass * vc.norm_squared() + p.inertia * xdot[2] * xdot[2])
    }
    fn home_and_twist(&self) -> State<3> {
        (Vector3::zeros(), Vector3::new(0.1, -0.05, 2.0))
    }
}

/// The largest of `f` over every state of every case (the case it came from printed).
fn worst<R: Kind<D>, const D: usize>(f: impl Fn(&R, &State<D>) -> f64) -> f64 {
    let (value, name) = R::cases()
        .iter()
        .flat_map(|c| {
            c.states
                .iter()
                .map(|s| (f(&c.robot, s), c.name.clone()))
                .collect::<Vec<_>>()
        })
        .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a });
    eprintln!("worst {value:e} on {name}");
    value
}

fn unit<const D: usize>(j: usize) -> SVector<f64, D> {
    let mut e = SVector::zeros();
    e[j] = 1.0;
    e
}

/// The joint angles at `x` unwrapped next to `reference`.
fn q_near<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
    reference: &Configuration,
) -> Configuration {
    let mut q = robot.ik(x).unwrap();
    q.unwrap_near(reference);
    q
}

/// `|W - dq/dX|` by central differences, relative to `|W|`, and `S` against `W`'s active rows.
fn w_against_differences<R: Mechanism<D>, const D: usize>(robot: &R, (x, _): &State<D>) -> f64 {
    let h = 1e-6;
    let q0 = robot.ik(x).unwrap();
    let (_, motions) = task_space_at(robot, x, &SVector::zeros()).unwrap();
    let s = robot.s_at(&q0, x).unwrap();
    let mut err: f64 = 0.0;
    for j in 0..D {
        let qp = q_near(robot, &(x + h * unit::<D>(j)), &q0);
        let qm = q_near(robot, &(x - h * unit::<D>(j)), &q0);
        for (i, mo) in motions[..robot.n()].iter().enumerate() {
            let fd = Vector2::new(qp.theta(i) - qm.theta(i), qp.phi(i) - qm.phi(i)) / (2.0 * h);
            let w = mo.w.column(j);
            err = err.max((w - fd).norm() / mo.w.norm());
            assert!(
                (s.row(i) - mo.w.row(0)).amax() <= 1e-14 * mo.w.amax(),
                "S is W's active rows"
            );
        }
    }
    err
}

#[test]
fn w_and_s_are_the_derivatives_of_the_inverse_kinematics() {
    // Central differences at h = 1e-6: measured 1.7e-8 (point, near its states' conditioning
    // limit), 1.6e-10 (platform).
    common::assert_band(
        "point W",
        worst::<Robot, 2>(w_against_differences),
        1.7e-8,
        3.0,
    );
    common::assert_band(
        "platform W",
        worst::<PlatformRobot, 3>(w_against_differences),
        1.6e-10,
        3.0,
    );
}

/// `|W' - (W(X + h X') - W(X - h X')) / 2h|`, relative to `|W'| + |W| |X'|`.
fn w_dot_against_differences<R: Mechanism<D>, const D: usize>(robot: &R, s: &State<D>) -> f64 {
    let (x, xdot) = s;
    let h = 1e-6;
    let (_, here) = task_space_at(robot, x, xdot).unwrap();
    let (_, ahead) = task_space_at(robot, &(x + h * xdot), xdot).unwrap();
    let (_, behind) = task_space_at(robot, &(x - h * xdot), xdot).unwrap();
    (0..robot.n())
        .map(|i| {
            let fd = (ahead[i].w - behind[i].w) / (2.0 * h);
            (here[i].w_dot - fd).norm() / (fd.norm() + here[i].w.norm() * xdot.norm())
        })
        .fold(0.0, f64::max)
}

#[test]
fn w_dot_is_the_rate_of_w_along_the_motion() {
    // Central differences at h = 1e-6: measured 1.5e-8 (point), 2.8e-10 (platform).
    let point = worst::<Robot, 2>(w_dot_against_differences);
    let platform = worst::<PlatformRobot, 3>(w_dot_against_differences);
    common::assert_band("point W'", point, 1.5e-8, 3.0);
    common::assert_band("platform W'", platform, 2.8e-10, 3.0);
}

/// Property 1's failure: the asymmetry of `M` relative to its size, or infinity when `M` has
/// no Cholesky factor.
fn inertia_asymmetry<R: Mechanism<D>, const D: usize>(robot: &R, (x, xdot): &State<D>) -> f64 {
    let m = task_space_at(robot, x, xdot).unwrap().0.m;
    if m.cholesky().is_none() {
        return f64::INFINITY;
    }
    (m - m.transpose()).amax() / m.amax()
}

#[test]
fn property_1_the_inertia_is_symmetric_positive_definite() {
    // Symmetric by construction (W^T M-bar W), to round-off: measured 3.9e-16 (point), 7.7e-17
    // (platform); and positive definite everywhere (an infinite asymmetry otherwise).
    let point = worst::<Robot, 2>(inertia_asymmetry);
    let platform = worst::<PlatformRobot, 3>(inertia_asymmetry);
    eprintln!("point {point:e} platform {platform:e}");
    assert!(point < 2e-15 && platform < 2e-15);
}

/// `|M' - C - C^T|` with `M'` by central differences along the motion, relative to `|M'|`.
fn inertia_rate_error<R: Mechanism<D>, const D: usize>(robot: &R, (x, xdot): &State<D>) -> f64 {
    let h = 1e-6;
    let m = |x: SVector<f64, D>| task_space_at(robot, &x, xdot).unwrap().0.m;
    let m_dot: SMatrix<f64, D, D> = (m(x + h * xdot) - m(x - h * xdot)) / (2.0 * h);
    let c = task_space_at(robot, x, xdot).unwrap().0.c;
    (m_dot - c - c.transpose()).amax() / m_dot.amax().max(1e-3)
}

#[test]
fn property_2_the_inertia_rate_is_c_plus_its_transpose() {
    // Central differences at h = 1e-6: measured 2.6e-8 (point), 4.0e-9 (platform).
    common::assert_band("point", worst::<Robot, 2>(inertia_rate_error), 2.6e-8, 3.0);
    common::assert_band(
        "platform",
        worst::<PlatformRobot, 3>(inertia_rate_error),
        4.0e-9,
        3.0,
    );
}

/// The kinetic energy summed body by body: each link's centre-of-mass velocity and spin from
/// joint rates by central differences of the inverse kinematics, plus the end effector's; the
/// model's `X'^T M X' / 2` against it, relative.
fn kinetic_energy_error<R: Kind<D>, const D: usize>(robot: &R, (x, xdot): &State<D>) -> f64 {
    let h = 1e-6;
    let here = robot.ik(x).unwrap();
    let (ahead, behind) = (
        q_near(robot, &(x + h * xdot), &here),
        q_near(robot, &(x - h * xdot), &here),
    );
    let e = |angle: f64| Vector2::new(-angle.sin(), angle.cos());
    let mut bodies = robot.end_effector_kinetic(x, xdot);
    for (i, l) in robot.branches().iter().enumerate() {
        let td = (ahead.theta(i) - behind.theta(i)) / (2.0 * h);
        let pd = (ahead.phi(i) - behind.phi(i)) / (2.0 * h);
        let (t, p) = (here.theta(i), here.phi(i));
        let v1 = l.a_c * td * e(t);
        let v2 = l.a * td * e(t) + l.b_c * (td + pd) * e(t + p);
        bodies += 0.5 * (l.m1 * v1.norm_squared() + l.i1 * td * td);
        bodies += 0.5 * (l.m2 * v2.norm_squared() + l.i2 * (td + pd).powi(2));
    }
    let m = task_space_at(robot, x, xdot).unwrap().0.m;
    (0.5 * xdot.dot(&(m * xdot)) - bodies).abs() / bodies
}

#[test]
fn the_kinetic_energy_is_the_sum_over_bodies() {
    // Central differences of the angles at h = 1e-6: measured 4.2e-9 (point), 5.2e-10
    // (platform).
    common::assert_band(
        "point",
        worst::<Robot, 2>(kinetic_energy_error),
        4.2e-9,
        3.0,
    );
    common::assert_band(
        "platform",
        worst::<PlatformRobot, 3>(kinetic_energy_error),
        5.2e-10,
        3.0,
    );
}

/// `|G - dU/dX|` by central differences, relative to `|G|`.
fn gravity_gradient_error<R: Mechanism<D>, const D: usize>(robot: &R, (x, _): &State<D>) -> f64 {
    let h = 1e-6;
    let g = task_space_at(robot, x, &SVector::zeros()).unwrap().0.g;
    let du = SVector::<f64, D>::from_fn(|j, _| {
        let e = h * unit::<D>(j);
        (potential_energy(robot, &(x + e)).unwrap() - potential_energy(robot, &(x - e)).unwrap())
            / (2.0 * h)
    });
    (g - du).amax() / g.amax()
}

#[test]
fn gravity_is_the_gradient_of_the_potential() {
    // Central differences at h = 1e-6: measured 1.5e-8 (point), 1.2e-10 (platform).
    common::assert_band(
        "point",
        worst::<Robot, 2>(gravity_gradient_error),
        1.5e-8,
        3.0,
    );
    common::assert_band(
        "platform",
        worst::<PlatformRobot, 3>(gravity_gradient_error),
        1.2e-10,
        3.0,
    );
}

/// The largest energy change of a torque-free motion of `robot` from `(x, xdot)` over
/// `duration` at `dt`, relative to the largest kinetic energy of the motion.
fn energy_drift<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (x, xdot): &State<D>,
    dt: f64,
    duration: f64,
) -> f64 {
    let mut system = OpenLoop::new(robot.clone(), &[0.0; 8][..robot.n()]);
    let mut rk4 = Rk4::new(2 * D);
    let mut y: Vec<f64> = x.iter().chain(xdot.iter()).copied().collect();
    let split = |y: &[f64]| {
        (
            SVector::<f64, D>::from_column_slice(&y[..D]),
            SVector::<f64, D>::from_column_slice(&y[D..]),
        )
    };
    let e0 = mechanical_energy(robot, x, xdot).unwrap();
    let (mut drift, mut kinetic): (f64, f64) = (0.0, 0.0);
    for step in 0..(duration / dt).round() as usize {
        rk4.step(&mut system, step as f64 * dt, &mut y, dt).unwrap();
        let (x, v) = split(&y);
        let e = mechanical_energy(robot, &x, &v).unwrap();
        drift = drift.max((e - e0).abs());
        kinetic = kinetic.max(e - potential_energy(robot, &x).unwrap());
    }
    drift / kinetic
}

/// The drift at 1 ms and at 0.5 ms of a coasting motion without gravity (0.2 s from home with
/// a twist) and of a fall from rest under gravity (0.05 s, before a branch stretches out).
fn drifts<R: Kind<D>, const D: usize>(robot: &R) -> [(f64, f64); 2] {
    let (home, twist) = robot.home_and_twist();
    let weightless = robot.with_gravity([0.0, 0.0]).unwrap();
    let rest = (home, SVector::zeros());
    [(&weightless, (home, twist), 0.2), (robot, rest, 0.05)]
        .map(|(r, s, t)| (energy_drift(r, &s, 1e-3, t), energy_drift(r, &s, 5e-4, t)))
}

#[test]
fn a_torque_free_motion_keeps_its_energy_to_fourth_order() {
    let point = Robot::paper().with_added_payload(0.3).unwrap();
    let report = |kind: &str, [coast, fall]: [(f64, f64); 2]| {
        for (what, (coarse, fine)) in [("coasting", coast), ("falling", fall)] {
            eprintln!("{kind} {what}: relative drift {coarse:e} at 1 ms, {fine:e} at 0.5 ms");
            // Fourth order: halving dt divides the drift by about 16.
            assert!((10.0..26.0).contains(&(coarse / fine)), "{kind} {what}");
            assert!(fine < 1e-7, "{kind} {what}: relative drift {fine:e}");
        }
    };
    report("point", drifts(&point));
    report("3-RRR", drifts(&PlatformRobot::three_rrr()));
    report("4-RRR", drifts(&PlatformRobot::four_rrr()));
}

/// `E(T) - E(0)` against the work `sum tau_i (theta_i(T) - theta_i(0))` of constant torques
/// over 0.2 s without gravity, relative.
fn torque_work_error<R: Kind<D>, const D: usize>(robot: &R) -> f64 {
    let robot = robot.with_gravity([0.0, 0.0]).unwrap();
    let (x0, _) = robot.home_and_twist();
    let tau: Vec<f64> = (0..robot.n()).map(|i| 0.02 * (i as f64 - 1.2)).collect();
    let mut system = OpenLoop::new(robot.clone(), &tau);
    let mut rk4 = Rk4::new(2 * D);
    let mut y: Vec<f64> = x0
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, D))
        .collect();
    let e0 = mechanical_energy(&robot, &x0, &SVector::zeros()).unwrap();
    let theta0 = robot.ik(&x0).unwrap();
    let dt = 5e-4;
    for step in 0..400 {
        rk4.step(&mut system, step as f64 * dt, &mut y, dt).unwrap();
    }
    let x = SVector::<f64, D>::from_column_slice(&y[..D]);
    let xdot = SVector::<f64, D>::from_column_slice(&y[D..]);
    let theta = q_near(&robot, &x, &theta0);
    let work: f64 = (0..robot.n())
        .map(|i| tau[i] * (theta.theta(i) - theta0.theta(i)))
        .sum();
    assert!(work.abs() > 1e-4, "the torques did work: {work}");
    let gained = mechanical_energy(&robot, &x, &xdot).unwrap() - e0;
    (gained - work).abs() / work.abs()
}

#[test]
fn constant_torques_add_their_work() {
    // E - tau . theta is a constant of the motion: RK4 keeps it to round-off (measured 5e-14
    // point, 9e-15 platform).
    let point = torque_work_error(&Robot::paper());
    let platform = torque_work_error(&PlatformRobot::three_rrr())
        .max(torque_work_error(&PlatformRobot::four_rrr()));
    eprintln!("point {point:e}, platform {platform:e}");
    assert!(point < 1e-12 && platform < 1e-12);
}

/// `dE/dt` of a torque-free motion by central differences of two short RK4 runs against the
/// friction's power `-(d_a sum theta_i'^2 + d_p sum phi_i'^2)`, relative.
fn friction_power_error<R: Mechanism<D>, const D: usize>(robot: &R, (x, xdot): &State<D>) -> f64 {
    let q = robot.ik(x).unwrap();
    let qd = robot.joint_rates_at(&q, x, xdot).unwrap();
    let JointDamping { active, passive } = robot.damping();
    let power = -(0..robot.n())
        .map(|i| active * qd.theta(i).powi(2) + passive * qd.phi(i).powi(2))
        .sum::<f64>();
    let h = 1e-5;
    let mut system = OpenLoop::new(robot.clone(), &[0.0; 8][..robot.n()]);
    let mut rk4 = Rk4::new(2 * D);
    let start: Vec<f64> = x.iter().chain(xdot.iter()).copied().collect();
    let energy = |y: &[f64]| {
        let (x, v) = y.split_at(D);
        mechanical_energy(
            robot,
            &SVector::from_column_slice(x),
            &SVector::from_column_slice(v),
        )
        .unwrap()
    };
    let (mut ahead, mut behind) = (start.clone(), start);
    rk4.step(&mut system, 0.0, &mut ahead, h).unwrap();
    rk4.step(&mut system, 0.0, &mut behind, -h).unwrap();
    let de_dt = (energy(&ahead) - energy(&behind)) / (2.0 * h);
    (de_dt - power).abs() / power.abs()
}

/// Every case's robot without gravity and with joint friction.
fn with_friction<R: Kind<D>, const D: usize>(f: impl Fn(&R, &State<D>) -> f64) -> f64 {
    worst::<R, D>(|robot, s| {
        let weightless = robot.with_gravity([0.0, 0.0]).unwrap();
        f(&rubbing(&weightless), s)
    })
}

/// `robot` with active and passive joint friction of 0.02 and 0.05 N m s/rad.
fn rubbing<R: Mechanism<D>, const D: usize>(robot: &R) -> R {
    robot
        .with_damping(JointDamping {
            active: 0.02,
            passive: 0.05,
        })
        .unwrap()
}

#[test]
fn joint_friction_dissipates_exactly_its_power() {
    // Central differences of two RK4 steps at h = 1e-5: measured 5.0e-7 (point), 1.8e-8
    // (platform).
    let point = with_friction::<Robot, 2>(friction_power_error);
    let platform = with_friction::<PlatformRobot, 3>(friction_power_error);
    common::assert_band("point", point, 5.0e-7, 3.0);
    common::assert_band("platform", platform, 1.8e-8, 3.0);
}

/// `|Y theta - (M X_r'' + C X_r' + G)|` relative, for reference rates drawn from `rng`.
fn regressor_error<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (x, xdot): &State<D>,
    rng: &mut Rng,
) -> f64 {
    let xr_dot = SVector::<f64, D>::from_fn(|_, _| rng.uniform(-0.3, 0.3));
    let xr_ddot = SVector::<f64, D>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
    let (ts, motions) = task_space_at(robot, x, xdot).unwrap();
    let want = ts.m * xr_ddot + ts.c * xr_dot + ts.g;
    let y = Regressor::at(robot, (x, xdot), &motions[..robot.n()], (&xr_dot, &xr_ddot));
    let theta = DynamicParameters::of(robot);
    assert_eq!(theta.as_slice().len(), parameter_count(robot));
    assert_eq!(y.columns().len(), parameter_count(robot));
    (y.times(theta.as_slice()) - want).norm() / want.norm()
}

#[test]
fn the_regressor_times_the_parameters_is_the_model() {
    let rng = std::cell::RefCell::new(Rng::new(11));
    let point = worst::<Robot, 2>(|r, s| regressor_error(r, s, &mut rng.borrow_mut()));
    let platform = worst::<PlatformRobot, 3>(|r, s| regressor_error(r, s, &mut rng.borrow_mut()));
    // Round-off only (measured 6.4e-16 point, 4.1e-16 platform).
    eprintln!("point {point:e}, platform {platform:e}");
    assert!(point < 2e-15 && platform < 2e-15);
    assert_eq!(parameter_count(&Robot::paper()), 5 * 3 + 1);
    assert_eq!(parameter_count(&PlatformRobot::four_rrr()), 5 * 4 + 4);
}

/// The parameters that change when `robot` carries 0.2 kg more, and by how much.
fn payload_changes<R: Mechanism<D>, const D: usize>(robot: &R) -> Vec<(usize, f64)> {
    let before = DynamicParameters::of(robot);
    let after = DynamicParameters::of(&robot.with_added_payload(0.2).unwrap());
    before
        .as_slice()
        .iter()
        .zip(after.as_slice())
        .enumerate()
        .filter(|(_, (a, b))| (*b - *a).abs() > 1e-12)
        .map(|(i, (a, b))| (i, b - a))
        .collect()
}

#[test]
fn a_payload_changes_only_the_end_effector_mass() {
    for (kind, changes, n) in [
        ("point", payload_changes(&Robot::paper()), 3),
        ("3-RRR", payload_changes(&PlatformRobot::three_rrr()), 3),
        ("4-RRR", payload_changes(&PlatformRobot::four_rrr()), 4),
    ] {
        assert_eq!(changes.len(), 1, "{kind}: {changes:?}");
        assert_eq!(
            changes[0].0,
            5 * n,
            "{kind}: the end effector's mass is first"
        );
        assert!((changes[0].1 - 0.2).abs() < 1e-12, "{kind}: {changes:?}");
    }
}
