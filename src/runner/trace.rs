//! A recorded run: one sample per recorded step, and the summary numbers users compare.

use super::ModelKind;
use crate::control::SaturationStats;
use nalgebra::SVector;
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

/// One recorded instant of a robot whose task coordinates have dimension `D`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample<const D: usize = 2> {
    /// Time, s.
    pub t: f64,
    /// The task coordinates: end-effector position, m (a platform's pose: m, m, rad).
    pub x: SVector<f64, D>,
    /// Their rates, m/s (rad/s).
    pub xdot: SVector<f64, D>,
    /// The target at `t`.
    pub x_d: SVector<f64, D>,
    /// The active torques, N m: the law's held command (clamped to the torque limits), or with
    /// drives the torque they applied over the last step.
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
    /// Which actuators the torque limits clamped at the last control sample.
    pub saturated: Vec<bool>,
    /// `|tau_int|`, the norm of the torque's internal-force part (its component in the null
    /// space of S^T, which does not move the end effector), N m.
    pub internal_force: f64,
}

impl<const D: usize> Sample<D> {
    /// The position error `|X~|` (a platform's `|(x~, y~)|`), m.
    pub fn error_norm(&self) -> f64 {
        (self.x_d[0] - self.x[0]).hypot(self.x_d[1] - self.x[1])
    }
    /// The orientation error `|psi~|` of a platform, rad (none for a point robot).
    pub fn angle_error(&self) -> Option<f64> {
        (D > 2).then(|| (self.x_d[D - 1] - self.x[D - 1]).abs())
    }
    /// `|V-hat|_F` (0 for laws without weights).
    pub fn weights_norm(&self) -> f64 {
        self.weights.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
}

/// The recorded samples of a run of one model.
#[derive(Debug, Clone, Serialize)]
pub struct Trace<const D: usize = 2> {
    /// Which model ran.
    pub model: ModelKind,
    /// Samples in time order.
    pub samples: Vec<Sample<D>>,
}

/// The summary numbers of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Which model ran.
    pub model: ModelKind,
    /// Simulated time, s.
    pub duration_s: f64,
    /// `|X~|` at the end (a platform's position error), m.
    pub final_error_m: f64,
    /// A platform's `|psi~|` at the end, rad (none for a point robot).
    pub final_angle_error_rad: Option<f64>,
    /// Time after which `|X~|` stays within 1 mm (and a platform's `|psi~|` within 1 mrad);
    /// None if it never settles.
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
    /// The start of the tracking window: the metrics below skip the first seconds (the
    /// approach), s.
    pub tracking_window_s: f64,
    /// RMS of `|X~|` after the window (None for runs shorter than it), m.
    pub rms_error_m: Option<f64>,
    /// Largest `|X~|` after the window, m.
    pub max_error_after_window_m: Option<f64>,
    /// RMS of a platform's `|psi~|` after the window, rad.
    pub rms_angle_error_rad: Option<f64>,
    /// Largest `|psi~|` after the window, rad.
    pub max_angle_error_after_window_rad: Option<f64>,
    /// RMS of the internal-force part of the torque over the run, N m.
    pub internal_force_rms_nm: f64,
    /// The tube about the reference the next field is about, m.
    pub tube_radius_m: f64,
    /// A platform's tube about the reference orientation, rad (none for a point robot).
    pub angle_tube_rad: Option<f64>,
    /// When `|X~|` entered the tube (and a platform's `|psi~|` its angle tube) for good (None
    /// if it never did, or left it again), s.
    pub tube_entry_s: Option<f64>,
}

/// The default angle tube of a platform's tracking metrics, rad.
pub const ANGLE_TUBE_RAD: f64 = 1e-3;

/// The default tube radius of the tracking metrics, m.
pub const TUBE_RADIUS_M: f64 = 1e-3;

/// Where the tracking metrics start by default, s: after the approach of the shipped scenes.
pub const TRACKING_WINDOW_S: f64 = 2.0;

impl<const D: usize> Trace<D> {
    /// An empty trace of `model`.
    pub fn new(model: ModelKind) -> Self {
        Self {
            model,
            samples: Vec::new(),
        }
    }
}

/// A trace that keeps at most `cap` samples however long the run: when full, every other kept
/// sample is dropped and the stride between kept samples doubles. The most recent sample is
/// always there, so memory stays flat in the run's length while figures still show the whole
/// run.
#[derive(Debug, Clone)]
pub struct DecimatedTrace<const D: usize = 2> {
    trace: Trace<D>,
    cap: usize,
    stride: u64,
    seen: u64,
    provisional: bool,
}

impl<const D: usize> DecimatedTrace<D> {
    /// An empty trace of `model` keeping at most `cap` (>= 2) samples.
    pub fn new(model: ModelKind, cap: usize) -> Self {
        Self {
            trace: Trace::new(model),
            cap: cap.max(2),
            stride: 1,
            seen: 0,
            provisional: false,
        }
    }

    /// One more recorded sample.
    pub fn push(&mut self, s: &Sample<D>) {
        let k = self.seen;
        self.seen += 1;
        let samples = &mut self.trace.samples;
        if self.provisional {
            samples.pop();
            self.provisional = false;
        }
        samples.push(s.clone());
        if !k.is_multiple_of(self.stride) {
            self.provisional = true;
            return;
        }
        if samples.len() > self.cap {
            let mut i = 0usize;
            samples.retain(|_| {
                i += 1;
                (i - 1).is_multiple_of(2)
            });
            self.stride *= 2;
            if !k.is_multiple_of(self.stride) {
                samples.push(s.clone());
                self.provisional = true;
            }
        }
    }

    /// Samples seen (kept or not).
    pub fn seen(&self) -> u64 {
        self.seen
    }

    /// The kept samples as a trace.
    pub fn into_trace(self) -> Trace<D> {
        self.trace
    }
}

/// The [`RunSummary`] of a run built one sample at a time, so that a streamed run needs no trace.
#[derive(Debug, Clone)]
pub struct SummaryBuilder {
    model: ModelKind,
    peak: Vec<f64>,
    integral: Vec<f64>,
    settle: Option<f64>,
    above_before: bool,
    first: bool,
    last: Option<(f64, f64)>,
    max_gap: Option<f64>,
    window: f64,
    after: (u64, f64, f64),
    /// Samples after the window with an angle, sum of squares, max.
    after_angle: (u64, f64, f64),
    last_angle: Option<f64>,
    internal: (u64, f64),
    tube: f64,
    angle_tube: f64,
    has_angle: bool,
    tube_entry: Option<f64>,
    outside_tube: bool,
}

impl SummaryBuilder {
    /// Nothing seen yet.
    pub fn new(model: ModelKind) -> Self {
        Self {
            model,
            peak: Vec::new(),
            integral: Vec::new(),
            settle: None,
            above_before: false,
            first: true,
            last: None,
            max_gap: None,
            window: TRACKING_WINDOW_S,
            after: (0, 0.0, 0.0),
            after_angle: (0, 0.0, 0.0),
            last_angle: None,
            internal: (0, 0.0),
            tube: TUBE_RADIUS_M,
            angle_tube: ANGLE_TUBE_RAD,
            has_angle: false,
            tube_entry: None,
            outside_tube: true,
        }
    }

    /// With a platform's angle tube of `radius` rad (its tube entry needs both).
    pub fn with_angle_tube(mut self, radius: f64) -> Self {
        self.angle_tube = radius;
        self
    }

    /// With the tube-entry time about a tube of `radius` m.
    pub fn with_tube(mut self, radius: f64) -> Self {
        self.tube = radius;
        self
    }

    /// With the tracking metrics starting at `window` s.
    pub fn with_window(mut self, window: f64) -> Self {
        self.window = window;
        self
    }

    /// One more recorded sample.
    pub fn add<const D: usize>(&mut self, s: &Sample<D>) {
        if self.peak.len() < s.tau.len() {
            self.peak.resize(s.tau.len(), 0.0);
            self.integral.resize(s.tau.len(), 0.0);
        }
        for (i, t) in s.tau.iter().enumerate() {
            self.peak[i] = self.peak[i].max(t.abs());
            self.integral[i] += t.abs();
        }
        let e = s.error_norm();
        let angle = s.angle_error();
        self.has_angle |= angle.is_some();
        let turned = |limit: f64| angle.is_some_and(|a| a.is_nan() || a > limit);
        // Settled: the time of the first sample after the last one beyond 1 mm (or 1 mrad).
        if e > 1e-3 || turned(1e-3) {
            self.settle = None;
            self.above_before = true;
        } else if self.above_before || self.first {
            self.settle = Some(s.t);
            self.above_before = false;
        }
        if e > self.tube || turned(self.angle_tube) {
            self.tube_entry = None;
            self.outside_tube = true;
        } else if self.outside_tube {
            self.tube_entry = Some(s.t);
            self.outside_tube = false;
        }
        self.first = false;
        self.last = Some((s.t, e));
        if s.t >= self.window {
            let (n, sq, max) = self.after;
            self.after = (n + 1, sq + e * e, max.max(e));
            if let Some(a) = angle {
                let (n, sq, max) = self.after_angle;
                self.after_angle = (n + 1, sq + a * a, max.max(a));
            }
        }
        self.last_angle = angle;
        self.internal = (
            self.internal.0 + 1,
            self.internal.1 + s.internal_force.powi(2),
        );
        if let Some(g) = s.loop_gap {
            self.max_gap = Some(self.max_gap.map_or(g, |m: f64| m.max(g)));
        }
    }

    /// The summary, with the run's saturation counts.
    pub fn finish(&self, saturation: &SaturationStats) -> RunSummary {
        let total: f64 = self.integral.iter().sum();
        RunSummary {
            model: self.model,
            duration_s: self.last.map_or(0.0, |l| l.0),
            final_error_m: self.last.map_or(f64::NAN, |l| l.1),
            final_angle_error_rad: self.last_angle,
            settle_time_1mm_s: self.settle,
            peak_torque_nm: self.peak.clone(),
            torque_share: self
                .integral
                .iter()
                .map(|v| if total > 0.0 { v / total } else { 0.0 })
                .collect(),
            max_loop_gap_m: self.max_gap,
            saturated_samples: saturation.saturated_samples,
            saturation_per_actuator: saturation.per_actuator.clone(),
            tracking_window_s: self.window,
            rms_error_m: (self.after.0 > 0).then(|| (self.after.1 / self.after.0 as f64).sqrt()),
            max_error_after_window_m: (self.after.0 > 0).then_some(self.after.2),
            rms_angle_error_rad: (self.after_angle.0 > 0)
                .then(|| (self.after_angle.1 / self.after_angle.0 as f64).sqrt()),
            max_angle_error_after_window_rad: (self.after_angle.0 > 0)
                .then_some(self.after_angle.2),
            internal_force_rms_nm: (self.internal.1 / self.internal.0.max(1) as f64).sqrt(),
            tube_radius_m: self.tube,
            angle_tube_rad: self.has_angle.then_some(self.angle_tube),
            tube_entry_s: self.tube_entry,
        }
    }
}
