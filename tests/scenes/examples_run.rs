//! The examples run inside the test suite: their code is compiled in here and executed.

#[path = "../../examples/drop_into_scene.rs"]
mod drop_into_scene;

/// The example on a point and a platform scene: the same code drops either robot into the
/// user's world.
#[test]
fn drop_into_scene_runs_the_ball_hits_and_the_robot_recovers() {
    for file in [
        "scenes/drop_in.toml",
        "scenes/platform/four_rrr_drop_in.toml",
    ] {
        check_drop_in(file);
    }
}

fn check_drop_in(file: &str) {
    let out = drop_into_scene::run(file, false).unwrap();
    eprintln!("{file}: {out:?}");
    let hit = out.impact_time_s.expect("the ball never touched the robot");
    assert!(hit > 2.5 && hit < 3.0, "impact at {hit} s");
    // Settled when the ball lands; the hit pushes the end effector visibly, then the
    // controller brings it back.
    assert!(out.error_at_drop_m < 1e-3, "{out:?}");
    assert!(
        out.worst_error_after_drop_m > 2.0 * out.error_at_drop_m,
        "{out:?}"
    );
    assert!(
        out.final_error_m < 1e-3,
        "final |X~| = {} m",
        out.final_error_m
    );
    assert!(
        out.worst_loop_gap_m < 1e-4,
        "loop gap {} m",
        out.worst_loop_gap_m
    );
}

#[path = "../../examples/platform_swing.rs"]
#[allow(dead_code)]
mod platform_swing;

#[test]
fn platform_swing_sags_turns_and_stays_assembled() -> anyhow::Result<()> {
    use parallel_npd::robot::PlatformRobot;
    let robot = PlatformRobot::three_rrr();
    let path = platform_swing::swing(&robot, &nalgebra::Vector3::zeros(), 1.0, 1e-3)?;
    assert_eq!(path.len(), 1001);
    let lowest = path.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let turned = path.iter().map(|p| p[2].abs()).fold(0.0, f64::max);
    // Measured over 2 s: y down to -8.9 mm, |psi| up to 5.5 mrad (docs/verification.md).
    assert!((-0.012..-0.006).contains(&lowest), "lowest y {lowest} m");
    assert!(
        (0.002..0.012).contains(&turned),
        "largest |psi| {turned} rad"
    );
    Ok(())
}

#[cfg(feature = "calibrate")]
#[path = "../../examples/calibration_study.rs"]
#[allow(dead_code)]
mod calibration_study;

/// The study on one noise level, pose count, offset and seed: six rows (three laws on two
/// estimates); on seed 0, calibrating 15 poses at 0.1 mm brings computed torque's set-point
/// error from 0.16 mm to 0.072 mm (measured; bands of about 3x); run again, it finds every
/// sample done and adds no row.
#[cfg(feature = "calibrate")]
#[test]
fn the_calibration_study_calibrates_runs_and_resumes() -> anyhow::Result<()> {
    use parallel_npd::sweep::{StudyPlan, run_study};
    let plan = StudyPlan {
        sigmas: vec![1e-4],
        poses: vec![15],
        offsets: vec![0.02],
        seeds: 1,
        ..StudyPlan::default()
    }
    .checked()?;
    let out = std::env::temp_dir().join(format!("parallel_npd_study_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let rows = run_study(&plan, &out, 1, &|| false)?;
    let text = std::fs::read_to_string(&rows)?;
    assert_eq!(text.lines().count(), 7, "{text}");
    let final_error = |law: &str, estimate: &str| -> f64 {
        let line = text
            .lines()
            .find(|l| l.contains(&format!(",{law},{estimate},")))
            .unwrap_or_else(|| panic!("no {law} {estimate}: {text}"));
        line.split(',')
            .nth(10)
            .and_then(|c| c.parse().ok())
            .unwrap_or(f64::NAN)
    };
    let (before, after) = (
        final_error("computed_torque", "uncalibrated"),
        final_error("computed_torque", "calibrated"),
    );
    eprintln!("computed torque: {before:e} m uncalibrated, {after:e} m calibrated");
    assert!((0.055e-3..0.45e-3).contains(&before), "{before}");
    assert!((0.025e-3..0.2e-3).contains(&after), "{after}");
    assert!(after < before);
    assert!(out.join("calibration_study.png").is_file());
    run_study(&plan, &out, 1, &|| false)?;
    assert_eq!(
        std::fs::read_to_string(&rows)?,
        text,
        "a finished study ran again"
    );
    calibration_study::print_table(&text);
    let _ = std::fs::remove_dir_all(&out);
    Ok(())
}

#[path = "../../examples/work_precision.rs"]
#[allow(dead_code)]
mod work_precision;

/// The work-precision study on the swing, briefly: the reference converged to round-off, the
/// analytic model's RK4 of fourth order (halving dt divides the error by about 16), the
/// engine of first order in its substep (doubling the iterations halves the error).
#[test]
fn the_work_precision_study_finds_each_methods_order() -> anyhow::Result<()> {
    let scene = parallel_npd::scene::load(std::path::Path::new(&format!(
        "{}/scenes/swing.toml",
        env!("CARGO_MANIFEST_DIR")
    )))?;
    let study = work_precision::Study {
        duration: 0.4,
        period: 4e-3,
        repeats: 1,
    };
    let (reference, points) = parallel_npd::for_any_scene!(&scene, p => study.of(p))?;
    let own = reference["self_error_m"].as_f64().unwrap_or(f64::NAN);
    assert!(own < 1e-13, "{own:e}");
    let error = |method: &str, dt: f64, iterations: Option<usize>| {
        points
            .iter()
            .find(|p| {
                p.method == method && (p.dt_s - dt).abs() < 1e-12 && p.iterations == iterations
            })
            .and_then(|p| p.max_dx_m)
            .unwrap_or(f64::NAN)
    };
    let rk4 = error("analytic_rk4", 2e-3, None) / error("analytic_rk4", 1e-3, None);
    let engine = error("engine_impulse", 1e-3, Some(4)) / error("engine_impulse", 1e-3, Some(8));
    eprintln!(
        "error ratios: RK4 over a halved dt {rk4:.2}, the engine over doubled iterations {engine:.2}"
    );
    assert!((8.0..32.0).contains(&rk4), "{rk4}");
    assert!((1.4..2.8).contains(&engine), "{engine}");
    assert!(
        points
            .iter()
            .all(|p| p.fault.is_none() && p.us_per_sim_ms > 0.0)
    );
    Ok(())
}
