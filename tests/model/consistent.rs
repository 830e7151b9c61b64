//! The physically consistent dynamic fit on both kinds: exact motion of a robot heavier than
//! its description is predicted to round-off by physical parameters that are all consistent;
//! a damping the unconstrained fit makes negative is held at zero for a small residual cost.

use nalgebra::{SVector, Vector2, Vector3};
use parallel_npd::calibrate::{DynamicSample, identify_consistent, identify_dynamics};
use parallel_npd::robot::{JointDamping, Mechanism, PlatformRobot, Robot};

/// Seeded samples of `truth`'s own motion under random torques (`X''` from its forward
/// dynamics), each torque with uniform noise of standard deviation `noise` N m.
fn motion<R: Mechanism<D>, const D: usize>(
    truth: &R,
    (centre, half): (SVector<f64, D>, SVector<f64, D>),
    (count, noise): (usize, f64),
) -> Vec<DynamicSample<D>> {
    let mut rng = super::common::Rng::new(9);
    let mut samples = Vec::new();
    while samples.len() < count {
        let x = SVector::<f64, D>::from_fn(|k, _| centre[k] + half[k] * rng.uniform(-1.0, 1.0));
        if truth.ik(&x).is_err() {
            continue;
        }
        let xdot = SVector::<f64, D>::from_fn(|_, _| rng.uniform(-0.3, 0.3));
        let mut tau: Vec<f64> = (0..truth.n()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let Ok(xddot) = parallel_npd::model::forward_dynamics(truth, &x, &xdot, &tau) else {
            continue;
        };
        for t in &mut tau {
            *t += noise * 3f64.sqrt() * rng.uniform(-1.0, 1.0);
        }
        samples.push(DynamicSample {
            x,
            xdot,
            xddot,
            tau,
        });
    }
    samples
}

/// The largest relative error of the consistent fit's torque prediction on held-out exact
/// motion of `truth`, starting from `nominal`; every mass, inertia and damping non-negative.
fn held_out_prediction<R: Mechanism<D>, const D: usize>(
    nominal: &R,
    truth: &R,
    region: (SVector<f64, D>, SVector<f64, D>),
) -> f64 {
    let samples = motion(truth, region, (300, 0.0));
    let (train, test) = samples.split_at(200);
    let c = identify_consistent(nominal, train, Some(test)).unwrap();
    assert!(c.minimisation.converged, "{:?}", c.minimisation);
    for e in &c.physical {
        let signed = e.name.ends_with("a_c") || e.name.ends_with("b_c") || e.name.contains("com");
        assert!(signed || e.value >= 0.0, "{e:?}");
    }
    let scale = test
        .iter()
        .flat_map(|s| s.tau.iter())
        .fold(0.0_f64, |m, t| m.max(t.abs()));
    eprintln!(
        "held-out RMS {:e} N m of torques up to {scale:.2} N m; damping {:?}",
        c.held_out_rms.unwrap(),
        c.damping
    );
    c.held_out_rms.unwrap() / scale
}

#[test]
fn exact_motion_is_predicted_by_consistent_physical_parameters_on_both_kinds() {
    let nominal = Robot::preset("paper").unwrap();
    let mut heavier = nominal.description().clone();
    for b in &mut heavier.branches {
        (b.m1, b.m2, b.i1, b.i2) = (0.6, 0.55, 5e-4, 4.5e-4);
    }
    heavier.damping = JointDamping {
        active: 2e-3,
        passive: 1e-3,
    };
    let truth = Robot::new(heavier)
        .unwrap()
        .with_payload_mass(0.05)
        .unwrap();
    let home = Robot::preset_home("paper").unwrap();
    let point = held_out_prediction(&nominal, &truth, (home, Vector2::new(0.04, 0.04)));
    let platform_nominal = PlatformRobot::four_rrr();
    let platform_truth = platform_nominal
        .with_payload(0.1)
        .unwrap()
        .with_damping(JointDamping {
            active: 1e-3,
            passive: 5e-4,
        })
        .unwrap();
    let platform = held_out_prediction(
        &platform_nominal,
        &platform_truth,
        (Vector3::zeros(), Vector3::new(0.03, 0.03, 0.3)),
    );
    eprintln!("relative held-out error: point {point:e}, platform {platform:e}");
    assert!(point < 1e-8 && platform < 1e-8, "{point:e} {platform:e}");
}

/// A robot without damping, torques with noise: the unconstrained fit may put a damping below
/// zero; the consistent one never does, and pays little residual for it (measured: 1.2 %).
#[test]
fn a_negative_damping_is_held_at_zero_for_little_residual() {
    let robot = Robot::preset("paper").unwrap();
    let home = Robot::preset_home("paper").unwrap();
    let samples = motion(&robot, (home, Vector2::new(0.04, 0.04)), (400, 0.02));
    let free = identify_dynamics(&robot, &samples, None).unwrap();
    let c = identify_consistent(&robot, &samples, None).unwrap();
    let fitted = |name: &str| free.base.iter().find(|b| b.name == name).map(|b| b.value);
    eprintln!(
        "unconstrained damping {:?} {:?}, consistent {:?}; residual {:e} against {:e}",
        fitted("damping.active"),
        fitted("damping.passive"),
        c.damping,
        c.train_rms,
        free.train_rms
    );
    assert!(c.damping.active >= 0.0 && c.damping.passive >= 0.0);
    let negative = [fitted("damping.active"), fitted("damping.passive")]
        .iter()
        .any(|v| v.is_some_and(|v| v < 0.0));
    assert!(negative, "this seed gives a negative damping unconstrained");
    let cost = c.train_rms / free.train_rms;
    assert!((1.0..1.036).contains(&cost), "{cost}");
}
