//! Faults during a run: each stops the run at once with the time, the cause and the offending
//! values, gives its own exit code, and hands back everything recorded up to that point.

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, Observation, PdGravity, Target, ZeroTorque,
};
use parallel_npd::engine::{BasePose, EngineConfig, EngineSim};
use parallel_npd::robot::Robot;
use parallel_npd::sim::{AnalyticSim, SimError, Simulation};
use std::path::Path;

/// Holds the robot with the exact gravity torque, then returns NaN from `t_bad` on.
struct GoesBad {
    inner: Box<dyn Controller>,
    t_bad: f64,
}

impl Controller for GoesBad {
    fn name(&self) -> &'static str {
        "goes_bad"
    }
    fn actuators(&self) -> usize {
        self.inner.actuators()
    }
    fn target(&self, t: f64) -> Vector2<f64> {
        self.inner.target(t)
    }
    fn evaluate(
        &self,
        obs: &Observation,
        state: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        self.inner.evaluate(obs, state, tau, rate)?;
        if obs.t >= self.t_bad {
            tau[1] = f64::NAN;
        }
        Ok(())
    }
}

/// PD plus exact gravity (eq. 14) with the tuned gains: a run that would go well.
fn pd_gravity() -> Box<dyn Controller> {
    Box::new(PdGravity {
        model: Robot::paper(),
        kp: Matrix2::identity() * 400.0,
        kd: DMatrix::identity(3, 3) * 0.5,
        target: Target::fixed(Vector2::new(0.1, 0.24)),
    })
}

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn sims(make: &dyn Fn() -> Box<dyn Controller>) -> Vec<Box<dyn Simulation>> {
    let robot = Robot::paper();
    vec![
        Box::new(
            EngineSim::new(
                robot.clone(),
                ControlLoop::new(make(), None),
                x0(),
                Vector2::zeros(),
                BasePose::default(),
                EngineConfig::default(),
            )
            .unwrap(),
        ),
        Box::new(
            AnalyticSim::new(
                robot,
                ControlLoop::new(make(), None),
                x0(),
                Vector2::zeros(),
                1e-3,
                1,
            )
            .unwrap(),
        ),
    ]
}

#[test]
fn a_nan_torque_stops_the_run_at_once_and_keeps_the_trace() {
    let make = || -> Box<dyn Controller> {
        Box::new(GoesBad {
            inner: pd_gravity(),
            t_bad: 0.25,
        })
    };
    for mut sim in sims(&make) {
        let (trace, err) = sim.run(1.0, 10);
        let err = err.expect("the run must stop");
        assert_eq!(err.exit_code(), 12);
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
    let make = pd_gravity;
    let mut sim = sims(&make).remove(0);
    // The engine's gap is a few micrometres: a 0.1 um limit must trip.
    let mut engine = EngineSim::new(
        Robot::paper(),
        ControlLoop::new(make(), None),
        x0(),
        Vector2::zeros(),
        BasePose::default(),
        EngineConfig::default(),
    )
    .unwrap();
    engine.limits.max_loop_gap = 1e-7;
    let (trace, err) = engine.run(1.0, 10);
    let err = err.expect("the run must stop");
    assert_eq!(err.exit_code(), 14);
    assert!(matches!(err, SimError::LoopGap { gap, limit, .. } if gap > limit && limit == 1e-7));
    assert!(err.to_string().contains("loop"), "{err}");
    assert!(!trace.samples.is_empty());
    // The default limit (1 mm) is far from tripping.
    let (_, err) = sim.run(0.5, 10);
    assert!(err.is_none(), "{err:?}");
}

#[test]
fn leaving_the_workspace_stops_the_analytic_model_with_a_model_error() {
    // Zero torque with the singularity limits off: the robot falls until a branch can no longer
    // reach the end effector, and the inverse kinematics says so.
    let robot = Robot::paper();
    let zero = ZeroTorque {
        m: 3,
        target: Target::fixed(x0()),
    };
    let mut sim = AnalyticSim::new(
        robot,
        ControlLoop::new(Box::new(zero), None),
        x0(),
        Vector2::zeros(),
        1e-3,
        1,
    )
    .unwrap();
    sim.limits.max_cond_s = f64::INFINITY;
    sim.limits.min_sin_phi = 0.0;
    let (trace, err) = sim.run(1.0, 10);
    let err = err.expect("the run must stop");
    assert_eq!(err.exit_code(), 10);
    assert!(err.to_string().contains("unreachable"), "{err}");
    assert!(trace.samples.len() > 5);
}

#[test]
fn near_singular_stops_with_the_measure_and_its_limit() {
    let mut sim = sims(&pd_gravity).remove(1);
    // The run starts at cond(S) ~ 1.4: a limit below that trips at the first step.
    let p = parallel_npd::scene::load(Path::new("scenes/baseline_pd_gravity_tuned.toml")).unwrap();
    let mut a = p.analytic().unwrap();
    a.limits.max_cond_s = 1.0;
    let (_, err) = a.run(0.1, 10);
    let err = err.expect("the run must stop");
    assert_eq!(err.exit_code(), 13);
    let msg = err.to_string();
    assert!(
        msg.contains("cond(S)") && msg.contains("limit 1.000e0"),
        "{msg}"
    );
    assert!(sim.run(0.1, 10).1.is_none());
}
