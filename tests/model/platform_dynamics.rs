//! The platform robots' analytic model, every identity of today's point-robot model checked on
//! random states of both presets and of random platform robots: Property 1 (`M` symmetric
//! positive definite), Property 2 (`M' = C + C^T`, `M'` by central differences along the
//! motion), the kinetic energy against a body-by-body sum with joint rates from finite
//! differences of the inverse kinematics, `G` as the gradient of the potential, energy
//! conserved by RK4 without torques (fourth order in dt) and the work of constant torques equal
//! to the energy they add; the regressor `Y theta` equal to `M X_r'' + C X_r' + G`.

use nalgebra::{Matrix3, Vector2, Vector3};
use parallel_npd::model::{
    PlatformDynamics, PlatformRegressor, Rk4, platform_energy, platform_parameter_count,
    platform_parameters, platform_potential, platform_task_space,
};
use parallel_npd::robot::{
    Branch, ElbowMode, Platform, PlatformBranch, PlatformDescription, PlatformPose, PlatformRobot,
};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// A fixed linear congruential sequence in [-1, 1).
struct Draws(u64);

impl Draws {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn within(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * 0.5 * (self.next() + 1.0)
    }
}

/// A random platform robot with `k` branches assembled at `pose`: random attachment points,
/// link lengths, masses, inertias, centres of mass (the platform's off its origin), each base
/// placed where its branch reaches the attachment point with a bent elbow.
fn random_robot(d: &mut Draws, k: usize, pose: &PlatformPose) -> PlatformRobot {
    let branches = (0..k)
        .map(|i| {
            let angle = std::f64::consts::TAU * (i as f64 + 0.3 * d.next()) / k as f64;
            let radius = d.within(0.02, 0.06);
            let attach = [radius * angle.cos(), radius * angle.sin()];
            let (a, b) = (d.within(0.07, 0.14), d.within(0.07, 0.14));
            let (s, c) = pose[2].sin_cos();
            let tip = Vector2::new(
                pose[0] + c * attach[0] - s * attach[1],
                pose[1] + s * attach[0] + c * attach[1],
            );
            let reach = d.within((a - b).abs() + 0.03, a + b - 0.03);
            let out = angle + 0.4 * d.next();
            let base = tip + reach * Vector2::new(out.cos(), out.sin());
            let elbow = if d.next() > 0.0 {
                ElbowMode::Positive
            } else {
                ElbowMode::Negative
            };
            PlatformBranch {
                links: Branch {
                    base: [base[0], base[1]],
                    a,
                    b,
                    a_c: a * d.within(0.2, 0.8),
                    b_c: b * d.within(0.2, 0.8),
                    m1: d.within(0.2, 0.8),
                    m2: d.within(0.2, 0.8),
                    i1: d.within(1e-4, 8e-4),
                    i2: d.within(1e-4, 8e-4),
                    elbow,
                },
                attach,
            }
        })
        .collect();
    let desc = PlatformDescription {
        branches,
        platform: Platform {
            mass: d.within(0.1, 0.6),
            com: [0.01 * d.next(), 0.01 * d.next()],
            inertia: d.within(5e-5, 5e-4),
        },
        gravity: [2.0 * d.next(), -9.8],
        damping: Default::default(),
    };
    PlatformRobot::new(desc).expect("a random robot is valid")
}

/// States `(robot, X, X')`: both presets near home and random 3- and 4-branch robots.
fn states() -> Vec<(PlatformRobot, PlatformPose, Vector3<f64>)> {
    let mut d = Draws(7);
    let mut out = Vec::new();
    for _ in 0..10 {
        for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
            let x = Vector3::new(0.01 * d.next(), 0.01 * d.next(), 0.1 * d.next());
            let xdot = Vector3::new(0.2 * d.next(), 0.2 * d.next(), 2.0 * d.next());
            out.push((robot, x, xdot));
        }
        for k in [3, 4, 5] {
            let x = Vector3::new(0.05 * d.next(), 0.05 * d.next(), 0.5 * d.next());
            let robot = random_robot(&mut d, k, &x);
            let xdot = Vector3::new(0.2 * d.next(), 0.2 * d.next(), 2.0 * d.next());
            out.push((robot, x, xdot));
        }
    }
    out
}

#[test]
fn property_1_the_inertia_is_symmetric_positive_definite() -> TestResult {
    for (robot, x, xdot) in states() {
        let (ts, _) = platform_task_space(&robot, &x, &xdot)?;
        let asym = (ts.m - ts.m.transpose()).amax() / ts.m.amax();
        assert!(asym < 1e-14, "asymmetry {asym}");
        let eig = ts.m.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "eigenvalues {eig}");
    }
    Ok(())
}

/// `M(X + h X') - M(X - h X')` over `2h`: `M'` along the motion.
fn m_rate(robot: &PlatformRobot, x: &PlatformPose, xdot: &Vector3<f64>) -> Matrix3<f64> {
    let h = 1e-6;
    let m = |x: PlatformPose| platform_task_space(robot, &x, xdot).map(|(ts, _)| ts.m);
    match (m(x + h * xdot), m(x - h * xdot)) {
        (Ok(a), Ok(b)) => (a - b) / (2.0 * h),
        _ => Matrix3::from_element(f64::NAN),
    }
}

#[test]
fn property_2_the_inertia_rate_is_c_plus_its_transpose() -> TestResult {
    let mut worst: f64 = 0.0;
    for (robot, x, xdot) in states() {
        let (ts, _) = platform_task_space(&robot, &x, &xdot)?;
        let m_dot = m_rate(&robot, &x, &xdot);
        let err = (m_dot - ts.c - ts.c.transpose()).amax() / m_dot.amax().max(1e-3);
        worst = worst.max(err);
    }
    // Central differences at h = 1e-6: measured 3.7e-9 relative.
    assert!(
        (1.2e-9..1.1e-8).contains(&worst),
        "relative error {worst:e}"
    );
    Ok(())
}

/// The kinetic energy summed body by body: each link's centre-of-mass velocity and spin from
/// joint rates by central differences of the inverse kinematics, and the platform's.
fn kinetic_energy_by_bodies(robot: &PlatformRobot, x: &PlatformPose, xdot: &Vector3<f64>) -> f64 {
    let h = 1e-6;
    let (ahead, behind) = (robot.ik(&(x + h * xdot)), robot.ik(&(x - h * xdot)));
    let (Ok(ahead), Ok(behind), Ok(here)) = (ahead, behind, robot.ik(x)) else {
        return f64::NAN;
    };
    let rate = |a: f64, b: f64| parallel_npd_wrap(a - b) / (2.0 * h);
    let mut ke = 0.0;
    for (i, br) in robot.branches().iter().enumerate() {
        let l = &br.links;
        let td = rate(ahead.theta[i], behind.theta[i]);
        let pd = rate(ahead.phi[i], behind.phi[i]);
        let (t, p) = (here.theta[i], here.phi[i]);
        let e = |angle: f64| Vector2::new(-angle.sin(), angle.cos());
        let v1 = l.a_c * td * e(t);
        let v2 = l.a * td * e(t) + l.b_c * (td + pd) * e(t + p);
        ke += 0.5 * (l.m1 * v1.norm_squared() + l.i1 * td * td);
        ke += 0.5 * (l.m2 * v2.norm_squared() + l.i2 * (td + pd).powi(2));
    }
    let p = robot.platform();
    let vc = robot.platform_point_velocity(&Vector2::from(p.com), x, xdot);
    ke + 0.5 * (p.mass * vc.norm_squared() + p.inertia * xdot[2] * xdot[2])
}

fn parallel_npd_wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

#[test]
fn the_kinetic_energy_is_the_sum_over_bodies() -> TestResult {
    let mut worst: f64 = 0.0;
    for (robot, x, xdot) in states() {
        let (ts, _) = platform_task_space(&robot, &x, &xdot)?;
        let model = 0.5 * xdot.dot(&(ts.m * xdot));
        let bodies = kinetic_energy_by_bodies(&robot, &x, &xdot);
        worst = worst.max((model - bodies).abs() / bodies);
    }
    // Central differences of the angles at h = 1e-6: measured 2.5e-10 relative.
    assert!((8e-11..8e-10).contains(&worst), "relative error {worst:e}");
    Ok(())
}

#[test]
fn gravity_is_the_gradient_of_the_potential() -> TestResult {
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for (robot, x, _) in states() {
        let (ts, _) = platform_task_space(&robot, &x, &Vector3::zeros())?;
        for j in 0..3 {
            let mut dx = Vector3::zeros();
            dx[j] = h;
            let du = (platform_potential(&robot, &(x + dx))?
                - platform_potential(&robot, &(x - dx))?)
                / (2.0 * h);
            worst = worst.max((du - ts.g[j]).abs() / ts.g.amax());
        }
    }
    // Central differences at h = 1e-6: measured 1.5e-10 relative.
    assert!(
        (5e-11..4.5e-10).contains(&worst),
        "relative error {worst:e}"
    );
    Ok(())
}

/// The largest energy change of an unforced motion of `robot` from `y0` (pose and twist) over
/// `duration` at `dt`.
fn swing_drift(robot: &PlatformRobot, y0: [f64; 6], dt: f64, duration: f64) -> f64 {
    let mut sys = PlatformDynamics::new(robot.clone());
    let mut rk4 = Rk4::new(6);
    let mut y = y0;
    let energy = |y: &[f64; 6]| {
        let x = Vector3::new(y[0], y[1], y[2]);
        platform_energy(robot, &x, &Vector3::new(y[3], y[4], y[5])).unwrap_or(f64::NAN)
    };
    let e0 = energy(&y);
    let mut worst: f64 = 0.0;
    for step in 0..(duration / dt).round() as usize {
        if rk4.step(&mut sys, step as f64 * dt, &mut y, dt).is_err() {
            return f64::NAN;
        }
        worst = worst.max((energy(&y) - e0).abs());
    }
    worst
}

#[test]
fn an_unforced_motion_conserves_energy_to_fourth_order() -> TestResult {
    // Under gravity from rest (falling: 0.1 s, before a branch stretches out), and without
    // gravity from a twist (0.2 s).
    let falling = [0.01, -0.01, 0.1, 0.0, 0.0, 0.0];
    let coasting = [0.0, 0.0, 0.0, 0.1, -0.05, 2.0];
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        let weightless = robot.with_gravity([0.0, 0.0])?;
        for (name, robot, y0, duration) in [
            ("falling", &robot, falling, 0.1),
            ("coasting", &weightless, coasting, 0.2),
        ] {
            let coarse = swing_drift(robot, y0, 1e-3, duration);
            let fine = swing_drift(robot, y0, 5e-4, duration);
            let ratio = coarse / fine;
            eprintln!(
                "k = {} {name}: drift {coarse:e} J at 1 ms, {fine:e} J at 0.5 ms",
                robot.k()
            );
            // Fourth order: halving dt divides the drift by about 16.
            assert!(
                (10.0..26.0).contains(&ratio),
                "k = {} {name}: ratio {ratio}",
                robot.k()
            );
            assert!(fine < 1e-7, "k = {} {name}: drift {fine:e} J", robot.k());
        }
    }
    Ok(())
}

#[test]
fn constant_torques_add_their_work() -> TestResult {
    let dt = 5e-4;
    let mut worst: f64 = 0.0;
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        // Without gravity, so that the robot stays near home while the torques push it.
        let robot = robot.with_gravity([0.0, 0.0])?;
        let mut sys = PlatformDynamics::new(robot.clone());
        sys.tau = (0..robot.k()).map(|i| 0.02 * (i as f64 - 1.2)).collect();
        let mut rk4 = Rk4::new(6);
        let x0 = Vector3::new(0.0, 0.0, 0.0);
        let mut y = [0.0; 6];
        let e0 = platform_energy(&robot, &x0, &Vector3::zeros())?;
        let theta0 = robot.ik(&x0)?.theta;
        for step in 0..400 {
            rk4.step(&mut sys, step as f64 * dt, &mut y, dt)?;
        }
        let (x, xdot) = (
            Vector3::new(y[0], y[1], y[2]),
            Vector3::new(y[3], y[4], y[5]),
        );
        let theta = robot.ik(&x)?.theta;
        let work: f64 = sys
            .tau
            .iter()
            .zip(theta.iter().zip(&theta0))
            .map(|(t, (a, b))| t * (a - b))
            .sum();
        let gained = platform_energy(&robot, &x, &xdot)? - e0;
        assert!(work.abs() > 1e-3, "the torques did work: {work}");
        worst = worst.max((gained - work).abs() / work.abs());
    }
    // E - tau . theta is a constant of this motion: RK4 keeps it to 1e-14 relative (measured).
    assert!(worst < 1e-12, "relative error {worst:e}");
    Ok(())
}

#[test]
fn the_regressor_times_the_parameters_is_the_model() -> TestResult {
    let mut d = Draws(11);
    let mut worst: f64 = 0.0;
    for (robot, x, xdot) in states() {
        let xr_dot = Vector3::new(0.2 * d.next(), 0.2 * d.next(), 2.0 * d.next());
        let xr_ddot = Vector3::new(3.0 * d.next(), 3.0 * d.next(), 30.0 * d.next());
        let (ts, _) = platform_task_space(&robot, &x, &xdot)?;
        let want = ts.m * xr_ddot + ts.c * xr_dot + ts.g;
        let y = PlatformRegressor::solve(&robot, &x, &xdot, (&xr_dot, &xr_ddot))?;
        let theta = platform_parameters(&robot);
        assert_eq!(theta.len(), platform_parameter_count(robot.k()));
        assert_eq!(y.columns().len(), theta.len());
        let got = y.times(&theta);
        worst = worst.max((got - want).norm() / want.norm());
    }
    // Round-off only (measured 4e-16 relative).
    assert!(worst < 2e-15, "relative error {worst:e}");
    Ok(())
}

#[test]
fn a_payload_at_the_origin_changes_only_the_platform_mass() -> TestResult {
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        let (before, after) = (
            platform_parameters(&robot),
            platform_parameters(&robot.with_payload(0.2)?),
        );
        let mass = 5 * robot.k();
        for (i, (a, b)) in before.iter().zip(&after).enumerate() {
            let change = if i == mass { 0.2 } else { 0.0 };
            assert!((b - a - change).abs() < 1e-12, "parameter {i}: {a} -> {b}");
        }
    }
    Ok(())
}
