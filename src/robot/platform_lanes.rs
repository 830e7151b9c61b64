//! Up to four platform robots in the SIMD lanes of one core ([`PlatformLanes`]): the
//! platform's kernels (`platform_kinematics`) on four poses at once. Each lane's `R(psi)` is
//! found by libm's `sin_cos` on the lane's own `psi`, as the scalar robot finds it, so every
//! lane computes the scalar path's bits.

use super::jacobian::cond_of;
use super::lanes::{MechanismLanes, Packed, check_regular_lanes, measures};
use super::platform::rotation;
use super::platform_kinematics::{
    PlatformMass, platform_columns_of, platform_motion, platform_s_row, platform_terms_of, point_at,
};
use super::{
    BranchMotion, BranchTrig, EndEffectorList, EndEffectorTerms, LANES, LaneFaults, MAX_BRANCHES,
    Mechanism, ModelError, PlatformRobot, Real, SingularityMeasure,
};
use nalgebra::{Matrix2, RowVector3, Vector2, Vector3};

/// Platform robots with the same number of branches, robot `l` in lane `l`.
#[derive(Debug, Clone)]
pub struct PlatformLanes<T> {
    packed: Packed<PlatformRobot, T>,
    /// Each branch's attachment point `c_i` in the platform's frame, m.
    attach: Vec<Vector2<T>>,
    mass: PlatformMass<T>,
    /// The task metric's scale `(1, 1, L)` ([`Mechanism::task_scale`]).
    scale: Vector3<T>,
}

impl<T: Real> PlatformLanes<T> {
    /// Each lane's `R(psi)` (libm's sine and cosine of the lane's `psi`).
    fn rotation(&self, psi: T) -> Matrix2<T> {
        let rot: [Matrix2<f64>; LANES] =
            std::array::from_fn(|l| rotation(psi.lane(l.min(T::LANES - 1))));
        Matrix2::from_fn(|i, j| T::from_lanes(|l| rot[l][(i, j)]))
    }
}

impl<T: Real> MechanismLanes<3, T> for PlatformLanes<T> {
    type Robot = PlatformRobot;

    fn pack(robots: &[&PlatformRobot]) -> Option<Self> {
        let packed = Packed::pack(robots)?;
        let lanes = |f: &dyn Fn(&PlatformMass<f64>) -> f64| {
            T::from_lanes(|l| f(&packed.robot(l).mass_properties()))
        };
        let mass = PlatformMass {
            mass: lanes(&|p| p.mass),
            com: Vector2::new(lanes(&|p| p.com[0]), lanes(&|p| p.com[1])),
            inertia: lanes(&|p| p.inertia),
        };
        let attach = (0..packed.robot(0).platform_branches().len())
            .map(|i| {
                let c =
                    |k: usize| T::from_lanes(|l| packed.robot(l).platform_branches()[i].attach[k]);
                Vector2::new(c(0), c(1))
            })
            .collect();
        let scale = Vector3::from_fn(|k, _| T::from_lanes(|l| packed.robot(l).task_scale()[k]));
        Some(Self {
            packed,
            attach,
            mass,
            scale,
        })
    }
    fn packed(&self) -> &Packed<PlatformRobot, T> {
        &self.packed
    }
    fn tips(&self, x: &Vector3<T>, out: &mut [Vector2<T>]) {
        let rot = self.rotation(x[2]);
        for (o, c) in out.iter_mut().zip(&self.attach) {
            *o = point_at(x, &rot, c);
        }
    }
    fn motions_from_trig(
        &self,
        trig: &[BranchTrig<T>],
        x: &Vector3<T>,
        xdot: &Vector3<T>,
        out: &mut [BranchMotion<3, T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        let rot = self.rotation(x[2]);
        let branches = self.branches().iter().zip(&self.attach).zip(trig);
        for (i, ((br, c), t)) in branches.enumerate() {
            check_regular_lanes(t.sp, i, faults);
            out[i] = platform_motion(br, t, (&rot, c), xdot);
        }
    }
    fn s_rows(
        &self,
        motions: &[BranchMotion<3, T>],
        x: &Vector3<T>,
        out: &mut [RowVector3<T>],
        faults: &mut LaneFaults<ModelError>,
    ) {
        let rot = self.rotation(x[2]);
        let branches = self.branches().iter().zip(&self.attach).zip(motions);
        for (i, (((br, c), mo), row)) in branches.zip(out.iter_mut()).enumerate() {
            check_regular_lanes(mo.trig.sp, i, faults);
            *row = platform_s_row(br, &mo.trig, (&rot, c));
        }
    }
    /// cond(S) in the task metric, infinite where a branch is singular, and the smallest
    /// `|sin phi|`, in lanes (the scalar robot's `S` rows, scaled, and the Jacobi eigenvalues of
    /// `S^T S`, operation for operation).
    fn singularity_from_trig(
        &self,
        trig: &[BranchTrig<T>],
        x: &Vector3<T>,
    ) -> [SingularityMeasure; LANES] {
        let rot = self.rotation(x[2]);
        let mut rows = [RowVector3::<T>::zeros(); MAX_BRANCHES];
        let branches = self.branches().iter().zip(&self.attach).zip(trig);
        for (row, ((br, c), t)) in rows.iter_mut().zip(branches) {
            let s = platform_s_row(br, t, (&rot, c));
            *row = RowVector3::from_fn(|_, j| s[j] / self.scale[j]);
        }
        measures(cond_of(&rows[..trig.len()]), trig)
    }
    fn end_effector(&self, x: &Vector3<T>, xdot: &Vector3<T>) -> EndEffectorTerms<3, T> {
        platform_terms_of(&self.mass, &self.rotation(x[2]), xdot[2], self.gravity())
    }
    fn end_effector_columns(
        &self,
        x: &Vector3<T>,
        xdot: &Vector3<T>,
        xr: (&Vector3<T>, &Vector3<T>),
    ) -> EndEffectorList<Vector3<T>> {
        let rot = self.rotation(x[2]);
        EndEffectorList {
            values: platform_columns_of(&rot, xdot[2], xr, self.gravity()),
            count: 4,
        }
    }
}
