//! The engine's convergence over the physics step: run engine and analytic model from the same
//! state under the same controller at several steps and fit the order at which the error falls.
//! rapier integrates with symplectic Euler, so the expected order is one; in f32 (the default
//! build) rounding hides it below about 1 ms, so run the study with the `f64` feature.

use super::{AgreementError, compare_traces, run_both_models};
use crate::control::ControlLoop;
use crate::engine::{BasePose, EngineRobot};
use crate::runner::EngineConfig;
use nalgebra::SVector;
use serde::Serialize;

/// The agreement at one physics step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergencePoint {
    /// Physics step (and RK4 step of the analytic model), s.
    pub dt: f64,
    /// Largest `|X_engine - X_analytic|` over the run, m.
    pub max_dx_m: f64,
    /// Largest loop-closure gap of the engine, m.
    pub max_loop_gap_m: f64,
}

/// The points of a study and the fitted order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergenceStudy {
    /// One point per step, in the order given.
    pub points: Vec<ConvergencePoint>,
    /// Least-squares slope of `log max_dx` against `log dt`.
    pub observed_order: f64,
    /// Whether the engine runs in double precision (the `f64` feature).
    pub engine_f64: bool,
}

/// Runs the study: for every `dt`, `duration` s of both models from `(x0, xdot0)`, each with a
/// fresh controller from `make`, sampled every 10 ms. The analytic model uses the same `dt`
/// (its RK4 error is orders of magnitude below the engine's).
pub fn convergence_study<R: EngineRobot<D>, const D: usize>(
    robot: &R,
    make: &dyn Fn() -> ControlLoop<D>,
    state: (SVector<f64, D>, SVector<f64, D>),
    dts: &[f64],
    solver_iterations: usize,
    duration: f64,
) -> Result<ConvergenceStudy, AgreementError> {
    let mut points = Vec::with_capacity(dts.len());
    for &dt in dts {
        let config = EngineConfig {
            dt,
            solver_iterations,
            control_substeps: 1,
            ..Default::default()
        };
        let (te, ta) = run_both_models(robot, make, state, BasePose::default(), config, duration)?;
        let a = compare_traces(&te, &ta);
        points.push(ConvergencePoint {
            dt,
            max_dx_m: a.max_dx_m,
            max_loop_gap_m: a.max_loop_gap_m,
        });
    }
    let observed_order = log_log_slope(
        &points
            .iter()
            .map(|p| (p.dt, p.max_dx_m))
            .collect::<Vec<_>>(),
    );
    Ok(ConvergenceStudy {
        points,
        observed_order,
        engine_f64: cfg!(feature = "f64"),
    })
}

/// Least-squares slope of `log y` against `log x` (NaN with fewer than two points).
pub fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::log_log_slope;

    #[test]
    fn slope_of_a_power_law() {
        let pts: Vec<_> = [1e-3, 5e-4, 2e-4, 1e-4]
            .iter()
            .map(|&h: &f64| (h, 3.0 * h.powi(2)))
            .collect();
        assert!((log_log_slope(&pts) - 2.0).abs() < 1e-12);
    }
}
