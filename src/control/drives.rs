//! The drives between the law's command and the joint: a first-order lag, a torque-rate limit,
//! and Remark 6's structure, where the joint damping `-Kd q_a'` is closed in the drive at the
//! physics rate while the rest of the law runs at the control period. Applied once per physics
//! step by both runners; without an [`DriveModel`] the command is applied as is (bit for bit).

use super::ControlError;

/// The drive model of every actuator.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveModel {
    lag_s: Option<f64>,
    rate_limit: Option<f64>,
    inner_damping: Option<Vec<f64>>,
}

impl DriveModel {
    /// A lag of time constant `lag_s` s (> 0), a rate limit of `rate_limit` N m/s (> 0), and
    /// `inner_damping`, the law's diagonal `Kd` to close in the drive (one per actuator).
    pub fn new(
        lag_s: Option<f64>,
        rate_limit: Option<f64>,
        inner_damping: Option<Vec<f64>>,
    ) -> Result<Self, ControlError> {
        let positive = |v: Option<f64>, name: &'static str| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(ControlError::Setting {
                field: name,
                reason: format!("must be finite and > 0, got {x}"),
            }),
            _ => Ok(()),
        };
        positive(lag_s, "actuation.lag")?;
        positive(rate_limit, "actuation.rate_limit")?;
        if let Some(kd) = &inner_damping
            && kd.iter().any(|k| !(k.is_finite() && *k >= 0.0))
        {
            return Err(ControlError::Setting {
                field: "actuation.inner_damping",
                reason: format!("every Kd entry must be finite and >= 0, got {kd:?}"),
            });
        }
        Ok(Self {
            lag_s,
            rate_limit,
            inner_damping,
        })
    }

    /// Whether the drive needs the joint rates at every physics step.
    pub fn needs_rates(&self) -> bool {
        self.inner_damping.is_some()
    }

    /// The number of actuators it is set up for, if it says.
    pub fn actuators(&self) -> Option<usize> {
        self.inner_damping.as_ref().map(Vec::len)
    }
}

/// A drive's running state.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Drives {
    spec: DriveModel,
    applied: Vec<f64>,
    started: bool,
    /// `q_a'` the law saw at its last sample (its damping term used it).
    sampled_rates: Vec<f64>,
}

impl Drives {
    pub(crate) fn new(spec: DriveModel, m: usize) -> Self {
        Self {
            spec,
            applied: vec![0.0; m],
            started: false,
            sampled_rates: vec![0.0; m],
        }
    }

    pub(super) fn needs_rates(&self) -> bool {
        self.spec.needs_rates()
    }

    /// The law sampled with these measured active-joint rates.
    pub(super) fn sampled(&mut self, rates: &[f64]) {
        self.sampled_rates
            .copy_from_slice(&rates[..self.applied.len()]);
    }

    /// The torque applied over the next physics step of `dt`, from the held `command` and the
    /// active-joint rates now (for the inner damping loop).
    pub(crate) fn step(&mut self, command: &[f64], rates_now: Option<&[f64]>, dt: f64) -> &[f64] {
        let m = self.applied.len();
        let mut target = [0.0; crate::robot::MAX_BRANCHES];
        target[..m].copy_from_slice(&command[..m]);
        if let (Some(kd), Some(now)) = (&self.spec.inner_damping, rates_now) {
            // The law's -Kd q_a'(t_k) replaced by the drive's -Kd q_a'(t).
            for i in 0..m {
                target[i] += kd[i] * (self.sampled_rates[i] - now[i]);
            }
        }
        if !self.started {
            // The drive starts at rest at the first command: no lag transient from zero.
            self.applied.copy_from_slice(&target[..m]);
            self.started = true;
            return &self.applied;
        }
        let follow = self.spec.lag_s.map_or(1.0, |t| 1.0 - (-dt / t).exp());
        for (a, t) in self.applied.iter_mut().zip(&target[..m]) {
            let mut change = follow * (t - *a);
            if let Some(r) = self.spec.rate_limit {
                change = change.clamp(-r * dt, r * dt);
            }
            *a += change;
        }
        &self.applied
    }
}
