//! Platform robots in rapier against their analytic model, under the same law from the same
//! pose: PD with exact gravity to a set point, a weak joint spring letting the platform sag and
//! swing, the same swing with joint friction, and the tuned neural PD through a schedule of
//! poses, each on the 3-RRR and the 4-RRR. Every value is asserted within a factor of 3 either
//! way of the measured one (`cargo test --release --test platform_engine -- --nocapture`
//! prints them).

use crate::common;

use common::assert_band;
use nalgebra::{DMatrix, Matrix3, Vector3};
use parallel_npd::control::{
    ControlError, PlatformLaw, PlatformNeuralPd, PlatformNeuralPdGains, PlatformObservation,
    PlatformPdGravity, PlatformTarget, RbfNetwork,
};
use parallel_npd::engine::{JointModel, PlatformBuilder, rapier::prelude::PhysicsWorld};
use parallel_npd::robot::{JointDamping, PlatformRobot};
use parallel_npd::runner::{PlatformRun, PlatformRunSettings};
use parallel_npd::verify::{PlatformAgreement, compare_platform_runs, run_platform_both};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn presets() -> [(&'static str, PlatformRobot); 2] {
    [
        ("3-RRR", PlatformRobot::three_rrr()),
        ("4-RRR", PlatformRobot::four_rrr()),
    ]
}

/// A spring on every actuated joint about its angle at home, with light damping (a law of the
/// test's own, through the public trait).
struct JointSpring {
    theta0: Vec<f64>,
    kq: f64,
    kd: f64,
}

impl JointSpring {
    fn new(robot: &PlatformRobot) -> Self {
        let theta0 = robot
            .ik(&Vector3::zeros())
            .map(|m| m.theta)
            .unwrap_or_default();
        Self {
            theta0,
            kq: 20.0,
            kd: 0.05,
        }
    }
}

impl PlatformLaw for JointSpring {
    fn actuators(&self) -> usize {
        self.theta0.len()
    }
    fn torque(
        &self,
        obs: &PlatformObservation,
        _state: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ControlError> {
        let wrap = |a: f64| {
            (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        for (i, t) in tau.iter_mut().enumerate() {
            *t = -self.kq * wrap(obs.q.active()[i] - self.theta0[i])
                - self.kd * obs.qdot.active()[i];
        }
        Ok(())
    }
}

fn pd_gravity(robot: &PlatformRobot) -> Result<PlatformPdGravity, ControlError> {
    PlatformPdGravity::new(
        Matrix3::from_diagonal(&Vector3::new(400.0, 400.0, 0.8)),
        Matrix3::from_diagonal(&Vector3::new(20.0, 20.0, 0.04)),
        robot.clone(),
    )
}

fn both(
    robot: &PlatformRobot,
    law: &dyn PlatformLaw,
    target: &PlatformTarget,
    duration: f64,
) -> Result<(PlatformRun, PlatformRun, PlatformAgreement), Box<dyn std::error::Error>> {
    let settings = PlatformRunSettings::new(Vector3::zeros(), duration);
    let (engine, model) = run_platform_both(robot, law, target, &settings)?;
    assert!(engine.fault.is_none(), "engine: {:?}", engine.fault);
    assert!(model.fault.is_none(), "model: {:?}", model.fault);
    let a = compare_platform_runs(&engine, &model);
    assert_eq!(a.samples, engine.samples.len());
    Ok((engine, model, a))
}

fn travel(run: &PlatformRun) -> f64 {
    run.samples
        .iter()
        .map(|s| (s.x - run.samples[0].x).fixed_rows::<2>(0).norm())
        .fold(0.0, f64::max)
}

#[test]
fn the_builder_places_the_platform_and_closes_every_branch() -> TestResult {
    for (name, robot) in presets() {
        let mut world = PhysicsWorld::new();
        let x0 = Vector3::new(0.01, -0.005, 0.1);
        let impulse = PlatformBuilder::new(robot.clone(), x0)
            .joints(JointModel::Impulse)
            .build(&mut world)?;
        assert_eq!(impulse.closures().len(), robot.k(), "{name}");
        impulse.remove(&mut world);
        assert_eq!(world.bodies.len(), 0, "{name}: everything removed");
        let h = PlatformBuilder::new(robot.clone(), x0).build(&mut world)?;
        let r = h.read_sensors(&world.bodies, None)?;
        assert!((r.x - x0).amax() < 1e-6, "{name}: {:?}", r.x);
        assert!(r.loop_gap < 1e-6, "{name}: gap {}", r.loop_gap);
        // Branch 1 carries the platform in its multibody; the others close on it.
        assert_eq!(h.closures().len(), robot.k() - 1, "{name}");
        let m = robot.ik(&x0)?;
        for i in 0..robot.k() {
            assert!((r.q.active()[i] - m.theta[i]).abs() < 1e-6, "{name}");
        }
    }
    Ok(())
}

#[test]
fn pd_gravity_engine_matches_the_model() -> TestResult {
    let target = PlatformTarget::fixed(Vector3::new(0.005, -0.003, 0.05))?;
    // (max position difference m, max angle difference rad, loop gap m), measured.
    for ((name, robot), measured) in presets()
        .into_iter()
        .zip([(1.45e-5, 1.73e-4, 1.1e-6), (1.24e-5, 1.83e-4, 1.9e-6)])
    {
        let (engine, model, a) = both(&robot, &pd_gravity(&robot)?, &target, 2.0)?;
        eprintln!("{name} PD + gravity: {a:?}");
        assert_agreement(name, &a, measured);
        for run in [&engine, &model] {
            let e = final_error(run);
            assert!(e.0 < 2e-6 && e.1 < 3e-5, "{name}: settled to {e:?}");
        }
    }
    Ok(())
}

/// The last sample's position error (m) and angle error (rad).
fn final_error(run: &PlatformRun) -> (f64, f64) {
    run.samples.last().map_or((f64::NAN, f64::NAN), |s| {
        let e = s.x_desired - s.x;
        (e.fixed_rows::<2>(0).norm(), e[2].abs())
    })
}

fn assert_agreement(name: &str, a: &PlatformAgreement, (position, angle, gap): (f64, f64, f64)) {
    assert_band(
        &format!("{name}: position (m)"),
        a.max_position_m,
        position,
        3.0,
    );
    assert_band(&format!("{name}: angle (rad)"), a.max_angle_rad, angle, 3.0);
    assert_band(&format!("{name}: loop gap (m)"), a.max_loop_gap_m, gap, 3.0);
}

#[test]
fn a_weak_spring_swing_in_the_engine_matches_the_model() -> TestResult {
    let target = PlatformTarget::fixed(Vector3::zeros())?;
    // (position m, angle rad, gap m) without and with joint friction, measured.
    for ((name, robot), (free, damped)) in presets().into_iter().zip([
        ((1.0e-4, 1.58e-4, 1.28e-6), (7.0e-5, 1.21e-4, 1.23e-6)),
        ((1.26e-4, 3.62e-4, 3.25e-6), (7.7e-5, 2.16e-4, 3.13e-6)),
    ]) {
        let (_, model, a) = both(&robot, &JointSpring::new(&robot), &target, 1.0)?;
        eprintln!("{name} swing: {a:?}, travel {}", travel(&model));
        assert!(travel(&model) > 8e-3, "{name}: the platform swings");
        assert_agreement(name, &a, free);
        let mut desc = robot.description().clone();
        desc.damping = JointDamping {
            active: 0.01,
            passive: 0.01,
        };
        let friction = PlatformRobot::new(desc)?;
        let (_, model_f, a) = both(&friction, &JointSpring::new(&friction), &target, 1.0)?;
        eprintln!(
            "{name} swing with friction: {a:?}, travel {}",
            travel(&model_f)
        );
        assert_agreement(&format!("{name} with friction"), &a, damped);
        let (free_end, damped_end) = (final_speed(&model), final_speed(&model_f));
        assert!(damped_end < free_end, "{name}: friction slows the swing");
    }
    Ok(())
}

fn final_speed(run: &PlatformRun) -> f64 {
    run.samples
        .last()
        .map_or(f64::NAN, |s| s.xdot.fixed_rows::<2>(0).norm())
}

#[test]
fn the_swing_with_impulse_joints_matches_the_model() -> TestResult {
    let target = PlatformTarget::fixed(Vector3::zeros())?;
    for ((name, robot), measured) in presets()
        .into_iter()
        .zip([(1.0e-4, 2.09e-4, 4.9e-6), (1.24e-4, 4.0e-4, 6.5e-6)])
    {
        let mut settings = PlatformRunSettings::new(Vector3::zeros(), 1.0);
        settings.engine.joints = JointModel::Impulse;
        let (engine, model) =
            run_platform_both(&robot, &JointSpring::new(&robot), &target, &settings)?;
        assert!(engine.fault.is_none() && model.fault.is_none());
        let a = compare_platform_runs(&engine, &model);
        eprintln!("{name} swing, impulse joints: {a:?}");
        assert_agreement(name, &a, measured);
    }
    Ok(())
}

/// The tuned neural PD of the platform scenes: Kp = diag(2000 N/m, 2000 N/m, 4 N m/rad),
/// Kd = 1 N m s/rad per actuator, Kv = 200, kappa_1 = kappa_2 = 0.001, mu = 5, eight neurons on
/// the diagonal (span 10, width 5).
fn tuned_neural_pd(robot: &PlatformRobot) -> Result<PlatformNeuralPd, ControlError> {
    let k = robot.k();
    let network = RbfNetwork::diagonal(2 * k, 8, 10.0, 5.0, k)?;
    let gains = PlatformNeuralPdGains {
        kp: Matrix3::from_diagonal(&Vector3::new(2000.0, 2000.0, 4.0)),
        kd: DMatrix::identity(k, k),
        kv: DMatrix::identity(9, 9) * 200.0,
        kappa1: 0.001,
        kappa2: 0.001,
        mu: 5.0,
    };
    PlatformNeuralPd::new(gains, network, robot.clone())
}

#[test]
fn the_neural_pd_through_a_schedule_in_the_engine_matches_the_model() -> TestResult {
    // Jumps of 2 cm and 0.2 rad, each pose held for 2.5 s.
    let target = PlatformTarget::schedule(vec![
        (0.0, Vector3::new(0.01, 0.0, 0.0)),
        (2.5, Vector3::new(-0.01, 0.01, 0.1)),
        (5.0, Vector3::new(0.0, -0.01, -0.1)),
    ])?;
    for ((name, robot), measured) in presets()
        .into_iter()
        .zip([(9.2e-5, 7.9e-4, 2.2e-6), (9.3e-5, 7.8e-4, 4.2e-6)])
    {
        let law = tuned_neural_pd(&robot)?;
        let (engine, model, a) = both(&robot, &law, &target, 7.5)?;
        eprintln!(
            "{name} neural PD: {a:?}, settled to {:?} (model), {:?} (engine)",
            final_error(&model),
            final_error(&engine)
        );
        assert_agreement(name, &a, measured);
        for run in [&engine, &model] {
            let (position, angle) = final_error(run);
            assert!(
                position < 1e-3 && angle < 1e-3,
                "{name}: {position} m, {angle} rad"
            );
        }
    }
    Ok(())
}

#[test]
fn the_engine_converges_to_the_model_at_first_order_in_dt() -> TestResult {
    let target = PlatformTarget::fixed(Vector3::zeros())?;
    for (name, robot) in presets() {
        let mut apart = Vec::new();
        for dt in [1e-3, 5e-4, 2.5e-4] {
            let mut settings = PlatformRunSettings::new(Vector3::zeros(), 0.5);
            settings.dt = dt;
            settings.engine.dt = dt;
            let (engine, model) =
                run_platform_both(&robot, &JointSpring::new(&robot), &target, &settings)?;
            apart.push(compare_platform_runs(&engine, &model).max_position_m);
        }
        let order = (apart[0] / apart[2]).log2() / 2.0;
        eprintln!("{name}: engine - model {apart:?} m at dt = 1, 0.5, 0.25 ms: order {order:.2}");
        assert!(
            apart[0] > apart[1] && apart[1] > apart[2],
            "{name}: {apart:?}"
        );
        assert!((0.7..1.4).contains(&order), "{name}: order {order}");
    }
    Ok(())
}

#[test]
fn a_push_and_a_payload_move_both_models_alike() -> TestResult {
    use parallel_npd::runner::{Disturbance, DisturbanceKind, Disturbances};
    let target = PlatformTarget::fixed(Vector3::new(0.005, 0.0, 0.0))?;
    let push = Disturbance {
        kind: DisturbanceKind::Force,
        start: 2.5,
        duration: Some(0.05),
        force: Some([3.0, 0.0]),
        mass: None,
    };
    let payload = Disturbance {
        kind: DisturbanceKind::Payload,
        start: 3.5,
        duration: None,
        force: None,
        mass: Some(0.2),
    };
    for (name, robot) in presets() {
        let law = tuned_neural_pd(&robot)?;
        let mut settings = PlatformRunSettings::new(Vector3::zeros(), 4.5);
        let quiet = run_platform_both(&robot, &law, &target, &settings)?.1;
        settings.disturbances = Disturbances::new(&[push.clone(), payload.clone()])?;
        let (engine, model) = run_platform_both(&robot, &law, &target, &settings)?;
        assert!(engine.fault.is_none() && model.fault.is_none());
        // The largest error after the push, on each model and without it.
        let worst = |run: &PlatformRun, from: f64, to: f64| {
            run.samples
                .iter()
                .filter(|s| s.t >= from && s.t < to)
                .map(|s| (s.x_desired - s.x).fixed_rows::<2>(0).norm())
                .fold(0.0, f64::max)
        };
        let (e, m, q) = (
            worst(&engine, 2.5, 3.5),
            worst(&model, 2.5, 3.5),
            worst(&quiet, 2.5, 4.5),
        );
        let (pe, pm) = (worst(&engine, 3.5, 4.5), worst(&model, 3.5, 4.5));
        eprintln!(
            "{name}: push {e:e} m (engine) {m:e} m (model), {q:e} without; payload {pe:e} {pm:e}"
        );
        // Measured: the push 65-73 um, the payload 43-55 um on both models, 22 nm without.
        assert!(
            (2.4e-5..2.2e-4).contains(&m) && m > 1000.0 * q,
            "{name}: push {m} vs {q}"
        );
        assert!((e / m - 1.0).abs() < 0.15, "{name}: push {e} vs {m}");
        assert!((1.5e-5..1.6e-4).contains(&pm), "{name}: payload {pm}");
        assert!((pe / pm - 1.0).abs() < 0.15, "{name}: payload {pe} vs {pm}");
        let (last_e, last_m) = (final_error(&engine), final_error(&model));
        assert!(
            last_e.0 < 1e-4 && last_m.0 < 1e-4,
            "{name}: recovered to {last_e:?}, {last_m:?}"
        );
    }
    Ok(())
}
