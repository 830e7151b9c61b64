//! What the law measures, between the plant and the law: the paper assumes exact, continuous
//! `X`, `X'` (Remark 7: a camera) and `q`, `q'`; a rig samples them, late, with noise and a
//! finite resolution, and estimates the velocities from positions.
//!
//! [`Sensing`] is the seam both runners call at every control sample. No sensing model means
//! ideal sensing: the observation passes unchanged (bit for bit). `SensorModel` (feature
//! `sensing`) models a camera for `X` and encoders for `q`, each with its own sampling period
//! (whole control periods), latency (whole frames), seeded Gaussian noise and quantization, and
//! a velocity estimator: the true velocity sampled like the positions, a backward difference
//! through a first-order low-pass, or an alpha-beta filter.

use super::Observation;

/// Turns the true state at a control sample into what the law measures.
pub trait Sensing<const D: usize = 2>: Send {
    /// The measured observation at this control sample (called once per sample, in order).
    fn measure(&mut self, truth: &Observation<D>) -> Observation<D>;

    /// As [`Sensing::measure`], written into `out` (the control loop's own buffer): an
    /// observation is about a kilobyte, and a model that overrides this spares the copy of
    /// its return at every control sample.
    fn measure_into(&mut self, truth: &Observation<D>, out: &mut Observation<D>) {
        *out = self.measure(truth);
    }
}

/// A sensor setting that cannot be used: the field (`camera.noise`, ...) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {reason}")]
#[non_exhaustive]
pub struct SensingError {
    /// The setting, as in a scene's `[sensing]`.
    pub field: String,
    /// Why it is rejected.
    pub reason: String,
}

/// How a channel estimates the velocity of its measured positions.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum VelocityEstimator {
    /// The true velocity, sampled and delayed like the positions.
    Ideal,
    /// `(p_k - p_k-1) / T` through a first-order low-pass of cut-off `cutoff_hz`.
    Difference {
        /// Cut-off frequency, Hz (> 0).
        cutoff_hz: f64,
    },
    /// An alpha-beta filter: `p^ = p~ + alpha r`, `v^ = v~ + beta r / T` with the residual
    /// `r = p_k - p~`, `p~ = p^ + T v^`.
    AlphaBeta {
        /// Position gain, in (0, 1].
        alpha: f64,
        /// Velocity gain, in (0, 2).
        beta: f64,
    },
}

/// One measured signal (the camera, or the encoders).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// Control samples between two frames (>= 1).
    pub period: u32,
    /// Frames between the instant a frame sees and the instant the law gets it (>= 0).
    pub latency: u32,
    /// Standard deviation of the additive Gaussian noise (m or rad, >= 0).
    pub noise: f64,
    /// Quantization step (m or rad; 0 for none).
    pub step: f64,
    /// The velocity estimator.
    pub velocity: VelocityEstimator,
}

impl Channel {
    /// An ideal channel: every sample, no latency, noise or quantization, the true velocity.
    pub const IDEAL: Channel = Channel {
        period: 1,
        latency: 0,
        noise: 0.0,
        step: 0.0,
        velocity: VelocityEstimator::Ideal,
    };

    /// Checks the numbers; `name` prefixes the field in errors (`camera`, `encoders`).
    pub fn checked(self, name: &str) -> Result<Self, SensingError> {
        let bad = |f: &str, reason: String| SensingError {
            field: format!("{name}.{f}"),
            reason,
        };
        if self.period == 0 {
            return Err(bad("period", "must be at least one control period".into()));
        }
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            let reason = format!("must be finite and >= 0, got {}", self.noise);
            return Err(bad("noise", reason));
        }
        if !(self.step.is_finite() && self.step >= 0.0) {
            let reason = format!("must be finite and >= 0, got {}", self.step);
            return Err(bad("resolution", reason));
        }
        match self.velocity {
            VelocityEstimator::Difference { cutoff_hz }
                if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) =>
            {
                let reason = format!("must be finite and > 0 Hz, got {cutoff_hz}");
                Err(bad("velocity.cutoff_hz", reason))
            }
            VelocityEstimator::AlphaBeta { alpha, beta }
                if !(alpha > 0.0 && alpha <= 1.0 && beta > 0.0 && beta < 2.0) =>
            {
                let reason =
                    format!("alpha must be in (0, 1] and beta in (0, 2), got {alpha} and {beta}");
                Err(bad("velocity", reason))
            }
            _ => Ok(self),
        }
    }

    /// The delay of the positions this channel adds on average, in control samples: the
    /// latency plus half a frame of hold.
    pub fn mean_delay(&self) -> f64 {
        f64::from(self.latency * self.period) + 0.5 * f64::from(self.period - 1)
    }
}

/// Encoders whose zero is off, and the controller's correction for it: encoder i reads
/// `theta_i - read_i` (its true zero offset), and the controller adds its estimate
/// `corrected_i` before any law sees the angle; the passive angles, `X` and the rates pass
/// unchanged. It wraps the sensor model that samples and perturbs the readings (or ideal
/// sensing). A calibration estimates the offsets (`identify kinematics`).
pub struct EncoderZero<const D: usize = 2> {
    inner: Option<Box<dyn Sensing<D>>>,
    read: Vec<f64>,
    corrected: Vec<f64>,
}

impl<const D: usize> EncoderZero<D> {
    /// Offsets `read` (the encoders' true zero errors, rad) corrected by `corrected` (the
    /// controller's estimate of them, rad), after `inner`; both lists one value per actuated
    /// joint, finite.
    pub fn new(
        inner: Option<Box<dyn Sensing<D>>>,
        read: Vec<f64>,
        corrected: Vec<f64>,
    ) -> Result<Self, SensingError> {
        for (name, list) in [("read", &read), ("corrected", &corrected)] {
            if let Some(v) = list.iter().find(|v| !v.is_finite()) {
                return Err(SensingError {
                    field: format!("encoder_offsets ({name})"),
                    reason: format!("must be finite (rad), got {v}"),
                });
            }
        }
        if read.len() != corrected.len() {
            return Err(SensingError {
                field: "encoder_offsets".into(),
                reason: format!(
                    "{} true offsets against {} estimated",
                    read.len(),
                    corrected.len()
                ),
            });
        }
        Ok(Self {
            inner,
            read,
            corrected,
        })
    }
}

impl<const D: usize> Sensing<D> for EncoderZero<D> {
    fn measure(&mut self, truth: &Observation<D>) -> Observation<D> {
        let m = match self.inner.as_mut() {
            Some(inner) => inner.measure(truth),
            None => *truth,
        };
        let mut q = m.q;
        for (i, (read, corrected)) in self.read.iter().zip(&self.corrected).enumerate() {
            if i < q.n() {
                let reading = q.theta(i) - read;
                q.set(i, reading + corrected, q.phi(i));
            }
        }
        Observation::new(m.t, (m.x, m.xdot), (q, m.qdot), m.reference)
    }
}

#[cfg(feature = "sensing")]
mod model;
#[cfg(feature = "sensing")]
pub use model::{ChannelState, SensorModel};
