//! Engine against analytic model: the numbers that say whether the engine can be trusted, for
//! every kind of robot.

use crate::control::ControlLoop;
use crate::engine::{BasePose, EngineRobot};
use crate::runner::{
    AnalyticSim, EngineConfig, EngineSim, Fault, SetupError, Simulation, Stop, Trace,
};
use nalgebra::SVector;
use serde::Serialize;

/// Runs the engine (at `base`, with `config`) and the analytic model (RK4 at the same step and
/// control period) for `duration` s from `(x0, xdot0)`, each under a fresh controller from
/// `make`, both sampled every 10 ms (every step when dt exceeds that): the two traces
/// [`compare_traces`] takes. Either run's fault is the error.
pub fn run_both_models<R: EngineRobot<D>, const D: usize>(
    robot: &R,
    make: &dyn Fn() -> ControlLoop<D>,
    (x0, xdot0): (SVector<f64, D>, SVector<f64, D>),
    base: BasePose,
    config: EngineConfig,
    duration: f64,
) -> Result<(Trace<D>, Trace<D>), AgreementError> {
    let every = if config.dt >= 1e-2 {
        1
    } else {
        (1e-2 / config.dt).round() as usize
    };
    let mut engine = EngineSim::new(robot.clone(), make(), x0, xdot0, base, config)?;
    let te = finished(engine.run(duration, every)?)?;
    let mut analytic = AnalyticSim::new(
        robot.clone(),
        make(),
        x0,
        xdot0,
        config.dt,
        config.control_substeps,
    )?;
    let ta = finished(analytic.run(duration, every)?)?;
    Ok((te, ta))
}

/// The trace of a run that reached its end.
fn finished<const D: usize>(
    outcome: crate::runner::RunOutcome<Trace<D>>,
) -> Result<Trace<D>, AgreementError> {
    match outcome.stop {
        Stop::Finished => Ok(outcome.trace),
        Stop::Fault(f) => Err(AgreementError::Fault(f)),
        Stop::Interrupted { t } => Err(AgreementError::Interrupted { t }),
    }
}

/// Why two models could not be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AgreementError {
    /// A run could not be set up.
    #[error("{0}")]
    Setup(#[from] SetupError),
    /// A run stopped on a fault.
    #[error("{0}")]
    Fault(#[from] Fault),
    /// A run was asked to stop.
    #[error("t = {t:.4} s: interrupted")]
    Interrupted {
        /// Time reached, s.
        t: f64,
    },
}

/// Differences between two runs sampled at the same times.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    /// Largest `|X_engine - X_analytic|` of the position (a platform's origin), m.
    pub max_dx_m: f64,
    /// RMS of `|dX|`, m.
    pub rms_dx_m: f64,
    /// Largest difference of a platform's orientation, rad (none for a point robot).
    pub max_dpsi_rad: Option<f64>,
    /// Largest joint-angle difference, rad.
    pub max_dq_rad: f64,
    /// Largest active-torque difference, N m.
    pub max_dtau_nm: f64,
    /// Largest loop-closure gap of the engine run, m.
    pub max_loop_gap_m: f64,
    /// Number of compared samples.
    pub samples: usize,
}

/// Compares two traces sample by sample, over the samples recorded at the same times (within
/// 1e-9 s) from the start; they stop being compared where the times part.
pub fn compare_traces<const D: usize>(engine: &Trace<D>, analytic: &Trace<D>) -> Agreement {
    let n = engine
        .samples
        .iter()
        .zip(&analytic.samples)
        .take_while(|(e, a)| (e.t - a.t).abs() < 1e-9)
        .count();
    let (mut max_dx, mut sum2, mut max_dq, mut max_dtau, mut gap) =
        (0.0f64, 0.0, 0.0f64, 0.0f64, 0.0f64);
    let mut max_dpsi = (D > 2).then_some(0.0f64);
    for (e, a) in engine.samples.iter().zip(&analytic.samples).take(n) {
        let dx = (e.x[0] - a.x[0]).hypot(e.x[1] - a.x[1]);
        max_dx = max_dx.max(dx);
        sum2 += dx * dx;
        if let Some(m) = max_dpsi.as_mut() {
            *m = m.max((e.x[D - 1] - a.x[D - 1]).abs());
        }
        for (qe, qa) in e.q.iter().zip(&a.q) {
            max_dq = max_dq.max((qe - qa).abs());
        }
        for (te, ta) in e.tau.iter().zip(&a.tau) {
            max_dtau = max_dtau.max((te - ta).abs());
        }
        gap = gap.max(e.loop_gap.unwrap_or(0.0));
    }
    Agreement {
        max_dx_m: max_dx,
        rms_dx_m: if n > 0 { (sum2 / n as f64).sqrt() } else { 0.0 },
        max_dpsi_rad: max_dpsi,
        max_dq_rad: max_dq,
        max_dtau_nm: max_dtau,
        max_loop_gap_m: gap,
        samples: n,
    }
}
