//! Shared test helpers: a deterministic RNG and random well-conditioned states of a preset.
#![allow(dead_code)]

use parallel_npd::prelude::*;
use nalgebra::Vector2;
use parallel_npd::robot::Robot;

/// xorshift64*: deterministic, no dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub const PRESETS: [&str; 3] = parallel_npd::robot::PRESET_NAMES;

/// Random `(X, X')` near the preset's home, each with every branch reachable, away from branch
/// singularities and with a well-conditioned S.
pub fn random_states(name: &str, count: usize, seed: u64) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    let robot = Robot::preset(name).unwrap();
    let home = Robot::preset_home(name).unwrap();
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    while out.len() < count {
        let x = home + Vector2::new(rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04));
        let Ok(q) = robot.ik(&x) else { continue };
        let s = robot.singularity(&q);
        if s.cond_s > 20.0 || s.min_abs_sin_phi < 0.2 {
            continue;
        }
        let v = Vector2::new(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
        out.push((x, v));
    }
    out
}

/// Asserts that `value` lies within a factor `factor` of the `measured` reference value
/// (two-sided: a too-good value means the test no longer exercises what it claims). With
/// `PARALLEL_NPD_REMEASURE` set it only prints the value, to measure the references again
/// after a change of the model.
pub fn assert_band(what: &str, value: f64, measured: f64, factor: f64) {
    eprintln!("{what}: {value:.4e} (reference {measured:.4e}, band x{factor})");
    if std::env::var_os("PARALLEL_NPD_REMEASURE").is_some() {
        return;
    }
    assert!(
        value >= measured / factor && value <= measured * factor,
        "{what} = {value:.4e}, outside [{:.4e}, {:.4e}]",
        measured / factor,
        measured * factor
    );
}

/// PD + gravity (eq. 14) on the paper robot towards X_d = (0.1, 0.24), Kp = 15, Kd = 0.5.
pub fn pd_gravity_loop(robot: &Robot) -> parallel_npd::control::ControlLoop {
    use parallel_npd::control::{ControlLoop, Controller, PdGravity, Target};
    let m = robot.n();
    let law = PdGravity::new(
        robot.clone(),
        nalgebra::Matrix2::identity() * 15.0,
        nalgebra::DMatrix::identity(m, m) * 0.5,
    )
    .unwrap();
    let target = Target::fixed(Vector2::new(0.1, 0.24)).unwrap();
    ControlLoop::new(Controller::fixed(law), target, None).unwrap()
}

/// A weak joint-space spring (k = 3, d = 0.01) holding the active joints at the angles of `x0`:
/// the robot sags and swings.
pub fn weak_spring_loop(robot: &Robot, x0: Vector2<f64>) -> parallel_npd::control::ControlLoop {
    use parallel_npd::control::{ControlLoop, Controller, JointPd, Target};
    let law = JointPd::spring(robot.clone(), 3.0, 0.01).unwrap();
    ControlLoop::new(Controller::fixed(law), Target::fixed(x0).unwrap(), None).unwrap()
}

/// The largest distance between the end effectors of two runs at equal samples, m.
pub fn max_dx<const D: usize>(
    a: &parallel_npd::runner::Trace<D>,
    b: &parallel_npd::runner::Trace<D>,
) -> f64 {
    a.samples
        .iter()
        .zip(&b.samples)
        .map(|(p, q)| (p.x[0] - q.x[0]).hypot(p.x[1] - q.x[1]))
        .fold(0.0, f64::max)
}

/// `robot` with `change` made to its description, checked again by `Robot::new`.
pub fn edited(
    robot: Robot,
    change: impl FnOnce(&mut parallel_npd::robot::RobotDescription),
) -> Result<Robot, parallel_npd::robot::ModelError> {
    let mut d = robot.into_description();
    change(&mut d);
    Robot::new(d)
}

/// A random platform robot with `k` branches assembled at `pose`: random attachment points,
/// link lengths, masses, inertias and centres of mass (the platform's off its origin), each
/// base placed where its branch reaches its attachment point with a bent elbow.
pub fn random_platform_robot(
    rng: &mut Rng,
    k: usize,
    pose: &nalgebra::Vector3<f64>,
) -> parallel_npd::robot::PlatformRobot {
    use parallel_npd::robot::{
        Branch, ElbowMode, Platform, PlatformBranch, PlatformDescription, PlatformRobot,
    };
    let mut u = |lo: f64, hi: f64| rng.uniform(lo, hi);
    let branches = (0..k)
        .map(|i| {
            let angle = std::f64::consts::TAU * (i as f64 + u(-0.3, 0.3)) / k as f64;
            let radius = u(0.02, 0.06);
            let attach = [radius * angle.cos(), radius * angle.sin()];
            let (a, b) = (u(0.07, 0.14), u(0.07, 0.14));
            let (s, c) = pose[2].sin_cos();
            let tip = Vector2::new(
                pose[0] + c * attach[0] - s * attach[1],
                pose[1] + s * attach[0] + c * attach[1],
            );
            let reach = u((a - b).abs() + 0.03, a + b - 0.03);
            let out = angle + u(-0.4, 0.4);
            let base = tip + reach * Vector2::new(out.cos(), out.sin());
            let elbow = if u(-1.0, 1.0) > 0.0 {
                ElbowMode::Positive
            } else {
                ElbowMode::Negative
            };
            PlatformBranch {
                links: Branch {
                    base: [base[0], base[1]],
                    a,
                    b,
                    a_c: a * u(0.2, 0.8),
                    b_c: b * u(0.2, 0.8),
                    m1: u(0.2, 0.8),
                    m2: u(0.2, 0.8),
                    i1: u(1e-4, 8e-4),
                    i2: u(1e-4, 8e-4),
                    elbow,
                },
                attach,
            }
        })
        .collect();
    let desc = PlatformDescription {
        branches,
        platform: Platform {
            mass: u(0.1, 0.6),
            com: [u(-0.01, 0.01), u(-0.01, 0.01)],
            inertia: u(5e-5, 5e-4),
        },
        gravity: [u(-2.0, 2.0), -9.8],
        damping: Default::default(),
    };
    PlatformRobot::new(desc).unwrap()
}

/// Random `(X, X')` of a platform robot: poses within `reach` m and `10 reach` rad of home,
/// twists within 0.2 m/s and 2 rad/s.
pub fn random_platform_states(
    rng: &mut Rng,
    count: usize,
    reach: f64,
) -> Vec<(nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)> {
    (0..count)
        .map(|_| {
            let mut u = |s: f64| rng.uniform(-s, s);
            let x = nalgebra::Vector3::new(u(reach), u(reach), u(10.0 * reach));
            let xdot = nalgebra::Vector3::new(u(0.2), u(0.2), u(2.0));
            (x, xdot)
        })
        .collect()
}
