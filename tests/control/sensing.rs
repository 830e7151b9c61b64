//! Sensing between plant and law: latency of exactly k frames, quantization steps, the noise's
//! spread, the velocity estimators against their transfer functions, ideal channels that change
//! nothing, and bad settings named.

use parallel_npd::prelude::*;
use parallel_npd::control::sensing::{Channel, ChannelState, VelocityEstimator};
use parallel_npd::runner::ModelKind;
use parallel_npd::scene;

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

fn tuned_with(extra: &str) -> Result<scene::Prepared, scene::SceneError> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/tuned.toml");
    let text = std::fs::read_to_string(path).unwrap() + "\n" + extra;
    scene::parse(&text, "tuned.toml")
}

#[test]
fn ideal_channels_change_nothing_on_the_engine() {
    let plain = tuned_with("")
        .unwrap()
        .run(ModelKind::Engine, 0.5)
        .unwrap()
        .trace;
    let ideal = tuned_with("[sensing]\ncamera = {}\nencoders = {}\n")
        .unwrap()
        .run(ModelKind::Engine, 0.5)
        .unwrap()
        .trace;
    assert_eq!(plain.samples.len(), ideal.samples.len());
    for (a, b) in plain.samples.iter().zip(&ideal.samples) {
        assert_eq!(
            (a.x, a.xdot, &a.tau, &a.weights),
            (b.x, b.xdot, &b.tau, &b.weights)
        );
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
        let err = tuned_with(extra).unwrap_err().to_string();
        assert!(err.contains(needle), "{extra}: {err}");
    }
}
