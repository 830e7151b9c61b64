//! Faults during a run: each stops the run at once with the time, the cause and the offending
//! values, gives its own exit code, and hands back everything recorded up to that point.

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, Observation, PdGravity, StaticLaw, Target, ZeroTorque,
};
use parallel_npd::engine::BasePose;
use parallel_npd::robot::Robot;
use parallel_npd::runner::{
    AnalyticSim, EngineConfig, EngineSim, Fault, Limits, RunOutcome, SetupError, Simulation,
};
use std::path::Path;

/// Holds the robot with the exact gravity torque, then returns NaN from `t_bad` on.
struct GoesBad {
    inner: PdGravity,
    t_bad: f64,
}

impl StaticLaw for GoesBad {
    fn actuators(&self) -> usize {
        self.inner.actuators()
    }
    fn torque(&self, obs: &Observation, tau: &mut [f64]) -> Result<(), ControlError> {
        self.inner.torque(obs, tau)?;
        if obs.t >= self.t_bad {
            tau[1] = f64::NAN;
        }
        Ok(())
    }
}

/// PD plus exact gravity (eq. 14) with the tuned gains: a run that would go well.
fn pd_gravity_law() -> PdGravity {
    PdGravity::new(
        Robot::paper(),
        Matrix2::identity() * 400.0,
        DMatrix::identity(3, 3) * 0.5,
    )
    .unwrap()
}

fn pd_gravity() -> Controller {
    Controller::fixed(pd_gravity_law())
}

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn control(c: Controller) -> ControlLoop {
    ControlLoop::new(c, Target::fixed(Vector2::new(0.1, 0.24)).unwrap(), None).unwrap()
}

fn engine(make: &dyn Fn() -> Controller, limits: Limits) -> EngineSim {
    let config = EngineConfig::default();
    EngineSim::new(
        Robot::paper(),
        control(make()),
        x0(),
        Vector2::zeros(),
        BasePose::default(),
        config,
    )
    .and_then(|s| s.with_limits(limits))
    .unwrap()
}

fn analytic(make: &dyn Fn() -> Controller, limits: Limits) -> AnalyticSim {
    AnalyticSim::new(
        Robot::paper(),
        control(make()),
        x0(),
        Vector2::zeros(),
        1e-3,
        1,
    )
    .and_then(|s| s.with_limits(limits))
    .unwrap()
}

fn sims(make: &dyn Fn() -> Controller) -> Vec<Box<dyn Simulation>> {
    vec![
        Box::new(engine(make, Limits::default())),
        Box::new(analytic(make, Limits::default())),
    ]
}

/// The trace and the fault of a run that must have stopped on one.
fn stopped(run: Result<RunOutcome, SetupError>) -> (parallel_npd::runner::Trace, Fault) {
    let run = run.expect("the run starts");
    let fault = run.fault().cloned().expect("the run must stop on a fault");
    (run.trace, fault)
}

#[test]
fn a_nan_torque_stops_the_run_at_once_and_keeps_the_trace() {
    let make = || {
        Controller::fixed(GoesBad {
            inner: pd_gravity_law(),
            t_bad: 0.25,
        })
    };
    for mut sim in sims(&make) {
        let (trace, err) = stopped(sim.run(1.0, 10));
        assert!(
            matches!(err, Fault::NonFinite { what: "torque", .. }),
            "{err}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("t = 0.25") && msg.contains("torque") && msg.contains("NaN"),
            "{msg}"
        );
        // Everything up to the fault: 0, 0.01, .., 0.25 s.
        let last = trace.samples.last().unwrap().t;
        assert!(
            (last - 0.25).abs() < 2e-3,
            "{}: last sample at {last} s",
            trace.model
        );
        assert!(trace.samples.len() >= 26, "{}", trace.samples.len());
        assert!(
            trace
                .samples
                .iter()
                .all(|s| s.x.iter().all(|v| v.is_finite()))
        );
    }
}

#[test]
fn a_loop_gap_past_its_limit_stops_the_engine() {
    // The engine's gap is a few micrometres: a 0.1 um limit must trip.
    let limits = Limits {
        max_loop_gap: 1e-7,
        ..Limits::default()
    };
    let (trace, err) = stopped(engine(&pd_gravity, limits).run(1.0, 10));
    assert!(matches!(err, Fault::LoopGap { gap, limit, .. } if gap > limit && limit == 1e-7));
    assert!(err.to_string().contains("loop"), "{err}");
    assert!(!trace.samples.is_empty());
    // The default limit (1 mm) is far from tripping.
    let run = engine(&pd_gravity, Limits::default()).run(0.5, 10).unwrap();
    assert!(run.stop.is_finished(), "{:?}", run.stop);
}

#[test]
fn leaving_the_workspace_stops_the_analytic_model_with_a_model_error() {
    // Zero torque with the singularity limits off: the robot falls until a branch can no longer
    // reach the end effector, and the inverse kinematics says so.
    let limits = Limits {
        max_cond_s: f64::INFINITY,
        min_sin_phi: 0.0,
        ..Limits::default()
    };
    let zero = || Controller::fixed(ZeroTorque::new(3));
    let (trace, err) = stopped(analytic(&zero, limits).run(1.0, 10));
    assert!(matches!(err, Fault::Model { .. }), "{err}");
    assert!(err.to_string().contains("unreachable"), "{err}");
    assert!(trace.samples.len() > 5);
}

#[test]
fn near_singular_stops_with_the_measure_and_its_limit() {
    // The run starts at cond(S) ~ 1.4: a limit below that trips at the first step.
    let p = parallel_npd::scene::load(Path::new("scenes/baseline_pd_gravity_tuned.toml")).unwrap();
    let limits = Limits {
        max_cond_s: 1.0,
        ..Limits::default()
    };
    let mut a = p
        .into_kind::<parallel_npd::robot::Robot, 2>()
        .unwrap()
        .analytic()
        .unwrap()
        .with_limits(limits)
        .unwrap();
    let (_, err) = stopped(a.run(0.1, 10));
    assert!(matches!(err, Fault::NearSingular { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("cond(S)") && msg.contains("limit 1.000e0"),
        "{msg}"
    );
    assert!(
        analytic(&pd_gravity, Limits::default())
            .run(0.1, 10)
            .unwrap()
            .stop
            .is_finished()
    );
}

#[test]
fn bad_limits_and_run_requests_are_errors_not_panics() {
    let nan = Limits {
        max_cond_s: f64::NAN,
        ..Limits::default()
    };
    let e = AnalyticSim::new(
        Robot::paper(),
        control(pd_gravity()),
        x0(),
        Vector2::zeros(),
        1e-3,
        1,
    )
    .and_then(|s| s.with_limits(nan))
    .err()
    .unwrap();
    assert!(e.to_string().contains("max_cond_s"), "{e}");
    let mut sim = analytic(&pd_gravity, Limits::default());
    // A request that cannot be run is the error of the call: nothing ran.
    let err = sim.run(1.0, 0).unwrap_err();
    assert!(
        matches!(&err, SetupError::Setting { field, .. } if field == "record_every"),
        "{err:?}"
    );
    let err = sim.run(-1.0, 10).unwrap_err();
    assert!(
        matches!(&err, SetupError::Setting { field, .. } if field == "duration"),
        "{err:?}"
    );
    assert_eq!(sim.steps_done(), 0);
}

/// `inner`'s torque, NaN on actuator 2 from `t_bad` on: a law of either kind going bad.
struct NanFrom<L> {
    inner: L,
    t_bad: f64,
}

impl<L: StaticLaw<D>, const D: usize> StaticLaw<D> for NanFrom<L> {
    fn actuators(&self) -> usize {
        self.inner.actuators()
    }
    fn torque(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        self.inner.torque(obs, tau)?;
        if obs.t >= self.t_bad {
            tau[1] = f64::NAN;
        }
        Ok(())
    }
}

/// The same faults on a platform robot: a NaN torque stops either model at once with the
/// time and the values, its trace kept up to there; without torque the platform falls until a
/// fault stops it (a branch out of reach, a pose near a singular one, or the engine's loops
/// opening), its samples kept.
#[test]
fn a_platform_robot_stops_on_its_faults_and_keeps_its_trace() {
    use nalgebra::{SVector, Vector3};
    use parallel_npd::control::JointPd;
    use parallel_npd::robot::PlatformRobot;
    let robot = PlatformRobot::three_rrr();
    let target = || Target::fixed(Vector3::zeros()).unwrap();
    let sims = |law: &dyn Fn() -> Controller<3>| -> Vec<Box<dyn Simulation<3>>> {
        let start = (Vector3::zeros(), SVector::zeros());
        let loop_ = || ControlLoop::new(law(), target(), None).unwrap();
        vec![
            Box::new(AnalyticSim::new(robot.clone(), loop_(), start.0, start.1, 1e-3, 1).unwrap()),
            Box::new(
                EngineSim::new(
                    robot.clone(),
                    loop_(),
                    start.0,
                    start.1,
                    BasePose::default(),
                    EngineConfig::default(),
                )
                .unwrap(),
            ),
        ]
    };
    let spring = || JointPd::spring(robot.clone(), 20.0, 0.05).unwrap();
    let bad = || {
        Controller::fixed(NanFrom {
            inner: spring(),
            t_bad: 0.25,
        })
    };
    for mut sim in sims(&bad) {
        let run = sim.run(1.0, 10).unwrap();
        let fault = run.fault().cloned().expect("a fault");
        assert!(
            matches!(fault, Fault::NonFinite { what: "torque", .. }),
            "{fault}"
        );
        let msg = fault.to_string();
        assert!(msg.contains("t = 0.25") && msg.contains("NaN"), "{msg}");
        // Everything up to the fault: 0, 0.01, .., 0.25 s.
        let last = run.trace.samples.last().unwrap().t;
        assert!(
            (last - 0.25).abs() < 2e-3,
            "{}: last sample at {last} s",
            run.trace.model
        );
        assert!(run.trace.samples.len() >= 26);
    }
    let idle = || Controller::fixed(ZeroTorque::new(3));
    for mut sim in sims(&idle) {
        let run = sim.run(5.0, 10).unwrap();
        let fault = run
            .fault()
            .cloned()
            .expect("the platform falls into a fault");
        let last = run.trace.samples.last().unwrap();
        eprintln!(
            "{}: {fault} (kind {}), last sample at {} s",
            run.trace.model,
            fault.kind(),
            last.t
        );
        assert!(
            ["model", "near_singular", "loop_gap"].contains(&fault.kind()),
            "{fault}"
        );
        assert!(last.t > 0.05 && last.x.iter().all(|v| v.is_finite()));
    }
}
