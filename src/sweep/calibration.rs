//! The calibrate-then-control study (features `sweep` and `calibrate`): the question a
//! reviewer of the paper asks first. For each camera noise `sigma`, number of poses `N`, encoder
//! offset size and seed, a robot (the paper's, Table I) is given a drawn estimate (every link
//! within 5 % and every base coordinate within 3 mm of the truth) and drawn encoder offsets
//! (each `+-size`); `N` poses are collected with that camera and calibrated; then computed
//! torque, Slotine-Li and the neural PD run on the uncalibrated and on the calibrated estimate,
//! a set point and a circle each, on the analytic model with the same sensors. One CSV row per
//! sample, law and estimate, appended and flushed as each sample finishes (a killed study
//! loses at most the samples in flight, and running it again finishes it), then a figure.

use super::SweepError;
use crate::calibrate::{Geometry, MeasurementSet};
use crate::runner::ModelKind;
use crate::scene::{self, AnyScene, ChannelSpec, Scene, SensingSpec};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// What the study varies.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyPlan {
    /// Camera noise levels, m (the calibration's camera and the control loop's).
    pub sigmas: Vec<f64>,
    /// Numbers of poses measured.
    pub poses: Vec<usize>,
    /// Encoder offset sizes, rad (each joint's offset `+-size`, the sign drawn).
    pub offsets: Vec<f64>,
    /// Seeds per combination (each draws the estimate, the offsets' signs, the poses, the
    /// noise).
    pub seeds: u64,
    /// Encoder noise, rad.
    pub encoder_noise: f64,
}

impl Default for StudyPlan {
    fn default() -> Self {
        Self {
            sigmas: vec![1e-5, 1e-4, 1e-3],
            poses: vec![8, 15, 30, 60],
            offsets: vec![0.0, 0.02],
            seeds: 8,
            encoder_noise: 2e-4,
        }
    }
}

/// One combination of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    sigma: f64,
    poses: usize,
    offset: f64,
    seed: u64,
}

impl Sample {
    fn key(&self) -> String {
        format!(
            "{},{},{},{}",
            self.sigma, self.poses, self.offset, self.seed
        )
    }
}

impl StudyPlan {
    /// Checks the plan: noise levels and offsets finite and `>= 0`, at least 8 poses (the
    /// 15 parameters and a held-out part), at least one seed.
    pub fn checked(self) -> Result<Self, SweepError> {
        let bad = |path: &str, reason: String| Err(SweepError::field(path, reason));
        if let Some(s) = self.sigmas.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
            return bad(
                "sigmas",
                format!("camera noise must be finite and >= 0 m, got {s}"),
            );
        }
        if let Some(o) = self
            .offsets
            .iter()
            .find(|o| !(o.is_finite() && **o >= 0.0 && **o < 1.0))
        {
            return bad(
                "offsets",
                format!("offset sizes must be in [0, 1) rad, got {o}"),
            );
        }
        if let Some(n) = self.poses.iter().find(|n| **n < 8) {
            return bad(
                "poses",
                format!("at least 8 poses (15 parameters, a fifth held out), got {n}"),
            );
        }
        if self.seeds == 0
            || self.sigmas.is_empty()
            || self.poses.is_empty()
            || self.offsets.is_empty()
        {
            return bad(
                "seeds",
                "every list needs a value and there must be a seed".into(),
            );
        }
        if !(self.encoder_noise.is_finite() && self.encoder_noise >= 0.0) {
            return bad(
                "encoder_noise",
                format!("must be finite and >= 0 rad, got {}", self.encoder_noise),
            );
        }
        Ok(self)
    }

    fn samples(&self) -> Vec<Sample> {
        let mut out = Vec::new();
        for &sigma in &self.sigmas {
            for &poses in &self.poses {
                for &offset in &self.offsets {
                    for seed in 0..self.seeds {
                        out.push(Sample {
                            sigma,
                            poses,
                            offset,
                            seed,
                        });
                    }
                }
            }
        }
        out
    }
}

/// The CSV's header.
pub const STUDY_COLUMNS: &str = "sigma_m,poses,offset_rad,seed,law,estimate,kinematic_error_m,\
offset_error_rad,held_out_rms_m,settle_s,final_error_m,circle_rms_m,stop";

/// One row of a study's `rows.csv` as its readers take it (the figure, a table).
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// Camera noise, m.
    pub sigma: f64,
    /// Poses measured.
    pub poses: f64,
    /// Encoder offsets' size, rad.
    pub offset: f64,
    /// The law.
    pub law: String,
    /// `calibrated` or `uncalibrated`.
    pub estimate: String,
    /// The estimate's kinematic error, m.
    pub kinematic_error: f64,
    /// Final set-point error, m.
    pub final_error: f64,
    /// Circle tracking RMS, m.
    pub circle_rms: f64,
}

/// The rows of a study's `rows.csv` text (whole rows of [`STUDY_COLUMNS`] only; a cell that is
/// not a number reads as NaN).
pub fn read_study_rows(text: &str) -> Vec<StudyRow> {
    let columns = STUDY_COLUMNS.split(',').count();
    let num = |c: &str| c.parse::<f64>().unwrap_or(f64::NAN);
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c.len() == columns).then(|| StudyRow {
                sigma: num(c[0]),
                poses: num(c[1]),
                offset: num(c[2]),
                law: c[4].to_string(),
                estimate: c[5].to_string(),
                kinematic_error: num(c[6]),
                final_error: num(c[10]),
                circle_rms: num(c[11]),
            })
        })
        .collect()
}

/// Runs the study into `out` (`rows.csv`, `calibration_study.png`) on `threads` threads,
/// skipping the samples `rows.csv` already holds; `stop` is polled between samples.
pub fn run_study(
    plan: &StudyPlan,
    out: &Path,
    threads: usize,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<PathBuf, SweepError> {
    use rayon::prelude::*;
    let io = |e: std::io::Error| SweepError::field("out", format!("{}: {e}", out.display()));
    std::fs::create_dir_all(out).map_err(io)?;
    let rows_path = out.join("rows.csv");
    let done = finished(&rows_path).map_err(io)?;
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&rows_path)
        .map_err(io)?;
    if done.is_empty() {
        writeln!(file, "{STUDY_COLUMNS}").map_err(io)?;
    }
    let file = std::sync::Mutex::new(file);
    let todo: Vec<Sample> = plan
        .samples()
        .into_iter()
        .filter(|s| !done.contains(&s.key()))
        .collect();
    let base = Bases::new()?;
    let pool = super::thread_pool(threads)?;
    pool.install(|| {
        todo.par_iter().try_for_each(|s| -> Result<(), SweepError> {
            if stop() {
                return Ok(());
            }
            let lines = base.sample(s, plan.encoder_noise)?;
            let mut f = file
                .lock()
                .map_err(|_| SweepError::field("out", "a writer panicked"))?;
            f.write_all(lines.as_bytes())
                .and_then(|()| f.flush())
                .map_err(io)
        })
    })?;
    if !stop() {
        super::plots::calibration_figure(&rows_path, &out.join("calibration_study.png"))?;
    }
    Ok(rows_path)
}

/// The samples a `rows.csv` already holds (whole lines only).
fn finished(path: &Path) -> std::io::Result<std::collections::HashSet<String>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Default::default()),
        Err(e) => return Err(e),
    };
    Ok(text
        .split_inclusive('\n')
        .skip(1)
        .filter(|l| l.ends_with('\n'))
        .map(|l| l.split(',').take(4).collect::<Vec<_>>().join(","))
        .collect())
}

/// The scenes every sample starts from: the uncalibrated robot's, the laws' controllers and
/// the circle's target.
struct Bases {
    scene: Scene,
    laws: Vec<(&'static str, scene::ControllerSpec)>,
    circle: (scene::InitialSpec, scene::TargetSpec),
}

fn shipped(name: &str) -> Result<Scene, SweepError> {
    let source = scene::Source::resolve(name, scene::Kind::Scene)?;
    Ok(scene::open(&source)?.scene().clone())
}

impl Bases {
    fn new() -> Result<Self, SweepError> {
        let circle = shipped("circle")?;
        Ok(Self {
            scene: shipped("uncalibrated")?,
            laws: vec![
                (
                    "computed_torque",
                    shipped("baseline_computed_torque")?.controller,
                ),
                ("slotine_li", shipped("baseline_slotine_li")?.controller),
                ("neural_pd", shipped("tuned")?.controller),
            ],
            circle: (circle.initial, circle.target),
        })
    }

    /// The true scene of a sample: the base robot with the drawn encoder offsets, the
    /// sample's camera and encoders, no estimate; and the offsets.
    fn truth(&self, s: &Sample, encoder_noise: f64, rng: &mut ChaCha8Rng) -> (Scene, Vec<f64>) {
        let offsets: Vec<f64> = (0..3)
            .map(|_| {
                if rng.random::<bool>() {
                    s.offset
                } else {
                    -s.offset
                }
            })
            .collect();
        let channel = |noise| {
            Some(ChannelSpec {
                noise,
                ..ChannelSpec::default()
            })
        };
        let mut truth = self.scene.clone();
        truth.robot.encoder_offsets = Some(offsets.clone());
        truth.sensing = Some(SensingSpec {
            seed: s.seed,
            camera: channel(s.sigma),
            encoders: channel(encoder_noise),
        });
        truth.estimate = None;
        (truth, offsets)
    }

    /// One sample's rows.
    fn sample(&self, s: &Sample, encoder_noise: f64) -> Result<String, SweepError> {
        // The estimate and the offsets' signs come from the seed alone: every noise level and
        // pose count of a seed calibrates the same robot, so that their rows compare in pairs.
        let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
        let (truth_scene, offsets) = self.truth(s, encoder_noise, &mut rng);
        let point = |scene: &Scene| match AnyScene::new(scene.clone())? {
            AnyScene::Point(p) => Ok(p),
            _ => Err(SweepError::field(
                "scene",
                "the study's robot is a point robot",
            )),
        };
        let true_geometry = Geometry {
            offsets,
            ..Geometry::of(point(&truth_scene)?.robot())
        };
        let uncal_geometry = Geometry {
            offsets: vec![0.0; 3],
            ..drawn_estimate(&true_geometry, &mut rng)
        };
        let mut uncal = truth_scene.clone();
        uncal.estimate = Some(scene::estimate_of(&uncal_geometry));
        let p = point(&uncal)?;
        let options = scene::CollectOptions {
            poses: s.poses,
            seed: (s.seed.wrapping_mul(7919)).wrapping_add(s.poses as u64 + (s.sigma * 1e9) as u64),
            ..Default::default()
        };
        let (data, _, _): (MeasurementSet<2>, _, _) = p.collect(&options)?;
        let (c, _, _) = p.calibrate(&data, &p.sensor_noise(None, None, None), 5)?;
        let mut cal = truth_scene;
        cal.estimate = Some(scene::estimate_of(&c.geometry));
        let held = c.held_out_rms_m.map_or(f64::NAN, |h| h.1);
        let mut lines = String::new();
        for (name, estimate, g, held) in [
            ("uncalibrated", &uncal, &uncal_geometry, f64::NAN),
            ("calibrated", &cal, &c.geometry, held),
        ] {
            let errors = errors(g, &true_geometry);
            for (law, controller) in &self.laws {
                let c = self.control(estimate, controller)?;
                lines.push_str(&row(s, (law, name), errors, held, &c));
            }
        }
        Ok(lines)
    }

    /// A law on `scene`: the set point's settle time and final error, the circle's RMS error,
    /// and how the runs ended (`finished`, a fault's kind, or `estimate_refused` when the
    /// estimate cannot be used: a poor calibration that leaves a target out of its reach).
    fn control(
        &self,
        base: &Scene,
        controller: &scene::ControllerSpec,
    ) -> Result<Control, SweepError> {
        let mut set_point = base.clone();
        set_point.controller = controller.clone();
        let mut circle = set_point.clone();
        circle.initial = self.circle.0.clone();
        circle.target = self.circle.1.clone();
        let run =
            |s: Scene,
             duration: f64|
             -> Result<Option<(crate::runner::RunSummary, &'static str)>, SweepError> {
                let Ok(any) = AnyScene::new(s) else {
                    return Ok(None);
                };
                crate::for_any_scene!(&any, p => {
                    let outcome = p.run(ModelKind::Analytic, duration)?;
                    let stop = match &outcome.stop {
                        crate::runner::Stop::Fault(f) => f.kind(),
                        _ => "finished",
                    };
                    Ok(Some((outcome.summary(), stop)))
                })
            };
        let (Some((a, stop_a)), Some((b, stop_b))) = (run(set_point, 5.0)?, run(circle, 8.0)?)
        else {
            return Ok(Control {
                settle: None,
                final_error: f64::NAN,
                rms: f64::NAN,
                stop: "estimate_refused",
            });
        };
        Ok(Control {
            settle: a.settle_time_1mm_s,
            final_error: a.final_error_m,
            rms: b.rms_error_m.unwrap_or(f64::NAN),
            stop: if stop_a == "finished" { stop_b } else { stop_a },
        })
    }
}

/// What one law did on one estimate.
struct Control {
    settle: Option<f64>,
    final_error: f64,
    rms: f64,
    stop: &'static str,
}

/// One CSV row (a non-finite number an empty cell).
fn row(
    s: &Sample,
    (law, estimate): (&str, &str),
    (kin, off): (f64, f64),
    held: f64,
    c: &Control,
) -> String {
    let cell = |v: f64| {
        if v.is_finite() {
            v.to_string()
        } else {
            String::new()
        }
    };
    format!(
        "{},{law},{estimate},{kin},{off},{},{},{},{},{}\n",
        s.key(),
        cell(held),
        c.settle.map_or(String::new(), |t| t.to_string()),
        cell(c.final_error),
        cell(c.rms),
        c.stop,
    )
}

/// An estimate drawn around the truth: every link within 5 % and every base coordinate within
/// 3 mm.
fn drawn_estimate(truth: &Geometry, rng: &mut ChaCha8Rng) -> Geometry {
    let mut g = truth.clone();
    for l in g.lengths.iter_mut().flatten() {
        *l *= 1.0 + 0.05 * (2.0 * rng.random::<f64>() - 1.0);
    }
    for b in g.bases.iter_mut().flatten() {
        *b += 0.003 * (2.0 * rng.random::<f64>() - 1.0);
    }
    g
}

/// RMS of the length and base-point errors (m) and of the offset errors (rad).
fn errors(g: &Geometry, truth: &Geometry) -> (f64, f64) {
    let flat = |g: &Geometry| -> Vec<f64> {
        g.lengths
            .iter()
            .flatten()
            .chain(g.bases.iter().flatten())
            .copied()
            .collect()
    };
    let rms = |a: &[f64], b: &[f64]| {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    };
    (rms(&flat(g), &flat(truth)), rms(&g.offsets, &truth.offsets))
}
