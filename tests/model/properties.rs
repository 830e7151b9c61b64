//! Property tests over random robot descriptions and states (proptest): each either passes the
//! model identities of the model tests or is rejected with a typed error, never a panic and
//! never a NaN in a result that claims success.

use nalgebra::{Matrix2, Vector2};
use parallel_npd::model::{forward_dynamics, task_space_at};
use parallel_npd::prelude::*;
use parallel_npd::robot::{Branch, ElbowMode, JointDamping, Payload, Robot, RobotDescription};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use proptest::test_runner::TestCaseError;

/// Mostly physical values in `lo..hi`, sometimes a hostile one.
fn value(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => lo..hi,
        1 => Just(0.0),
        1 => Just(-0.05),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(1e300),
    ]
}

fn branch() -> impl Strategy<Value = Branch> {
    (
        (-0.3f64..0.3, -0.3f64..0.3),
        value(0.05, 0.3),
        value(0.05, 0.3),
        0.0f64..1.0,
        0.0f64..1.0,
        value(0.05, 1.0),
        value(0.05, 1.0),
        value(1e-5, 1e-2),
        value(1e-5, 1e-2),
        any::<bool>(),
    )
        .prop_map(|(base, a, b, fa, fb, m1, m2, i1, i2, positive)| Branch {
            base: [base.0, base.1],
            a,
            b,
            // Usually inside the link; a_c > a when the length was hostile.
            a_c: fa * a.abs().min(0.3) * 1.1,
            b_c: fb * b.abs().min(0.3) * 1.1,
            m1,
            m2,
            i1,
            i2,
            elbow: if positive {
                ElbowMode::Positive
            } else {
                ElbowMode::Negative
            },
        })
}

/// Descriptions with anything in them, hostile values included.
fn description() -> impl Strategy<Value = RobotDescription> {
    (
        prop::collection::vec(branch(), 1..=5),
        prop_oneof![Just([0.0, -9.8]), Just([0.0, 0.0]), Just([f64::NAN, 0.0])],
        prop_oneof![
            Just(None),
            (0.0f64..0.5).prop_map(|m| Some(Payload { mass: m }))
        ],
        prop_oneof![Just(0.0), 0.0f64..0.05],
    )
        .prop_map(|(branches, gravity, payload, d)| RobotDescription {
            branches,
            gravity,
            payload,
            damping: JointDamping {
                active: d,
                passive: d,
            },
        })
}

fn all_finite(m: &Matrix2<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// Descriptions near a preset (lengths within 10 %, any masses and inertias, centres of mass
/// anywhere on their links, bases moved by up to 1 cm) and positions near its home.
fn near_preset() -> impl Strategy<Value = (Robot, Vector2<f64>)> {
    (
        0..3usize,
        prop::collection::vec(
            (
                0.9f64..1.1,
                0.9f64..1.1,
                0.05f64..0.95,
                0.05f64..0.95,
                0.05f64..1.0,
                0.05f64..1.0,
                1e-5f64..1e-2,
                1e-5f64..1e-2,
                (-0.01f64..0.01, -0.01f64..0.01),
            ),
            4,
        ),
        (-0.03f64..0.03, -0.03f64..0.03),
    )
        .prop_map(|(k, p, dx)| {
            let name = ["paper", "five_bar", "four_branch"][k];
            let mut d = Robot::preset(name).unwrap().into_description();
            for (br, (sa, sb, fa, fb, m1, m2, i1, i2, db)) in d.branches.iter_mut().zip(p) {
                br.a *= sa;
                br.b *= sb;
                br.a_c = fa * br.a;
                br.b_c = fb * br.b;
                (br.m1, br.m2, br.i1, br.i2) = (m1, m2, i1, i2);
                br.base = [br.base[0] + db.0, br.base[1] + db.1];
            }
            let x = Robot::preset_home(name).unwrap() + Vector2::new(dx.0, dx.1);
            (Robot::new(d).expect("a valid description was rejected"), x)
        })
}

/// Properties 1 and 2 and a finite forward dynamics at one state of a valid description, or
/// `false` when the state is too near a singularity (or unreachable) to be checked.
fn check_identities(
    robot: &Robot,
    x: Vector2<f64>,
    v: Vector2<f64>,
) -> Result<bool, TestCaseError> {
    let Ok(q) = robot.ik(&x) else {
        return Ok(false);
    };
    let sing = robot.singularity_at(&q, &x);
    if sing.cond_s > 50.0 || sing.min_abs_sin_phi < 0.1 {
        return Ok(false);
    }
    let tau = [0.3, -0.2, 0.1, 0.4];
    let a = forward_dynamics(robot, &x, &v, &tau[..robot.n()]);
    prop_assert!(
        matches!(a, Ok(a) if a.iter().all(|c| c.is_finite())),
        "{a:?}"
    );
    let (ts, _) = task_space_at(robot, &x, &v).unwrap();
    prop_assert!(all_finite(&ts.m) && all_finite(&ts.c));
    // Property 1: M symmetric positive definite.
    prop_assert!((ts.m - ts.m.transpose()).norm() <= 1e-12 * ts.m.norm());
    prop_assert!(
        ts.m.symmetric_eigenvalues().min() > 0.0,
        "M not positive definite: {}",
        ts.m
    );
    // Property 2: M' = C + C^T (M' - 2C skew), M' by central differences along (X, X'); the
    // difference error falls as h^2 (checked on the worst case seen: 8e-3 at h = 1e-6, 8e-5 at
    // 1e-7, relative to |M'| = 3.5e3), so a small h and a relative tolerance.
    let h = 1e-7;
    let (tp, _) = task_space_at(robot, &(x + h * v), &v).unwrap();
    let (tm, _) = task_space_at(robot, &(x - h * v), &v).unwrap();
    let m_dot = (tp.m - tm.m) / (2.0 * h);
    let skew = m_dot - 2.0 * ts.c;
    let scale = m_dot.norm() + 2.0 * ts.c.norm();
    prop_assert!(
        (skew + skew.transpose()).norm() <= 1e-6 * scale,
        "M' - 2C not skew: {}",
        skew
    );
    Ok(true)
}

#[test]
fn random_descriptions_near_the_presets_pass_properties_1_and_2() {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 400,
        failure_persistence: None,
        // Deterministic in CI; change the seed (or drop it) to explore further.
        rng_seed: RngSeed::Fixed(20261214),
        ..ProptestConfig::default()
    });
    let checked = std::cell::Cell::new(0);
    runner
        .run(
            &(near_preset(), (-0.5f64..0.5, -0.5f64..0.5)),
            |((robot, x), v)| {
                if check_identities(&robot, x, Vector2::new(v.0, v.1))? {
                    checked.set(checked.get() + 1);
                }
                Ok(())
            },
        )
        .unwrap();
    // Most cases are well conditioned: the identities were really exercised.
    assert!(
        checked.get() >= 200,
        "only {} of 400 states were checked",
        checked.get()
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None,
        // Deterministic in CI; change the seed (or drop it) to explore further.
        rng_seed: RngSeed::Fixed(20261214), ..ProptestConfig::default() })]

    /// Anything goes, hostile values included: a typed error from `Robot::new`, or a robot
    /// that gives finite numbers, never a panic.
    #[test]
    fn hostile_descriptions_give_an_error_or_finite_numbers(
        desc in description(),
        x in (-0.4f64..0.4, -0.4f64..0.4),
        v in (-0.5f64..0.5, -0.5f64..0.5),
        tau in prop::collection::vec(-2.0f64..2.0, 5),
    ) {
        let (x, v) = (Vector2::new(x.0, x.1), Vector2::new(v.0, v.1));
        let Ok(robot) = Robot::new(desc) else { return Ok(()) };
        if let Ok(q) = robot.ik(&x) {
            prop_assert!(q.as_slice().iter().all(|c| c.is_finite()));
            let s = robot.singularity_at(&q, &x);
            prop_assert!(!s.cond_s.is_nan() && !s.min_abs_sin_phi.is_nan());
        }
        if let Ok(a) = forward_dynamics(&robot, &x, &v, &tau[..robot.n()]) {
            prop_assert!(a.iter().all(|c| c.is_finite()), "non-finite X'' {a:?}");
        }
    }

    #[test]
    fn inverse_kinematics_never_returns_nan(
        desc in description(),
        x in (-1.0f64..1.0, -1.0f64..1.0),
    ) {
        let Ok(robot) = Robot::new(desc) else { return Ok(()) };
        if let Ok(q) = robot.ik(&Vector2::new(x.0, x.1)) {
            prop_assert!(q.as_slice().iter().all(|v| v.is_finite()), "{:?}", q.as_slice());
        }
    }
}
