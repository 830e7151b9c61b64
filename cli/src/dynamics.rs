//! `identify dynamics LOG --scene SCENE`: the base parameters of eq. (8) from a run's log, and
//! with `--consistent` or `--write` the physical parameters behind them, consistent by
//! construction, as an `[estimate]` (the library's `calibrate::identify_dynamics` and
//! `identify_consistent`). Here: the arguments, the report, the file.

use super::load;
use crate::calibrate::{not_over_inputs, read_data, write_or_print};
use parallel_npd::calibrate::{ConsistentDynamics, DynamicIdentification};
use parallel_npd::scene::{Prepared, SceneRobot};
use std::path::PathBuf;

/// What `identify dynamics` is asked for.
#[derive(Debug, clap::Args)]
pub(crate) struct DynamicsRequest {
    /// The log: a `run --csv` file (its engine rows) or a robot's log with the columns `t`,
    /// `x`, `y`[, `psi`], `tau_1..tau_N`, evenly sampled.
    log: PathBuf,
    /// The scene whose robot made the log: its kinematics are taken as known (its
    /// `[estimate]`, or its `[robot]`), its dynamics are the nominal values reported beside.
    #[arg(long)]
    scene: String,
    /// Half-width of the zero-phase derivative window, samples (a window of 2K + 1).
    #[arg(long, default_value_t = 10, allow_negative_numbers = true)]
    window: usize,
    /// The last fraction of the log held out of the fit and predicted.
    #[arg(long, default_value_t = 0.25, allow_negative_numbers = true, value_parser = crate::finite)]
    hold_out: f64,
    /// What the log's torques are: `held` (a command held over the step that ends at its
    /// row, as `run --csv` writes it), `held-from` (held from its row to the next, logged when
    /// sent) or `sampled` (measured at the instant, a torque sensor).
    #[arg(long, value_parser = ["held", "held-from", "sampled"], default_value = "held")]
    torque: String,
    /// Also fit the physical parameters behind the base ones, consistent by construction
    /// (non-negative masses, inertias and damping).
    #[arg(long)]
    consistent: bool,
    /// Write the consistent fit's `[estimate]` here (the scene's kinematics with the fitted
    /// dynamics; for `run --estimate FILE`, or to paste); implies `--consistent`.
    #[arg(long)]
    write: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// `identify dynamics LOG --scene SCENE`.
pub(crate) fn identify_dynamics(req: DynamicsRequest) -> anyhow::Result<i32> {
    let log = req.log.display().to_string();
    let inputs = [("log", log.as_str()), ("scene file", req.scene.as_str())];
    not_over_inputs("--write", req.write.as_deref(), &inputs)?;
    let p = load(&req.scene)?;
    parallel_npd::for_any_scene!(&p, p => dynamics_scene(p, &req))
}

fn dynamics_scene<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    req: &DynamicsRequest,
) -> anyhow::Result<i32> {
    if !(0.0..0.9).contains(&req.hold_out) {
        anyhow::bail!("--hold-out: a fraction in [0, 0.9), got {}", req.hold_out);
    }
    let inputs = [
        ("log", req.log.to_str().unwrap_or("")),
        ("scene file", &req.scene),
    ];
    not_over_inputs("--write", req.write.as_deref(), &inputs)?;
    let text = read_data(&req.log)?;
    let name = req.log.display().to_string();
    let log = parallel_npd::calibrate::Log::<D>::from_csv(&text, p.robot().n())
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    let samples = log
        .samples(req.window, req.torque.parse().map_err(anyhow::Error::msg)?)
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    let split = ((1.0 - req.hold_out) * samples.len() as f64) as usize;
    let (train, test) = samples.split_at(split);
    let test = (!test.is_empty()).then_some(test);
    let id = parallel_npd::calibrate::identify_dynamics(p.estimated(), train, test)?;
    let consistent = match req.consistent || req.write.is_some() {
        true => Some(parallel_npd::calibrate::identify_consistent(
            p.estimated(),
            train,
            test,
        )?),
        false => None,
    };
    if let (Some(path), Some(c)) = (&req.write, &consistent) {
        let offsets = p
            .scene()
            .estimate
            .as_ref()
            .and_then(|e| e.encoder_offsets.clone());
        let estimate = parallel_npd::scene::dynamics_estimate(p.estimated(), c, offsets);
        let text = parallel_npd::scene::estimate_spec_toml(&estimate)?;
        write_or_print(Some(path), &text)?;
    }
    if req.json {
        let mut v = serde_json::to_value(&id)?;
        if let (Some(c), Some(map)) = (&consistent, v.as_object_mut()) {
            map.insert("consistent".into(), serde_json::to_value(c)?);
        }
        out!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(crate::exit::OK);
    }
    print_base(&id, train.len(), test.map(<[_]>::len))?;
    if let Some(c) = &consistent {
        print_consistent(c, id.train_rms)?;
    }
    if let Some(path) = &req.write {
        out!(
            "[estimate] written to {} (run it: parallel-npd run {} --estimate {})",
            path.display(),
            req.scene,
            path.display()
        );
    }
    Ok(crate::exit::OK)
}

/// The base parameters' table and residuals.
fn print_base(
    id: &DynamicIdentification,
    train: usize,
    test: Option<usize>,
) -> std::io::Result<()> {
    out!(
        "identified from {train} samples: {} parameters, {} base (rank), condition {:.3e}",
        id.parameters,
        id.rank,
        id.condition
    );
    out!(
        "{:<28} {:>12} {:>12} {:>10}   absorbs",
        "base parameter",
        "nominal",
        "fitted",
        "std error"
    );
    for b in &id.base {
        let absorbs: Vec<String> = b
            .absorbs
            .iter()
            .skip(1)
            .map(|(n, w)| format!("{w:+.3} {n}"))
            .collect();
        out!(
            "{:<28} {:>12.5e} {:>12.5e} {:>10.2e}   {}",
            b.name,
            b.nominal,
            b.value,
            b.std_error,
            absorbs.join(" ")
        );
    }
    out!(
        "enter only through the base parameters: {}",
        id.dependent.join(", ")
    );
    out!("residual of S^T tau RMS: fitted {:.4e}", id.train_rms);
    if let (Some(h), Some(t)) = (id.held_out_rms, test) {
        out!("                         {t} held-out samples {h:.4e}");
    }
    if id.inconsistent.is_empty() {
        out!(
            "physically consistent: no negative mass, inertia or damping among the base parameters"
        );
    } else {
        out!("NOT physically consistent: {}", id.inconsistent.join("; "));
    }
    Ok(())
}

/// The consistent fit's physical parameters and what consistency costs in residual.
fn print_consistent(c: &ConsistentDynamics, unconstrained: f64) -> std::io::Result<()> {
    out!("");
    out!(
        "consistent fit (masses, inertias, damping >= 0; what the log cannot separate held \
         near nominal){}",
        match c.minimisation.converged {
            true => String::new(),
            false => format!(" -- NOT converged: {}", c.minimisation.termination),
        }
    );
    out!(
        "{:<28} {:>12} {:>12}",
        "physical parameter",
        "nominal",
        "fitted"
    );
    for e in &c.physical {
        out!("{:<28} {:>12.5e} {:>12.5e}", e.name, e.nominal, e.value);
    }
    out!(
        "residual of S^T tau RMS: fitted {:.4e} ({:+.2} % against the unconstrained fit)",
        c.train_rms,
        100.0 * (c.train_rms / unconstrained - 1.0)
    );
    if let Some(h) = c.held_out_rms {
        out!("                         held-out {h:.4e}");
    }
    Ok(())
}
