//! Torque limits, an antagonistic preload and drives, each check written once and run on every
//! kind of robot (the paper robot, three drives on two coordinates; the 4-RRR platform, four
//! on three): a preloaded model-based law keeps every drive loaded to its side and within its
//! limit while it settles, on both models; a limit below what the jump needs clips the torques
//! and counts the samples; a preload on a robot without redundancy, or for a law that does not
//! distribute a force, is refused naming the field; drives (a lag, a torque-rate limit) shape
//! the applied torques; a null-space preload is an internal force that moves nothing.

use crate::common::{self, TestKind, run_scene, scene_of};
use parallel_npd::model::Resolution;
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::{ModelKind, Trace};
use parallel_npd::scene::Prepared;

const CTC: &str = "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0";

/// The largest `|tau_i|` of a run, N m.
fn peak<const D: usize>(trace: &Trace<D>) -> f64 {
    trace
        .samples
        .iter()
        .flat_map(|s| s.tau.iter())
        .fold(0.0, |a, t| a.max(t.abs()))
}

/// The steepest change of any torque between samples 1 ms apart, N m/s.
fn steepest<const D: usize>(trace: &Trace<D>) -> f64 {
    trace.samples.windows(2).skip(1).fold(0.0, |m, w| {
        w[0].tau
            .iter()
            .zip(&w[1].tau)
            .fold(m, |m, (a, b)| m.max((b - a).abs() / 1e-3))
    })
}

/// The sides the preload loads at the goal, from the estimate's `S` there.
fn sides<R: TestKind<D>, const D: usize>(p: &Prepared<R, D>) -> Vec<f64> {
    let x = p.target().at(0.0);
    let s = p
        .estimated()
        .s_at(&p.estimated().ik(&x).unwrap(), &x)
        .unwrap();
    Resolution::null_space_sides(&s).unwrap()
}

fn preloaded_laws_hold_their_sides<R: TestKind<D>, const D: usize>() {
    for law in ["computed_torque", "augmented_pd"] {
        let c = format!(
            "law = \"{law}\"\nomega = 28.0\nzeta = 1.0\ntorque_limit = 3.0\ndrive_preload = 0.3"
        );
        let p = scene_of::<R, D>(R::REDUNDANT, &c, "", 1.5).unwrap();
        let sides = sides(&p);
        let report = run_scene(&p);
        assert!(report.stop.is_finished(), "{law}: {:?}", report.stop);
        for m in &report.runs {
            let s = &m.summary;
            let what = format!("{} {law} {:?}", R::REDUNDANT, s.model);
            assert!(s.final_error_m < 1e-5, "{what}: {s:?}");
            assert!(
                s.final_angle_error_rad.unwrap_or(0.0) < 1e-4,
                "{what}: {s:?}"
            );
            assert_eq!(s.saturated_samples, 0, "{what}");
            // Every drive within its limit throughout, and loaded to its side by the preload
            // once the approach is over (during it the paper robot asks for forces the
            // preloaded bounds cannot give: the law then commands the least-norm torque).
            let loaded = |sample: &parallel_npd::runner::Sample<D>| {
                sample
                    .tau
                    .iter()
                    .zip(&sides)
                    .fold(f64::INFINITY, |w, (t, side)| w.min(t * side))
            };
            let samples = &m.trace.samples[1..];
            let unloaded = samples.iter().filter(|s| loaded(s) < 0.3 - 1e-9).count();
            let late = samples
                .iter()
                .filter(|s| s.t >= 0.5)
                .map(loaded)
                .fold(f64::INFINITY, f64::min);
            eprintln!(
                "{what}: {unloaded} samples not loaded, then the least loaded drive {late:.4} N m, \
                 peak {:.3} N m",
                peak(&m.trace)
            );
            assert!(late >= 0.3 - 1e-9, "{what}: a drive at {late} N m");
            // Measured: 4 samples on the paper robot, none on the 4-RRR.
            assert!(unloaded <= 10, "{what}: {unloaded} samples not loaded");
            assert!(peak(&m.trace) <= 3.0 + 1e-12, "{what}");
        }
    }
}

#[test]
fn a_preloaded_model_based_law_keeps_every_drive_on_its_side_within_its_limit() {
    preloaded_laws_hold_their_sides::<Robot, 2>();
    preloaded_laws_hold_their_sides::<PlatformRobot, 3>();
}

fn tight_limit_clips<R: TestKind<D>, const D: usize>(limit: f64) {
    let c = format!("{CTC}\ntorque_limit = {limit}");
    let report = run_scene(&scene_of::<R, D>(R::EXACT, &c, "", 1.0).unwrap());
    for m in &report.runs {
        let (clipped, top) = (m.summary.saturated_samples, peak(&m.trace));
        eprintln!(
            "{} {:?}: {clipped} samples clipped, peak {top}",
            R::EXACT,
            m.summary.model
        );
        assert!(clipped > 0);
        assert!(top <= limit + 1e-12, "{top}");
    }
}

#[test]
fn a_tight_limit_clips_the_torques_and_counts_the_samples() {
    tight_limit_clips::<Robot, 2>(0.8);
    tight_limit_clips::<PlatformRobot, 3>(0.8);
}

/// What each bad preload or limit says, on kind `R`.
fn refusals<R: TestKind<D>, const D: usize>() -> Vec<(String, String)> {
    let m = R::presets().last().unwrap().1.n();
    let cases = [
        (
            R::EXACT,
            format!("{CTC}\ndrive_preload = 0.3"),
            format!("controller.drive_preload`: needs a redundant robot (more than {D} actuators)"),
        ),
        (
            R::REDUNDANT,
            "law = \"pd_gravity\"\nkp = 400.0\nkd = 20.0\ndrive_preload = 0.3".into(),
            "`controller.drive_preload`: the `pd_gravity` law does not use it".into(),
        ),
        (
            R::REDUNDANT,
            "law = \"slotine_li\"\nomega = 28.0\nzeta = 1.0\ngamma = 5.0\ntorque_limit = 0.2\n\
             drive_preload = 0.3"
                .into(),
            "leaves no room under a torque limit of 0.2 N m".into(),
        ),
        (
            R::REDUNDANT,
            format!(
                "law = \"joint_pd\"\nkq = 50.0\nkd = 0.5\ntorque_limit = [{}]",
                vec!["1.0"; m + 1].join(", ")
            ),
            "controller.torque_limit".into(),
        ),
        (
            R::EXACT,
            format!("{CTC}\npreload = 0.3"),
            "has no internal forces".into(),
        ),
    ];
    cases
        .into_iter()
        .map(|(preset, c, says)| {
            let e = scene_of::<R, D>(preset, &c, "", 1.0)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            (format!("{preset}: {c}: {e}"), says)
        })
        .collect()
}

#[test]
fn a_preload_without_redundancy_or_for_another_law_is_refused() {
    for (e, says) in refusals::<Robot, 2>()
        .iter()
        .chain(&refusals::<PlatformRobot, 3>())
    {
        assert!(e.contains(says.as_str()), "{says}\n{e}");
    }
}

fn drives_shape_the_torques<R: TestKind<D>, const D: usize>() {
    let run = |actuation: &str| {
        let extra = if actuation.is_empty() {
            String::new()
        } else {
            format!("[actuation]\n{actuation}")
        };
        run_scene(&scene_of::<R, D>(R::REDUNDANT, CTC, &extra, 1.5).unwrap())
    };
    let (ideal, limited, lagged) = (run(""), run("rate_limit = 20.0"), run("lag = 0.01"));
    for ((i, r), l) in ideal.runs.iter().zip(&limited.runs).zip(&lagged.runs) {
        let what = format!("{} {:?}", R::REDUNDANT, i.summary.model);
        let (si, sr, sl) = (steepest(&i.trace), steepest(&r.trace), steepest(&l.trace));
        eprintln!("{what}: steepest {si:.1} / {sr:.1} / {sl:.1} N m/s");
        assert!(sr <= 20.0 * (1.0 + 1e-9), "{what}: the rate limit holds");
        assert!(si > 1.5 * 20.0, "{what}: the ideal drive is steeper");
        assert!(sl < 0.85 * si, "{what}: the lag smooths the torque");
        for run in [&r.summary, &l.summary] {
            assert!(run.final_error_m < 1e-4, "{what}: {run:?}");
        }
    }
    for (actuation, says) in [
        ("inner_damping = true", "actuation.inner_damping"),
        ("lag = 5.0", "actuation.lag"),
        ("rate_limit = -1.0", "actuation.rate_limit"),
    ] {
        let extra = format!("[actuation]\n{actuation}");
        let e = scene_of::<R, D>(R::REDUNDANT, CTC, &extra, 1.5)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{actuation}: {e}");
    }
}

#[test]
fn drives_lag_and_rate_limit_the_torques_on_both_models() {
    drives_shape_the_torques::<Robot, 2>();
    drives_shape_the_torques::<PlatformRobot, 3>();
}

/// How far the pose moves (m) when a null-space preload of 0.3 N m is added, per model, the
/// internal force checked at every sample.
fn preload_moves<R: TestKind<D>, const D: usize>() -> Vec<(ModelKind, f64)> {
    let plain = scene_of::<R, D>(R::REDUNDANT, CTC, "", 1.5).unwrap();
    let loaded = scene_of::<R, D>(R::REDUNDANT, &format!("{CTC}\npreload = 0.3"), "", 1.5).unwrap();
    let (a, b) = (run_scene(&plain), run_scene(&loaded));
    a.runs
        .iter()
        .zip(&b.runs)
        .map(|(m0, m1)| {
            let moved = common::max_dx(&m0.trace, &m1.trace);
            // The preload is 0.3 N m of internal force (the torque's part in the null space
            // of the true S, equal to S-hat here) at every sample: to round-off on the
            // analytic model; on the engine to the loops' closure (a platform's S mixes the
            // measured angles with the measured pose, which close only to solver tolerance).
            let tolerance = if m1.summary.model == ModelKind::Engine {
                2e-5
            } else {
                1e-9
            };
            for s in m1.trace.samples.iter().skip(1) {
                assert!(
                    (s.internal_force - 0.3).abs() < tolerance,
                    "{}",
                    s.internal_force
                );
            }
            (m1.summary.model, moved)
        })
        .collect()
}

#[test]
fn a_preload_adds_an_internal_force_that_moves_nothing() {
    // Held over a step while `S` turns with the motion the preload leaves the null space a
    // little: the analytic model moves by a first-order amount (measured 8.9e-7 m on the paper
    // robot, 8.3e-7 m on the 4-RRR), the engine by about as much (1.7e-6 m, 1.2e-6 m; 7.0e-7
    // and 5.0e-7 m with the `f64` engine).
    let engine = if cfg!(feature = "f64") {
        [7.0e-7, 5.0e-7]
    } else {
        [1.7e-6, 1.2e-6]
    };
    let measured = [
        ("paper", preload_moves::<Robot, 2>(), [8.9e-7, engine[0]]),
        (
            "four_rrr",
            preload_moves::<PlatformRobot, 3>(),
            [8.3e-7, engine[1]],
        ),
    ];
    for (preset, moves, [analytic, engine]) in measured {
        for (model, moved) in moves {
            let want = if model == ModelKind::Engine {
                engine
            } else {
                analytic
            };
            common::assert_band(
                &format!("{preset} {model:?}: the pose moved, m"),
                moved,
                want,
                3.0,
            );
        }
    }
}
