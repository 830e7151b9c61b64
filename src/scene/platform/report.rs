//! A platform scene's run on one or both models, and its numbers: the final errors, the time
//! the platform settles within the scene's tolerances for good, the engine's loop gap, the
//! agreement of the two models.

use super::PlatformPrepared;
use crate::runner::{
    ModelKind, Observer, PlatformRun, run_platform_engine_observed, run_platform_model_observed,
};
use crate::scene::{ModelChoice, SceneError};
use crate::verify::{PlatformAgreement, compare_platform_runs};
use serde::Serialize;

/// One model's numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlatformSummary {
    /// Which model.
    pub model: ModelKind,
    /// The time of the last sample, s.
    pub t_end_s: f64,
    /// `|(x~, y~)|` at the end, m.
    pub final_position_error_m: f64,
    /// `|psi~|` at the end, rad.
    pub final_angle_error_rad: f64,
    /// From when on both errors stay within the scene's tolerances (`[metrics]`), s; none if
    /// they do not at the end.
    pub settled_at_s: Option<f64>,
    /// The largest loop gap (the engine), m.
    pub max_loop_gap_m: f64,
    /// The largest torque magnitude, N m.
    pub max_torque_nm: f64,
    /// Why the run stopped early, if it did.
    pub fault: Option<String>,
}

/// One model's run and its numbers.
#[derive(Debug, Clone)]
pub struct PlatformModelReport {
    /// The numbers.
    pub summary: PlatformSummary,
    /// Every sample.
    pub run: PlatformRun,
}

/// A platform scene's run.
#[derive(Debug, Clone)]
pub struct PlatformReport {
    /// The engine first when both ran.
    pub models: Vec<PlatformModelReport>,
    /// The engine against the model, when both ran.
    pub agreement: Option<PlatformAgreement>,
    /// Whether the observer stopped it.
    pub interrupted: bool,
}

impl PlatformReport {
    /// Whether every run ended without a fault or an interruption.
    pub fn finished(&self) -> bool {
        !self.interrupted && self.models.iter().all(|m| m.run.fault.is_none())
    }

    /// The summaries and the agreement as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "models": self.models.iter().map(|m| &m.summary).collect::<Vec<_>>(),
            "agreement": self.agreement,
            "interrupted": self.interrupted,
        })
    }
}

pub(super) fn run(
    p: &PlatformPrepared,
    models: ModelChoice,
    duration: Option<f64>,
    observer: &dyn Observer,
) -> Result<PlatformReport, SceneError> {
    let settings = p.settings(duration);
    let mut out = PlatformReport {
        models: Vec::new(),
        agreement: None,
        interrupted: false,
    };
    for model in models.models() {
        let law = p.law()?;
        let run = match model {
            ModelKind::Engine => {
                run_platform_engine_observed(p.robot(), &*law, p.target(), &settings, observer)
            }
            _ => run_platform_model_observed(p.robot(), &*law, p.target(), &settings, observer),
        }
        .map_err(|e| super::field("simulation", e.to_string()))?;
        out.interrupted |= run.interrupted;
        let summary = summarize(model, &run, &p.scene().metrics);
        out.models.push(PlatformModelReport { summary, run });
        if out.interrupted {
            break;
        }
    }
    if let [a, b] = out.models.as_slice() {
        out.agreement = Some(compare_platform_runs(&a.run, &b.run));
    }
    Ok(out)
}

/// The numbers of one run against the tolerances.
pub(crate) fn summarize(
    model: ModelKind,
    run: &PlatformRun,
    metrics: &super::PlatformMetricsSpec,
) -> PlatformSummary {
    let error = |s: &crate::runner::PlatformSample| {
        let e = s.x_desired - s.x;
        (e.fixed_rows::<2>(0).norm(), e[2].abs())
    };
    let within = |s| {
        let (p, a) = error(s);
        p <= metrics.position_tolerance && a <= metrics.angle_tolerance
    };
    let last = run.samples.last();
    let (position, angle) = last.map_or((f64::NAN, f64::NAN), error);
    let outside = run.samples.iter().rposition(|s| !within(s));
    let settled_at_s = match outside {
        None => run.samples.first().map(|s| s.t),
        Some(i) => run.samples.get(i + 1).map(|s| s.t),
    };
    PlatformSummary {
        model,
        t_end_s: last.map_or(0.0, |s| s.t),
        final_position_error_m: position,
        final_angle_error_rad: angle,
        settled_at_s: if run.fault.is_some() {
            None
        } else {
            settled_at_s
        },
        max_loop_gap_m: run.samples.iter().map(|s| s.loop_gap).fold(0.0, f64::max),
        max_torque_nm: run
            .samples
            .iter()
            .flat_map(|s| s.tau.iter().map(|t| t.abs()))
            .fold(0.0, f64::max),
        fault: run.fault.as_ref().map(|f| f.to_string()),
    }
}
