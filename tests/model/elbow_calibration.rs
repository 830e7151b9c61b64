//! Kinematic calibration from sets that read the elbows too: each branch's loop closes as a
//! vector, two residuals per branch and pose, and the elbow encoders' zero offsets join the
//! parameters. Exact data give every parameter to round-off on both kinds; noisy data give
//! intervals that cover the truth; the elbows determine the geometry better than the actuated
//! angles alone and from fewer poses; bad elbow columns are refused by row and column.

use super::calibration::{covered, measured, paper, paper_region, perturbed, platform_region};
use nalgebra::{SVector, Vector2};
use parallel_npd::calibrate::{
    self, Calibration, CalibrationError, Geometry, MeasuredJoints, MeasurementSet, Noise, Rig,
};
use parallel_npd::robot::PlatformRobot;
use parallel_npd::scene::SceneRobot;

/// The rig reading `truth`'s offsets on every encoder, with noise `(camera m, camera rad,
/// encoders rad)`, the elbows' as the actuated ones', or not reading the elbows at all.
fn rig(truth: &Geometry, noise: (f64, f64, f64), joints: MeasuredJoints) -> Rig {
    let rig = Rig::new(noise.0, noise.1, noise.2, truth.offsets.clone()).unwrap();
    match joints {
        MeasuredJoints::All => {
            let elbows = truth.elbow_offsets.clone().unwrap_or_default();
            rig.with_elbows(noise.2, elbows).unwrap()
        }
        _ => rig,
    }
}

fn nominal_with_elbows<R: SceneRobot<D>, const D: usize>(robot: &R) -> Geometry {
    Geometry::of(robot).measured_by(MeasuredJoints::All)
}

/// The largest error of every parameter (the elbows' offsets too) fitted from exact data.
fn exact_recovery<R: SceneRobot<D>, const D: usize>(
    nominal: &R,
    region: (SVector<f64, D>, SVector<f64, D>),
) -> f64 {
    let g0 = nominal_with_elbows(nominal);
    let truth = perturbed(&g0, 7);
    let exact = rig(&truth, (0.0, 0.0, 0.0), MeasuredJoints::All);
    let data = measured(nominal, &truth, region, (30, &exact, 3));
    assert_eq!(data.joints(), MeasuredJoints::All);
    let c = calibrate::calibrate(nominal, &data, &Noise::default(), None).unwrap();
    assert!(c.fixed.is_empty(), "{:?}", c.fixed);
    assert_eq!(c.parameters, g0.parameters().len());
    assert!(c.estimates.iter().any(|e| e.name.ends_with("elbow_offset")));
    g0.parameters()
        .iter()
        .map(|p| (c.geometry.get(*p) - truth.get(*p)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn exact_data_with_elbows_give_every_parameter_to_round_off() {
    let point = exact_recovery(&paper(), paper_region());
    let platform = exact_recovery(&PlatformRobot::four_rrr(), platform_region());
    eprintln!("largest error: point {point:e}, platform {platform:e}");
    assert!(point < 1e-13, "point robot: {point:e}");
    assert!(platform < 1e-13, "platform robot: {platform:e}");
}

/// [`covered`] from noisy elbow-reading sets.
fn coverage<R: SceneRobot<D>, const D: usize>(
    nominal: &R,
    region: (SVector<f64, D>, SVector<f64, D>),
    trials: u64,
) -> f64 {
    let g0 = nominal_with_elbows(nominal);
    covered(nominal, region, (trials, 20, 2000), |k| {
        let truth = perturbed(&g0, 300 + k);
        let noisy = rig(&truth, (1e-4, 1e-3, 2e-4), MeasuredJoints::All);
        (truth, noisy)
    })
}

#[test]
fn intervals_with_elbows_cover_the_truth_about_95_percent_of_the_time() {
    let point = coverage(&paper(), paper_region(), 200);
    let platform = coverage(&PlatformRobot::four_rrr(), platform_region(), 200);
    eprintln!("coverage: point {point:.3}, platform {platform:.3}");
    for (kind, c) in [("point", point), ("platform", platform)] {
        assert!((0.90..=0.99).contains(&c), "{kind}: {c}");
    }
}

/// The standard error of `name` in `c`.
fn std_error(c: &Calibration, name: &str) -> f64 {
    c.estimates
        .iter()
        .find(|e| e.name == name)
        .map_or(f64::NAN, |e| e.std_error)
}

/// The same poses, read by the same encoders and camera, with and without the elbows: the
/// elbows' direction residuals shrink the geometry's standard errors.
#[test]
fn reading_the_elbows_determines_the_geometry_better() {
    let nominal = paper();
    let truth = perturbed(&nominal_with_elbows(&nominal), 41);
    let fit = |joints| {
        let r = rig(&truth, (1e-4, 0.0, 2e-4), joints);
        let data = measured(&nominal, &truth, paper_region(), (20, &r, 17));
        calibrate::calibrate(&nominal, &data, &r.noise(), None).unwrap()
    };
    let (with, without) = (fit(MeasuredJoints::All), fit(MeasuredJoints::Actuated));
    let ratios: Vec<f64> = without
        .estimates
        .iter()
        .map(|e| std_error(&with, &e.name) / e.std_error)
        .collect();
    let median = {
        let mut r = ratios.clone();
        r.sort_by(f64::total_cmp);
        r[r.len() / 2]
    };
    let worst = ratios.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "standard errors with the elbows over without: median {median:.3}, largest {worst:.3}; \
         observability O1 {:.3e} against {:.3e}",
        with.observability.o1, without.observability.o1
    );
    assert!(worst <= 1.0 + 1e-9, "{ratios:?}");
    assert!((0.15..=0.6).contains(&median), "{median}");
}

/// Five poses of the paper's robot give 15 loop residuals for its 15 parameters: refused;
/// with the elbows read, 30 for 18, and the fit determines every one.
#[test]
fn with_the_elbows_fewer_poses_suffice() {
    let nominal = paper();
    let truth = perturbed(&nominal_with_elbows(&nominal), 5);
    let data = |joints| {
        let r = rig(&truth, (0.0, 0.0, 0.0), joints);
        measured(&nominal, &truth, paper_region(), (5, &r, 23))
    };
    let e = calibrate::calibrate(
        &nominal,
        &data(MeasuredJoints::Actuated),
        &Noise::default(),
        None,
    )
    .unwrap_err();
    assert!(
        matches!(e, CalibrationError::TooFewPoses { residuals: 15, .. }),
        "{e}"
    );
    let c = calibrate::calibrate(
        &nominal,
        &data(MeasuredJoints::All),
        &Noise::default(),
        None,
    )
    .unwrap();
    assert_eq!((c.parameters, c.rank), (18, 18), "{:?}", c.fixed);
    let worst = c
        .estimates
        .iter()
        .map(|e| (e.value - truth.get(e.parameter)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn bad_elbow_columns_are_refused_by_row_and_column() {
    let header = "pose,theta_1,theta_2,theta_3,phi_1,phi_2,phi_3,x,y\n";
    let cases = [
        (
            "0,1,2,3,1,2,3,0.1,0.2\n1,1,2,3,1,inf,3,0.1,0.2\n",
            "row 2, phi_2",
        ),
        (
            "0,1,2,3,1,2,3,0.1,0.2\n1,1,2,3,0.1,0.2\n",
            "row 2, row: 6 cells",
        ),
        (
            "0,1,2,3,1,x,3,0.1,0.2\n",
            "row 1, phi_2: `x` is not a number",
        ),
    ];
    for (rows, expected) in cases {
        let e = MeasurementSet::<2>::from_csv(&format!("{header}{rows}"), 3).unwrap_err();
        assert!(
            e.to_string().contains(expected),
            "{e} (expected {expected})"
        );
    }
    // The elbows of another robot, or half of them.
    let e =
        MeasurementSet::<2>::from_csv(&format!("{header}0,1,2,3,1,2,3,0.1,0.2\n"), 4).unwrap_err();
    assert!(
        e.to_string().starts_with("header:")
            && e.to_string()
                .contains("phi_3,phi_4,x,y` with its passive angles"),
        "{e}"
    );
    let half = "pose,theta_1,theta_2,theta_3,phi_1,x,y\n0,1,2,3,1,0.1,0.2\n";
    let e = MeasurementSet::<2>::from_csv(half, 3).unwrap_err();
    assert!(e.to_string().starts_with("header:"), "{e}");
    // Rows with and without elbows in one set.
    let row = |phi: Option<Vec<f64>>| calibrate::Measurement::<2> {
        pose: 0.0,
        theta: vec![1.0, 2.0, 3.0],
        phi,
        x: Vector2::new(0.1, 0.2),
    };
    let e = MeasurementSet::new(vec![row(Some(vec![1.0; 3])), row(None)], 3).unwrap_err();
    assert!(
        e.to_string()
            .contains("row 2, phi: passive angles in some rows and not in others"),
        "{e}"
    );
    let e = MeasurementSet::new(vec![row(Some(vec![1.0; 2]))], 3).unwrap_err();
    assert!(
        e.to_string()
            .contains("row 1, phi: 2 passive angles where the robot has 3"),
        "{e}"
    );
    // A rig's elbow offsets must fit the robot.
    let rig = Rig::exact().with_elbows(0.0, vec![0.0; 2]).unwrap();
    let e = calibrate::read_states::<2>(
        &[(
            parallel_npd::robot::Configuration::zeros(3).unwrap(),
            Vector2::zeros(),
        )],
        3,
        &rig,
        1,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("elbow_offsets: 2 offsets for 3 joints"),
        "{e}"
    );
    let e = Rig::exact().with_elbows(-1.0, Vec::new()).unwrap_err();
    assert!(e.to_string().starts_with("elbow_noise:"), "{e}");
}

/// A set that reads the elbows round-trips through its CSV, the elbows' columns after the
/// actuated ones.
#[test]
fn an_elbow_set_round_trips_through_csv() {
    let nominal = paper();
    let g = nominal_with_elbows(&nominal);
    let r = rig(&g, (1e-4, 0.0, 2e-4), MeasuredJoints::All);
    let data = measured(&nominal, &g, paper_region(), (6, &r, 3));
    let text = data.to_csv();
    assert!(
        text.starts_with("pose,theta_1,theta_2,theta_3,phi_1,phi_2,phi_3,x,y\n"),
        "{text}"
    );
    assert_eq!(MeasurementSet::<2>::from_csv(&text, 3).unwrap(), data);
}
