//! The engine against the analytic model on one scene, from the same state under the same law:
//! what `parallel-npd compare` reports, for any front end.

use super::robots::SceneRobot;
use super::{Prepared, SceneError};
#[cfg(feature = "rerun")]
use crate::robot::Mechanism;
use crate::runner::{Fault, ModelKind, Observer, RunOutcome, Stop, Trace};
use crate::verify::{Agreement, compare_traces};

/// Both runs of a scene and how they agree.
#[derive(Debug, Clone)]
pub struct Comparison<const D: usize = 2> {
    /// The engine's run.
    pub engine: RunOutcome<Trace<D>>,
    /// The analytic model's run over the time the engine reached (none when the engine run
    /// was interrupted or stopped within its first step).
    pub analytic: Option<RunOutcome<Trace<D>>>,
    /// Their differences at the samples both recorded.
    pub agreement: Agreement,
}

impl<R: SceneRobot<D>, const D: usize> Prepared<R, D> {
    /// Runs the engine, then the analytic model over the time the engine reached, and compares
    /// them sample by sample. A fault ends a run early and shows in its outcome; an `observer`
    /// stop ends the comparison where it is.
    pub fn compare(
        &self,
        duration: f64,
        observer: &dyn Observer,
    ) -> Result<Comparison<D>, SceneError> {
        self.check_duration(duration)?;
        let engine = self.run_observed(ModelKind::Engine, duration, observer)?;
        let reached = engine.trace.samples.last().map_or(0.0, |s| s.t);
        let analytic = match engine.stop {
            Stop::Interrupted { .. } => None,
            // Stopped within its first step: nothing to compare over.
            _ if reached < self.scene().simulation.dt => None,
            _ => Some(self.run_observed(ModelKind::Analytic, reached.min(duration), observer)?),
        };
        let empty = Trace::new(ModelKind::Analytic);
        let ta = analytic.as_ref().map_or(&empty, |a| &a.trace);
        let agreement = compare_traces(&engine.trace, ta);
        Ok(Comparison {
            engine,
            analytic,
            agreement,
        })
    }
}

/// What a comparison says of the models against an allowed distance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Every sample compared, within the distance.
    Agree,
    /// Some sample compared is farther apart than the distance (however far the runs got).
    Disagree,
    /// Within the distance where compared, but not every sample was: the comparison was
    /// interrupted, or no sample was reached by both runs.
    Incomplete,
}

impl Verdict {
    /// `agree`, `disagree` or `incomplete`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Agree => "agree",
            Verdict::Disagree => "disagree",
            Verdict::Incomplete => "incomplete",
        }
    }
}

impl<const D: usize> Comparison<D> {
    /// The verdict against `max_dx` m of `|X_engine - X_analytic|`.
    pub fn verdict(&self, max_dx: f64) -> Verdict {
        if self.agreement.max_dx_m > max_dx {
            Verdict::Disagree
        } else if self.agreement.samples == 0 || self.interrupted() {
            Verdict::Incomplete
        } else {
            Verdict::Agree
        }
    }

    /// The time both runs reached, s: what was compared.
    pub fn compared_s(&self) -> f64 {
        let end = |t: &Trace<D>| t.samples.last().map_or(0.0, |s| s.t);
        self.analytic
            .as_ref()
            .map_or(0.0, |a| end(&a.trace).min(end(&self.engine.trace)))
    }

    /// Whether either run was asked to stop.
    pub fn interrupted(&self) -> bool {
        self.engine.stop.is_interrupted()
            || self
                .analytic
                .as_ref()
                .is_some_and(|a| a.stop.is_interrupted())
    }

    /// The first fault of either run.
    pub fn fault(&self) -> Option<&Fault> {
        self.engine
            .fault()
            .or_else(|| self.analytic.as_ref().and_then(|a| a.fault()))
    }

    /// The agreement as JSON (`max_dx_m`, `rms_dx_m`, `max_dq_rad`, `max_dtau_nm`,
    /// `max_loop_gap_m`, `samples`) with `interrupted`, `compared_s` and `failure`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(&self.agreement).unwrap_or_default();
        v["interrupted"] = serde_json::Value::Bool(self.interrupted());
        v["compared_s"] = serde_json::json!(self.compared_s());
        v["failure"] = match self.fault() {
            Some(f) => serde_json::Value::String(f.to_string()),
            None => serde_json::Value::Null,
        };
        v
    }

    /// Both runs and `X_engine - X_analytic` at their common times in one recording, laid out
    /// for comparison (`plots/difference/{x,y,norm}`).
    #[cfg(feature = "rerun")]
    pub fn record<R: Mechanism<D>>(
        &self,
        target: &crate::record::RecordingTarget,
        robot: &R,
    ) -> Result<(), crate::record::RecordError> {
        use crate::record::{RecordingTarget, RerunStream};
        if let RecordingTarget::File(f) = target
            && let Some(dir) = f.parent().filter(|d| !d.as_os_str().is_empty())
        {
            let what = format!("cannot create output directory {}", dir.display());
            crate::record::create_output_dir(dir, &what)?;
        }
        let mut r = RerunStream::open_comparison(target, robot)?;
        let te = &self.engine.trace;
        let empty = Trace::new(ModelKind::Analytic);
        let ta = self.analytic.as_ref().map_or(&empty, |a| &a.trace);
        for trace in [te, ta] {
            r.begin(trace.model, trace.samples.len());
            trace.samples.iter().try_for_each(|s| r.log(s))?;
            r.flush()?;
        }
        for (e, a) in te.samples.iter().zip(&ta.samples) {
            if (e.t - a.t).abs() < 1e-9 {
                r.difference(e.t, [e.x[0] - a.x[0], e.x[1] - a.x[1]])?;
            }
        }
        r.flush()
    }
}
