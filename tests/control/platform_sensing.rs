//! Sensing on platform robots: a camera seeing the pose (its noise in metres, `/ L` radians on
//! the orientation) and encoders, between the plant and the law. Ideal channels change nothing
//! bit for bit; the noise has the stated spread and is reproducible from its seed; a 200 Hz
//! camera two frames late leaves the model-based laws and the neural PD settled near the target.

use parallel_npd::prelude::*;
use crate::common;

use nalgebra::Vector3;
use parallel_npd::control::sensing::{
    Channel, PlatformSensing, PlatformSensingSpec, PlatformSensorModel, VelocityEstimator,
};
use parallel_npd::control::{
    GainRule, PlatformComputedTorque, PlatformObservation, PlatformReference, PlatformTarget,
};
use parallel_npd::robot::{Configuration, PlatformRobot};
use parallel_npd::runner::{PlatformRun, PlatformRunSettings, run_platform_engine};
use parallel_npd::scene::platform::parse_platform;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// A 200 Hz camera (5 control periods of 1 ms), two frames late, 0.1 mm noise, velocities by a
/// difference through a 20 Hz low-pass.
fn camera() -> Channel {
    Channel {
        period: 5,
        latency: 2,
        noise: 1e-4,
        step: 0.0,
        velocity: VelocityEstimator::Difference { cutoff_hz: 20.0 },
    }
}

fn run_with(
    robot: &PlatformRobot,
    sensing: Option<PlatformSensingSpec>,
) -> Result<PlatformRun, Box<dyn std::error::Error>> {
    let law = PlatformComputedTorque::new(robot.clone(), GainRule::new(28.0, 1.0)?);
    let target = PlatformTarget::fixed(Vector3::new(0.01, -0.005, 0.05))?;
    let mut settings = PlatformRunSettings::new(Vector3::zeros(), 1.5);
    settings.sensing = sensing;
    let run = run_platform_engine(robot, &law, &target, &settings)?;
    assert!(run.fault.is_none(), "{:?}", run.fault);
    Ok(run)
}

/// RMS of `|X_d - X|` (position, m; angle, rad) over the last half second.
fn rms_tail(run: &PlatformRun) -> (f64, f64) {
    let tail: Vec<_> = run.samples.iter().filter(|s| s.t >= 1.0).collect();
    let n = tail.len() as f64;
    let (p, a) = tail.iter().fold((0.0, 0.0), |(p, a), s| {
        let e = s.x_desired - s.x;
        (p + e.fixed_rows::<2>(0).norm_squared(), a + e[2] * e[2])
    });
    ((p / n).sqrt(), (a / n).sqrt())
}

#[test]
fn ideal_channels_change_nothing() -> TestResult {
    let robot = PlatformRobot::four_rrr();
    let ideal = PlatformSensingSpec {
        camera: Channel::IDEAL,
        encoders: Channel::IDEAL,
        seed: 3,
    };
    assert_eq!(run_with(&robot, None)?, run_with(&robot, Some(ideal))?);
    Ok(())
}

#[test]
fn the_camera_noise_has_its_spread_in_metres_and_over_l_in_radians() -> TestResult {
    let robot = PlatformRobot::four_rrr();
    let l = robot.characteristic_length();
    let noisy = Channel {
        period: 1,
        latency: 0,
        velocity: VelocityEstimator::Ideal,
        ..camera()
    };
    let mut model = PlatformSensorModel::new(noisy, Channel::IDEAL, (4, l), 1e-3, 9)?;
    let truth = PlatformObservation {
        t: 0.0,
        x: Vector3::zeros(),
        xdot: Vector3::zeros(),
        q: Configuration::zeros(4)?,
        qdot: Configuration::zeros(4)?,
        reference: PlatformReference {
            x: Vector3::zeros(),
            xdot: Vector3::zeros(),
            xddot: Vector3::zeros(),
        },
    };
    let n = 20_000;
    let mut sums = Vector3::<f64>::zeros();
    for _ in 0..n {
        let m = model.measure(&truth);
        sums += m.x.component_mul(&m.x);
    }
    let spread = (sums / n as f64).map(f64::sqrt);
    // 20 000 draws: the sample deviation within 2 % of the true one.
    for (what, got, want) in [
        ("x", spread[0], 1e-4),
        ("y", spread[1], 1e-4),
        ("psi", spread[2], 1e-4 / l),
    ] {
        assert!(
            (got / want - 1.0).abs() < 0.02,
            "{what}: {got:e} against {want:e}"
        );
    }
    Ok(())
}

#[test]
fn a_late_noisy_camera_keeps_computed_torque_near_its_target() -> TestResult {
    // Measured: the loop passes the camera's noise on (0.1 mm per axis, 2 mrad on psi with
    // L about 5 cm), so the error's RMS is that of the noise, not of a lag.
    let measured = [(1.71e-4, 1.91e-3), (1.73e-4, 1.80e-3)];
    for (robot, (want_p, want_a)) in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()]
        .into_iter()
        .zip(measured)
    {
        let spec = |seed| PlatformSensingSpec {
            camera: camera(),
            encoders: Channel::IDEAL,
            seed,
        };
        let a = run_with(&robot, Some(spec(1)))?;
        assert_eq!(
            a,
            run_with(&robot, Some(spec(1)))?,
            "the seed fixes the run"
        );
        assert_ne!(
            a,
            run_with(&robot, Some(spec(2)))?,
            "another seed, other draws"
        );
        let (position, angle) = rms_tail(&a);
        let k = robot.k();
        common::assert_band(&format!("k = {k}: rms position, m"), position, want_p, 2.0);
        common::assert_band(&format!("k = {k}: rms angle, rad"), angle, want_a, 2.0);
    }
    Ok(())
}

#[test]
fn a_platform_scene_takes_sensing_and_names_a_bad_channel() -> TestResult {
    let text = |sensing: &str| {
        format!(
            r#"
description = "computed torque through a camera on the 3-RRR"
[robot]
preset = "three_rrr"
[initial]
x = [0.0, 0.0, 0.0]
[target]
x = [0.01, -0.005, 0.05]
[controller]
law = "computed_torque"
omega = 28.0
zeta = 1.0
[simulation]
model = "both"
dt = 0.001
duration = 1.5
[sensing]
{sensing}
"#
        )
    };
    let good = "seed = 1\ncamera = { period = 0.005, latency = 2, noise = 1e-4, velocity = { kind = \"difference\", cutoff_hz = 20.0 } }";
    let report = parse_platform(&text(good), "camera.toml")?.run(None, None, &())?;
    assert!(report.finished());
    for m in &report.models {
        let s = &m.summary;
        assert!(s.final_position_error_m < 1e-3, "{s:?}");
    }
    let bad = "camera = { period = 0.0015 }";
    let e = parse_platform(&text(bad), "camera.toml")
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("sensing.camera.period"), "{e}");
    Ok(())
}
