//! The nonlinear least-squares step, handed to the `levenberg-marquardt` crate (a port of
//! MINPACK's `lmder`, tested against it to the last bit, with NaN handling): chosen over a
//! hand-written Gauss-Newton for MINPACK's trust region and scaling, which hold on the
//! ill-conditioned problems calibration meets. The crate is written on nalgebra 0.34, so the
//! residuals and Jacobian cross over as that version's matrices.

use super::kinematic::{Geometry, Parameter, residuals_and_jacobian};
use super::measurement::Measurement;
use crate::robot::Mechanism;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::{DMatrix as LmMatrix, DVector as LmVector, Dyn, Owned};

/// The weighted loop residuals over the free parameters.
struct Problem<'a, R, const D: usize> {
    robot: &'a R,
    data: &'a [Measurement<D>],
    weights: &'a [f64],
    free: &'a [Parameter],
    geometry: Geometry,
}

impl<R: Mechanism<D>, const D: usize> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, R, D> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &LmVector<f64>) {
        for (p, v) in self.free.iter().zip(x.iter()) {
            self.geometry.set(*p, *v);
        }
    }

    fn params(&self) -> LmVector<f64> {
        LmVector::from_iterator(
            self.free.len(),
            self.free.iter().map(|p| self.geometry.get(*p)),
        )
    }

    fn residuals(&self) -> Option<LmVector<f64>> {
        let (r, _) = residuals_and_jacobian(self.robot, &self.geometry, self.data, &[]);
        let rows = r.len();
        let r = r.iter().zip(self.weights).map(|(r, w)| r * w);
        Some(LmVector::from_iterator(rows, r))
    }

    fn jacobian(&self) -> Option<LmMatrix<f64>> {
        let (_, j) = residuals_and_jacobian(self.robot, &self.geometry, self.data, self.free);
        let mut out = LmMatrix::zeros(j.nrows(), j.ncols());
        for ((row, col), v) in j
            .iter()
            .enumerate()
            .map(|(k, v)| ((k % j.nrows(), k / j.nrows()), v))
        {
            out[(row, col)] = v * self.weights[row];
        }
        Some(out)
    }
}

/// What the minimisation did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Minimisation {
    /// Why it stopped, in MINPACK's terms.
    pub termination: String,
    /// Whether that counts as converged.
    pub converged: bool,
    /// Residual evaluations.
    pub evaluations: usize,
}

/// `start` with its `free` parameters fitted to `data` (residuals weighted by `weights`).
pub(crate) fn minimise<R: Mechanism<D>, const D: usize>(
    robot: &R,
    data: &[Measurement<D>],
    weights: &[f64],
    free: &[Parameter],
    start: Geometry,
) -> (Geometry, Minimisation) {
    let problem = Problem {
        robot,
        data,
        weights,
        free,
        geometry: start,
    };
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(problem);
    let converged = report.termination.was_successful();
    (
        problem.geometry,
        Minimisation {
            termination: format!("{:?}", report.termination),
            converged,
            evaluations: report.number_of_evaluations,
        },
    )
}
