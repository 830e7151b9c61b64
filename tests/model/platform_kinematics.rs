//! Platform robots' kinematics: the presets are valid and well conditioned at home; forward
//! kinematics by Gauss-Newton recovers the pose; bad descriptions and poses are refused naming
//! the field (`W`, `S` and `W'` of every kind are checked in `identities.rs`).

use nalgebra::Vector3;
use parallel_npd::prelude::*;
use parallel_npd::robot::{ModelError, PlatformPose, PlatformRobot};

/// Poses within 1 cm and 0.1 rad of home, from a fixed linear congruential sequence.
fn poses(n: usize) -> Vec<PlatformPose> {
    let mut x: u64 = 2024;
    let mut next = move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..n)
        .map(|_| Vector3::new(0.01 * next(), 0.01 * next(), 0.1 * next()))
        .collect()
}

fn presets() -> [(&'static str, PlatformRobot); 2] {
    [
        ("3-RRR", PlatformRobot::three_rrr()),
        ("4-RRR", PlatformRobot::four_rrr()),
    ]
}

#[test]
fn the_presets_are_valid_and_well_conditioned_at_home() {
    for (name, robot) in presets() {
        let again = PlatformRobot::new(robot.description().clone()).unwrap();
        assert_eq!(again, robot, "{name}");
        let home = Vector3::zeros();
        let q = robot.ik(&home).unwrap();
        assert_eq!(robot.s_at(&q, &home).unwrap().m(), robot.n());
        let cond = robot.singularity_at(&q, &home).cond_s;
        // Measured: 1.18 (3-RRR), 1.09 (4-RRR), in the metric (x, y, L psi) with L the
        // attachment radius.
        let expected = if robot.n() == 3 { 1.18 } else { 1.09 };
        assert!(
            (cond - expected).abs() < 0.01,
            "{name}: condition number {cond}"
        );
    }
    assert_eq!(PlatformRobot::three_rrr().n(), 3);
    assert_eq!(PlatformRobot::four_rrr().n(), 4);
}

#[test]
fn forward_kinematics_recovers_the_pose_from_a_nearby_start() {
    for (name, robot) in presets() {
        for x in poses(10) {
            let q = robot.ik(&x).unwrap();
            let start = x + Vector3::new(0.003, -0.002, 0.02);
            let found = robot.fk_near(q.active(), &start).unwrap();
            assert!((found - x).amax() < 1e-11, "{name}: {found} vs {x}");
        }
    }
}

#[test]
fn bad_descriptions_and_poses_are_refused_naming_the_field() {
    let robot = PlatformRobot::three_rrr();
    let mut two = robot.description().clone();
    two.branches.truncate(2);
    let e = PlatformRobot::new(two).unwrap_err();
    assert!(
        e.to_string().contains("branches") && e.to_string().contains("3 to"),
        "{e}"
    );
    let mut massless = robot.description().clone();
    massless.platform.mass = 0.0;
    let e = PlatformRobot::new(massless).unwrap_err();
    assert!(
        e.to_string().contains("platform.mass") && e.to_string().contains("kg"),
        "{e}"
    );
    let mut shared = robot.description().clone();
    shared.branches[1].attach = shared.branches[0].attach;
    let e = PlatformRobot::new(shared).unwrap_err();
    assert!(e.to_string().contains("attachment point"), "{e}");
    let far = robot.ik(&Vector3::new(0.5, 0.0, 0.0)).unwrap_err();
    assert!(matches!(far, ModelError::Unreachable { .. }), "{far}");
    let nan = robot.ik(&Vector3::new(f64::NAN, 0.0, 0.0)).unwrap_err();
    assert!(matches!(nan, ModelError::NonFinite { .. }), "{nan}");
    let short = robot.fk_near(&[0.0, 0.0], &Vector3::zeros()).unwrap_err();
    assert!(matches!(short, ModelError::NonFinite { .. }), "{short}");
}

#[test]
fn a_description_reads_back_from_toml_and_unknown_fields_are_refused() {
    let robot = PlatformRobot::four_rrr();
    let text = toml::to_string(robot.description()).unwrap();
    assert!(
        text.contains("attach") && text.contains("[platform]"),
        "{text}"
    );
    let back: parallel_npd::robot::PlatformDescription = toml::from_str(&text).unwrap();
    assert_eq!(PlatformRobot::new(back).unwrap(), robot);
    let typo = text.replacen("attach", "atach", 1);
    assert!(toml::from_str::<parallel_npd::robot::PlatformDescription>(&typo).is_err());
}
