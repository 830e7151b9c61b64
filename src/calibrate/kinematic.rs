//! The kinematic model a calibration fits: per branch its base point `A_i`, link lengths
//! `a_i`, `b_i`, the encoder's zero offset `delta_i` and, on a platform, the attachment point
//! `c_i`. The loop of branch i closes when its elbow `E_i = A_i + a_i e(theta_i + delta_i)`
//! (with `e(t) = (cos t, sin t)`, `theta_i` as the encoder reads it) is `b_i` from its tip
//! `P_i(X)` (eqs. 1-2 of the paper; `P_i = X` for a point robot, `(x, y) + R(psi) c_i` for a
//! platform), so each measured pose gives one residual per branch,
//! `r_i = |P_i(X) - E_i| - b_i` (m): the implicit loop method of parallel-robot calibration
//! (Wampler, Hollerbach and Arai, 1995), which needs no forward kinematics.
//!
//! Where the elbow's encoder is read too (`phi_i`, with its own zero offset `gamma_i`), link 2
//! points along `w_i = e(theta_i + delta_i + phi_i + gamma_i)` and the loop's direction gives
//! a second residual, `s_i = w_i^perp . (P_i(X) - E_i)` (m, about `b_i` times the angle
//! error): the loop closes as a vector, `P_i - E_i = b_i w_i`, both components measured.

use super::measurement::{MeasuredJoints, Measurement};
use crate::robot::Mechanism;
use nalgebra::{DMatrix, DVector, SVector, Vector2};

/// A geometric quantity of one branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Quantity {
    /// The base point's x, m.
    BaseX,
    /// The base point's y, m.
    BaseY,
    /// Link 1's length `a_i`, m.
    A,
    /// Link 2's length `b_i`, m.
    B,
    /// The actuated joint's encoder zero offset `delta_i`, rad (true angle = read + offset).
    Offset,
    /// The attachment point's x in the platform frame, m.
    AttachX,
    /// The attachment point's y in the platform frame, m.
    AttachY,
    /// The passive (elbow) joint's encoder zero offset `gamma_i`, rad (true angle = read +
    /// offset); a parameter only where the elbows are measured.
    ElbowOffset,
}

/// One parameter: a quantity of a branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Parameter {
    /// The branch, from 0.
    pub branch: usize,
    /// Which quantity.
    pub quantity: Quantity,
}

impl Parameter {
    /// Its name as a scene writes the quantity (`branches[1].a`, `branches[0].base.x`).
    pub fn name(&self) -> String {
        let q = match self.quantity {
            Quantity::BaseX => "base.x",
            Quantity::BaseY => "base.y",
            Quantity::A => "a",
            Quantity::B => "b",
            Quantity::Offset => "encoder_offset",
            Quantity::AttachX => "attach.x",
            Quantity::AttachY => "attach.y",
            Quantity::ElbowOffset => "elbow_offset",
        };
        format!("branches[{}].{q}", self.branch)
    }

    /// Its unit.
    pub fn unit(&self) -> &'static str {
        match self.quantity {
            Quantity::Offset | Quantity::ElbowOffset => "rad",
            _ => "m",
        }
    }
}

/// The geometry a calibration estimates, per branch (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    /// Base points `A_i`, m.
    pub bases: Vec<[f64; 2]>,
    /// Link lengths `[a_i, b_i]`, m.
    pub lengths: Vec<[f64; 2]>,
    /// Attachment points `c_i` in the platform frame, m (a platform robot only).
    pub attach: Option<Vec<[f64; 2]>>,
    /// Encoder zero offsets `delta_i`, rad.
    pub offsets: Vec<f64>,
    /// The elbow encoders' zero offsets `gamma_i`, rad, where the elbows are measured.
    pub elbow_offsets: Option<Vec<f64>>,
}

impl Geometry {
    /// `robot`'s geometry, with zero encoder offsets.
    pub fn of<R: Mechanism<D>, const D: usize>(robot: &R) -> Self {
        let b = robot.branches();
        let origin = SVector::<f64, D>::zeros();
        let attach: Option<Vec<[f64; 2]>> = (0..b.len())
            .map(|i| robot.attachment(i, &origin).map(|(c, _)| [c[0], c[1]]))
            .collect();
        Self {
            bases: b.iter().map(|br| br.base).collect(),
            lengths: b.iter().map(|br| [br.a, br.b]).collect(),
            attach,
            offsets: vec![0.0; b.len()],
            elbow_offsets: None,
        }
    }

    /// The geometry a set measuring `joints` calibrates: with zero elbow offsets as parameters
    /// where the elbows are read, without them where not.
    pub fn measured_by(mut self, joints: MeasuredJoints) -> Self {
        self.elbow_offsets = match joints {
            MeasuredJoints::All => Some(vec![0.0; self.bases.len()]),
            MeasuredJoints::Actuated => None,
        };
        self
    }

    /// Every parameter, branch by branch.
    pub fn parameters(&self) -> Vec<Parameter> {
        use Quantity::*;
        let mut quantities = vec![BaseX, BaseY, A, B, Offset];
        if self.attach.is_some() {
            quantities.extend([AttachX, AttachY]);
        }
        if self.elbow_offsets.is_some() {
            quantities.push(ElbowOffset);
        }
        (0..self.bases.len())
            .flat_map(|branch| {
                quantities
                    .iter()
                    .map(move |&quantity| Parameter { branch, quantity })
            })
            .collect()
    }

    /// A parameter's value.
    pub fn get(&self, p: Parameter) -> f64 {
        let i = p.branch;
        let attach = |k: usize| self.attach.as_ref().map_or(0.0, |a| a[i][k]);
        match p.quantity {
            Quantity::BaseX => self.bases[i][0],
            Quantity::BaseY => self.bases[i][1],
            Quantity::A => self.lengths[i][0],
            Quantity::B => self.lengths[i][1],
            Quantity::Offset => self.offsets[i],
            Quantity::AttachX => attach(0),
            Quantity::AttachY => attach(1),
            Quantity::ElbowOffset => self.elbow_offsets.as_ref().map_or(0.0, |g| g[i]),
        }
    }

    /// Sets a parameter.
    pub fn set(&mut self, p: Parameter, v: f64) {
        let i = p.branch;
        match p.quantity {
            Quantity::BaseX => self.bases[i][0] = v,
            Quantity::BaseY => self.bases[i][1] = v,
            Quantity::A => self.lengths[i][0] = v,
            Quantity::B => self.lengths[i][1] = v,
            Quantity::Offset => self.offsets[i] = v,
            Quantity::AttachX | Quantity::AttachY => {
                let k = usize::from(p.quantity == Quantity::AttachY);
                if let Some(a) = self.attach.as_mut() {
                    a[i][k] = v;
                }
            }
            Quantity::ElbowOffset => {
                if let Some(g) = self.elbow_offsets.as_mut() {
                    g[i] = v;
                }
            }
        }
    }
}

/// One loop residual at one pose and its gradients: with respect to the branch's parameters
/// (in [`slot`]'s order), to the measured angles `theta_i` and `phi_i`, and the direction `u`
/// whose projection of the tip's motion gives the one with respect to the measured `X`
/// ([`x_gradient`]; needed only for the weights).
pub(crate) struct Residual {
    pub r: f64,
    pub d_params: [f64; 8],
    pub d_theta: f64,
    pub d_phi: f64,
    pub u: Vector2<f64>,
}

/// Branch `i`'s tip at `x` with the attachment point of `g` (the robot's own changed by
/// `dP/dc (c - c_0)`, exact: the tip is linear in `c`).
fn tip<R: Mechanism<D>, const D: usize>(
    robot: &R,
    g: &Geometry,
    i: usize,
    x: &SVector<f64, D>,
) -> Vector2<f64> {
    let p = robot.tip(i, x);
    match (robot.attachment(i, x), &g.attach) {
        (Some((c0, dp_dc)), Some(c)) => p + dp_dc * (Vector2::from(c[i]) - c0),
        _ => p,
    }
}

/// The length residual of branch `i` at measurement `m` under geometry `g` (see the module).
fn length_residual<R: Mechanism<D>, const D: usize>(
    robot: &R,
    g: &Geometry,
    i: usize,
    m: &Measurement<D>,
) -> Residual {
    let a = g.lengths[i][0];
    let (e, e_perp) = unit_and_normal(m.theta[i] + g.offsets[i]);
    let elbow = Vector2::from(g.bases[i]) + a * e;
    let d = tip(robot, g, i, &m.x) - elbow;
    let norm = d.norm().max(f64::MIN_POSITIVE);
    let u = d / norm;
    let d_theta = -a * u.dot(&e_perp);
    let mut d_params = [-u[0], -u[1], -u.dot(&e), -1.0, d_theta, 0.0, 0.0, 0.0];
    if let Some((_, dp_dc)) = robot.attachment(i, &m.x) {
        let du = dp_dc.transpose() * u;
        d_params[5] = du[0];
        d_params[6] = du[1];
    }
    Residual {
        r: norm - g.lengths[i][1],
        d_params,
        d_theta,
        d_phi: 0.0,
        u,
    }
}

/// The direction residual `s_i` of branch `i` at measurement `m` (its elbow's angle measured)
/// under geometry `g` (see the module).
fn direction_residual<R: Mechanism<D>, const D: usize>(
    robot: &R,
    g: &Geometry,
    i: usize,
    (m, phi): (&Measurement<D>, f64),
) -> Residual {
    let a = g.lengths[i][0];
    let alpha = m.theta[i] + g.offsets[i];
    let gamma = g.elbow_offsets.as_ref().map_or(0.0, |o| o[i]);
    let (e, e_perp) = unit_and_normal(alpha);
    let (w, w_perp) = unit_and_normal(alpha + phi + gamma);
    let d = tip(robot, g, i, &m.x) - (Vector2::from(g.bases[i]) + a * e);
    // d w_perp / d(angle) = -w: the offsets and the measured angles turn link 2's direction.
    let d_phi = -w.dot(&d);
    let d_theta = -a * w_perp.dot(&e_perp) + d_phi;
    let mut d_params = [
        -w_perp[0],
        -w_perp[1],
        -w_perp.dot(&e),
        0.0,
        d_theta,
        0.0,
        0.0,
        d_phi,
    ];
    if let Some((_, dp_dc)) = robot.attachment(i, &m.x) {
        let dw = dp_dc.transpose() * w_perp;
        d_params[5] = dw[0];
        d_params[6] = dw[1];
    }
    Residual {
        r: w_perp.dot(&d),
        d_params,
        d_theta,
        d_phi,
        u: w_perp,
    }
}

/// `e(t) = (cos t, sin t)` and its normal `(-sin t, cos t)`.
fn unit_and_normal(t: f64) -> (Vector2<f64>, Vector2<f64>) {
    let (s, c) = t.sin_cos();
    (Vector2::new(c, s), Vector2::new(-s, c))
}

/// The residuals of one pose in row order, each with its branch: every branch's length, then,
/// where the elbows are measured, every branch's direction (an iterator: the minimisation
/// walks them at every evaluation, and nothing is allocated for them).
pub(crate) fn pose_residuals<'a, R: Mechanism<D>, const D: usize>(
    robot: &'a R,
    g: &'a Geometry,
    m: &'a Measurement<D>,
) -> impl Iterator<Item = (usize, Residual)> + 'a {
    let n = g.bases.len();
    let lengths = (0..n).map(move |i| (i, length_residual(robot, g, i, m)));
    let directions = m.phi.iter().flat_map(move |phi| {
        (0..n).map(move |i| (i, direction_residual(robot, g, i, (m, phi[i]))))
    });
    lengths.chain(directions)
}

/// The residual's gradient with respect to the measured `X`, `u^T dP_i/dX`, by central
/// differences (the tip is smooth and cheap; one formula for every kind).
pub(crate) fn x_gradient<R: Mechanism<D>, const D: usize>(
    robot: &R,
    g: &Geometry,
    i: usize,
    x: &SVector<f64, D>,
    u: &Vector2<f64>,
) -> SVector<f64, D> {
    const H: f64 = 1e-6;
    SVector::<f64, D>::from_fn(|k, _| {
        let mut plus = *x;
        let mut minus = *x;
        plus[k] += H;
        minus[k] -= H;
        u.dot(&(tip(robot, g, i, &plus) - tip(robot, g, i, &minus))) / (2.0 * H)
    })
}

/// Every residual (pose by pose, in [`pose_residuals`]' order) and the Jacobian's columns of
/// `free`.
pub(crate) fn residuals_and_jacobian<R: Mechanism<D>, const D: usize>(
    robot: &R,
    g: &Geometry,
    data: &[Measurement<D>],
    free: &[Parameter],
) -> (DVector<f64>, DMatrix<f64>) {
    let per_pose = |m: &Measurement<D>| g.bases.len() * (1 + usize::from(m.phi.is_some()));
    let rows = data.iter().map(per_pose).sum();
    let mut r = DVector::zeros(rows);
    let mut j = DMatrix::zeros(rows, free.len());
    let mut row = 0;
    for m in data {
        for (i, b) in pose_residuals(robot, g, m) {
            r[row] = b.r;
            for (col, p) in free.iter().enumerate() {
                if p.branch == i {
                    j[(row, col)] = b.d_params[slot(p.quantity)];
                }
            }
            row += 1;
        }
    }
    (r, j)
}

/// Where a quantity's derivative sits in [`Residual::d_params`].
fn slot(q: Quantity) -> usize {
    match q {
        Quantity::BaseX => 0,
        Quantity::BaseY => 1,
        Quantity::A => 2,
        Quantity::B => 3,
        Quantity::Offset => 4,
        Quantity::AttachX => 5,
        Quantity::AttachY => 6,
        Quantity::ElbowOffset => 7,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{PlatformRobot, Robot};

    /// A measurement with its elbows read, off the robot's own loop by a few milliradians and
    /// millimetres, so that no residual is zero and every gradient is exercised.
    fn measurement<R: Mechanism<D>, const D: usize>(
        robot: &R,
        x: SVector<f64, D>,
    ) -> Result<Measurement<D>, crate::robot::ModelError> {
        let q = robot.ik(&x)?;
        let n = robot.n();
        Ok(Measurement {
            pose: 0.0,
            theta: (0..n)
                .map(|i| q.theta(i) + 3e-3 * (i as f64 + 1.0))
                .collect(),
            phi: Some((0..n).map(|i| q.phi(i) - 2e-3 * (i as f64 + 1.0)).collect()),
            x: x.add_scalar(1e-3),
        })
    }

    /// The largest difference between the Jacobian and central differences of the residuals,
    /// over every parameter, and between `d_theta`, `d_phi` and differences in the readings.
    fn worst_gradient_error<R: Mechanism<D>, const D: usize>(
        robot: &R,
        x: SVector<f64, D>,
    ) -> Result<f64, crate::robot::ModelError> {
        const H: f64 = 1e-6;
        let m = measurement(robot, x)?;
        let mut g = Geometry::of(robot).measured_by(MeasuredJoints::All);
        for (k, o) in g.elbow_offsets.iter_mut().flatten().enumerate() {
            *o = 0.01 * k as f64;
        }
        let params = g.parameters();
        let data = std::slice::from_ref(&m);
        let (_, j) = residuals_and_jacobian(robot, &g, data, &params);
        let mut worst: f64 = 0.0;
        for (c, p) in params.iter().enumerate() {
            let (mut plus, mut minus) = (g.clone(), g.clone());
            plus.set(*p, g.get(*p) + H);
            minus.set(*p, g.get(*p) - H);
            let (rp, _) = residuals_and_jacobian(robot, &plus, data, &[]);
            let (rm, _) = residuals_and_jacobian(robot, &minus, data, &[]);
            let fd = (rp - rm) / (2.0 * H);
            worst = worst.max((fd - j.column(c)).amax());
        }
        let residuals: Vec<_> = pose_residuals(robot, &g, &m).collect();
        let reading = |change: &dyn Fn(&mut Measurement<D>)| -> Vec<(usize, Residual)> {
            let mut moved = m.clone();
            change(&mut moved);
            pose_residuals(robot, &g, &moved).collect()
        };
        for i in 0..robot.n() {
            let theta = |h: f64| reading(&|m: &mut Measurement<D>| m.theta[i] += h);
            let phi = |h: f64| {
                reading(&|m: &mut Measurement<D>| {
                    if let Some(p) = m.phi.as_mut() {
                        p[i] += h;
                    }
                })
            };
            for (row, (branch, r)) in residuals.iter().enumerate() {
                let d = |f: &dyn Fn(f64) -> Vec<(usize, Residual)>| {
                    (f(H)[row].1.r - f(-H)[row].1.r) / (2.0 * H)
                };
                let own = *branch == i;
                worst = worst.max((d(&theta) - if own { r.d_theta } else { 0.0 }).abs());
                worst = worst.max((d(&phi) - if own { r.d_phi } else { 0.0 }).abs());
            }
        }
        Ok(worst)
    }

    #[test]
    fn every_gradient_agrees_with_central_differences_on_both_kinds()
    -> Result<(), Box<dyn std::error::Error>> {
        let (Some(paper), Some(home)) = (Robot::preset("paper"), Robot::preset_home("paper"))
        else {
            return Err("the paper preset is shipped".into());
        };
        let point = worst_gradient_error(&paper, home)?;
        let platform = worst_gradient_error(
            &PlatformRobot::four_rrr(),
            SVector::from([0.01, -0.005, 0.1]),
        )?;
        eprintln!("worst gradient error: point {point:e}, platform {platform:e}");
        // Central differences with h = 1e-6 carry about 1e-16 / 1e-6 of round-off (measured
        // 4e-11 and 2e-11); a wrong term would be off by the size of a link, 0.1 m.
        assert!(point < 2e-10 && platform < 2e-10, "{point:e} {platform:e}");
        Ok(())
    }
}
