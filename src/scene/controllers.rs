//! The controller a scene asks for, its network and gains, and the Theorem 4 report.

use super::build::{diag, diag_kp, diag_matrix, field, positive};
use super::spec::*;
use super::{Prepared, SceneError};
use crate::control::{
    ControlLoop, Controller, JointPd, NeuralPd, NeuralPdGains, PdGravity, RbfNetwork,
    Theorem4Report, ZeroTorque,
};
use crate::sim::Trace;
use nalgebra::{DMatrix, Vector2};

impl Prepared {
    fn limits_of(&self, d: &Option<Diagonal>) -> Result<Option<Vec<f64>>, SceneError> {
        d.as_ref()
            .map(|d| diag(d, self.robot.n(), "controller.torque_limit"))
            .transpose()
    }

    /// The network of a neural PD scene.
    pub fn network(&self, spec: &NetworkSpec) -> Result<RbfNetwork, SceneError> {
        let n1 = 2 * self.robot.n();
        let m = self.robot.n();
        let r = match spec {
            NetworkSpec::Diagonal {
                neurons,
                span,
                width,
            } => RbfNetwork::diagonal(n1, *neurons, *span, *width, m),
            NetworkSpec::Grid {
                per_axis,
                lo,
                hi,
                width,
            } => RbfNetwork::grid(n1, *per_axis, *lo, *hi, *width, m),
            NetworkSpec::Explicit { centres, widths } => {
                if centres.iter().any(|c| c.len() != n1) {
                    return Err(field(
                        "controller.network.centres",
                        format!("every centre needs {n1} coordinates (all joint angles)"),
                    ));
                }
                if widths.len() != centres.len() {
                    return Err(field(
                        "controller.network.widths",
                        format!("needs {} widths, got {}", centres.len(), widths.len()),
                    ));
                }
                let c = DMatrix::from_fn(centres.len(), n1, |j, i| centres[j][i]);
                let w = DMatrix::from_fn(centres.len(), n1, |j, _| widths[j]);
                RbfNetwork::explicit(c, w, m)
            }
        };
        r.map_err(|e| field("controller.network", e.0))
    }

    /// The neural PD gains, if the scene uses that law.
    pub fn neural_gains(&self) -> Result<Option<(NeuralPdGains, RbfNetwork, f64)>, SceneError> {
        let ControllerSpec::NeuralPd {
            kp,
            kd,
            kv,
            kappa1,
            kappa2,
            mu,
            c,
            network,
            ..
        } = &self.scene.controller
        else {
            return Ok(None);
        };
        let m = self.robot.n();
        let net = self.network(network)?;
        let gains = NeuralPdGains {
            kp: diag_kp(kp)?,
            kd: diag_matrix(kd, m, "controller.kd")?,
            kv: diag_matrix(kv, net.neurons() + 1, "controller.kv")?,
            kappa1: positive(*kappa1, "controller.kappa1", false)?,
            kappa2: positive(*kappa2, "controller.kappa2", false)?,
            mu: positive(*mu, "controller.mu", false)?,
        };
        Ok(Some((
            gains,
            net,
            positive(c.unwrap_or(1.0), "controller.c", false)?,
        )))
    }

    /// A fresh controller (each model run gets its own).
    pub fn controller(&self) -> Result<ControlLoop, SceneError> {
        let m = self.robot.n();
        let (law, limits): (Box<dyn Controller>, _) = match &self.scene.controller {
            ControllerSpec::NeuralPd { torque_limit, .. } => {
                let (gains, net, _) = self.neural_gains()?.expect("neural PD");
                (
                    Box::new(NeuralPd::new(
                        gains,
                        net,
                        self.estimated.clone(),
                        self.target.clone(),
                    )),
                    self.limits_of(torque_limit)?,
                )
            }
            ControllerSpec::PdGravity {
                kp,
                kd,
                torque_limit,
            } => (
                Box::new(PdGravity {
                    model: self.robot.clone(),
                    kp: diag_kp(kp)?,
                    kd: diag_matrix(kd, m, "controller.kd")?,
                    target: self.target.clone(),
                }),
                self.limits_of(torque_limit)?,
            ),
            ControllerSpec::JointPd {
                kq,
                kd,
                torque_limit,
            } => {
                let law = JointPd::new(
                    &self.estimated,
                    diag_matrix(kq, m, "controller.kq")?,
                    diag_matrix(kd, m, "controller.kd")?,
                    self.target.clone(),
                )
                .map_err(|e| field("target", e.to_string()))?;
                (Box::new(law), self.limits_of(torque_limit)?)
            }
            ControllerSpec::ZeroTorque {} => (
                Box::new(ZeroTorque {
                    m,
                    target: self.target.clone(),
                }),
                None,
            ),
        };
        Ok(ControlLoop::new(law, limits))
    }

    /// Theorem 4 at the (first) target, for neural PD scenes.
    pub fn theorem4(&self) -> Result<Option<Theorem4Report>, SceneError> {
        let Some((gains, _, c)) = self.neural_gains()? else {
            return Ok(None);
        };
        let x_d = self.target.points()[0].1;
        Theorem4Report::at(&self.robot, &self.estimated, &gains, &x_d, c)
            .map(Some)
            .map_err(|e| field("target", e.to_string()))
    }

    /// Theorem 4's worst values over the positions a run visited and the targets, for neural
    /// PD scenes: the smallest lower and the largest upper eigenvalues, the largest `k_Delta`.
    pub fn theorem4_along(&self, trace: &Trace) -> Result<Option<Theorem4Report>, SceneError> {
        let Some((gains, _, c)) = self.neural_gains()? else {
            return Ok(None);
        };
        let positions = trace
            .samples
            .iter()
            .map(|s| Vector2::from(s.x))
            .chain(self.target.points().iter().map(|(_, x)| *x));
        let reports: Vec<Theorem4Report> = positions
            .map(|x| Theorem4Report::at(&self.robot, &self.estimated, &gains, &x, c))
            .collect::<Result<_, _>>()
            .map_err(|e| field("initial", format!("along the run: {e}")))?;
        Ok(Theorem4Report::worst(&reports))
    }
}
