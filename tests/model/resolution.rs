//! Redundancy resolution (`model::Resolution`), each check written once and run on every kind
//! of robot (the point presets; the 3-RRR and 4-RRR platforms): `S^T tau = F` to round-off,
//! the closed form's norm below every other solution's, the bounded solution equal to a
//! brute-force search over active sets with limits and with a one-sided preload, a force out
//! of reach named with its direction, the internal force in the null space even at a
//! symmetric pose, and bad settings refused.

use crate::common::{PRESETS, Rng, random_platform_states, random_states};
use nalgebra::{DMatrix, SVector, Vector2, Vector3};
use parallel_npd::model::{Resolution, ResolutionError};
use parallel_npd::prelude::*;
use parallel_npd::robot::{ActuationJacobian, PlatformRobot, Robot};

/// `S` of every point preset at random well-conditioned states.
fn point_jacobians(per_preset: usize) -> Vec<ActuationJacobian<2>> {
    let mut out = Vec::new();
    for name in PRESETS {
        let robot = Robot::preset(name).unwrap();
        for (x, _) in random_states(name, per_preset, 3) {
            out.push(robot.s_at(&robot.ik(&x).unwrap(), &x).unwrap());
        }
    }
    out
}

/// `S` of both platform presets at random poses within 1 cm and 0.1 rad of home.
fn platform_jacobians(per_preset: usize) -> Vec<ActuationJacobian<3>> {
    let mut rng = Rng::new(3);
    let mut out = Vec::new();
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        for (x, _) in random_platform_states(&mut rng, per_preset, 0.01) {
            out.push(robot.s_at(&robot.ik(&x).unwrap(), &x).unwrap());
        }
    }
    out
}

fn residual<const D: usize>(s: &ActuationJacobian<D>, tau: &[f64], f: &SVector<f64, D>) -> f64 {
    (s.st_mul(tau) - f).norm()
}

fn weighted_norm2(tau: &[f64], w: &[f64]) -> f64 {
    tau.iter().zip(w).map(|(t, w)| w * t * t).sum()
}

fn random_vector<const D: usize>(rng: &mut Rng, scale: &[f64]) -> SVector<f64, D> {
    SVector::from_fn(|i, _| rng.uniform(-scale[i], scale[i]))
}

/// The force (and for a platform moment) scales the checks draw from: N (N m).
fn force_scale<const D: usize>(large: bool) -> Vec<f64> {
    let (f, moment) = if large { (12.0, 0.5) } else { (5.0, 0.2) };
    (0..D).map(|i| if i < 2 { f } else { moment }).collect()
}

/// The closed form produces `F` and every other solution (it plus an internal force) is
/// larger in the weighted norm.
fn check_min_norm<const D: usize>(jacobians: &[ActuationJacobian<D>], rng: &mut Rng) -> usize {
    let mut compared = 0;
    for s in jacobians {
        let m = s.m();
        let w: Vec<f64> = (0..m).map(|_| rng.uniform(0.5, 2.0)).collect();
        let res = Resolution::new(m).unwrap().with_weights(&w).unwrap();
        let f = random_vector::<D>(rng, &force_scale::<D>(false));
        let mut tau = vec![0.0; m];
        res.min_norm(s, &f, &mut tau).unwrap();
        let r = residual(s, &tau, &f);
        assert!(r < 1e-12 * (1.0 + f.norm()), "{r:e}");
        if m == D {
            continue; // one solution: nothing to compare with
        }
        let best = weighted_norm2(&tau, &w);
        for _ in 0..200 {
            let z: Vec<f64> = (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let mut n = vec![0.0; m];
            s.internal_part(&z, &mut n).unwrap();
            let other: Vec<f64> = tau.iter().zip(&n).map(|(t, n)| t + n).collect();
            assert!(residual(s, &other, &f) < 1e-10);
            assert!(
                weighted_norm2(&other, &w) >= best - 1e-12,
                "a smaller solution"
            );
            compared += 1;
        }
    }
    compared
}

#[test]
fn the_minimum_norm_torque_produces_the_force_and_no_other_is_smaller() {
    let mut rng = Rng::new(5);
    assert!(check_min_norm(&point_jacobians(20), &mut rng) > 1000);
    assert!(check_min_norm(&platform_jacobians(20), &mut rng) > 1000);
}

/// The bounded problem by brute force: every drive free, at its lower or at its upper bound;
/// for each pattern the least weighted-norm free torques that make up the rest of the force
/// (by SVD); the cheapest pattern whose free torques stay within their bounds. `None` when no
/// pattern fits.
fn brute_force<const D: usize>(
    s: &ActuationJacobian<D>,
    f: &SVector<f64, D>,
    w: &[f64],
    bounds: &[(f64, f64)],
) -> Option<Vec<f64>> {
    let m = s.m();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for code in 0..3usize.pow(m as u32) {
        let state: Vec<usize> = (0..m).map(|i| code / 3usize.pow(i as u32) % 3).collect();
        let mut tau: Vec<f64> = (0..m)
            .map(|i| match state[i] {
                1 => bounds[i].0,
                2 => bounds[i].1,
                _ => 0.0,
            })
            .collect();
        let rest = f - s.st_mul(&tau);
        let free: Vec<usize> = (0..m).filter(|i| state[*i] == 0).collect();
        if !free.is_empty() {
            // u = sqrt(w) tau on the free drives: A u = rest with A = S_f^T W_f^-1/2.
            let a = DMatrix::from_fn(D, free.len(), |r, c| s.row(free[c])[r] / w[free[c]].sqrt());
            let rest = DMatrix::from_column_slice(D, 1, rest.as_slice());
            let u = a.svd(true, true).solve(&rest, 1e-12).ok()?;
            for (c, i) in free.iter().enumerate() {
                tau[*i] = u[c] / w[*i].sqrt();
            }
        }
        let fits = free
            .iter()
            .all(|i| tau[*i] >= bounds[*i].0 - 1e-12 && tau[*i] <= bounds[*i].1 + 1e-12);
        if !fits || residual(s, &tau, f) > 1e-9 {
            continue;
        }
        let cost = weighted_norm2(&tau, w);
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, tau));
        }
    }
    best.map(|(_, t)| t)
}

/// How often the bounded solver hit a bound, held a preload, and refused a force.
#[derive(Debug, Default)]
struct Exercised {
    limited: usize,
    loaded: usize,
    refused: usize,
}

/// The bounded solver against [`brute_force`] at `s` for random forces, with random limits and
/// (when the robot is redundant) with a preload of 0.2 N m on the internal force's sides.
fn check_bounded<const D: usize>(s: &ActuationJacobian<D>, rng: &mut Rng, seen: &mut Exercised) {
    let m = s.m();
    let w: Vec<f64> = (0..m).map(|_| rng.uniform(0.5, 2.0)).collect();
    let limits: Vec<f64> = (0..m).map(|_| rng.uniform(0.3, 2.0)).collect();
    let plain = Resolution::new(m)
        .unwrap()
        .with_weights(&w)
        .unwrap()
        .with_limits(&limits)
        .unwrap();
    let sides = Resolution::null_space_sides(s).ok();
    let mut setups = vec![(plain.clone(), None)];
    if let Some(sides) = &sides {
        setups.push((plain.with_preload(sides, 0.2).unwrap(), Some(sides.clone())));
    }
    for _ in 0..4 {
        let f = random_vector::<D>(rng, &force_scale::<D>(true));
        for (res, sides) in &setups {
            let bounds: Vec<(f64, f64)> = (0..m)
                .map(|i| match sides.as_ref().map(|s| s[i] > 0.0) {
                    None => (-limits[i], limits[i]),
                    Some(true) => (0.2, limits[i]),
                    Some(false) => (-limits[i], -0.2),
                })
                .collect();
            let mut tau = vec![0.0; m];
            match (res.solve(s, &f, &mut tau), brute_force(s, &f, &w, &bounds)) {
                (Ok(()), Some(expected)) => {
                    assert!(residual(s, &tau, &f) < 1e-10, "{}", residual(s, &tau, &f));
                    for ((t, e), (lo, hi)) in tau.iter().zip(&expected).zip(&bounds) {
                        assert!(
                            *t >= lo - 1e-12 && *t <= hi + 1e-12,
                            "{tau:?} outside {bounds:?}"
                        );
                        assert!((t - e).abs() < 1e-8, "{tau:?} vs brute force {expected:?}");
                    }
                    let at_bound = tau
                        .iter()
                        .zip(&limits)
                        .any(|(t, l)| (t.abs() - l).abs() < 1e-12);
                    seen.loaded += usize::from(sides.is_some());
                    seen.limited += usize::from(sides.is_none() && at_bound);
                }
                (
                    Err(ResolutionError::Infeasible {
                        force,
                        direction,
                        asked,
                        reachable,
                    }),
                    None,
                ) => {
                    seen.refused += 1;
                    assert_eq!(force.len(), D);
                    assert!((direction.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
                    assert!(asked > reachable);
                }
                (got, expected) => panic!("{got:?} but the brute force found {expected:?}"),
            }
        }
    }
}

#[test]
fn the_bounded_solution_equals_a_brute_force_search_with_limits_and_a_preload() {
    let mut rng = Rng::new(9);
    for (kind, seen) in [
        ("point", {
            let mut seen = Exercised::default();
            point_jacobians(12)
                .iter()
                .for_each(|s| check_bounded(s, &mut rng, &mut seen));
            seen
        }),
        ("platform", {
            let mut seen = Exercised::default();
            platform_jacobians(25)
                .iter()
                .for_each(|s| check_bounded(s, &mut rng, &mut seen));
            seen
        }),
    ] {
        // Every branch of the solver exercised: limits hit, preloads held, forces out of reach.
        eprintln!("{kind}: {seen:?}");
        assert!(
            seen.limited > 10 && seen.loaded > 10 && seen.refused > 10,
            "{kind}: {seen:?}"
        );
    }
}

#[test]
fn a_force_out_of_reach_is_named_with_its_direction_and_margin() {
    let robot = Robot::paper();
    let x = Vector2::new(0.147, 0.218);
    let s = robot.s_at(&robot.ik(&x).unwrap(), &x).unwrap();
    let res = Resolution::new(3)
        .unwrap()
        .with_limits(&[0.1, 0.1, 0.1])
        .unwrap();
    let e = res
        .solve(&s, &Vector2::new(0.0, 100.0), &mut [0.0; 3])
        .unwrap_err();
    let ResolutionError::Infeasible {
        asked,
        reachable,
        direction,
        ..
    } = e.clone()
    else {
        panic!("{e}");
    };
    assert!(asked > reachable, "{e}");
    assert!((direction[0].hypot(direction[1]) - 1.0).abs() < 1e-12);
    assert!(
        e.to_string().contains("out of reach of the torque bounds"),
        "{e}"
    );
    let e = Resolution::new(3)
        .unwrap()
        .with_limits(&[0.1, 1.0, 1.0])
        .unwrap()
        .with_preload(&[1.0, 1.0, -1.0], 0.5)
        .unwrap()
        .solve(&s, &Vector2::zeros(), &mut [0.0; 3])
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("drive 1: a preload of 0.5 N m is above its limit of 0.1 N m"),
        "{e}"
    );
}

/// The unit internal force at `s` moves nothing and has the sides `null_space_sides` reports;
/// `None` when the robot has none.
fn internal_force_check<const D: usize>(s: &ActuationJacobian<D>) -> Option<f64> {
    let m = s.m();
    let mut n = vec![0.0; m];
    if !s.internal_direction(None, &mut n) {
        assert!(Resolution::null_space_sides(s).is_err());
        return None;
    }
    let norm = n.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-12);
    let sides = Resolution::null_space_sides(s).unwrap();
    assert!(sides.iter().zip(&n).all(|(side, v)| side * v >= 0.0));
    Some(s.st_mul(&n).norm())
}

#[test]
fn the_internal_force_is_in_the_null_space_even_at_a_symmetric_pose() {
    // The 4-RRR's home is symmetric: the all-ones torque there is a pure wrench.
    let robot = PlatformRobot::four_rrr();
    let home = Vector3::zeros();
    let at_home = robot.s_at(&robot.ik(&home).unwrap(), &home).unwrap();
    let mut jacobians = platform_jacobians(10);
    jacobians.push(at_home);
    let platform: Vec<_> = jacobians.iter().map(internal_force_check).collect();
    let point: Vec<_> = point_jacobians(10)
        .iter()
        .map(internal_force_check)
        .collect();
    // The 3-RRR and the two-branch point robot have none; every other has one that moves
    // nothing (round-off).
    assert_eq!(platform.iter().filter(|w| w.is_none()).count(), 10);
    assert_eq!(point.iter().filter(|w| w.is_none()).count(), 10);
    let worst = platform
        .iter()
        .chain(&point)
        .flatten()
        .fold(0.0_f64, |a, b| a.max(*b));
    assert!(worst < 1e-12, "S^T n = {worst:e}");
}

#[test]
fn an_s_of_another_robot_and_bad_settings_are_typed_errors() {
    let res = Resolution::new(4).unwrap();
    let e = res
        .solve(
            &ActuationJacobian::<3>::zeros(3),
            &Vector3::zeros(),
            &mut [0.0; 4],
        )
        .unwrap_err();
    assert!(e.to_string().contains("needs 4 entries, got 3"), "{e}");
    assert!(matches!(
        Resolution::new(1),
        Err(ResolutionError::Setting {
            field: "actuators",
            ..
        })
    ));
    let r = Resolution::new(3).unwrap();
    assert!(r.clone().with_weights(&[1.0, 0.0, 1.0]).is_err());
    assert!(r.clone().with_weights(&[1.0, 1.0]).is_err());
    assert!(r.clone().with_limits(&[1.0, f64::NAN, 1.0]).is_err());
    assert!(r.clone().with_preload(&[1.0, 0.5, 1.0], 0.1).is_err());
    assert!(r.with_preload(&[1.0, 1.0, 1.0], -0.1).is_err());
}
