//! A simulated rig: seeded poses in the workspace, and what encoders and a camera read there
//! on a robot whose geometry is known (the ground truth a calibration is checked against).

use super::measurement::{DataError, MeasuredJoints, Measurement, MeasurementSet};
use crate::robot::{Configuration, Mechanism};
use nalgebra::SVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// How the rig measures: Gaussian noise of the camera (position, m; orientation, rad) and of
/// the encoders (rad), and the encoders' zero offsets (rad: an encoder reads
/// `theta_i - offset_i`); where it reads the elbows too, their encoders' noise and offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    camera_noise: f64,
    camera_angle_noise: f64,
    encoder_noise: f64,
    encoder_offsets: Vec<f64>,
    elbows: Option<Encoders>,
}

/// The elbows' encoders: noise (rad) and zero offsets (rad, none: all zero).
#[derive(Debug, Clone, PartialEq)]
struct Encoders {
    noise: f64,
    offsets: Vec<f64>,
}

/// Every offset finite, rad.
fn finite_offsets(offsets: &[f64], field: &str) -> Result<(), DataError> {
    match offsets.iter().find(|o| !o.is_finite()) {
        Some(o) => Err(DataError::new(
            None,
            field,
            format!("must be finite (rad), got {o}"),
        )),
        None => Ok(()),
    }
}

impl Rig {
    /// A rig; every value finite, the noise levels as [`super::Noise::checked`] takes them.
    pub fn new(
        camera_noise: f64,
        camera_angle_noise: f64,
        encoder_noise: f64,
        encoder_offsets: Vec<f64>,
    ) -> Result<Self, DataError> {
        let noise = super::Noise {
            camera: camera_noise,
            camera_angle: camera_angle_noise,
            encoder: encoder_noise,
            elbow: 0.0,
        };
        if let Err(super::CalibrationError::Noise { field, reason }) = noise.checked() {
            return Err(DataError::new(None, field, reason));
        }
        finite_offsets(&encoder_offsets, "encoder_offsets")?;
        Ok(Self {
            camera_noise,
            camera_angle_noise,
            encoder_noise,
            encoder_offsets,
            elbows: None,
        })
    }

    /// The rig reading the passive (elbow) joints too, with encoders of this noise (rad) and
    /// zero offsets (rad: an elbow encoder reads `phi_i - offset_i`; none: all zero).
    pub fn with_elbows(self, noise: f64, offsets: Vec<f64>) -> Result<Self, DataError> {
        let check = super::Noise {
            elbow: noise,
            ..super::Noise::default()
        };
        if let Err(super::CalibrationError::Noise { field, reason }) = check.checked() {
            return Err(DataError::new(None, field, reason));
        }
        finite_offsets(&offsets, "elbow_offsets")?;
        Ok(Self {
            elbows: Some(Encoders { noise, offsets }),
            ..self
        })
    }

    /// Which joints it reads.
    pub fn joints(&self) -> MeasuredJoints {
        match self.elbows {
            Some(_) => MeasuredJoints::All,
            None => MeasuredJoints::Actuated,
        }
    }

    /// A rig without noise or offsets.
    pub fn exact() -> Self {
        Self {
            camera_noise: 0.0,
            camera_angle_noise: 0.0,
            encoder_noise: 0.0,
            encoder_offsets: Vec::new(),
            elbows: None,
        }
    }

    /// The noise, as a calibration weights its residuals with it.
    pub fn noise(&self) -> super::Noise {
        super::Noise {
            camera: self.camera_noise,
            camera_angle: self.camera_angle_noise,
            encoder: self.encoder_noise,
            elbow: self.elbows.as_ref().map_or(0.0, |e| e.noise),
        }
    }

    /// The encoders' zero offsets, rad (none: all zero).
    pub fn encoder_offsets(&self) -> &[f64] {
        &self.encoder_offsets
    }
}

/// `count` seeded poses drawn uniformly within `half_width` of `centre` (per coordinate: m,
/// and rad for a platform's orientation), each reachable by `robot` and farther than `margin`
/// from a singularity (the distance of [`crate::robot::SingularityMeasure`], in [0, 1]).
pub fn workspace_poses<R: Mechanism<D>, const D: usize>(
    robot: &R,
    centre: &SVector<f64, D>,
    half_width: &SVector<f64, D>,
    (count, margin): (usize, f64),
    seed: u64,
) -> Result<Vec<SVector<f64, D>>, DataError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut poses = Vec::with_capacity(count);
    let attempts = 200 * count.max(1);
    for _ in 0..attempts {
        if poses.len() == count {
            break;
        }
        let x = SVector::<f64, D>::from_fn(|k, _| {
            centre[k] + half_width[k] * (2.0 * rng.random::<f64>() - 1.0)
        });
        let Ok(q) = robot.ik(&x) else { continue };
        if robot.singularity_at(&q, &x).distance() > margin {
            poses.push(x);
        }
    }
    if poses.len() < count {
        let reason = format!(
            "{} of {count} poses found in {attempts} draws: the region is mostly out of \
             reach or near a singularity",
            poses.len()
        );
        return Err(DataError::new(None, "poses", reason));
    }
    Ok(poses)
}

/// What the rig reads at each of `poses` on `truth`: the encoders' angles (the true ones less
/// the offsets, plus noise) and the camera's pose (plus noise), seeded.
pub fn collect<R: Mechanism<D>, const D: usize>(
    truth: &R,
    poses: &[SVector<f64, D>],
    rig: &Rig,
    seed: u64,
) -> Result<MeasurementSet<D>, DataError> {
    let states = poses
        .iter()
        .enumerate()
        .map(|(k, x)| {
            let q = truth.ik(x).map_err(|e| {
                DataError::new(Some(k + 1), "pose", format!("cannot be reached: {e}"))
            })?;
            Ok((q, *x))
        })
        .collect::<Result<Vec<_>, DataError>>()?;
    read_states(&states, truth.n(), rig, seed)
}

/// What the rig reads at true states `(q, X)` of a robot with `n` branches (a simulation's,
/// where the robot came to rest): the encoders' angles less the offsets plus noise, the
/// camera's pose plus noise, seeded.
pub fn read_states<const D: usize>(
    states: &[(Configuration, SVector<f64, D>)],
    n: usize,
    rig: &Rig,
    seed: u64,
) -> Result<MeasurementSet<D>, DataError> {
    let no_offsets = Vec::new();
    let elbow_offsets = rig.elbows.as_ref().map_or(&no_offsets, |e| &e.offsets);
    for (offsets, field) in [
        (&rig.encoder_offsets, "encoder_offsets"),
        (elbow_offsets, "elbow_offsets"),
    ] {
        if !offsets.is_empty() && offsets.len() != n {
            let reason = format!("{} offsets for {n} joints", offsets.len());
            return Err(DataError::new(None, field, reason));
        }
    }
    if let Some(k) = states.iter().position(|(q, _)| q.n() != n) {
        let reason = format!("{} branches where the robot has {n}", states[k].0.n());
        return Err(DataError::new(Some(k + 1), "q", reason));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut gauss =
        move || <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng);
    let mut read = |angle: f64, offsets: &[f64], i: usize, noise: f64| {
        angle - offsets.get(i).copied().unwrap_or(0.0) + noise * gauss()
    };
    let mut rows = Vec::with_capacity(states.len());
    for (k, (q, x)) in states.iter().enumerate() {
        let (offsets, noise) = (&rig.encoder_offsets, rig.encoder_noise);
        let theta = (0..n)
            .map(|i| read(q.theta(i), offsets, i, noise))
            .collect();
        let phi = rig.elbows.as_ref().map(|e| {
            (0..n)
                .map(|i| read(q.phi(i), &e.offsets, i, e.noise))
                .collect()
        });
        let measured = SVector::<f64, D>::from_fn(|c, _| {
            let sigma = if c < 2 {
                rig.camera_noise
            } else {
                rig.camera_angle_noise
            };
            read(x[c], &[], 0, sigma)
        });
        rows.push(Measurement {
            pose: k as f64,
            theta,
            phi,
            x: measured,
        });
    }
    MeasurementSet::new(rows, n)
}
