//! The four laws (neural PD, PD + exact gravity, joint PD, zero torque) on the same robot, start
//! and target, on both models, in one Markdown table: final error, time to enter and stay
//! within 1 mm, peak torque and how the torque is shared among the actuators, loop gap.
//!
//! `cargo run --release --example compare_laws [-- SCENE...]` (default: the shipped law scenes;
//! a platform scene's rows give the position error of its origin).

use parallel_npd::runner::ModelKind;
use std::path::Path;

const DEFAULT: [&str; 7] = [
    "scenes/paper.toml",
    "scenes/tuned.toml",
    "scenes/tuned_uncertain.toml",
    "scenes/baseline_pd_gravity.toml",
    "scenes/baseline_pd_gravity_tuned.toml",
    "scenes/baseline_joint_pd.toml",
    "scenes/baseline_zero_torque.toml",
];

fn list(v: &[f64], digits: usize) -> String {
    v.iter()
        .map(|x| format!("{x:.digits$}"))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenes: Vec<&str> = if args.is_empty() {
        DEFAULT.to_vec()
    } else {
        args.iter().map(String::as_str).collect()
    };
    println!(
        "| scene | law | model | final \\|X~\\| | within 1 mm from | peak torque (N m) | torque share | max loop gap |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for path in scenes {
        let p = parallel_npd::scene::load(Path::new(path))?;
        let law = p.law_name();
        let duration = p.scene().simulation.duration;
        for model in [ModelKind::Engine, ModelKind::Analytic] {
            // Any kind of robot: the run's summary and why it stopped early, if it did.
            let (s, fault) = parallel_npd::for_any_scene!(&p, q => {
                let run = q.run(model, duration)?;
                (run.summary(), run.fault().map(ToString::to_string))
            });
            let stem = Path::new(path).file_stem().unwrap().to_string_lossy();
            // A `|` inside a message would end the Markdown cell.
            let stopped = fault.map(|e| format!(" (stopped: {})", e.replace('|', "\\|")));
            println!(
                "| `{stem}` | {law} | {} | {:.1e} m{} | {} | {} | {} | {} |",
                s.model,
                s.final_error_m,
                stopped.unwrap_or_default(),
                s.settle_time_1mm_s
                    .map_or("never".into(), |t| format!("{t:.2} s")),
                list(&s.peak_torque_nm, 2),
                list(&s.torque_share, 2),
                s.max_loop_gap_m
                    .map_or("-".into(), |g| format!("{g:.1e} m")),
            );
        }
    }
    Ok(())
}
