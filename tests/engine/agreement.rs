//! The engine against the analytic model under the same controller from the same state, each
//! check written once and run on every kind of robot (the paper robot; the 3-RRR and 4-RRR
//! platforms): PD with exact gravity to a set point at 1 ms and 0.1 ms, a weak joint spring
//! letting the robot sag and swing, with joint friction and with impulse joints, the law held
//! over several steps, a turned and a shifted base, the neural PD of the shipped scenes, and
//! the recording hook. Every agreement is asserted within a band of about 3x around the
//! measured value (`PARALLEL_NPD_REMEASURE=1 cargo test --release --test engine -- --nocapture`
//! prints them), so a regression, or a run that stopped exercising the engine, fails.

use crate::common::{self, TestKind, assert_band};
use nalgebra::{DMatrix, SMatrix, SVector, Vector3};
use parallel_npd::control::{ControlLoop, Controller, JointPd, PdGravity, Target};
use parallel_npd::engine::{BasePose, JointModel};
use parallel_npd::prelude::*;
use parallel_npd::robot::{JointDamping, PlatformRobot, Robot};
use parallel_npd::runner::{EngineConfig, EngineSim, ModelKind, Trace};
use parallel_npd::scene;
use parallel_npd::verify::{Agreement, compare_traces, run_both_models};

/// The laws the checks run on a kind.
trait Agree<const D: usize>: TestKind<D> {
    /// PD + exact gravity (eq. 14) towards a set point near the start.
    fn pd_gravity(&self) -> ControlLoop<D>;
    /// A weak joint spring holding the active joints at their angles at the start: the robot
    /// sags and swings.
    fn spring(&self) -> ControlLoop<D>;
}

impl Agree<2> for Robot {
    fn pd_gravity(&self) -> ControlLoop<2> {
        common::pd_gravity_loop(self)
    }
    fn spring(&self) -> ControlLoop<2> {
        common::weak_spring_loop(self, self.start_and_goal().0)
    }
}

impl Agree<3> for PlatformRobot {
    fn pd_gravity(&self) -> ControlLoop<3> {
        let kp = SMatrix::from_diagonal(&Vector3::new(400.0, 400.0, 0.8));
        let kd = DMatrix::identity(self.n(), self.n()) * 0.2;
        let law = PdGravity::new(self.clone(), kp, kd).unwrap();
        let target = Target::fixed(Vector3::new(0.005, -0.003, 0.05)).unwrap();
        ControlLoop::new(Controller::fixed(law), target, None).unwrap()
    }
    fn spring(&self) -> ControlLoop<3> {
        let law = JointPd::spring(self.clone(), 20.0, 0.05).unwrap();
        let target = Target::fixed(self.start_and_goal().0).unwrap();
        ControlLoop::new(Controller::fixed(law), target, None).unwrap()
    }
}

fn config(dt: f64, substeps: usize) -> EngineConfig {
    EngineConfig {
        dt,
        solver_iterations: 4,
        control_substeps: substeps,
        ..Default::default()
    }
}

/// The engine's and the analytic model's runs of `make` on `robot` from its start at rest.
fn both<R: Agree<D>, const D: usize>(
    robot: &R,
    make: &dyn Fn() -> ControlLoop<D>,
    (config, base): (EngineConfig, BasePose),
    duration: f64,
) -> (Trace<D>, Trace<D>, Agreement) {
    let x0 = robot.start_and_goal().0;
    let (te, ta) = run_both_models(robot, make, (x0, SVector::zeros()), base, config, duration)
        .unwrap_or_else(|e| panic!("run failed: {e}"));
    let a = compare_traces(&te, &ta);
    assert_eq!(a.samples, te.samples.len(), "compared over the whole run");
    (te, ta, a)
}

/// The measured `(position m, orientation rad (platforms), loop gap m)` of an agreement.
type Measured = (f64, f64, f64);

fn assert_agreement(what: &str, a: &Agreement, (dx, dpsi, gap): Measured) {
    assert_band(&format!("{what}: max |dX| (m)"), a.max_dx_m, dx, 3.0);
    if let Some(d) = a.max_dpsi_rad {
        assert_band(&format!("{what}: max |dpsi| (rad)"), d, dpsi, 3.0);
    }
    assert_band(&format!("{what}: loop gap (m)"), a.max_loop_gap_m, gap, 3.0);
}

/// Runs `check` on every preset of kind `R` with its measured values, in preset order.
fn each<R: Agree<D>, const D: usize>(measured: &[Measured], check: impl Fn(&str, &R, Measured)) {
    let presets = R::presets();
    assert_eq!(presets.len(), measured.len());
    for ((name, robot), m) in presets.iter().zip(measured) {
        check(name, robot, *m);
    }
}

fn pd_gravity_at_1ms<R: Agree<D>, const D: usize>(name: &str, robot: &R, m: Measured) {
    let (_, ta, a) = both(
        robot,
        &|| robot.pd_gravity(),
        (config(1e-3, 1), BasePose::default()),
        2.0,
    );
    assert_agreement(&format!("{name} PD + gravity, 1 ms"), &a, m);
    // The run converges towards its set point.
    let (first, last) = (&ta.samples[0], ta.samples.last().unwrap());
    assert!(
        last.error_norm() < 0.8 * first.error_norm(),
        "{name}: {}",
        last.error_norm()
    );
}

#[test]
fn pd_gravity_engine_matches_analytic_at_1ms() {
    each::<Robot, 2>(&[(4.3e-6, 0.0, 1.5e-6)], pd_gravity_at_1ms);
    each::<PlatformRobot, 3>(
        &[(9.8e-6, 8.9e-5, 1.05e-6), (9.0e-6, 8.9e-5, 1.84e-6)],
        pd_gravity_at_1ms,
    );
}

fn pd_gravity_at_0_1ms<R: Agree<D>, const D: usize>(name: &str, robot: &R, m: Measured) {
    let (_, _, a) = both(
        robot,
        &|| robot.pd_gravity(),
        (config(1e-4, 1), BasePose::default()),
        2.0,
    );
    assert_band(
        &format!("{name} dt = 0.1 ms: max |dX| (m)"),
        a.max_dx_m,
        m.0,
        3.0,
    );
}

#[test]
fn pd_gravity_engine_matches_analytic_at_0_1ms() {
    // In f32 the engine's rounding dominates at this step; in f64 its first-order error does.
    let f64_engine = cfg!(feature = "f64");
    let point = if f64_engine { 0.39e-6 } else { 18e-6 };
    each::<Robot, 2>(&[(point, 0.0, 0.0)], pd_gravity_at_0_1ms);
    let platform = if f64_engine {
        [9.7e-7, 8.9e-7]
    } else {
        [1.48e-5, 1.25e-5]
    };
    each::<PlatformRobot, 3>(
        &[(platform[0], 0.0, 0.0), (platform[1], 0.0, 0.0)],
        pd_gravity_at_0_1ms,
    );
}

/// The largest distance from the start and the largest speed after 0.5 s of a run, m and m/s.
fn swing_size<const D: usize>(trace: &Trace<D>) -> (f64, f64) {
    let start = trace.samples[0].x;
    let planar = |v: &SVector<f64, D>| v[0].hypot(v[1]);
    let travel = trace
        .samples
        .iter()
        .map(|s| planar(&(s.x - start)))
        .fold(0.0, f64::max);
    let late = trace
        .samples
        .iter()
        .filter(|s| s.t > 0.5)
        .map(|s| planar(&s.xdot))
        .fold(0.0, f64::max);
    (travel, late)
}

fn a_swing<R: Agree<D>, const D: usize>(name: &str, robot: &R, m: Measured) {
    let (_, ta, a) = both(
        robot,
        &|| robot.spring(),
        (config(1e-3, 1), BasePose::default()),
        1.0,
    );
    let (travel, late) = swing_size(&ta);
    eprintln!("{name} swing: travel {travel} m, late speed {late} m/s");
    assert!(travel >= 8e-3, "{name}: swing amplitude {travel} m");
    assert!(late > 0.03, "{name}: still swinging, late speed {late} m/s");
    assert_agreement(&format!("{name} swing"), &a, m);
}

#[test]
fn a_weak_spring_swing_in_the_engine_matches_the_model() {
    each::<Robot, 2>(&[(0.34e-3, 0.0, 2.4e-6)], a_swing);
    each::<PlatformRobot, 3>(
        &[(1.0e-4, 1.58e-4, 1.28e-6), (1.26e-4, 3.62e-4, 3.25e-6)],
        a_swing,
    );
}

fn a_swing_with_friction<R: Agree<D>, const D: usize>(name: &str, robot: &R, m: Measured) {
    // The description's damping replaces rapier's default on every multibody dof; the
    // analytic model applies the same viscous torques.
    let friction = robot
        .with_damping(JointDamping {
            active: 0.01,
            passive: 0.01,
        })
        .unwrap();
    let setup = (config(1e-3, 1), BasePose::default());
    let (te, _, a) = both(&friction, &|| friction.spring(), setup, 1.0);
    assert_agreement(&format!("{name} swing with friction"), &a, m);
    // The friction changes the motion by much more than the engine's error, and slows it.
    let (free, _, _) = both(robot, &|| robot.spring(), setup, 1.0);
    let d = compare_traces(&free, &te);
    assert!(
        d.max_dx_m > 5.0 * a.max_dx_m,
        "{name}: friction changed X by {} m",
        d.max_dx_m
    );
    assert!(
        swing_size(&te).1 < swing_size(&free).1,
        "{name}: friction slows the swing"
    );
}

#[test]
fn joint_friction_from_the_description_matches_in_the_engine() {
    each::<Robot, 2>(&[(7.1e-5, 0.0, 2.1e-6)], a_swing_with_friction);
    each::<PlatformRobot, 3>(
        &[(7.0e-5, 1.21e-4, 1.23e-6), (7.7e-5, 2.16e-4, 3.13e-6)],
        a_swing_with_friction,
    );
}

fn a_swing_on_impulse_joints<R: Agree<D>, const D: usize>(name: &str, robot: &R, m: Measured) {
    let config = EngineConfig {
        joints: JointModel::Impulse,
        ..config(1e-3, 1)
    };
    let (_, _, a) = both(
        robot,
        &|| robot.spring(),
        (config, BasePose::default()),
        1.0,
    );
    assert_agreement(&format!("{name} swing, impulse joints"), &a, m);
}

#[test]
fn the_swing_with_impulse_joints_matches_the_model() {
    each::<Robot, 2>(&[(3.6e-4, 0.0, 3.1e-6)], a_swing_on_impulse_joints);
    each::<PlatformRobot, 3>(
        &[(1.0e-4, 2.09e-4, 4.9e-6), (1.24e-4, 4.0e-4, 6.5e-6)],
        a_swing_on_impulse_joints,
    );
}

fn held_over_five_steps<R: Agree<D>, const D: usize>(name: &str, robot: &R, m: Measured) {
    // The law sampled every 5 ms and held over five physics steps on both models.
    let (te, _, a) = both(
        robot,
        &|| robot.pd_gravity(),
        (config(1e-3, 5), BasePose::default()),
        2.0,
    );
    assert_band(
        &format!("{name} control every 5 steps: max |dX| (m)"),
        a.max_dx_m,
        m.0,
        3.0,
    );
    // Holding the torque changes the motion by more than the engine's error.
    let (every_step, _, _) = both(
        robot,
        &|| robot.pd_gravity(),
        (config(1e-3, 1), BasePose::default()),
        2.0,
    );
    let d = compare_traces(&every_step, &te);
    assert!(
        d.max_dx_m > 2.0 * a.max_dx_m,
        "{name}: a 5 ms period changed X by {} m",
        d.max_dx_m
    );
}

#[test]
fn a_control_period_of_several_steps_matches_too() {
    each::<Robot, 2>(&[(4.3e-6, 0.0, 0.0)], held_over_five_steps);
    each::<PlatformRobot, 3>(
        &[(1.0e-5, 0.0, 0.0), (9.1e-6, 0.0, 0.0)],
        held_over_five_steps,
    );
}

fn a_turned_base<R: Agree<D>, const D: usize>(name: &str, robot: &R, m: Measured) {
    // Gravity is turned into the robot frame, so the robot hangs differently, and the engine
    // (whose world gravity is the robot's turned back by the base angle: straight down) must
    // still agree with the model of the same robot under the turned gravity.
    let base = BasePose::new([0.4, 0.1], 0.5).unwrap();
    let (s, c) = (-0.5f64).sin_cos();
    let turned = robot.with_gravity([-s * -9.8, c * -9.8]).unwrap();
    let (_, _, a) = both(
        &turned,
        &|| turned.pd_gravity(),
        (config(1e-3, 1), base),
        2.0,
    );
    assert_band(
        &format!("{name} turned base: max |dX| (m)"),
        a.max_dx_m,
        m.0,
        3.0,
    );
}

#[test]
fn a_rotated_and_translated_base_matches_the_analytic_model() {
    each::<Robot, 2>(&[(4.3e-6, 0.0, 0.0)], a_turned_base);
    each::<PlatformRobot, 3>(&[(9.8e-6, 0.0, 0.0), (9.1e-6, 0.0, 0.0)], a_turned_base);
}

fn a_shifted_base<R: Agree<D>, const D: usize>(name: &str, robot: &R, _: Measured) {
    let run = |base: BasePose| {
        let x0 = robot.start_and_goal().0;
        let config = EngineConfig::default();
        let mut e = EngineSim::new(
            robot.clone(),
            robot.pd_gravity(),
            x0,
            SVector::zeros(),
            base,
            config,
        )
        .unwrap();
        e.run(0.5, 10).unwrap().trace
    };
    let d = compare_traces(
        &run(BasePose::default()),
        &run(BasePose::new([0.5, -0.25], 0.0).unwrap()),
    );
    assert_eq!(d.samples, 51);
    // Only f32 rounding of the larger world coordinates separates them.
    assert!(
        d.max_dx_m < 1e-6,
        "{name}: relative trajectories differ by {} m",
        d.max_dx_m
    );
}

#[test]
fn a_translated_base_gives_the_same_relative_trajectory() {
    each::<Robot, 2>(&[(0.0, 0.0, 0.0)], a_shifted_base);
    each::<PlatformRobot, 3>(&[(0.0, 0.0, 0.0); 2], a_shifted_base);
}

/// The neural PD of a shipped scene on both models over its whole run: the agreement, and both
/// settled near their target.
fn a_shipped_neural_pd<R: scene::SceneRobot<D>, const D: usize>(file: &str, m: Measured) {
    let p = scene::load_as::<R, D>(std::path::Path::new(file)).unwrap();
    let duration = p.scene().simulation.duration;
    let run = |model| {
        let run = p.run(model, duration).unwrap();
        assert!(run.stop.is_finished(), "{file}: {:?}", run.stop);
        run.trace
    };
    let (te, ta) = (run(ModelKind::Engine), run(ModelKind::Analytic));
    assert_agreement(file, &compare_traces(&te, &ta), m);
    for t in [&te, &ta] {
        let (position, angle) = common::final_errors(t);
        assert!(
            position < 1e-3 && angle < 1e-3,
            "{file}: {position} m, {angle} rad"
        );
    }
}

#[test]
fn the_neural_pd_of_the_shipped_scenes_in_the_engine_matches_the_model() {
    // The paper robot through a schedule of targets; the platforms through jumps of 2 cm and
    // 0.2 rad, each pose held for 2.5 s.
    a_shipped_neural_pd::<Robot, 2>("scenes/schedule.toml", (1.67e-4, 0.0, 1.8e-6));
    a_shipped_neural_pd::<PlatformRobot, 3>(
        "scenes/platform/three_rrr.toml",
        (1.83e-4, 1.19e-3, 2.1e-6),
    );
    a_shipped_neural_pd::<PlatformRobot, 3>(
        "scenes/platform/four_rrr.toml",
        (1.89e-4, 1.52e-3, 3.9e-6),
    );
}

fn the_hook_sees_every_step<R: Agree<D>, const D: usize>(name: &str, robot: &R, bodies: usize) {
    let x0 = robot.start_and_goal().0;
    let config = EngineConfig::default();
    let mut engine = EngineSim::new(
        robot.clone(),
        robot.pd_gravity(),
        x0,
        SVector::zeros(),
        BasePose::default(),
        config,
    )
    .unwrap();
    let mut seen = Vec::new();
    let run = engine
        .run_with_hook(0.2, 50, &mut |sim: &EngineSim<R, D>| {
            seen.push((sim.time(), sim.world.bodies.len(), sim.sensors().loop_gap));
        })
        .unwrap();
    assert!(run.stop.is_finished());
    assert_eq!(seen.len(), 200, "{name}: one call per step");
    assert!((seen[199].0 - 0.2).abs() < 1e-12);
    assert!(
        seen.iter().all(|(_, n, gap)| *n == bodies && *gap < 5e-6),
        "{name}: {:?}",
        seen[0]
    );
    assert_eq!(
        run.trace.samples.len(),
        5,
        "{name}: t = 0 and every 50 steps"
    );
}

#[test]
fn the_recording_hook_sees_every_step_and_the_whole_world() {
    // Every body of the robot is visible to the hook: the ground, the fixed roots of the
    // branches after the first, two links per branch (and the platform).
    the_hook_sees_every_step("paper", &Robot::paper(), 1 + 2 + 6);
    the_hook_sees_every_step("three_rrr", &PlatformRobot::three_rrr(), 1 + 2 + 6 + 1);
    the_hook_sees_every_step("four_rrr", &PlatformRobot::four_rrr(), 1 + 3 + 8 + 1);
}
