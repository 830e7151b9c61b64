//! Path targets: closed-form velocity and acceleration against finite differences, the
//! minimum-jerk boundary conditions, the check along the whole path before a run, and the
//! engine against the analytic model on a circle.

use crate::common;
use parallel_npd::robot::Robot;

use nalgebra::Vector2;
use parallel_npd::control::{TargetError, Trajectory};
use parallel_npd::runner::{ModelKind, RunOutcome};
use parallel_npd::scene;

fn paths() -> [Trajectory; 3] {
    let c = Vector2::new(0.125, 0.23);
    [
        Trajectory::<2>::circle(c, 0.02, 4.0, 0.3).unwrap(),
        Trajectory::<2>::lemniscate(c, 0.03, 6.0).unwrap(),
        Trajectory::<2>::min_jerk(
            Vector2::new(0.147, 0.218),
            Vector2::new(0.1, 0.24),
            0.5,
            1.5,
        )
        .unwrap(),
    ]
}

#[test]
fn a_trajectory_out_of_range_cannot_be_made() {
    let c = Vector2::new(0.125, 0.23);
    let field = |e: TargetError| match e {
        TargetError::Trajectory { field, .. } => field,
        e => panic!("{e}"),
    };
    assert_eq!(
        field(Trajectory::<2>::circle(c, -0.01, 4.0, 0.0).unwrap_err()),
        "radius"
    );
    assert_eq!(
        field(Trajectory::<2>::circle(c, 0.01, 0.0, 0.0).unwrap_err()),
        "period"
    );
    assert_eq!(
        field(Trajectory::<2>::circle(c, 0.01, 4.0, f64::NAN).unwrap_err()),
        "phase"
    );
    let nan = Vector2::new(f64::NAN, 0.2);
    assert_eq!(
        field(Trajectory::<2>::lemniscate(nan, 0.01, 4.0).unwrap_err()),
        "centre"
    );
    assert_eq!(
        field(Trajectory::<2>::lemniscate(c, f64::INFINITY, 4.0).unwrap_err()),
        "half_width"
    );
    assert_eq!(
        field(Trajectory::<2>::min_jerk(c, c, -1.0, 1.0).unwrap_err()),
        "start"
    );
    assert_eq!(
        field(Trajectory::<2>::min_jerk(c, c, 0.0, 0.0).unwrap_err()),
        "duration"
    );
    let e = Trajectory::<2>::circle(c, -0.01, 4.0, 0.0)
        .unwrap_err()
        .to_string();
    assert_eq!(e, "radius: must be finite and > 0 m, got -0.01");
}

#[test]
fn velocity_and_acceleration_are_the_derivatives_of_the_path() {
    let h = 1e-6;
    for p in paths() {
        for k in 1..40 {
            let t = 0.05 * k as f64 + 0.013;
            let r = p.reference(t);
            let v = (p.reference(t + h).x - p.reference(t - h).x) / (2.0 * h);
            let a = (p.reference(t + h).xdot - p.reference(t - h).xdot) / (2.0 * h);
            assert!(
                (v - r.xdot).norm() < 1e-7,
                "{p:?} at {t}: {v} vs {}",
                r.xdot
            );
            assert!(
                (a - r.xddot).norm() < 1e-5,
                "{p:?} at {t}: {a} vs {}",
                r.xddot
            );
        }
    }
}

#[test]
fn minimum_jerk_starts_and_ends_at_rest_on_its_points() {
    let [_, _, p] = paths();
    let (a, b) = (p.reference(0.5), p.reference(2.0));
    assert!((a.x - Vector2::new(0.147, 0.218)).norm() < 1e-15 && a.xdot.norm() < 1e-15);
    assert!((b.x - Vector2::new(0.1, 0.24)).norm() < 1e-15 && b.xdot.norm() < 1e-15);
    assert_eq!(p.reference(0.0).x, a.x);
    assert_eq!(p.reference(9.0).x, b.x);
    // Half way, the fastest point: 1.875 |to - from| / duration.
    let mid = p.reference(1.25).xdot.norm();
    let d: Vector2<f64> = Vector2::new(0.1, 0.24) - Vector2::new(0.147, 0.218);
    let expected = 1.875 * d.norm() / 1.5;
    assert!((mid - expected).abs() < 1e-12, "{mid} {expected}");
}

fn circle_scene(path: &str) -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/circle.toml"))
        .unwrap();
    let start = text.find("path = {").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    format!("{}{path}{}", &text[..start], &text[end..])
}

#[test]
fn a_path_leaving_the_workspace_is_refused_with_the_time() {
    let text = circle_scene(
        r#"path = { kind = "circle", centre = [0.125, 0.23], radius = 0.09, period = 4.0 }"#,
    );
    let err = scene::parse_as::<Robot, 2>(&text, "c.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`target.path (at t = ") && err.contains("unreachable"),
        "{err}"
    );
    let text = circle_scene(
        r#"path = { kind = "circle", centre = [0.125, 0.23], radius = -0.01, period = 4.0 }"#,
    );
    let err = scene::parse_as::<Robot, 2>(&text, "c.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`target.path.radius`: must be finite and > 0 m, got -0.01"),
        "{err}"
    );
    let text =
        circle_scene(r#"path = { kind = "lemniscate", centre = [0.125, 0.23], period = 4.0 }"#);
    let err = scene::parse_as::<Robot, 2>(&text, "c.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("`target.path.half_width`: missing"), "{err}");
}

#[test]
fn engine_and_analytic_model_agree_on_a_circle() {
    let p = scene::parse_as::<Robot, 2>(
        &circle_scene(
            r#"path = { kind = "circle", centre = [0.125, 0.23], radius = 0.02, period = 4.0 }"#,
        ),
        "c.toml",
    )
    .unwrap();
    let RunOutcome {
        trace: e, stop: fe, ..
    } = p.run(ModelKind::Engine, 4.0).unwrap();
    let RunOutcome {
        trace: a, stop: fa, ..
    } = p.run(ModelKind::Analytic, 4.0).unwrap();
    assert!(fe.is_finished() && fa.is_finished());
    let d = common::max_dx(&e, &a);
    eprintln!("circle: engine - analytic max |dX| = {d:e} m");
    assert!((MEASURED / 3.0..3.0 * MEASURED).contains(&d), "{d}");
    // The reference moves: X_d is recorded along the circle.
    let r = e
        .samples
        .iter()
        .map(|s| ((s.x_d[0] - 0.125).hypot(s.x_d[1] - 0.23) - 0.02).abs())
        .fold(0.0, f64::max);
    assert!(r < 1e-12);
}

/// Measured here (`cargo test --release --test control -- --nocapture`).
const MEASURED: f64 = 7.7e-5;

#[test]
fn the_tube_entry_time_depends_on_the_radius() {
    let summary = |tube: f64| {
        let text = circle_scene(
            r#"path = { kind = "circle", centre = [0.125, 0.23], radius = 0.02, period = 4.0 }"#,
        ) + &format!("\n[metrics]\nwindow = 2.0\ntube = {tube}\n");
        let p = scene::parse_as::<Robot, 2>(&text, "c.toml").unwrap();
        let run = p.run(ModelKind::Analytic, 8.0).unwrap();
        let mut b = p.summary_builder(ModelKind::Analytic);
        run.trace.samples.iter().for_each(|s| b.add(s));
        b.finish(&run.saturation)
    };
    // The neural PD lags the circle by about 12 mm: inside a 2 cm tube early, never in 1 mm.
    let wide = summary(0.02);
    let entry = wide.tube_entry_s.unwrap();
    assert!(entry < 0.5, "{entry}");
    assert_eq!(wide.tube_radius_m, 0.02);
    assert!(summary(0.001).tube_entry_s.is_none());
    let rms = wide.rms_error_m.unwrap();
    assert!((0.004..0.036).contains(&rms), "{rms}");
}
