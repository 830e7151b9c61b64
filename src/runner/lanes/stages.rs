//! The right-hand side of four closed loops in lanes between control samples
//! ([`ClosedLoopLanes`]): eq. (8) under the held torques and the law's state rate, each lane's
//! refusals recorded as its scalar run's faults.

use super::law::LaneLaw;
use super::{Lane, fault_once, references, task_lanes};
use crate::control::LaneObservation;
use crate::model::{OdeSystem, forward_dynamics_lanes};
use crate::robot::{
    BranchMotion, BranchTrig, LANES, LaneFaults, MAX_BRANCHES, Mechanism, MechanismLanes, Real,
};
use crate::runner::Fault;
use crate::runner::analytic::AnalyticSim;
use nalgebra::SVector;

/// Eq. (8) with the law's weights in lanes, under held torques: [`AnalyticSim`]'s closed loop.
pub(super) struct ClosedLoopLanes<'a, R: Mechanism<D>, const D: usize> {
    pub(super) robot: &'a R::Lanes<Lane>,
    pub(super) law: &'a LaneLaw<R, D>,
    pub(super) sims: &'a [AnalyticSim<R, D>],
    pub(super) src: [usize; LANES],
    /// The sines and cosines at the step's start and the continuous angles there, in lanes:
    /// each stage's angles continue from them.
    pub(super) start: (&'a [BranchTrig<Lane>], [Lane; 2 * MAX_BRANCHES]),
    pub(super) held: &'a [Lane],
    /// The state's rate held from the sample (a law sampled lane by lane).
    pub(super) held_rate: &'a [Lane],
    pub(super) motions: &'a mut [BranchMotion<D, Lane>],
    /// A stage's sines and cosines (the runner's buffer: zeroing one per stage was a fiftieth
    /// of a lane step).
    pub(super) stage_trig: &'a mut [BranchTrig<Lane>],
    pub(super) faults: &'a mut [Option<Fault>; LANES],
}

impl<R: Mechanism<D>, const D: usize> ClosedLoopLanes<'_, R, D> {
    /// Each lane's faults of a stage at `t` as the scalar runner's (`as_fault`).
    fn record<E>(&mut self, faults: LaneFaults<E>, as_fault: impl Fn(E) -> Fault) {
        for (l, e) in faults
            .into_array()
            .into_iter()
            .enumerate()
            .take(self.sims.len())
        {
            if let Some(e) = e {
                fault_once(self.faults, l, || as_fault(e));
            }
        }
    }

    /// The angles the law sees at a stage into `q`: each lane's continued from its run's step
    /// start (as [`AnalyticSim`]'s stages take them).
    fn stage_angles(&self, q: &mut [Lane]) {
        let n = self.robot.n();
        let (trig, q_ref) = &self.start;
        for i in 0..n {
            let at = (q_ref[i], q_ref[n + i]);
            (q[i], q[n + i]) = self.motions[i].trig.angles_near(&trig[i], at);
        }
    }

    /// `X'` and `X''` (eq. 8) under the held torques into `dy[..2D]`.
    fn dynamics(&mut self, t: f64, y: &[Lane], dy: &mut [Lane]) {
        let n = self.robot.n();
        let (x, v) = (task_lanes(y, 0), task_lanes(y, D));
        let mut faults = LaneFaults::default();
        let a = forward_dynamics_lanes(
            self.robot,
            &self.motions[..n],
            (&x, &v),
            self.held,
            &SVector::zeros(),
            &mut faults,
        );
        self.record(faults, |source| Fault::Model { t, source });
        dy[..D].copy_from_slice(&y[D..2 * D]);
        dy[D..2 * D].copy_from_slice(a.as_slice());
    }

    /// The first stage of a step that began with a control sample: the sample's motions and
    /// weight rate (as the scalar runner's).
    pub(super) fn first_from_sample(&mut self, t: f64, y: &[Lane], dy: &mut [Lane], rate: &[Lane]) {
        dy[2 * D..].copy_from_slice(rate);
        self.dynamics(t, y, dy);
    }
}

impl<R: Mechanism<D>, const D: usize> OdeSystem<Lane> for ClosedLoopLanes<'_, R, D> {
    type Error = std::convert::Infallible;
    fn rhs(&mut self, t: f64, y: &[Lane], dy: &mut [Lane]) -> Result<(), Self::Error> {
        let n = self.robot.n();
        let (x, v) = (task_lanes(y, 0), task_lanes(y, D));
        let mut faults = LaneFaults::default();
        let trig = &mut self.stage_trig[..n];
        self.robot.ik_trig(&x, trig, &mut faults);
        self.robot
            .motions_from_trig(trig, &x, &v, &mut self.motions[..n], &mut faults);
        self.record(faults, |source| Fault::Model { t, source });
        match self.law {
            // A law sampled lane by lane has nothing to evaluate between samples.
            LaneLaw::EachLane => dy[2 * D..].copy_from_slice(self.held_rate),
            _ => self.state_rate(t, (x, v), &y[2 * D..], &mut dy[2 * D..]),
        }
        self.dynamics(t, y, dy);
        Ok(())
    }
}

impl<R: Mechanism<D>, const D: usize> ClosedLoopLanes<'_, R, D> {
    /// The law's state rate (the neural PD's weights, eq. 20; Slotine-Li's estimates) at a
    /// stage into `rate`.
    fn state_rate(
        &mut self,
        t: f64,
        (x, xdot): (SVector<Lane, D>, SVector<Lane, D>),
        state: &[Lane],
        rate: &mut [Lane],
    ) {
        let n = self.robot.n();
        let mut q = [Lane::of(0.0); 2 * MAX_BRANCHES];
        if self.law.reads_angles() {
            self.stage_angles(&mut q[..2 * n]);
        }
        let [x_d, xd_dot, xd_ddot] = references(self.sims, &self.src, t);
        let obs = LaneObservation {
            x,
            xdot,
            x_d,
            xd_dot,
            xd_ddot,
            q: &q[..2 * n],
            motions: &self.motions[..n],
        };
        let mut faults = LaneFaults::default();
        self.law.rate(&obs, state, rate, &mut faults);
        self.record(faults, |source| Fault::Control { t, source });
    }
}
