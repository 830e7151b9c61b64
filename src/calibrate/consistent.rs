//! A physically consistent dynamic identification: the physical parameters themselves (each
//! link's masses, inertias and centres of mass, the payload's mass or the platform's mass,
//! centre of mass and inertia, the joints' damping) fitted to the same torque equations as
//! [`super::identify_dynamics`], masses, inertias and dampings kept non-negative by
//! construction (as squares: Traversaro, Brossette, Escande and Nori 2016 for the idea of a
//! parametrisation that is consistent everywhere). What the data cannot separate (the base
//! parameters' combinations, six physical parameters per branch behind five of eq. 8) is held
//! near the nominal description by a weak prior: one pseudo-observation per parameter with a
//! standard deviation of its nominal size. The result is a robot description a model-based law
//! can use, where the base parameters alone are not.

use super::CalibrationError;
use super::dynamics::DynamicSample;
use crate::robot::{JointDamping, Mechanism, RobotKind};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector};
use nalgebra_lm::{DMatrix as LmMatrix, DVector as LmVector, Dyn, Owned};

/// One link's dynamics: masses (kg), inertias about the centres of mass (kg m^2), the centres'
/// distances along the links (m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LinkDynamics {
    /// Mass of link 1.
    pub m1: f64,
    /// Mass of link 2.
    pub m2: f64,
    /// Inertia of link 1.
    pub i1: f64,
    /// Inertia of link 2.
    pub i2: f64,
    /// Base to link 1's centre of mass.
    pub a_c: f64,
    /// Elbow to link 2's centre of mass.
    pub b_c: f64,
}

/// One fitted physical parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PhysicalEstimate {
    /// `branches[0].m1`, `payload.mass`, `platform.com.x`, `damping.active`, ...
    pub name: String,
    /// Its nominal value.
    pub nominal: f64,
    /// The fitted value.
    pub value: f64,
}

/// What a consistent identification found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConsistentDynamics {
    /// Every physical parameter, nominal and fitted.
    pub physical: Vec<PhysicalEstimate>,
    /// The links' dynamics, branch by branch.
    pub links: Vec<LinkDynamics>,
    /// A point robot's payload mass, kg (0: none).
    pub payload_mass: Option<f64>,
    /// A platform's mass (kg), centre of mass in its frame (m) and inertia about it (kg m^2).
    pub platform: Option<(f64, [f64; 2], f64)>,
    /// The joints' viscous damping.
    pub damping: JointDamping,
    /// RMS of `S^T tau - Y theta` on the fitted samples (as the unconstrained fit's).
    pub train_rms: f64,
    /// The same on held-out samples, when given.
    pub held_out_rms: Option<f64>,
    /// Why Levenberg-Marquardt stopped, in MINPACK's terms, and whether that counts as
    /// converged.
    pub minimisation: super::Minimisation,
}

/// How a physical parameter is kept consistent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sign {
    /// Any value (a centre of mass).
    Free,
    /// Positive, fitted as `z^2` (a link's mass or inertia: never zero on a real link).
    Positive,
    /// Non-negative and often zero at the optimum (a damping, a payload's mass): fitted
    /// freely, and where it comes out negative held at zero and the rest refitted.
    Bound,
}

/// One physical parameter: its name, nominal value, sign and least prior scale (kg, kg m^2,
/// m, N m s/rad).
type Entry = (String, f64, Sign, f64);

/// Per link parameter: its name's tail, sign and least prior scale.
const LINK: [(&str, Sign, f64); 6] = [
    ("m1", Sign::Positive, 0.01),
    ("m2", Sign::Positive, 0.01),
    ("i1", Sign::Positive, 1e-5),
    ("i2", Sign::Positive, 1e-5),
    ("a_c", Sign::Free, 0.01),
    ("b_c", Sign::Free, 0.01),
];

/// The physical parameters' names, nominal values, signs and prior scales, in fitting order.
fn layout<R: Mechanism<D>, const D: usize>(robot: &R) -> Vec<Entry> {
    let mut out = Vec::new();
    for (i, b) in robot.branches().iter().enumerate() {
        let v = [b.m1, b.m2, b.i1, b.i2, b.a_c, b.b_c];
        for ((tail, positive, least), v) in LINK.iter().zip(v) {
            out.push((format!("branches[{i}].{tail}"), v, *positive, *least));
        }
    }
    let end = robot.end_effector_parameters();
    let end = end.as_slice();
    match R::KIND {
        RobotKind::Platform => {
            let m = end[0];
            let r = if m > 0.0 {
                [end[1] / m, end[2] / m]
            } else {
                [0.0; 2]
            };
            let inertia = end[3] - m * (r[0] * r[0] + r[1] * r[1]);
            out.push(("platform.mass".into(), m, Sign::Positive, 0.01));
            out.push(("platform.com.x".into(), r[0], Sign::Free, 0.01));
            out.push(("platform.com.y".into(), r[1], Sign::Free, 0.01));
            out.push((
                "platform.inertia".into(),
                inertia.max(0.0),
                Sign::Positive,
                1e-5,
            ));
        }
        _ => out.push(("payload.mass".into(), end[0], Sign::Bound, 0.01)),
    }
    let d = robot.damping();
    out.push(("damping.active".into(), d.active, Sign::Bound, 1e-3));
    out.push(("damping.passive".into(), d.passive, Sign::Bound, 1e-3));
    out
}

/// `theta` of eq. (8) and the damping's two, from the physical parameters `p`.
fn theta_of<R: Mechanism<D>, const D: usize>(robot: &R, p: &[f64]) -> DVector<f64> {
    let n = robot.n();
    let mut theta = Vec::with_capacity(5 * n + 6);
    for (i, b) in robot.branches().iter().enumerate() {
        let q = &p[6 * i..6 * i + 6];
        let mut br = b.clone();
        (br.m1, br.m2, br.i1, br.i2, br.a_c, br.b_c) = (q[0], q[1], q[2], q[3], q[4], q[5]);
        theta.extend(crate::model::branch_parameters(&br));
    }
    let e = &p[6 * n..];
    match R::KIND {
        RobotKind::Platform => {
            let (m, r) = (e[0], [e[1], e[2]]);
            theta.extend([
                m,
                m * r[0],
                m * r[1],
                e[3] + m * (r[0] * r[0] + r[1] * r[1]),
            ]);
            theta.extend([e[4], e[5]]);
        }
        _ => theta.extend([e[0], e[1], e[2]]),
    }
    DVector::from_vec(theta)
}

/// The fitting problem: the data's weighted least squares reduced to `R theta = c` (the
/// triangular factor of the weighted regressor) and the prior's rows, over `z`: the physical
/// parameters not held at zero, the positive ones as `z^2`.
struct Problem<'a, R, const D: usize> {
    robot: &'a R,
    r: &'a DMatrix<f64>,
    c: &'a DVector<f64>,
    layout: &'a [Entry],
    /// Which parameters are held at zero.
    held: Vec<bool>,
    z: Vec<f64>,
}

impl<R: Mechanism<D>, const D: usize> Problem<'_, R, D> {
    fn physical(&self, z: &[f64]) -> Vec<f64> {
        let mut z = z.iter();
        self.layout
            .iter()
            .zip(&self.held)
            .map(|((_, _, sign, _), held)| {
                if *held {
                    return 0.0;
                }
                let v = z.next().copied().unwrap_or(0.0);
                if *sign == Sign::Positive { v * v } else { v }
            })
            .collect()
    }

    fn residual_at(&self, z: &[f64]) -> Vec<f64> {
        let p = self.physical(z);
        let data = self.r * theta_of(self.robot, &p) - self.c;
        let prior = p
            .iter()
            .zip(self.layout)
            .map(|(v, (_, nominal, _, least))| (v - nominal) / nominal.abs().max(*least));
        data.iter().copied().chain(prior).collect()
    }
}
impl<R: Mechanism<D>, const D: usize> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, R, D> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &LmVector<f64>) {
        self.z = x.iter().copied().collect();
    }

    fn params(&self) -> LmVector<f64> {
        LmVector::from_vec(self.z.clone())
    }

    fn residuals(&self) -> Option<LmVector<f64>> {
        Some(LmVector::from_vec(self.residual_at(&self.z)))
    }

    /// Central differences: the residual is a cheap polynomial in `z`.
    fn jacobian(&self) -> Option<LmMatrix<f64>> {
        let rows = self.r.nrows() + self.layout.len();
        let mut j = LmMatrix::zeros(rows, self.z.len());
        for k in 0..self.z.len() {
            let h = 1e-6 * self.z[k].abs().max(1e-3);
            let (mut up, mut down) = (self.z.clone(), self.z.clone());
            up[k] += h;
            down[k] -= h;
            let (a, b) = (self.residual_at(&up), self.residual_at(&down));
            for (row, (a, b)) in a.iter().zip(&b).enumerate() {
                j[(row, k)] = (a - b) / (2.0 * h);
            }
        }
        Some(j)
    }
}

/// `robot`'s physical dynamic parameters fitted to `data` (its kinematics taken as known),
/// consistent by construction; `held_out` samples, when given, are only predicted.
pub fn identify_consistent<R: Mechanism<D>, const D: usize>(
    robot: &R,
    data: &[DynamicSample<D>],
    held_out: Option<&[DynamicSample<D>]>,
) -> Result<ConsistentDynamics, CalibrationError> {
    let (y, f) = super::dynamics::stacked(robot, data)?;
    if y.nrows() <= y.ncols() {
        return Err(CalibrationError::TooFewPoses {
            poses: data.len(),
            residuals: y.nrows(),
            parameters: y.ncols(),
        });
    }
    let (yw, fw) = super::dynamics::weighted_rows::<D>(&y, &f)?;
    let qr = yw.qr();
    let (r, c) = (qr.r(), qr.q().transpose() * &fw);
    let layout = layout(robot);
    let (p, minimisation) = best_feasible(robot, (&r, &c), &layout);
    let theta = theta_of(robot, &p);
    let rms = |y: &DMatrix<f64>, f: &DVector<f64>| {
        let r = f - y * &theta;
        (r.norm_squared() / r.len() as f64).sqrt()
    };
    let held_out_rms = match held_out {
        Some(h) => {
            let (yh, fh) = super::dynamics::stacked(robot, h)?;
            Some(rms(&yh, &fh))
        }
        None => None,
    };
    Ok(assemble(
        robot,
        &layout,
        &p,
        (rms(&y, &f), held_out_rms),
        minimisation,
    ))
}

/// Every way of holding the [`Sign::Bound`] parameters at zero (all free first), each fitted;
/// the lowest cost among the fits whose free bound parameters came out non-negative. The
/// bound parameters enter linearly, so this is the exact non-negative solution for them.
fn best_feasible<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (r, c): (&DMatrix<f64>, &DVector<f64>),
    layout: &[Entry],
) -> (Vec<f64>, super::Minimisation) {
    let bound: Vec<usize> = (0..layout.len())
        .filter(|&k| layout[k].2 == Sign::Bound)
        .collect();
    let mut best: Option<(f64, Vec<f64>, super::Minimisation)> = None;
    for mask in 0..(1usize << bound.len()) {
        let mut held = vec![false; layout.len()];
        for (bit, &k) in bound.iter().enumerate() {
            held[k] = mask & (1 << bit) != 0;
        }
        let (p, cost, m) = fit_with(robot, (r, c), layout, held);
        let feasible = bound.iter().all(|&k| p[k] >= 0.0);
        if feasible && best.as_ref().is_none_or(|(b, _, _)| cost < *b) {
            best = Some((cost, p, m));
        }
    }
    match best {
        Some((_, p, m)) => (p, m),
        None => (
            layout.iter().map(|e| e.1).collect(),
            super::Minimisation {
                termination: "no feasible fit".into(),
                converged: false,
                evaluations: 0,
            },
        ),
    }
}

/// One Levenberg-Marquardt fit with the `held` parameters at zero: the physical parameters,
/// the cost, and how the minimisation went.
fn fit_with<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (r, c): (&DMatrix<f64>, &DVector<f64>),
    layout: &[Entry],
    held: Vec<bool>,
) -> (Vec<f64>, f64, super::Minimisation) {
    let z = layout
        .iter()
        .zip(&held)
        .filter(|(_, h)| !**h)
        .map(|((_, v, sign, least), _)| match sign {
            Sign::Positive => v.max(0.01 * least).sqrt(),
            _ => *v,
        })
        .collect();
    let problem = Problem {
        robot,
        r,
        c,
        layout,
        held,
        z,
    };
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(400)
        .minimize(problem);
    let p = problem.physical(&problem.z);
    let minimisation = super::Minimisation {
        termination: format!("{:?}", report.termination),
        converged: report.termination.was_successful(),
        evaluations: report.number_of_evaluations,
    };
    (p, report.objective_function, minimisation)
}

/// The result from the fitted physical parameters `p`.
fn assemble<R: Mechanism<D>, const D: usize>(
    robot: &R,
    layout: &[Entry],
    p: &[f64],
    (train_rms, held_out_rms): (f64, Option<f64>),
    minimisation: super::Minimisation,
) -> ConsistentDynamics {
    let n = robot.n();
    let links = (0..n)
        .map(|i| {
            let q = &p[6 * i..6 * i + 6];
            LinkDynamics {
                m1: q[0],
                m2: q[1],
                i1: q[2],
                i2: q[3],
                a_c: q[4],
                b_c: q[5],
            }
        })
        .collect();
    let e = &p[6 * n..];
    let (payload_mass, platform, d) = match R::KIND {
        RobotKind::Platform => (None, Some((e[0], [e[1], e[2]], e[3])), &e[4..]),
        _ => (Some(e[0]), None, &e[1..]),
    };
    ConsistentDynamics {
        physical: layout
            .iter()
            .zip(p)
            .map(|((name, nominal, _, _), v)| PhysicalEstimate {
                name: name.clone(),
                nominal: *nominal,
                value: *v,
            })
            .collect(),
        links,
        payload_mass,
        platform,
        damping: JointDamping {
            active: d[0],
            passive: d[1],
        },
        train_rms,
        held_out_rms,
        minimisation,
    }
}
