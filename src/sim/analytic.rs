//! The analytic closed loop: eq. (8) integrated by RK4 with the controller in the loop.
//!
//! The state is `[X, X', controller state]`. The torque is sampled at the start of every control
//! period and held over it (zero-order hold, like a digital controller and like the engine
//! plugin); the controller's internal state (the weights of eq. 20) is integrated in the same RK4
//! step, its rate evaluated at every stage. With `continuous = true` the torque is re-evaluated at
//! every stage instead (the paper's continuous-time law).

use super::{Limits, Sample, SimError, Simulation, check_finite, check_singularity};
use crate::control::{ControlLoop, Observation};
use crate::model::{OdeSystem, Rk4, forward_dynamics_from};
use crate::robot::{BranchMotion, BranchTrig, Configuration, MAX_BRANCHES, Robot};
use nalgebra::Vector2;

/// The analytic model in closed loop with one controller.
pub struct AnalyticSim {
    robot: Robot,
    control: ControlLoop,
    y: Vec<f64>,
    q_ref: Configuration,
    rk: Rk4,
    dt: f64,
    substeps: usize,
    step_count: u64,
    motions: [BranchMotion; MAX_BRANCHES],
    /// Re-evaluate the torque at every RK4 stage instead of holding it.
    pub continuous: bool,
    /// Run-time safety limits.
    pub limits: Limits,
}

struct ClosedLoop<'a> {
    robot: &'a Robot,
    control: &'a ControlLoop,
    held: &'a [f64],
    q_ref: &'a Configuration,
    continuous: bool,
    motions: &'a mut [BranchMotion],
}

/// The continuous `q` (unwrapped near `q_ref`) and `q'` of solved branch motions.
fn joint_state(motions: &[BranchMotion], q_ref: &Configuration) -> (Configuration, Configuration) {
    let n = motions.len();
    let mut q = Configuration::zeros(n);
    let mut qd = Configuration::zeros(n);
    for (i, mo) in motions.iter().enumerate() {
        let (theta, phi) = mo.trig.angles();
        q.set(i, theta, phi);
        qd.set(i, mo.theta_dot, mo.phi_dot);
    }
    q.unwrap_near(q_ref);
    (q, qd)
}

impl OdeSystem for ClosedLoop<'_> {
    type Error = SimError;
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        let model = |source| SimError::Model { t, source };
        let (x, v) = (Vector2::new(y[0], y[1]), Vector2::new(y[2], y[3]));
        let m = self.robot.n();
        let motions = &mut self.motions[..m];
        self.robot.motions(&x, &v, motions).map_err(model)?;
        let mut tau = [0.0; MAX_BRANCHES];
        // A held static law has nothing to evaluate between samples (and needs no angles).
        if self.continuous || !dy[4..].is_empty() {
            let (q, qd) = joint_state(motions, self.q_ref);
            let obs = Observation {
                t,
                x,
                xdot: v,
                q: q.as_slice(),
                qdot: qd.as_slice(),
            };
            self.control
                .evaluate_at(&obs, &y[4..], &mut tau[..m], &mut dy[4..])
                .map_err(|source| SimError::Control { t, source })?;
        }
        let tau = if self.continuous {
            &tau[..m]
        } else {
            self.held
        };
        let a = forward_dynamics_from(self.robot, motions, &v, tau).map_err(model)?;
        dy[..4].copy_from_slice(&[v[0], v[1], a[0], a[1]]);
        Ok(())
    }
}

impl AnalyticSim {
    /// Starts at `(x0, xdot0)` with integration step `dt` and a control period of
    /// `substeps * dt`.
    pub fn new(
        robot: Robot,
        control: ControlLoop,
        x0: Vector2<f64>,
        xdot0: Vector2<f64>,
        dt: f64,
        substeps: usize,
    ) -> Result<Self, SimError> {
        let model = |source| SimError::Model { t: 0.0, source };
        robot.validate().map_err(model)?;
        let q_ref = robot.ik(&x0).map_err(model)?;
        let mut y = vec![x0[0], x0[1], xdot0[0], xdot0[1]];
        y.extend_from_slice(control.state());
        let dim = y.len();
        Ok(Self {
            robot,
            control,
            y,
            q_ref,
            rk: Rk4::new(dim),
            dt,
            substeps: substeps.max(1),
            step_count: 0,
            motions: [BranchMotion::default(); MAX_BRANCHES],
            continuous: false,
            limits: Limits::default(),
        })
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.step_count as f64 * self.dt
    }
    /// `X`.
    pub fn x(&self) -> Vector2<f64> {
        Vector2::new(self.y[0], self.y[1])
    }
    /// `X'`.
    pub fn xdot(&self) -> Vector2<f64> {
        Vector2::new(self.y[2], self.y[3])
    }
    /// Continuous joint angles at the current state.
    pub fn q(&self) -> Configuration {
        self.q_ref
    }
    /// The controller loop (torque, weights, saturation counts).
    pub fn control(&self) -> &ControlLoop {
        &self.control
    }
    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
}

impl Simulation for AnalyticSim {
    fn model_name(&self) -> &'static str {
        "analytic"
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
    fn step(&mut self) -> Result<(), SimError> {
        let t = self.time();
        let n = self.robot.n();
        if self.step_count.is_multiple_of(self.substeps as u64) {
            let (x, v) = (self.x(), self.xdot());
            let motions = &mut self.motions[..n];
            self.robot
                .motions(&x, &v, motions)
                .map_err(|source| SimError::Model { t, source })?;
            let (q, qd) = joint_state(motions, &self.q_ref);
            let obs = Observation {
                t,
                x,
                xdot: v,
                q: q.as_slice(),
                qdot: qd.as_slice(),
            };
            let tau = self
                .control
                .sample(&obs)
                .map_err(|source| SimError::Control { t, source })?;
            check_finite(tau, "torque", t)?;
        }
        let mut held = [0.0; MAX_BRANCHES];
        held[..n].copy_from_slice(self.control.tau());
        let mut cl = ClosedLoop {
            robot: &self.robot,
            control: &self.control,
            held: &held[..n],
            q_ref: &self.q_ref,
            continuous: self.continuous,
            motions: &mut self.motions,
        };
        self.rk.step(&mut cl, t, &mut self.y, self.dt)?;
        self.step_count += 1;
        let t = self.time();
        check_finite(&self.y[..4], "state", t)?;
        check_finite(&self.y[4..], "controller state (weights)", t)?;
        // One inverse kinematics gives the new angles and the distance to singularity.
        let x = self.x();
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        let mut q = Configuration::zeros(n);
        for (i, (br, tr)) in self.robot.branches.iter().zip(&mut trig).enumerate() {
            *tr = br
                .ik_trig(&x, i)
                .map_err(|source| SimError::Model { t, source })?;
            let (theta, phi) = tr.angles();
            q.set(i, theta, phi);
        }
        q.unwrap_near(&self.q_ref);
        self.q_ref = q;
        self.control.state_mut().copy_from_slice(&self.y[4..]);
        check_singularity(&self.robot.singularity_trig(&trig[..n]), &self.limits, t)?;
        Ok(())
    }

    fn sample(&self) -> Sample {
        let q = self.q_ref;
        let c = self.control.controller();
        let t = self.time();
        Sample {
            t,
            x: [self.y[0], self.y[1]],
            xdot: [self.y[2], self.y[3]],
            x_d: c.target(t).into(),
            tau: self.control.tau().to_vec(),
            q: q.as_slice().to_vec(),
            loop_gap: 0.0,
            cond_s: self.robot.singularity(&q).cond_s,
            weights: self.control.state().to_vec(),
            lyapunov: None,
        }
    }
}
