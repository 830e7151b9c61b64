//! Shared test helpers: a deterministic RNG and random well-conditioned states of a preset.
#![allow(dead_code)]

use nalgebra::Vector2;
use parallel_npd::prelude::*;
use parallel_npd::robot::Robot;

/// xorshift64*: deterministic, no dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub const PRESETS: [&str; 3] = parallel_npd::robot::PRESET_NAMES;

/// Random `(X, X')` near the preset's home, each with every branch reachable, away from branch
/// singularities and with a well-conditioned S.
pub fn random_states(name: &str, count: usize, seed: u64) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    let robot = Robot::preset(name).unwrap();
    let home = Robot::preset_home(name).unwrap();
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    while out.len() < count {
        let x = home + Vector2::new(rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04));
        let Ok(q) = robot.ik(&x) else { continue };
        let s = robot.singularity_at(&q, &x);
        if s.cond_s > 20.0 || s.min_abs_sin_phi < 0.2 {
            continue;
        }
        let v = Vector2::new(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
        out.push((x, v));
    }
    out
}

/// Asserts that `value` lies within a factor `factor` of the `measured` reference value
/// (two-sided: a too-good value means the test no longer exercises what it claims). With
/// `PARALLEL_NPD_REMEASURE` set it only prints the value, to measure the references again
/// after a change of the model.
pub fn assert_band(what: &str, value: f64, measured: f64, factor: f64) {
    eprintln!("{what}: {value:.4e} (reference {measured:.4e}, band x{factor})");
    if std::env::var_os("PARALLEL_NPD_REMEASURE").is_some() {
        return;
    }
    assert!(
        value >= measured / factor && value <= measured * factor,
        "{what} = {value:.4e}, outside [{:.4e}, {:.4e}]",
        measured / factor,
        measured * factor
    );
}

/// PD + gravity (eq. 14) on the paper robot towards X_d = (0.1, 0.24), Kp = 15, Kd = 0.5.
pub fn pd_gravity_loop(robot: &Robot) -> parallel_npd::control::ControlLoop {
    use parallel_npd::control::{ControlLoop, Controller, PdGravity, Target};
    let m = robot.n();
    let law = PdGravity::new(
        robot.clone(),
        nalgebra::Matrix2::identity() * 15.0,
        nalgebra::DMatrix::identity(m, m) * 0.5,
    )
    .unwrap();
    let target = Target::fixed(Vector2::new(0.1, 0.24)).unwrap();
    ControlLoop::new(Controller::fixed(law), target, None).unwrap()
}

/// A weak joint-space spring (k = 3, d = 0.01) holding the active joints at the angles of `x0`:
/// the robot sags and swings.
pub fn weak_spring_loop(robot: &Robot, x0: Vector2<f64>) -> parallel_npd::control::ControlLoop {
    use parallel_npd::control::{ControlLoop, Controller, JointPd, Target};
    let law = JointPd::spring(robot.clone(), 3.0, 0.01).unwrap();
    ControlLoop::new(Controller::fixed(law), Target::fixed(x0).unwrap(), None).unwrap()
}

/// The largest distance between the end effectors of two runs at equal samples, m.
pub fn max_dx<const D: usize>(
    a: &parallel_npd::runner::Trace<D>,
    b: &parallel_npd::runner::Trace<D>,
) -> f64 {
    a.samples
        .iter()
        .zip(&b.samples)
        .map(|(p, q)| (p.x[0] - q.x[0]).hypot(p.x[1] - q.x[1]))
        .fold(0.0, f64::max)
}

/// `robot` with `change` made to its description, checked again by `Robot::new`.
pub fn edited(
    robot: Robot,
    change: impl FnOnce(&mut parallel_npd::robot::RobotDescription),
) -> Result<Robot, parallel_npd::robot::ModelError> {
    let mut d = robot.into_description();
    change(&mut d);
    Robot::new(d)
}

/// A random platform robot with `k` branches assembled at `pose`: random attachment points,
/// link lengths, masses, inertias and centres of mass (the platform's off its origin), each
/// base placed where its branch reaches its attachment point with a bent elbow.
pub fn random_platform_robot(
    rng: &mut Rng,
    k: usize,
    pose: &nalgebra::Vector3<f64>,
) -> parallel_npd::robot::PlatformRobot {
    use parallel_npd::robot::{
        Branch, ElbowMode, Platform, PlatformBranch, PlatformDescription, PlatformRobot,
    };
    let mut u = |lo: f64, hi: f64| rng.uniform(lo, hi);
    let branches = (0..k)
        .map(|i| {
            let angle = std::f64::consts::TAU * (i as f64 + u(-0.3, 0.3)) / k as f64;
            let radius = u(0.02, 0.06);
            let attach = [radius * angle.cos(), radius * angle.sin()];
            let (a, b) = (u(0.07, 0.14), u(0.07, 0.14));
            let (s, c) = pose[2].sin_cos();
            let tip = Vector2::new(
                pose[0] + c * attach[0] - s * attach[1],
                pose[1] + s * attach[0] + c * attach[1],
            );
            let reach = u((a - b).abs() + 0.03, a + b - 0.03);
            let out = angle + u(-0.4, 0.4);
            let base = tip + reach * Vector2::new(out.cos(), out.sin());
            let elbow = if u(-1.0, 1.0) > 0.0 {
                ElbowMode::Positive
            } else {
                ElbowMode::Negative
            };
            PlatformBranch {
                links: Branch {
                    base: [base[0], base[1]],
                    a,
                    b,
                    a_c: a * u(0.2, 0.8),
                    b_c: b * u(0.2, 0.8),
                    m1: u(0.2, 0.8),
                    m2: u(0.2, 0.8),
                    i1: u(1e-4, 8e-4),
                    i2: u(1e-4, 8e-4),
                    elbow,
                },
                attach,
            }
        })
        .collect();
    let desc = PlatformDescription {
        branches,
        platform: Platform {
            mass: u(0.1, 0.6),
            com: [u(-0.01, 0.01), u(-0.01, 0.01)],
            inertia: u(5e-5, 5e-4),
        },
        gravity: [u(-2.0, 2.0), -9.8],
        damping: Default::default(),
    };
    PlatformRobot::new(desc).unwrap()
}

/// Random `(X, X')` of a platform robot: poses within `reach` m and `10 reach` rad of home,
/// twists within 0.2 m/s and 2 rad/s.
pub fn random_platform_states(
    rng: &mut Rng,
    count: usize,
    reach: f64,
) -> Vec<(nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)> {
    (0..count)
        .map(|_| {
            let mut u = |s: f64| rng.uniform(-s, s);
            let x = nalgebra::Vector3::new(u(reach), u(reach), u(10.0 * reach));
            let xdot = nalgebra::Vector3::new(u(0.2), u(0.2), u(2.0));
            (x, xdot)
        })
        .collect()
}

/// What the tests written once for every kind of robot need of a kind: its presets, a start
/// and a goal near it, and a kinematic estimate off by a relative error.
pub trait TestKind<const D: usize>: parallel_npd::scene::SceneRobot<D> {
    /// The presets to run on, by their names in scene files.
    fn presets() -> Vec<(&'static str, Self)>;
    /// A redundantly actuated preset (more actuators than task coordinates).
    const REDUNDANT: &'static str;
    /// A preset with as many actuators as task coordinates.
    const EXACT: &'static str;
    /// A start (at rest) and a goal near it: 1 cm (and for a platform 0.05 rad) away.
    fn start_and_goal(&self) -> (nalgebra::SVector<f64, D>, nalgebra::SVector<f64, D>);
    /// The same robot with every length (links, centres of mass, attachment radii) `1 + e`
    /// times as long, the masses unchanged.
    fn lengths_scaled(&self, e: f64) -> Self;
    /// Branch `i`'s first link in the built robot.
    fn base_link(
        handles: &<Self as parallel_npd::engine::EngineRobot<D>>::Handles,
        i: usize,
    ) -> parallel_npd::engine::rapier::prelude::RigidBodyHandle;
}

/// PD + exact gravity (eq. 14) of `robot` towards `goal`: `Kp = 400 T^2` in the task metric
/// `T = diag(task_scale)` (400 N/m on every coordinate in metres), joint `Kd = 0.5` N m s/rad.
pub fn pd_gravity_towards<R: TestKind<D>, const D: usize>(
    robot: &R,
    goal: nalgebra::SVector<f64, D>,
) -> parallel_npd::control::ControlLoop<D> {
    use parallel_npd::control::{ControlLoop, Controller, PdGravity, Target};
    let t = robot.task_scale();
    let kp = nalgebra::SMatrix::<f64, D, D>::from_diagonal(&t.component_mul(&t)) * 400.0;
    let kd = nalgebra::DMatrix::identity(robot.n(), robot.n()) * 0.5;
    let law = PdGravity::new(robot.clone(), kp, kd).unwrap();
    ControlLoop::new(Controller::fixed(law), Target::fixed(goal).unwrap(), None).unwrap()
}

impl TestKind<2> for Robot {
    fn presets() -> Vec<(&'static str, Self)> {
        vec![("paper", Robot::paper())]
    }
    const REDUNDANT: &'static str = "paper";
    const EXACT: &'static str = "five_bar";
    fn start_and_goal(&self) -> (Vector2<f64>, Vector2<f64>) {
        (Vector2::new(0.147, 0.218), Vector2::new(0.139, 0.224))
    }
    fn lengths_scaled(&self, e: f64) -> Self {
        edited(self.clone(), |d| {
            for b in &mut d.branches {
                (b.a, b.b, b.a_c, b.b_c) = (
                    b.a * (1.0 + e),
                    b.b * (1.0 + e),
                    b.a_c * (1.0 + e),
                    b.b_c * (1.0 + e),
                );
            }
        })
        .unwrap()
    }
    fn base_link(
        handles: &parallel_npd::engine::RobotHandles,
        i: usize,
    ) -> parallel_npd::engine::rapier::prelude::RigidBodyHandle {
        handles.links()[i].0
    }
}

impl TestKind<3> for parallel_npd::robot::PlatformRobot {
    fn presets() -> Vec<(&'static str, Self)> {
        vec![
            ("three_rrr", Self::three_rrr()),
            ("four_rrr", Self::four_rrr()),
        ]
    }
    const REDUNDANT: &'static str = "four_rrr";
    const EXACT: &'static str = "three_rrr";
    fn start_and_goal(&self) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        (
            nalgebra::Vector3::zeros(),
            nalgebra::Vector3::new(0.01, -0.005, 0.05),
        )
    }
    fn lengths_scaled(&self, e: f64) -> Self {
        let mut desc = self.description().clone();
        for br in &mut desc.branches {
            let l = &mut br.links;
            (l.a, l.b, l.a_c, l.b_c) = (
                l.a * (1.0 + e),
                l.b * (1.0 + e),
                l.a_c * (1.0 + e),
                l.b_c * (1.0 + e),
            );
            br.attach = [br.attach[0] * (1.0 + e), br.attach[1] * (1.0 + e)];
        }
        Self::new(desc).unwrap()
    }
    fn base_link(
        handles: &parallel_npd::engine::PlatformHandles,
        i: usize,
    ) -> parallel_npd::engine::rapier::prelude::RigidBodyHandle {
        handles.chains().links()[i].0
    }
}

/// `law` on `robot` from `x0` at rest for `duration` s on `model` (dt = 1 ms, 4 solver
/// iterations), every sample recorded; the run must finish.
pub fn run_law<R: TestKind<D>, const D: usize>(
    robot: &R,
    control: parallel_npd::control::ControlLoop<D>,
    x0: nalgebra::SVector<f64, D>,
    model: parallel_npd::runner::ModelKind,
    duration: f64,
) -> parallel_npd::runner::Trace<D> {
    run_law_with(robot, control, x0, (model, Default::default()), duration)
}

/// As [`run_law`], with `disturbances`.
pub fn run_law_with<R: TestKind<D>, const D: usize>(
    robot: &R,
    control: parallel_npd::control::ControlLoop<D>,
    x0: nalgebra::SVector<f64, D>,
    (model, disturbances): (
        parallel_npd::runner::ModelKind,
        parallel_npd::runner::Disturbances,
    ),
    duration: f64,
) -> parallel_npd::runner::Trace<D> {
    use parallel_npd::runner::{AnalyticSim, EngineConfig, EngineSim, ModelKind};
    let zero = nalgebra::SVector::zeros();
    let run = match model {
        ModelKind::Analytic => AnalyticSim::new(robot.clone(), control, x0, zero, 1e-3, 1)
            .unwrap()
            .with_disturbances(disturbances)
            .run(duration, 1),
        _ => EngineSim::new(
            robot.clone(),
            control,
            x0,
            zero,
            Default::default(),
            EngineConfig::default(),
        )
        .unwrap()
        .with_disturbances(disturbances)
        .run(duration, 1),
    }
    .unwrap();
    assert!(run.stop.is_finished(), "{:?}", run.stop);
    run.trace
}

/// The position error `|(x~, y~)|` (m) and orientation error `|psi~|` (rad, 0 for a point
/// robot) at the end of a trace.
pub fn final_errors<const D: usize>(trace: &parallel_npd::runner::Trace<D>) -> (f64, f64) {
    let last = trace.samples.last().unwrap();
    (last.error_norm(), last.angle_error().unwrap_or(0.0))
}

/// A scene of the preset `preset` of kind `R` from its start to its goal (see
/// [`TestKind::start_and_goal`]; the five-bar's own home for it) under `controller` (TOML
/// lines), both models, dt = 1 ms, `duration` s, and `extra` tables after it.
pub fn scene_text<R: TestKind<D>, const D: usize>(
    preset: &str,
    controller: &str,
    extra: &str,
    duration: f64,
) -> String {
    let robot = R::presets().into_iter().next().map(|(_, r)| r).unwrap();
    let (mut x0, mut goal) = robot.start_and_goal();
    if preset == "five_bar" {
        let home = Robot::preset_home(preset).unwrap();
        x0 = nalgebra::SVector::from_fn(|i, _| home[i]);
        goal = x0 + (goal - robot.start_and_goal().0);
    }
    let list = |v: &nalgebra::SVector<f64, D>| {
        v.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "description = \"a test scene\"\n[robot]\npreset = \"{preset}\"\n[initial]\nx = [{}]\n\
         [target]\nx = [{}]\n[controller]\n{controller}\n[simulation]\nmodel = \"both\"\n\
         dt = 0.001\nduration = {duration}\n{extra}\n",
        list(&x0),
        list(&goal)
    )
}

/// [`scene_text`] read as a scene of kind `R`.
pub fn scene_of<R: TestKind<D>, const D: usize>(
    preset: &str,
    controller: &str,
    extra: &str,
    duration: f64,
) -> Result<parallel_npd::scene::Prepared<R, D>, parallel_npd::scene::SceneError> {
    let text = scene_text::<R, D>(preset, controller, extra, duration);
    parallel_npd::scene::parse_as::<R, D>(&text, "test.toml")
}

/// Every model's run of `scene`, every step recorded and kept.
pub fn run_scene<R: TestKind<D>, const D: usize>(
    scene: &parallel_npd::scene::Prepared<R, D>,
) -> parallel_npd::scene::RunReport<D> {
    let scene = scene.clone().with_record_every(1).unwrap();
    parallel_npd::scene::Run::new(&scene)
        .keep_all_samples()
        .execute(&())
        .unwrap()
}
