//! Parse, don't validate: every value that used to panic later (or be silently coerced) is now
//! refused where it is built, with a typed error naming the field.

use crate::common;

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, JointPd, NeuralPd, NeuralPdGains, PdGravity, RbfNetwork,
    Target, TargetError, TargetPoint, TorqueLimits, ZeroTorque,
};
use parallel_npd::engine::BasePose;
use parallel_npd::robot::{Configuration, ModelError, Robot};
use parallel_npd::runner::{AnalyticSim, EngineConfig, EngineSim, SetupError};

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn gains() -> NeuralPdGains {
    NeuralPdGains {
        kp: Matrix2::identity() * 15.0,
        kd: DMatrix::identity(3, 3) * 0.5,
        kv: DMatrix::identity(9, 9) * 0.2,
        kappa1: 0.1,
        kappa2: 0.3,
        mu: 0.001,
    }
}

fn net() -> RbfNetwork {
    RbfNetwork::diagonal(6, 8, 10.0, 5.0, 3).unwrap()
}

fn gain_name(e: ControlError) -> &'static str {
    match e {
        ControlError::Gain(g) => g.name,
        other => panic!("not a gain error: {other}"),
    }
}

#[test]
fn a_configuration_from_a_slice_of_odd_or_excess_length_is_an_error() {
    assert!(matches!(
        Configuration::from_slice(&[0.1, 0.2, 0.3]),
        Err(ModelError::BadRobotParameter { field: "q", .. })
    ));
    assert!(
        Configuration::from_slice(&[0.0; 18]).is_err(),
        "more than 8 branches"
    );
    assert!(Configuration::zeros(9).is_err());
    let q = Configuration::from_slice(&[0.1, 0.2, 0.3, 0.4]).unwrap();
    assert_eq!((q.n(), q.theta(1), q.phi(0)), (2, 0.2, 0.3));
}

#[test]
fn an_empty_or_non_finite_target_is_an_error() {
    assert_eq!(Target::<2>::schedule(&[]), Err(TargetError::Empty));
    let bad = [TargetPoint {
        t: -1.0,
        x: Vector2::new(0.1, 0.2),
    }];
    assert!(matches!(
        Target::schedule(&bad),
        Err(TargetError::BadPoint { index: 0, .. })
    ));
    assert!(Target::fixed(Vector2::new(f64::NAN, 0.2)).is_err());
}

#[test]
fn a_schedule_holds_each_point_from_its_time_and_the_last_one_after() {
    let pts = [
        TargetPoint {
            t: 1.0,
            x: Vector2::new(0.12, 0.23),
        },
        TargetPoint {
            t: 0.0,
            x: Vector2::new(0.1, 0.24),
        },
        TargetPoint {
            t: 2.0,
            x: Vector2::new(0.13, 0.22),
        },
    ];
    let t = Target::schedule(&pts).unwrap();
    assert_eq!(t.at(0.0), Vector2::new(0.1, 0.24));
    assert_eq!(t.at(0.999), Vector2::new(0.1, 0.24));
    assert_eq!(t.at(1.0), Vector2::new(0.12, 0.23));
    assert_eq!(t.at(5.0), Vector2::new(0.13, 0.22), "past the last switch");
    assert_eq!(t.index_at(1e9), 2);
    assert_eq!(t.reference(3.0).xdot, Vector2::zeros());
}

#[test]
fn neural_pd_gains_of_the_wrong_size_or_not_positive_definite_are_named() {
    let with = |f: &dyn Fn(&mut NeuralPdGains)| {
        let mut g = gains();
        f(&mut g);
        NeuralPd::new(g, net(), Robot::paper()).err().unwrap()
    };
    assert_eq!(gain_name(with(&|g| g.kd = DMatrix::identity(2, 2))), "kd");
    assert_eq!(gain_name(with(&|g| g.kv = DMatrix::identity(8, 8))), "kv");
    assert_eq!(
        gain_name(with(&|g| g.kp = Matrix2::new(1.0, 2.0, 2.0, 1.0))),
        "kp"
    );
    assert_eq!(
        gain_name(with(&|g| g.kd[(0, 1)] = 0.3)),
        "kd",
        "not symmetric"
    );
    assert_eq!(gain_name(with(&|g| g.kv[(3, 3)] = f64::NAN)), "kv");
    assert_eq!(gain_name(with(&|g| g.mu = 0.0)), "mu");
    assert_eq!(gain_name(with(&|g| g.kappa1 = -1.0)), "kappa1");
    // A network for another robot.
    let five = RbfNetwork::diagonal(4, 8, 10.0, 5.0, 2).unwrap();
    let e = NeuralPd::new(gains(), five, Robot::paper()).err().unwrap();
    assert!(matches!(e, ControlError::Network(_)), "{e}");
    // An invalid estimated robot cannot even be made: Robot::new names the field.
    let e = common::edited(Robot::paper(), |d| d.branches[1].a = -0.1).unwrap_err();
    assert!(e.to_string().contains("branch 2: field `a`"), "{e}");
    // Initial weights of the wrong size.
    let law = NeuralPd::new(gains(), net(), Robot::paper()).unwrap();
    assert!(law.with_initial_weights(vec![0.0; 5]).is_err());
}

#[test]
fn baseline_gains_are_checked_against_the_robot() {
    let r = Robot::paper();
    let e = PdGravity::new(r.clone(), Matrix2::identity(), DMatrix::identity(2, 2))
        .err()
        .unwrap();
    assert_eq!(gain_name(e), "kd");
    let e = JointPd::new(r.clone(), -DMatrix::identity(3, 3), DMatrix::identity(3, 3))
        .err()
        .unwrap();
    assert_eq!(gain_name(e), "kq");
    assert!(JointPd::spring(r, 3.0, 0.01).is_ok());
}

#[test]
fn torque_limits_must_fit_the_law() {
    assert!(TorqueLimits::new(vec![1.0, f64::NAN, 1.0]).is_err());
    assert!(TorqueLimits::new(vec![1.0, 0.0, 1.0]).is_err());
    let limits = TorqueLimits::new(vec![1.0, 1.0]).unwrap();
    let target = Target::fixed(x0()).unwrap();
    let e = ControlLoop::new(Controller::fixed(ZeroTorque::new(3)), target, Some(limits))
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            ControlError::Setting {
                field: "torque_limit",
                ..
            }
        ),
        "{e}"
    );
}

fn zero_loop(m: usize) -> ControlLoop {
    ControlLoop::new(
        Controller::fixed(ZeroTorque::new(m)),
        Target::fixed(x0()).unwrap(),
        None,
    )
    .unwrap()
}

fn setting(e: SetupError) -> String {
    match e {
        SetupError::Setting { field, .. } => field,
        other => panic!("not a setting error: {other}"),
    }
}

#[test]
fn runners_refuse_bad_steps_periods_and_iterations() {
    let analytic = |dt, substeps| {
        AnalyticSim::new(
            Robot::paper(),
            zero_loop(3),
            x0(),
            Vector2::zeros(),
            dt,
            substeps,
        )
    };
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert_eq!(setting(analytic(dt, 1).err().unwrap()), "dt");
    }
    assert_eq!(
        setting(analytic(1e-3, 0).err().unwrap()),
        "control_substeps"
    );
    let engine = |config: EngineConfig| {
        EngineSim::new(
            Robot::paper(),
            zero_loop(3),
            x0(),
            Vector2::zeros(),
            BasePose::default(),
            config,
        )
    };
    let base = EngineConfig::default();
    let cases = [
        (EngineConfig { dt: 0.0, ..base }, "dt"),
        (
            EngineConfig {
                control_substeps: 0,
                ..base
            },
            "control_substeps",
        ),
        (
            EngineConfig {
                solver_iterations: 0,
                ..base
            },
            "solver_iterations",
        ),
        (
            EngineConfig {
                solver_iterations: 100_000_000,
                ..base
            },
            "solver_iterations",
        ),
    ];
    for (config, field) in cases {
        assert_eq!(setting(engine(config).err().unwrap()), field);
    }
    // A law for a five-bar on the paper robot.
    assert_eq!(
        setting(
            AnalyticSim::new(
                Robot::paper(),
                zero_loop(2),
                x0(),
                Vector2::zeros(),
                1e-3,
                1
            )
            .err()
            .unwrap()
        ),
        "control"
    );
    // A start that is not finite, or out of reach.
    let nan = Vector2::new(f64::NAN, 0.2);
    assert_eq!(
        setting(
            AnalyticSim::new(Robot::paper(), zero_loop(3), nan, Vector2::zeros(), 1e-3, 1)
                .err()
                .unwrap()
        ),
        "x0"
    );
    let far = AnalyticSim::new(
        Robot::paper(),
        zero_loop(3),
        Vector2::new(5.0, 5.0),
        Vector2::zeros(),
        1e-3,
        1,
    );
    assert!(matches!(
        far,
        Err(SetupError::Model(ModelError::Unreachable { .. }))
    ));
}

#[test]
fn the_continuous_law_differs_from_the_held_one_at_first_order_in_dt() {
    use parallel_npd::runner::{ControlSampling, Simulation};
    // PD + gravity on the swing of a weak spring: the held torque lags by dt / 2.
    let run = |sampling, dt: f64| {
        let law = common::pd_gravity_loop(&Robot::paper());
        let mut sim = AnalyticSim::new(Robot::paper(), law, x0(), Vector2::zeros(), dt, 1)
            .unwrap()
            .with_sampling(sampling)
            .unwrap();
        let every = (0.01 / dt).round() as usize;
        let run = sim.run(0.5, every).unwrap();
        assert!(run.stop.is_finished());
        run.trace
    };
    let gap = |dt| {
        let (c, z) = (
            run(ControlSampling::Continuous, dt),
            run(ControlSampling::Zoh, dt),
        );
        parallel_npd::verify::compare_traces(&c, &z).max_dx_m
    };
    let (coarse, fine) = (gap(1e-3), gap(2.5e-4));
    eprintln!("continuous vs held: {coarse:.3e} m at 1 ms, {fine:.3e} m at 0.25 ms");
    assert!(coarse > 1e-9, "the two modes must differ");
    // First order: four times smaller for a step four times shorter.
    let ratio = coarse / fine;
    assert!((3.0..5.5).contains(&ratio), "ratio {ratio}");
}
