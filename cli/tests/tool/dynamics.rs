//! `excite` -> `run --csv` -> `identify dynamics --write` -> `run --estimate`: the excitation
//! trajectory designed, logged, identified (base parameters and a consistent physical fit) and
//! the fit used by computed torque; the refusals of bad logs and settings.

use super::common::{scratch, tool};

/// The relative errors of the base parameters but the dampings (true value 0), sorted.
fn relative_errors(id: &serde_json::Value) -> Vec<f64> {
    let mut rel: Vec<f64> = id["base"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|b| !b["name"].as_str().unwrap_or("").starts_with("damping"))
        .map(|b| {
            let (v, n) = (b["value"].as_f64().unwrap(), b["nominal"].as_f64().unwrap());
            (v - n).abs() / n.abs().max(1e-3)
        })
        .collect();
    rel.sort_by(f64::total_cmp);
    rel
}

/// `identify dynamics` on a log of the shipped excitation (analytic model, 5 s at 1 kHz): 13
/// base parameters of 18 within about a per cent of the true ones (measured: median 0.10 %,
/// largest 1.2 %; velocities and accelerations from a zero-phase fit of the logged
/// positions, the held torques averaged over the steps around each sample), the held-out
/// residual like the fitted one. The unconstrained fit puts the passive damping (true 0) at
/// -2e-5 N m s/rad, beyond its standard error; the consistent fit holds it at 0 for 2.6 % more
/// residual.
#[test]
fn identify_dynamics_from_a_run_log() {
    let d = scratch("dynamics", "log");
    let (code, _, err) = tool(
        &d,
        &[
            "run",
            "excitation",
            "--model",
            "analytic",
            "--duration",
            "5",
            "--no-outputs",
            "--csv",
            "log.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let args = ["identify", "dynamics", "log.csv", "--scene", "excitation"];
    let (code, out, err) = tool(&d, &[&args[..], &["--json", "--consistent"]].concat());
    assert_eq!(code, 0, "{err}");
    let id: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(id["rank"], 13, "{id}");
    let rel = relative_errors(&id);
    let (median, largest) = (rel[rel.len() / 2], rel[rel.len() - 1]);
    assert!((4e-4..3e-3).contains(&median), "median {median}");
    assert!((4e-3..0.035).contains(&largest), "largest {largest}");
    let number = |v: &serde_json::Value| v.as_f64().unwrap();
    let (held, train) = (number(&id["held_out_rms"]), number(&id["train_rms"]));
    assert!(
        (0.6e-4..5e-4).contains(&held) && held < 2.0 * train,
        "{held} {train}"
    );
    let flagged = id["inconsistent"].to_string();
    assert!(flagged.contains("damping.passive"), "{flagged}");
    let c = &id["consistent"];
    assert_eq!(c["minimisation"]["converged"], true, "{c}");
    assert!(number(&c["damping"]["passive"]) >= 0.0, "{c}");
    let cost = number(&c["train_rms"]) / train;
    assert!((1.0..1.08).contains(&cost), "{cost}");
    // The human report, and a log that is not one.
    let (code, out, _) = tool(&d, &[&args[..], &["--consistent"]].concat());
    assert_eq!(code, 0);
    assert!(out.contains("NOT physically consistent") && out.contains("consistent fit"));
    std::fs::write(d.join("bad.csv"), "t,x,y\n0,0.1,0.2\n").unwrap();
    let (code, _, err) = tool(
        &d,
        &["identify", "dynamics", "bad.csv", "--scene", "excitation"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bad.csv") && err.contains("tau_1"), "{err}");
}

/// The paper robot's links, each of mass `m` (kg) and inertia `i` (kg m^2), as estimate
/// branches.
fn branches(m: f64, i: f64) -> String {
    let bases = [
        "[0.0, 0.15]",
        "[0.25, 0.15]",
        "[0.125, 0.36650635094610965]",
    ];
    let rows: Vec<String> = bases
        .iter()
        .map(|b| {
            format!(
                "  {{ base = {b}, a = 0.1, b = 0.1, a_c = 0.05, b_c = 0.05, m1 = {m}, m2 = {m}, \
                 i1 = {i}, i2 = {i}, elbow = \"positive\" }},"
            )
        })
        .collect();
    format!("[estimate]\nbranches = [\n{}\n]\n", rows.join("\n"))
}

fn rms_error(json: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    v["runs"][0]["rms_error_m"].as_f64().unwrap()
}

/// Computed torque on an estimate with every link 50 % too heavy tracks the designed excitation
/// on the engine 5 mm off (gravity compensated wrongly); identified from that run's log, the
/// consistent fit written as an `[estimate]` brings it to about the exact model's 15 um
/// (measured: 5.06 mm, 15.5 um, 14.6 um with the true dynamics).
#[test]
fn excite_identify_and_run_on_the_identified_dynamics() {
    let d = scratch("dynamics", "round_trip");
    let base =
        std::fs::read_to_string(super::common::repo().join("scenes/baseline_computed_torque.toml"))
            .unwrap();
    std::fs::write(
        d.join("wrong.toml"),
        format!("{base}\n{}", branches(0.75, 6e-4)),
    )
    .unwrap();
    let (code, _, err) = tool(
        &d,
        &[
            "excite",
            "wrong.toml",
            "--harmonics",
            "4",
            "--period",
            "2",
            "--starts",
            "1",
            "--iterations",
            "400",
            "--samples",
            "60",
            "--duration",
            "8",
            "--out",
            "excite.toml",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("condition"), "{err}");
    let run = |extra: &[&str]| {
        let args = [
            &[
                "run",
                "excite.toml",
                "--model",
                "engine",
                "--no-outputs",
                "--json",
            ][..],
            extra,
        ]
        .concat();
        let (code, out, err) = tool(&d, &args);
        assert_eq!(code, 0, "{err}");
        rms_error(&out)
    };
    let wrong = run(&["--csv", "log.csv"]);
    let (code, out, err) = tool(
        &d,
        &[
            "identify",
            "dynamics",
            "log.csv",
            "--scene",
            "excite.toml",
            "--write",
            "fitted.toml",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("written to fitted.toml"), "{out}");
    let fitted = run(&["--estimate", "fitted.toml"]);
    std::fs::write(d.join("true.toml"), branches(0.5, 4e-4)).unwrap();
    let exact = run(&["--estimate", "true.toml"]);
    eprintln!("RMS tracking error: wrong {wrong:e} m, identified {fitted:e} m, exact {exact:e} m");
    assert!((2e-3..1.2e-2).contains(&wrong), "{wrong}");
    assert!(
        fitted < 3.0 * exact && fitted < wrong / 50.0,
        "{fitted} {exact}"
    );
    // Its output over its own log is refused.
    let (code, _, err) = tool(
        &d,
        &[
            "identify",
            "dynamics",
            "log.csv",
            "--scene",
            "excite.toml",
            "--write",
            "log.csv",
        ],
    );
    assert_eq!(code, 2, "{err}");
}

/// `excite` refuses settings it cannot use, by flag, and never overwrites its scene.
#[test]
fn excite_refuses_bad_settings() {
    let d = scratch("dynamics", "refusals");
    for (args, needle) in [
        (&["--harmonics", "0"][..], "harmonics"),
        (&["--harmonics", "9"][..], "harmonics"),
        (&["--period", "-1"][..], "period"),
        (&["--samples", "2"][..], "samples"),
        (&["--region", "0.03"][..], "region"),
        (&["--margin", "1.5"][..], "margin"),
        (&["--torque-limit", "0"][..], "torque_limit"),
        (&["--duration", "0"][..], "--duration"),
        (
            &["--torque-limit", "1e-7", "--iterations", "20"][..],
            "no trajectory",
        ),
    ] {
        let all = [&["excite", "tuned"][..], args].concat();
        let (code, _, err) = tool(&d, &all);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    std::fs::copy(
        super::common::repo().join("scenes/tuned.toml"),
        d.join("tuned.toml"),
    )
    .unwrap();
    let (code, _, err) = tool(&d, &["excite", "tuned.toml", "--out", "tuned.toml"]);
    assert_eq!(code, 2, "{err}");
}

/// The 4-RRR under computed torque, excited and logged on the analytic model: its 21 base
/// parameters of 26 within a per cent (measured: median 0.04 %, largest 0.4 %; on the engine
/// 0.28 % and 1.2 %). Under the scene's own neural PD, which follows the same path 8 mm off, the
/// motion has what the derivative window cannot follow, and the fit is far off (median 84 %):
/// an excitation wants a law that tracks it.
#[test]
fn a_platform_is_identified_from_its_excitation_under_computed_torque() {
    let d = scratch("dynamics", "platform");
    let text = std::fs::read_to_string(super::common::repo().join("scenes/platform/four_rrr.toml"))
        .unwrap();
    let (head, rest) = text.split_once("[controller]").unwrap();
    let (_, tail) = rest.split_once("[simulation]").unwrap();
    let law = "[controller]\nlaw = \"computed_torque\"\nomega = 28.0\nzeta = 1.0\n\n";
    std::fs::write(d.join("ct.toml"), format!("{head}{law}[simulation]{tail}")).unwrap();
    let excite = [
        "excite",
        "ct.toml",
        "--harmonics",
        "3",
        "--starts",
        "1",
        "--iterations",
        "500",
        "--samples",
        "50",
        "--duration",
        "6",
        "--out",
        "excite.toml",
    ];
    let (code, _, err) = tool(&d, &excite);
    assert_eq!(code, 0, "{err}");
    let run = [
        "run",
        "excite.toml",
        "--model",
        "analytic",
        "--no-outputs",
        "--csv",
        "log.csv",
    ];
    let (code, _, err) = tool(&d, &run);
    assert_eq!(code, 0, "{err}");
    let identify = [
        "identify",
        "dynamics",
        "log.csv",
        "--scene",
        "excite.toml",
        "--json",
    ];
    let (code, out, err) = tool(&d, &identify);
    assert_eq!(code, 0, "{err}");
    let id: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(id["rank"], 21, "{id}");
    let rel = relative_errors(&id);
    let (median, largest) = (rel[rel.len() / 2], rel[rel.len() - 1]);
    assert!((1.5e-4..1.2e-3).contains(&median), "median {median}");
    assert!((1.3e-3..0.012).contains(&largest), "largest {largest}");
}
