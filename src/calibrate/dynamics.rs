//! Dynamic identification: eq. (8) is linear in the dynamic parameters, `Y(X, X', X', X'')
//! theta + D(q') d = S^T tau` ([`crate::model::Regressor`]: each branch's five
//! `(alpha, beta, delta, gamma_1, gamma_2)` and the end effector's; `D` the viscous damping's
//! two columns, `W^T (theta', 0)` and `W^T (0, phi')`). Stacked over samples, the columns
//! that depend on others are found by column-pivoted QR: the rest are the base parameters, each
//! absorbing the combinations named; least squares fits them, weighted per task coordinate by
//! the inverse residual deviation of an ordinary fit (two steps), with standard errors and the
//! torque residual on held-out samples; the result is checked for physical consistency.

use super::CalibrationError;
use super::fit::{condition, pivot_order, standard_errors};
use crate::model::Regressor;
use crate::robot::{BranchMotion, MAX_BRANCHES, Mechanism, RobotKind};
use nalgebra::{DMatrix, DVector, SVector};

/// One sample of a log: the task coordinates, their first and second derivatives, and the
/// actuated joints' torques.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicSample<const D: usize> {
    /// `X`.
    pub x: SVector<f64, D>,
    /// `X'`.
    pub xdot: SVector<f64, D>,
    /// `X''`.
    pub xddot: SVector<f64, D>,
    /// `tau_a`, N m, one per actuated joint.
    pub tau: Vec<f64>,
}

/// One identified base parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BaseEstimate {
    /// The parameter it is named after (`branches[0].alpha`, `damping.active`).
    pub name: String,
    /// What it stands for: itself plus the dependent parameters it absorbs, `(name, weight)`.
    pub absorbs: Vec<(String, f64)>,
    /// Its value in the nominal description.
    pub nominal: f64,
    /// The fitted value.
    pub value: f64,
    /// Its standard error.
    pub std_error: f64,
}

/// What a dynamic identification found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DynamicIdentification {
    /// The base parameters.
    pub base: Vec<BaseEstimate>,
    /// Parameters that enter only through base parameters.
    pub dependent: Vec<String>,
    /// All parameters, and the rank.
    pub parameters: usize,
    /// The rank of the stacked regressor.
    pub rank: usize,
    /// Condition number of the column-normalised regressor over the base parameters.
    pub condition: f64,
    /// RMS of `S^T tau - Y theta` on the fitted samples, N (N m for a platform's moment).
    pub train_rms: f64,
    /// The same on held-out samples, when given.
    pub held_out_rms: Option<f64>,
    /// What the fitted values break of physical consistency (empty when nothing).
    pub inconsistent: Vec<String>,
}

/// The parameters' names, in the regressor's order, then the damping's two.
pub fn parameter_names<R: Mechanism<D>, const D: usize>(robot: &R) -> Vec<String> {
    let mut names = Vec::new();
    for i in 0..robot.n() {
        for p in ["alpha", "beta", "delta", "gamma_1", "gamma_2"] {
            names.push(format!("branches[{i}].{p}"));
        }
    }
    let end: &[&str] = match R::KIND {
        RobotKind::Platform => &[
            "platform.mass",
            "platform.mass_com.x",
            "platform.mass_com.y",
            "platform.inertia_origin",
        ],
        _ => &["payload.mass"],
    };
    names.extend(end.iter().map(|s| s.to_string()));
    names.extend(["damping.active".to_string(), "damping.passive".to_string()]);
    names
}

/// `robot`'s nominal parameters in the order of [`parameter_names`].
fn nominal<R: Mechanism<D>, const D: usize>(robot: &R) -> Vec<f64> {
    let mut v = crate::model::DynamicParameters::of(robot)
        .as_slice()
        .to_vec();
    let d = robot.damping();
    v.extend([d.active, d.passive]);
    v
}

/// The stacked regressor (D rows per sample) and `S^T tau`.
pub(crate) fn stacked<R: Mechanism<D>, const D: usize>(
    robot: &R,
    data: &[DynamicSample<D>],
) -> Result<(DMatrix<f64>, DVector<f64>), CalibrationError> {
    let cols = crate::model::parameter_count(robot) + 2;
    let mut y = DMatrix::zeros(D * data.len(), cols);
    let mut f = DVector::zeros(D * data.len());
    let mut motions = [BranchMotion::<D>::default(); MAX_BRANCHES];
    let n = robot.n();
    for (k, s) in data.iter().enumerate() {
        if s.tau.len() != n {
            return Err(CalibrationError::Candidates(format!(
                "sample {}: {} torques for {n} actuators",
                k + 1,
                s.tau.len()
            )));
        }
        sample_rows(
            robot,
            (&s.x, &s.xdot, &s.xddot),
            &mut motions,
            &mut y,
            D * k,
        )
        .map_err(|e| CalibrationError::Candidates(format!("sample {}: {e}", k + 1)))?;
        let mut st_tau = SVector::<f64, D>::zeros();
        for (mo, t) in motions[..n].iter().zip(&s.tau) {
            st_tau += *t * mo.w.row(0).transpose();
        }
        f.rows_mut(D * k, D).copy_from(&st_tau);
    }
    Ok((y, f))
}

/// One sample's `D` rows of the regressor with the damping's two columns, into `y` from row
/// `row`; `motions` left holding the branches' motions there.
pub(crate) fn sample_rows<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (x, xdot, xddot): (&SVector<f64, D>, &SVector<f64, D>, &SVector<f64, D>),
    motions: &mut [BranchMotion<D>; MAX_BRANCHES],
    y: &mut DMatrix<f64>,
    row: usize,
) -> Result<(), crate::robot::ModelError> {
    let n = robot.n();
    let cols = y.ncols();
    robot.motions(x, xdot, &mut motions[..n])?;
    let reg = Regressor::at(robot, (x, xdot), &motions[..n], (xdot, xddot));
    let mut active = SVector::<f64, D>::zeros();
    let mut passive = SVector::<f64, D>::zeros();
    for mo in &motions[..n] {
        let wt = mo.w.transpose();
        active += wt * nalgebra::Vector2::new(mo.theta_dot, 0.0);
        passive += wt * nalgebra::Vector2::new(0.0, mo.phi_dot);
    }
    for r in 0..D {
        for (c, col) in reg.columns().iter().enumerate() {
            y[(row + r, c)] = col[r];
        }
        y[(row + r, cols - 2)] = active[r];
        y[(row + r, cols - 1)] = passive[r];
    }
    Ok(())
}

/// Identifies `robot`'s base dynamic parameters (its kinematics taken as known) from `data`;
/// `held_out` samples, when given, are only predicted.
pub fn identify_dynamics<R: Mechanism<D>, const D: usize>(
    robot: &R,
    data: &[DynamicSample<D>],
    held_out: Option<&[DynamicSample<D>]>,
) -> Result<DynamicIdentification, CalibrationError> {
    let names = parameter_names(robot);
    if data.is_empty() {
        return Err(CalibrationError::TooFewPoses {
            poses: 0,
            residuals: 0,
            parameters: names.len(),
        });
    }
    let (y, f) = stacked(robot, data)?;
    let normed = unit_columns(&y);
    let (base, dep) = base_columns(&normed);
    if y.nrows() <= base.len() {
        return Err(CalibrationError::TooFewPoses {
            poses: data.len(),
            residuals: y.nrows(),
            parameters: base.len(),
        });
    }
    let yb = y.select_columns(&base);
    let fit = weighted_fit::<D>(&yb, &f)?;
    let estimates = named_estimates(robot, &names, (&y, &yb), (&base, &dep), &fit);
    let held_out_rms = match held_out {
        Some(h) => {
            let (yh, fh) = stacked(robot, h)?;
            let r = fh - yh.select_columns(&base) * &fit.theta;
            Some((r.norm_squared() / r.len() as f64).sqrt())
        }
        None => None,
    };
    Ok(DynamicIdentification {
        inconsistent: consistency(&estimates),
        base: estimates,
        dependent: dep.iter().map(|&j| names[j].clone()).collect(),
        parameters: names.len(),
        rank: base.len(),
        condition: condition(&normed.select_columns(&base)),
        train_rms: (fit.residual.norm_squared() / fit.residual.len() as f64).sqrt(),
        held_out_rms,
    })
}

/// `y` with each column scaled to unit norm (a zero column left zero).
pub(crate) fn unit_columns(y: &DMatrix<f64>) -> DMatrix<f64> {
    let mut normed = y.clone();
    for mut c in normed.column_iter_mut() {
        let n = c.norm();
        if n > 0.0 {
            c.scale_mut(1.0 / n);
        }
    }
    normed
}

/// The base columns (column-pivoted QR's first `rank`, rank at [`super::RANK_TOLERANCE`] of the
/// largest singular value) and the dependent ones, each in the model's order.
pub(crate) fn base_columns(normed: &DMatrix<f64>) -> (Vec<usize>, Vec<usize>) {
    let s = normed.singular_values();
    let rank = s
        .iter()
        .filter(|v| **v > super::RANK_TOLERANCE * s.max())
        .count();
    let mut order = pivot_order(normed);
    order[..rank].sort_unstable();
    order[rank..].sort_unstable();
    let dep = order.split_off(rank);
    (order, dep)
}

/// A weighted least-squares fit of the base parameters.
struct Fit {
    theta: DVector<f64>,
    /// `S^T tau - Y theta`, unweighted.
    residual: DVector<f64>,
    std: Vec<f64>,
}

/// The rows of `yb` and `f` weighted per task coordinate by the inverse of its residual's
/// standard deviation in the ordinary fit (a platform's moment equations are in N m, its force
/// equations in N, and their noise differs).
pub(crate) fn weighted_rows<const D: usize>(
    yb: &DMatrix<f64>,
    f: &DVector<f64>,
) -> Result<(DMatrix<f64>, DVector<f64>), CalibrationError> {
    let ordinary = f - yb * solve(yb, f)?;
    let weights = coordinate_weights::<D>(&ordinary);
    let mut ybw = yb.clone();
    let mut fw = f.clone();
    for r in 0..f.len() {
        ybw.row_mut(r).scale_mut(weights[r % D]);
        fw[r] *= weights[r % D];
    }
    Ok((ybw, fw))
}

/// The least-squares solution of `a x = b` by SVD (rank-deficient `a` allowed).
fn solve(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<DVector<f64>, CalibrationError> {
    a.clone()
        .svd(true, true)
        .solve(b, 1e-12)
        .map_err(|e| CalibrationError::Candidates(e.to_string()))
}

/// Least squares in two steps ([`weighted_rows`], then the weighted fit); standard errors from
/// the weighted residuals.
fn weighted_fit<const D: usize>(
    yb: &DMatrix<f64>,
    f: &DVector<f64>,
) -> Result<Fit, CalibrationError> {
    let (ybw, fw) = weighted_rows::<D>(yb, f)?;
    let theta = solve(&ybw, &fw)?;
    let weighted = &fw - &ybw * &theta;
    let dof = (f.len() - yb.ncols()) as f64;
    let std = standard_errors(&ybw, (weighted.norm_squared() / dof).sqrt());
    Ok(Fit {
        residual: f - yb * &theta,
        theta,
        std,
    })
}

/// The base estimates, each with the dependent parameters it absorbs (each dependent column as
/// a combination of the base ones) and its nominal value in the same combination.
fn named_estimates<R: Mechanism<D>, const D: usize>(
    robot: &R,
    names: &[String],
    (y, yb): (&DMatrix<f64>, &DMatrix<f64>),
    (base, dep): (&[usize], &[usize]),
    fit: &Fit,
) -> Vec<BaseEstimate> {
    let svd = yb.clone().svd(true, true);
    let combos: Vec<DVector<f64>> = dep
        .iter()
        .map(|&j| {
            svd.solve(&y.column(j).into_owned(), 1e-12)
                .unwrap_or_else(|_| DVector::zeros(base.len()))
        })
        .collect();
    let nom = nominal(robot);
    base.iter()
        .enumerate()
        .map(|(k, &b)| {
            let mut absorbs = vec![(names[b].clone(), 1.0)];
            let mut nominal = nom[b];
            for (c, &j) in combos.iter().zip(dep) {
                if c[k].abs() > 1e-9 {
                    absorbs.push((names[j].clone(), c[k]));
                    nominal += c[k] * nom[j];
                }
            }
            BaseEstimate {
                name: names[b].clone(),
                absorbs,
                nominal,
                value: fit.theta[k],
                std_error: fit.std[k],
            }
        })
        .collect()
}

/// One weight per task coordinate: the inverse RMS of its equations' residuals (1 where a
/// coordinate's residuals vanish).
fn coordinate_weights<const D: usize>(residual: &DVector<f64>) -> [f64; D] {
    let mut w = [1.0; D];
    for (c, wc) in w.iter_mut().enumerate() {
        let (sum, count) = residual
            .iter()
            .skip(c)
            .step_by(D)
            .fold((0.0, 0usize), |(s, n), r| (s + r * r, n + 1));
        let rms = (sum / count.max(1) as f64).sqrt();
        if rms > 0.0 && rms.is_finite() {
            *wc = 1.0 / rms;
        }
    }
    w
}

/// The physical consistency the base parameters can show on their own: a link's `delta =
/// m2 b_c^2 + I2`, `alpha - delta` and a payload's or platform's mass are not negative, nor
/// is the damping (where the parameter is base and absorbs nothing).
fn consistency(base: &[BaseEstimate]) -> Vec<String> {
    base.iter()
        .filter(|e| e.absorbs.len() == 1)
        .filter(|e| {
            ["delta", "mass", "damping", "inertia_origin"]
                .iter()
                .any(|k| e.name.ends_with(k) || e.name.starts_with(k))
        })
        .filter(|e| e.value < -2.0 * e.std_error)
        .map(|e| {
            format!(
                "{} = {:.3e} is negative (std error {:.1e})",
                e.name, e.value, e.std_error
            )
        })
        .collect()
}

/// What a log's torque at a sample time stands for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogTorque {
    /// A command held over the step that ends at its row's time (a zero-order hold logged
    /// with the state it produced, as `run --csv` writes it): at a row's time the robot felt
    /// the mean of its torque and the next row's. Taken as sampled, the half-step lag fits as
    /// a negative damping and biases every parameter (on the shipped excitation, the median
    /// error of the base parameters goes from 0.06 % to 1 %).
    #[default]
    Held,
    /// A command held from its row's time to the next (logged when sent): the mean of the
    /// previous row's torque and its own.
    HeldFrom,
    /// The torque measured at that instant (a torque sensor).
    Sampled,
}

impl std::str::FromStr for LogTorque {
    type Err = String;
    /// `held`, `held-from` (or `held_from`, as Python spells it) or `sampled`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.replace('_', "-").as_str() {
            "held" => Ok(LogTorque::Held),
            "held-from" => Ok(LogTorque::HeldFrom),
            "sampled" => Ok(LogTorque::Sampled),
            _ => Err(format!(
                "`{s}` is not a torque alignment: expected `held`, `held-from` or `sampled`"
            )),
        }
    }
}

/// A log of a run: evenly sampled task coordinates and actuator torques (the engine's rows of a
/// `run --csv` file, or a real robot's log in its columns).
#[derive(Debug, Clone, PartialEq)]
pub struct Log<const D: usize> {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Task coordinates.
    pub x: Vec<SVector<f64, D>>,
    /// Torques, N m, one per actuator.
    pub tau: Vec<Vec<f64>>,
}

impl<const D: usize> Log<D> {
    /// A log read from CSV with the columns `t`, the task coordinates (`x`, `y`[, `psi`]) and
    /// `tau_1..tau_n` among others; with a `model` column, only its `engine` rows (or else its
    /// first model's). Refused by row and column.
    pub fn from_csv(text: &str, n: usize) -> Result<Self, super::DataError> {
        use super::DataError;
        let (header, lines) = super::measurement::header_and_rows(text)?;
        let kind = super::measurement::kind_of_dimension::<D>();
        let mut wanted: Vec<String> = vec!["t".into()];
        wanted.extend(kind.coordinates().iter().map(|(c, _)| c.to_string()));
        wanted.extend((1..=n).map(|i| format!("tau_{i}")));
        let index: Vec<usize> = wanted
            .iter()
            .map(|w| {
                header.iter().position(|h| h == w).ok_or_else(|| {
                    DataError::new(
                        None,
                        w,
                        format!("no such column (the header is `{}`)", header.join(",")),
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        let model = header.iter().position(|h| *h == "model");
        let mut log = Self {
            t: vec![],
            x: vec![],
            tau: vec![],
        };
        let mut kept_model: Option<String> = None;
        for (k, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if let Some(m) = model.and_then(|m| cells.get(m)) {
                let keep = kept_model.get_or_insert_with(|| m.to_string());
                if m != keep && *m != "engine" {
                    continue;
                }
                if *m == "engine" && keep != "engine" {
                    *keep = "engine".into();
                    log = Self {
                        t: vec![],
                        x: vec![],
                        tau: vec![],
                    };
                }
            }
            let value = |i: usize, name: &str| -> Result<f64, DataError> {
                let cell = cells.get(i).copied().unwrap_or("");
                cell.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        DataError::new(
                            Some(k + 1),
                            name,
                            format!("`{cell}` is not a finite number"),
                        )
                    })
            };
            let v: Vec<f64> = index
                .iter()
                .zip(&wanted)
                .map(|(i, w)| value(*i, w))
                .collect::<Result<_, _>>()?;
            log.t.push(v[0]);
            log.x.push(SVector::from_column_slice(&v[1..=D]));
            log.tau.push(v[D + 1..].to_vec());
        }
        Ok(log)
    }

    /// The samples of eq. (8): velocities and accelerations by [`super::derivatives`] over
    /// windows of `2k + 1` samples, the torques of the window's centre as `torque` says they
    /// were applied. The log must be evenly sampled (within 1e-6 of its first step).
    pub fn samples(
        &self,
        k: usize,
        torque: LogTorque,
    ) -> Result<Vec<DynamicSample<D>>, super::DataError> {
        use super::DataError;
        if k == 0 {
            return Err(DataError::new(
                None,
                "window",
                "at least 1 sample on each side (a window of 3)",
            ));
        }
        if self.t.len() < 2 * k + 2 {
            return Err(DataError::new(
                None,
                "rows",
                format!(
                    "{} samples; a window of {} needs more",
                    self.t.len(),
                    2 * k + 1
                ),
            ));
        }
        let dt = self.t[1] - self.t[0];
        if let Some(i) = self
            .t
            .windows(2)
            .position(|w| ((w[1] - w[0]) - dt).abs() > 1e-6 * dt.abs().max(1e-9) + 1e-9)
        {
            return Err(DataError::new(
                Some(i + 2),
                "t",
                format!(
                    "not evenly sampled: step {} s after {dt} s",
                    self.t[i + 1] - self.t[i]
                ),
            ));
        }
        if dt <= 0.0 {
            return Err(DataError::new(Some(2), "t", "times must increase"));
        }
        let d = super::derivatives::differentiate(&self.x, dt, k);
        Ok(d.into_iter()
            .enumerate()
            .map(|(j, [x, xdot, xddot])| DynamicSample {
                x,
                xdot,
                xddot,
                tau: self.torque_at(k + j, torque),
            })
            .collect())
    }

    /// The torque the robot felt at sample `c` (`1 <= c < len - 1`).
    fn torque_at(&self, c: usize, torque: LogTorque) -> Vec<f64> {
        let mean = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| 0.5 * (a + b)).collect();
        match torque {
            LogTorque::Sampled => self.tau[c].clone(),
            LogTorque::Held => mean(&self.tau[c], &self.tau[c + 1]),
            LogTorque::HeldFrom => mean(&self.tau[c - 1], &self.tau[c]),
        }
    }
}
