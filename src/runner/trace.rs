//! A recorded run: one sample per recorded step, and the summary numbers users compare.

use super::ModelKind;
use crate::control::SaturationStats;
use serde::Serialize;

/// The Lyapunov function (22) split into its terms, so that a large weight term does not hide
/// the others.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LyapunovTerms {
    /// `1/2 X~'^T M X~'`.
    pub kinetic: f64,
    /// `1/2 X~^T Kp X~`.
    pub potential: f64,
    /// `-mu f(X~)^T S-bar M X~'`.
    pub cross: f64,
    /// `1/2 tr(V~^T Kv^-1 V~)`.
    pub weights: f64,
}

impl LyapunovTerms {
    /// `V` of eq. (22): the sum of the terms.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential + self.cross + self.weights
    }
}

/// One recorded instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// End-effector position, m.
    pub x: [f64; 2],
    /// End-effector velocity, m/s.
    pub xdot: [f64; 2],
    /// Target position, m.
    pub x_d: [f64; 2],
    /// Commanded active torques, N m.
    pub tau: Vec<f64>,
    /// Joint angles `[theta.., phi..]`, rad.
    pub q: Vec<f64>,
    /// Loop-closure gap (engine runs only), m.
    pub loop_gap: Option<f64>,
    /// Condition number of S.
    pub cond_s: f64,
    /// The controller's internal state: the weights `V-hat` of the neural PD (empty otherwise).
    pub weights: Vec<f64>,
    /// The terms of the Lyapunov function (22) when computed.
    pub lyapunov: Option<LyapunovTerms>,
}

impl Sample {
    /// `|X~| = |X_d - X|`.
    pub fn error_norm(&self) -> f64 {
        (self.x_d[0] - self.x[0]).hypot(self.x_d[1] - self.x[1])
    }
    /// `|V-hat|_F` (0 for laws without weights).
    pub fn weights_norm(&self) -> f64 {
        self.weights.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
}

/// A recorded run of one model.
#[derive(Debug, Clone, Serialize)]
pub struct Trace {
    /// Which model ran.
    pub model: ModelKind,
    /// Samples in time order.
    pub samples: Vec<Sample>,
    /// Torque-limit hits over the whole run (every control sample, recorded or not).
    pub saturation: SaturationStats,
}

/// The summary of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Which model ran.
    pub model: ModelKind,
    /// Simulated time, s.
    pub duration_s: f64,
    /// `|X~|` at the end, m.
    pub final_error_m: f64,
    /// Time after which `|X~|` stays within 1 mm (None if it never settles).
    pub settle_time_1mm_s: Option<f64>,
    /// Largest `|tau_i|` per actuator, N m.
    pub peak_torque_nm: Vec<f64>,
    /// Share of each actuator in the integrated |torque| (sums to 1).
    pub torque_share: Vec<f64>,
    /// Largest loop gap (engine runs), m.
    pub max_loop_gap_m: Option<f64>,
    /// Control samples in which a torque limit clamped at least one actuator.
    pub saturated_samples: u64,
    /// Clamps per actuator.
    pub saturation_per_actuator: Vec<u64>,
}

impl Trace {
    /// An empty trace of `model`.
    pub fn new(model: ModelKind) -> Self {
        Self {
            model,
            samples: Vec::new(),
            saturation: SaturationStats::default(),
        }
    }

    /// Summary numbers (the loop gap for engine runs only).
    pub fn summary(&self) -> Summary {
        let s = &self.samples;
        let m = s.first().map_or(0, |x| x.tau.len());
        let mut peak = vec![0.0f64; m];
        let mut integral = vec![0.0f64; m];
        for x in s {
            for (i, t) in x.tau.iter().enumerate() {
                peak[i] = peak[i].max(t.abs());
                integral[i] += t.abs();
            }
        }
        let total: f64 = integral.iter().sum();
        let settle = match s.iter().rposition(|x| x.error_norm() > 1e-3) {
            None => s.first().map(|x| x.t),
            Some(i) if i + 1 < s.len() => Some(s[i + 1].t),
            Some(_) => None,
        };
        Summary {
            model: self.model,
            duration_s: s.last().map_or(0.0, |x| x.t),
            final_error_m: s.last().map_or(f64::NAN, |x| x.error_norm()),
            settle_time_1mm_s: settle,
            peak_torque_nm: peak,
            torque_share: integral
                .iter()
                .map(|v| if total > 0.0 { v / total } else { 0.0 })
                .collect(),
            max_loop_gap_m: s.iter().filter_map(|x| x.loop_gap).reduce(f64::max),
            saturated_samples: self.saturation.saturated_samples,
            saturation_per_actuator: self.saturation.per_actuator.clone(),
        }
    }
}
