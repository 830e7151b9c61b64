//! The outcome of one law on one draw, measured while the run streams (nothing is kept but the
//! running extremes and a few positions for Theorem 4).

use super::draw::Draw;
use super::plan::SweepPlan;
use crate::analysis::Theorem4Report;
use crate::runner::{ModelKind, RunOutcome, Sample, SampleSink, Simulation, Stop};
use crate::scene::{Prepared, SceneRobot};
use nalgebra::SVector;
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
    /// X(t0): `[x, y]`, a platform's `[x, y, psi]`.
    pub x0: Vec<f64>,
    /// X_d (the first target), as `x0`.
    pub x_d: Vec<f64>,
    /// Entered the tolerance (and a platform's angle tolerance) and stayed in it to the end,
    /// without a fault.
    pub settled: bool,
    /// When it entered for good, s.
    pub settle_time: Option<f64>,
    /// `|X~|` at the end, m.
    pub final_error: f64,
    /// Largest `|X~|`, m.
    pub max_error: f64,
    /// A platform's `|psi~|` at the end, rad (none for a point robot).
    pub final_angle_error: Option<f64>,
    /// A platform's largest `|psi~|`, rad.
    pub max_angle_error: Option<f64>,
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
pub struct OutcomeSink<'a, const D: usize = 2> {
    /// Position and angle tolerances, m and rad.
    tolerance: (f64, f64),
    last_outside: Option<f64>,
    final_error: f64,
    max_error: f64,
    angle: Option<(f64, f64)>,
    peak_torque: f64,
    records: u64,
    positions: Vec<SVector<f64, D>>,
    stop: &'a (dyn Fn() -> bool + Sync),
}

impl<'a, const D: usize> OutcomeSink<'a, D> {
    /// A sink settling within `tolerance` m (and a platform's `angle_tolerance` rad); `stop`
    /// interrupts the run.
    pub fn new(
        (tolerance, angle_tolerance): (f64, f64),
        stop: &'a (dyn Fn() -> bool + Sync),
    ) -> Self {
        Self {
            tolerance: (tolerance, angle_tolerance),
            last_outside: None,
            final_error: f64::NAN,
            max_error: 0.0,
            angle: None,
            peak_torque: 0.0,
            records: 0,
            positions: Vec::new(),
            stop,
        }
    }

    /// Whether the last sample was within both tolerances.
    fn inside(&self) -> bool {
        self.final_error <= self.tolerance.0
            && self.angle.is_none_or(|(a, _)| a <= self.tolerance.1)
    }
}

impl<const D: usize> SampleSink<D> for OutcomeSink<'_, D> {
    fn record(&mut self, s: &Sample<D>) {
        let e = s.error_norm();
        let turned = s
            .angle_error()
            .is_some_and(|a| a.is_nan() || a > self.tolerance.1);
        if e.is_nan() || e > self.tolerance.0 || turned {
            self.last_outside = Some(s.t);
        }
        self.final_error = e;
        self.max_error = self.max_error.max(e);
        if let Some(a) = s.angle_error() {
            let max = self.angle.map_or(0.0, |(_, m)| m);
            self.angle = Some((a, max.max(a)));
        }
        self.peak_torque = s.tau.iter().fold(self.peak_torque, |m, t| m.max(t.abs()));
        if self.records.is_multiple_of(10) {
            self.positions.push(s.x);
        }
        self.records += 1;
    }
    fn stop_requested(&self) -> bool {
        (self.stop)()
    }
}

/// Theorem 4 at X_d and its worst over `positions` (neural PD scenes only).
fn theorem4<R: SceneRobot<D>, const D: usize>(
    scene: &Prepared<R, D>,
    positions: &[SVector<f64, D>],
) -> (Option<Theorem4Report>, Option<Theorem4Report>) {
    let Ok(Some((gains, _, c))) = scene.neural_gains() else {
        return (None, None);
    };
    let at = |x: &SVector<f64, D>| {
        Theorem4Report::at(scene.robot(), scene.estimated(), &gains, x, c).ok()
    };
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
        crate::for_any_scene!(&draw.scenes[law], scene => self.run_scene_law(draw, law, scene, stop))
    }

    /// [`SweepPlan::run_law`] on the typed scene.
    pub(super) fn run_scene_law<R: SceneRobot<D>, const D: usize>(
        &self,
        draw: &Draw,
        law: usize,
        scene: &Prepared<R, D>,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Option<Outcome> {
        let start = Instant::now();
        let mut sink = OutcomeSink::<D>::new((self.tolerance, self.angle_tolerance), stop);
        let end = self.run_scene(scene, &mut sink);
        self.outcome(
            draw,
            law,
            scene,
            (&sink, end),
            start.elapsed().as_secs_f64(),
        )
    }

    /// The row of a run of law `law` on `draw` that streamed into `sink` and ended as `end`
    /// (`None` when interrupted), `wall_s` its wall time.
    pub(super) fn outcome<R: SceneRobot<D>, const D: usize>(
        &self,
        draw: &Draw,
        law: usize,
        scene: &Prepared<R, D>,
        (sink, end): (&OutcomeSink<D>, Result<RunOutcome<()>, String>),
        wall_s: f64,
    ) -> Option<Outcome> {
        let (saturation, fault) = match end {
            Ok(end) => match end.stop {
                Stop::Interrupted { .. } => return None,
                Stop::Fault(f) => (end.saturation, Some((f.kind(), f.time()))),
                _ => (end.saturation, None),
            },
            // Prepared::new built both models already: a failure here is this run's own.
            Err(_) => (Default::default(), Some(("setup", 0.0))),
        };
        let (at_xd, worst) = theorem4(scene, &sink.positions);
        let settled = fault.is_none() && sink.inside();
        Some(Outcome {
            id: draw.id,
            law: self.laws[law].0.clone(),
            rejected_draws: draw.rejected,
            values: draw.values.clone(),
            x0: scene.x0().iter().copied().collect(),
            x_d: scene.target().points()[0].1.iter().copied().collect(),
            settled,
            settle_time: settled
                .then(|| sink.last_outside.map_or(0.0, |t| t + self.record_dt(scene))),
            final_error: sink.final_error,
            max_error: sink.max_error,
            final_angle_error: sink.angle.map(|a| a.0),
            max_angle_error: sink.angle.map(|a| a.1),
            peak_torque: sink.peak_torque,
            saturated_share: saturation.saturated_samples as f64 / saturation.samples.max(1) as f64,
            fault_time: fault.map(|f| f.1),
            fault: fault.map(|f| f.0.to_string()),
            mu_bound_xd: at_xd.as_ref().map(|r| r.mu_bound),
            mu_bound_worst: worst.as_ref().map(|r| r.mu_bound),
            eq21_xd: at_xd.map(|r| r.mu_satisfies_21),
            eq21_worst: worst.map(|r| r.mu_satisfies_21),
            wall_s,
        })
    }

    /// The time between two records of a scene.
    fn record_dt<R: SceneRobot<D>, const D: usize>(&self, scene: &Prepared<R, D>) -> f64 {
        scene.record_every() as f64 * scene.scene().simulation.dt
    }

    pub(super) fn run_scene<R: SceneRobot<D>, const D: usize>(
        &self,
        scene: &Prepared<R, D>,
        sink: &mut OutcomeSink<D>,
    ) -> Result<RunOutcome<()>, String> {
        let every = scene.record_every();
        let run = |sim: &mut dyn Simulation<D>, sink: &mut OutcomeSink<D>| {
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
        let d = self.base.kind().task_dim();
        let angle = (d > 2).then_some(f64::NAN);
        self.laws
            .iter()
            .map(|(name, _)| Outcome {
                id,
                law: name.clone(),
                rejected_draws: super::draw::MAX_TRIES,
                values: vec![f64::NAN; self.vary.len()],
                x0: vec![f64::NAN; d],
                x_d: vec![f64::NAN; d],
                settled: false,
                settle_time: None,
                final_error: f64::NAN,
                max_error: f64::NAN,
                final_angle_error: angle,
                max_angle_error: angle,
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
