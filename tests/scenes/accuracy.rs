//! `[simulation] accuracy`: the engine presets set the joints and iterations they name, are
//! refused beside those keys, survive a scene written back, and order the engine's agreement
//! with the analytic model on a controlled move as measured on the work-precision front.

use parallel_npd::engine::JointModel;
use parallel_npd::runner::Accuracy;
use parallel_npd::scene::{AnyScene, parse};

/// The joint PD set point of `scenes/baseline_joint_pd.toml` for 2 s with `extra` in its
/// `[simulation]`.
fn scene(extra: &str) -> String {
    format!(
        "description = \"preset\"\n[robot]\npreset = \"paper\"\n[initial]\nx = [0.147, 0.218]\n\
         [target]\nx = [0.1, 0.24]\n[controller]\nlaw = \"joint_pd\"\nkq = 15.0\nkd = 0.5\n\
         [simulation]\nmodel = \"both\"\ndt = 0.001\nduration = 2.0\n{extra}\n"
    )
}

fn point(text: &str) -> parallel_npd::scene::Prepared<parallel_npd::robot::Robot, 2> {
    match parse(text, "preset.toml").unwrap() {
        AnyScene::Point(p) => p,
        _ => panic!("a point robot"),
    }
}

#[test]
fn each_preset_sets_impulse_joints_and_its_iterations_and_is_written_back() {
    for (preset, iterations) in [("fast", 1), ("balanced", 4), ("precise", 32)] {
        let p = point(&scene(&format!("accuracy = \"{preset}\"")));
        let sim = &p.scene().simulation;
        assert_eq!(sim.accuracy.map(Accuracy::as_str), Some(preset));
        assert_eq!(
            (sim.solver_iterations, sim.joints),
            (iterations, JointModel::Impulse)
        );
        let written = toml::to_string(p.scene()).unwrap();
        assert!(
            written.contains(&format!("accuracy = \"{preset}\"")),
            "{written}"
        );
        assert!(
            !written.contains("solver_iterations") && !written.contains("joints"),
            "{written}"
        );
        assert_eq!(point(&written).scene(), p.scene());
    }
    // Without a preset the keys are written as they are.
    let p = point(&scene("solver_iterations = 8"));
    let written = toml::to_string(p.scene()).unwrap();
    assert!(written.contains("solver_iterations = 8") && !written.contains("accuracy"));
}

#[test]
fn a_preset_beside_the_keys_it_sets_or_an_unknown_one_is_refused() {
    for key in ["solver_iterations = 4", "joints = \"multibody\""] {
        let e = parse(
            &scene(&format!("accuracy = \"fast\"\n{key}")),
            "preset.toml",
        )
        .err()
        .unwrap()
        .to_string();
        let name = key.split(' ').next().unwrap();
        assert!(
            e.contains("`accuracy = \"fast\"` sets `solver_iterations` and `joints`")
                && e.contains(&format!("or `{name}`, not both")),
            "{e}"
        );
    }
    let e = parse(&scene("accuracy = \"exact\""), "preset.toml")
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("simulation.accuracy") && e.contains("`fast`, `balanced`, `precise`"),
        "{e}"
    );
}

/// The engine against the analytic model on the set point: each preset about 4-9x closer than
/// the one before, as on the work-precision front (measured 5.0e-4, 1.1e-4 and 1.3e-5 m there
/// against a converged reference).
#[test]
fn the_presets_order_the_engines_accuracy_as_measured() {
    let dx = |preset: &str| {
        let p = point(&scene(&format!("accuracy = \"{preset}\"")));
        let c = p.compare(2.0, &()).unwrap();
        assert!(c.engine.fault().is_none());
        c.agreement.max_dx_m
    };
    let (fast, balanced, precise) = (dx("fast"), dx("balanced"), dx("precise"));
    eprintln!(
        "engine against analytic: fast {fast:e}, balanced {balanced:e}, precise {precise:e} m"
    );
    assert!((2.0e-4..1.0e-3).contains(&fast), "{fast:e}");
    assert!((4.0e-5..2.5e-4).contains(&balanced), "{balanced:e}");
    assert!((5.0e-6..3.0e-5).contains(&precise), "{precise:e}");
}
