//! A swing of a platform robot on the analytic model, for the Pinocchio comparison
//! (`peers/pinocchio/platform_swing.py`): the robot from its home pose under a joint-space
//! spring on the actuated joints about their home angles (`tau_i = -Kq (theta_i - theta_i0) -
//! Kd theta_i'`, sampled every step and held over it), gravity making the platform sag, turn
//! and swing, RK4 at `dt`.
//!
//! `cargo run --release --example platform_swing -- [three_rrr|four_rrr] [DURATION] [--json]`
//!
//! With `--json` it prints the robot's description, the initial joint angles, the law and the
//! platform's path `[x, y, psi]` at every step; without, the path's extent.

use nalgebra::{SVector, Vector3};
use parallel_npd::model::{OpenLoop, Rk4};
use parallel_npd::robot::{MAX_BRANCHES, Mechanism, PlatformRobot};
use std::f64::consts::{PI, TAU};

/// The spring's stiffness and damping, N m/rad and N m s/rad.
const KQ: f64 = 20.0;
const KD: f64 = 0.05;
/// The step, s.
const DT: f64 = 1e-3;

/// The task coordinates at every step of a `duration`-second swing of `robot` from `x0` (any
/// kind of robot: the platform's pose here).
pub fn swing<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x0: &SVector<f64, D>,
    duration: f64,
    dt: f64,
) -> anyhow::Result<Vec<SVector<f64, D>>> {
    let (n, q0) = (robot.n(), robot.ik(x0)?);
    let mut sys = OpenLoop::new(robot.clone(), &[0.0; MAX_BRANCHES][..n]);
    let mut rk4 = Rk4::new(2 * D);
    let mut y: Vec<f64> = x0
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, D))
        .collect();
    let steps = (duration / dt).round() as usize;
    let mut path = vec![*x0];
    for step in 0..steps {
        let x = SVector::<f64, D>::from_column_slice(&y[..D]);
        let xdot = SVector::<f64, D>::from_column_slice(&y[D..]);
        let q = robot.ik(&x)?;
        let mut theta_dot = [0.0; MAX_BRANCHES];
        robot.s_at(&q, &x)?.mul(&xdot, &mut theta_dot[..n]);
        let mut tau = [0.0; MAX_BRANCHES];
        for i in 0..n {
            // The inverse kinematics gives principal values: the spring sees the angle's change.
            let change = (q.theta(i) - q0.theta(i) + PI).rem_euclid(TAU) - PI;
            tau[i] = -KQ * change - KD * theta_dot[i];
        }
        sys.set_torques(&tau[..n]);
        rk4.step(&mut sys, step as f64 * dt, &mut y, dt)?;
        path.push(SVector::from_column_slice(&y[..D]));
    }
    Ok(path)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let mut plain = args.iter().filter(|a| !a.starts_with("--"));
    let robot = match plain.next().map(String::as_str) {
        None | Some("three_rrr") => PlatformRobot::three_rrr(),
        Some("four_rrr") => PlatformRobot::four_rrr(),
        Some(other) => anyhow::bail!("robot: `{other}` is not three_rrr or four_rrr"),
    };
    let duration: f64 = plain.next().map_or(Ok(1.0), |d| d.parse())?;
    let x0 = Vector3::zeros();
    let start = std::time::Instant::now();
    let path = swing(&robot, &x0, duration, DT)?;
    let us_per_step = 1e6 * start.elapsed().as_secs_f64() * DT / duration;
    let q0 = robot.ik(&x0)?;
    let path: Vec<[f64; 3]> = path.into_iter().map(Into::into).collect();
    if json {
        let out = serde_json::json!({
            "robot": robot.description(),
            "x0": x0.as_slice(),
            "q0": q0.as_slice(),
            "dt": DT,
            "law": {"kq": KQ, "kd": KD},
            "x": path,
            "us_per_step": us_per_step,
        });
        println!("{out}");
    } else {
        let extent = |j: usize| {
            let v = path.iter().map(|p| p[j]);
            v.clone().fold(f64::INFINITY, f64::min)..v.fold(f64::NEG_INFINITY, f64::max)
        };
        println!(
            "{} branches, {duration} s at dt = {DT} s ({us_per_step:.1} us/step): x in {:.4?} m, \
             y in {:.4?} m, psi in {:.4?} rad",
            robot.n(),
            extent(0),
            extent(1),
            extent(2)
        );
    }
    Ok(())
}
