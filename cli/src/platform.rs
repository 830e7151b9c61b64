//! `run` of a platform-robot scene: the library's `scene::platform` runs it and writes its
//! outputs; here the arguments, the table or JSON and the exit code.

use super::Outputs;
use super::progress::Progress;
use super::run::{Request, Watch, viewer_version};
use super::signals::Interrupts;
use parallel_npd::record::RecordingTarget;
use parallel_npd::scene::platform::{
    PlatformOutputs, PlatformPrepared, PlatformReport, is_platform_scene, parse_platform,
};
use parallel_npd::scene::{Kind, ModelChoice, SceneError, Source};

/// The platform scene `arg` names (a file or a shipped platform scene), or none when it names a
/// point-robot scene (or nothing: the point-robot loader then says so).
pub(crate) fn load(arg: &str) -> anyhow::Result<Option<PlatformPrepared>> {
    let source = match Source::resolve(arg, Kind::Scene) {
        Ok(s) => s,
        Err(e) => match Source::resolve(arg, Kind::Platform) {
            Ok(s) => s,
            Err(_) => return Err(e.into()),
        },
    };
    let text = source.read()?;
    if !is_platform_scene(&text) {
        return Ok(None);
    }
    Ok(Some(parse_platform(&text, &source.display_name())?))
}

pub(crate) fn run(
    mut p: PlatformPrepared,
    req: Request,
    out: Outputs,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    if out.plots.is_some() {
        return Err(SceneError::Field {
            path: "--plots".into(),
            reason: "figures are not drawn for platform scenes: use --rrd or --csv".into(),
        }
        .into());
    }
    if let Some(n) = req.record_every {
        p = p.with_record_every(n)?;
    }
    let outputs = outputs(&p, &out);
    p.prepare_outputs(&outputs)?;
    let bar = Progress::new();
    let start = std::time::Instant::now();
    let report = p.run(req.model, req.duration, &Watch { bar: &bar, stop })?;
    bar.finish();
    let wall = start.elapsed().as_secs_f64();
    let written = p.write_outputs(&report, &outputs)?;
    print(&report, &p, &out, wall, &written)?;
    let fault = report.models.iter().find_map(|m| m.run.fault.as_ref());
    if let Some(f) = fault {
        eprintln!("run stopped: {f} (outputs written up to that point)");
        return Ok(super::exit::of_fault(f));
    }
    Ok(if report.interrupted {
        stop.exit_code()
    } else {
        super::exit::OK
    })
}

/// The scene's outputs (unless `--no-outputs`) with the command line's on top.
fn outputs(p: &PlatformPrepared, out: &Outputs) -> PlatformOutputs {
    let mut o = if out.no_outputs {
        PlatformOutputs::default()
    } else {
        p.scene_outputs()
    };
    if let Some(c) = &out.csv {
        o.csv = Some(c.clone());
    }
    if let Some(f) = &out.rrd {
        o.recording = Some(RecordingTarget::File(f.clone()));
    }
    if out.spawn {
        o.recording = Some(RecordingTarget::Spawn);
    }
    if let Some(a) = &out.connect {
        o.recording = Some(RecordingTarget::Connect(a.clone()));
    }
    o
}

fn print(
    report: &PlatformReport,
    p: &PlatformPrepared,
    out: &Outputs,
    wall: f64,
    written: &[String],
) -> anyhow::Result<()> {
    if out.json {
        let mut json = report.to_json();
        json["scene"] = p.name().into();
        json["wall_s"] = wall.into();
        json["outputs"] = written.into();
        out!(
            "{}",
            serde_json::to_string_pretty(&json).unwrap_or_default()
        );
        return Ok(());
    }
    let m = &p.scene().metrics;
    out!("{}: {}", p.name(), p.scene().description);
    out!(
        "{:<9} {:>14} {:>14} {:>22} {:>12} {:>12}",
        "model",
        "final |x~,y~|",
        "final |psi~|",
        "settled (tolerances)",
        "peak torque",
        "loop gap"
    );
    for s in report.models.iter().map(|r| &r.summary) {
        out!(
            "{:<9} {:>12.3e} m {:>10.3e} rad {:>22} {:>9.3} Nm {:>12}",
            s.model.as_str(),
            s.final_position_error_m,
            s.final_angle_error_rad,
            s.settled_at_s
                .map_or("never".into(), |t| format!("{t:.2} s")),
            s.max_torque_nm,
            if s.model.as_str() == "engine" {
                format!("{:.2e} m", s.max_loop_gap_m)
            } else {
                "-".into()
            }
        );
    }
    out!(
        "tolerances: {} m and {} rad ([metrics]); wall time {wall:.2} s",
        m.position_tolerance,
        m.angle_tolerance
    );
    if let Some(a) = &report.agreement {
        out!(
            "engine - analytic: {:.2e} m, {:.2e} rad at most",
            a.max_position_m,
            a.max_angle_rad
        );
    }
    if report.interrupted {
        out!("interrupted: every output is complete up to there");
    }
    if let Some(r) = written.iter().find(|w| w.ends_with(".rrd")) {
        out!(
            "open the recording with rerun {v} or newer (pip install rerun-sdk=={v}): rerun {r}",
            v = viewer_version(),
        );
    }
    Ok(())
}

/// `compare` of a platform scene: both models, their agreement and a verdict against
/// `max_dx` (m, on the platform's position).
pub(crate) fn compare(
    p: &PlatformPrepared,
    duration: Option<f64>,
    (json, max_dx): (bool, f64),
    rrd: Option<&std::path::Path>,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let bar = Progress::new();
    let report = p.run(
        Some(ModelChoice::Both),
        duration,
        &Watch { bar: &bar, stop },
    )?;
    bar.finish();
    if let Some(f) = rrd {
        let outputs = PlatformOutputs {
            csv: None,
            recording: Some(RecordingTarget::File(f.to_path_buf())),
        };
        p.write_outputs(&report, &outputs)?;
    }
    let Some(a) = report.agreement else {
        anyhow::bail!("compare: the engine or the model did not run");
    };
    let agree = a.max_position_m <= max_dx;
    if json {
        let mut v = report.to_json();
        v["max_dx_allowed_m"] = max_dx.into();
        v["verdict"] = if agree { "agree" } else { "disagree" }.into();
        out!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        out!(
            "{}: engine vs analytic over {} samples",
            p.name(),
            a.samples
        );
        out!(
            "max |dx, dy| {:.3e} m, max |dpsi| {:.3e} rad, max loop gap {:.3e} m",
            a.max_position_m,
            a.max_angle_rad,
            a.max_loop_gap_m
        );
        out!(
            "verdict: {} (max |dx, dy| {:.3e} m, allowed {max_dx:.1e} m)",
            if agree { "agree" } else { "DISAGREE" },
            a.max_position_m
        );
    }
    if let Some(f) = report.models.iter().find_map(|m| m.run.fault.as_ref()) {
        eprintln!("run stopped: {f}");
        return Ok(super::exit::of_fault(f));
    }
    if report.interrupted {
        return Ok(stop.exit_code());
    }
    Ok(if agree {
        super::exit::OK
    } else {
        super::exit::DISAGREE
    })
}

/// `check` of a platform scene: valid, Theorem 4 at the targets and along an analytic run.
pub(crate) fn check(
    p: &PlatformPrepared,
    duration: Option<f64>,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    out!("{}: ok ({})", p.name(), p.scene().description);
    if let Some(r) = p.theorem4()? {
        super::inspect::print_theorem4("Theorem 4 at the targets, in (x, y, L psi):", &r)?;
    }
    if duration == Some(0.0) {
        return Ok(super::exit::OK);
    }
    let bar = Progress::new();
    let report = p.run(
        Some(ModelChoice::Analytic),
        duration,
        &Watch { bar: &bar, stop },
    )?;
    bar.finish();
    let Some(m) = report.models.first() else {
        return Ok(super::exit::OK);
    };
    if let Some(w) = p.theorem4_along(&m.run)? {
        super::inspect::print_theorem4(
            &format!(
                "Theorem 4, worst along the analytic run ({} samples over {:.2} s):",
                m.run.samples.len(),
                m.summary.t_end_s
            ),
            &w,
        )?;
    }
    if let Some(f) = &m.run.fault {
        eprintln!("the scene's analytic run stopped: {f}");
        return Ok(super::exit::of_fault(f));
    }
    if report.interrupted {
        return Ok(stop.exit_code());
    }
    Ok(super::exit::OK)
}

/// `describe` of a platform scene: the resolved robot, estimate, start and settings as JSON.
pub(crate) fn describe(p: &PlatformPrepared) -> anyhow::Result<i32> {
    let x0 = p.x0();
    let m = p.robot().ik(&x0)?;
    let sim = &p.scene().simulation;
    let json = serde_json::json!({
        "scene": p.name(),
        "description": p.scene().description,
        "robot": p.robot().description(),
        "estimated": p.estimated().description(),
        "x0": x0.as_slice(),
        "q0": m.theta.iter().chain(&m.phi).collect::<Vec<_>>(),
        "characteristic_length_m": p.robot().characteristic_length(),
        "platform_conditioning": p.robot().platform_conditioning(&m),
        "dt": sim.dt,
        "duration": sim.duration,
        "model": sim.model,
    });
    out!(
        "{}",
        serde_json::to_string_pretty(&json).unwrap_or_default()
    );
    Ok(super::exit::OK)
}
