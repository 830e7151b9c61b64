//! The analytic closed loop: eq. (8) integrated by RK4 with the controller in the loop, for
//! every kind of robot.
//!
//! The state is `[X, X', controller state]` (`X` of dimension `D`). With [`ControlSampling::ZeroOrderHold`] (the
//! default) the torque is sampled at the start of every control period and held over it, like a
//! digital controller and like the engine plugin; the controller's internal state (the weights
//! of eq. 20) is integrated in the same RK4 step, its rate evaluated at every stage. With
//! [`ControlSampling::Continuous`] the torque is re-evaluated at every stage instead (the
//! paper's continuous-time law).

use super::error::setting;
use super::{
    Disturbances, Fault, FaultMonitor, Limits, ModelKind, RobotState, Sample, SetupError,
    Simulation, record_sample,
};
use crate::control::{ControlLoop, JointTrig, Observation};
use crate::model::{OdeSystem, Rk4, forward_dynamics_with};
use crate::robot::{
    BranchMotion, BranchTrig, Configuration, MAX_BRANCHES, Mechanism, ModelError, Robot,
    SingularityMeasure, continued_angles,
};
use nalgebra::{SVector, Vector2};

/// How the analytic runner samples the law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum ControlSampling {
    /// Sampled once per control period and held (a digital controller; the engine's scheme).
    #[default]
    Zoh,
    /// Re-evaluated at every RK4 stage: the paper's continuous-time law.
    Continuous,
}

/// The analytic model in closed loop with one controller.
pub struct AnalyticSim<R = Robot, const D: usize = 2> {
    pub(super) robot: R,
    pub(super) control: ControlLoop<D>,
    pub(super) y: Vec<f64>,
    pub(super) q_ref: Configuration,
    /// The branches' sines and cosines at the current `X` and the principal angles they give,
    /// from the step's own inverse kinematics: the next sample starts from them.
    pub(super) trig: [BranchTrig; MAX_BRANCHES],
    pub(super) raw_q: Configuration,
    pub(super) rk: Rk4,
    pub(super) dt: f64,
    pub(super) substeps: u64,
    pub(super) step_count: u64,
    pub(super) motions: [BranchMotion<D>; MAX_BRANCHES],
    pub(super) sampling: ControlSampling,
    pub(super) monitor: FaultMonitor,
    /// cond(S) at the current state, from the step's own singularity check.
    pub(super) cond_s: f64,
    pub(super) disturbances: Disturbances,
    /// The robot as described (before any payload picked up).
    pub(super) unloaded: R,
    /// The payload picked up so far, kg.
    pub(super) carried: f64,
}

struct ClosedLoop<'a, R, const D: usize> {
    robot: &'a R,
    control: &'a ControlLoop<D>,
    held: &'a [f64],
    /// The angles at the start of the step and their sines and cosines: each stage's angles
    /// continue from them.
    q_ref: &'a Configuration,
    ref_trig: &'a [BranchTrig],
    continuous: bool,
    motions: &'a mut [BranchMotion<D>],
    /// The external force on the end effector over this step (for a platform a wrench: the
    /// force at its origin, no moment about it).
    force: SVector<f64, D>,
    /// With sensing in the loop the law saw a measurement, not the RK4 stage's state: its
    /// weights' rate is held from the sample, like its torque (the engine's scheme).
    held_rate: bool,
}

/// The continuous `q` and `q'` of solved branch motions: the angles `q_ref` (with sines and
/// cosines `ref_trig`) continued by the small rotations since.
fn joint_state<const D: usize>(
    motions: &[BranchMotion<D>],
    q_ref: &Configuration,
    ref_trig: &[BranchTrig],
) -> Result<(Configuration, Configuration), ModelError> {
    let n = motions.len();
    let mut q = Configuration::zeros(n)?;
    let mut qd = Configuration::zeros(n)?;
    for (i, (mo, at)) in motions.iter().zip(ref_trig).enumerate() {
        let (theta, phi) = mo.trig.angles_near(at, (q_ref.theta(i), q_ref.phi(i)));
        q.set(i, theta, phi);
        qd.set(i, mo.theta_dot, mo.phi_dot);
    }
    Ok((q, qd))
}

/// What the law sees at `(t, X, X')` given the solved branch motions.
fn observe<const D: usize>(
    control: &ControlLoop<D>,
    motions: &[BranchMotion<D>],
    (q_ref, ref_trig): (&Configuration, &[BranchTrig]),
    t: f64,
    x: SVector<f64, D>,
    xdot: SVector<f64, D>,
) -> Result<Observation<D>, ModelError> {
    let (q, qdot) = joint_state(motions, q_ref, ref_trig)?;
    let reference = control.target().reference(t);
    Ok(Observation::new(t, (x, xdot), (q, qdot), reference)
        .with_trig(JointTrig::known(q, motions.iter().map(|m| m.trig))))
}

/// `(X, X')` of a state `y = [X, X', ...]`.
fn task_state<const D: usize>(y: &[f64]) -> (SVector<f64, D>, SVector<f64, D>) {
    (
        SVector::from_column_slice(&y[..D]),
        SVector::from_column_slice(&y[D..2 * D]),
    )
}

impl<R: Mechanism<D>, const D: usize> ClosedLoop<'_, R, D> {
    /// Writes the law's state rate into `dy[2D..]` at the stage `(t, y)` whose branch motions
    /// are in `self.motions`, and the torque into `tau` when the law is continuous.
    fn law(&self, t: f64, y: &[f64], tau: &mut [f64], dy: &mut [f64]) -> Result<(), Fault> {
        let model = |source| Fault::Model { t, source };
        let control = |source| Fault::Control { t, source };
        let w = 2 * D;
        // A held static law has nothing to evaluate between samples (and needs no angles).
        if self.held_rate {
            dy[w..].copy_from_slice(self.control.rate());
        } else if self.continuous || !dy[w..].is_empty() {
            let (x, v) = task_state::<D>(y);
            let motions = &self.motions[..self.robot.n()];
            let start = (self.q_ref, self.ref_trig);
            let obs = observe(self.control, motions, start, t, x, v).map_err(model)?;
            if self.continuous {
                self.control
                    .evaluate_at(&obs, &y[w..], tau, &mut dy[w..])
                    .map_err(control)?;
            } else {
                // Under a held torque only the weights' rate is needed.
                self.control
                    .rate_at(&obs, &y[w..], &mut dy[w..])
                    .map_err(control)?;
            }
        }
        Ok(())
    }

    /// Writes `X'` and `X''` of eq. (8) into `dy[..2D]` under `tau` (continuous law) or the
    /// held torque, with the branch motions in `self.motions`.
    fn dynamics(&self, t: f64, y: &[f64], tau: &[f64], dy: &mut [f64]) -> Result<(), Fault> {
        let (x, v) = task_state::<D>(y);
        let motions = &self.motions[..self.robot.n()];
        let tau = if self.continuous { tau } else { self.held };
        let a = forward_dynamics_with(self.robot, motions, (&x, &v), tau, &self.force)
            .map_err(|source| Fault::Model { t, source })?;
        dy[..D].copy_from_slice(v.as_slice());
        dy[D..2 * D].copy_from_slice(a.as_slice());
        Ok(())
    }

    /// The first RK4 stage of a step that began with a control sample: the branch motions
    /// and the weights' rate are the sample's (the same state, the same observation), so
    /// neither the kinematics nor the law is evaluated again.
    fn first_from_sample(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Fault> {
        dy[2 * D..].copy_from_slice(self.control.rate());
        self.dynamics(t, y, &[], dy)
    }
}

impl<R: Mechanism<D>, const D: usize> OdeSystem for ClosedLoop<'_, R, D> {
    type Error = Fault;
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Fault> {
        let (x, v) = task_state::<D>(y);
        let m = self.robot.n();
        self.robot
            .motions(&x, &v, &mut self.motions[..m])
            .map_err(|source| Fault::Model { t, source })?;
        let mut tau = [0.0; MAX_BRANCHES];
        self.law(t, y, &mut tau[..m], dy)?;
        self.dynamics(t, y, &tau[..m], dy)
    }
}

impl<R: Mechanism<D>, const D: usize> AnalyticSim<R, D> {
    /// Starts at `(x0, xdot0)` with integration step `dt` (finite, > 0) and a control period of
    /// `substeps * dt` (`substeps >= 1`). The law must drive the robot's N actuators.
    pub fn new(
        robot: R,
        control: ControlLoop<D>,
        x0: SVector<f64, D>,
        xdot0: SVector<f64, D>,
        dt: f64,
        substeps: usize,
    ) -> Result<Self, SetupError> {
        check_run_settings(&robot, &control, dt, substeps)?;
        if !x0.iter().chain(xdot0.iter()).all(|v| v.is_finite()) {
            return Err(setting("x0", "the initial state must be finite"));
        }
        let q_ref = robot.ik(&x0)?;
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        robot.ik_trig(&x0, &mut trig[..robot.n()])?;
        let robot_cond_s = robot.singularity_at(&q_ref, &x0).cond_s;
        let mut y: Vec<f64> = x0.iter().chain(xdot0.iter()).copied().collect();
        y.extend_from_slice(control.state());
        let dim = y.len();
        Ok(Self {
            unloaded: robot.clone(),
            carried: 0.0,
            robot,
            control,
            y,
            q_ref,
            trig,
            raw_q: q_ref,
            rk: Rk4::new(dim),
            dt,
            substeps: substeps as u64,
            step_count: 0,
            motions: [BranchMotion::default(); MAX_BRANCHES],
            sampling: ControlSampling::Zoh,
            monitor: FaultMonitor::new(Limits::default())?,
            cond_s: robot_cond_s,
            disturbances: Disturbances::default(),
        })
    }

    /// With forces on the end effector and payloads picked up during the run.
    pub fn with_disturbances(mut self, disturbances: Disturbances) -> Self {
        self.disturbances = disturbances;
        self
    }

    /// The payload picked up by `t` onto the description's (a point mass moving with the end
    /// effector: no impulse).
    pub(super) fn pick_up(&mut self, t: f64) -> Result<(), Fault> {
        let mass = self.disturbances.payload_at(t);
        if mass != self.carried {
            self.robot = self
                .unloaded
                .with_added_payload(mass)
                .map_err(|source| Fault::Model { t, source })?;
            self.carried = mass;
        }
        Ok(())
    }

    /// Samples the law as `sampling` says. A law behind a sensor model is sampled: the
    /// continuous law has no measurement between samples.
    pub fn with_sampling(mut self, sampling: ControlSampling) -> Result<Self, SetupError> {
        if sampling == ControlSampling::Continuous && self.control.has_sensing() {
            return Err(setting(
                "control",
                "`continuous` evaluates the law on the true state; a sensor model needs `zoh`",
            ));
        }
        self.sampling = sampling;
        Ok(self)
    }
    /// Stops at these limits instead of the defaults.
    pub fn with_limits(mut self, limits: Limits) -> Result<Self, SetupError> {
        self.monitor = FaultMonitor::new(limits)?;
        Ok(self)
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.step_count as f64 * self.dt
    }
    /// `X`.
    pub fn x(&self) -> SVector<f64, D> {
        task_state::<D>(&self.y).0
    }
    /// `X'`.
    pub fn xdot(&self) -> SVector<f64, D> {
        task_state::<D>(&self.y).1
    }
    /// Continuous joint angles at the current state.
    pub fn q(&self) -> Configuration {
        self.q_ref
    }
    /// The controller loop (torque, weights, saturation counts).
    pub fn control(&self) -> &ControlLoop<D> {
        &self.control
    }
    /// The robot.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The branch motions at the current state into `self.motions`, from the step's own
    /// inverse kinematics, and what the law sees there.
    pub(super) fn observe_now(&mut self, t: f64) -> Result<Observation<D>, Fault> {
        let n = self.robot.n();
        let model = |source| Fault::Model { t, source };
        let (x, v) = (self.x(), self.xdot());
        self.robot
            .motions_from_trig(&self.trig[..n], &x, &v, &mut self.motions[..n])
            .map_err(model)?;
        let q = self.sampled_q();
        let mut qdot = Configuration::zeros(n).map_err(model)?;
        for (i, mo) in self.motions[..n].iter().enumerate() {
            qdot.set(i, mo.theta_dot, mo.phi_dot);
        }
        let reference = self.control.target().reference(t);
        Ok(Observation::new(t, (x, v), (q, qdot), reference)
            .with_trig(JointTrig::known(q, self.trig[..n].iter().copied())))
    }

    /// At a control-period boundary: the law sampled on the current state.
    pub(super) fn sample_control(&mut self, t: f64) -> Result<(), Fault> {
        let obs = self.observe_now(t)?;
        let tau = self
            .control
            .sample(&obs)
            .map_err(|source| Fault::Control { t, source })?;
        self.monitor.check_torque(tau, t)
    }

    /// After a step: one inverse kinematics gives the new angles and the distance to
    /// singularity, then the shared checks.
    pub(super) fn after_step(&mut self, t: f64) -> Result<(), Fault> {
        let n = self.robot.n();
        let x = self.x();
        super::check_finite(&self.y[..2 * D], "state", t)?;
        self.robot
            .ik_trig(&x, &mut self.trig[..n])
            .map_err(|source| Fault::Model { t, source })?;
        self.after_ik(t)
    }

    /// The angles the law sees at a sample: the step's principal angles continued from the
    /// last continuous ones.
    pub(super) fn sampled_q(&self) -> Configuration {
        let mut q = self.raw_q;
        q.unwrap_near(&self.q_ref);
        q
    }

    /// After the step's inverse kinematics (its sines and cosines in `self.trig`): the angles,
    /// the distance to singularity, and the shared checks.
    pub(super) fn after_ik(&mut self, t: f64) -> Result<(), Fault> {
        let n = self.robot.n();
        let measure = self.robot.singularity_from_trig(&self.trig[..n], &self.x());
        self.after_ik_with(t, measure)
    }

    /// [`AnalyticSim::after_ik`] with the distance to singularity at `self.trig` given.
    fn after_ik_with(&mut self, t: f64, measure: SingularityMeasure) -> Result<(), Fault> {
        let n = self.robot.n();
        let (raw, q) = continued_angles(&self.trig[..n], self.q_ref.as_slice());
        let of = |v: &[f64]| {
            Configuration::from_slice(&v[..2 * n]).map_err(|source| Fault::Model { t, source })
        };
        self.after_angles(t, (of(&raw)?, of(&q)?), measure)
    }

    /// After the step's angles (`raw`: principal values; `q`: continued from the last ones, as
    /// [`Configuration::unwrap_near`] continues them) and distance to singularity: the shared
    /// checks.
    pub(super) fn after_angles(
        &mut self,
        t: f64,
        (raw, q): (Configuration, Configuration),
        measure: SingularityMeasure,
    ) -> Result<(), Fault> {
        self.raw_q = raw;
        self.q_ref = q;
        self.control.state_mut().copy_from_slice(&self.y[2 * D..]);
        let state = self.state();
        self.cond_s = measure.cond_s;
        self.monitor
            .check_step(&state, &measure, self.control.state(), t)?;
        Ok(())
    }

    pub(super) fn state(&self) -> RobotState<D> {
        RobotState {
            x: self.x(),
            xdot: self.xdot(),
            q: self.q_ref,
            loop_gap: None,
        }
    }
}

/// The settings both runners check: a finite positive `dt`, at least one step per control
/// period, a valid robot, and a law for its N actuators.
pub(super) fn check_run_settings<R: Mechanism<D>, const D: usize>(
    robot: &R,
    control: &ControlLoop<D>,
    dt: f64,
    substeps: usize,
) -> Result<(), SetupError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(setting("dt", format!("must be finite and > 0, got {dt}")));
    }
    if substeps == 0 {
        return Err(setting("control_substeps", "must be at least 1"));
    }
    if control.actuators() != robot.n() {
        return Err(setting(
            "control",
            format!(
                "the law drives {} actuators, the robot has {}",
                control.actuators(),
                robot.n()
            ),
        ));
    }
    Ok(())
}

impl<R: Mechanism<D>, const D: usize> Simulation<D> for AnalyticSim<R, D> {
    fn model(&self) -> ModelKind {
        ModelKind::Analytic
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn steps_done(&self) -> u64 {
        self.step_count
    }
    fn commanded_tau(&self) -> &[f64] {
        self.control.tau()
    }
    fn saturation(&self) -> &crate::control::SaturationStats {
        self.control.stats()
    }

    /// One integration step of `dt`, sampling the controller at control-period boundaries.
    /// The controller loop's state mirrors `y[4..]` between steps.
    fn step(&mut self) -> Result<(), Fault> {
        let t = self.time();
        let n = self.robot.n();
        self.pick_up(t)?;
        let sampled = self.step_count.is_multiple_of(self.substeps);
        if sampled {
            self.sample_control(t)?;
        }
        let rates = match self.control.drives_need_rates() {
            true => Some(self.observe_now(t)?.qdot),
            false => None,
        };
        let applied = self
            .control
            .actuate(rates.as_ref().map(|q| q.active()), self.dt);
        let mut held = [0.0; MAX_BRANCHES];
        held[..n].copy_from_slice(applied);
        let mut cl = ClosedLoop {
            robot: &self.robot,
            control: &self.control,
            held: &held[..n],
            q_ref: &self.q_ref,
            ref_trig: &self.trig[..n],
            continuous: self.sampling == ControlSampling::Continuous,
            motions: &mut self.motions,
            force: planar_force(self.disturbances.force_at(t)),
            held_rate: self.control.has_sensing(),
        };
        // Right after a sample `self.motions` and the law's rate are those of `(t, y)`.
        if sampled && !cl.continuous {
            self.rk
                .step_with_first(&mut cl, t, &mut self.y, self.dt, |cl, y, k1| {
                    cl.first_from_sample(t, y, k1)
                })?;
        } else {
            self.rk.step(&mut cl, t, &mut self.y, self.dt)?;
        }
        self.step_count += 1;
        self.after_step(self.time())
    }

    fn sample(&self) -> Sample<D> {
        record_sample(
            self.time(),
            &self.robot,
            &self.state(),
            self.cond_s,
            &self.control,
        )
    }
}

/// A planar force at the end effector (a platform's origin) as a task-space force: the same
/// components on `(x, y)`, no moment about the origin (it does virtual work `f . d(x, y)`).
fn planar_force<const D: usize>(f: Vector2<f64>) -> SVector<f64, D> {
    SVector::from_fn(|i, _| if i < 2 { f[i] } else { 0.0 })
}
