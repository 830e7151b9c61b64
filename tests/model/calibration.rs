//! Kinematic calibration on both kinds: exact data give the true geometry to round-off; noisy
//! data give 95 % intervals that cover the truth about 95 % of the time; what the poses cannot
//! determine is named and held; bad data are refused by row and column.

use nalgebra::{SVector, Vector2, Vector3};
use parallel_npd::calibrate::{
    self, CalibrationError, Geometry, MeasurementSet, Noise, Rig, collect, workspace_poses,
};
use parallel_npd::robot::{Mechanism, PlatformRobot, Robot};
use parallel_npd::scene::{SceneRobot, with_geometry};

/// The nominal geometry moved by a few millimetres and milliradians, seeded: the truth.
pub(super) fn perturbed(nominal: &Geometry, seed: u64) -> Geometry {
    let mut rng = super::common::Rng::new(seed);
    let mut g = nominal.clone();
    for p in nominal.parameters() {
        let size = if p.unit() == "rad" { 0.01 } else { 0.003 };
        g.set(p, nominal.get(p) + rng.uniform(-size, size));
    }
    g
}

/// The truth's measurements at `count` poses near `centre`, read with `rig`.
pub(super) fn measured<R: SceneRobot<D>, const D: usize>(
    nominal: &R,
    truth_geometry: &Geometry,
    (centre, half): (SVector<f64, D>, SVector<f64, D>),
    (count, rig, seed): (usize, &Rig, u64),
) -> MeasurementSet<D> {
    let truth = with_geometry(nominal, truth_geometry).unwrap();
    let poses = workspace_poses(&truth, &centre, &half, (count, 0.1), seed).unwrap();
    collect(&truth, &poses, rig, seed + 1).unwrap()
}

fn rig_with_offsets(g: &Geometry, noise: (f64, f64, f64)) -> Rig {
    Rig::new(noise.0, noise.1, noise.2, g.offsets.clone()).unwrap()
}

pub(super) fn paper() -> Robot {
    Robot::preset("paper").unwrap()
}

pub(super) fn paper_region() -> (Vector2<f64>, Vector2<f64>) {
    (
        Robot::preset_home("paper").unwrap(),
        Vector2::new(0.04, 0.04),
    )
}

pub(super) fn platform_region() -> (Vector3<f64>, Vector3<f64>) {
    (Vector3::zeros(), Vector3::new(0.03, 0.03, 0.3))
}

/// Noise-free measurements: the fit returns every true parameter to round-off.
fn exact_recovery<R: SceneRobot<D>, const D: usize>(
    nominal: &R,
    region: (SVector<f64, D>, SVector<f64, D>),
) -> f64 {
    let g0 = Geometry::of(nominal);
    let truth = perturbed(&g0, 7);
    let data = measured(
        nominal,
        &truth,
        region,
        (40, &rig_with_offsets(&truth, (0.0, 0.0, 0.0)), 3),
    );
    let c = calibrate::calibrate(nominal, &data, &Noise::default(), None).unwrap();
    assert!(c.fixed.is_empty(), "{:?}", c.fixed);
    assert_eq!(c.rank, c.parameters);
    g0.parameters()
        .iter()
        .map(|p| (c.geometry.get(*p) - truth.get(*p)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn exact_data_give_the_true_geometry_to_round_off() {
    let point = exact_recovery(&paper(), paper_region());
    let platform = exact_recovery(&PlatformRobot::four_rrr(), platform_region());
    eprintln!("largest error: point {point:e}, platform {platform:e}");
    assert!(point < 1e-13, "point robot: {point:e}");
    assert!(platform < 1e-13, "platform robot: {platform:e}");
}

/// Of every parameter of `trials` seeded calibrations, the fraction whose 95 % interval holds
/// the truth: trial `k` measures `draw(k)`'s truth with its rig at `poses` poses (seeded from
/// `seed + k`).
pub(super) fn covered<R: SceneRobot<D>, const D: usize>(
    nominal: &R,
    region: (SVector<f64, D>, SVector<f64, D>),
    (trials, poses, seed): (u64, usize, u64),
    draw: impl Fn(u64) -> (Geometry, Rig),
) -> f64 {
    let (mut inside, mut total) = (0usize, 0usize);
    for k in 0..trials {
        let (truth, rig) = draw(k);
        let data = measured(nominal, &truth, region, (poses, &rig, seed + k));
        let c = calibrate::calibrate(nominal, &data, &rig.noise(), None).unwrap();
        for e in &c.estimates {
            let (lo, hi) = e.interval_95();
            let t = truth.get(e.parameter);
            inside += usize::from(lo <= t && t <= hi);
            total += 1;
        }
    }
    inside as f64 / total as f64
}

/// [`covered`] with camera and encoder noise and the truth's encoder offsets.
fn coverage<R: SceneRobot<D>, const D: usize>(
    nominal: &R,
    region: (SVector<f64, D>, SVector<f64, D>),
    trials: u64,
) -> f64 {
    let g0 = Geometry::of(nominal);
    covered(nominal, region, (trials, 30, 1000), |k| {
        let truth = perturbed(&g0, 100 + k);
        let rig = rig_with_offsets(&truth, (1e-4, 1e-3, 2e-4));
        (truth, rig)
    })
}

#[test]
fn intervals_from_noisy_data_cover_the_truth_about_95_percent_of_the_time() {
    let point = coverage(&paper(), paper_region(), 200);
    let platform = coverage(&PlatformRobot::four_rrr(), platform_region(), 200);
    eprintln!("coverage: point {point:.3}, platform {platform:.3}");
    for (kind, c) in [("point", point), ("platform", platform)] {
        assert!((0.90..=0.99).contains(&c), "{kind}: {c}");
    }
}

/// A platform that never turns cannot tell its attachment points from its base points: the
/// calibration names the combinations, holds the parameters it cannot fit, and fits the rest.
#[test]
fn what_the_poses_cannot_determine_is_named_and_held() {
    let nominal = PlatformRobot::four_rrr();
    let g0 = Geometry::of(&nominal);
    let truth = perturbed(&g0, 9);
    let flat = (Vector3::zeros(), Vector3::new(0.03, 0.03, 0.0));
    let rig = rig_with_offsets(&truth, (0.0, 0.0, 0.0));
    let data = measured(&nominal, &truth, flat, (40, &rig, 5));
    let c = calibrate::calibrate(&nominal, &data, &Noise::default(), None).unwrap();
    // Per branch, base and attachment point enter only as their difference: 2 directions each.
    assert_eq!(c.parameters - c.rank, 2 * nominal.n(), "{:?}", c.fixed);
    assert_eq!(c.undetermined.len(), 2 * nominal.n());
    for u in &c.undetermined {
        let names: Vec<&str> = u.combination.iter().map(|(n, _)| n.as_str()).collect();
        assert!(
            names.iter().any(|n| n.contains("attach")) && names.iter().any(|n| n.contains("base")),
            "{names:?}"
        );
    }
    // The fitted parameters still agree with the truth where they are determined: the lengths.
    for e in c
        .estimates
        .iter()
        .filter(|e| e.name.ends_with(".a") || e.name.ends_with(".b"))
    {
        assert!(
            (e.value - truth.get(e.parameter)).abs() < 1e-9,
            "{}",
            e.name
        );
    }
}

#[test]
fn too_few_poses_are_refused_with_the_counts() {
    let nominal = paper();
    let g0 = Geometry::of(&nominal);
    let data = measured(&nominal, &g0, paper_region(), (4, &Rig::exact(), 1));
    let e = calibrate::calibrate(&nominal, &data, &Noise::default(), None).unwrap_err();
    assert!(
        matches!(e, CalibrationError::TooFewPoses { poses: 4, .. }),
        "{e}"
    );
    assert!(
        e.to_string().contains("4 poses give 12 loop residuals"),
        "{e}"
    );
}

#[test]
fn bad_measurements_are_refused_by_row_and_column() {
    let header = "pose,theta_1,theta_2,theta_3,x,y\n";
    let cases = [
        ("0,1,2,3,0.1,0.2\n1,1,nan,3,0.1,0.2\n", "row 2, theta_2"),
        ("0,1,2,3,0.1,0.2\n1,1,2,3,0.1\n", "row 2, row: 5 cells"),
        ("0,1,2,3,0.1,abc\n", "row 1, y: `abc` is not a number"),
        ("", "rows: no measurements"),
    ];
    for (rows, expected) in cases {
        let e = MeasurementSet::<2>::from_csv(&format!("{header}{rows}"), 3).unwrap_err();
        assert!(
            e.to_string().contains(expected),
            "{e} (expected {expected})"
        );
    }
    let e = MeasurementSet::<2>::from_csv("pose,theta_1,x,y\n0,1,2,3\n", 3).unwrap_err();
    assert!(e.to_string().starts_with("header:"), "{e}");
    // A platform's set needs psi.
    let e = MeasurementSet::<3>::from_csv(header, 3).unwrap_err();
    assert!(e.to_string().contains("psi"), "{e}");
    // A set of another robot.
    let data = measured(
        &paper(),
        &Geometry::of(&paper()),
        paper_region(),
        (10, &Rig::exact(), 1),
    );
    let e = calibrate::calibrate(
        &Robot::preset("four_branch").unwrap(),
        &data,
        &Noise::default(),
        None,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("3 actuated angles per pose; the robot has 4"),
        "{e}"
    );
}

/// Held-out poses show the fit's error on data it did not see, beside the training residual.
#[test]
fn held_out_poses_are_predicted_by_the_fit() {
    let nominal = paper();
    let g0 = Geometry::of(&nominal);
    let truth = perturbed(&g0, 21);
    let rig = rig_with_offsets(&truth, (1e-4, 0.0, 2e-4));
    let all = measured(&nominal, &truth, paper_region(), (60, &rig, 8));
    let (train, test) = all.split_every(3).unwrap();
    let c = calibrate::calibrate(&nominal, &train, &rig.noise(), Some(&test)).unwrap();
    let (before, after) = c.held_out_rms_m.unwrap();
    eprintln!(
        "held out: {before:e} m nominal, {after:e} m fitted; train {:?}",
        c.train_rms_m
    );
    // The nominal geometry is millimetres off; the fitted one leaves the sensors' noise.
    assert!(before > 1e-3, "{before}");
    assert!(after < 3.0 * c.train_rms_m.1 && after > 1e-5, "{after}");
}

/// The poses chosen for the noise amplification index (O4) determine the geometry better than
/// as many drawn at random from the same candidates: a larger index, smaller standard errors.
#[test]
fn selected_poses_beat_random_ones_of_the_same_candidates() {
    use parallel_npd::calibrate::{Index, MeasuredJoints, Observability, select_poses};
    let nominal = paper();
    let (centre, half) = paper_region();
    let candidates = workspace_poses(&nominal, &centre, &half, (200, 0.1), 4).unwrap();
    let noise = Noise {
        camera: 1e-4,
        camera_angle: 0.0,
        encoder: 2e-4,
        elbow: 0.0,
    };
    let chosen = select_poses(
        &nominal,
        &candidates,
        12,
        (Index::O4, &noise),
        MeasuredJoints::Actuated,
    )
    .unwrap();
    let g0 = Geometry::of(&nominal);
    let truth = perturbed(&g0, 31);
    let rig = rig_with_offsets(&truth, (1e-4, 0.0, 2e-4));
    let truth_robot = with_geometry(&nominal, &truth).unwrap();
    let fit = |poses: &[Vector2<f64>], seed| {
        let data = collect(&truth_robot, poses, &rig, seed).unwrap();
        calibrate::calibrate(&nominal, &data, &noise, None).unwrap()
    };
    let random = &candidates[..12];
    let (a, b) = (fit(&chosen.poses, 1), fit(random, 1));
    let o4 = |o: Observability| o.o4;
    eprintln!(
        "O4 chosen {:e} random {:e}; mean std error chosen {:e} random {:e}",
        o4(a.observability),
        o4(b.observability),
        mean_std(&a),
        mean_std(&b)
    );
    assert!(o4(a.observability) > 2.0 * o4(b.observability));
    assert!(mean_std(&a) < mean_std(&b));
}

fn mean_std(c: &calibrate::Calibration) -> f64 {
    c.estimates.iter().map(|e| e.std_error).sum::<f64>() / c.estimates.len() as f64
}

/// Exact samples of the model's own motion (`X''` from its forward dynamics under known
/// torques) give the base parameters to round-off, on both kinds; what the regressor cannot
/// separate is named as absorbed, never silently fitted.
fn dynamic_round_off<R: Mechanism<D>, const D: usize>(
    robot: &R,
    centre: SVector<f64, D>,
    half: SVector<f64, D>,
) -> f64 {
    use parallel_npd::calibrate::{DynamicSample, identify_dynamics};
    let mut rng = super::common::Rng::new(5);
    let mut samples = Vec::new();
    while samples.len() < 200 {
        let x = SVector::<f64, D>::from_fn(|k, _| centre[k] + half[k] * rng.uniform(-1.0, 1.0));
        if robot.ik(&x).is_err() {
            continue;
        }
        let xdot = SVector::<f64, D>::from_fn(|_, _| rng.uniform(-0.3, 0.3));
        let tau: Vec<f64> = (0..robot.n()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let Ok(xddot) = parallel_npd::model::forward_dynamics(robot, &x, &xdot, &tau) else {
            continue;
        };
        samples.push(DynamicSample {
            x,
            xdot,
            xddot,
            tau,
        });
    }
    let (train, test) = samples.split_at(150);
    let id = identify_dynamics(robot, train, Some(test)).unwrap();
    eprintln!(
        "rank {} of {}, dependent {:?}",
        id.rank, id.parameters, id.dependent
    );
    assert!(id.inconsistent.is_empty(), "{:?}", id.inconsistent);
    assert!(id.held_out_rms.unwrap() < 1e-10, "{:?}", id.held_out_rms);
    id.base
        .iter()
        .map(|b| (b.value - b.nominal).abs() / b.nominal.abs().max(1e-3))
        .fold(0.0, f64::max)
}

#[test]
fn exact_motion_gives_the_base_dynamic_parameters_to_round_off() {
    let point = dynamic_round_off(&paper(), paper_region().0, Vector2::new(0.04, 0.04));
    let platform = dynamic_round_off(
        &PlatformRobot::four_rrr(),
        Vector3::zeros(),
        Vector3::new(0.03, 0.03, 0.3),
    );
    eprintln!("largest relative error: point {point:e}, platform {platform:e}");
    assert!(
        point < 1e-10 && platform < 1e-10,
        "point {point:e}, platform {platform:e}"
    );
}
