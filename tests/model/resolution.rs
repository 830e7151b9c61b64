//! Redundancy resolution (`model::Resolution`): `S^T tau = F` to round-off, the closed form's
//! norm below every other solution's, limits and preload respected, the bounded solution equal
//! to a brute-force search over active sets, and forces out of reach named, not clipped.

use crate::common;

use common::{PRESETS, Rng, random_states};
use nalgebra::Vector2;
use parallel_npd::model::{Resolution, ResolutionError};
use parallel_npd::robot::{ActuationJacobian, Robot};

/// `S` of every preset at random well-conditioned states.
fn jacobians(per_preset: usize) -> Vec<ActuationJacobian> {
    let mut out = Vec::new();
    for name in PRESETS {
        let robot = Robot::preset(name).unwrap();
        for (x, _) in random_states(name, per_preset, 3) {
            out.push(robot.s_matrix(&robot.ik(&x).unwrap()).unwrap());
        }
    }
    out
}

fn residual(s: &ActuationJacobian, tau: &[f64], f: &Vector2<f64>) -> f64 {
    (s.st_mul(tau) - f).norm()
}

fn weighted_norm2(tau: &[f64], w: &[f64]) -> f64 {
    tau.iter().zip(w).map(|(t, w)| w * t * t).sum()
}

#[test]
fn the_minimum_norm_torque_produces_the_force_and_no_other_is_smaller() {
    let mut rng = Rng::new(5);
    for s in jacobians(20) {
        let m = s.m();
        let w: Vec<f64> = (0..m).map(|_| rng.uniform(0.5, 2.0)).collect();
        let res = Resolution::new(m).unwrap().with_weights(&w).unwrap();
        let f = Vector2::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
        let mut tau = vec![0.0; m];
        res.min_norm(&s, &f, &mut tau).unwrap();
        assert!(
            residual(&s, &tau, &f) < 1e-12 * (1.0 + f.norm()),
            "{}",
            residual(&s, &tau, &f)
        );
        if m == 2 {
            continue; // one solution: nothing to compare with
        }
        let best = weighted_norm2(&tau, &w);
        for _ in 0..1000 {
            // tau + an internal force: the same F, a larger norm.
            let z: Vec<f64> = (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let mut n = vec![0.0; m];
            s.internal_part(&z, &mut n).unwrap();
            let other: Vec<f64> = tau.iter().zip(&n).map(|(t, n)| t + n).collect();
            assert!(residual(&s, &other, &f) < 1e-10);
            assert!(
                weighted_norm2(&other, &w) >= best - 1e-12,
                "a smaller solution exists"
            );
        }
    }
}

/// The bounded problem by brute force: every drive free, at its lower or at its upper bound;
/// for each pattern the least-norm free torques that make up the rest of the force; the
/// cheapest pattern whose free torques stay within their bounds. `None` when no pattern fits.
fn brute_force(
    s: &ActuationJacobian,
    f: &Vector2<f64>,
    w: &[f64],
    bounds: &[(f64, f64)],
) -> Option<Vec<f64>> {
    let m = s.m();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for code in 0..3usize.pow(m as u32) {
        let state: Vec<usize> = (0..m).map(|i| code / 3usize.pow(i as u32) % 3).collect();
        let mut tau = vec![0.0; m];
        let mut rest = *f;
        let mut gram = nalgebra::Matrix2::zeros();
        for i in 0..m {
            match state[i] {
                1 => tau[i] = bounds[i].0,
                2 => tau[i] = bounds[i].1,
                _ => {
                    let r = s.row(i).transpose();
                    gram += r * r.transpose() / w[i];
                }
            }
            if state[i] != 0 {
                rest -= tau[i] * s.row(i).transpose();
            }
        }
        let Some(inv) = gram
            .try_inverse()
            .filter(|_| gram.determinant().abs() > 1e-12)
        else {
            continue;
        };
        let lambda = inv * rest;
        let fits = (0..m).filter(|i| state[*i] == 0).all(|i| {
            tau[i] = s.row(i).dot(&lambda.transpose()) / w[i];
            tau[i] >= bounds[i].0 - 1e-12 && tau[i] <= bounds[i].1 + 1e-12
        });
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

#[test]
fn the_bounded_solution_equals_a_brute_force_search_and_respects_its_bounds() {
    let mut rng = Rng::new(9);
    let (mut bounded, mut infeasible) = (0, 0);
    for s in jacobians(12) {
        let m = s.m();
        let w: Vec<f64> = (0..m).map(|_| rng.uniform(0.5, 2.0)).collect();
        let limits: Vec<f64> = (0..m).map(|_| rng.uniform(0.3, 1.5)).collect();
        let res = Resolution::new(m)
            .unwrap()
            .with_weights(&w)
            .unwrap()
            .with_limits(&limits)
            .unwrap();
        let bounds: Vec<(f64, f64)> = limits.iter().map(|l| (-l, *l)).collect();
        for _ in 0..6 {
            let f = Vector2::new(rng.uniform(-12.0, 12.0), rng.uniform(-12.0, 12.0));
            let mut tau = vec![0.0; m];
            let got = res.solve(&s, &f, &mut tau);
            match brute_force(&s, &f, &w, &bounds) {
                Some(expected) => {
                    got.unwrap_or_else(|e| panic!("refused a reachable force: {e}"));
                    for (t, l) in tau.iter().zip(&limits) {
                        assert!(t.abs() <= l * (1.0 + 1e-12), "{t} past its limit {l}");
                    }
                    assert!(residual(&s, &tau, &f) < 1e-10, "{}", residual(&s, &tau, &f));
                    for (a, b) in tau.iter().zip(&expected) {
                        assert!((a - b).abs() < 1e-8, "{tau:?} vs brute force {expected:?}");
                    }
                    bounded += usize::from(
                        tau.iter()
                            .zip(&limits)
                            .any(|(t, l)| (t.abs() - l).abs() < 1e-12),
                    );
                }
                None => {
                    infeasible += 1;
                    assert!(
                        matches!(got, Err(ResolutionError::Infeasible { .. })),
                        "{got:?}"
                    );
                }
            }
        }
    }
    // The cases exercised every branch of the solver: limits hit, and forces out of reach.
    assert!(
        bounded > 10 && infeasible > 20,
        "{bounded} bounded, {infeasible} infeasible"
    );
}

#[test]
fn a_force_out_of_reach_is_named_with_its_direction_and_margin() {
    let robot = Robot::paper();
    let s = robot
        .s_matrix(&robot.ik(&Vector2::new(0.147, 0.218)).unwrap())
        .unwrap();
    let res = Resolution::new(3)
        .unwrap()
        .with_limits(&[0.1, 0.1, 0.1])
        .unwrap();
    let mut tau = [0.0; 3];
    let e = res
        .solve(&s, &Vector2::new(0.0, 100.0), &mut tau)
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
}

#[test]
fn a_preload_keeps_every_drive_on_its_side_and_is_refused_above_a_limit() {
    let robot = Robot::paper();
    let mut rng = Rng::new(13);
    let (mut loaded, mut refused) = (0, 0);
    for (x, _) in random_states("paper", 30, 17) {
        let s = robot.s_matrix(&robot.ik(&x).unwrap()).unwrap();
        let sides = Resolution::null_space_sides(&s).unwrap();
        let res = Resolution::new(3)
            .unwrap()
            .with_limits(&[3.0; 3])
            .unwrap()
            .with_preload(&sides, 0.2)
            .unwrap();
        // The preload is a one-sided bound per drive: what the brute force searches over.
        let bounds: Vec<(f64, f64)> = sides
            .iter()
            .map(|d| if *d > 0.0 { (0.2, 3.0) } else { (-3.0, -0.2) })
            .collect();
        for _ in 0..4 {
            let f = Vector2::new(rng.uniform(-12.0, 12.0), rng.uniform(-12.0, 12.0));
            let mut tau = [0.0; 3];
            match (
                res.solve(&s, &f, &mut tau),
                brute_force(&s, &f, &[1.0; 3], &bounds),
            ) {
                (Ok(()), Some(expected)) => {
                    loaded += 1;
                    assert!(residual(&s, &tau, &f) < 1e-10);
                    for ((t, side), e) in tau.iter().zip(&sides).zip(&expected) {
                        assert!(t * side >= 0.2 - 1e-12, "{tau:?} not loaded to {sides:?}");
                        assert!((t - e).abs() < 1e-8, "{tau:?} vs brute force {expected:?}");
                    }
                }
                (Err(ResolutionError::Infeasible { .. }), None) => refused += 1,
                (got, expected) => panic!("{got:?} but the brute force found {expected:?}"),
            }
        }
    }
    assert!(
        loaded > 30 && refused > 5,
        "{loaded} loaded, {refused} out of reach"
    );
    let e = Resolution::new(3)
        .unwrap()
        .with_limits(&[0.1, 1.0, 1.0])
        .unwrap()
        .with_preload(&[1.0, 1.0, -1.0], 0.5)
        .unwrap()
        .solve(
            &Robot::paper()
                .s_matrix(&Robot::paper().ik(&Vector2::new(0.147, 0.218)).unwrap())
                .unwrap(),
            &Vector2::zeros(),
            &mut [0.0; 3],
        )
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("drive 1: a preload of 0.5 N m is above its limit of 0.1 N m"),
        "{e}"
    );
}

#[test]
fn bad_settings_are_typed_errors() {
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
