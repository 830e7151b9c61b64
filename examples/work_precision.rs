//! Work-precision of this crate's two simulators on one scene (point or platform, by the same
//! code): error against cost, every method over its step sizes and settings.
//!
//! The law is digital, as on a real controller and in the scenes: sampled every control
//! period `Tc` (`--control-period`, default the scene's) and held in between. Every simulator
//! integrates the same sampled loop, so the error is how well it integrates the robot between
//! samples, not how the sampling changes the loop:
//!
//! - the reference: the analytic model, RK4 at dt = 1/32 ms, checked against dt = 1/64 ms;
//! - `analytic_rk4` over dt = 0.25-4 ms;
//! - `engine_multibody` and `engine_impulse` (the rapier multibody, the open chain in reduced
//!   coordinates or as impulse joints) over dt = 0.25-2 ms x solver iterations 1-32;
//!
//! each dt a whole fraction of `Tc` (which must divide 4 ms). Error is the largest `|dX|` from
//! the reference on a 4 ms grid over the run (m; a platform's position only); cost is the wall
//! time of the whole run (built, stepped, recorded every 4 ms) per simulated millisecond, best
//! of `--repeats`. A run that stops on a fault is kept with its fault and no error.
//! `peers/work_precision.py` adds MuJoCo's integrators and draws the diagrams.
//!
//! `cargo run --release --example work_precision -- SCENE [--duration S] [--control-period S]
//! [--repeats K]`

use parallel_npd::engine::JointModel;
use parallel_npd::runner::{ModelKind, Trace};
use parallel_npd::scene::{Prepared, Scene, SceneRobot};
use std::path::Path;
use std::time::Instant;

/// The grid every run is recorded on, s: a whole number of steps of every dt tried.
const GRID: f64 = 4e-3;
const REFERENCE_DT: f64 = 1e-3 / 32.0;

/// One method at one setting, measured.
#[derive(serde::Serialize)]
pub struct Point {
    /// `analytic_rk4`, `engine_multibody` or `engine_impulse`.
    pub method: &'static str,
    /// The step, s.
    pub dt_s: f64,
    /// The law's sampling period, s.
    pub control_period_s: f64,
    /// rapier's solver iterations (the engine only).
    pub iterations: Option<usize>,
    /// The largest position error from the reference on the grid, m (none: it faulted).
    pub max_dx_m: Option<f64>,
    /// Wall time per simulated millisecond, us.
    pub us_per_sim_ms: f64,
    /// Why the run stopped early, if it did.
    pub fault: Option<String>,
}

/// A run's settings.
#[derive(Clone, Copy)]
struct Setting {
    method: &'static str,
    model: ModelKind,
    dt: f64,
    iterations: Option<usize>,
    joints: JointModel,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().map_or("scenes/swing.toml", String::as_str);
    let flag = |name: &str, default: f64| -> anyhow::Result<f64> {
        match args.iter().position(|a| a == name) {
            Some(i) => Ok(args.get(i + 1).map_or("", String::as_str).parse()?),
            None => Ok(default),
        }
    };
    let duration = flag("--duration", 2.0)?;
    let repeats = flag("--repeats", 3.0)? as usize;
    let scene = parallel_npd::scene::load(Path::new(path))?;
    let sim = &scene.scene().simulation;
    let period = flag("--control-period", sim.control_period.unwrap_or(sim.dt))?;
    let whole = |a: f64, b: f64| ((a / b) - (a / b).round()).abs() < 1e-9;
    if !(period > 0.0 && whole(GRID, period)) {
        anyhow::bail!("--control-period: {period} s does not divide the 4 ms grid");
    }
    let run = Study {
        duration,
        period,
        repeats: repeats.max(1),
    };
    let report = parallel_npd::for_any_scene!(&scene, p => run.of(p))?;
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::json!({
            "scene": path,
            "duration_s": duration,
            "grid_s": GRID,
            "control_period_s": period,
            "f64_engine": cfg!(feature = "f64"),
            "reference": report.0,
            "series": report.1,
        }))?
    );
    Ok(())
}

/// Every setting tried whose step is a whole fraction of the control period `period`.
fn settings(period: f64) -> Vec<Setting> {
    let fits = |dt: f64| {
        dt <= period * (1.0 + 1e-9) && ((period / dt).round() * dt - period).abs() < 1e-12
    };
    let mut out = Vec::new();
    for dt in [0.25e-3, 0.5e-3, 1e-3, 2e-3, 4e-3]
        .into_iter()
        .filter(|d| fits(*d))
    {
        out.push(Setting {
            method: "analytic_rk4",
            model: ModelKind::Analytic,
            dt,
            iterations: None,
            joints: JointModel::Multibody,
        });
    }
    for (method, joints) in [
        ("engine_multibody", JointModel::Multibody),
        ("engine_impulse", JointModel::Impulse),
    ] {
        for dt in [0.25e-3, 0.5e-3, 1e-3, 2e-3]
            .into_iter()
            .filter(|d| fits(*d))
        {
            for iterations in [1, 2, 4, 8, 16, 32] {
                out.push(Setting {
                    method,
                    model: ModelKind::Engine,
                    dt,
                    iterations: Some(iterations),
                    joints,
                });
            }
        }
    }
    out
}

/// The scene `p` with `s`'s step, iterations and joint model, the law held over `period`,
/// recorded on the grid, without outputs.
fn configured<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    s: &Setting,
    (duration, period): (f64, f64),
) -> Scene {
    let mut scene = p.scene().clone();
    let sim = &mut scene.simulation;
    sim.dt = s.dt;
    sim.control_period = Some(period);
    sim.duration = duration;
    sim.record_every = Some((GRID / s.dt).round() as usize);
    sim.control = parallel_npd::runner::ControlSampling::Zoh;
    if let Some(k) = s.iterations {
        sim.solver_iterations = k;
    }
    sim.joints = s.joints;
    scene.outputs = Default::default();
    scene
}

/// The study's settings.
pub struct Study {
    /// Each run's length, s.
    pub duration: f64,
    /// The law's sampling period, s (divides the grid).
    pub period: f64,
    /// Runs per setting; the fastest is its cost.
    pub repeats: usize,
}

/// One run of `s`: its trace (or its fault) and its wall time, s.
fn timed<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    s: &Setting,
    (duration, period): (f64, f64),
) -> anyhow::Result<(Result<Trace<D>, String>, f64)> {
    let prepared = Prepared::<R, D>::new(configured(p, s, (duration, period)))?;
    let t0 = Instant::now();
    let run = prepared.run(s.model, duration)?;
    let wall = t0.elapsed().as_secs_f64();
    Ok(match run.fault() {
        Some(f) => (Err(f.to_string()), wall),
        None => (Ok(run.trace), wall),
    })
}

/// The largest position difference between two traces on the grid they share, m.
fn max_dx<const D: usize>(a: &Trace<D>, b: &Trace<D>) -> f64 {
    a.samples
        .iter()
        .zip(&b.samples)
        .map(|(p, q)| ((p.x[0] - q.x[0]).powi(2) + (p.x[1] - q.x[1]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

impl Study {
    /// The reference (its grid samples and its own error against a run at half its step) and
    /// every setting's point.
    pub fn of<R: SceneRobot<D>, const D: usize>(
        &self,
        p: &Prepared<R, D>,
    ) -> anyhow::Result<(serde_json::Value, Vec<Point>)> {
        let times = (self.duration, self.period);
        let reference_at = |dt| Setting {
            method: "reference",
            model: ModelKind::Analytic,
            dt,
            iterations: None,
            joints: JointModel::Multibody,
        };
        let reference = match timed(p, &reference_at(REFERENCE_DT), times)?.0 {
            Ok(t) => t,
            Err(f) => anyhow::bail!("the reference run stopped: {f}"),
        };
        let finer = timed(p, &reference_at(REFERENCE_DT / 2.0), times)?.0;
        let self_error = finer.map(|t| max_dx(&t, &reference)).ok();
        let mut points = Vec::new();
        for s in settings(self.period) {
            let mut best = f64::INFINITY;
            let mut outcome = Err(String::new());
            for _ in 0..self.repeats {
                let (o, wall) = timed(p, &s, times)?;
                best = best.min(wall);
                outcome = o;
            }
            points.push(Point {
                method: s.method,
                dt_s: s.dt,
                control_period_s: self.period,
                iterations: s.iterations,
                max_dx_m: outcome.as_ref().ok().map(|t| max_dx(t, &reference)),
                us_per_sim_ms: 1e6 * best / (self.duration * 1e3),
                fault: outcome.err(),
            });
            eprint!(".");
        }
        eprintln!();
        let value = serde_json::json!({
            "dt_s": REFERENCE_DT,
            "self_error_m": self_error,
            "t": reference.samples.iter().map(|s| s.t).collect::<Vec<_>>(),
            "x": reference.samples.iter().map(|s| [s.x[0], s.x[1]]).collect::<Vec<_>>(),
        });
        Ok((value, points))
    }
}
