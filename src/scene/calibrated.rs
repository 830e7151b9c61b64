//! A calibration's result as a scene's `[estimate]` (feature `calibrate`): the fitted base
//! points, link lengths and a platform's attachment points, to paste into a scene or to pass
//! to `run`/`sweep`/`suite` with `--estimate FILE`.

use super::spec::EstimateSpec;
use super::{SceneError, SceneRobot};
use crate::calibrate::Geometry;

/// The `[estimate]` that describes `geometry`: its base points, lengths, attachment points and
/// encoder offsets.
pub fn estimate_of(geometry: &Geometry) -> EstimateSpec {
    EstimateSpec {
        lengths: Some(geometry.lengths.clone()),
        bases: Some(geometry.bases.clone()),
        attach: geometry.attach.clone(),
        encoder_offsets: Some(geometry.offsets.clone()),
        ..EstimateSpec::default()
    }
}

/// `robot` with `geometry`'s base points, lengths and attachment points (its dynamics kept).
pub fn with_geometry<R: SceneRobot<D>, const D: usize>(
    robot: &R,
    geometry: &Geometry,
) -> Result<R, SceneError> {
    robot.estimate(&estimate_of(geometry))
}

/// The `[estimate]` table as TOML text.
pub fn estimate_toml(geometry: &Geometry) -> String {
    let list = |v: &[[f64; 2]]| {
        let items: Vec<String> = v.iter().map(|p| format!("[{}, {}]", p[0], p[1])).collect();
        format!("[{}]", items.join(", "))
    };
    let mut out = String::from("[estimate]\n");
    out.push_str(&format!(
        "lengths = {}    # m, [a, b] per branch\n",
        list(&geometry.lengths)
    ));
    out.push_str(&format!("bases = {}    # m\n", list(&geometry.bases)));
    if let Some(a) = &geometry.attach {
        out.push_str(&format!("attach = {}    # m, platform frame\n", list(a)));
    }
    let offsets: Vec<String> = geometry.offsets.iter().map(|o| format!("{o}")).collect();
    out.push_str(&format!(
        "encoder_offsets = [{}]    # rad, added to each actuated joint's reading\n",
        offsets.join(", ")
    ));
    out
}

/// The `[estimate]` that describes `robot`'s kinematics (its base points, lengths, a platform's
/// attachment points, and `offsets`) with the physical parameters a consistent identification
/// fitted: every branch's masses, inertias and centres of mass, the payload or the platform,
/// the damping. What computed torque or Slotine-Li then use as their model.
pub fn dynamics_estimate<R: SceneRobot<D>, const D: usize>(
    robot: &R,
    dynamics: &crate::calibrate::ConsistentDynamics,
    offsets: Option<Vec<f64>>,
) -> EstimateSpec {
    let written = robot.write_out();
    let branches = written
        .branches
        .unwrap_or_default()
        .into_iter()
        .zip(&dynamics.links)
        .map(|(b, l)| crate::robot::BranchSpec {
            m1: l.m1,
            m2: l.m2,
            i1: l.i1,
            i2: l.i2,
            a_c: l.a_c,
            b_c: l.b_c,
            ..b
        })
        .collect();
    EstimateSpec {
        branches: Some(branches),
        payload: dynamics
            .payload_mass
            .filter(|m| *m > 0.0)
            .map(|mass| crate::robot::Payload { mass }),
        platform: dynamics
            .platform
            .map(|(mass, com, inertia)| crate::robot::Platform { mass, com, inertia }),
        damping: Some(dynamics.damping),
        encoder_offsets: offsets,
        ..EstimateSpec::default()
    }
}

/// An `[estimate]` table as TOML text.
pub fn estimate_spec_toml(estimate: &EstimateSpec) -> Result<String, SceneError> {
    #[derive(serde::Serialize)]
    struct Table<'a> {
        estimate: &'a EstimateSpec,
    }
    toml::to_string(&Table { estimate }).map_err(|e| super::build::field("estimate", e.to_string()))
}

/// What a collection on a scene's robot is asked for (`parallel-npd collect`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CollectOptions {
    /// How many poses.
    pub poses: usize,
    /// Seed of the poses and of the noise.
    pub seed: u64,
    /// Half-widths of the region around X(t0): m, m (and rad); default 0.04, 0.04 (and 0.3).
    pub region: Option<Vec<f64>>,
    /// The camera's noise, m (default: the scene's `[sensing.camera] noise`, else 0).
    pub camera_noise: Option<f64>,
    /// The encoders' noise, rad (default: the scene's, else 0).
    pub encoder_noise: Option<f64>,
    /// The encoders' zero offsets, rad (default: the scene's `[robot] encoder_offsets`).
    pub encoder_offsets: Option<Vec<f64>>,
    /// Read the passive (elbow) joints too (the set's `phi_i` columns).
    pub elbows: bool,
    /// The elbows' encoder noise, rad (default: the actuated encoders').
    pub elbow_noise: Option<f64>,
    /// The elbows' encoder zero offsets, rad (default: none).
    pub elbow_offsets: Option<Vec<f64>>,
    /// Choose the poses among this many drawn candidates by this index (default: the first
    /// drawn).
    pub select: Option<(crate::calibrate::Index, usize)>,
    /// Measure on the engine: each pose a set point the scene's law drives the rapier
    /// multibody to from X(t0) for this many seconds, read where it came to rest (its joint
    /// angles and pose). Default: the true robot's exact kinematics at the pose.
    pub engine_settle: Option<f64>,
}

/// What a collection gave: the measurements, the selection when one was asked for, and how
/// many drawn poses the engine skipped (the law did not bring it to rest there).
pub type Collected<const D: usize> = (
    crate::calibrate::MeasurementSet<D>,
    Option<crate::calibrate::Selection<D>>,
    usize,
);

/// The true joint angles and pose where the engine came to rest.
type RestState<const D: usize> = (crate::robot::Configuration, nalgebra::SVector<f64, D>);

/// A calibration and how many poses it fitted and held out.
pub type Calibrated = (crate::calibrate::Calibration, usize, Option<usize>);

fn calibration_error(name: &str) -> impl Fn(crate::calibrate::CalibrationError) -> SceneError + '_ {
    move |e| super::build::field(name, e.to_string())
}

fn data_error(name: &str) -> impl Fn(crate::calibrate::DataError) -> SceneError + '_ {
    move |e| super::build::field(name, e.to_string())
}

impl<R: SceneRobot<D>, const D: usize> super::Prepared<R, D> {
    /// The sensors' noise as a calibration weights its residuals: `camera` (m) and `encoder`
    /// (rad), else the scene's `[sensing]` (0 where it has none); a platform's orientation
    /// noise is the camera's over the robot's characteristic length; the elbows' encoders
    /// `elbow` (rad), else the actuated ones'.
    pub fn sensor_noise(
        &self,
        camera: Option<f64>,
        encoder: Option<f64>,
        elbow: Option<f64>,
    ) -> crate::calibrate::Noise {
        let sensing = self.scene().sensing.as_ref();
        let channel = |c: Option<&super::ChannelSpec>| c.map_or(0.0, |c| c.noise);
        let camera = camera.unwrap_or(channel(sensing.and_then(|s| s.camera.as_ref())));
        let encoder = encoder.unwrap_or(channel(sensing.and_then(|s| s.encoders.as_ref())));
        let angle = if D > 2 {
            camera / self.robot().task_scale()[D - 1]
        } else {
            0.0
        };
        crate::calibrate::Noise {
            camera,
            camera_angle: angle,
            encoder,
            elbow: elbow.unwrap_or(encoder),
        }
    }

    /// The scene's true robot measured at seeded poses around X(t0) by a rig with the scene's
    /// (or `o`'s) noise and encoder offsets: the ground truth is the scene's `[robot]`.
    pub fn collect(&self, o: &CollectOptions) -> Result<Collected<D>, SceneError> {
        use crate::calibrate::{collect, select_poses, workspace_poses};
        if o.poses == 0 {
            return Err(super::build::field("poses", "at least one pose"));
        }
        let noise = self.sensor_noise(o.camera_noise, o.encoder_noise, o.elbow_noise);
        let rig = self.rig(o, &noise).map_err(data_error("collect"))?;
        let half = region::<D>(o.region.as_deref())?;
        // On the engine, spares for the poses its law cannot bring it to rest at.
        let spares = if o.engine_settle.is_some() {
            2 * o.poses
        } else {
            0
        };
        let drawn = o.select.map_or(o.poses + spares, |(_, c)| c.max(o.poses));
        let truth = self.robot();
        let candidates = workspace_poses(truth, &self.x0(), &half, (drawn, 0.05), o.seed)
            .map_err(data_error("region"))?;
        let selection = match o.select {
            Some((index, _)) => Some(
                select_poses(
                    self.estimated(),
                    &candidates,
                    o.poses,
                    (index, &noise),
                    rig.joints(),
                )
                .map_err(calibration_error("poses"))?,
            ),
            None => None,
        };
        let poses = selection.as_ref().map_or(&candidates, |s| &s.poses);
        let seed = o.seed.wrapping_add(1);
        let (data, skipped) = match o.engine_settle {
            Some(settle) => {
                // A selection is measured whole; drawn poses are taken while they settle.
                let wanted = if selection.is_some() {
                    poses.len()
                } else {
                    o.poses
                };
                let (states, skipped) = self.settled_on_engine(poses, wanted, settle)?;
                let data = crate::calibrate::read_states(&states, truth.n(), &rig, seed);
                (data, skipped)
            }
            None => (
                collect(truth, &poses[..o.poses.min(poses.len())], &rig, seed),
                0,
            ),
        };
        Ok((data.map_err(data_error("collect"))?, selection, skipped))
    }

    /// The rig `o` asks for: `noise`, the encoder offsets given or the scene's, the elbows'
    /// encoders where asked for.
    fn rig(
        &self,
        o: &CollectOptions,
        noise: &crate::calibrate::Noise,
    ) -> Result<crate::calibrate::Rig, crate::calibrate::DataError> {
        let offsets = o
            .encoder_offsets
            .clone()
            .or_else(|| self.scene().robot.encoder_offsets.clone())
            .unwrap_or_default();
        let rig =
            crate::calibrate::Rig::new(noise.camera, noise.camera_angle, noise.encoder, offsets)?;
        if !o.elbows {
            if o.elbow_noise.is_some() || o.elbow_offsets.is_some() {
                let reason = "an elbow encoder's noise or offsets without reading the elbows";
                return Err(crate::calibrate::DataError::new(None, "elbows", reason));
            }
            return Ok(rig);
        }
        rig.with_elbows(noise.elbow, o.elbow_offsets.clone().unwrap_or_default())
    }

    /// Where the scene's law brings the engine to rest at the first `wanted` of `poses` it can
    /// (a set point each, from X(t0), for `settle` s): the true actuated angles and pose, and
    /// how many poses it skipped (the run stopped on a fault, or did not come to rest). At rest
    /// means slower than 1 mm/s (the law's own sensing noise keeps it trembling at about 0.3
    /// mm/s).
    fn settled_on_engine(
        &self,
        poses: &[nalgebra::SVector<f64, D>],
        wanted: usize,
        settle: f64,
    ) -> Result<(Vec<RestState<D>>, usize), SceneError> {
        if !(settle.is_finite() && (0.01..=60.0).contains(&settle)) {
            return Err(super::build::field(
                "settle",
                format!(
                    "a time in [0.01, 60] s, got {}",
                    crate::robot::readable(settle)
                ),
            ));
        }
        let (mut states, mut skipped, mut last_reason) = (Vec::new(), 0, String::new());
        for (k, x) in poses.iter().enumerate() {
            if states.len() == wanted {
                break;
            }
            match self.rest_at(x, settle)? {
                Ok(state) => states.push(state),
                Err(reason) => {
                    skipped += 1;
                    last_reason = format!("pose {}: {reason}", k + 1);
                }
            }
        }
        if states.len() < wanted {
            return Err(super::build::field(
                "poses",
                format!(
                    "the engine came to rest at {} of the {wanted} poses (of {} drawn; the last \
                     skipped: {last_reason}): a smaller region or a longer settle",
                    states.len(),
                    poses.len()
                ),
            ));
        }
        Ok((states, skipped))
    }

    /// The engine at rest at `x` under the scene's law from X(t0) after `settle` s, or why not.
    fn rest_at(
        &self,
        x: &nalgebra::SVector<f64, D>,
        settle: f64,
    ) -> Result<Result<RestState<D>, String>, SceneError> {
        let mut scene = self.scene().clone();
        scene.target = super::spec::TargetSpec {
            x: Some(x.iter().copied().collect()),
            ..Default::default()
        };
        scene.simulation.duration = settle;
        let run =
            super::Prepared::<R, D>::new(scene)?.run(crate::runner::ModelKind::Engine, settle)?;
        if let Some(f) = run.fault() {
            return Ok(Err(format!("the engine stopped: {f}")));
        }
        let Some(last) = run.trace.samples.last() else {
            return Ok(Err("no sample".into()));
        };
        let speed = last.xdot.norm();
        if speed > 1e-3 {
            return Ok(Err(format!(
                "still moving after {} s (|X'| = {} m/s)",
                crate::robot::readable(settle),
                crate::robot::measured(speed)
            )));
        }
        let n = self.robot().n();
        match crate::robot::Configuration::from_slice(&last.q[..2 * n]) {
            Ok(q) => Ok(Ok((q, last.x))),
            Err(e) => Ok(Err(e.to_string())),
        }
    }

    /// The scene's estimate calibrated from `data`: every `hold_out`-th pose held out of the
    /// fit (0: none), residuals weighted by `noise`.
    pub fn calibrate(
        &self,
        data: &crate::calibrate::MeasurementSet<D>,
        noise: &crate::calibrate::Noise,
        hold_out: usize,
    ) -> Result<Calibrated, SceneError> {
        if hold_out == 1 {
            return Err(super::build::field(
                "hold_out",
                "0 (none) or K >= 2 (every K-th pose held out); 1 would hold out every pose",
            ));
        }
        let split = (hold_out > 0).then(|| data.split_every(hold_out)).flatten();
        let (train, test) = match &split {
            Some((train, test)) => (train, Some(test)),
            None => (data, None),
        };
        let c = crate::calibrate::calibrate(self.estimated(), train, noise, test)
            .map_err(calibration_error("data"))?;
        Ok((c, train.len(), test.map(|t| t.len())))
    }
}

/// The region's half-widths, checked against the task's dimension.
fn region<const D: usize>(given: Option<&[f64]>) -> Result<nalgebra::SVector<f64, D>, SceneError> {
    let default = [0.04, 0.04, 0.3];
    let values: Vec<f64> = given.map_or_else(|| default[..D].to_vec(), <[f64]>::to_vec);
    if values.len() != D || values.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        let units = if D > 2 { "m, m, rad" } else { "m, m" };
        return Err(super::build::field(
            "region",
            format!("expected {D} finite half-widths >= 0 ({units}), got {values:?}"),
        ));
    }
    Ok(nalgebra::SVector::from_column_slice(&values))
}
