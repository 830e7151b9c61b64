//! What a law sees at one instant ([`Observation`]), with the sines and cosines of its angles
//! when the runner already has them: a cache the caller never names (Pinocchio's Model/Data
//! split), used only while it belongs to the observed angles.

use super::{Reference, Target};
use crate::robot::{
    ActuationJacobian, BranchTrig, Configuration, MAX_BRANCHES, Mechanism, ModelError,
};
use nalgebra::SVector;

/// What a controller may measure at one instant, and where it should go.
/// `q = [theta_1..theta_N, phi_1..phi_N]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation<const D: usize = 2> {
    /// Time in s.
    pub t: f64,
    /// The task coordinates, measured directly (Remark 7: a camera on the end effector or
    /// the platform), m (and rad for a platform's orientation).
    pub x: SVector<f64, D>,
    /// Their rates, m/s (rad/s).
    pub xdot: SVector<f64, D>,
    /// Joint angles, continuous along the run, rad.
    pub q: Configuration,
    /// Joint rates, rad/s.
    pub qdot: Configuration,
    /// The desired motion at `t` (`X_d` and its derivatives).
    pub reference: Reference<D>,
    /// The sines and cosines of `q` when the runner has them (the analytic model's inverse
    /// kinematics finds them before the angles); see [`Observation::s_matrix`].
    trig: Option<JointTrig>,
}

/// The sines and cosines of joint angles, kept with the angles they belong to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct JointTrig {
    q: Configuration,
    trig: [BranchTrig; MAX_BRANCHES],
}

impl JointTrig {
    /// From the angles (two `sin_cos` per branch).
    #[cfg(any(test, feature = "bench"))]
    pub(crate) fn of(q: &Configuration) -> Self {
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        for (i, t) in trig.iter_mut().enumerate().take(q.n()) {
            *t = BranchTrig::of(q.theta(i), q.phi(i));
        }
        Self { q: *q, trig }
    }

    /// The sines and cosines the angles `q` were computed from (the inverse kinematics' of
    /// the same `X`: `q_i` are their `atan2`, continued by whole turns).
    pub(crate) fn known(q: Configuration, branches: impl IntoIterator<Item = BranchTrig>) -> Self {
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        for (t, b) in trig.iter_mut().zip(branches) {
            *t = b;
        }
        Self { q, trig }
    }
}

impl<const D: usize> Observation<D> {
    /// An observation of the state `(X, X', q, q')` at `t` with the reference there.
    pub fn new(
        t: f64,
        (x, xdot): (SVector<f64, D>, SVector<f64, D>),
        (q, qdot): (Configuration, Configuration),
        reference: Reference<D>,
    ) -> Self {
        Self {
            t,
            x,
            xdot,
            q,
            qdot,
            reference,
            trig: None,
        }
    }

    /// What a law would measure on `robot` at `(X, X')` and time `t`, following `target`:
    /// q from the inverse kinematics (principal values), q' from eq. (4). For tests and for
    /// evaluating a law outside a run.
    pub fn of<R: Mechanism<D>>(
        robot: &R,
        t: f64,
        x: SVector<f64, D>,
        xdot: SVector<f64, D>,
        target: &Target<D>,
    ) -> Result<Self, ModelError> {
        let q = robot.ik(&x)?;
        let qdot = robot.joint_rates_at(&q, &x, &xdot)?;
        Ok(Self::new(t, (x, xdot), (q, qdot), target.reference(t)))
    }

    /// With the sines and cosines the runner found for `q` (kept only while `q` is theirs).
    pub(crate) fn with_trig(mut self, trig: JointTrig) -> Self {
        self.trig = Some(trig);
        self
    }

    /// `X~ = X_d - X`.
    pub fn x_tilde(&self) -> SVector<f64, D> {
        self.reference.x - self.x
    }

    /// The carried sines and cosines of `q`, one per branch, when they belong to the current
    /// angles (compared value for value: a sensor model that changes `q` drops them, so a law
    /// never reads stale ones).
    pub(crate) fn carried_trig(&self) -> Option<&[BranchTrig]> {
        self.trig
            .as_ref()
            .filter(|jt| jt.q == self.q)
            .map(|jt| &jt.trig[..self.q.n()])
    }

    /// `S` of `robot` (eq. 6) at the observed angles (and task coordinates, where `G_i`
    /// depends on them); from the runner's sines and cosines of the angles when it gave any
    /// (no `sin_cos` then), else from the angles.
    pub fn s_matrix<R: Mechanism<D>>(&self, robot: &R) -> Result<ActuationJacobian<D>, ModelError> {
        match self.carried_trig() {
            Some(trig) => robot.s_from_trig(trig, &self.x),
            None => robot.s_at(&self.q, &self.x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;
    use nalgebra::Vector2;

    #[test]
    fn carried_sines_and_cosines_are_used_only_while_they_belong_to_q()
    -> Result<(), Box<dyn std::error::Error>> {
        let robot = Robot::paper();
        let x = Vector2::new(0.12, 0.23);
        let target = Target::fixed(Vector2::new(0.1, 0.24))?;
        let plain = Observation::of(&robot, 0.0, x, Vector2::zeros(), &target)?;
        assert!(
            plain.carried_trig().is_none(),
            "none unless a runner gives them"
        );
        let mut obs = plain.with_trig(JointTrig::of(&plain.q));
        assert_eq!(obs.carried_trig().map(|t| t.len()), Some(3));
        let (with, without) = (obs.s_matrix(&robot)?, robot.s_at(&obs.q, &obs.x)?);
        assert!(
            with.diff_norm2(&without) < 1e-12,
            "{}",
            with.diff_norm2(&without)
        );
        // A sensor model that moves q (noise, quantization) drops them: S follows the new angles.
        obs.q.as_mut_slice()[0] += 1e-3;
        assert!(obs.carried_trig().is_none());
        let moved = obs.s_matrix(&robot)?;
        assert_eq!(moved, robot.s_at(&obs.q, &obs.x)?);
        assert!(moved.diff_norm2(&without) > 1e-4);
        Ok(())
    }
}
