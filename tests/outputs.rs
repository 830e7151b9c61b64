//! The files a run writes: CSV with both models, and the figures.

use parallel_npd::record::{plot_error, plot_path, write_csv};
use parallel_npd::scene;
use std::path::Path;

#[test]
fn csv_holds_both_models_with_the_documented_columns() {
    let p = scene::load(Path::new("scenes/tuned.toml")).unwrap();
    let (te, _) = p.run_engine(0.1).unwrap();
    let (ta, _) = p.run_analytic(0.1).unwrap();
    let dir = std::env::temp_dir().join(format!("parallel_npd_outputs_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.csv");
    write_csv(&path, &[te.clone(), ta.clone()]).unwrap();
    let mut r = csv::Reader::from_path(&path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "model",
            "t",
            "x",
            "y",
            "vx",
            "vy",
            "ex",
            "ey",
            "tau_1",
            "tau_2",
            "tau_3",
            "loop_gap",
            "cond_s",
            "weights_norm",
            "lyapunov"
        ]
    );
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), te.samples.len() + ta.samples.len());
    assert_eq!(
        rows.iter().filter(|r| &r[0] == "engine").count(),
        te.samples.len()
    );
    assert!(
        rows.iter().all(|r| !r[14].is_empty()),
        "neural PD rows carry the Lyapunov value"
    );
    plot_error(&dir.join("fig3.png"), "fig 3", &[te.clone(), ta.clone()]).unwrap();
    plot_path(&dir.join("fig4.png"), "fig 4", &[te, ta]).unwrap();
    for f in ["fig3.png", "fig4.png"] {
        assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 10_000);
    }
    std::fs::remove_dir_all(&dir).ok();
}
