//! Ideal sensing, ideal drives and no disturbance reproduce the paper scene's trace as it was
//! before the realistic loop existed, and any change of the default numerics is deliberate.
//!
//! `BEFORE` is what the last build without sensing, drives, disturbances and paths
//! printed for `parallel-npd run scenes/paper.toml --duration 2 --json`;
//! the realistic loop's seams left it unchanged bit for bit. The speed work of release 0.1.0 then
//! changed round-off only: eq. (9) in a factored form (two `exp` instead of eight, equal to the
//! direct form to ~1e-14 relative) and the RK4 stages' angles continued from the step's start
//! without `atan2` (equal to one ulp); that moved figures in their last digit, and so did the
//! principal angles and the network's activations by the crate's own `atan2` and `exp`
//! (within one and two ulp of libm's, so that four samples in SIMD lanes compute them
//! together). `NOW` pins today's values bit for bit; `BEFORE` still
//! agrees to round-off.

use parallel_npd::robot::Robot;
use parallel_npd::runner::ModelKind;
use parallel_npd::scene;

/// The figures compared: final error, peak torque per actuator, actuator 1's torque share.
struct Golden {
    final_error_m: f64,
    peak_torque_nm: [f64; 3],
    torque_share_0: f64,
}

const ANALYTIC_BEFORE: Golden = Golden {
    final_error_m: 0.07138041207287589,
    peak_torque_nm: [0.7869786045368476, 0.4189851135634344, 0.776220941719905],
    torque_share_0: 0.3728891157688945,
};
const ANALYTIC_NOW: Golden = Golden {
    peak_torque_nm: [0.7869786045368476, 0.4189851135634344, 0.7762209417199049],
    ..ANALYTIC_BEFORE
};
#[cfg(not(feature = "f64"))]
const ENGINE_BEFORE: Golden = Golden {
    final_error_m: 0.07137893398567627,
    peak_torque_nm: [0.7882811478745287, 0.4189677127854131, 0.7765744686525775],
    torque_share_0: 0.3727865417274149,
};
#[cfg(not(feature = "f64"))]
const ENGINE_NOW: Golden = Golden {
    peak_torque_nm: [0.7882811478745287, 0.4189677127854132, 0.7765744686525775],
    torque_share_0: 0.372786541727415,
    ..ENGINE_BEFORE
};

fn paper() -> scene::Prepared {
    scene::load_as::<Robot, 2>(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/paper.toml"
    )))
    .unwrap()
}

fn figures(s: &parallel_npd::runner::RunSummary) -> Vec<f64> {
    let mut v = vec![s.final_error_m, s.torque_share[0]];
    v.extend_from_slice(&s.peak_torque_nm);
    v
}

fn golden(g: &Golden) -> Vec<f64> {
    let mut v = vec![g.final_error_m, g.torque_share_0];
    v.extend_from_slice(&g.peak_torque_nm);
    v
}

/// Bit for bit against `now`; within 1e-15 relative of `before` (measured: at most 2.6e-16,
/// one ulp).
fn check(s: &parallel_npd::runner::RunSummary, now: &Golden, before: &Golden) {
    let got = figures(s);
    assert_eq!(got, golden(now));
    for (g, b) in got.iter().zip(golden(before)) {
        assert!(((g - b) / b).abs() < 1e-15, "{g} vs {b}");
    }
}

#[test]
fn the_analytic_paper_trace_is_unchanged() {
    let run = paper().run(ModelKind::Analytic, 2.0).unwrap();
    assert!(run.stop.is_finished());
    check(&run.summary(), &ANALYTIC_NOW, &ANALYTIC_BEFORE);
}

/// The single-precision engine only (the `f64` feature changes the engine's numbers).
#[cfg(not(feature = "f64"))]
#[test]
fn the_engine_paper_trace_is_unchanged() {
    let run = paper().run(ModelKind::Engine, 2.0).unwrap();
    assert!(run.stop.is_finished());
    check(&run.summary(), &ENGINE_NOW, &ENGINE_BEFORE);
}

/// The platform robot's trace pinned the same way: the 4-RRR scene's first 2 s (its first jump
/// and the start of the second), final position and orientation errors, peak torques and
/// actuator 1's share, bit for bit, as `parallel-npd run four_rrr --duration 2 --json` printed
/// them when the two kinds of robot came to run on one code path (since the crate's own `atan2`
/// and `exp`: the analytic run's orientation error, 1e-7 rad, moved by 4e-12 relative, the
/// other figures of both runs by round-off).
fn platform_figures(model: ModelKind) -> Vec<f64> {
    let p = scene::load_as::<parallel_npd::robot::PlatformRobot, 3>(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/platform/four_rrr.toml"
    )))
    .unwrap();
    let run = p.run(model, 2.0).unwrap();
    assert!(run.stop.is_finished());
    let s = run.summary();
    let mut v = vec![
        s.final_error_m,
        s.final_angle_error_rad.unwrap(),
        s.torque_share[0],
    ];
    v.extend_from_slice(&s.peak_torque_nm);
    v
}

#[test]
fn the_analytic_platform_trace_is_unchanged() {
    assert_eq!(
        platform_figures(ModelKind::Analytic),
        [
            5.188495532518842e-7,
            1.0707712709953029e-7,
            0.45163512307883497,
            1.5380540983701279,
            0.9773028406427469,
            1.5532140910214758,
            0.9773028406427469,
        ]
    );
}

#[cfg(not(feature = "f64"))]
#[test]
fn the_engine_platform_trace_is_unchanged() {
    assert_eq!(
        platform_figures(ModelKind::Engine),
        [
            3.987836392780453e-6,
            1.3783574104309082e-5,
            0.4501296630653179,
            1.6707430700380648,
            0.977302813409006,
            1.686486612403629,
            0.9773028682313288,
        ]
    );
}
