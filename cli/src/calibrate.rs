//! `collect` and `identify kinematics`: a measurement set from a simulated rig on a scene's
//! robot, and the calibration of a scene's estimate from a measurement set (the library's
//! `calibrate`). Here: the arguments, the report, the files.

use super::load;
use parallel_npd::calibrate::{Calibration, Index, MeasurementSet};
use parallel_npd::scene::{CollectOptions, Prepared, SceneRobot};
use std::path::{Path, PathBuf};

/// What `collect` is asked for.
#[derive(Debug, clap::Args)]
pub(crate) struct CollectRequest {
    /// How many poses to measure.
    #[arg(long, allow_negative_numbers = true)]
    poses: usize,
    /// Seed of the poses and of the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Half-widths of the region around the scene's X(t0) the poses are drawn from: m, m (and
    /// rad for a platform). Default 0.04,0.04 (and 0.3).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_parser = crate::finite)]
    region: Option<Vec<f64>>,
    /// The camera's noise, m (default: the scene's `[sensing.camera] noise`, else 0); a
    /// platform's orientation noise is it over the robot's characteristic length.
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    camera_noise: Option<f64>,
    /// The encoders' noise, rad (default: the scene's `[sensing.encoders] noise`, else 0).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    encoder_noise: Option<f64>,
    /// The encoders' zero offsets, rad, one per actuated joint (the rig reads
    /// `theta_i - offset_i`); default: the scene's `[robot] encoder_offsets`, else none.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_parser = crate::finite)]
    encoder_offsets: Vec<f64>,
    /// Read the passive (elbow) joints' encoders too: the set gets `phi_1..phi_N` columns.
    #[arg(long)]
    elbows: bool,
    /// The elbows' encoder noise, rad (default: the actuated encoders'); with `--elbows`.
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite, requires = "elbows")]
    elbow_noise: Option<f64>,
    /// The elbows' encoder zero offsets, rad, one per branch (the rig reads `phi_i -
    /// offset_i`); default none; with `--elbows`.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_parser = crate::finite, requires = "elbows")]
    elbow_offsets: Vec<f64>,
    /// Choose the poses among `--candidates` drawn ones by an observability index (o1..o5;
    /// o4 is the noise amplification index) instead of taking the first drawn.
    #[arg(long, value_parser = ["o1", "o2", "o3", "o4", "o5"])]
    select: Option<String>,
    /// Candidates for `--select`.
    #[arg(long, default_value_t = 200, allow_negative_numbers = true)]
    candidates: usize,
    /// Measure on the engine: each pose a set point the scene's law drives the rapier
    /// multibody to from X(t0) in this many seconds, read where it comes to rest (default: the
    /// true robot's exact kinematics at each pose).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    settle: Option<f64>,
    /// Write the measurements here (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Refuses an output `out` (the flag `flag`) that is one of the files the command reads.
pub(crate) fn not_over_inputs(
    flag: &str,
    out: Option<&Path>,
    inputs: &[(&str, &str)],
) -> anyhow::Result<()> {
    use parallel_npd::scene::{Kind, Source, same_file};
    let Some(out) = out else { return Ok(()) };
    for (what, arg) in inputs {
        let path = match Source::resolve(arg, Kind::Scene) {
            Ok(Source::File(p)) => p,
            _ => PathBuf::from(arg),
        };
        if same_file(out, &path) {
            anyhow::bail!(
                "`{flag}`: {} is the {what} this command reads",
                out.display()
            );
        }
    }
    Ok(())
}

/// `collect SCENE`: the scene's true robot measured at seeded poses.
pub(crate) fn collect_command(scene: &str, req: CollectRequest) -> anyhow::Result<i32> {
    not_over_inputs("--out", req.out.as_deref(), &[("scene file", scene)])?;
    let p = load(scene)?;
    parallel_npd::for_any_scene!(&p, p => collect_scene(p, &req))
}

fn collect_scene<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    req: &CollectRequest,
) -> anyhow::Result<i32> {
    let options = CollectOptions {
        poses: req.poses,
        seed: req.seed,
        region: req.region.clone(),
        camera_noise: req.camera_noise,
        encoder_noise: req.encoder_noise,
        encoder_offsets: (!req.encoder_offsets.is_empty()).then(|| req.encoder_offsets.clone()),
        elbows: req.elbows,
        elbow_noise: req.elbow_noise,
        elbow_offsets: (!req.elbow_offsets.is_empty()).then(|| req.elbow_offsets.clone()),
        select: req.select.as_deref().map(|s| (index_of(s), req.candidates)),
        engine_settle: req.settle,
    };
    let (data, selection, skipped) = p.collect(&options)?;
    if let (Some(s), Some(name)) = (&selection, &req.select) {
        let index = index_of(name);
        eprintln!(
            "chose {} of {} candidates by {name}: {name} = {:.4e}",
            s.poses.len(),
            req.candidates.max(req.poses),
            s.observability.get(index)
        );
    }
    write_or_print(req.out.as_deref(), &data.to_csv())?;
    let noise = p.sensor_noise(req.camera_noise, req.encoder_noise, req.elbow_noise);
    let elbows = if req.elbows {
        format!(
            ", elbows {} rad",
            parallel_npd::scene::readable(noise.elbow)
        )
    } else {
        String::new()
    };
    let on = match req.settle {
        Some(s) => format!(
            "on the engine, at rest after {} s under the scene's law ({skipped} drawn poses \
             skipped: it did not come to rest there)",
            parallel_npd::scene::readable(s)
        ),
        None => "at its exact kinematics".into(),
    };
    eprintln!(
        "{} poses of {} measured {on} (ground truth: its [robot]; camera {} m, encoders {} \
         rad{elbows})",
        data.len(),
        p.name(),
        parallel_npd::scene::readable(noise.camera),
        parallel_npd::scene::readable(noise.encoder)
    );
    Ok(crate::exit::OK)
}

fn index_of(name: &str) -> Index {
    match name {
        "o1" => Index::O1,
        "o2" => Index::O2,
        "o3" => Index::O3,
        "o5" => Index::O5,
        _ => Index::O4,
    }
}

/// A measurement file or log: a regular file (not a device or a directory), read whole. A
/// failure is bad input (exit 2), named by the path.
pub(crate) fn read_data(path: &Path) -> anyhow::Result<String> {
    let name = path.display();
    let meta = std::fs::metadata(path).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    if !meta.is_file() {
        anyhow::bail!("{name}: not a regular file");
    }
    std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{name}: {e}"))
}

/// `text` into `path`, or onto standard output.
pub(crate) fn write_or_print(path: Option<&Path>, text: &str) -> anyhow::Result<()> {
    match path {
        Some(p) => std::fs::write(p, text)
            .map_err(|e| anyhow::Error::new(e).context(format!("cannot write {}", p.display()))),
        None => {
            use std::io::Write as _;
            std::io::stdout().lock().write_all(text.as_bytes())?;
            Ok(())
        }
    }
}

/// What `identify kinematics` is asked for.
#[derive(Debug, clap::Args)]
pub(crate) struct IdentifyRequest {
    /// The measurement set (CSV: pose, theta_1..theta_N[, phi_1..phi_N], x, y[, psi]).
    data: PathBuf,
    /// The scene whose robot was measured: its `[estimate]` (or its `[robot]`) is where the
    /// fit starts, and what the calibrated estimate replaces.
    #[arg(long)]
    scene: String,
    /// Hold every K-th pose out of the fit and report the fit's error on them (0: none).
    #[arg(long, default_value_t = 5, allow_negative_numbers = true)]
    hold_out: usize,
    /// The camera's noise the residuals are weighted with, m (default: the scene's sensing).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    camera_noise: Option<f64>,
    /// The encoders' noise, rad (default: the scene's sensing).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    encoder_noise: Option<f64>,
    /// The elbows' encoder noise, rad, where the set reads them (default: the encoders').
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    elbow_noise: Option<f64>,
    /// Write the calibrated `[estimate]` here (for `run --estimate FILE`, or to paste).
    #[arg(long)]
    write: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// `identify kinematics DATA --scene SCENE`.
pub(crate) fn identify_kinematics(req: IdentifyRequest) -> anyhow::Result<i32> {
    let data = req.data.display().to_string();
    let inputs = [
        ("scene file", req.scene.as_str()),
        ("measurement file", data.as_str()),
    ];
    not_over_inputs("--write", req.write.as_deref(), &inputs)?;
    let p = load(&req.scene)?;
    parallel_npd::for_any_scene!(&p, p => identify_scene(p, &req))
}

fn identify_scene<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    req: &IdentifyRequest,
) -> anyhow::Result<i32> {
    let text = read_data(&req.data)?;
    let name = req.data.display().to_string();
    let data = MeasurementSet::<D>::from_csv(&text, p.robot().n())
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    let noise = p.sensor_noise(req.camera_noise, req.encoder_noise, req.elbow_noise);
    let (c, fitted, held) = p.calibrate(&data, &noise, req.hold_out)?;
    if let Some(path) = &req.write {
        let toml = parallel_npd::scene::estimate_toml(&c.geometry);
        write_or_print(Some(path), &toml)?;
    }
    if req.json {
        out!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        print_report(&c, (fitted, held), req.write.as_deref())?;
    }
    Ok(crate::exit::OK)
}

/// The report, for a person.
fn print_report(
    c: &Calibration,
    (fitted, held): (usize, Option<usize>),
    written: Option<&Path>,
) -> anyhow::Result<()> {
    out!(
        "calibrated from {fitted} poses: {} parameters, rank {}, condition {:.3e}; {}",
        c.parameters,
        c.rank,
        c.condition,
        c.minimisation.termination
    );
    out!(
        "{:<26} {:>15} {:>15} {:>13} 95 % interval",
        "parameter",
        "nominal",
        "fitted",
        "std error"
    );
    for e in &c.estimates {
        let (lo, hi) = e.interval_95();
        out!(
            "{:<26} {:>11.6} {:<3} {:>11.6} {:<3} {:>9.2e} {:<3} [{lo:.6}, {hi:.6}]",
            e.name,
            e.nominal,
            e.unit,
            e.value,
            e.unit,
            e.std_error,
            e.unit
        );
    }
    if !c.fixed.is_empty() {
        out!(
            "held at nominal (the poses cannot determine them): {}",
            c.fixed.join(", ")
        );
        for u in &c.undetermined {
            let terms: Vec<String> = u
                .combination
                .iter()
                .map(|(n, w)| format!("{w:+.2} {n}"))
                .collect();
            out!("  undetermined: {}", terms.join(" "));
        }
    }
    let mm = |v: f64| 1e3 * v;
    out!(
        "loop residual RMS: fitted poses {:.4} mm nominal -> {:.4} mm calibrated (weighted scale s = {:.3e}; about 1 when the noise given is right, in m when none is)",
        mm(c.train_rms_m.0),
        mm(c.train_rms_m.1),
        c.residual_scale
    );
    if let (Some((before, after)), Some(n)) = (c.held_out_rms_m, held) {
        out!(
            "                   {n} held-out poses {:.4} mm nominal -> {:.4} mm calibrated",
            mm(before),
            mm(after)
        );
    }
    let o = c.observability;
    out!(
        "observability: O1 {:.3e}  O2 {:.3e}  O3 {:.3e}  O4 {:.3e}  O5 {:.3e}",
        o.o1,
        o.o2,
        o.o3,
        o.o4,
        o.o5
    );
    if let Some(p) = written {
        out!(
            "[estimate] written to {} (run it: parallel-npd run SCENE --estimate {})",
            p.display(),
            p.display()
        );
        if c.estimates.iter().any(|e| e.name.ends_with("elbow_offset")) {
            out!(
                "(the elbows' zero offsets belong to their encoders, which no law reads: \
                 reported, not written)"
            );
        }
    }
    Ok(())
}
