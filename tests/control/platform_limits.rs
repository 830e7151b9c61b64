//! Torque limits and an antagonistic preload on platform robots: a model-based law on the
//! redundant 4-RRR keeps every drive loaded to its side and within its limit while it settles,
//! on both models; a limit below what the jump needs clips the torques and counts the steps;
//! a preload on the non-redundant 3-RRR, or for a law that does not distribute a wrench, is
//! refused naming the field; drives (a lag, a torque-rate limit) shape the applied torques.

use parallel_npd::prelude::*;
use crate::common;

use parallel_npd::scene::platform::parse_platform;

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn scene(preset: &str, controller: &str) -> String {
    format!(
        r#"
description = "a model-based law within torque limits"
[robot]
preset = "{preset}"
[initial]
x = [0.0, 0.0, 0.0]
[target]
x = [0.01, -0.005, 0.05]
[controller]
{controller}
[simulation]
model = "both"
dt = 0.001
duration = 1.5
"#
    )
}

#[test]
fn a_preloaded_model_based_law_keeps_every_drive_on_its_side_within_its_limit() -> TestResult {
    for law in ["computed_torque", "augmented_pd"] {
        let c = format!(
            "law = \"{law}\"\nomega = 28.0\nzeta = 1.0\ntorque_limit = 3.0\ndrive_preload = 0.3"
        );
        let p = parse_platform(&scene("four_rrr", &c), "preload.toml")?;
        let s = p.estimated().ik(&p.target().reference(0.0).x)?.s;
        let sides = parallel_npd::model::Resolution::platform_null_space_sides(&s)?;
        let report = p.run(None, None, &())?;
        assert!(report.finished());
        for m in &report.models {
            let s = &m.summary;
            assert!(
                s.final_position_error_m < 1e-5 && s.final_angle_error_rad < 1e-4,
                "{law}: {s:?}"
            );
            assert_eq!(m.run.saturated_samples, 0, "{law}");
            // Every drive loaded to its side by the preload, and within its limit, throughout.
            let worst = m
                .run
                .samples
                .iter()
                .skip(1)
                .fold(f64::INFINITY, |w, sample| {
                    sample
                        .tau
                        .iter()
                        .zip(&sides)
                        .fold(w, |w, (t, side)| w.min(t * side))
                });
            let peak = m
                .run
                .samples
                .iter()
                .flat_map(|s| s.tau.iter())
                .fold(0.0f64, |a, t| a.max(t.abs()));
            eprintln!("{law}: least loaded drive {worst:.4} N m, peak {peak:.3} N m");
            assert!(worst >= 0.3 - 1e-9, "{law}: a drive at {worst} N m");
            assert!(peak <= 3.0 + 1e-12, "{law}: {peak} N m");
        }
    }
    Ok(())
}

#[test]
fn a_tight_limit_clips_the_torques_and_counts_the_steps() -> TestResult {
    let c = "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0\ntorque_limit = 0.8";
    let p = parse_platform(&scene("three_rrr", c), "tight.toml")?;
    let report = p.run(None, None, &())?;
    for m in &report.models {
        let peak = m
            .run
            .samples
            .iter()
            .flat_map(|s| s.tau.iter())
            .fold(0.0f64, |a, t| a.max(t.abs()));
        eprintln!(
            "{:?}: {} steps clipped, peak {peak}",
            m.summary.model, m.run.saturated_samples
        );
        assert!(m.run.saturated_samples > 0);
        assert!(peak <= 0.8 + 1e-12, "{peak}");
    }
    Ok(())
}

#[test]
fn a_preload_without_redundancy_or_for_another_law_is_refused() {
    for (preset, c, says) in [
        (
            "three_rrr",
            "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0\ndrive_preload = 0.3",
            "controller.drive_preload`: needs a redundant robot (more than 3 actuators); this one has 3",
        ),
        (
            "four_rrr",
            "law = \"pd_gravity\"\nkp = 400.0\nkd = 20.0\ndrive_preload = 0.3",
            "controller.drive_preload`: not used by pd_gravity",
        ),
        (
            "four_rrr",
            "law = \"slotine_li\"\nomega = 28.0\nzeta = 1.0\ngamma = 5.0\ntorque_limit = 0.2\ndrive_preload = 0.3",
            "leaves no room under a torque limit of 0.2 N m",
        ),
        (
            "four_rrr",
            "law = \"joint_pd\"\nkq = 50.0\nkd = 0.5\ntorque_limit = [1.0, 1.0, 1.0]",
            "controller.torque_limit",
        ),
    ] {
        let e = parse_platform(&scene(preset, c), "bad.toml")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{c}: {e}");
    }
}

#[test]
fn drives_lag_and_rate_limit_the_torques_on_both_models() -> TestResult {
    let ctc = "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0";
    let with = |actuation: &str| format!("{}\n[actuation]\n{actuation}\n", scene("four_rrr", ctc));
    let ideal = parse_platform(&scene("four_rrr", ctc), "ideal.toml")?.run(None, None, &())?;
    let limited = parse_platform(&with("rate_limit = 20.0"), "rate.toml")?.run(None, None, &())?;
    let lagged = parse_platform(&with("lag = 0.01"), "lag.toml")?.run(None, None, &())?;
    for ((i, r), l) in ideal.models.iter().zip(&limited.models).zip(&lagged.models) {
        let steepest = |run: &parallel_npd::runner::PlatformRun| {
            run.samples.windows(2).skip(1).fold(0.0f64, |m, w| {
                w[0].tau
                    .iter()
                    .zip(&w[1].tau)
                    .fold(m, |m, (a, b)| m.max((b - a).abs() / 1e-3))
            })
        };
        let peak = |run: &parallel_npd::runner::PlatformRun| {
            run.samples
                .iter()
                .flat_map(|s| s.tau.iter())
                .fold(0.0f64, |a, t| a.max(t.abs()))
        };
        eprintln!(
            "{:?}: steepest {:.1} / {:.1} / {:.1} N m/s, peak {:.3} / {:.3} / {:.3} N m",
            i.summary.model,
            steepest(&i.run),
            steepest(&r.run),
            steepest(&l.run),
            peak(&i.run),
            peak(&r.run),
            peak(&l.run)
        );
        assert!(
            steepest(&r.run) <= 20.0 * (1.0 + 1e-9),
            "the rate limit holds"
        );
        assert!(steepest(&i.run) > 40.0, "the ideal drive is steeper");
        assert!(
            steepest(&l.run) < 0.85 * steepest(&i.run),
            "the lag smooths the torque"
        );
        for run in [&r.summary, &l.summary] {
            assert!(run.final_position_error_m < 1e-4, "{run:?}");
        }
    }
    for (actuation, says) in [
        ("inner_damping = true", "actuation.inner_damping"),
        ("lag = 5.0", "actuation.lag"),
        ("rate_limit = -1.0", "actuation.rate_limit"),
    ] {
        let e = parse_platform(&with(actuation), "bad.toml")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{actuation}: {e}");
    }
    Ok(())
}

#[test]
fn a_preload_adds_an_internal_force_that_moves_nothing() -> TestResult {
    let ctc = "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0";
    let plain = parse_platform(&scene("four_rrr", ctc), "plain.toml")?;
    let loaded = parse_platform(
        &scene("four_rrr", &format!("{ctc}\npreload = 0.3")),
        "p.toml",
    )?;
    let (a, b) = (plain.run(None, None, &())?, loaded.run(None, None, &())?);
    for (m0, m1) in a.models.iter().zip(&b.models) {
        let mut worst_pose: f64 = 0.0;
        let mut internal = (f64::INFINITY, 0.0f64);
        for (s0, s1) in m0.run.samples.iter().zip(&m1.run.samples) {
            worst_pose = worst_pose.max((s0.x - s1.x).norm());
            // The torque's part in the null space of the true S (= S-hat here).
            let s = loaded.robot().ik(&s1.x)?.s;
            let tau = nalgebra::DVector::from_column_slice(&s1.tau);
            let forced = parallel_npd::robot::pinv_transpose_mul(&s, &s.tr_mul(&tau))?;
            let n = (tau - forced).norm();
            internal = (internal.0.min(n), internal.1.max(n));
        }
        eprintln!(
            "{:?}: pose moved {worst_pose:.2e} m, internal force {internal:?} N m",
            m1.summary.model
        );
        // The preload is 0.3 N m of internal force at every sample. Held over a step while `S`
        // turns with the motion it leaves the null space a little: the analytic model moves
        // by 1 um at most (the hold, first order in dt); rapier's loop closures also give under
        // the squeeze (13 um in single precision, 1.8 um with the `f64` engine).
        assert!(
            (internal.0 - 0.3).abs() < 1e-9 && (internal.1 - 0.3).abs() < 1e-9,
            "{internal:?}"
        );
        match m1.summary.model {
            parallel_npd::runner::ModelKind::Engine => {
                let measured = if cfg!(feature = "f64") {
                    1.83e-6
                } else {
                    1.34e-5
                };
                common::assert_band("engine: the pose moved, m", worst_pose, measured, 3.0);
            }
            _ => common::assert_band("analytic: the pose moved, m", worst_pose, 9.7e-7, 3.0),
        }
    }
    let e = parse_platform(
        &scene("three_rrr", &format!("{ctc}\npreload = 0.3")),
        "bad.toml",
    )
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(
        e.contains("controller.preload") && e.contains("no internal forces"),
        "{e}"
    );
    Ok(())
}
