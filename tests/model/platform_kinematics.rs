//! Platform robots' kinematics: the presets are valid and well conditioned at home; `W`, `S`
//! and `W'` agree with finite differences of the closed-form inverse kinematics on random
//! poses of both presets; forward kinematics by Newton recovers the pose; bad descriptions and
//! poses are refused naming the field.

use nalgebra::Vector3;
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

/// All joint angles `[theta_1..theta_k, phi_1..phi_k]` at `x`.
fn angles(robot: &PlatformRobot, x: &PlatformPose) -> Vec<f64> {
    let m = robot.ik(x).unwrap();
    m.theta.iter().chain(&m.phi).copied().collect()
}

#[test]
fn the_presets_are_valid_and_well_conditioned_at_home() {
    for (name, robot) in presets() {
        let again = PlatformRobot::new(robot.description().clone()).unwrap();
        assert_eq!(again, robot, "{name}");
        let m = robot.ik(&Vector3::zeros()).unwrap();
        assert_eq!(m.s.nrows(), robot.k());
        assert_eq!(m.w.nrows(), 2 * robot.k());
        let c = robot.platform_conditioning(&m);
        // Measured: 0.847 (3-RRR), 0.917 (4-RRR), with L the attachment radius.
        let expected = if robot.k() == 3 { 0.847 } else { 0.917 };
        assert!((c - expected).abs() < 0.01, "{name}: conditioning {c}");
    }
    assert_eq!(PlatformRobot::three_rrr().k(), 3);
    assert_eq!(PlatformRobot::four_rrr().k(), 4);
}

#[test]
fn w_and_s_are_the_derivatives_of_the_inverse_kinematics() {
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for (_, robot) in presets() {
        for x in poses(20) {
            let m = robot.ik(&x).unwrap();
            for j in 0..3 {
                let mut e = Vector3::zeros();
                e[j] = h;
                let (plus, minus) = (angles(&robot, &(x + e)), angles(&robot, &(x - e)));
                for (r, (p, q)) in plus.iter().zip(&minus).enumerate() {
                    let fd = (p - q) / (2.0 * h);
                    worst = worst.max((fd - m.w[(r, j)]).abs());
                    if r < robot.k() {
                        assert_eq!(m.s[(r, j)], m.w[(r, j)]);
                    }
                }
            }
        }
    }
    // Measured 4.4e-10: central differences with h = 1e-6 (rounding and h^2 terms).
    assert!(
        (1.5e-10..1.5e-9).contains(&worst),
        "largest |W - finite difference| = {worst:e}"
    );
}

#[test]
fn w_dot_is_the_time_derivative_of_w() {
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for (_, robot) in presets() {
        for (x, v) in poses(20).into_iter().zip(poses(20).into_iter().rev()) {
            let xdot = Vector3::new(10.0 * v[0], 10.0 * v[1], 10.0 * v[2]);
            let w_dot = robot.w_dot(&x, &xdot).unwrap();
            let plus = robot.ik(&(x + xdot * h)).unwrap().w;
            let minus = robot.ik(&(x - xdot * h)).unwrap().w;
            let fd = (plus - minus) / (2.0 * h);
            worst = worst.max((fd - w_dot).amax());
        }
    }
    // Measured 6.0e-9.
    assert!(
        (2e-9..2e-8).contains(&worst),
        "largest |W' - finite difference| = {worst:e}"
    );
}

#[test]
fn forward_kinematics_recovers_the_pose_from_a_nearby_start() {
    for (name, robot) in presets() {
        for x in poses(10) {
            let theta = robot.ik(&x).unwrap().theta;
            let start = x + Vector3::new(0.003, -0.002, 0.02);
            let found = robot.fk_near(&theta, &start).unwrap();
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
