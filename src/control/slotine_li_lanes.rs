//! Slotine and Li's adaptive law (see [`SlotineLi`]) for up to four robots of one kind in SIMD
//! lanes ([`SlotineLiLanes`]): each lane one law (its estimated model, gains and adaptation
//! gains), evaluated by the scalar law's own kernels (the estimated branch motions, the
//! regressor's columns, the joint damping through `W^T`, the weighted least norm) with the
//! scalar law's refusals made lane by lane.

use super::{ControlError, LaneObservation, SlotineLi};
use crate::model::{PARAMETERS_PER_BRANCH, branch_columns, damping_force_of, least_norm_lanes};
use crate::robot::{
    BranchMotion, LaneFaults, MAX_BRANCHES, Mechanism, MechanismLanes, Real, Robot,
};
use nalgebra::{SMatrix, SVector};

/// The most regressor columns of any robot (as [`crate::model::MAX_PARAMETERS`]).
const MAX_COLUMNS: usize = crate::model::MAX_PARAMETERS;

/// Up to four Slotine-Li laws on robots of one kind and shape, law `l` in lane `l`.
#[derive(Debug, Clone)]
pub struct SlotineLiLanes<T: Real, R: Mechanism<D> = Robot, const D: usize = 2> {
    estimated: R::Lanes<T>,
    k_d: SMatrix<T, D, D>,
    lambda: T,
    /// `Gamma`'s diagonal, one per parameter.
    gamma: Vec<T>,
    /// The resolution's `W` diagonal, one per actuator.
    weights: Vec<T>,
}

impl<T: Real, R: Mechanism<D>, const D: usize> SlotineLiLanes<T, R, D> {
    /// `laws[l]` in lane `l` (the last repeated beyond): `None` unless every law resolves its
    /// forces by the closed-form least norm (no torque limits or preload in its resolution)
    /// and the estimated robots share their number of branches and parameters.
    pub fn pack(laws: &[&SlotineLi<R, D>]) -> Option<Self> {
        let first = *laws.first()?;
        let at = |l: usize| laws[l.min(laws.len() - 1)];
        let weights: Vec<&[f64]> = laws
            .iter()
            .map(|l| l.model.resolution().unbounded_weights())
            .collect::<Option<_>>()?;
        let (m, p) = (first.model.m(), first.gamma.len());
        if laws.iter().any(|l| l.model.m() != m || l.gamma.len() != p) || p > MAX_COLUMNS {
            return None;
        }
        let estimated: Vec<&R> = laws.iter().map(|l| &l.model.robot).collect();
        Some(Self {
            estimated: R::Lanes::<T>::pack(&estimated)?,
            k_d: SMatrix::from_fn(|i, j| T::from_lanes(|l| at(l).k_d[(i, j)])),
            lambda: T::from_lanes(|l| at(l).lambda),
            gamma: (0..p).map(|k| T::from_lanes(|l| at(l).gamma[k])).collect(),
            weights: (0..m)
                .map(|i| T::from_lanes(|l| weights[l.min(weights.len() - 1)][i]))
                .collect(),
        })
    }

    /// Number of actuators m.
    pub fn actuators(&self) -> usize {
        self.weights.len()
    }

    /// The law's torque into `tau` and `theta-hat'` into `rate` at the estimates `theta` (as
    /// [`SlotineLi`]'s `evaluate`): `F = Y theta-hat + K_D s - W-hat^T tau_damping` resolved
    /// through `S-hat^T tau = F`, `theta-hat' = Gamma Y^T s`.
    pub fn evaluate(
        &self,
        obs: &LaneObservation<T, D>,
        theta: &[T],
        tau: &mut [T],
        rate: &mut [T],
        faults: &mut LaneFaults<ControlError>,
    ) {
        let m = self.weights.len();
        let mut motions = [BranchMotion::<D, T>::default(); MAX_BRANCHES];
        let mut model = LaneFaults::default();
        self.estimated
            .motions(&obs.x, &obs.xdot, &mut motions[..m], &mut model);
        faults.merge(model);
        let e = obs.x_d - obs.x;
        let e_dot = obs.xd_dot - obs.xdot;
        let xr_dot = obs.xd_dot + e * self.lambda;
        let xr_ddot = obs.xd_ddot + e_dot * self.lambda;
        let s = xr_dot - obs.xdot;
        let all = self.regressor(obs, &motions[..m], (&xr_dot, &xr_ddot));
        let columns = &all[..self.gamma.len()];
        let damping = damping_force_of(&motions[..m], self.estimated.damping());
        let y_theta = columns
            .iter()
            .zip(theta)
            .fold(SVector::zeros(), |f, (col, t)| f + col * *t);
        let f = y_theta + self.k_d * s - damping;
        for ((out, col), g) in rate.iter_mut().zip(columns).zip(&self.gamma) {
            *out = *g * col.dot(&s);
        }
        let mut rows = [SVector::<T, D>::zeros(); MAX_BRANCHES];
        for (r, mo) in rows.iter_mut().zip(&motions[..m]) {
            *r = mo.w.row(0).transpose();
        }
        let mut resolution = LaneFaults::default();
        least_norm_lanes(&rows[..m], &self.weights, &f, tau, &mut resolution);
        faults.merge(resolution);
    }

    /// `Y`'s columns at the estimated branch motions for the reference rates `xr` (as
    /// [`crate::model::Regressor::at`]; the first `gamma.len()` are the parameters').
    fn regressor(
        &self,
        obs: &LaneObservation<T, D>,
        motions: &[BranchMotion<D, T>],
        xr: (&SVector<T, D>, &SVector<T, D>),
    ) -> [SVector<T, D>; MAX_COLUMNS] {
        let mut columns = [SVector::<T, D>::zeros(); MAX_COLUMNS];
        branch_columns(motions, xr, self.estimated.gravity(), &mut columns);
        let start = PARAMETERS_PER_BRANCH * motions.len();
        let end = self.estimated.end_effector_columns(&obs.x, &obs.xdot, xr);
        columns[start..start + end.count].copy_from_slice(end.as_slice());
        columns
    }
}
