//! Closed-loop runs of platform robots on either model: the analytic task-space model
//! (`model::PlatformDynamics`, RK4) or the rapier engine (`engine::PlatformBuilder`), one loop
//! for both so that they differ only in the plant.
//!
//! Every step the law sees the plant's observation, its torques are held over the step
//! (zero-order hold), and its internal state (the weights of eq. 20) advances by one explicit
//! Euler step, as the engine plugin does for point robots. The run stops with a [`Fault`] and
//! keeps its samples when the model fails, the law fails, a value turns non-finite, the robot
//! nears a singularity (`cond` of `S diag(1, 1, 1/L)` above [`Limits::max_cond_s`], a branch's
//! `|sin phi|` below [`Limits::min_sin_phi`]) or the engine's loops open past
//! [`Limits::max_loop_gap`].

use super::{EngineConfig, Fault, Limits, Observer, PROGRESS_EVERY, SetupError, error::setting};
use crate::control::sensing::{PlatformSensing, PlatformSensingSpec, platform_sensor};
use crate::control::{PlatformLaw, PlatformObservation, PlatformTarget};
use crate::engine::rapier::prelude::{PhysicsWorld, Real};
use crate::engine::{BasePose, PlatformBuilder, PlatformHandles, PlatformSensors};
use crate::model::{PlatformDynamics, Rk4};
use crate::robot::{Configuration, ModelError, PlatformPose, PlatformRobot};
use nalgebra::{Vector2, Vector3};

/// One recorded instant of a platform run.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformSample {
    /// Time, s.
    pub t: f64,
    /// The platform's pose (m, m, rad).
    pub x: PlatformPose,
    /// Its twist.
    pub xdot: Vector3<f64>,
    /// The reference pose at `t`.
    pub x_desired: PlatformPose,
    /// The torques applied over the next step (the law's, through the drives and the torque
    /// limits when there are any), N m.
    pub tau: Vec<f64>,
    /// The engine's largest loop gap, m (0 on the analytic model).
    pub loop_gap: f64,
    /// Joint angles `[theta.., phi..]`, rad.
    pub q: Configuration,
    /// The Frobenius norm of the law's internal state (the weights of eq. 20; 0 without).
    pub state_norm: f64,
    /// The law's internal state (the weights of eq. 20, column-major; empty without).
    pub state: Vec<f64>,
}

/// A finished or stopped platform run: every sample, and the fault that stopped it early.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformRun {
    /// From the start (t = 0) to the last step taken.
    pub samples: Vec<PlatformSample>,
    /// Why it stopped before its end, if it did.
    pub fault: Option<Fault>,
    /// Whether the observer asked it to stop before its end (the samples up to there kept).
    pub interrupted: bool,
    /// Steps whose torques the torque limits clipped.
    pub saturated_samples: u64,
}

/// What a run's loop needs from a plant.
trait PlatformPlant {
    /// Time, pose, twist, joint angles and rates now.
    fn observe(
        &mut self,
    ) -> Result<(PlatformPose, Vector3<f64>, Configuration, Configuration), ModelError>;
    /// One step of `dt` under the held torques and the force `f` (N, robot frame) at the
    /// platform's origin; the loop gap after it.
    fn step(&mut self, tau: &[f64], f: Vector2<f64>, dt: f64, t: f64) -> Result<f64, Fault>;
    /// The platform now carries a payload of `mass` kg at its origin.
    fn set_payload(&mut self, mass: f64, t: f64) -> Result<(), Fault>;
    /// The robot the plant simulates.
    fn robot(&self) -> &PlatformRobot;
}

/// The analytic model as a plant.
struct ModelPlant {
    /// The robot without payload.
    base: PlatformRobot,
    sys: PlatformDynamics,
    rk4: Rk4,
    y: [f64; 6],
    q: Option<Configuration>,
}

impl PlatformPlant for ModelPlant {
    fn observe(
        &mut self,
    ) -> Result<(PlatformPose, Vector3<f64>, Configuration, Configuration), ModelError> {
        let x = Vector3::new(self.y[0], self.y[1], self.y[2]);
        let xdot = Vector3::new(self.y[3], self.y[4], self.y[5]);
        let m = self.sys.robot().ik(&x)?;
        let mut q = Configuration::from_slice(&[m.theta.clone(), m.phi.clone()].concat())?;
        if let Some(prev) = &self.q {
            q.unwrap_near(prev);
        }
        self.q = Some(q);
        let qdot = Configuration::from_slice(m.joint_rates(&xdot).as_slice())?;
        Ok((x, xdot, q, qdot))
    }
    fn step(&mut self, tau: &[f64], f: Vector2<f64>, dt: f64, t: f64) -> Result<f64, Fault> {
        self.sys.tau.copy_from_slice(tau);
        // A force at the origin does virtual work f . d(x, y): no moment about the origin.
        self.sys.f_ext = Vector3::new(f[0], f[1], 0.0);
        self.rk4
            .step(&mut self.sys, t, &mut self.y, dt)
            .map_err(|source| Fault::Model { t: t + dt, source })?;
        Ok(0.0)
    }
    fn set_payload(&mut self, mass: f64, t: f64) -> Result<(), Fault> {
        let robot = self
            .base
            .with_payload(mass)
            .map_err(|source| Fault::Model { t, source })?;
        let (tau, f_ext) = (self.sys.tau.clone(), self.sys.f_ext);
        self.sys = PlatformDynamics::new(robot);
        self.sys.tau = tau;
        self.sys.f_ext = f_ext;
        Ok(())
    }
    fn robot(&self) -> &PlatformRobot {
        self.sys.robot()
    }
}

/// The rapier engine as a plant.
struct EnginePlant {
    world: PhysicsWorld,
    handles: PlatformHandles,
    reading: Option<PlatformSensors>,
}

impl PlatformPlant for EnginePlant {
    fn observe(
        &mut self,
    ) -> Result<(PlatformPose, Vector3<f64>, Configuration, Configuration), ModelError> {
        let r = self.reading.ok_or(ModelError::NonFinite {
            what: "sensor reading",
        })?;
        Ok((r.x, r.xdot, r.q, r.qdot))
    }
    fn step(&mut self, tau: &[f64], f: Vector2<f64>, _dt: f64, t: f64) -> Result<f64, Fault> {
        self.handles
            .step_with(&mut self.world, tau, &f)
            .map_err(|e| Fault::from_engine(t, e))?;
        let r = self
            .handles
            .read_sensors(&self.world.bodies, self.reading.as_ref())
            .map_err(|e| Fault::from_engine(t, e))?;
        self.reading = Some(r);
        Ok(r.loop_gap)
    }
    fn set_payload(&mut self, mass: f64, t: f64) -> Result<(), Fault> {
        self.handles
            .set_payload(&mut self.world.bodies, mass)
            .map_err(|e| Fault::from_engine(t, e))
    }
    fn robot(&self) -> &PlatformRobot {
        self.handles.robot()
    }
}

/// A platform run's settings beside the robot, law and target.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformRunSettings {
    /// The initial pose (at rest), robot frame.
    pub x0: PlatformPose,
    /// The run's length, s.
    pub duration: f64,
    /// The step (the control period too), s; on the engine `engine.dt` is used.
    pub dt: f64,
    /// The engine's settings (the engine runner only).
    pub engine: EngineConfig,
    /// The run-time limits.
    pub limits: Limits,
    /// Forces at the platform's origin and payloads put on it during the run.
    pub disturbances: super::Disturbances,
    /// What the law measures instead of the true state (none: ideal sensing); the samples
    /// record the truth.
    pub sensing: Option<PlatformSensingSpec>,
    /// `|tau_i| <= limit_i` (N m, one per actuator, > 0): the law's torques clipped to them
    /// before they act (none: unlimited); the samples record the clipped torques.
    pub torque_limits: Option<Vec<f64>>,
    /// The drives between the law's command and the joints: a lag and a torque-rate limit
    /// (none: ideal torque sources). The law runs at every step, so there is no inner damping
    /// loop to close. The samples record the torques the drives apply.
    pub drives: Option<crate::control::DriveModel>,
}

impl PlatformRunSettings {
    /// From `x0` for `duration` s at the default engine settings (dt = 1 ms).
    pub fn new(x0: PlatformPose, duration: f64) -> Self {
        let engine = EngineConfig::default();
        Self {
            x0,
            duration,
            dt: engine.dt,
            engine,
            limits: Limits::default(),
            disturbances: super::Disturbances::default(),
            sensing: None,
            torque_limits: None,
            drives: None,
        }
    }

    /// The sensor model of the settings for `robot` at a control period of `dt` s.
    fn sensor(
        &self,
        robot: &PlatformRobot,
        dt: f64,
    ) -> Result<Option<Box<dyn PlatformSensing>>, SetupError> {
        self.sensing
            .map(|spec| {
                platform_sensor(&spec, (robot.k(), robot.characteristic_length()), dt)
                    .map_err(|e| setting(format!("sensing.{}", e.field), e.reason))
            })
            .transpose()
    }

    fn check(&self, robot: &PlatformRobot, law: &dyn PlatformLaw) -> Result<(), SetupError> {
        self.limits.check()?;
        for (field, v) in [("duration", self.duration), ("dt", self.dt)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(setting(field, format!("must be finite and > 0 s, got {v}")));
            }
        }
        if !self.x0.iter().all(|v| v.is_finite()) {
            return Err(setting("x0", "the initial pose must be finite (m, m, rad)"));
        }
        if let Some(l) = &self.torque_limits
            && (l.len() != robot.k() || l.iter().any(|v| v.is_nan() || *v <= 0.0))
        {
            return Err(setting(
                "torque_limits",
                format!(
                    "needs {} values > 0 N m, one per actuator, got {l:?}",
                    robot.k()
                ),
            ));
        }
        if self.drives.as_ref().is_some_and(|d| d.needs_rates()) {
            return Err(setting(
                "drives",
                "inner damping needs a control period longer than the step; a platform run's law \
                 runs at every step",
            ));
        }
        if law.actuators() != robot.k() {
            return Err(setting(
                "controller",
                format!(
                    "drives {} actuators, the robot has {}",
                    law.actuators(),
                    robot.k()
                ),
            ));
        }
        Ok(())
    }
}

/// Runs `law` towards `target` on the analytic model of `robot`.
pub fn run_platform_model(
    robot: &PlatformRobot,
    law: &dyn PlatformLaw,
    target: &PlatformTarget,
    settings: &PlatformRunSettings,
) -> Result<PlatformRun, SetupError> {
    run_platform_model_observed(robot, law, target, settings, &())
}

/// As [`run_platform_model`], reporting progress to `observer` and stopping when it asks.
pub fn run_platform_model_observed(
    robot: &PlatformRobot,
    law: &dyn PlatformLaw,
    target: &PlatformTarget,
    settings: &PlatformRunSettings,
    observer: &dyn Observer,
) -> Result<PlatformRun, SetupError> {
    settings.check(robot, law)?;
    let x0 = settings.x0;
    robot.ik(&x0)?;
    let sensor = settings.sensor(robot, settings.dt)?;
    let mut plant = ModelPlant {
        base: robot.clone(),
        sys: PlatformDynamics::new(robot.clone()),
        rk4: Rk4::new(6),
        y: [x0[0], x0[1], x0[2], 0.0, 0.0, 0.0],
        q: None,
    };
    let run = Loop {
        law,
        target,
        sensor,
        dt: settings.dt,
        settings,
        observer,
    };
    Ok(run.run(&mut plant))
}

/// Runs `law` towards `target` on `robot` built in a new rapier world (gravity the
/// description's, the robot frame at the world origin).
pub fn run_platform_engine(
    robot: &PlatformRobot,
    law: &dyn PlatformLaw,
    target: &PlatformTarget,
    settings: &PlatformRunSettings,
) -> Result<PlatformRun, SetupError> {
    run_platform_engine_observed(robot, law, target, settings, &())
}

/// As [`run_platform_engine`], reporting progress to `observer` and stopping when it asks.
pub fn run_platform_engine_observed(
    robot: &PlatformRobot,
    law: &dyn PlatformLaw,
    target: &PlatformTarget,
    settings: &PlatformRunSettings,
    observer: &dyn Observer,
) -> Result<PlatformRun, SetupError> {
    settings.check(robot, law)?;
    let config = &settings.engine;
    let sensor = settings.sensor(robot, config.dt)?;
    let mut world = PhysicsWorld::new();
    world.gravity = crate::engine::to_rapier(&robot.gravity_vec());
    world.integration_parameters.dt = config.dt as Real;
    world.integration_parameters.num_solver_iterations = config.solver_iterations;
    world
        .integration_parameters
        .num_internal_stabilization_iterations = config.stabilization_iterations;
    let handles = PlatformBuilder::new(robot.clone(), settings.x0)
        .base_pose(BasePose::default())
        .joints(config.joints)
        .build(&mut world)?;
    let reading = Some(handles.read_sensors(&world.bodies, None)?);
    let mut plant = EnginePlant {
        world,
        handles,
        reading,
    };
    let run = Loop {
        law,
        target,
        sensor,
        dt: config.dt,
        settings,
        observer,
    };
    Ok(run.run(&mut plant))
}

/// The loop both runners share: the law, where it goes, what it measures.
struct Loop<'a> {
    law: &'a dyn PlatformLaw,
    target: &'a PlatformTarget,
    sensor: Option<Box<dyn PlatformSensing>>,
    dt: f64,
    settings: &'a PlatformRunSettings,
    observer: &'a dyn Observer,
}

impl Loop<'_> {
    fn run(mut self, plant: &mut dyn PlatformPlant) -> PlatformRun {
        let (law, dt, settings) = (self.law, self.dt, self.settings);
        let mut drives = settings
            .drives
            .clone()
            .map(|d| crate::control::Drives::new(d, law.actuators()));
        let steps = (settings.duration / dt).round() as u64;
        let mut state = vec![0.0; law.state_dim()];
        law.initial_state(&mut state);
        let mut rate = vec![0.0; state.len()];
        let mut tau = vec![0.0; law.actuators()];
        let mut samples = Vec::with_capacity(steps as usize + 1);
        let mut loop_gap = 0.0;
        let mut payload = 0.0;
        let mut saturated = 0;
        for step in 0..=steps {
            let t = step as f64 * dt;
            let obs = match self.control_step(plant, t, &mut state, &mut rate, &mut tau) {
                Ok(obs) => obs,
                Err(fault) => return stopped(samples, fault, saturated),
            };
            if let Some(d) = drives.as_mut() {
                let applied = d.step(&tau, None, dt);
                tau.copy_from_slice(applied);
            }
            saturated += u64::from(self.clip(&mut tau));
            samples.push(PlatformSample {
                t,
                x: obs.x,
                xdot: obs.xdot,
                x_desired: obs.reference.x,
                tau: tau.clone(),
                loop_gap,
                q: obs.q,
                state_norm: state.iter().map(|w| w * w).sum::<f64>().sqrt(),
                state: state.clone(),
            });
            if let Err(fault) = check_limits(plant.robot(), &obs, loop_gap, &settings.limits) {
                return stopped(samples, fault, saturated);
            }
            if step == steps {
                break;
            }
            if step % PROGRESS_EVERY == 0 {
                self.observer.progress(step, steps);
                if self.observer.stop_requested() {
                    return PlatformRun {
                        samples,
                        fault: None,
                        interrupted: true,
                        saturated_samples: saturated,
                    };
                }
            }
            match self.advance(plant, t, &tau, &mut payload) {
                Ok(gap) => loop_gap = gap,
                Err(fault) => return stopped(samples, fault, saturated),
            }
            for (w, r) in state.iter_mut().zip(&rate) {
                *w += dt * r;
            }
        }
        self.observer.progress(steps, steps);
        PlatformRun {
            samples,
            fault: None,
            interrupted: false,
            saturated_samples: saturated,
        }
    }

    /// The torques clipped to the settings' limits; whether any was.
    fn clip(&self, tau: &mut [f64]) -> bool {
        let Some(limits) = &self.settings.torque_limits else {
            return false;
        };
        let mut clipped = false;
        for (t, l) in tau.iter_mut().zip(limits) {
            if t.abs() > *l {
                *t = t.clamp(-l, *l);
                clipped = true;
            }
        }
        clipped
    }

    /// One step of the plant from `t` under `tau` and the disturbances (a payload changed when
    /// it lands or leaves); the loop gap after it.
    fn advance(
        &self,
        plant: &mut dyn PlatformPlant,
        t: f64,
        tau: &[f64],
        payload: &mut f64,
    ) -> Result<f64, Fault> {
        let d = &self.settings.disturbances;
        let mass = d.payload_at(t);
        if mass != *payload {
            *payload = mass;
            plant.set_payload(mass, t)?;
        }
        plant.step(tau, d.force_at(t), self.dt, t)
    }

    /// Observes the plant, evaluates the law's torques into `tau` and its state's rate into
    /// `rate` on what the sensors measure; the true observation comes back.
    fn control_step(
        &mut self,
        plant: &mut dyn PlatformPlant,
        t: f64,
        state: &mut [f64],
        rate: &mut [f64],
        tau: &mut [f64],
    ) -> Result<PlatformObservation, Fault> {
        let (x, xdot, q, qdot) = plant
            .observe()
            .map_err(|source| Fault::Model { t, source })?;
        let truth = PlatformObservation {
            t,
            x,
            xdot,
            q,
            qdot,
            reference: self.target.reference(t),
        };
        let measured = match self.sensor.as_mut() {
            Some(s) => s.measure(&truth),
            None => truth,
        };
        let control = |source| Fault::Control { t, source };
        self.law.torque(&measured, state, tau).map_err(control)?;
        self.law.rate(&measured, state, rate).map_err(control)?;
        if !tau.iter().chain(rate.iter()).all(|v| v.is_finite()) {
            return Err(Fault::NonFinite {
                t,
                what: "torque or controller state",
                values: format!("{tau:?}"),
            });
        }
        Ok(truth)
    }
}

fn stopped(samples: Vec<PlatformSample>, fault: Fault, saturated: u64) -> PlatformRun {
    PlatformRun {
        samples,
        fault: Some(fault),
        interrupted: false,
        saturated_samples: saturated,
    }
}

/// The run-time limits at one observation.
fn check_limits(
    robot: &PlatformRobot,
    obs: &PlatformObservation,
    loop_gap: f64,
    limits: &Limits,
) -> Result<(), Fault> {
    let t = obs.t;
    if loop_gap > limits.max_loop_gap {
        return Err(Fault::LoopGap {
            t,
            gap: loop_gap,
            limit: limits.max_loop_gap,
        });
    }
    let motion = robot
        .ik(&obs.x)
        .map_err(|source| Fault::Model { t, source })?;
    let conditioning = robot.platform_conditioning(&motion);
    let cond_s = if conditioning > 0.0 {
        1.0 / conditioning
    } else {
        f64::INFINITY
    };
    let min_sin_phi = motion
        .phi
        .iter()
        .map(|p| p.sin().abs())
        .fold(f64::INFINITY, f64::min);
    if cond_s > limits.max_cond_s || min_sin_phi < limits.min_sin_phi {
        return Err(Fault::NearSingular {
            t,
            cond_s,
            max_cond_s: limits.max_cond_s,
            min_sin_phi,
            limit_sin_phi: limits.min_sin_phi,
        });
    }
    Ok(())
}
