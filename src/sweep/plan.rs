//! A parsed sweep: the base scene, the laws, the swept parameters and the sample count.

use super::SweepError;
use super::params::{Dist, Param, Vary};
use super::spec::SweepFile;
use crate::runner::ModelKind;
use crate::scene::{self, AnyScene, ControllerSpec, SceneError, Source};
use std::path::Path;

/// The largest sweep, in samples.
pub const MAX_SAMPLES: u64 = 10_000_000;

/// A sweep ready to draw and run. Immutable: every sample is a function of the plan and its id.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The sweep file's name (without directory and extension).
    pub name: String,
    /// Where it was read from, as [`Source::key`] gives it (a file's absolute path, or
    /// `shipped:sweeps/NAME.toml`): `merge` reads it again from there.
    pub path: String,
    /// The file as parsed.
    pub file: SweepFile,
    /// The base scene (its kind is every sample's).
    pub base: AnyScene,
    /// The laws: output name and controller.
    pub laws: Vec<(String, ControllerSpec)>,
    /// The swept parameters, in file order (the CSV's parameter columns).
    pub vary: Vec<Vary>,
    /// Random draws per grid cell.
    pub per_cell: u64,
    /// The seed.
    pub seed: u64,
    /// Which model runs.
    pub model: ModelKind,
    /// Run length, s.
    pub duration: f64,
    /// Settling distance, m.
    pub tolerance: f64,
    /// A platform's settling angle, rad.
    pub angle_tolerance: f64,
    /// A hash of the sweep file and every scene it reads (resume and merge check it).
    pub fingerprint: u64,
    /// The directories besides the sweep file's own that its scenes may come from (the roots
    /// it was opened with and the working directory then).
    pub roots: scene::Roots,
    /// The file whose `[estimate]` replaced the base scene's ([`SweepPlan::with_estimate`]),
    /// as a source key.
    pub estimate: Option<String>,
    /// Runs the analytic model's samples four to a core, in SIMD lanes, where they can share
    /// them (the default; the rows are the same bit for bit either way, only faster).
    pub lanes: bool,
}

/// FNV-1a: a hash that stays the same across Rust versions and machines.
fn fnv1a(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

impl SweepPlan {
    /// Reads a sweep file and the scenes it names (relative to the file).
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        Self::open(&Source::File(path.to_path_buf()))
    }

    /// Reads a sweep from a file, a shipped sweep or text, and the scenes it names (beside a
    /// file, among the shipped files for a shipped sweep).
    pub fn open(source: &Source) -> Result<Self, SweepError> {
        Self::open_in(source, &scene::Roots::none())
    }

    /// As [`SweepPlan::open`], also reading scenes from under `roots` (by default a sweep's
    /// scenes must lie under its own directory).
    pub fn open_in(source: &Source, roots: &scene::Roots) -> Result<Self, SweepError> {
        let text = source.read()?;
        let sweep: SweepFile = scene::parse_toml(&text, &source.display_name())?;
        let mut fingerprint = fnv1a(FNV_OFFSET, text.as_bytes());
        let base_source = source.beside_in(&sweep.scene, roots)?;
        let base_text = base_source.read()?;
        fingerprint = fnv1a(fingerprint, base_text.as_bytes());
        let base = scene::parse(&base_text, &base_source.display_name())?;
        let mut laws = Vec::new();
        for (i, law) in sweep.laws.iter().enumerate() {
            let controller = match (&law.scene, &law.controller) {
                (Some(p), None) => {
                    let law_source = source.beside_in(p, roots)?;
                    let t = law_source.read()?;
                    fingerprint = fnv1a(fingerprint, t.as_bytes());
                    scene::parse(&t, &law_source.display_name())?
                        .scene()
                        .controller
                        .clone()
                }
                (None, Some(c)) => c.clone(),
                (None, None) => base.scene().controller.clone(),
                (Some(_), Some(_)) => {
                    return Err(SweepError::field(
                        format!("laws[{i}]"),
                        "give either `scene` or `controller`, not both",
                    ));
                }
            };
            if laws.iter().any(|(n, _)| n == &law.name) {
                return Err(SweepError::field(
                    format!("laws[{i}].name"),
                    format!("`{}` is used twice", law.name),
                ));
            }
            laws.push((law.name.clone(), controller));
        }
        if laws.is_empty() {
            laws.push((base.law_name().to_string(), base.scene().controller.clone()));
        }
        let vary = sweep
            .vary
            .iter()
            .enumerate()
            .map(|(i, v)| Vary::parse(v, i))
            .collect::<Result<Vec<_>, _>>()?;
        check_vary(&vary, &base)?;
        check_gains(&vary, &laws)?;
        let mut plan = Self::assemble(sweep, &source.stem(), base, laws, vary, fingerprint)?;
        plan.path = source.key();
        plan.roots = roots.with_working_dir();
        Ok(plan)
    }

    fn assemble(
        sweep: SweepFile,
        name: &str,
        base: AnyScene,
        laws: Vec<(String, ControllerSpec)>,
        vary: Vec<Vary>,
        fingerprint: u64,
    ) -> Result<Self, SweepError> {
        let model = match sweep.model.as_deref() {
            None | Some("analytic") => ModelKind::Analytic,
            Some("engine") => ModelKind::Engine,
            Some(m) => {
                return Err(SweepError::field(
                    "model",
                    format!("`{m}`: expected `analytic` or `engine`"),
                ));
            }
        };
        let any_random = vary.iter().any(|v| !matches!(v.dist, Dist::Grid(_)));
        let per_cell = match sweep.samples {
            Some(n) => n,
            None if !any_random => 1,
            None => {
                return Err(SweepError::field(
                    "samples",
                    "missing: the sweep draws at random",
                ));
            }
        };
        let plan = Self {
            name: name.to_string(),
            path: String::new(),
            roots: scene::Roots::none(),
            estimate: None,
            lanes: true,
            seed: sweep.seed,
            model,
            duration: sweep.duration.unwrap_or(base.scene().simulation.duration),
            tolerance: sweep.tolerance.unwrap_or(1e-3),
            angle_tolerance: sweep.angle_tolerance.unwrap_or(1e-3),
            file: sweep,
            base,
            laws,
            vary,
            per_cell,
            fingerprint,
        };
        let duration = plan.duration;
        plan.with_samples(per_cell, "samples")?
            .with_duration(duration, "duration")?
            .checked_tolerance()
    }

    fn checked_tolerance(self) -> Result<Self, SweepError> {
        for (field, v, unit) in [
            ("tolerance", self.tolerance, "m"),
            ("angle_tolerance", self.angle_tolerance, "rad"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SweepError::field(
                    field,
                    format!("must be finite and > 0 {unit}, got {v}"),
                ));
            }
        }
        if self.file.angle_tolerance.is_some() && self.base.kind() == crate::robot::RobotKind::Point
        {
            return Err(SweepError::field(
                "angle_tolerance",
                "a point robot has no orientation: the sweep's base scene is a point robot's",
            ));
        }
        Ok(self)
    }

    /// Grid cells (1 without grids).
    pub fn cells(&self) -> u64 {
        self.vary
            .iter()
            .map(|v| match &v.dist {
                Dist::Grid(values) => values.len() as u64,
                _ => 1,
            })
            .fold(1u64, |a, b| a.saturating_mul(b))
    }

    /// Samples in the whole sweep.
    pub fn total(&self) -> u64 {
        self.cells().saturating_mul(self.per_cell)
    }

    /// Bytes the sweep's files take on disk at most for `shard`'s samples: a row per sample and
    /// law of about 10 bytes per column (8 measured on the shipped sweeps), held twice while the
    /// final `samples.csv` replaces the partial one, and a megabyte for the summary and figures.
    pub fn estimated_output_bytes(&self, shard: super::Shard) -> f64 {
        let [_, parts] = shard.pair();
        let samples = (self.total() as f64 / parts as f64).ceil();
        let row = 10.0 * super::columns(self).len() as f64;
        2.0 * samples * self.laws.len() as f64 * row + 1e6
    }

    /// The grid values of sample `id` (None for the random parameters).
    pub fn grid_values(&self, id: u64) -> Vec<Option<f64>> {
        let mut cell = id / self.per_cell.max(1);
        self.vary
            .iter()
            .map(|v| match &v.dist {
                Dist::Grid(values) => {
                    let n = values.len() as u64;
                    let k = (cell % n) as usize;
                    cell /= n;
                    Some(values[k])
                }
                _ => None,
            })
            .collect()
    }

    /// With `n` draws per grid cell (`--samples`); `field` names the setting in errors.
    pub fn with_samples(mut self, n: u64, field: &str) -> Result<Self, SweepError> {
        self.per_cell = n;
        let total = self.total();
        if n == 0 || total > MAX_SAMPLES {
            return Err(SweepError::field(
                field,
                format!(
                    "{n} draws x {} grid cells = {total} samples; must be 1..={MAX_SAMPLES}",
                    self.cells()
                ),
            ));
        }
        Ok(self)
    }

    /// With another seed (`--seed`).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// With another model (`--model`).
    pub fn with_model(mut self, model: ModelKind) -> Self {
        self.model = model;
        self
    }

    /// With the base scene's `[estimate]` replaced by the one in `estimate` (a calibration's:
    /// `run --estimate` for a sweep); the file enters the fingerprint, so a resume or merge must
    /// name the same one.
    pub fn with_estimate(mut self, estimate: &Source) -> Result<Self, SweepError> {
        let (spec, text) = scene::read_estimate(estimate)?;
        let mut base = self.base.scene().clone();
        base.estimate = Some(spec);
        self.base = AnyScene::new(base)?;
        self.fingerprint = fnv1a(self.fingerprint, text.as_bytes());
        self.estimate = Some(estimate.key());
        Ok(self)
    }

    /// With the engine's accuracy preset `a` in place of the base scene's solver iterations and
    /// joints (`--accuracy`); it enters the fingerprint, so a resume or merge must name the
    /// same one.
    pub fn with_accuracy(mut self, a: crate::runner::Accuracy) -> Self {
        self.base = self.base.with_accuracy(a);
        let setting = format!("simulation.accuracy = {}", a.as_str());
        self.fingerprint = fnv1a(self.fingerprint, setting.as_bytes());
        self
    }

    /// With the analytic model's samples in SIMD lanes (`true`, the default) or one at a time
    /// (`false`: the scalar baseline; `sweep --no-lanes`). Not in the fingerprint: the rows
    /// are the same.
    pub fn with_lanes(mut self, lanes: bool) -> Self {
        self.lanes = lanes;
        self
    }

    /// With another run length (`--duration`); `field` names the setting in errors.
    pub fn with_duration(mut self, duration: f64, field: &str) -> Result<Self, SweepError> {
        self.base.check_duration(duration).map_err(|e| match e {
            SceneError::Field { reason, .. } => SweepError::field(field, reason),
            e => SweepError::Scene(e),
        })?;
        self.duration = duration;
        Ok(self)
    }
}

/// A swept gain must be one that some law of the sweep sets: sweeping a gain no law uses would
/// vary nothing and report every sample alike.
fn check_gains(vary: &[Vary], laws: &[(String, ControllerSpec)]) -> Result<(), SweepError> {
    for (i, v) in vary.iter().enumerate() {
        let Param::Gain(g) = v.param else { continue };
        if !laws.iter().any(|(_, c)| super::draw::sets_gain(c, g)) {
            let names: Vec<String> = laws.iter().map(|(_, c)| c.law.name().to_string()).collect();
            return Err(SweepError::field(
                format!("vary[{i}].param"),
                format!(
                    "`{}`: no law of this sweep sets it (the laws: {})",
                    v.name,
                    names.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// Each parameter at most once, for the base scene's kind, and the points it can take.
fn check_vary(vary: &[Vary], base: &AnyScene) -> Result<(), SweepError> {
    for (i, v) in vary.iter().enumerate() {
        if vary[..i].iter().any(|w| w.param == v.param) {
            return Err(SweepError::field(
                format!("vary[{i}].param"),
                format!("`{}` is swept twice", v.name),
            ));
        }
        if v.param.platform_only() && base.kind() != crate::robot::RobotKind::Platform {
            return Err(SweepError::field(
                format!("vary[{i}].param"),
                format!(
                    "`{}` is for platform robots; the base scene is a {} robot's",
                    v.name,
                    base.kind()
                ),
            ));
        }
        if matches!(v.param, Param::TargetX0 | Param::TargetX1) && base.scene().target.x.is_none() {
            return Err(SweepError::field(
                format!("vary[{i}].param"),
                "the base scene's target is a schedule; only a fixed `target.x` can be swept",
            ));
        }
    }
    Ok(())
}
