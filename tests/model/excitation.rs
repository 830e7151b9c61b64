//! The excitation trajectory: within its limits on both kinds, better conditioned than the
//! random start and the fast circle of the shipped scene, and the identification from it more
//! precise under the same torque noise; bad settings refused by name.

use nalgebra::{SVector, Vector2, Vector3};
use parallel_npd::calibrate::{
    CalibrationError, Criterion, DynamicSample, ExcitationDesign, ExcitationLimits,
    design_excitation, excitation_condition, identify_dynamics,
};
use parallel_npd::control::Trajectory;
use parallel_npd::model::{Resolution, inverse_dynamics};
use parallel_npd::robot::{Mechanism, PlatformRobot, Robot};

fn quick() -> ExcitationDesign {
    ExcitationDesign {
        criterion: Criterion::Condition,
        harmonics: 3,
        period: 4.0,
        samples: 60,
        starts: 2,
        iterations: 600,
        seed: 3,
    }
}

/// Exact samples of `path` at 200 Hz over 12 s with the nominal model's least-norm torques
/// plus seeded uniform noise of standard deviation `sigma` N m: each base parameter's standard
/// error, by name.
fn identified_spread<R: Mechanism<D>, const D: usize>(
    robot: &R,
    path: &Trajectory<D>,
    sigma: f64,
) -> Vec<(String, f64)> {
    let mut rng = super::common::Rng::new(11);
    let res = Resolution::new(robot.n()).unwrap();
    let mut samples = Vec::new();
    let count = 2400;
    for k in 0..count {
        let r = path.reference(k as f64 / 200.0);
        let mut tau = vec![0.0; robot.n()];
        inverse_dynamics(robot, (&r.x, &r.xdot, &r.xddot), &res, &mut tau).unwrap();
        for t in &mut tau {
            *t += sigma * 3f64.sqrt() * rng.uniform(-1.0, 1.0);
        }
        samples.push(DynamicSample {
            x: r.x,
            xdot: r.xdot,
            xddot: r.xddot,
            tau,
        });
    }
    let id = identify_dynamics(robot, &samples, None).unwrap();
    id.base
        .iter()
        .map(|b| (b.name.clone(), b.std_error))
        .collect()
}

/// The geometric mean over the base parameters both fits share of the ratio of their standard
/// errors.
fn mean_ratio(a: &[(String, f64)], b: &[(String, f64)]) -> f64 {
    let ratios: Vec<f64> = a
        .iter()
        .filter_map(|(n, s)| b.iter().find(|(m, _)| m == n).map(|(_, t)| (s / t).ln()))
        .collect();
    assert!(ratios.len() >= a.len().min(b.len()) / 2, "{a:?} {b:?}");
    (ratios.iter().sum::<f64>() / ratios.len() as f64).exp()
}

fn designed_within_limits<R: Mechanism<D>, const D: usize>(
    robot: &R,
    limits: &ExcitationLimits<D>,
    design: ExcitationDesign,
) -> (f64, f64, Trajectory<D>) {
    let e = design_excitation(robot, limits, &design, &|| false).unwrap();
    let path = e.trajectory().unwrap();
    for k in 0..400 {
        let r = path.reference(e.period * k as f64 / 400.0);
        for c in 0..D {
            assert!(
                (r.x[c] - limits.centre[c]).abs() <= limits.half_width[c] * 1.02,
                "{k}: {:?}",
                r.x
            );
        }
    }
    assert!(e.peak_torque <= limits.torque_limit, "{}", e.peak_torque);
    assert!(e.least_distance > limits.margin, "{}", e.least_distance);
    let again = excitation_condition(robot, &path, design.samples).unwrap();
    assert!(
        (again / e.condition - 1.0).abs() < 1e-9,
        "{again} {}",
        e.condition
    );
    eprintln!(
        "condition {:.1} (start {:.1}; recomputed {again:.1}), peak {:.3} N m, {} evaluations",
        e.condition, e.start_condition, e.peak_torque, e.evaluations
    );
    if design.criterion == Criterion::Condition {
        assert!(e.condition < e.start_condition, "{e:?}");
    }
    (e.condition, e.start_condition, path)
}

/// The peak least-norm torque along `path` over its span, N m.
fn peak_torque(robot: &Robot, path: &Trajectory<2>) -> f64 {
    let res = Resolution::new(3).unwrap();
    (0..1000).fold(0.0_f64, |p, k| {
        let r = path.reference(path.span() * k as f64 / 1000.0);
        let mut tau = [0.0; 3];
        inverse_dynamics(robot, (&r.x, &r.xdot, &r.xddot), &res, &mut tau).unwrap();
        tau.iter().fold(p, |p, t| p.max(t.abs()))
    })
}

/// Within the fast circle's own torque peak and region, both criteria give a trajectory at
/// least twice as well conditioned; under the same torque noise its parameters are about as
/// precise as the circle's (a constant-speed circle spends its whole period at the torque
/// peak: hard to beat on precision at an equal peak for a point robot).
#[test]
fn the_designed_trajectory_beats_the_fast_circle_for_the_paper_robot() {
    let robot = Robot::preset("paper").unwrap();
    let home = Robot::preset_home("paper").unwrap();
    let circle = Trajectory::circle(home, 0.02, 0.6, 0.0).unwrap();
    let limits = ExcitationLimits {
        centre: home,
        half_width: Vector2::new(0.03, 0.03),
        margin: 0.1,
        torque_limit: peak_torque(&robot, &circle),
    };
    let circle_condition = excitation_condition(&robot, &circle, 60).unwrap();
    let fast = identified_spread(&robot, &circle, 0.01);
    for criterion in [Criterion::Condition, Criterion::DOptimal] {
        let design = ExcitationDesign {
            criterion,
            harmonics: 4,
            period: 1.2,
            ..quick()
        };
        let (condition, _, path) = designed_within_limits(&robot, &limits, design);
        let ratio = mean_ratio(&identified_spread(&robot, &path, 0.01), &fast);
        eprintln!(
            "{criterion:?}: condition {condition:.1} (circle {circle_condition:.1}), standard \
             errors / circle's {ratio:.3} at a peak of {:.3} N m",
            limits.torque_limit
        );
        assert!(
            condition < 0.5 * circle_condition,
            "{condition} {circle_condition}"
        );
        assert!((0.5..2.0).contains(&ratio), "{ratio}");
    }
}

/// A platform's circle with its orientation held excites neither its rotation nor what
/// couples to it: the designed trajectory turns it within the same region and torque peak, and
/// identifies its parameters far more precisely.
#[test]
fn the_designed_trajectory_excites_a_platforms_rotation() {
    let robot = PlatformRobot::four_rrr();
    let circle = Trajectory::circle(Vector2::zeros(), 0.02, 0.6, 0.0).unwrap();
    let res = Resolution::new(4).unwrap();
    let peak = (0..600).fold(0.0_f64, |p, k| {
        let r = circle.reference(k as f64 * 0.001);
        let mut tau = [0.0; 4];
        inverse_dynamics(&robot, (&r.x, &r.xdot, &r.xddot), &res, &mut tau).unwrap();
        tau.iter().fold(p, |p, t| p.max(t.abs()))
    });
    let limits = ExcitationLimits {
        centre: Vector3::zeros(),
        half_width: Vector3::new(0.03, 0.03, 0.3),
        margin: 0.1,
        torque_limit: peak,
    };
    let design = ExcitationDesign {
        criterion: Criterion::DOptimal,
        period: 1.2,
        ..quick()
    };
    let (condition, _, path) = designed_within_limits(&robot, &limits, design);
    let circle_condition = excitation_condition(&robot, &circle, 60).unwrap();
    let ratio = mean_ratio(
        &identified_spread(&robot, &path, 0.01),
        &identified_spread(&robot, &circle, 0.01),
    );
    eprintln!(
        "platform: condition {condition:.1} (circle {circle_condition:.1}), standard errors / \
         circle's {ratio:.3} at a peak of {peak:.3} N m"
    );
    assert!(
        condition < 0.1 * circle_condition,
        "{condition} {circle_condition}"
    );
    assert!(ratio < 0.5, "{ratio}");
}

#[test]
fn bad_settings_are_refused_by_name() {
    let robot = Robot::preset("paper").unwrap();
    let limits = ExcitationLimits {
        centre: Robot::preset_home("paper").unwrap(),
        half_width: Vector2::new(0.03, 0.03),
        margin: 0.1,
        torque_limit: 2.0,
    };
    let field_of = |l: &ExcitationLimits<2>, d: ExcitationDesign| match design_excitation(
        &robot,
        l,
        &d,
        &|| false,
    ) {
        Err(CalibrationError::Excitation { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    for (d, name) in [
        (
            ExcitationDesign {
                harmonics: 0,
                ..quick()
            },
            "harmonics",
        ),
        (
            ExcitationDesign {
                harmonics: 9,
                ..quick()
            },
            "harmonics",
        ),
        (
            ExcitationDesign {
                period: f64::NAN,
                ..quick()
            },
            "period",
        ),
        (
            ExcitationDesign {
                samples: 3,
                ..quick()
            },
            "samples",
        ),
        (
            ExcitationDesign {
                starts: 0,
                ..quick()
            },
            "starts",
        ),
    ] {
        assert_eq!(field_of(&limits, d), name);
    }
    let mut l = limits.clone();
    l.half_width = SVector::from([0.0, 0.03]);
    assert_eq!(field_of(&l, quick()), "region");
    let mut l = limits.clone();
    l.torque_limit = 1e-6;
    assert_eq!(
        field_of(&l, quick()),
        "region",
        "no trajectory within 1 uN m"
    );
}

/// The tool's and Python's spellings of the criterion and of a log's torque alignment parse to
/// the same values; anything else is refused with the choices.
#[test]
fn the_criterion_and_the_torque_alignment_parse_from_either_spelling() {
    use parallel_npd::calibrate::{Criterion, LogTorque};
    for s in ["d-optimal", "d_optimal"] {
        assert_eq!(s.parse::<Criterion>(), Ok(Criterion::DOptimal));
    }
    assert_eq!("condition".parse::<Criterion>(), Ok(Criterion::Condition));
    for s in ["held-from", "held_from"] {
        assert_eq!(s.parse::<LogTorque>(), Ok(LogTorque::HeldFrom));
    }
    assert_eq!("held".parse::<LogTorque>(), Ok(LogTorque::Held));
    assert_eq!("sampled".parse::<LogTorque>(), Ok(LogTorque::Sampled));
    let e = "optimal".parse::<Criterion>().unwrap_err();
    assert!(e.contains("`condition` or `d-optimal`"), "{e}");
    let e = "late".parse::<LogTorque>().unwrap_err();
    assert!(e.contains("`held`, `held-from` or `sampled`"), "{e}");
}
