//! The law of four runs in lanes: the neural PD or Slotine-Li in lanes ([`LaneLaw`]), or a
//! law each lane's own control loop samples, and which runs can be taken into lanes.

use super::Lane;
use crate::control::{
    ControlError, Controller, LaneObservation, NeuralPd, NeuralPdLanes, SlotineLi, SlotineLiLanes,
};
use crate::robot::{LaneFaults, MAX_BRANCHES, Mechanism, Real};
use crate::runner::ControlSampling;
use crate::runner::analytic::AnalyticSim;

/// How the lanes' law is evaluated.
// One per runner, read at every stage: boxing the large variant would only add an indirection.
#[allow(clippy::large_enum_variant)]
pub(super) enum LaneLaw<R: Mechanism<D>, const D: usize> {
    /// The neural PD in lanes (eqs. 18, 20), at the samples and, for its weights, at every
    /// stage.
    NeuralPd(NeuralPdLanes<Lane, R, D>),
    /// Slotine-Li in lanes, at the samples and, for its estimates, at every stage.
    SlotineLi(SlotineLiLanes<Lane, R, D>),
    /// A law without state, or a law with state behind a sensor model (whose state's rate is
    /// held from the sample, as its torque), sampled once per control period by each lane's
    /// own control loop (the scalar code: its sensors, drives and preload too); between samples
    /// there is nothing to evaluate, and the stages are the robot's alone, in lanes. (Any other
    /// law with state runs one at a time: its rate at every stage, lane by lane, was measured
    /// slower than alone.)
    EachLane,
}

/// A law with state that has a lane form.
pub(super) enum StateLaw<'a, R: Mechanism<D>, const D: usize> {
    NeuralPd(&'a NeuralPd<R, D>),
    SlotineLi(&'a SlotineLi<R, D>),
}

impl<R: Mechanism<D>, const D: usize> LaneLaw<R, D> {
    /// The lane form of `laws` (all of one law), or `None`.
    pub(super) fn of(laws: &[StateLaw<R, D>]) -> Option<Self> {
        let npd: Option<Vec<_>> = laws
            .iter()
            .map(|l| match l {
                StateLaw::NeuralPd(law) => Some(*law),
                StateLaw::SlotineLi(_) => None,
            })
            .collect();
        if let Some(npd) = npd {
            return Some(LaneLaw::NeuralPd(NeuralPdLanes::pack(&npd)?));
        }
        let slotine: Vec<_> = laws
            .iter()
            .map(|l| match l {
                StateLaw::SlotineLi(law) => Some(*law),
                StateLaw::NeuralPd(_) => None,
            })
            .collect::<Option<_>>()?;
        Some(LaneLaw::SlotineLi(SlotineLiLanes::pack(&slotine)?))
    }

    /// The law's torque into `tau` and its state's rate into `rate` at `obs` (nothing for a
    /// law sampled lane by lane).
    pub(super) fn evaluate(
        &self,
        obs: &LaneObservation<Lane, D>,
        state: &[Lane],
        (tau, rate): (&mut [Lane], &mut [Lane]),
        faults: &mut LaneFaults<ControlError>,
    ) {
        match self {
            LaneLaw::NeuralPd(law) => {
                let mut model = LaneFaults::default();
                law.evaluate(obs, state, tau, rate, &mut model);
                faults.merge(model);
            }
            LaneLaw::SlotineLi(law) => law.evaluate(obs, state, tau, rate, faults),
            LaneLaw::EachLane => {}
        }
    }

    /// The state's rate alone into `rate` at a stage's `obs` (as the scalar law's `rate`).
    pub(super) fn rate(
        &self,
        obs: &LaneObservation<Lane, D>,
        state: &[Lane],
        rate: &mut [Lane],
        faults: &mut LaneFaults<ControlError>,
    ) {
        match self {
            LaneLaw::NeuralPd(law) => {
                let mut model = LaneFaults::default();
                law.rate(obs, state, rate, &mut model);
                faults.merge(model);
            }
            LaneLaw::SlotineLi(law) => {
                let mut tau = [Lane::of(0.0); MAX_BRANCHES];
                let m = law.actuators();
                law.evaluate(obs, state, &mut tau[..m], rate, faults);
            }
            LaneLaw::EachLane => {}
        }
    }

    /// Whether the law reads the joint angles (the neural PD's network).
    pub(super) fn reads_angles(&self) -> bool {
        matches!(self, LaneLaw::NeuralPd(_))
    }
}

/// Whether the runner can take a run whose law it samples lane by lane: a law without state,
/// or with state behind a sensor model (its rate held between samples), sampled and held,
/// without disturbances, not yet stepped.
pub(super) fn each_lane<R: Mechanism<D>, const D: usize>(sim: &AnalyticSim<R, D>) -> bool {
    let held = match sim.control.controller() {
        Controller::Static(_) => true,
        _ => sim.control.has_sensing(),
    };
    held && held_and_fresh(sim)
}

/// What every run in lanes needs: its law sampled and held, no disturbances, not yet stepped.
fn held_and_fresh<R: Mechanism<D>, const D: usize>(sim: &AnalyticSim<R, D>) -> bool {
    sim.sampling == ControlSampling::Zoh && sim.disturbances.is_empty() && sim.step_count == 0
}

/// The law with state of a run, when the runner can take it into a lane.
pub(super) fn lane_law<R: Mechanism<D>, const D: usize>(
    sim: &AnalyticSim<R, D>,
) -> Option<StateLaw<'_, R, D>> {
    let direct = sim.control.is_direct() && held_and_fresh(sim);
    let any = match sim.control.controller() {
        Controller::Adaptive(law) if direct => law.as_any()?,
        _ => return None,
    };
    match any.downcast_ref() {
        Some(law) => Some(StateLaw::NeuralPd(law)),
        None => any.downcast_ref().map(StateLaw::SlotineLi),
    }
}
