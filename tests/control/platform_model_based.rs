//! The model-based baselines on platform robots (computed torque, augmented PD, Slotine-Li in
//! `X = (x, y, psi)`): with a perfect model computed torque's error follows
//! `e'' + 2 zeta omega e' + omega^2 e = 0`; every law settles on both presets and both models;
//! wrong kinematics leave an offset; an unknown payload leaves the augmented PD an offset that
//! Slotine-Li's adaptation removes. Every value in a two-sided band about the measured one.

use parallel_npd::prelude::*;
use crate::common;

use common::assert_band;
use nalgebra::Vector3;
use parallel_npd::control::{
    GainRule, PlatformAugmentedPd, PlatformComputedTorque, PlatformLaw, PlatformSlotineLi,
    PlatformTarget,
};
use parallel_npd::robot::{PlatformPose, PlatformRobot};
use parallel_npd::runner::{
    Disturbance, DisturbanceKind, Disturbances, PlatformRun, PlatformRunSettings,
    run_platform_engine, run_platform_model,
};

type TestResult = Result<(), Box<dyn std::error::Error>>;
type Laws = Vec<(&'static str, Box<dyn PlatformLaw>)>;
/// `(preset, law, position offset m, angle offset rad)`.
type Offsets = Vec<(&'static str, &'static str, f64, f64)>;

fn presets() -> [(&'static str, PlatformRobot); 2] {
    [
        ("3-RRR", PlatformRobot::three_rrr()),
        ("4-RRR", PlatformRobot::four_rrr()),
    ]
}

/// 1 cm right, 0.5 cm down and 0.05 rad from home.
fn goal() -> PlatformPose {
    Vector3::new(0.01, -0.005, 0.05)
}

fn rule() -> Result<GainRule, Box<dyn std::error::Error>> {
    Ok(GainRule::new(28.0, 1.0)?)
}

/// The three laws for `estimated`.
fn laws(estimated: &PlatformRobot) -> Result<Laws, Box<dyn std::error::Error>> {
    Ok(vec![
        (
            "computed_torque",
            Box::new(PlatformComputedTorque::new(estimated.clone(), rule()?)),
        ),
        (
            "augmented_pd",
            Box::new(PlatformAugmentedPd::new(
                estimated.clone(),
                rule()?,
                &goal(),
            )?),
        ),
        (
            "slotine_li",
            Box::new(PlatformSlotineLi::new(
                estimated.clone(),
                rule()?,
                &goal(),
                5.0,
            )?),
        ),
    ])
}

/// The robot with every link length and attachment radius `1 + e` times the true one (the
/// masses right).
fn scaled(robot: &PlatformRobot, e: f64) -> Result<PlatformRobot, Box<dyn std::error::Error>> {
    let mut desc = robot.description().clone();
    for br in &mut desc.branches {
        let l = &mut br.links;
        (l.a, l.b, l.a_c, l.b_c) = (
            l.a * (1.0 + e),
            l.b * (1.0 + e),
            l.a_c * (1.0 + e),
            l.b_c * (1.0 + e),
        );
        br.attach = [br.attach[0] * (1.0 + e), br.attach[1] * (1.0 + e)];
    }
    Ok(PlatformRobot::new(desc)?)
}

/// `(|e_xy|, |e_psi|)` at the end, m and rad.
fn final_error(run: &PlatformRun) -> (f64, f64) {
    let s = run
        .samples
        .last()
        .map_or(Vector3::zeros(), |s| s.x_desired - s.x);
    (s.fixed_rows::<2>(0).norm(), s[2].abs())
}

/// The largest deviation of computed torque's error from `e0 (1 + omega t) exp(-omega t)`
/// (zeta = 1, from rest), relative to `|e0|`, on the analytic model at step `dt`.
fn deviation_from_ideal(robot: &PlatformRobot, dt: f64) -> Result<f64, Box<dyn std::error::Error>> {
    let target = PlatformTarget::fixed(goal())?;
    let law = PlatformComputedTorque::new(robot.clone(), rule()?);
    let mut settings = PlatformRunSettings::new(Vector3::zeros(), 0.3);
    settings.dt = dt;
    let run = run_platform_model(robot, &law, &target, &settings)?;
    assert!(run.fault.is_none(), "{:?}", run.fault);
    let w = 28.0;
    let worst = run.samples.iter().fold(0.0f64, |worst, s| {
        let want = goal() * ((1.0 + w * s.t) * (-w * s.t).exp());
        worst.max(((s.x_desired - s.x) - want).abs().max() / goal().abs().max())
    });
    Ok(worst)
}

#[test]
fn computed_torque_with_a_perfect_model_follows_the_second_order_error() -> TestResult {
    for (name, robot) in presets() {
        let coarse = deviation_from_ideal(&robot, 1e-3)?;
        let fine = deviation_from_ideal(&robot, 5e-4)?;
        // The zero-order hold of the torques over a step of omega dt = 0.028 rad: 0.7 % of the
        // step, halving with dt (first order).
        assert_band(&format!("{name} deviation at 1 ms"), coarse, 6.8e-3, 2.0);
        assert_band(
            &format!("{name} ratio 1 ms / 0.5 ms"),
            coarse / fine,
            2.0,
            1.2,
        );
    }
    Ok(())
}

#[test]
fn every_law_settles_on_both_models() -> TestResult {
    let target = PlatformTarget::fixed(goal())?;
    for (name, robot) in presets() {
        for (law_name, law) in laws(&robot)? {
            let settings = PlatformRunSettings::new(Vector3::zeros(), 1.0);
            for (model, run) in [
                (
                    "model",
                    run_platform_model(&robot, law.as_ref(), &target, &settings)?,
                ),
                (
                    "engine",
                    run_platform_engine(&robot, law.as_ref(), &target, &settings)?,
                ),
            ] {
                assert!(
                    run.fault.is_none(),
                    "{name} {law_name} {model}: {:?}",
                    run.fault
                );
                let (position, angle) = final_error(&run);
                let what = format!("{name} {law_name} {model}");
                eprintln!("{what}: {position:.3e} m {angle:.3e} rad");
                // Within the suite's 1 mm / 1 mrad a second after the 1 cm, 0.05 rad jump.
                assert!(position < 1e-3 && angle < 1e-3, "{what}");
                if law_name != "slotine_li" && model == "model" {
                    // The exact model: only round-off and the last of the transient.
                    assert!(position < 1e-11 && angle < 1e-11, "{what}");
                }
            }
        }
    }
    Ok(())
}

/// The final `(position, angle)` offsets of every law on the engine: `(preset, law, m, rad)`.
fn final_offsets(
    estimate_error: f64,
    payload: f64,
    duration: f64,
) -> Result<Offsets, Box<dyn std::error::Error>> {
    let target = PlatformTarget::fixed(goal())?;
    let mut out = Vec::new();
    for (name, robot) in presets() {
        let estimated = scaled(&robot, estimate_error)?;
        let mut settings = PlatformRunSettings::new(Vector3::zeros(), duration);
        if payload > 0.0 {
            settings.disturbances = Disturbances::new(&[Disturbance {
                kind: DisturbanceKind::Payload,
                start: 0.5,
                duration: None,
                force: None,
                mass: Some(payload),
            }])?;
        }
        for (law_name, law) in laws(&estimated)? {
            let run = run_platform_engine(&robot, law.as_ref(), &target, &settings)?;
            assert!(run.fault.is_none(), "{name} {law_name}: {:?}", run.fault);
            let (position, angle) = final_error(&run);
            out.push((name, law_name, position, angle));
        }
    }
    Ok(out)
}

#[test]
fn wrong_kinematics_leave_an_offset_the_adaptation_shrinks() -> TestResult {
    // Measured on the engine 1.5 s after the jump, 5 % long links and attachment radii.
    let measured = [
        ("3-RRR", "computed_torque", 2.44e-4),
        ("3-RRR", "augmented_pd", 2.44e-4),
        ("3-RRR", "slotine_li", 2.84e-5),
        ("4-RRR", "computed_torque", 4.19e-4),
        ("4-RRR", "augmented_pd", 4.19e-4),
        ("4-RRR", "slotine_li", 3.78e-5),
    ];
    let offsets = final_offsets(0.05, 0.0, 1.5)?;
    for ((name, law, position, _), (m_name, m_law, want)) in offsets.iter().zip(measured) {
        assert_eq!((*name, *law), (m_name, m_law));
        assert_band(&format!("{name} {law} offset, m"), *position, want, 2.0);
    }
    Ok(())
}

#[test]
fn adaptation_removes_the_offset_of_an_unknown_payload() -> TestResult {
    // Measured on the engine 3.5 s after a 0.2 kg payload lands on the platform.
    let measured = [
        ("3-RRR", "computed_torque", 1.60e-3),
        ("3-RRR", "augmented_pd", 1.60e-3),
        ("3-RRR", "slotine_li", 1.12e-5),
        ("4-RRR", "computed_torque", 1.27e-3),
        ("4-RRR", "augmented_pd", 1.27e-3),
        ("4-RRR", "slotine_li", 2.22e-5),
    ];
    let offsets = final_offsets(0.0, 0.2, 4.0)?;
    for ((name, law, position, _), (m_name, m_law, want)) in offsets.iter().zip(measured) {
        assert_eq!((*name, *law), (m_name, m_law));
        assert_band(&format!("{name} {law} offset, m"), *position, want, 2.0);
    }
    Ok(())
}
