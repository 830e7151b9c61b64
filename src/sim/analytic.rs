//! The analytic closed loop: eq. (8) integrated by RK4 with the controller in the loop.
//!
//! The state is `[X, X', controller state]`. The torque is sampled at the start of every control
//! period and held over it (zero-order hold, like a digital controller and like the engine
//! plugin); the controller's internal state (the weights of eq. 20) is integrated in the same RK4
//! step, its rate evaluated at every stage. With `continuous = true` the torque is re-evaluated at
//! every stage instead (the paper's continuous-time law).

use super::{Limits, Sample, SimError, Trace, check_finite, check_singularity};
use crate::control::{ControlLoop, Observation};
use crate::model::{OdeSystem, Rk4, forward_dynamics};
use crate::robot::{Configuration, MAX_BRANCHES, Robot};
use nalgebra::Vector2;

/// The analytic model in closed loop with one controller.
pub struct AnalyticSim {
    robot: Robot,
    control: ControlLoop,
    y: Vec<f64>,
    t: f64,
    q_ref: Configuration,
    rk: Rk4,
    dt: f64,
    substeps: usize,
    step_count: u64,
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
}

impl ClosedLoop<'_> {
    fn observe(
        &self,
        y: &[f64],
    ) -> Result<(Configuration, Configuration), crate::robot::ModelError> {
        let x = Vector2::new(y[0], y[1]);
        let v = Vector2::new(y[2], y[3]);
        let mut q = self.robot.ik(&x)?;
        q.unwrap_near(self.q_ref);
        let qd = self.robot.joint_rates(&q, &v)?;
        Ok((q, qd))
    }
}

impl OdeSystem for ClosedLoop<'_> {
    type Error = SimError;
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        let (q, qd) = self
            .observe(y)
            .map_err(|source| SimError::Model { t, source })?;
        let x = Vector2::new(y[0], y[1]);
        let v = Vector2::new(y[2], y[3]);
        let obs = Observation {
            t,
            x,
            xdot: v,
            q: q.as_slice(),
            qdot: qd.as_slice(),
        };
        let m = self.robot.n();
        let mut tau = [0.0; MAX_BRANCHES];
        self.control
            .evaluate_at(&obs, &y[4..], &mut tau[..m], &mut dy[4..])
            .map_err(|source| SimError::Control { t, source })?;
        let tau = if self.continuous {
            &tau[..m]
        } else {
            self.held
        };
        let a = forward_dynamics(self.robot, &x, &v, tau)
            .map_err(|source| SimError::Model { t, source })?;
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
        robot
            .validate()
            .map_err(|source| SimError::Model { t: 0.0, source })?;
        let q_ref = robot
            .ik(&x0)
            .map_err(|source| SimError::Model { t: 0.0, source })?;
        let mut y = vec![x0[0], x0[1], xdot0[0], xdot0[1]];
        y.extend_from_slice(control.state());
        let dim = y.len();
        Ok(Self {
            robot,
            control,
            y,
            t: 0.0,
            q_ref,
            rk: Rk4::new(dim),
            dt,
            substeps: substeps.max(1),
            step_count: 0,
            continuous: false,
            limits: Limits::default(),
        })
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.t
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

    /// One integration step of `dt`, sampling the controller at control-period boundaries.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t = self.t;
        if self.step_count.is_multiple_of(self.substeps as u64) {
            let cl = ClosedLoop {
                robot: &self.robot,
                control: &self.control,
                held: &[],
                q_ref: &self.q_ref,
                continuous: true,
            };
            let (q, qd) = cl
                .observe(&self.y)
                .map_err(|source| SimError::Model { t, source })?;
            let obs = Observation {
                t,
                x: self.x(),
                xdot: self.xdot(),
                q: q.as_slice(),
                qdot: qd.as_slice(),
            };
            self.control.state_mut().copy_from_slice(&self.y[4..]);
            let tau = self
                .control
                .sample(&obs)
                .map_err(|source| SimError::Control { t, source })?;
            check_finite(tau, "torque", t)?;
        }
        let held: [f64; MAX_BRANCHES] = {
            let mut h = [0.0; MAX_BRANCHES];
            h[..self.robot.n()].copy_from_slice(self.control.tau());
            h
        };
        let mut cl = ClosedLoop {
            robot: &self.robot,
            control: &self.control,
            held: &held[..self.robot.n()],
            q_ref: &self.q_ref,
            continuous: self.continuous,
        };
        self.rk.step(&mut cl, t, &mut self.y, self.dt)?;
        self.step_count += 1;
        self.t = self.step_count as f64 * self.dt;
        check_finite(&self.y[..4], "state", self.t)?;
        check_finite(&self.y[4..], "controller state (weights)", self.t)?;
        let mut q = self
            .robot
            .ik(&self.x())
            .map_err(|source| SimError::Model { t: self.t, source })?;
        q.unwrap_near(&self.q_ref);
        self.q_ref = q;
        self.control.state_mut().copy_from_slice(&self.y[4..]);
        check_singularity(&self.robot, &self.q_ref, &self.limits, self.t)?;
        Ok(())
    }

    /// The current instant as a trace sample.
    pub fn sample(&self) -> Sample {
        let q = self.q_ref;
        let c = self.control.controller();
        Sample {
            t: self.t,
            x: [self.y[0], self.y[1]],
            xdot: [self.y[2], self.y[3]],
            x_d: c.target(self.t).into(),
            tau: self.control.tau().to_vec(),
            q: q.as_slice().to_vec(),
            loop_gap: 0.0,
            cond_s: self.robot.singularity(&q).cond_s,
            weights_norm: c.weights_norm(self.control.state()).unwrap_or(0.0),
            lyapunov: None,
        }
    }

    /// Runs for `duration` s, recording every `record_every` steps (and the first and last).
    /// On a fault the trace up to the fault is returned with the error.
    pub fn run(&mut self, duration: f64, record_every: usize) -> (Trace, Option<SimError>) {
        let mut trace = Trace {
            model: "analytic".into(),
            samples: vec![],
        };
        let steps = (duration / self.dt).round() as u64;
        if self.step_count == 0 {
            let mut s0 = self.sample();
            let cl = ClosedLoop {
                robot: &self.robot,
                control: &self.control,
                held: &[],
                q_ref: &self.q_ref,
                continuous: true,
            };
            if let Ok((q, qd)) = cl.observe(&self.y) {
                let obs = Observation {
                    t: 0.0,
                    x: self.x(),
                    xdot: self.xdot(),
                    q: q.as_slice(),
                    qdot: qd.as_slice(),
                };
                let mut rate = vec![0.0; self.y.len() - 4];
                let _ = self
                    .control
                    .evaluate_at(&obs, &self.y[4..], &mut s0.tau, &mut rate);
            }
            trace.samples.push(s0);
        }
        for k in 0..steps {
            if let Err(e) = self.step() {
                trace.samples.push(self.sample());
                return (trace, Some(e));
            }
            if (k + 1) % record_every.max(1) as u64 == 0 || k + 1 == steps {
                trace.samples.push(self.sample());
            }
        }
        (trace, None)
    }
}
