//! `excite SCENE`: the Fourier-series excitation trajectory of the scene's robot, written as a
//! scene that follows it (the library's `calibrate::design_excitation`). Here: the arguments,
//! the report, the file.

use super::load;
use parallel_npd::calibrate::{ExcitationDesign, excitation_condition};
use parallel_npd::scene::{ExciteOptions, Prepared, SceneRobot};
use std::path::PathBuf;

/// What `excite` is asked for.
#[derive(Debug, clap::Args)]
pub(crate) struct ExciteRequest {
    /// Harmonics of the series (1 to 8).
    #[arg(long, default_value_t = 5, allow_negative_numbers = true)]
    harmonics: usize,
    /// Its period, s.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true, value_parser = crate::finite)]
    period: f64,
    /// What the search minimises: `condition` (of the column-normalised base regressor) or
    /// `d-optimal` (the volume of the parameters' confidence ellipsoid).
    #[arg(long, value_parser = ["condition", "d-optimal"], default_value = "condition")]
    criterion: String,
    /// Half-widths of the region around X(t0) the trajectory stays in: m, m (and rad for a
    /// platform). Default 0.03,0.03 (and 0.3).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_parser = crate::finite)]
    region: Option<Vec<f64>>,
    /// Least distance from a singularity, in [0, 1).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = crate::finite)]
    margin: f64,
    /// Peak actuator torque on the scene's estimate, N m (default: the scene's smallest
    /// `[controller] torque_limit`, else none).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    torque_limit: Option<f64>,
    /// Samples per period the criterion and the limits are evaluated at.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true)]
    samples: usize,
    /// Seeded random starts of the search.
    #[arg(long, default_value_t = 4, allow_negative_numbers = true)]
    starts: usize,
    /// Simplex iterations per start.
    #[arg(long, default_value_t = 3000, allow_negative_numbers = true)]
    iterations: u64,
    /// Seed of the starts.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// How long the written scene runs, s (default: the base scene's duration).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    duration: Option<f64>,
    /// Write the scene here (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `excite SCENE`.
pub(crate) fn excite(
    scene: &str,
    req: ExciteRequest,
    stop: &crate::signals::Interrupts,
) -> anyhow::Result<i32> {
    crate::calibrate::not_over_inputs("--out", req.out.as_deref(), &[("scene file", scene)])?;
    let p = load(scene)?;
    parallel_npd::for_any_scene!(&p, p => excite_scene(p, &req, stop))
}

fn excite_scene<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    req: &ExciteRequest,
    stop: &crate::signals::Interrupts,
) -> anyhow::Result<i32> {
    if let Some(d) = req.duration.filter(|d| !(*d > 0.0 && *d <= 3600.0)) {
        anyhow::bail!("--duration: a time in (0, 3600] s, got {d}");
    }
    let options = ExciteOptions {
        design: ExcitationDesign {
            criterion: req.criterion.parse().map_err(anyhow::Error::msg)?,
            harmonics: req.harmonics,
            period: req.period,
            samples: req.samples,
            starts: req.starts,
            iterations: req.iterations,
            seed: req.seed,
        },
        region: req.region.clone(),
        margin: Some(req.margin),
        torque_limit: req.torque_limit,
        duration: req.duration,
    };
    let (e, scene) = match p.excite(&options, &|| stop.requested()) {
        Ok(v) => v,
        Err(_) if stop.requested() => return Ok(stop.exit_code()),
        Err(e) => return Err(e.into()),
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let text = format!(
        "# Made by `parallel-npd {}`: rerun it to remake this scene.\n{}",
        args.join(" "),
        toml::to_string(&scene)?
    );
    crate::calibrate::write_or_print(req.out.as_deref(), &text)?;
    if let Some(path) = p.target().as_path() {
        let before = excitation_condition(p.estimated(), path, req.samples)?;
        eprintln!("the scene's own path: condition {before:.1}");
    }
    eprintln!(
        "excitation of {}: {} harmonics, period {} s, condition {:.1} (best random start {:.1}), \
         information {:.4e}, peak torque {:.3} N m, least singularity distance {:.3}, {} \
         evaluations",
        p.name(),
        e.sine.len(),
        e.period,
        e.condition,
        e.start_condition,
        e.information,
        e.peak_torque,
        e.least_distance,
        e.evaluations
    );
    use parallel_npd::scene::Law;
    let law = &p.scene().controller.law;
    if !matches!(law, Law::ComputedTorque | Law::AugmentedPd | Law::SlotineLi) {
        let name = serde_json::to_value(law)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_else(|| "a registered law".into());
        eprintln!(
            "note: the scene follows the trajectory with its own law ({name}); a law that \
             tracks it closely (computed_torque) gives the identification a motion its \
             derivative window can follow (docs/calibration.md)"
        );
    }
    if let Some(out) = &req.out {
        eprintln!(
            "scene written to {} (log it: parallel-npd run {} --model engine --csv log.csv; \
             then parallel-npd identify dynamics log.csv --scene {})",
            out.display(),
            out.display(),
            out.display()
        );
    }
    Ok(crate::exit::OK)
}
