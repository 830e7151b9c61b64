//! Up to four point robots in the SIMD lanes of one core ([`PointLanes`]): the inverse
//! kinematics and branch motions of eqs. (4)-(5) for four states at once, by the same kernels
//! as [`Robot`]'s own (`branch_kinematics`), with the scalar path's checks made lane by lane.

use super::branch_kinematics::{
    check_reach, check_regular, inverse_jacobian, motion, reach, trig_at,
};
use super::jacobian::cond2_of;
use super::{
    BranchLanes, BranchMotion, BranchTrig, EndEffectorTerms, LANES, LaneFaults, MAX_BRANCHES,
    Mechanism, ModelError, Real, Robot, SingularityMeasure,
};
use nalgebra::{Matrix2, Vector2};
use simba::simd::SimdBool;

/// Point robots with the same number of branches, robot `l` in lane `l` of `T`.
#[derive(Debug, Clone)]
pub struct PointLanes<T> {
    robots: Vec<Robot>,
    branches: Vec<BranchLanes<T>>,
    gravity: Vector2<T>,
    damping: (T, T),
    payload: T,
}

/// Lane `l`'s value of a lane vector.
pub fn lane_of<T: Real>(v: &Vector2<T>, l: usize) -> Vector2<f64> {
    Vector2::new(v[0].lane(l), v[1].lane(l))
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

impl<T: Real> PointLanes<T> {
    /// `robots[l]` in lane `l`, the last repeated into the lanes beyond: `None` for no robot,
    /// more than the lanes, or robots with different numbers of branches.
    pub fn pack(robots: &[&Robot]) -> Option<Self> {
        let first = *robots.first()?;
        if robots.len() > T::LANES || robots.iter().any(|r| r.n() != first.n()) {
            return None;
        }
        let at = |l: usize| robots[l.min(robots.len() - 1)];
        let lanes = |f: &dyn Fn(&Robot) -> f64| T::from_lanes(|l| f(at(l)));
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
            payload: lanes(&|r| r.payload_mass()),
        })
    }

    /// Branches N.
    pub fn n(&self) -> usize {
        self.branches.len()
    }
    /// Lane `l`'s robot.
    pub fn robot(&self, l: usize) -> &Robot {
        &self.robots[l.min(self.robots.len() - 1)]
    }
    /// The branches in lanes.
    pub fn branches(&self) -> &[BranchLanes<T>] {
        &self.branches
    }
    /// Gravity, m/s^2.
    pub fn gravity(&self) -> &Vector2<T> {
        &self.gravity
    }
    /// Viscous joint damping `(active, passive)`, N m s/rad.
    pub fn damping(&self) -> (T, T) {
        self.damping
    }
    /// The payload's terms of eq. (8): `m_p I`, `0`, `-m_p g` (as [`Robot`]'s).
    pub fn end_effector(&self) -> EndEffectorTerms<2, T> {
        let mp = self.payload;
        EndEffectorTerms {
            m: Matrix2::identity() * mp,
            c: Matrix2::zeros(),
            g: self.gravity * (-mp),
        }
    }

    /// Every branch's sines and cosines at `X` into `out` ([`Mechanism::ik_trig`] lane by
    /// lane); a lane the scalar path would refuse gets its error in `faults`.
    pub fn ik_trig(
        &self,
        x: &Vector2<T>,
        out: &mut [BranchTrig<T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        for (i, (br, t)) in self.branches.iter().zip(out.iter_mut()).enumerate() {
            let r = reach(br, x);
            // Every lane well inside the workspace (a non-finite X gives a non-finite cos phi):
            // nothing for the scalar check to refuse.
            let c = r.cos_phi();
            if (c.simd_abs().simd_lt(T::of(1.0)) & r.r2().simd_gt(T::of(1e-9))).all() {
                *t = trig_at(br, &r);
                continue;
            }
            for l in 0..LANES.min(T::LANES) {
                let lane = r.lane(l);
                if let Err(e) = check_reach(&self.robot(l).branches()[i], &lane_of(x, l), &lane, i)
                {
                    faults.set(l, e);
                }
            }
            *t = trig_at(br, &r);
        }
    }

    /// Every branch's rates, `W_i` and `W_i'` at `X'` from its sines and cosines
    /// ([`Mechanism::motions_from_trig`] lane by lane).
    pub fn motions_from_trig(
        &self,
        trig: &[BranchTrig<T>],
        xdot: &Vector2<T>,
        out: &mut [BranchMotion<2, T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        for (i, (br, tr)) in self.branches.iter().zip(trig).enumerate() {
            check_regular_lanes(tr.sp, i, faults);
            out[i] = motion(br, tr, xdot);
        }
    }

    /// [`PointLanes::ik_trig`] then [`PointLanes::motions_from_trig`].
    pub fn motions(
        &self,
        x: &Vector2<T>,
        xdot: &Vector2<T>,
        out: &mut [BranchMotion<2, T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        let mut trig = [BranchTrig::<T>::default(); MAX_BRANCHES];
        let n = self.n();
        self.ik_trig(x, &mut trig[..n], faults);
        self.motions_from_trig(&trig[..n], xdot, out, faults);
    }
}

impl<T: Real> PointLanes<T> {
    /// Each lane's distance to a singularity at the branches' sines and cosines `trig`
    /// ([`Mechanism::singularity_from_trig`] of its robot, value for value: cond(S), infinite
    /// where a branch is singular, and the smallest `|sin phi|`).
    pub fn singularity_from_trig(&self, trig: &[BranchTrig<T>]) -> [SingularityMeasure; LANES] {
        let n = self.n();
        let mut rows = [nalgebra::RowVector2::<T>::zeros(); MAX_BRANCHES];
        for (r, (br, t)) in rows.iter_mut().zip(self.branches.iter().zip(trig)) {
            *r = inverse_jacobian(br, t).row(0).into_owned();
        }
        // A point robot's task metric is the identity: S needs no scaling.
        let cond = cond2_of(&rows[..n]);
        std::array::from_fn(|l| {
            let sp = trig[..n].iter().map(|t| t.sp.lane(l));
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
