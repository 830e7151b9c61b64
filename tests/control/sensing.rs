//! Sensing between plant and law: latency of exactly k frames, quantization steps, the noise's
//! spread (a platform's orientation's in metres over `L`), the velocity estimators against
//! their transfer functions; and on every kind of robot from one body: ideal channels change
//! nothing bit for bit, a late noisy camera leaves computed torque near its target with the
//! run fixed by its seed, bad settings are named.

use crate::common::{self, TestKind, scene_of};
use nalgebra::Vector3;
use parallel_npd::control::sensing::{Channel, ChannelState, SensorModel, VelocityEstimator};
use parallel_npd::control::{Observation, Target};
use parallel_npd::prelude::*;
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::{ModelKind, Trace};
use parallel_npd::scene::{self, SceneRobot};

fn channel(period: u32, latency: u32) -> Channel {
    Channel {
        period,
        latency,
        ..Channel::IDEAL
    }
}

#[test]
fn a_latency_of_k_frames_delays_by_exactly_k_frames() {
    for (period, latency) in [(1, 0), (1, 3), (5, 2), (4, 1)] {
        let mut c = ChannelState::new(channel(period, latency), 1, 1e-3, 0, 0);
        for j in 0..60u32 {
            let (p, _) = c.sample(&[f64::from(j)], &[0.0]);
            // The frame taken at the last frame time, `latency` frames ago (the first frame
            // until that many exist).
            let seen = (j / period) * period;
            let expected = seen.saturating_sub(latency * period);
            assert_eq!(
                p[0],
                f64::from(expected),
                "period {period}, latency {latency}, sample {j}"
            );
        }
    }
}

#[test]
fn quantization_rounds_to_the_nearest_step() {
    let step = std::f64::consts::TAU / 4096.0;
    let mut c = ChannelState::new(
        Channel {
            step,
            ..Channel::IDEAL
        },
        1,
        1e-3,
        0,
        0,
    );
    for k in 0..1000 {
        let v = 0.001234 * f64::from(k) - 0.5;
        let (p, _) = c.sample(&[v], &[0.0]);
        let counts = p[0] / step;
        assert!((counts - counts.round()).abs() < 1e-9, "{counts}");
        assert!((p[0] - v).abs() <= 0.5 * step + 1e-15);
    }
}

#[test]
fn the_noise_has_the_asked_spread_and_is_seeded() {
    let spec = Channel {
        noise: 1e-4,
        ..Channel::IDEAL
    };
    let draws = |seed| {
        let mut c = ChannelState::new(spec, 2, 1e-3, seed, 0);
        (0..20_000)
            .map(|_| c.sample(&[0.1, 0.2], &[0.0, 0.0]).0[0] - 0.1)
            .collect::<Vec<f64>>()
    };
    let a = draws(7);
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    let sd = (a.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
    assert!(
        (sd / 1e-4 - 1.0).abs() < 0.03 && mean.abs() < 3e-6,
        "{sd} {mean}"
    );
    assert_eq!(a, draws(7));
    assert_ne!(a, draws(8));
}

/// Steady-state gain and phase of a channel's velocity output for `sin(w t)` positions,
/// fitted by least squares over whole periods after the transient.
fn response(velocity: VelocityEstimator, period: u32, w: f64, dt: f64) -> (f64, f64) {
    let spec = Channel {
        period,
        velocity,
        ..Channel::IDEAL
    };
    let mut c = ChannelState::new(spec, 1, dt, 0, 0);
    let (mut ss, mut sc, mut n) = (0.0, 0.0, 0.0);
    let total = 200_000;
    for k in 0..total {
        let t = k as f64 * dt;
        let (_, v) = c.sample(&[(w * t).sin()], &[w * (w * t).cos()]);
        if k > total / 2 {
            ss += v[0] * (w * t).sin();
            sc += v[0] * (w * t).cos();
            n += 1.0;
        }
    }
    let (a, b) = (2.0 * ss / n, 2.0 * sc / n); // v ~ a sin + b cos
    (a.hypot(b) / w, b.atan2(a)) // gain against the true velocity w cos(w t); phase of v
}

#[test]
fn the_difference_estimator_follows_its_transfer_function() {
    // v_k = v_k-1 + a ((p_k - p_k-1)/T - v_k-1): H(z) = (a/T)(1 - z^-1) / (1 - (1 - a) z^-1).
    let (dt, cutoff, w) = (1e-3, 20.0, 2.0 * std::f64::consts::PI * 5.0);
    let a = 1.0 - (-std::f64::consts::TAU * cutoff * dt).exp();
    let z = num_complex(w * dt);
    let h = |z: (f64, f64)| {
        let zi = cinv(z);
        let num = cmul((a / dt, 0.0), (1.0 - zi.0, -zi.1));
        let den = (1.0 - (1.0 - a) * zi.0, -(1.0 - a) * zi.1);
        cdiv(num, den)
    };
    let hz = h(z);
    let (gain, phase) = response(
        VelocityEstimator::Difference { cutoff_hz: cutoff },
        1,
        w,
        dt,
    );
    // The true velocity of sin is w cos = w sin(. + pi/2).
    let expected_gain = hz.0.hypot(hz.1) / w;
    let expected_phase = hz.1.atan2(hz.0) + std::f64::consts::FRAC_PI_2;
    assert!(
        (gain / expected_gain - 1.0).abs() < 1e-3,
        "{gain} {expected_gain}"
    );
    let dphase = (phase - (expected_phase - std::f64::consts::FRAC_PI_2)).abs();
    assert!(dphase < 1e-3, "{phase} {expected_phase}");
    // Delay in s: about 1/(2 pi fc) + T/2 at low frequency (8.5 ms here).
    let delay = (std::f64::consts::FRAC_PI_2 - phase) / w;
    assert!(
        (delay - (1.0 / (std::f64::consts::TAU * cutoff) + 0.5 * dt)).abs() < 1.5e-3,
        "{delay}"
    );
}

#[test]
fn the_alpha_beta_filter_tracks_a_ramp_without_lag_in_velocity() {
    let spec = Channel {
        velocity: VelocityEstimator::AlphaBeta {
            alpha: 0.5,
            beta: 0.1,
        },
        ..Channel::IDEAL
    };
    let mut c = ChannelState::new(spec, 1, 1e-3, 0, 0);
    let mut last = 0.0;
    for k in 0..2000 {
        last = c.sample(&[0.3 * f64::from(k) * 1e-3], &[0.3]).1[0];
    }
    assert!((last - 0.3).abs() < 1e-9, "{last}");
}

fn num_complex(theta: f64) -> (f64, f64) {
    (theta.cos(), theta.sin())
}
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}
fn cinv(a: (f64, f64)) -> (f64, f64) {
    let d = a.0 * a.0 + a.1 * a.1;
    (a.0 / d, -a.1 / d)
}
fn cdiv(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    cmul(a, cinv(b))
}

/// The scene file at `path` with `extra` tables added.
fn scene_with<R: SceneRobot<D>, const D: usize>(
    path: &str,
    extra: &str,
) -> Result<scene::Prepared<R, D>, scene::SceneError> {
    let text = std::fs::read_to_string(path).unwrap() + "\n" + extra;
    scene::parse_as::<R, D>(&text, "test.toml")
}

/// 0.5 s on the engine of the neural PD scene at `path` without sensing and through ideal
/// channels: the same samples, bit for bit.
fn ideal_channels_change_nothing<R: SceneRobot<D>, const D: usize>(path: &str) {
    let run = |extra| {
        scene_with::<R, D>(path, extra)
            .unwrap()
            .run(ModelKind::Engine, 0.5)
            .unwrap()
            .trace
    };
    let (plain, ideal) = (run(""), run("[sensing]\ncamera = {}\nencoders = {}\n"));
    assert_eq!(plain.samples.len(), ideal.samples.len());
    for (a, b) in plain.samples.iter().zip(&ideal.samples) {
        assert_eq!(
            (a.x, a.xdot, &a.tau, &a.weights),
            (b.x, b.xdot, &b.tau, &b.weights),
            "{path}"
        );
    }
}

#[test]
fn ideal_channels_change_nothing_on_the_engine() {
    ideal_channels_change_nothing::<Robot, 2>("scenes/tuned.toml");
    ideal_channels_change_nothing::<PlatformRobot, 3>("scenes/platform/four_rrr.toml");
}

#[test]
fn the_camera_noise_has_its_spread_in_metres_and_over_l_in_radians() {
    let robot = PlatformRobot::four_rrr();
    let scale = robot.task_scale();
    let noisy = Channel {
        noise: 1e-4,
        ..Channel::IDEAL
    };
    let mut model = SensorModel::new(noisy, Channel::IDEAL, (4, &scale), 1e-3, 9).unwrap();
    let target = Target::fixed(Vector3::zeros()).unwrap();
    let truth = Observation::of(&robot, 0.0, Vector3::zeros(), Vector3::zeros(), &target).unwrap();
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
        ("psi", spread[2], 1e-4 / scale[2]),
    ] {
        assert!(
            (got / want - 1.0).abs() < 0.02,
            "{what}: {got:e} against {want:e}"
        );
    }
}

/// A 200 Hz camera (5 control periods of 1 ms), two frames late, 0.1 mm noise, velocities by
/// a difference through a 20 Hz low-pass, seeded by `seed`.
fn late_camera(seed: u64) -> String {
    format!(
        "[sensing]\nseed = {seed}\ncamera = {{ period = 0.005, latency = 2, noise = 1e-4, \
         velocity = {{ kind = \"difference\", cutoff_hz = 20.0 }} }}"
    )
}

/// RMS of the position error (m) and of the orientation error (rad, 0 for a point robot)
/// over the last half second of a 1.5 s run.
fn rms_tail<const D: usize>(trace: &Trace<D>) -> (f64, f64) {
    let tail: Vec<_> = trace.samples.iter().filter(|s| s.t >= 1.0).collect();
    let n = tail.len() as f64;
    let (p, a) = tail.iter().fold((0.0, 0.0), |(p, a), s| {
        (
            p + s.error_norm().powi(2),
            a + s.angle_error().unwrap_or(0.0).powi(2),
        )
    });
    ((p / n).sqrt(), (a / n).sqrt())
}

/// Computed torque on the engine of every preset of kind `R` through [`late_camera`]: the RMS
/// errors of the tail per preset, the run fixed by its seed and changed by another.
fn through_a_late_camera<R: TestKind<D>, const D: usize>() -> Vec<(&'static str, (f64, f64))> {
    let ctc = "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0";
    R::presets()
        .into_iter()
        .map(|(preset, _)| {
            let run = |seed| {
                let p = scene_of::<R, D>(preset, ctc, &late_camera(seed), 1.5).unwrap();
                let run = p.run(ModelKind::Engine, 1.5).unwrap();
                assert!(run.stop.is_finished(), "{preset}: {:?}", run.stop);
                run.trace
            };
            let a = run(1);
            assert_eq!(
                a.samples,
                run(1).samples,
                "{preset}: the seed fixes the run"
            );
            assert_ne!(
                a.samples,
                run(2).samples,
                "{preset}: another seed, other draws"
            );
            (preset, rms_tail(&a))
        })
        .collect()
}

#[test]
fn a_late_noisy_camera_keeps_computed_torque_near_its_target() {
    // Measured: the loop passes the camera's noise on (0.1 mm per axis, and on a platform
    // 0.1 mm / L, about 2 mrad, on psi), so the error's RMS is that of the noise, not of a lag.
    let measured = [
        ("paper", (1.7e-4, 0.0)),
        ("three_rrr", (1.71e-4, 1.91e-3)),
        ("four_rrr", (1.73e-4, 1.80e-3)),
    ];
    let mut got = through_a_late_camera::<Robot, 2>();
    got.extend(through_a_late_camera::<PlatformRobot, 3>());
    for ((preset, (position, angle)), (m_preset, (want_p, want_a))) in got.into_iter().zip(measured)
    {
        assert_eq!(preset, m_preset);
        common::assert_band(&format!("{preset}: rms position, m"), position, want_p, 2.0);
        if want_a > 0.0 {
            common::assert_band(&format!("{preset}: rms angle, rad"), angle, want_a, 2.0);
        }
    }
}

#[test]
fn bad_sensing_is_a_clear_error() {
    let cases = [
        (
            "[sensing]\ncamera = { period = 0.0025 }",
            "`sensing.camera.period`: 0.0025 s is not a whole number of control periods",
        ),
        (
            "[sensing]\ncamera = { latency = 20000 }",
            "`sensing.camera.latency`: 20000 frames",
        ),
        (
            "[sensing]\ncamera = { noise = -1e-4 }",
            "`sensing.camera.noise`: must be finite and >= 0",
        ),
        (
            "[sensing]\ncamera = { noise = nan }",
            "`sensing.camera.noise`: must be finite and >= 0, got NaN",
        ),
        (
            "[sensing]\nencoders = { counts_per_rev = 0 }",
            "`sensing.encoders.counts_per_rev`: must be at least 1",
        ),
        (
            "[sensing]\ncamera = { period = 0.0 }",
            "`sensing.camera.period`",
        ),
        (
            "[sensing]\ncamera = { velocity = { kind = \"difference\", cutoff_hz = 0.0 } }",
            "`sensing.camera.velocity.cutoff_hz`: must be finite and > 0",
        ),
        (
            "[sensing]\ncamera = { velocity = { kind = \"alpha_beta\", alpha = 0.5 } }",
            "`sensing.camera.velocity.beta`: missing",
        ),
    ];
    for (extra, needle) in cases {
        for path in ["scenes/tuned.toml", "scenes/platform/three_rrr.toml"] {
            let err = scene::parse(
                &(std::fs::read_to_string(path).unwrap() + "\n" + extra),
                "t.toml",
            )
            .unwrap_err()
            .to_string();
            assert!(err.contains(needle), "{path}: {extra}: {err}");
        }
    }
}
