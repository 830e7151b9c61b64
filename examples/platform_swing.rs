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

use nalgebra::Vector3;
use parallel_npd::model::{PlatformDynamics, Rk4};
use parallel_npd::robot::{PlatformPose, PlatformRobot};
use std::f64::consts::{PI, TAU};

/// The spring's stiffness and damping, N m/rad and N m s/rad.
const KQ: f64 = 20.0;
const KD: f64 = 0.05;
/// The step, s.
const DT: f64 = 1e-3;

/// The platform's path at every step of a `duration`-second swing of `robot` from `x0`.
pub fn swing(
    robot: &PlatformRobot,
    x0: &PlatformPose,
    duration: f64,
    dt: f64,
) -> anyhow::Result<Vec<[f64; 3]>> {
    let theta0 = robot.ik(x0)?.theta;
    let mut sys = PlatformDynamics::new(robot.clone());
    let mut rk4 = Rk4::new(6);
    let mut y = [x0[0], x0[1], x0[2], 0.0, 0.0, 0.0];
    let steps = (duration / dt).round() as usize;
    let mut path = vec![[y[0], y[1], y[2]]];
    for step in 0..steps {
        let x = Vector3::new(y[0], y[1], y[2]);
        let m = robot.ik(&x)?;
        let theta_dot = &m.s * Vector3::new(y[3], y[4], y[5]);
        for i in 0..robot.k() {
            // The inverse kinematics gives principal values: the spring sees the angle's change.
            let change = (m.theta[i] - theta0[i] + PI).rem_euclid(TAU) - PI;
            sys.tau[i] = -KQ * change - KD * theta_dot[i];
        }
        rk4.step(&mut sys, step as f64 * dt, &mut y, dt)?;
        path.push([y[0], y[1], y[2]]);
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
    let m0 = robot.ik(&x0)?;
    if json {
        let out = serde_json::json!({
            "robot": robot.description(),
            "x0": x0.as_slice(),
            "q0": m0.theta.iter().chain(&m0.phi).collect::<Vec<_>>(),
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
            robot.k(),
            extent(0),
            extent(1),
            extent(2)
        );
    }
    Ok(())
}
