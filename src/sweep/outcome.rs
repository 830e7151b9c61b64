//! The outcome of one law on one draw, measured while the run streams (nothing is kept but the
//! running extremes and a few positions for Theorem 4).

use super::draw::Draw;
use super::plan::SweepPlan;
use crate::analysis::Theorem4Report;
use crate::runner::{ModelKind, RunOutcome, Sample, SampleSink, Simulation, Stop};
use crate::scene::Prepared;
use nalgebra::Vector2;
use std::time::Instant;

/// One row of `samples.csv`: a law on a draw.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Sample id.
    pub id: u64,
    /// The law's name.
    pub law: String,
    /// Draws rejected before this one.
    pub rejected_draws: u32,
    /// The swept values, in the plan's order.
    pub values: Vec<f64>,
    /// X(t0).
    pub x0: [f64; 2],
    /// X_d (the first target).
    pub x_d: [f64; 2],
    /// Entered the tolerance and stayed in it to the end, without a fault.
    pub settled: bool,
    /// When it entered for good, s.
    pub settle_time: Option<f64>,
    /// `|X~|` at the end, m.
    pub final_error: f64,
    /// Largest `|X~|`, m.
    pub max_error: f64,
    /// Largest `|tau_i|`, N m.
    pub peak_torque: f64,
    /// Share of control samples with an actuator at its limit.
    pub saturated_share: f64,
    /// The fault's kind ([`crate::runner::Fault::kind`]), or `rejected` for a sample without a valid draw.
    pub fault: Option<String>,
    /// When it stopped, s.
    pub fault_time: Option<f64>,
    /// Eq. (21)'s bound on mu at X_d (neural PD).
    pub mu_bound_xd: Option<f64>,
    /// Its worst along the run.
    pub mu_bound_worst: Option<f64>,
    /// mu below the bound at X_d.
    pub eq21_xd: Option<bool>,
    /// mu below the worst bound along the run.
    pub eq21_worst: Option<bool>,
    /// Wall time of the run, s (the one column that differs between identical sweeps).
    pub wall_s: f64,
}

/// Measures a run as it streams: settling, extremes, and every tenth position for Theorem 4.
pub struct OutcomeSink<'a> {
    tolerance: f64,
    last_outside: Option<f64>,
    final_error: f64,
    max_error: f64,
    peak_torque: f64,
    records: u64,
    positions: Vec<Vector2<f64>>,
    stop: &'a (dyn Fn() -> bool + Sync),
}

impl<'a> OutcomeSink<'a> {
    /// A sink settling within `tolerance` m; `stop` interrupts the run.
    pub fn new(tolerance: f64, stop: &'a (dyn Fn() -> bool + Sync)) -> Self {
        Self {
            tolerance,
            last_outside: None,
            final_error: f64::NAN,
            max_error: 0.0,
            peak_torque: 0.0,
            records: 0,
            positions: Vec::new(),
            stop,
        }
    }
}

impl SampleSink for OutcomeSink<'_> {
    fn record(&mut self, s: &Sample) {
        let e = s.error_norm();
        if e.is_nan() || e > self.tolerance {
            self.last_outside = Some(s.t);
        }
        self.final_error = e;
        self.max_error = self.max_error.max(e);
        self.peak_torque = s.tau.iter().fold(self.peak_torque, |m, t| m.max(t.abs()));
        if self.records.is_multiple_of(10) {
            self.positions.push(Vector2::from(s.x));
        }
        self.records += 1;
    }
    fn stop_requested(&self) -> bool {
        (self.stop)()
    }
}

/// Theorem 4 at X_d and its worst over `positions` (neural PD scenes only).
fn theorem4(
    scene: &Prepared,
    positions: &[Vector2<f64>],
) -> (Option<Theorem4Report>, Option<Theorem4Report>) {
    let Ok(Some((gains, _, c))) = scene.neural_gains() else {
        return (None, None);
    };
    let at =
        |x: &Vector2<f64>| Theorem4Report::at(scene.robot(), scene.estimated(), &gains, x, c).ok();
    let x_d = scene.target().points()[0].1;
    let reports: Vec<Theorem4Report> = positions.iter().chain([&x_d]).filter_map(at).collect();
    (at(&x_d), Theorem4Report::worst(&reports))
}

impl SweepPlan {
    /// Runs law `law` on a draw. `None` when `stop` interrupted it (the sample is not kept).
    pub fn run_law(
        &self,
        draw: &Draw,
        law: usize,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Option<Outcome> {
        let start = Instant::now();
        let scene = &draw.scenes[law];
        let mut sink = OutcomeSink::new(self.tolerance, stop);
        let (saturation, fault) = match self.run_scene(scene, &mut sink) {
            Ok(end) => match end.stop {
                Stop::Interrupted { .. } => return None,
                Stop::Fault(f) => (end.saturation, Some((f.kind(), f.time()))),
                _ => (end.saturation, None),
            },
            // Prepared::new built both models already: a failure here is this run's own.
            Err(_) => (Default::default(), Some(("setup", 0.0))),
        };
        let (at_xd, worst) = theorem4(scene, &sink.positions);
        let settled = fault.is_none() && sink.final_error <= self.tolerance;
        Some(Outcome {
            id: draw.id,
            law: self.laws[law].0.clone(),
            rejected_draws: draw.rejected,
            values: draw.values.clone(),
            x0: scene.x0().into(),
            x_d: scene.target().points()[0].1.into(),
            settled,
            settle_time: settled
                .then(|| sink.last_outside.map_or(0.0, |t| t + self.record_dt(scene))),
            final_error: sink.final_error,
            max_error: sink.max_error,
            peak_torque: sink.peak_torque,
            saturated_share: saturation.saturated_samples as f64 / saturation.samples.max(1) as f64,
            fault_time: fault.map(|f| f.1),
            fault: fault.map(|f| f.0.to_string()),
            mu_bound_xd: at_xd.as_ref().map(|r| r.mu_bound),
            mu_bound_worst: worst.as_ref().map(|r| r.mu_bound),
            eq21_xd: at_xd.map(|r| r.mu_satisfies_21),
            eq21_worst: worst.map(|r| r.mu_satisfies_21),
            wall_s: start.elapsed().as_secs_f64(),
        })
    }

    /// The time between two records of a scene.
    fn record_dt(&self, scene: &Prepared) -> f64 {
        scene.record_every() as f64 * scene.scene().simulation.dt
    }

    fn run_scene(
        &self,
        scene: &Prepared,
        sink: &mut OutcomeSink,
    ) -> Result<RunOutcome<()>, String> {
        let every = scene.record_every();
        let run = |sim: &mut dyn Simulation, sink: &mut OutcomeSink| {
            sim.run_into(self.duration, every, sink)
                .map_err(|e| e.to_string())
        };
        match self.model {
            ModelKind::Analytic => run(&mut scene.analytic().map_err(|e| e.to_string())?, sink),
            ModelKind::Engine => run(&mut scene.engine().map_err(|e| e.to_string())?, sink),
        }
    }

    /// The rows of a sample whose draws were all rejected.
    pub fn rejected_rows(&self, id: u64) -> Vec<Outcome> {
        self.laws
            .iter()
            .map(|(name, _)| Outcome {
                id,
                law: name.clone(),
                rejected_draws: super::draw::MAX_TRIES,
                values: vec![f64::NAN; self.vary.len()],
                x0: [f64::NAN; 2],
                x_d: [f64::NAN; 2],
                settled: false,
                settle_time: None,
                final_error: f64::NAN,
                max_error: f64::NAN,
                peak_torque: f64::NAN,
                saturated_share: f64::NAN,
                fault: Some("rejected".into()),
                fault_time: None,
                mu_bound_xd: None,
                mu_bound_worst: None,
                eq21_xd: None,
                eq21_worst: None,
                wall_s: 0.0,
            })
            .collect()
    }
}
