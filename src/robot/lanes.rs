//! Up to four robots of one kind in the SIMD lanes of one core ([`MechanismLanes`]): the
//! inverse kinematics and branch motions of eqs. (4)-(5) for four states at once, by the same
//! kernels as the scalar [`Mechanism`]'s own (`branch_kinematics`, `platform_kinematics`), with
//! the scalar path's checks made lane by lane. [`PointLanes`] is the point robot's;
//! [`super::PlatformLanes`] the platform's.

use super::branch_kinematics::{
    check_reach, check_regular, inverse_jacobian, motion, reach, trig_at,
};
use super::jacobian::cond_of;
use super::{
    BranchLanes, BranchMotion, BranchTrig, EndEffectorList, EndEffectorTerms, LANES, LaneFaults,
    MAX_BRANCHES, Mechanism, ModelError, Real, Robot, SingularityMeasure,
};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use simba::simd::SimdBool;

/// Up to [`LANES`] robots of one kind and shape (number of branches), robot `l` in lane `l`
/// of `T`: what a kind's [`Mechanism`] does, for every lane at once. Every method computes, in
/// each lane, what the lane's robot computes alone, and records in `faults` the error its
/// scalar method would have returned (the first one).
pub trait MechanismLanes<const D: usize, T: Real>:
    Clone + std::fmt::Debug + Send + Sync + Sized
{
    /// The kind's robot.
    type Robot: Mechanism<D>;

    /// `robots[l]` in lane `l`, the last repeated into the lanes beyond: `None` for no robot,
    /// more than the lanes, or robots with different numbers of branches.
    fn pack(robots: &[&Self::Robot]) -> Option<Self>;
    /// What every kind packs alike: the robots, the branches, gravity, damping.
    fn packed(&self) -> &Packed<Self::Robot, T>;
    /// Where each branch's tip must be at `x` ([`Mechanism::tip`]), into `out[..N]`.
    fn tips(&self, x: &SVector<T, D>, out: &mut [Vector2<T>]);
    /// Every branch's rates, `W_i` and `W_i'` along `(x, xdot)` from its sines and cosines
    /// ([`Mechanism::motions_from_trig`]).
    fn motions_from_trig(
        &self,
        trig: &[BranchTrig<T>],
        x: &SVector<T, D>,
        xdot: &SVector<T, D>,
        out: &mut [BranchMotion<D, T>],
        faults: &mut LaneFaults<ModelError>,
    );
    /// The rows of `S` (eq. 6) at the joint angles of `motions` (their sines and cosines) and
    /// `x` ([`Mechanism::s_from_trig`]), into `out[..N]`.
    fn s_rows(
        &self,
        motions: &[BranchMotion<D, T>],
        x: &SVector<T, D>,
        out: &mut [SMatrix<T, 1, D>],
        faults: &mut LaneFaults<ModelError>,
    );
    /// The end effector's own terms of eq. (8) at `(x, xdot)` ([`Mechanism::end_effector`]).
    fn end_effector(&self, x: &SVector<T, D>, xdot: &SVector<T, D>) -> EndEffectorTerms<D, T>;
    /// The end effector's columns of the regressor at `(x, xdot)` for the reference rates
    /// `xr = (X_r', X_r'')` ([`Mechanism::end_effector_columns`]).
    fn end_effector_columns(
        &self,
        x: &SVector<T, D>,
        xdot: &SVector<T, D>,
        xr: (&SVector<T, D>, &SVector<T, D>),
    ) -> EndEffectorList<SVector<T, D>>;

    /// Lane `l`'s robot.
    fn robot(&self, l: usize) -> &Self::Robot {
        self.packed().robot(l)
    }
    /// The branches in lanes.
    fn branches(&self) -> &[BranchLanes<T>] {
        &self.packed().branches
    }
    /// Gravity, m/s^2.
    fn gravity(&self) -> &Vector2<T> {
        &self.packed().gravity
    }
    /// Viscous joint damping `(active, passive)`, N m s/rad.
    fn damping(&self) -> (T, T) {
        self.packed().damping
    }
    /// Branches N.
    fn n(&self) -> usize {
        self.branches().len()
    }

    /// Every branch's sines and cosines at `x` into `out` ([`Mechanism::ik_trig`] lane by
    /// lane).
    fn ik_trig(
        &self,
        x: &SVector<T, D>,
        out: &mut [BranchTrig<T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        check_finite_lanes(x, faults);
        let mut tips = [Vector2::<T>::zeros(); MAX_BRANCHES];
        self.tips(x, &mut tips[..self.n()]);
        for (i, ((br, t), tip)) in self.branches().iter().zip(out).zip(&tips).enumerate() {
            let r = reach(br, tip);
            // Every lane well inside the workspace (a non-finite tip gives a non-finite
            // cos phi): nothing for the scalar check to refuse.
            let c = r.cos_phi();
            if !(c.simd_abs().simd_lt(T::of(1.0)) & r.r2().simd_gt(T::of(1e-9))).all() {
                for l in 0..LANES.min(T::LANES) {
                    let branch = &self.robot(l).branches()[i];
                    if let Err(e) = check_reach(branch, &lane_of(tip, l), &r.lane(l), i) {
                        faults.set(l, e);
                    }
                }
            }
            *t = trig_at(br, &r);
        }
    }

    /// [`MechanismLanes::ik_trig`] then [`MechanismLanes::motions_from_trig`].
    fn motions(
        &self,
        x: &SVector<T, D>,
        xdot: &SVector<T, D>,
        out: &mut [BranchMotion<D, T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        let mut trig = [BranchTrig::<T>::default(); MAX_BRANCHES];
        let n = self.n();
        self.ik_trig(x, &mut trig[..n], faults);
        self.motions_from_trig(&trig[..n], x, xdot, out, faults);
    }

    /// Each lane's distance to a singularity at the branches' sines and cosines `trig` and
    /// `x` ([`Mechanism::singularity_from_trig`] of its robot on the lane's values, bit for bit;
    /// each kind computes cond(S) in lanes and hands it to [`measures`]).
    fn singularity_from_trig(
        &self,
        trig: &[BranchTrig<T>],
        x: &SVector<T, D>,
    ) -> [SingularityMeasure; LANES];
}

/// Lane `l`'s value of a lane vector.
pub fn lane_of<T: Real, const D: usize>(v: &SVector<T, D>, l: usize) -> SVector<f64, D> {
    v.map(|x| x.lane(l))
}

/// Lane `l`'s sines and cosines.
pub fn trig_lane<T: Real>(t: &BranchTrig<T>, l: usize) -> BranchTrig {
    BranchTrig {
        s1: t.s1.lane(l),
        c1: t.c1.lane(l),
        s12: t.s12.lane(l),
        c12: t.c12.lane(l),
        sp: t.sp.lane(l),
        cp: t.cp.lane(l),
    }
}

/// What every kind packs alike: robot `l` in lane `l`, the branches, gravity and damping.
#[derive(Debug, Clone)]
pub struct Packed<R, T> {
    robots: Vec<R>,
    branches: Vec<BranchLanes<T>>,
    gravity: Vector2<T>,
    damping: (T, T),
}

impl<R, T: Real> Packed<R, T> {
    /// `robots[l]` in lane `l`, the last repeated beyond (see [`MechanismLanes::pack`]).
    pub fn pack<const D: usize>(robots: &[&R]) -> Option<Self>
    where
        R: Mechanism<D>,
    {
        let first = *robots.first()?;
        if robots.len() > T::LANES || robots.iter().any(|r| r.n() != first.n()) {
            return None;
        }
        let at = |l: usize| robots[l.min(robots.len() - 1)];
        let lanes = |f: &dyn Fn(&R) -> f64| T::from_lanes(|l| f(at(l)));
        Some(Self {
            robots: (0..T::LANES).map(|l| at(l).clone()).collect(),
            branches: (0..first.n())
                .map(|i| BranchLanes::pack(|l| &at(l).branches()[i]))
                .collect(),
            gravity: Vector2::new(
                lanes(&|r| r.gravity_vec()[0]),
                lanes(&|r| r.gravity_vec()[1]),
            ),
            damping: (
                lanes(&|r| r.damping().active),
                lanes(&|r| r.damping().passive),
            ),
        })
    }

    /// Lane `l`'s robot.
    pub fn robot(&self, l: usize) -> &R {
        &self.robots[l.min(self.robots.len() - 1)]
    }
}

/// Point robots with the same number of branches, robot `l` in lane `l`.
#[derive(Debug, Clone)]
pub struct PointLanes<T> {
    packed: Packed<Robot, T>,
    payload: T,
}

impl<T: Real> MechanismLanes<2, T> for PointLanes<T> {
    type Robot = Robot;

    fn pack(robots: &[&Robot]) -> Option<Self> {
        let packed = Packed::pack(robots)?;
        let payload = T::from_lanes(|l| packed.robot(l).payload_mass());
        Some(Self { packed, payload })
    }
    fn packed(&self) -> &Packed<Robot, T> {
        &self.packed
    }
    fn tips(&self, x: &Vector2<T>, out: &mut [Vector2<T>]) {
        out.fill(*x);
    }
    fn motions_from_trig(
        &self,
        trig: &[BranchTrig<T>],
        _x: &Vector2<T>,
        xdot: &Vector2<T>,
        out: &mut [BranchMotion<2, T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        for (i, (br, tr)) in self.branches().iter().zip(trig).enumerate() {
            check_regular_lanes(tr.sp, i, faults);
            out[i] = motion(br, tr, xdot);
        }
    }
    fn s_rows(
        &self,
        motions: &[BranchMotion<2, T>],
        _x: &Vector2<T>,
        out: &mut [SMatrix<T, 1, 2>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        let rows = self.branches().iter().zip(motions).zip(out.iter_mut());
        for (i, ((br, mo), row)) in rows.enumerate() {
            check_regular_lanes(mo.trig.sp, i, faults);
            *row = inverse_jacobian(br, &mo.trig).row(0).into_owned();
        }
    }
    /// The payload's terms of eq. (8): `m_p I`, `0`, `-m_p g` (as [`Robot`]'s).
    fn end_effector(&self, _x: &Vector2<T>, _xdot: &Vector2<T>) -> EndEffectorTerms<2, T> {
        let mp = self.payload;
        EndEffectorTerms {
            m: Matrix2::identity() * mp,
            c: Matrix2::zeros(),
            g: *self.gravity() * (-mp),
        }
    }
    /// The payload's column `X_r'' - g` (as [`Robot`]'s).
    fn end_effector_columns(
        &self,
        _x: &Vector2<T>,
        _xdot: &Vector2<T>,
        (_, xr_ddot): (&Vector2<T>, &Vector2<T>),
    ) -> EndEffectorList<Vector2<T>> {
        super::kinematics::payload_columns(xr_ddot, self.gravity())
    }

    /// cond(S), infinite where a branch is singular, and the smallest `|sin phi|`, in lanes
    /// (the closed-form eigenvalues of a point robot's `S^T S`, operation for operation).
    fn singularity_from_trig(
        &self,
        trig: &[BranchTrig<T>],
        _x: &Vector2<T>,
    ) -> [SingularityMeasure; LANES] {
        let n = self.n();
        let mut rows = [nalgebra::RowVector2::<T>::zeros(); MAX_BRANCHES];
        for (r, (br, t)) in rows.iter_mut().zip(self.branches().iter().zip(trig)) {
            *r = inverse_jacobian(br, t).row(0).into_owned();
        }
        // A point robot's task metric is the identity: S needs no scaling.
        measures(cond_of(&rows[..n]), trig)
    }
}

/// Each lane's distance to a singularity from its cond(S) in lanes and the branches' sines and
/// cosines (as [`Mechanism::singularity_from_trig`]: an infinite cond(S) where a branch is
/// singular, and the smallest `|sin phi_i|`).
pub(crate) fn measures<T: Real>(cond: T, trig: &[BranchTrig<T>]) -> [SingularityMeasure; LANES] {
    std::array::from_fn(|l| {
        let sp = trig.iter().map(|t| t.sp.lane(l));
        let regular = sp
            .clone()
            .enumerate()
            .all(|(i, s)| check_regular(s, i).is_ok());
        SingularityMeasure {
            cond_s: if regular { cond.lane(l) } else { f64::INFINITY },
            min_abs_sin_phi: sp.map(f64::abs).fold(f64::INFINITY, f64::min),
        }
    })
}

/// The scalar path's singularity check ([`check_regular`]) on every lane of `sp`.
pub fn check_regular_lanes<T: Real>(sp: T, index: usize, faults: &mut LaneFaults<ModelError>) {
    if sp
        .simd_abs()
        .simd_gt(T::of(super::BRANCH_SINGULAR_EPS))
        .all()
    {
        return;
    }
    for l in 0..LANES.min(T::LANES) {
        if let Err(e) = check_regular(sp.lane(l), index) {
            faults.set(l, e);
        }
    }
}

/// The scalar inverse kinematics' first check, lane by lane: a non-finite `X`.
fn check_finite_lanes<T: Real, const D: usize>(
    x: &SVector<T, D>,
    faults: &mut LaneFaults<ModelError>,
) {
    // `0 v` is zero exactly where `v` is finite (NaN for an infinity or a NaN).
    let zero = T::zero();
    if x.iter().all(|v| (*v * zero).simd_eq(zero).all()) {
        return;
    }
    for l in 0..LANES.min(T::LANES) {
        if !lane_of(x, l).iter().all(|v| v.is_finite()) {
            faults.set(
                l,
                ModelError::NonFinite {
                    what: "task coordinates X",
                },
            );
        }
    }
}
