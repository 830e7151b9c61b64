//! `compare`, `check`, `describe` and `list`: what a scene is and how its models agree.

use super::load;
use super::signals::Interrupts;
use parallel_npd::record::RecordingTarget;
use parallel_npd::runner::ModelKind;
use parallel_npd::scene::{Kind, Prepared, SceneRobot, Shipped, Verdict};
use std::path::Path;

/// The signals, as the library's long work sees them.
struct Signals<'a>(&'a Interrupts);

impl parallel_npd::runner::Observer for Signals<'_> {
    fn stop_requested(&self) -> bool {
        self.0.requested()
    }
}

pub(crate) fn compare(
    (scene, accuracy): (&str, Option<parallel_npd::runner::Accuracy>),
    duration: Option<f64>,
    (json, max_dx): (bool, f64),
    rrd: Option<&Path>,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    anyhow::ensure!(
        max_dx.is_finite() && max_dx > 0.0,
        "--max-dx: must be finite and > 0 m, got {max_dx}"
    );
    let mut p = load(scene)?;
    if let Some(a) = accuracy {
        p = p.with_accuracy(a);
    }
    parallel_npd::for_any_scene!(&p, p => compare_scene(p, duration, (json, max_dx), rrd, stop))
}

/// `compare` of a scene of kind `R`.
fn compare_scene<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    duration: Option<f64>,
    (json, max_dx): (bool, f64),
    rrd: Option<&Path>,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let duration = duration.unwrap_or(p.scene().simulation.duration);
    if let Some(f) = rrd
        && parallel_npd::scene::same_file(f, Path::new(p.name()))
    {
        anyhow::bail!(
            "--rrd: `{}` is the scene file the comparison reads: give the recording its own file",
            f.display()
        );
    }
    let c = p.compare(duration, &Signals(stop))?;
    let verdict = c.verdict(max_dx);
    if let Some(f) = rrd {
        c.record(&RecordingTarget::File(f.to_path_buf()), p.robot())?;
    }
    let a = &c.agreement;
    if json {
        let mut v = c.to_json();
        v["max_dx_allowed_m"] = serde_json::json!(max_dx);
        v["verdict"] = serde_json::json!(verdict.as_str());
        out!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        out!(
            "{}: engine vs analytic over {} s of {duration} s ({} samples)",
            p.name(),
            short(c.compared_s()),
            a.samples
        );
        let psi = a
            .max_dpsi_rad
            .map_or(String::new(), |d| format!(", max |dpsi| {d:.3e} rad"));
        out!(
            "max |dX| {:.3e} m, rms |dX| {:.3e} m{psi}, max |dq| {:.3e} rad, max |dtau| {:.3e} N m, max loop gap {:.3e} m",
            a.max_dx_m,
            a.rms_dx_m,
            a.max_dq_rad,
            a.max_dtau_nm,
            a.max_loop_gap_m
        );
        let why = match verdict {
            Verdict::Incomplete if a.samples == 0 => ": no sample reached by both models",
            Verdict::Incomplete => ": interrupted, within the distance where compared",
            _ => "",
        };
        out!(
            "verdict: {}{why} (max |dX| {:.3e} m, allowed {max_dx:.1e} m)",
            match verdict {
                Verdict::Disagree => "DISAGREE",
                v => v.as_str(),
            },
            a.max_dx_m
        );
    }
    if c.interrupted() {
        eprintln!(
            "interrupted: compared over the {} samples both runs reached",
            a.samples
        );
        return Ok(stop.exit_code());
    }
    if let Some(e) = c.fault() {
        eprintln!("run stopped: {e}");
        return Ok(crate::exit::of_fault(e));
    }
    Ok(match verdict {
        Verdict::Disagree => crate::exit::DISAGREE,
        _ => crate::exit::OK,
    })
}

pub(crate) fn check(scene: &str, duration: Option<f64>, stop: &Interrupts) -> anyhow::Result<i32> {
    let p = load(scene)?;
    parallel_npd::for_any_scene!(&p, p => check_scene(p, duration, stop))
}

/// `check` of a scene of kind `R`.
fn check_scene<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    duration: Option<f64>,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    out!("{}: ok ({})", p.name(), p.scene().description);
    if let Some(n) = &p.scene().note {
        out!("note: {n}");
    }
    if let Some(r) = p.theorem4()? {
        let at = if D > 2 {
            "Theorem 4 at the targets (worst), in (x, y, L psi):"
        } else {
            "Theorem 4 at X_d (worst over the targets):"
        };
        print_theorem4(at, &r)?;
    }
    let duration = duration.unwrap_or(p.scene().simulation.duration);
    if duration > 0.0 {
        let run = p.run_observed(ModelKind::Analytic, duration, &Signals(stop))?;
        let trace = &run.trace;
        let end = trace.samples.last().map_or(0.0, |s| s.t);
        if let Some(w) = p.theorem4_along(trace)? {
            print_theorem4(
                &format!(
                    "Theorem 4, worst along the analytic run ({} samples over {end:.2} s):",
                    trace.samples.len()
                ),
                &w,
            )?;
        }
        if run.stop.is_interrupted() {
            eprintln!("interrupted: the worst case is over the run up to {end:.3} s");
            return Ok(stop.exit_code());
        }
        if let Some(e) = run.fault() {
            out!("  (the run stopped: {e})");
            eprintln!("the scene's analytic run stopped: {e}");
            return Ok(crate::exit::of_fault(e));
        }
    }
    Ok(crate::exit::OK)
}

pub(crate) fn print_theorem4(
    title: &str,
    r: &parallel_npd::analysis::Theorem4Report,
) -> anyhow::Result<()> {
    out!("{title}");
    out!(
        "  lambda_m{{Kp}} = {:.4}, lambda_M{{M}} = {:.4}, lambda_m{{S^T Kd S}} = {:.4}, lambda_M{{S^T Kd S}}(estimated) = {:.4}",
        r.lambda_min_kp,
        r.lambda_max_m,
        r.lambda_min_st_kd_s,
        r.lambda_max_shat_kd_shat
    );
    out!(
        "  bound (21) with c = {}: min({:.4}, {:.4}, {:.4}) = {:.4}; mu = {} {}",
        r.c,
        r.mu_bounds[0],
        r.mu_bounds[1],
        r.mu_bounds[2],
        r.mu_bound,
        r.mu,
        if r.mu_satisfies_21 {
            "satisfies (21)"
        } else {
            "VIOLATES (21)"
        }
    );
    out!(
        "  gamma_p = {:.4}, gamma_d = {:.4}, k_Delta = {:.4}, cond(S) = {:.3}",
        r.gamma_p,
        r.gamma_d,
        r.k_delta,
        r.cond_s
    );
    Ok(())
}

pub(crate) fn describe(scene: &str) -> anyhow::Result<i32> {
    let source = parallel_npd::scene::Source::resolve(scene, Kind::Scene)?;
    let p = match parallel_npd::scene::open(&source) {
        Ok(p) => p,
        Err(parallel_npd::scene::SceneError::Field { .. }) => return describe_unchecked(&source),
        Err(e) => return Err(e.into()),
    };
    let json = parallel_npd::for_any_scene!(&p, p => described(p)?);
    out!("{}", serde_json::to_string_pretty(&json)?);
    Ok(0)
}

/// What a scene of kind `R` resolves to, as JSON.
fn described<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
) -> anyhow::Result<serde_json::Value> {
    let sim = &p.scene().simulation;
    let q0 = p.robot().ik(&p.x0())?;
    let s0 = p.robot().singularity_at(&q0, &p.x0());
    Ok(serde_json::json!({
        "scene": p.name(),
        "description": p.scene().description,
        "kind": R::KIND,
        "robot": p.robot().described(),
        "estimated": p.estimated().described(),
        "base_pose": p.scene().robot.base_pose,
        "x0": p.x0().as_slice(),
        "xdot0": p.xdot0().as_slice(),
        "q0": q0.as_slice(),
        "task_scale": p.robot().task_scale().as_slice(),
        "cond_s0": s0.cond_s,
        // Joint angles of every set point in the controller's kinematics (joint PD's q_a,d).
        "targets": p.target().points().iter().map(|(t, x)| {
            let q = p.estimated().ik(x).map(|q| q.as_slice().to_vec()).ok();
            serde_json::json!({"t": t, "x": x.as_slice(), "q_estimated": q})
        }).collect::<Vec<_>>(),
        "dt": sim.dt,
        "solver_iterations": sim.solver_iterations,
        "joints": sim.joints,
        "accuracy": sim.accuracy,
        "control_period": p.control_period(),
        "duration": sim.duration,
    }))
}

/// A scene that parses but does not validate: what resolves of it (its values, the robots,
/// the joint angles at the start where reachable), then the errors; exit code 2.
fn describe_unchecked(source: &parallel_npd::scene::Source) -> anyhow::Result<i32> {
    let u = parallel_npd::scene::read_unchecked(source)?;
    let ok_or_error = |r: &Result<serde_json::Value, _>| match r {
        Ok(robot) => robot.clone(),
        Err(e) => serde_json::json!({ "error": format!("{e}") }),
    };
    let errors: Vec<String> = u.error.iter().map(|e| e.to_string()).collect();
    let json = serde_json::json!({
        "scene": source.display_name(),
        "valid": false,
        "kind": u.kind.as_ref().ok(),
        "values": u.scene,
        "robot": ok_or_error(&u.robot),
        "estimated": u.estimated.as_ref().map(ok_or_error),
        "errors": errors,
    });
    out!("{}", serde_json::to_string_pretty(&json)?);
    for e in &errors {
        eprintln!("error: {}", parallel_npd::scene::printable(&e.to_string()));
    }
    Ok(crate::exit::INPUT)
}

/// Every shipped scene, sweep and suite with its description, by kind.
pub(crate) fn list() -> anyhow::Result<i32> {
    for (kind, title, how) in [
        (Kind::Scene, "scenes", "parallel-npd run NAME"),
        (Kind::Sweep, "sweeps", "parallel-npd sweep NAME"),
        (Kind::Suite, "task suite", "parallel-npd suite NAME"),
    ] {
        out!("{title} ({how}; parallel-npd show NAME prints one):");
        for s in Shipped::all().iter().filter(|s| s.kind() == kind) {
            let robot = match kind {
                Kind::Scene if s.path().starts_with("scenes/platform/") => "platform  ",
                Kind::Scene => "point     ",
                _ => "",
            };
            out!("  {:<28} {robot}{}", s.name(), s.description());
        }
    }
    out!("laws (law = \"NAME\" in a scene's [controller]):");
    for law in parallel_npd::scene::Law::BUILT_IN {
        out!("  {:<28} {}", law.name(), law.summary());
    }
    for name in parallel_npd::scene::registered_laws() {
        out!("  {name:<28} registered by this program; parameters in [controller.params]");
    }
    Ok(0)
}

/// A shipped file's text, to start one's own from: by name (`paper`, `gains`, `suite`; a
/// name both a scene and a sweep have needs its directory, `sweeps/camera`) or by path.
pub(crate) fn show(name: &str) -> anyhow::Result<i32> {
    let path = name.strip_suffix(".toml").unwrap_or(name);
    let by_path = Shipped::at(&format!("{path}.toml"));
    let by_name: Vec<&Shipped> = Shipped::all().iter().filter(|s| s.name() == path).collect();
    let found = match (by_path, by_name.as_slice()) {
        (Some(s), _) => s,
        (None, [s]) => *s,
        (None, []) => anyhow::bail!(
            "`{name}`: no shipped scene, sweep or suite of that name (`parallel-npd list`)"
        ),
        (None, several) => anyhow::bail!(
            "`{name}` is shipped as {}: name one of them",
            several
                .iter()
                .map(|s| format!("`{}`", s.path().trim_end_matches(".toml")))
                .collect::<Vec<_>>()
                .join(" and ")
        ),
    };
    {
        use std::io::Write as _;
        write!(std::io::stdout().lock(), "{}", found.text())?;
    }
    Ok(0)
}

/// A number for people: its shortest decimal within a millionth (no float noise).
pub(crate) fn short(t: f64) -> String {
    let rounded = (t * 1e6).round() / 1e6;
    format!("{rounded}")
}
