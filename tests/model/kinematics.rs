//! Kinematics: IK/FK round trips of the point robots, eq. (7) by virtual work on every point and
//! platform preset, and typed errors for bad input (`W`, `S` and `W'` of every kind are checked
//! against the derivatives of the kinematics in `identities.rs`).

use crate::common;
use common::{PRESETS, Rng, random_states};
use nalgebra::{SVector, Vector2};
use parallel_npd::prelude::*;
use parallel_npd::robot::{AssemblyMode, ModelError, PlatformRobot, Robot};

#[test]
fn inverse_and_forward_kinematics_round_trip_over_the_workspace() {
    for name in PRESETS {
        let robot = Robot::preset(name).unwrap();
        for (x, _) in random_states(name, 200, 3) {
            let q = robot.ik(&x).unwrap();
            for (i, br) in robot.branches().iter().enumerate() {
                assert!((br.tip(q.theta(i), q.phi(i)) - x).norm() < 1e-12);
                assert_eq!(q.phi(i).signum(), br.elbow.sign(), "working mode kept");
            }
            let mode = robot.assembly_mode(q.active(), &x);
            let back = robot.fk(q.active(), mode, 1e-9).unwrap();
            assert!(
                (back - x).norm() < 1e-10,
                "{name}: FK(IK(X)) = {back} != {x}"
            );
            let other = match mode {
                AssemblyMode::Left => AssemblyMode::Right,
                AssemblyMode::Right => AssemblyMode::Left,
            };
            // The other assembly of branches 1 and 2 is a different point.
            if let Ok(y) = robot.fk(q.active(), other, f64::INFINITY) {
                assert!((y - x).norm() > 1e-6);
            }
            let near = robot
                .fk_near_within(q.active(), &(x + Vector2::new(1e-3, 0.0)), 1e-9)
                .unwrap();
            assert!((near - x).norm() < 1e-10);
        }
    }
}

#[test]
fn eq7_virtual_work_w_transpose_tau_equals_s_transpose_tau_a() {
    let mut rng = Rng::new(4);
    for name in PRESETS {
        let robot = Robot::preset(name).unwrap();
        virtual_work(&robot, &random_states(name, 50, 5), &mut rng);
    }
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        let states = common::random_platform_states(&mut rng, 50, 0.01);
        virtual_work(&robot, &states, &mut rng);
    }
}

/// At each `(x, v)`: `W^T tau` is the force whose power along `v` is the joint torques' (with
/// `q'` from finite differences of the inverse kinematics), and with `tau_p = 0` it is
/// `S^T tau_a` (eq. 7); `W` is `S` over the passive rows.
fn virtual_work<R: Mechanism<D>, const D: usize>(
    robot: &R,
    states: &[(SVector<f64, D>, SVector<f64, D>)],
    rng: &mut Rng,
) {
    let n = robot.n();
    for (x, v) in states {
        let q = robot.ik(x).unwrap();
        let tau: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let h = 1e-6;
        let q_near = |x: SVector<f64, D>| {
            let mut p = robot.ik(&x).unwrap();
            p.unwrap_near(&q);
            p
        };
        let (qp, qm) = (q_near(x + h * v), q_near(x - h * v));
        let power_joint: f64 = (0..2 * n)
            .map(|r| tau[r] * (qp.as_slice()[r] - qm.as_slice()[r]) / (2.0 * h))
            .sum();
        let f = robot.generalized_force_at(&q, x, &tau).unwrap();
        assert!((f.dot(v) - power_joint).abs() < 1e-6 * (1.0 + power_joint.abs()));
        let mut tau_a_only = tau.clone();
        tau_a_only[n..].iter_mut().for_each(|t| *t = 0.0);
        let lhs = robot.generalized_force_at(&q, x, &tau_a_only).unwrap();
        let s = robot.s_at(&q, x).unwrap();
        let rhs = s.st_mul(&tau[..n]);
        assert!((lhs - rhs).norm() < 1e-12 * (1.0 + rhs.norm()));
        let w = robot.w_at(&q, x).unwrap();
        assert_eq!((w.nrows(), w.ncols()), (2 * n, D));
        for i in 0..n {
            assert!((w.row(i) - s.to_matrix().row(i)).norm() < 1e-12);
        }
    }
    let q = robot.ik(&states[0].0).unwrap();
    let short = robot.generalized_force_at(&q, &states[0].0, &[0.0; 3]);
    assert!(matches!(
        short,
        Err(ModelError::BadRobotParameter { field: "tau", .. })
    ));
}

#[test]
fn paper_start_and_target_are_reachable_and_well_conditioned() {
    let robot = Robot::paper();
    for x in [Vector2::new(0.147, 0.218), Vector2::new(0.1, 0.24)] {
        let q = robot.ik(&x).unwrap();
        let s = robot.singularity_at(&q, &x);
        assert!(s.cond_s < 5.0, "cond(S) = {}", s.cond_s);
        assert!(s.min_abs_sin_phi > 0.5);
        assert!((0..3).all(|i| q.phi(i) > 0.0));
    }
}

#[test]
fn pseudo_inverse_solves_eq12_in_least_squares() {
    let robot = Robot::paper();
    let x = Vector2::new(0.147, 0.218);
    let q = robot.ik(&x).unwrap();
    let s = robot.s_at(&q, &x).unwrap();
    let u = Vector2::new(0.3, -1.2);
    let mut tau = [0.0; 3];
    s.pinv_t_mul(&u, &mut tau).unwrap();
    assert!((s.st_mul(&tau) - u).norm() < 1e-12, "S^T (S^T)^+ u = u");
    // Minimum norm: adding a null-space component of S^T only grows |tau|.
    let null = {
        let (r0, r1, r2) = (s.row(0), s.row(1), s.row(2));
        let n = nalgebra::Vector3::new(r0[0], r1[0], r2[0])
            .cross(&nalgebra::Vector3::new(r0[1], r1[1], r2[1]));
        [n[0], n[1], n[2]]
    };
    assert!(s.st_mul(&null).norm() < 1e-9);
    let t = nalgebra::Vector3::from(tau);
    assert!((t + 0.1 * nalgebra::Vector3::from(null)).norm() > t.norm());
}

#[test]
fn unreachable_points_are_typed_errors_naming_the_branch() {
    let robot = Robot::paper();
    match robot.ik(&Vector2::new(0.5, 0.5)) {
        Err(ModelError::Unreachable { branch, .. }) => assert_eq!(branch, 1),
        other => panic!("expected Unreachable, got {other:?}"),
    }
    match robot.ik(&Vector2::new(0.0, 0.3)) {
        Err(ModelError::Unreachable { branch, reason, .. }) => {
            assert_eq!(branch, 2);
            assert!(reason.contains("farther"));
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    let short = common::edited(Robot::paper(), |d| {
        d.branches[0].b = 0.05;
        d.branches[0].b_c = 0.025;
    })
    .unwrap();
    match short.ik(&Vector2::new(0.01, 0.15)) {
        Err(ModelError::Unreachable {
            branch: 1, reason, ..
        }) => assert!(reason.contains("nearer")),
        other => panic!("expected Unreachable, got {other:?}"),
    }
    assert!(matches!(
        robot.ik(&Vector2::new(f64::NAN, 0.2)),
        Err(ModelError::NonFinite { .. })
    ));
}

#[test]
fn a_singular_s_is_reported_with_its_condition_number() {
    let robot = Robot::paper();
    // Fully stretched branch 1: phi_1 = 0 is a branch singularity.
    let x = Vector2::new(0.147, 0.218);
    let mut q = robot.ik(&x).unwrap();
    q.set(0, 0.3, 0.0);
    assert!(matches!(
        robot.s_at(&q, &x),
        Err(ModelError::BranchSingular { branch: 1, .. })
    ));
    // S of rank 1 (two equal rows, the third zero): (S^T)^+ fails with its condition number.
    let row = nalgebra::RowVector2::new(1.0, 2.0);
    let s = parallel_npd::robot::ActuationJacobian::from_rows(&[row, row, 0.0 * row]).unwrap();
    match s.pinv_t_mul(&Vector2::new(1.0, 0.0), &mut [0.0; 3]) {
        Err(ModelError::SingularS { cond, .. }) => assert!(cond > 1e12, "cond {cond}"),
        other => panic!("expected SingularS, got {other:?}"),
    }
}

#[test]
fn non_physical_parameters_are_rejected_naming_branch_and_field() {
    let bad = |change: &dyn Fn(&mut parallel_npd::robot::RobotDescription)| {
        common::edited(Robot::paper(), change)
    };
    let e = bad(&|d| d.branches[1].m2 = -0.5).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::BadBranchParameter {
                branch: 2,
                field: "m2",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("branch 2") && e.to_string().contains("m2"));
    assert!(matches!(
        bad(&|d| d.branches[2].b_c = 0.2),
        Err(ModelError::BadBranchParameter {
            branch: 3,
            field: "b_c",
            ..
        })
    ));
    assert!(matches!(
        bad(&|d| d.branches[0].a = 0.0),
        Err(ModelError::BadBranchParameter {
            branch: 1,
            field: "a",
            ..
        })
    ));
    assert!(matches!(
        bad(&|d| d.branches.truncate(1)),
        Err(ModelError::BadRobotParameter {
            field: "branches",
            ..
        })
    ));
    assert!(bad(&|d| d.branches[0].i1 = f64::NAN).is_err());
    // The presets pass the checks they skip.
    for name in PRESETS {
        let p = Robot::preset(name).unwrap();
        assert_eq!(Robot::new(p.description().clone()).unwrap(), p);
    }
    // And a description read from a file goes through them too.
    let text = serde_json::to_string(&Robot::paper())
        .unwrap()
        .replace("0.0004", "-1.0");
    let e = serde_json::from_str::<Robot>(&text).unwrap_err();
    assert!(e.to_string().contains("must be finite and positive"), "{e}");
}
