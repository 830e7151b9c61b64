//! The neural PD law term by term, its weight rate, and the closed-loop claims.

use crate::common;
use parallel_npd::prelude::*;

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{
    AdaptiveLaw, NeuralPd, NeuralPdGains, Observation, RbfNetwork, Target,
};
use parallel_npd::robot::Robot;
use parallel_npd::runner::{ModelKind, RunOutcome};
use parallel_npd::scene;
use std::path::Path;

fn law() -> NeuralPd {
    let gains = NeuralPdGains {
        kp: Matrix2::new(15.0, 0.0, 0.0, 20.0),
        kd: DMatrix::identity(3, 3) * 0.5,
        kv: DMatrix::identity(9, 9) * 0.2,
        kappa1: 0.1,
        kappa2: 0.3,
        mu: 0.001,
    };
    NeuralPd::new(
        gains,
        RbfNetwork::diagonal(6, 8, 10.0, 5.0, 3).unwrap(),
        Robot::paper(),
    )
    .unwrap()
}

fn x_d() -> Target {
    Target::fixed(Vector2::new(0.1, 0.24)).unwrap()
}

#[test]
fn eq18_terms_match_a_hand_computation() {
    let c = law();
    let robot = Robot::paper();
    let x = Vector2::new(0.147, 0.218);
    let xdot = Vector2::new(0.01, -0.02);
    let q = robot.ik(&x).unwrap();
    let qd = robot.joint_rates_at(&q, &x, &xdot).unwrap();
    let obs = Observation::new(0.0, (x, xdot), (q, qd), x_d().reference(0.0));
    let weights: Vec<f64> = (0..27).map(|i| 0.01 * i as f64 - 0.1).collect();
    let t = c.terms(&obs, &weights).unwrap();
    // By hand: S-hat rows are (b cos(t+p), b sin(t+p)) / (a b sin p); (S^T)^+ = S (S^T S)^-1.
    let rows: Vec<[f64; 2]> = (0..3)
        .map(|i| {
            let (th, ph) = (q.theta(i), q.phi(i));
            let d = 0.1 * 0.1 * ph.sin();
            [0.1 * (th + ph).cos() / d, 0.1 * (th + ph).sin() / d]
        })
        .collect();
    let s = DMatrix::from_fn(3, 2, |i, j| rows[i][j]);
    let xt = Vector2::new(0.1, 0.24) - x;
    let u = nalgebra::DVector::from_vec(vec![15.0 * xt[0], 20.0 * xt[1]]);
    let prop = &s * (s.transpose() * &s).try_inverse().unwrap() * u;
    let mut sigma = vec![1.0];
    for j in 0..8 {
        let cj = 10.0 - 20.0 * j as f64 / 7.0;
        sigma.push((-(q.as_slice().iter().map(|v| (v - cj).powi(2)).sum::<f64>()) / 50.0).exp());
    }
    for i in 0..3 {
        let nn: f64 = (0..9).map(|j| weights[j + 9 * i] * sigma[j]).sum();
        assert!((t.proportional[i] - prop[i]).abs() < 1e-12);
        assert!((t.damping[i] + 0.5 * qd.theta(i)).abs() < 1e-12);
        assert!((t.network[i] - nn).abs() < 1e-12);
        assert!((t.tau[i] - (prop[i] - 0.5 * qd.theta(i) + nn)).abs() < 1e-12);
    }
    // Eq. (20) by hand.
    let mut rate = vec![0.0; 27];
    c.weight_rate(&obs, &weights, &mut rate).unwrap();
    let f = xt / (1.0 + xt.norm());
    let r = &s * nalgebra::DVector::from_vec(vec![xdot[0] - 0.001 * f[0], xdot[1] - 0.001 * f[1]]);
    let leak = 0.1 * xt.norm() * xdot.norm() + 0.3 * xdot.norm();
    for k in 0..3 {
        for j in 0..9 {
            let expect = -0.2 * sigma[j] * r[k] - leak * 0.2 * weights[j + 9 * k];
            assert!((rate[j + 9 * k] - expect).abs() < 1e-12, "rate[{j},{k}]");
        }
    }
}

#[test]
fn network_output_is_linear_in_weights_and_smooth_in_q() {
    let net = RbfNetwork::diagonal(2, 3, 1.0, 0.7, 1).unwrap();
    let w = [0.3, -0.2, 0.5, 0.1];
    let out = |x: &[f64]| {
        let mut s = [0.0; 4];
        net.activations(x, &mut s);
        let mut y = [0.0];
        net.output(&w, &s, &mut y);
        y[0]
    };
    // d/dx_0 of sum_j w_j exp(-|x - c_j|^2 / (2 p^2)) against central differences.
    let x = [0.2, -0.1];
    let h = 1e-6;
    let fd = (out(&[x[0] + h, x[1]]) - out(&[x[0] - h, x[1]])) / (2.0 * h);
    let mut s = [0.0; 4];
    net.activations(&x, &mut s);
    let centres = [1.0, 0.0, -1.0];
    let exact: f64 = (0..3)
        .map(|j| w[j + 1] * s[j + 1] * (-(x[0] - centres[j]) / (0.7 * 0.7)))
        .sum();
    assert!((fd - exact).abs() < 1e-8, "{fd} vs {exact}");
    assert_eq!(s[0], 1.0, "bias input");
}

#[test]
fn tuned_scene_meets_1mm_on_both_models() {
    for name in ["scenes/tuned.toml", "scenes/tuned_uncertain.toml"] {
        let p = scene::load_as::<Robot, 2>(Path::new(name)).unwrap();
        assert!(p.theorem4().unwrap().unwrap().mu_satisfies_21);
        for model in [ModelKind::Analytic, ModelKind::Engine] {
            let run = p.run(model, 4.0).unwrap();
            assert!(run.stop.is_finished());
            let (s, trace) = (run.summary(), &run.trace);
            let settle = s.settle_time_1mm_s.expect("settles");
            assert!(
                settle <= 2.5,
                "{name} {}: settles at {settle} s",
                trace.model
            );
            assert!(s.final_error_m < 1e-3);
        }
    }
}

#[test]
fn pd_plus_exact_gravity_converges_to_the_target() {
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/baseline_pd_gravity.toml")).unwrap();
    let run = p.run(ModelKind::Analytic, 60.0).unwrap();
    assert!(run.stop.is_finished());
    let e = run.summary().final_error_m;
    assert!(e < 1e-4, "final error {e} m");
}

#[test]
fn paper_scene_leaves_a_large_residual_as_reported() {
    // The README's finding, kept honest: with the paper's gains the error stays near 7 cm.
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/paper.toml")).unwrap();
    let e = p
        .run(ModelKind::Analytic, 10.0)
        .unwrap()
        .summary()
        .final_error_m;
    assert!((0.05..0.09).contains(&e), "final error {e} m");
    let _ = law().state_dim();
}

#[test]
fn the_lyapunov_function_is_recorded_and_falls_along_a_tuned_run() {
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/tuned.toml")).unwrap();
    let trace = p.run(ModelKind::Analytic, 4.0).unwrap().trace;
    let v: Vec<f64> = trace
        .samples
        .iter()
        .map(|s| s.lyapunov.expect("recorded on every sample").total())
        .collect();
    assert!(v.iter().all(|x| x.is_finite()));
    let (first, last) = (v[0], *v.last().unwrap());
    eprintln!("V(0) = {first:e}, V(end) = {last:e}");
    assert!(last < first, "V(0) = {first}, V(end) = {last}");
    // Laws without weights get no Lyapunov value.
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/baseline_pd_gravity.toml")).unwrap();
    assert!(
        p.run(ModelKind::Analytic, 0.1)
            .unwrap()
            .trace
            .samples
            .iter()
            .all(|s| s.lyapunov.is_none())
    );
}

/// The worst case of Theorem 4 along a path: the smallest lower and the largest upper bounds of
/// the reports at every point, and (21) re-evaluated on them.
#[test]
fn theorem4_worst_case_takes_the_extremes_of_the_path() {
    use parallel_npd::analysis::Theorem4Report;
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/tuned_uncertain.toml")).unwrap();
    let (gains, _, c) = p.neural_gains().unwrap().unwrap();
    let points = [
        Vector2::new(0.147, 0.218),
        Vector2::new(0.12, 0.23),
        Vector2::new(0.1, 0.24),
    ];
    let reports: Vec<Theorem4Report> = points
        .iter()
        .map(|x| Theorem4Report::at(p.robot(), p.estimated(), &gains, x, c).unwrap())
        .collect();
    let w = Theorem4Report::worst(&reports).unwrap();
    let max = |f: fn(&Theorem4Report) -> f64| reports.iter().map(f).fold(f64::MIN, f64::max);
    let min = |f: fn(&Theorem4Report) -> f64| reports.iter().map(f).fold(f64::MAX, f64::min);
    assert_eq!(w.lambda_max_m, max(|r| r.lambda_max_m));
    assert_eq!(w.lambda_min_st_kd_s, min(|r| r.lambda_min_st_kd_s));
    assert_eq!(
        w.lambda_max_shat_kd_shat,
        max(|r| r.lambda_max_shat_kd_shat)
    );
    assert_eq!(w.k_delta, max(|r| r.k_delta));
    assert!(w.mu_bound <= min(|r| r.mu_bound) + 1e-12);
    assert_eq!(w.mu_satisfies_21, w.mu < w.mu_bound);
    // The points differ, so the worst case is not just one of them.
    assert!(min(|r| r.lambda_max_m) < w.lambda_max_m);
    // And along a real run it agrees with the scene helper.
    let trace = p.run(ModelKind::Analytic, 0.5).unwrap().trace;
    let along = p.theorem4_along(&trace).unwrap().unwrap();
    assert!(along.lambda_max_m >= reports[2].lambda_max_m);
}

/// Eq. (20) with a full (non-diagonal) `Kv`, against the equation written out with matrices:
/// `V' = -Kv sigma r^T - kappa_1 |X~| |X'| Kv V - kappa_2 |X'| Kv V`, `r = S-hat (X' - mu f)`.
#[test]
fn weight_rate_with_a_full_kv_matches_eq_20_written_out() {
    let base = law();
    let l = DMatrix::from_fn(9, 9, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.1 - 0.2);
    let mut gains = base.gains().clone();
    gains.kv = &l * l.transpose() + DMatrix::identity(9, 9) * 0.3;
    let c = NeuralPd::new(gains, base.network().clone(), Robot::paper()).unwrap();
    let robot = Robot::paper();
    let (x, xdot) = (Vector2::new(0.13, 0.225), Vector2::new(-0.03, 0.04));
    let q = robot.ik(&x).unwrap();
    let qd = robot.joint_rates_at(&q, &x, &xdot).unwrap();
    let obs = Observation::new(0.0, (x, xdot), (q, qd), x_d().reference(0.0));
    let v: Vec<f64> = (0..27)
        .map(|i| ((i * 5) % 11) as f64 * 0.02 - 0.1)
        .collect();
    let mut rate = vec![0.0; 27];
    c.weight_rate(&obs, &v, &mut rate).unwrap();
    let s = robot.s_at(&q, &x).unwrap();
    let xt = Vector2::new(0.1, 0.24) - x;
    let f = xt / (1.0 + xt.norm());
    let mut r = [0.0; 3];
    s.mul(&(xdot - 0.001 * f), &mut r);
    let mut sigma = [0.0; 9];
    c.network().activations(obs.q.as_slice(), &mut sigma);
    let sigma = nalgebra::DVector::from_column_slice(&sigma);
    let r = nalgebra::DVector::from_column_slice(&r);
    let vm = DMatrix::from_column_slice(9, 3, &v);
    let kv = &c.gains().kv;
    let expect = -(kv * &sigma) * r.transpose()
        - 0.1 * xt.norm() * xdot.norm() * (kv * &vm)
        - 0.3 * xdot.norm() * (kv * &vm);
    let got = DMatrix::from_column_slice(9, 3, &rate);
    assert!(
        (&got - &expect).norm() < 1e-12 * expect.norm(),
        "{got} vs {expect}"
    );
}

/// The weights the analytic model integrates follow eq. (20): their central difference along
/// a run matches the rate at the middle sample to second order in dt.
#[test]
fn the_integrated_weights_follow_their_rate() {
    use parallel_npd::runner::Simulation;
    let p = scene::load_as::<Robot, 2>(Path::new("scenes/tuned.toml")).unwrap();
    let mut sim = p.analytic().unwrap();
    for _ in 0..300 {
        sim.step().unwrap();
    }
    let dt = sim.dt();
    let before = sim.control().state().to_vec();
    sim.step().unwrap();
    let (x, xdot, q, t) = (sim.x(), sim.xdot(), sim.q(), sim.time());
    let middle = sim.control().state().to_vec();
    sim.step().unwrap();
    let after = sim.control().state().to_vec();
    let qd = p.robot().joint_rates_at(&q, &x, &xdot).unwrap();
    let obs = Observation::new(t, (x, xdot), (q, qd), p.target().reference(t));
    let law = p.neural_gains().unwrap().unwrap();
    let c = NeuralPd::new(law.0, law.1, p.estimated().clone()).unwrap();
    let mut rate = vec![0.0; middle.len()];
    c.weight_rate(&obs, &middle, &mut rate).unwrap();
    let fd: Vec<f64> = after
        .iter()
        .zip(&before)
        .map(|(a, b)| (a - b) / (2.0 * dt))
        .collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff: Vec<f64> = fd.iter().zip(&rate).map(|(a, b)| a - b).collect();
    assert!(norm(&rate) > 1e-3, "the weights are moving");
    assert!(
        norm(&diff) < 1e-3 * norm(&rate),
        "central difference {} vs rate {}",
        norm(&fd),
        norm(&rate)
    );
}

/// The neural PD drives the engine and the analytic model alike (the engine issue's bounds).
#[test]
fn the_neural_pd_on_engine_and_analytic_model_agree() {
    for name in ["scenes/paper.toml", "scenes/tuned_uncertain.toml"] {
        let p = scene::load_as::<Robot, 2>(Path::new(name)).unwrap();
        let RunOutcome {
            trace: te,
            stop: e1,
            ..
        } = p.run(ModelKind::Engine, 2.0).unwrap();
        let RunOutcome {
            trace: ta,
            stop: e2,
            ..
        } = p.run(ModelKind::Analytic, 2.0).unwrap();
        assert!(e1.is_finished() && e2.is_finished());
        let a = parallel_npd::verify::compare_traces(&te, &ta);
        assert!(a.max_dx_m <= 0.5e-3, "{name}: max |dX| = {} m", a.max_dx_m);
        assert!(
            a.max_loop_gap_m <= 5e-6,
            "{name}: loop gap {} m",
            a.max_loop_gap_m
        );
    }
}

/// Largest relative difference between the factored and the direct form of eq. (9) over
/// `samples` points drawn uniformly from `[-r, r]^6`, for the paper's network.
fn factored_rbf_error(r: f64, samples: usize) -> f64 {
    let net = RbfNetwork::diagonal(6, 8, 10.0, 5.0, 3).unwrap();
    let mut rng = common::Rng::new(7);
    let mut worst: f64 = 0.0;
    for _ in 0..samples {
        let x: Vec<f64> = (0..6).map(|_| rng.uniform(-r, r)).collect();
        let (mut fast, mut direct) = ([0.0; 9], [0.0; 9]);
        net.activations(&x, &mut fast);
        net.activations_direct(&x, &mut direct);
        for (f, d) in fast.iter().zip(&direct) {
            worst = worst.max((f - d).abs() / d);
        }
    }
    worst
}

#[test]
fn the_factored_rbf_matches_the_direct_form() {
    // Joint angles of a run (a few radians), and far outside the centres' span.
    let near = factored_rbf_error(4.0, 20_000);
    let far = factored_rbf_error(40.0, 20_000);
    println!("factored eq. (9): max relative difference {near:.2e} (|q| <= 4), {far:.2e} (<= 40)");
    // Measured 2.1e-14 and 8.8e-14: the factors' rounding, a few ulps of exponents near 10
    // and 100. Zero would mean the factored form was not taken.
    assert!(near > 7e-15 && near < 7e-14, "{near}");
    assert!(far > 3e-14 && far < 3e-13, "{far}");
}
