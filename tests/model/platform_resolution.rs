//! Redundancy resolution on platform robots (`Resolution::min_norm_platform`,
//! `solve_platform`): the wrench `S^T tau = F` to round-off, the closed form's norm below every
//! other solution's, the bounded solution equal to a brute-force search over active sets with
//! limits and a one-sided preload, and a wrench out of reach named with its direction. The
//! 4-RRR at random poses; the 3-RRR has one solution (a check of the closed form alone).

use nalgebra::{DMatrix, DVector, Vector3};
use parallel_npd::model::{Resolution, ResolutionError};
use parallel_npd::robot::{PlatformRobot, TaskMatrix};

/// A fixed linear congruential sequence.
struct Draws(u64);

impl Draws {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// `S` of `robot` at `n` random poses within 1 cm and 0.1 rad of home.
fn jacobians(robot: &PlatformRobot, n: usize, d: &mut Draws) -> Vec<TaskMatrix> {
    (0..n)
        .filter_map(|_| {
            let x = Vector3::new(
                d.uniform(-0.01, 0.01),
                d.uniform(-0.01, 0.01),
                d.uniform(-0.1, 0.1),
            );
            robot.ik(&x).ok().map(|m| m.s)
        })
        .collect()
}

fn residual(s: &TaskMatrix, tau: &[f64], f: &Vector3<f64>) -> f64 {
    let got: Vector3<f64> = s.tr_mul(&DVector::from_column_slice(tau));
    (got - f).norm()
}

fn weighted_norm2(tau: &[f64], w: &[f64]) -> f64 {
    tau.iter().zip(w).map(|(t, w)| w * t * t).sum()
}

/// The bounded problem by brute force: every drive free, at its lower or at its upper bound;
/// for each pattern the least weighted-norm free torques that make up the rest of the wrench
/// (by SVD); the cheapest pattern whose free torques stay within their bounds.
fn brute_force(
    s: &TaskMatrix,
    f: &Vector3<f64>,
    w: &[f64],
    bounds: &[(f64, f64)],
) -> Option<Vec<f64>> {
    let m = s.nrows();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for code in 0..3usize.pow(m as u32) {
        let state: Vec<usize> = (0..m).map(|i| code / 3usize.pow(i as u32) % 3).collect();
        let mut tau = vec![0.0; m];
        for i in 0..m {
            tau[i] = match state[i] {
                1 => bounds[i].0,
                2 => bounds[i].1,
                _ => 0.0,
            };
        }
        let rest = f - s.tr_mul(&DVector::from_column_slice(&tau));
        let free: Vec<usize> = (0..m).filter(|i| state[*i] == 0).collect();
        // u = sqrt(w) tau on the free drives: A u = rest with A = S_f^T W_f^-1/2.
        let a = DMatrix::from_fn(3, free.len(), |r, c| s[(free[c], r)] / w[free[c]].sqrt());
        if !free.is_empty() {
            let u = a.clone().svd(true, true).solve(&rest, 1e-12).ok()?;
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

#[test]
fn the_minimum_norm_torque_produces_the_wrench_and_no_other_is_smaller() {
    let mut d = Draws(3);
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        let k = robot.k();
        for s in jacobians(&robot, 20, &mut d) {
            let w: Vec<f64> = (0..k).map(|_| d.uniform(0.5, 2.0)).collect();
            let res = Resolution::new(k).unwrap().with_weights(&w).unwrap();
            let f = Vector3::new(
                d.uniform(-5.0, 5.0),
                d.uniform(-5.0, 5.0),
                d.uniform(-0.2, 0.2),
            );
            let mut tau = vec![0.0; k];
            res.min_norm_platform(&s, &f, &mut tau).unwrap();
            assert!(residual(&s, &tau, &f) < 1e-12 * (1.0 + f.norm()));
            if k == 3 {
                continue;
            }
            // The null space of S^T: one internal force on the 4-RRR.
            let sides = Resolution::platform_null_space_sides(&s).unwrap();
            let n = DVector::from_vec(sides.clone());
            let internal = &n - &s * (s.clone().pseudo_inverse(1e-12).unwrap() * &n);
            let best = weighted_norm2(&tau, &w);
            for step in [-0.3, -0.01, 0.01, 0.3] {
                let other: Vec<f64> = tau
                    .iter()
                    .zip(internal.iter())
                    .map(|(t, n)| t + step * n)
                    .collect();
                assert!(residual(&s, &other, &f) < 1e-10);
                assert!(
                    weighted_norm2(&other, &w) > best,
                    "a smaller solution exists"
                );
            }
        }
    }
}

#[test]
fn the_bounded_solution_equals_a_brute_force_search_with_limits_and_a_preload() {
    let mut d = Draws(7);
    let robot = PlatformRobot::four_rrr();
    let (mut limited, mut loaded, mut refused) = (0, 0, 0);
    for s in jacobians(&robot, 30, &mut d) {
        let w: Vec<f64> = (0..4).map(|_| d.uniform(0.5, 2.0)).collect();
        let limits: Vec<f64> = (0..4).map(|_| d.uniform(0.5, 2.0)).collect();
        let sides = Resolution::platform_null_space_sides(&s).unwrap();
        let plain = Resolution::new(4)
            .unwrap()
            .with_weights(&w)
            .unwrap()
            .with_limits(&limits)
            .unwrap();
        let preloaded = plain.clone().with_preload(&sides, 0.2).unwrap();
        let bounds = |preload: bool| -> Vec<(f64, f64)> {
            (0..4)
                .map(|i| match (preload, sides[i] > 0.0) {
                    (false, _) => (-limits[i], limits[i]),
                    (true, true) => (0.2, limits[i]),
                    (true, false) => (-limits[i], -0.2),
                })
                .collect()
        };
        for _ in 0..4 {
            let f = Vector3::new(
                d.uniform(-15.0, 15.0),
                d.uniform(-15.0, 15.0),
                d.uniform(-0.6, 0.6),
            );
            for (res, preload) in [(&plain, false), (&preloaded, true)] {
                let mut tau = vec![0.0; 4];
                let b = bounds(preload);
                match (
                    res.solve_platform(&s, &f, &mut tau),
                    brute_force(&s, &f, &w, &b),
                ) {
                    (Ok(()), Some(expected)) => {
                        assert!(residual(&s, &tau, &f) < 1e-10, "{}", residual(&s, &tau, &f));
                        for ((t, e), (lo, hi)) in tau.iter().zip(&expected).zip(&b) {
                            assert!(
                                *t >= lo - 1e-12 && *t <= hi + 1e-12,
                                "{tau:?} outside {b:?}"
                            );
                            assert!((t - e).abs() < 1e-8, "{tau:?} vs brute force {expected:?}");
                        }
                        let at_bound = tau
                            .iter()
                            .zip(&b)
                            .any(|(t, (lo, hi))| (t - lo).abs() < 1e-12 || (t - hi).abs() < 1e-12);
                        if preload {
                            loaded += 1
                        } else {
                            limited += usize::from(at_bound)
                        }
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
                        refused += 1;
                        assert_eq!(force.len(), 3);
                        assert!((direction.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
                        assert!(asked > reachable);
                    }
                    (got, expected) => panic!("{got:?} but the brute force found {expected:?}"),
                }
            }
        }
    }
    // Every branch of the solver exercised: limits hit, preloads held, wrenches out of reach.
    assert!(
        limited > 10 && loaded > 10 && refused > 10,
        "{limited} limited, {loaded} loaded, {refused} refused"
    );
}

#[test]
fn an_s_of_another_robot_is_a_typed_error() {
    let res = Resolution::new(4).unwrap();
    let s = TaskMatrix::zeros(3);
    let e = res
        .solve_platform(&s, &Vector3::zeros(), &mut [0.0; 4])
        .unwrap_err();
    assert!(
        e.to_string().contains("S rows: needs 4 entries, got 3"),
        "{e}"
    );
    let e = res
        .min_norm_platform(&TaskMatrix::zeros(9), &Vector3::zeros(), &mut [0.0; 4])
        .unwrap_err();
    assert!(e.to_string().contains("at most 8 drives"), "{e}");
}

#[test]
fn the_internal_force_is_in_the_null_space_even_at_the_symmetric_home_pose() {
    let robot = PlatformRobot::four_rrr();
    let mut d = Draws(21);
    // Home, where the all-ones torque produces a pure wrench (no internal part), and around it.
    let mut poses = vec![Vector3::zeros()];
    poses.extend((0..10).map(|_| {
        Vector3::new(
            d.uniform(-0.01, 0.01),
            d.uniform(-0.01, 0.01),
            d.uniform(-0.1, 0.1),
        )
    }));
    for x in poses {
        let s = robot.ik(&x).unwrap().s;
        let n = parallel_npd::robot::internal_force_direction(&s, None).unwrap();
        let wrench: Vector3<f64> = s.tr_mul(&n);
        assert!(
            (n.norm() - 1.0).abs() < 1e-12 && wrench.norm() < 1e-12,
            "{x:?}: {wrench:?}"
        );
        let sides = Resolution::platform_null_space_sides(&s).unwrap();
        assert!(sides.iter().zip(n.iter()).all(|(side, v)| side * v >= 0.0));
    }
    // The 3-RRR has no internal force.
    let s = PlatformRobot::three_rrr().ik(&Vector3::zeros()).unwrap().s;
    assert!(parallel_npd::robot::internal_force_direction(&s, None).is_none());
}
