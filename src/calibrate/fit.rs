//! The calibration: which parameters the data determine, the fit, its uncertainty, and its
//! error on poses it did not see.

use super::kinematic::{Geometry, Parameter, pose_residuals, residuals_and_jacobian};
use super::measurement::MeasurementSet;
use super::observability::Observability;
use super::{CalibrationError, Noise};
use crate::robot::Mechanism;
use nalgebra::{DMatrix, DVector};

/// Singular values of the column-normalised Jacobian below this fraction of the largest are
/// directions the data do not determine.
pub const RANK_TOLERANCE: f64 = 1e-8;

/// One estimated parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// The parameter.
    #[serde(skip)]
    pub parameter: Parameter,
    /// The parameter's name (`branches[0].a`).
    pub name: String,
    /// Its unit.
    pub unit: &'static str,
    /// The value the fit started from (the nominal description's).
    pub nominal: f64,
    /// The fitted value.
    pub value: f64,
    /// Its standard error, from `s^2 (J^T J)^-1` with `s^2` the weighted residuals' variance.
    pub std_error: f64,
}

impl Estimate {
    /// The 95 % confidence interval (normal approximation, +-1.96 standard errors).
    pub fn interval_95(&self) -> (f64, f64) {
        (
            self.value - 1.96 * self.std_error,
            self.value + 1.96 * self.std_error,
        )
    }
}

/// A direction in parameter space the data leave undetermined, with the parameters in it
/// (weights of the unit null vector above 0.05, largest first).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Undetermined {
    /// `(parameter name, weight)`.
    pub combination: Vec<(String, f64)>,
}

/// What a calibration found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// The calibrated geometry (parameters the data do not determine at their nominal value).
    #[serde(skip)]
    pub geometry: Geometry,
    /// Every fitted parameter.
    pub estimates: Vec<Estimate>,
    /// The parameters held at their nominal value, because the data cannot determine them.
    pub fixed: Vec<String>,
    /// The undetermined directions that made them so.
    pub undetermined: Vec<Undetermined>,
    /// Parameters in the model, and the rank of the identification Jacobian.
    pub parameters: usize,
    /// The rank.
    pub rank: usize,
    /// Condition number of the column-normalised Jacobian over the fitted parameters.
    pub condition: f64,
    /// RMS loop residual on the fitted poses before (nominal) and after, m.
    pub train_rms_m: (f64, f64),
    /// RMS loop residual on the held-out poses before and after, m (when there are any).
    pub held_out_rms_m: Option<(f64, f64)>,
    /// The weighted residuals' standard deviation `s` (about 1 when the noise given is right).
    pub residual_scale: f64,
    /// The observability indices of the fitted poses.
    pub observability: Observability,
    /// How the minimisation ended.
    pub minimisation: super::lm::Minimisation,
}

/// Each residual's weight: one over its predicted standard deviation from the sensors' noise
/// (all ones when no noise is given).
pub(crate) fn weights<R: Mechanism<D>, const D: usize>(
    robot: &R,
    g: &Geometry,
    data: &MeasurementSet<D>,
    noise: &Noise,
) -> Vec<f64> {
    let mut w = Vec::with_capacity(data.residual_count());
    for m in data.rows() {
        for (i, b) in pose_residuals(robot, g, m) {
            let camera: f64 = super::kinematic::x_gradient(robot, g, i, &m.x, &b.u)
                .iter()
                .enumerate()
                .map(|(k, d)| (d * noise.of_coordinate(k)).powi(2))
                .sum();
            let var =
                camera + (b.d_theta * noise.encoder).powi(2) + (b.d_phi * noise.elbow).powi(2);
            w.push(if var > 0.0 { 1.0 / var.sqrt() } else { 1.0 });
        }
    }
    w
}

/// The Jacobian with each row weighted and each column scaled to unit norm.
pub(crate) fn normalised(j: &DMatrix<f64>, w: &[f64]) -> DMatrix<f64> {
    let mut out = j.clone();
    for (r, wr) in w.iter().enumerate() {
        out.row_mut(r).scale_mut(*wr);
    }
    for mut c in out.column_iter_mut() {
        let n = c.norm();
        if n > 0.0 {
            c.scale_mut(1.0 / n);
        }
    }
    out
}

/// Which parameters the data determine (column-pivoted QR of the normalised Jacobian: the
/// first `rank` pivots), and the undetermined directions (its null space, by SVD).
pub(crate) fn identifiable(
    j: &DMatrix<f64>,
    params: &[Parameter],
) -> (Vec<Parameter>, Vec<Parameter>, Vec<Undetermined>) {
    let svd = j.clone().svd(false, true);
    let s_max = svd.singular_values.max();
    let rank = svd
        .singular_values
        .iter()
        .filter(|s| **s > RANK_TOLERANCE * s_max)
        .count();
    let mut undetermined = Vec::new();
    if let Some(v_t) = &svd.v_t {
        for (k, s) in svd.singular_values.iter().enumerate() {
            if *s <= RANK_TOLERANCE * s_max {
                undetermined.push(combination(v_t.row(k).iter().copied(), params));
            }
        }
    }
    let mut order = pivot_order(j);
    // Reported in the model's order (branch by branch), not the order the pivoting chose.
    order[..rank].sort_unstable();
    order[rank..].sort_unstable();
    let free = order[..rank].iter().map(|&c| params[c]).collect();
    let fixed = order[rank..].iter().map(|&c| params[c]).collect();
    (free, fixed, undetermined)
}

/// The columns in the order column-pivoted QR picks them (largest remaining norm first).
pub(crate) fn pivot_order(j: &DMatrix<f64>) -> Vec<usize> {
    let mut a = j.clone();
    let mut order: Vec<usize> = (0..a.ncols()).collect();
    for k in 0..a.ncols().min(a.nrows()) {
        let best = (k..a.ncols())
            .max_by(|&x, &y| a.column(x).norm().total_cmp(&a.column(y).norm()))
            .unwrap_or(k);
        a.swap_columns(k, best);
        order.swap(k, best);
        let q = a.column(k).normalize();
        if !q.iter().all(|v| v.is_finite()) {
            break;
        }
        for c in k + 1..a.ncols() {
            let proj = q.dot(&a.column(c));
            let updated = a.column(c) - q.clone() * proj;
            a.set_column(c, &updated);
        }
        a.column_mut(k).fill(0.0);
    }
    order
}

/// A null vector as named weights.
fn combination(v: impl Iterator<Item = f64>, params: &[Parameter]) -> Undetermined {
    let mut c: Vec<(String, f64)> = v
        .zip(params)
        .filter(|(w, _)| w.abs() > 0.05)
        .map(|(w, p)| (p.name(), w))
        .collect();
    c.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    Undetermined { combination: c }
}

/// RMS of the loop residuals of `data` under `g`, m.
fn rms<R: Mechanism<D>, const D: usize>(robot: &R, g: &Geometry, data: &MeasurementSet<D>) -> f64 {
    let (r, _) = residuals_and_jacobian(robot, g, data.rows(), &[]);
    (r.norm_squared() / r.len() as f64).sqrt()
}

/// Calibrates `nominal`'s geometry (base points, link lengths, encoder offsets, a platform's
/// attachment points) from `data`, residuals weighted by `noise`; `held_out` poses, when
/// given, are only predicted. Parameters the data cannot determine stay nominal and are named.
pub fn calibrate<R: Mechanism<D>, const D: usize>(
    nominal: &R,
    data: &MeasurementSet<D>,
    noise: &Noise,
    held_out: Option<&MeasurementSet<D>>,
) -> Result<Calibration, CalibrationError> {
    check_branches(nominal, data, held_out)?;
    let noise = &noise.checked()?;
    let start = Geometry::of(nominal).measured_by(data.joints());
    let params = start.parameters();
    let w = weights(nominal, &start, data, noise);
    let (_, j0) = residuals_and_jacobian(nominal, &start, data.rows(), &params);
    let (free, fixed, undetermined) = identifiable(&normalised(&j0, &w), &params);
    if free.is_empty() {
        return Err(CalibrationError::NothingDetermined);
    }
    if data.residual_count() <= free.len() {
        return Err(CalibrationError::TooFewPoses {
            poses: data.len(),
            residuals: data.residual_count(),
            parameters: free.len(),
        });
    }
    let (geometry, minimisation) =
        super::lm::minimise(nominal, data.rows(), &w, &free, start.clone());
    let (r, j) = residuals_and_jacobian(nominal, &geometry, data.rows(), &free);
    let rw = DVector::from_iterator(r.len(), r.iter().zip(&w).map(|(r, w)| r * w));
    let mut jw = j.clone();
    for (row, wr) in w.iter().enumerate() {
        jw.row_mut(row).scale_mut(*wr);
    }
    let dof = (r.len() - free.len()) as f64;
    let scale = (rw.norm_squared() / dof).sqrt();
    let std = standard_errors(&jw, scale);
    let estimates = free
        .iter()
        .zip(std)
        .map(|(p, s)| Estimate {
            parameter: *p,
            name: p.name(),
            unit: p.unit(),
            nominal: start.get(*p),
            value: geometry.get(*p),
            std_error: s,
        })
        .collect();
    let held_out_rms_m = held_out.map(|h| (rms(nominal, &start, h), rms(nominal, &geometry, h)));
    Ok(Calibration {
        estimates,
        fixed: fixed.iter().map(Parameter::name).collect(),
        undetermined,
        parameters: params.len(),
        rank: free.len(),
        condition: condition(&normalised(&j, &w)),
        train_rms_m: (rms(nominal, &start, data), rms(nominal, &geometry, data)),
        held_out_rms_m,
        residual_scale: scale,
        observability: Observability::of(&jw),
        minimisation,
        geometry,
    })
}

/// Standard errors `s sqrt(diag((J^T J)^-1))` of a full-rank weighted Jacobian.
pub(crate) fn standard_errors(jw: &DMatrix<f64>, scale: f64) -> Vec<f64> {
    let svd = jw.clone().svd(false, true);
    let Some(v_t) = svd.v_t else {
        return vec![f64::NAN; jw.ncols()];
    };
    (0..jw.ncols())
        .map(|c| {
            let var: f64 = svd
                .singular_values
                .iter()
                .enumerate()
                .map(|(k, s)| (v_t[(k, c)] / s).powi(2))
                .sum();
            scale * var.sqrt()
        })
        .collect()
}

/// The condition number (largest over smallest singular value).
pub(crate) fn condition(j: &DMatrix<f64>) -> f64 {
    let s = j.singular_values();
    if s.is_empty() {
        return f64::NAN;
    }
    s.max() / s.min()
}

/// The data's branch count against the robot's.
fn check_branches<R: Mechanism<D>, const D: usize>(
    robot: &R,
    data: &MeasurementSet<D>,
    held_out: Option<&MeasurementSet<D>>,
) -> Result<(), CalibrationError> {
    for set in std::iter::once(data).chain(held_out) {
        if set.n() != robot.n() {
            return Err(CalibrationError::Branches {
                data: set.n(),
                robot: robot.n(),
            });
        }
    }
    Ok(())
}
