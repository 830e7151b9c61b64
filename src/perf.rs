//! The workloads behind the speed targets, shared by the criterion benches (`benches/steps.rs`)
//! and the ratio report (`examples/bench_report.rs`), so both time exactly the same code.
//!
//! Every point-robot workload comes from the paper's scene (Table I robot, neural PD of eqs. 18
//! and 20, dt = 1 ms, 4 solver iterations), every platform workload from the 4-RRR's
//! (`scenes/platform/four_rrr.toml`: the same law in `X = (x, y, psi)`); the robot-alone
//! workloads take the robot without the controller (see [`Workload`]). A [`Runner`] times `n`
//! calls and rebuilds its simulation every [`RESET_EVERY`] calls outside the timed region, so
//! the state stays near the scene's.

use crate::control::{
    ComputedTorque, ControlLoop, Controller, GainRule, JointTrig, Observation, SlotineLi,
    ZeroTorque,
};
use crate::model::{OpenLoop, Resolution, Rk4, forward_dynamics};
use crate::robot::{Configuration, MAX_BRANCHES, Mechanism, PlatformRobot, Robot};
use crate::runner::{AnalyticSim, Fault, Simulation};
use crate::runner::{EngineSim, SetupError};
use crate::scene::{Prepared, SceneError, SceneRobot, parse_as};
use nalgebra::{SVector, Vector2};
use std::time::{Duration, Instant};

/// The shipped paper scene, compiled in.
pub const PAPER_SCENE: &str = include_str!("../scenes/paper.toml");

/// The shipped 4-RRR scene, compiled in.
pub const FOUR_RRR_SCENE: &str = include_str!("../scenes/platform/four_rrr.toml");

/// Calls between two rebuilds of a workload's simulation (2 s of simulated time).
pub const RESET_EVERY: u64 = 2000;

/// What is timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Workload {
    /// One RK4 step (dt = 1 ms) of the robot alone, eq. (8) under a held torque
    /// ([`crate::model::OpenLoop`]): four evaluations of the forward dynamics, as MuJoCo's step
    /// of the same robot is timed. The robot rests (no gravity, no torque), which costs the
    /// same as any motion.
    AnalyticRk4Step,
    /// [`AnalyticSim::step`] of the same robot alone: the RK4 step plus the simulation's
    /// services (continuous joint angles, non-finite and singularity checks).
    AnalyticSimStep,
    /// One RK4 step (dt = 1 ms) of the analytic closed loop: four evaluations of eq. (8)
    /// and of the neural PD, the weights integrated with the robot.
    AnalyticClosedLoopStep,
    /// One evaluation of the forward dynamics of eq. (8) (inverse kinematics included).
    ForwardDynamics,
    /// One evaluation of eq. (18) with the update (20) and its Euler step, on an observation
    /// of angles alone (as the engine plugin and a user's loop give it).
    ControllerStep,
    /// [`Workload::ControllerStep`] on an observation that carries the sines and cosines of its
    /// angles, as the analytic runner's inverse kinematics gives them (the law then calls no
    /// `sin_cos`).
    NeuralPdEval,
    /// One closed-loop engine step: rapier's step plus the plugin (sensors, law, torques)
    /// and the run-time checks.
    EngineStep,
    /// The plugin's share of an engine step: sensors, law and torques.
    PluginStep,
    /// [`Workload::EngineStep`] with 1 solver iteration instead of the scene's 4.
    EngineStep1Iter,
    /// [`Workload::EngineStep`] with 8 solver iterations.
    EngineStep8Iter,
    /// [`Workload::EngineStep`] with the base and elbow joints as impulse joints
    /// ([`crate::engine::JointModel::Impulse`]) instead of multibody joints.
    EngineStepImpulse,
    /// [`Workload::ControllerStep`] with every model of the realistic loop on: a 200 Hz camera
    /// with latency, noise and a low-passed difference for X', 4096-count encoders with noise
    /// and an alpha-beta filter for q', and drives with a lag, a rate limit and the inner
    /// damping loop (feature `sensing`).
    ControllerStepRealistic,
    /// One evaluation of computed torque in task space ([`crate::control::ComputedTorque`],
    /// the estimated model exact) on an observation of angles alone, moving.
    CtcEval,
    /// One evaluation of Slotine-Li ([`crate::control::SlotineLi`]): the regressor, the
    /// torque and the parameters' rate, on the same observation.
    SlotineLiEval,
    /// One closed-form weighted minimum-norm resolution ([`crate::model::Resolution::min_norm`])
    /// of a task-space force on the paper robot's `S` (m = 3).
    RedundancyMinNorm,
    /// One resolution with torque limits and a one-sided preload
    /// ([`crate::model::Resolution::solve`]), the limits active.
    RedundancyLimited,
    /// [`Workload::AnalyticRk4Step`] of the 4-RRR platform robot alone.
    PlatformRk4Step,
    /// [`Workload::NeuralPdEval`] of the 4-RRR's neural PD (diagonal network of 8 neurons
    /// over its 8 joint angles).
    PlatformNpdEval,
    /// [`Workload::EngineStep`] of the 4-RRR under its neural PD.
    PlatformEngineStep,
}

impl Workload {
    /// Every workload, in report order.
    pub const ALL: [Workload; 19] = [
        Workload::AnalyticRk4Step,
        Workload::AnalyticSimStep,
        Workload::AnalyticClosedLoopStep,
        Workload::ForwardDynamics,
        Workload::ControllerStep,
        Workload::NeuralPdEval,
        Workload::EngineStep,
        Workload::PluginStep,
        Workload::EngineStep1Iter,
        Workload::EngineStep8Iter,
        Workload::EngineStepImpulse,
        Workload::ControllerStepRealistic,
        Workload::CtcEval,
        Workload::SlotineLiEval,
        Workload::RedundancyMinNorm,
        Workload::RedundancyLimited,
        Workload::PlatformRk4Step,
        Workload::PlatformNpdEval,
        Workload::PlatformEngineStep,
    ];

    /// Short name (criterion id, report row).
    pub fn name(self) -> &'static str {
        let i = Self::ALL.iter().position(|w| *w == self).unwrap_or(0);
        NAMES[i]
    }
}

/// [`Workload::ALL`]'s names, in its order.
const NAMES: [&str; 19] = [
    "analytic_rk4_step",
    "analytic_sim_step",
    "analytic_closed_loop_step",
    "forward_dynamics",
    "controller_step",
    "neural_pd_eval",
    "engine_step",
    "plugin_step",
    "engine_step_1iter",
    "engine_step_8iter",
    "engine_step_impulse",
    "controller_step_realistic",
    "ctc_eval",
    "slotine_li_eval",
    "redundancy_min_norm",
    "redundancy_limited",
    "platform_rk4_step",
    "platform_npd_eval",
    "platform_engine_step",
];

/// Why a workload could not run.
#[derive(Debug, thiserror::Error)]
pub enum PerfError {
    /// The compiled-in scene did not build.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The simulation stopped.
    #[error(transparent)]
    Sim(#[from] Fault),
    /// The controller failed.
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// The model failed.
    #[error(transparent)]
    Model(#[from] crate::robot::ModelError),
    /// A run could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The engine failed.
    #[error(transparent)]
    Engine(#[from] crate::engine::EngineError),
    /// A resolution failed.
    #[error(transparent)]
    Resolution(#[from] crate::model::ResolutionError),
    /// A bad timing request.
    #[error("{0}")]
    Request(&'static str),
}

/// The scene with every sensing and actuation model on.
fn realistic(p: &Prepared) -> Result<Prepared, PerfError> {
    let text = r#"
        [sensing]
        seed = 1
        camera = { period = 0.005, latency = 2, noise = 1e-4, velocity = { kind = "difference", cutoff_hz = 20.0 } }
        encoders = { latency = 1, noise = 1e-4, counts_per_rev = 4096, velocity = { kind = "alpha_beta", alpha = 0.5, beta = 0.1 } }
        [actuation]
        lag = 0.002
        rate_limit = 500.0
        inner_damping = true
    "#;
    #[derive(serde::Deserialize)]
    struct Extra {
        sensing: crate::scene::SensingSpec,
        actuation: crate::scene::ActuationSpec,
    }
    let extra: Extra = crate::scene::parse_toml(text, "realistic")?;
    let mut scene = p.scene().clone();
    scene.sensing = Some(extra.sensing);
    scene.actuation = Some(extra.actuation);
    Ok(Prepared::<Robot, 2>::new(scene)?)
}

/// `n` calls of a workload, `dt` apart.
type Calls = Box<dyn FnMut(u64, f64) -> Result<(), PerfError>>;

enum State {
    /// Calls timed as a whole.
    Calls(Calls),
    /// The paper scene's engine, the plugin's share of its steps timed.
    Plugin(Box<EngineSim>),
}

/// A workload ready to be timed.
pub struct Runner {
    workload: Workload,
    prepared: Prepared,
    platform: Prepared<PlatformRobot, 3>,
    state: State,
    calls: u64,
}

impl Runner {
    /// Builds the workload from the paper scene (a platform workload from the 4-RRR's).
    pub fn new(workload: Workload) -> Result<Self, PerfError> {
        let prepared = parse_as(PAPER_SCENE, "scenes/paper.toml")?;
        let platform = parse_as(FOUR_RRR_SCENE, "scenes/platform/four_rrr.toml")?;
        let state = Self::fresh(workload, &prepared, &platform)?;
        Ok(Self {
            workload,
            prepared,
            platform,
            state,
            calls: 0,
        })
    }

    fn fresh(
        workload: Workload,
        p: &Prepared,
        platform: &Prepared<PlatformRobot, 3>,
    ) -> Result<State, PerfError> {
        use Workload as W;
        let calls = match workload {
            W::AnalyticRk4Step => rk4_calls(p)?,
            W::AnalyticSimStep => sim_calls(held(p)?),
            W::AnalyticClosedLoopStep => sim_calls(p.analytic()?),
            W::ForwardDynamics => forward_calls(p),
            W::ControllerStep => controller_calls(p, p.controller()?, false)?,
            W::NeuralPdEval => controller_calls(p, p.controller()?, true)?,
            W::ControllerStepRealistic => controller_calls(p, realistic(p)?.controller()?, false)?,
            W::PluginStep => return Ok(State::Plugin(Box::new(p.engine()?))),
            W::EngineStep | W::EngineStep1Iter | W::EngineStep8Iter | W::EngineStepImpulse => {
                sim_calls(engine_variant(workload, p)?)
            }
            W::CtcEval | W::SlotineLiEval => law_calls(workload, p)?,
            W::RedundancyMinNorm | W::RedundancyLimited => resolve_calls(workload, p)?,
            W::PlatformRk4Step => rk4_calls(platform)?,
            W::PlatformNpdEval => controller_calls(platform, platform.controller()?, true)?,
            W::PlatformEngineStep => sim_calls(platform.engine()?),
        };
        Ok(State::Calls(calls))
    }

    /// The workload.
    pub fn workload(&self) -> Workload {
        self.workload
    }

    /// Makes `n` calls and returns the time they took, rebuilds excluded.
    pub fn run(&mut self, n: u64) -> Result<Duration, PerfError> {
        let mut total = Duration::ZERO;
        let mut left = n;
        while left > 0 {
            if self.calls >= RESET_EVERY {
                self.state = Self::fresh(self.workload, &self.prepared, &self.platform)?;
                self.calls = 0;
            }
            let batch = left.min(RESET_EVERY - self.calls);
            let dt = self.prepared.scene().simulation.dt;
            total += match &mut self.state {
                State::Calls(calls) => {
                    let start = Instant::now();
                    calls(batch, dt)?;
                    start.elapsed()
                }
                State::Plugin(sim) => time_plugin(sim, batch, dt)?,
            };
            self.calls += batch;
            left -= batch;
        }
        Ok(total)
    }
}

/// RK4 steps of the robot alone (eq. 8 under a held zero torque, no gravity).
fn rk4_calls<R: SceneRobot<D> + 'static, const D: usize>(
    p: &Prepared<R, D>,
) -> Result<Calls, PerfError> {
    let mut system = OpenLoop::new(p.robot().with_gravity([0.0, 0.0])?, &[0.0; MAX_BRANCHES]);
    let mut y: Vec<f64> = p.x0().iter().copied().chain([0.0; D]).collect();
    let mut rk = Rk4::new(2 * D);
    Ok(Box::new(move |n, dt| {
        for k in 0..n {
            rk.step(&mut system, k as f64 * dt, &mut y, dt)?;
        }
        Ok(())
    }))
}

/// Steps of a simulation.
fn sim_calls<S: Simulation<D> + 'static, const D: usize>(mut sim: S) -> Calls {
    Box::new(move |n, _| {
        for _ in 0..n {
            sim.step()?;
        }
        Ok(())
    })
}

/// The paper robot alone in [`AnalyticSim`], its torque held at zero, no gravity.
fn held(p: &Prepared) -> Result<AnalyticSim, PerfError> {
    let robot = p.robot().with_gravity([0.0, 0.0])?;
    let hold = Controller::fixed(ZeroTorque::new(robot.n()));
    let control = ControlLoop::new(hold, p.target().clone(), None)?;
    let dt = p.scene().simulation.dt;
    Ok(AnalyticSim::new(
        robot,
        control,
        p.x0(),
        Vector2::zeros(),
        dt,
        1,
    )?)
}

/// Evaluations of the forward dynamics at the start, moving.
fn forward_calls(p: &Prepared) -> Calls {
    let (robot, x, xdot) = (p.robot().clone(), p.x0(), Vector2::new(0.05, -0.02));
    Box::new(move |n, _| {
        let tau = [0.1, -0.2, 0.3];
        for _ in 0..n {
            let x = std::hint::black_box(&x);
            std::hint::black_box(forward_dynamics(&robot, x, &xdot, &tau)?);
        }
        Ok(())
    })
}

/// Control samples of `control` at the scene's start, the observation carrying its angles'
/// sines and cosines (`trig`) or not.
fn controller_calls<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    mut control: ControlLoop<D>,
    trig: bool,
) -> Result<Calls, PerfError> {
    let x = p.x0();
    let q = p.robot().ik(&x)?;
    let trig = trig.then(|| JointTrig::of(&q));
    Ok(Box::new(move |n, dt| {
        controller_steps(&mut control, x, &q, trig.as_ref(), n, dt)
    }))
}

/// `n` control samples of `control` at a fixed state, each with its drives and Euler step.
fn controller_steps<const D: usize>(
    control: &mut ControlLoop<D>,
    x: SVector<f64, D>,
    q: &Configuration,
    trig: Option<&JointTrig>,
    n: u64,
    dt: f64,
) -> Result<(), PerfError> {
    let mut qdot = *q;
    qdot.as_mut_slice().iter_mut().for_each(|v| *v = 0.01);
    let xdot = SVector::<f64, D>::from_fn(|i, _| [0.01, -0.02, 0.03][i % 3]);
    for k in 0..n {
        let t = k as f64 * dt;
        let state = (*std::hint::black_box(&x), xdot);
        let obs = Observation::new(t, state, (*q, qdot), control.target().reference(t));
        let obs = match trig {
            Some(trig) => obs.with_trig(*trig),
            None => obs,
        };
        control.sample(&obs)?;
        std::hint::black_box(control.actuate(Some(qdot.active()), dt));
        control.advance(dt);
    }
    Ok(())
}

/// Evaluations of a model-based law on the paper robot (its estimate exact), observed moving
/// along the scene's target.
fn law_calls(workload: Workload, p: &Prepared) -> Result<Calls, PerfError> {
    let rule = GainRule::new(28.0, 1.0)?;
    let robot = p.robot().clone();
    let x_d = p.target().reference(0.0).x;
    let law = match workload {
        Workload::CtcEval => Controller::fixed(ComputedTorque::new(robot, rule)?),
        _ => Controller::adaptive(SlotineLi::new(robot, rule, &x_d, 5.0)?),
    };
    let xdot = Vector2::new(0.05, -0.02);
    let obs = Observation::of(p.robot(), 0.0, p.x0(), xdot, p.target())?;
    let mut state = vec![0.0; law.state_dim()];
    if let Controller::Adaptive(a) = &law {
        a.initial_state(&mut state);
    }
    let (mut tau, mut rate) = ([0.0; 3], vec![0.0; state.len()]);
    Ok(Box::new(move |n, _| {
        for _ in 0..n {
            let obs = std::hint::black_box(&obs);
            law.evaluate(obs, &state, &mut tau, &mut rate)?;
            std::hint::black_box((&tau, &rate));
        }
        Ok(())
    }))
}

/// Resolutions on the paper robot's `S` at its start of a force its drives reach; with limits
/// of 1 N m and a 0.2 N m preload that bind (`limited`), or of least norm.
fn resolve_calls(workload: Workload, p: &Prepared) -> Result<Calls, PerfError> {
    let robot = p.robot();
    let obs = Observation::of(robot, 0.0, p.x0(), Vector2::zeros(), p.target())?;
    let s = obs.s_matrix(robot)?;
    let limited = workload == Workload::RedundancyLimited;
    let mut resolution = Resolution::new(robot.n())?;
    if limited {
        let sides = Resolution::null_space_sides(&s)?;
        resolution = resolution
            .with_limits(&[1.0; 3])?
            .with_preload(&sides, 0.2)?;
    }
    let (force, mut tau) = (Vector2::new(3.0, 4.0), [0.0; 3]);
    Ok(Box::new(move |n, _| {
        for _ in 0..n {
            let f = std::hint::black_box(&force);
            match limited {
                true => resolution.solve(&s, f, &mut tau)?,
                false => resolution.min_norm(&s, f, &mut tau)?,
            }
            std::hint::black_box(&tau);
        }
        Ok(())
    }))
}

/// The paper scene's engine with the settings an engine workload names.
fn engine_variant(workload: Workload, p: &Prepared) -> Result<EngineSim, PerfError> {
    let mut scene = p.scene().clone();
    let sim = &mut scene.simulation;
    match workload {
        Workload::EngineStep1Iter => sim.solver_iterations = 1,
        Workload::EngineStep8Iter => sim.solver_iterations = 8,
        Workload::EngineStepImpulse => sim.joints = crate::engine::JointModel::Impulse,
        _ => {}
    }
    Ok(Prepared::<Robot, 2>::new(scene)?.engine()?)
}

/// The plugin alone: `n` of its steps, the physics step inside each taken off the clock.
fn time_plugin(sim: &mut EngineSim, n: u64, dt: f64) -> Result<Duration, PerfError> {
    let mut plugin_time = Duration::ZERO;
    let (world, plugin) = sim.parts_mut();
    for _ in 0..n {
        let t0 = Instant::now();
        plugin.before_step(&mut world.bodies, dt)?;
        let before = t0.elapsed();
        world.step();
        let t1 = Instant::now();
        plugin.after_step(&mut world.bodies)?;
        plugin_time += before + t1.elapsed();
    }
    Ok(plugin_time)
}

/// Median time per call over `rounds` rounds of `calls` calls each.
pub fn median_per_call(runner: &mut Runner, calls: u64, rounds: usize) -> Result<f64, PerfError> {
    if rounds == 0 || calls == 0 {
        return Err(PerfError::Request(
            "at least one round of at least one call",
        ));
    }
    let mut per_call = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        per_call.push(runner.run(calls)?.as_secs_f64() / calls as f64);
    }
    per_call.sort_by(f64::total_cmp);
    Ok(per_call[per_call.len() / 2])
}
