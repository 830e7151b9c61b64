//! Four analytic closed loops in the SIMD lanes of one core ([`AnalyticLanes`]): the neural PD
//! law (eqs. 18, 20), Slotine-Li's adaptive law or a law each lane samples by its own control
//! loop on robots of any kind, eq. (8) integrated by RK4 with the law sampled and held, as
//! [`AnalyticSim`] does it for one, by the same kernels (the branch kinematics, eq. 8's
//! assembly and solve, the laws' terms) with `T` four `f64` in lanes. Which law and how
//! (`law`), the stages between samples (`stages`), the step and its bookkeeping (here).
//!
//! Each lane keeps its own [`AnalyticSim`] for everything that is bookkeeping (the control
//! loop's limits and counts, the continuous angles, the fault monitor, the samples), so every
//! check and every recorded value is the scalar runner's own; a lane that faults stops alone,
//! with the scalar run's fault, and the others go on. A lane's values never depend on its
//! neighbours', so a sample gives the same numbers whichever samples share its core.

mod law;
mod stages;

use law::{LaneLaw, StateLaw, each_lane, lane_law};
use stages::ClosedLoopLanes;

use super::analytic::AnalyticSim;
use super::recording::Recording;
use super::{Fault, RunOutcome, SampleSink, SetupError, Stop};
use crate::control::{ControlError, LaneObservation};
use crate::model::Rk4;
use crate::robot::{
    BranchMotion, BranchTrig, Configuration, F64x4, LANES, LaneFaults, MAX_BRANCHES, Mechanism,
    MechanismLanes, ModelError, Real, Robot, continued_angles, trig_lane,
};
use nalgebra::SVector;

type Lane = F64x4;

/// Up to [`LANES`] analytic runs of one law on robots of one kind, integrated together.
pub struct AnalyticLanes<R: Mechanism<D> = Robot, const D: usize = 2> {
    sims: Vec<AnalyticSim<R, D>>,
    robot: R::Lanes<Lane>,
    law: LaneLaw<R, D>,
    y: Vec<Lane>,
    rk: Rk4<Lane>,
    motions: [BranchMotion<D, Lane>; MAX_BRANCHES],
    /// The branches' sines and cosines at the current `X` (the step's own inverse kinematics).
    trig: [BranchTrig<Lane>; MAX_BRANCHES],
    /// The RK4 stages' sines and cosines (a buffer).
    stage_trig: [BranchTrig<Lane>; MAX_BRANCHES],
    rate: Vec<Lane>,
    /// One lane's weight rate, handed to its run at a sample.
    rate_lane: Vec<f64>,
    live: [bool; LANES],
}

/// The task-space vector `v[offset..offset + D]` of every lane.
fn task_lanes<const D: usize>(v: &[Lane], offset: usize) -> SVector<Lane, D> {
    SVector::from_fn(|k, _| v[offset + k])
}

impl<R: Mechanism<D>, const D: usize> AnalyticLanes<R, D> {
    /// Runs `sims` (1 to [`LANES`], not yet stepped) in lanes, or gives them back when they
    /// cannot share them. The neural PD with a diagonal `Kv` and Slotine-Li resolving by least
    /// norm (either without a sensor model or a preload; a drive model is each run's own) run in
    /// lanes, law and all; a law without state (with its sensors, drives and preload) is sampled
    /// lane by lane by each run's own control loop, the dynamics in lanes. They give back another law with state,
    /// runs of different laws with state, disturbances, `continuous` sampling, and runs that
    /// differ in step, control period, branches, network shape or parameter count.
    pub fn pack(sims: Vec<AnalyticSim<R, D>>) -> Result<Self, Vec<AnalyticSim<R, D>>> {
        match Self::lanes_of(&sims) {
            Some((robot, law)) => Ok(Self::new(sims, robot, law)),
            None => Err(sims),
        }
    }

    #[allow(clippy::type_complexity)]
    fn lanes_of(sims: &[AnalyticSim<R, D>]) -> Option<(R::Lanes<Lane>, LaneLaw<R, D>)> {
        let first = sims.first()?;
        let same = |s: &AnalyticSim<R, D>| {
            s.dt == first.dt && s.substeps == first.substeps && s.y.len() == first.y.len()
        };
        if sims.len() > LANES || !sims.iter().all(same) {
            return None;
        }
        let laws: Option<Vec<StateLaw<R, D>>> = sims.iter().map(lane_law).collect();
        let law = match laws {
            Some(laws) => LaneLaw::of(&laws)?,
            None if sims.iter().all(each_lane) => LaneLaw::EachLane,
            None => return None,
        };
        let robots: Vec<&R> = sims.iter().map(|s| &s.robot).collect();
        let robot = R::Lanes::<Lane>::pack(&robots)?;
        Some((robot, law))
    }

    fn new(sims: Vec<AnalyticSim<R, D>>, robot: R::Lanes<Lane>, law: LaneLaw<R, D>) -> Self {
        let dim = sims[0].y.len();
        let mut live = [false; LANES];
        live[..sims.len()].fill(true);
        let mut lanes = Self {
            y: vec![Lane::of(0.0); dim],
            rk: Rk4::new(dim),
            motions: [BranchMotion::default(); MAX_BRANCHES],
            trig: [BranchTrig::default(); MAX_BRANCHES],
            stage_trig: [BranchTrig::default(); MAX_BRANCHES],
            rate: vec![Lane::of(0.0); dim - 2 * D],
            rate_lane: vec![0.0; dim - 2 * D],
            sims,
            robot,
            law,
            live,
        };
        lanes.load_state();
        lanes.trig = lanes.trig_lanes();
        lanes
    }

    /// The runs, lane by lane (each with its state, control loop and counts).
    pub fn sims(&self) -> &[AnalyticSim<R, D>] {
        &self.sims
    }

    /// The lane a lane index reads: itself while live, else the first live one (a stopped or
    /// padding lane computes a live lane's values, which nobody reads).
    fn source(&self, l: usize) -> usize {
        match l < self.sims.len() && self.live[l] {
            true => l,
            false => (0..self.sims.len()).find(|k| self.live[*k]).unwrap_or(0),
        }
    }

    /// The state's rate each run's control loop holds from its sample, in lanes.
    fn load_held_rate(&mut self) {
        let src: [usize; LANES] = std::array::from_fn(|l| self.source(l));
        for (k, v) in self.rate.iter_mut().enumerate() {
            *v = Lane::from_lanes(|l| self.sims[src[l]].control.rate()[k]);
        }
    }

    /// `y` in lanes from the runs' own states.
    fn load_state(&mut self) {
        let src: [usize; LANES] = std::array::from_fn(|l| self.source(l));
        for (k, v) in self.y.iter_mut().enumerate() {
            *v = Lane::from_lanes(|l| self.sims[src[l]].y[k]);
        }
    }

    /// A lane's value of a lane vector.
    fn trig_lanes(&self) -> [BranchTrig<Lane>; MAX_BRANCHES] {
        let src: [usize; LANES] = std::array::from_fn(|l| self.source(l));
        let mut out = [BranchTrig::<Lane>::default(); MAX_BRANCHES];
        for (i, t) in out.iter_mut().enumerate().take(self.robot.n()) {
            let of =
                |f: fn(&BranchTrig) -> f64| Lane::from_lanes(|l| f(&self.sims[src[l]].trig[i]));
            *t = BranchTrig {
                s1: of(|t| t.s1),
                c1: of(|t| t.c1),
                s12: of(|t| t.s12),
                c12: of(|t| t.c12),
                sp: of(|t| t.sp),
                cp: of(|t| t.cp),
            };
        }
        out
    }
}

/// A control sample evaluated in lanes: each lane's angles, the torques, and the lanes'
/// refusals (of the branch motions, of the law).
struct Evaluated<'a> {
    q: &'a [Configuration; LANES],
    tau: &'a [Lane],
    faults: (LaneFaults<ModelError>, LaneFaults<ControlError>),
}

/// Records lane `l`'s first fault.
fn fault_once(faults: &mut [Option<Fault>; LANES], l: usize, fault: impl FnOnce() -> Fault) {
    if faults[l].is_none() {
        faults[l] = Some(fault());
    }
}

/// Each lane's `X_d`, `X_d'` and `X_d''` at `t` from its run's target.
fn references<R: Mechanism<D>, const D: usize>(
    sims: &[AnalyticSim<R, D>],
    src: &[usize; LANES],
    t: f64,
) -> [SVector<Lane, D>; 3] {
    let r: [crate::control::Reference<D>; LANES] =
        std::array::from_fn(|l| sims[src[l]].control.target().reference(t));
    let lanes = |f: fn(&crate::control::Reference<D>) -> &SVector<f64, D>| {
        SVector::from_fn(|k, _| Lane::from_lanes(|l| f(&r[l])[k]))
    };
    [lanes(|r| &r.x), lanes(|r| &r.xdot), lanes(|r| &r.xddot)]
}

impl<R: Mechanism<D>, const D: usize> AnalyticLanes<R, D> {
    /// Time, s (of the lanes still running).
    fn time(&self) -> f64 {
        self.sims[self.source(0)].time()
    }

    fn sources(&self) -> [usize; LANES] {
        std::array::from_fn(|l| self.source(l))
    }

    /// At a control-period boundary: the branch motions at the current state in lanes (the
    /// step's first stage starts from them), then the neural PD in lanes, or each live lane's
    /// law by its own control loop (as [`AnalyticSim`]'s sample: the observation, the law, the
    /// torque check).
    fn sample_control(&mut self, t: f64, faults: &mut [Option<Fault>; LANES]) {
        let n = self.robot.n();
        let (x, v) = (task_lanes(&self.y, 0), task_lanes(&self.y, D));
        let mut model = LaneFaults::default();
        let motions = &mut self.motions[..n];
        self.robot
            .motions_from_trig(&self.trig[..n], &x, &v, motions, &mut model);
        match &self.law {
            LaneLaw::NeuralPd(_) | LaneLaw::SlotineLi(_) => self.sample_law(t, model, faults),
            LaneLaw::EachLane => {
                let lanes = self.sims.iter_mut().zip(faults.iter_mut()).zip(self.live);
                for ((sim, fault), live) in lanes {
                    if live {
                        *fault = sim.sample_control(t).err();
                    }
                }
                self.load_held_rate();
            }
        }
    }

    /// The sample of a law in lanes at the branch motions in `self.motions` (`model`: their
    /// refusals): the law in lanes (each run's angles, as its own sample takes them), then each
    /// run's control-loop bookkeeping and torque check.
    fn sample_law(
        &mut self,
        t: f64,
        model: LaneFaults<ModelError>,
        faults: &mut [Option<Fault>; LANES],
    ) {
        let n = self.robot.n();
        let (x, v) = (task_lanes(&self.y, 0), task_lanes(&self.y, D));
        let src = self.sources();
        let sampled: [Configuration; LANES] =
            std::array::from_fn(|l| self.sims[src[l]].sampled_q());
        let mut q = [Lane::of(0.0); 2 * MAX_BRANCHES];
        if self.law.reads_angles() {
            for (k, qk) in q.iter_mut().enumerate().take(2 * n) {
                *qk = Lane::from_lanes(|l| sampled[l].as_slice()[k]);
            }
        }
        let [x_d, xd_dot, xd_ddot] = references(&self.sims, &src, t);
        let obs = LaneObservation {
            x,
            xdot: v,
            x_d,
            xd_dot,
            xd_ddot,
            q: &q[..2 * n],
            motions: &self.motions[..n],
        };
        let mut tau = [Lane::of(0.0); MAX_BRANCHES];
        let mut law = LaneFaults::default();
        let out = (&mut tau[..n], &mut self.rate[..]);
        self.law.evaluate(&obs, &self.y[2 * D..], out, &mut law);
        let sample = Evaluated {
            q: &sampled,
            tau: &tau[..n],
            faults: (model, law),
        };
        self.hand_out(t, sample, faults);
    }

    /// Each live lane's sample to its run: the law's fault, or its torque and weight rate into
    /// the run's control loop (its limits and counts) and the torque check.
    fn hand_out(&mut self, t: f64, sample: Evaluated, faults: &mut [Option<Fault>; LANES]) {
        let (model, law) = (sample.faults.0.into_array(), sample.faults.1.into_array());
        let (mut tau_l, mut rates_l) = ([0.0; MAX_BRANCHES], [0.0; MAX_BRANCHES]);
        let m = sample.tau.len();
        for l in 0..self.sims.len() {
            if !self.live[l] {
                continue;
            }
            if let Some(e) = &model[l] {
                fault_once(faults, l, || Fault::Model {
                    t,
                    source: e.clone(),
                });
                continue;
            }
            if let Some(e) = &law[l] {
                fault_once(faults, l, || Fault::Control {
                    t,
                    source: e.clone(),
                });
                continue;
            }
            for (o, v) in tau_l.iter_mut().zip(sample.tau) {
                *o = v.lane(l);
            }
            for (o, v) in self.rate_lane.iter_mut().zip(&self.rate) {
                *o = v.lane(l);
            }
            for (o, mo) in rates_l.iter_mut().zip(&self.motions[..m]) {
                *o = mo.theta_dot.lane(l);
            }
            let sim = &mut self.sims[l];
            let x_l = sim.x();
            let applied = sim.control.sample_evaluated(
                (&sample.q[l], &x_l),
                &rates_l[..m],
                (&tau_l[..m], &self.rate_lane),
            );
            if let Err(f) = sim.monitor.check_torque(applied, t) {
                faults[l] = Some(f);
            }
        }
    }
}

impl<R: Mechanism<D>, const D: usize> AnalyticLanes<R, D> {
    /// One step of `dt` for every running lane; each lane's fault, if it met one. A lane with a
    /// fault stops there (keeping its state before the step, or after it for a fault of the
    /// after-step checks, as [`AnalyticSim::step`] leaves it); the others go on.
    pub fn step(&mut self) -> [Option<Fault>; LANES] {
        let mut faults: [Option<Fault>; LANES] = Default::default();
        let t = self.time();
        let n = self.robot.n();
        let (dt, substeps) = (self.sims[0].dt, self.sims[0].substeps);
        let src = self.sources();
        let sampled = self.sims[src[0]].step_count.is_multiple_of(substeps);
        if sampled {
            self.sample_control(t, &mut faults);
        }
        let applied = self.actuate(t, dt, &mut faults);
        let mut held = [Lane::of(0.0); MAX_BRANCHES];
        for (i, h) in held.iter_mut().enumerate().take(n) {
            *h = Lane::from_lanes(|l| applied[src[l]][i]);
        }
        let mut q_ref = [Lane::of(0.0); 2 * MAX_BRANCHES];
        for (k, q) in q_ref.iter_mut().enumerate().take(2 * n) {
            *q = Lane::from_lanes(|l| self.sims[src[l]].q_ref.as_slice()[k]);
        }
        let mut sys = ClosedLoopLanes::<R, D> {
            robot: &self.robot,
            law: &self.law,
            sims: &self.sims,
            src,
            start: (&self.trig[..n], q_ref),
            held: &held[..n],
            held_rate: &self.rate,
            motions: &mut self.motions,
            stage_trig: &mut self.stage_trig,
            faults: &mut faults,
        };
        let rate = &self.rate;
        let _ = match sampled {
            true => self
                .rk
                .step_with_first(&mut sys, t, &mut self.y, dt, |sys, y, k1| {
                    sys.first_from_sample(t, y, k1, rate);
                    Ok(())
                }),
            false => self.rk.step(&mut sys, t, &mut self.y, dt),
        };
        self.finish_step(&q_ref, &mut faults);
        for (live, fault) in self.live.iter_mut().zip(&faults) {
            *live &= fault.is_none();
        }
        faults
    }

    /// Each running lane's torque over the step from its control loop (its drives, as
    /// [`AnalyticSim`]'s step, with the joint rates when they need them); none for a lane
    /// that met a fault at its sample.
    fn actuate(
        &mut self,
        t: f64,
        dt: f64,
        faults: &mut [Option<Fault>; LANES],
    ) -> [[f64; MAX_BRANCHES]; LANES] {
        let n = self.robot.n();
        let mut applied = [[0.0; MAX_BRANCHES]; LANES];
        let lanes = self.sims.iter_mut().zip(faults.iter_mut()).zip(self.live);
        for (((sim, fault), live), a) in lanes.zip(applied.iter_mut()) {
            if !live || fault.is_some() {
                continue;
            }
            let rates = match sim.control.drives_need_rates() {
                true => match sim.observe_now(t) {
                    Ok(obs) => Some(obs.qdot),
                    Err(f) => {
                        *fault = Some(f);
                        continue;
                    }
                },
                false => None,
            };
            a[..n].copy_from_slice(sim.control.actuate(rates.as_ref().map(|q| q.active()), dt));
        }
        applied
    }

    /// Whether lane `l` is still running (no fault, not interrupted).
    pub fn running(&self, l: usize) -> bool {
        self.live.get(l).copied().unwrap_or(false) && l < self.sims.len()
    }

    /// After the step: the inverse kinematics, the principal angles and their continuation
    /// from the step's start (`q_ref`) in lanes, then each live lane without a fault takes its
    /// state and its runner's checks (as [`AnalyticSim`]'s own after a step).
    fn finish_step(&mut self, q_ref: &[Lane], faults: &mut [Option<Fault>; LANES]) {
        let n = self.robot.n();
        let x = task_lanes(&self.y, 0);
        let mut ik = LaneFaults::default();
        self.robot.ik_trig(&x, &mut self.trig[..n], &mut ik);
        let ik = ik.into_array();
        let measures = self.robot.singularity_from_trig(&self.trig[..n], &x);
        let angles = continued_angles(&self.trig[..n], &q_ref[..2 * n]);
        let lanes = self.sims.iter_mut().zip(faults.iter_mut()).zip(self.live);
        for (l, ((sim, fault), live)) in lanes.enumerate() {
            if !live || fault.is_some() {
                continue;
            }
            for (s, v) in sim.y.iter_mut().zip(&self.y) {
                *s = v.lane(l);
            }
            sim.step_count += 1;
            let t = sim.time();
            *fault = super::check_finite(&sim.y[..2 * D], "state", t)
                .and_then(|()| match &ik[l] {
                    Some(e) => Err(Fault::Model {
                        t,
                        source: e.clone(),
                    }),
                    None => Ok(()),
                })
                .and_then(|()| {
                    for (i, tr) in sim.trig[..n].iter_mut().enumerate() {
                        *tr = trig_lane(&self.trig[i], l);
                    }
                    let lane = |v: &[Lane]| {
                        let q: [f64; 2 * MAX_BRANCHES] = std::array::from_fn(|k| v[k].lane(l));
                        Configuration::from_slice(&q[..2 * n])
                    };
                    let of = |v| lane(v).map_err(|source| Fault::Model { t, source });
                    sim.after_angles(t, (of(&angles.0)?, of(&angles.1)?), measures[l])
                })
                .err();
        }
    }

    /// Runs every lane for `duration` s into its own sink, recording as
    /// [`super::Simulation::run_into`] does (the start, every `record_every` steps, the last, and
    /// the state a fault or an interruption left); each lane's outcome.
    pub fn run_into(
        &mut self,
        duration: f64,
        record_every: usize,
        sinks: &mut [&mut dyn SampleSink<D>],
    ) -> Result<Vec<RunOutcome<()>>, SetupError> {
        if sinks.len() != self.sims.len() {
            return Err(super::error::setting(
                "sinks",
                format!(
                    "needs one per lane ({}), got {}",
                    self.sims.len(),
                    sinks.len()
                ),
            ));
        }
        let steps = super::steps_of(duration, self.sims[0].dt, record_every)?;
        let mut stops: Vec<Stop> = vec![Stop::Finished; self.sims.len()];
        let mut recordings: Vec<Recording> = (0..self.sims.len())
            .map(|_| Recording::new(steps, record_every as u64))
            .collect();
        for k in 0..steps {
            let running = self.live;
            // The start's samples, before the first step only (no allocation per step).
            let mut first: Vec<_> = match k {
                0 => self.sims.iter().map(Recording::before).collect(),
                _ => Vec::new(),
            };
            let faults = self.step();
            for (l, (recording, fault)) in recordings.iter_mut().zip(faults).enumerate() {
                let before = first.get_mut(l).and_then(Option::take);
                if !running[l] {
                    continue;
                }
                let (sim, sink) = (&self.sims[l], &mut *sinks[l]);
                let result = fault.map_or(Ok(()), Err);
                let stop = recording
                    .stepped(before, result, sim, sink)
                    .or_else(|| recording.due(k, sim, sink));
                if let Some(stop) = stop {
                    (stops[l], self.live[l]) = (stop, false);
                }
            }
            if !self.live.iter().any(|l| *l) {
                break;
            }
        }
        Ok(stops
            .into_iter()
            .zip(&self.sims)
            .map(|(stop, sim)| RunOutcome {
                trace: (),
                stop,
                saturation: sim.control.stats().clone(),
            })
            .collect())
    }
}
