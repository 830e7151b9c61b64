//! Point robots' kinematics: IK/FK round trips,
//! eq. (7) by virtual work, and typed errors for bad input, on every preset (`W`, `S` and `W'` of
//! every kind are checked in `identities.rs`).

use crate::common;
use common::{PRESETS, Rng, random_states};
use nalgebra::Vector2;
use parallel_npd::prelude::*;
use parallel_npd::robot::{AssemblyMode, Configuration, ModelError, Robot};

fn q_at(robot: &Robot, x: &Vector2<f64>, reference: &Configuration) -> Configuration {
    let mut q = robot.ik(x).unwrap();
    q.unwrap_near(reference);
    q
}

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
        let n = robot.n();
        for (x, v) in random_states(name, 50, 5) {
            let q = robot.ik(&x).unwrap();
            let tau: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
            // Virtual power of the joint torques along a motion, with q' from finite differences.
            let h = 1e-6;
            let qp = q_at(&robot, &(x + h * v), &q);
            let qm = q_at(&robot, &(x - h * v), &q);
            let power_joint: f64 = (0..2 * n)
                .map(|r| tau[r] * (qp.as_slice()[r] - qm.as_slice()[r]) / (2.0 * h))
                .sum();
            let f = robot.generalized_force(&q, &tau).unwrap();
            assert!((f.dot(&v) - power_joint).abs() < 1e-6 * (1.0 + power_joint.abs()));
            // With tau_p = 0, eq. (7).
            let mut tau_a_only = tau.clone();
            tau_a_only[n..].iter_mut().for_each(|t| *t = 0.0);
            let lhs = robot.generalized_force(&q, &tau_a_only).unwrap();
            let rhs = robot.s_matrix(&q).unwrap().st_mul(&tau[..n]);
            assert!((lhs - rhs).norm() < 1e-12 * (1.0 + rhs.norm()));
        }
    }
}

#[test]
fn paper_start_and_target_are_reachable_and_well_conditioned() {
    let robot = Robot::paper();
    for x in [Vector2::new(0.147, 0.218), Vector2::new(0.1, 0.24)] {
        let q = robot.ik(&x).unwrap();
        let s = robot.singularity(&q);
        assert!(s.cond_s < 5.0, "cond(S) = {}", s.cond_s);
        assert!(s.min_abs_sin_phi > 0.5);
        assert!((0..3).all(|i| q.phi(i) > 0.0));
    }
}

#[test]
fn pseudo_inverse_solves_eq12_in_least_squares() {
    let robot = Robot::paper();
    let q = robot.ik(&Vector2::new(0.147, 0.218)).unwrap();
    let s = robot.s_matrix(&q).unwrap();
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
    let mut q = robot.ik(&Vector2::new(0.147, 0.218)).unwrap();
    q.set(0, 0.3, 0.0);
    assert!(matches!(
        robot.s_matrix(&q),
        Err(ModelError::BranchSingular { branch: 1, .. })
    ));
    let q = robot.ik(&Vector2::new(0.147, 0.218)).unwrap();
    match robot.s_matrix_checked(&q, 1.0) {
        Err(ModelError::SingularS { cond, limit }) => assert!(cond > limit),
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
