//! Ideal sensing, ideal drives and no disturbance reproduce the paper scene's trace bit for bit
//! as it was before the realistic loop existed: the values below are what the release of
//! commit 52af198 (the last one without sensing, drives, disturbances and paths) printed for
//! `parallel-npd run scenes/paper.toml --duration 2 --json`.

use parallel_npd::scene;

fn paper() -> scene::Prepared {
    scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/paper.toml"
    )))
    .unwrap()
}

#[test]
fn the_analytic_paper_trace_is_unchanged_bit_for_bit() {
    let (trace, fault) = paper().run_analytic(2.0).unwrap();
    assert!(fault.is_none());
    let s = trace.summary();
    assert_eq!(s.final_error_m, 0.07138041207287589);
    assert_eq!(
        s.peak_torque_nm,
        [0.7869786045368476, 0.4189851135634344, 0.776220941719905]
    );
    assert_eq!(s.torque_share[0], 0.3728891157688945);
}

/// The single-precision engine only (the `f64` feature changes the engine's numbers).
#[cfg(not(feature = "f64"))]
#[test]
fn the_engine_paper_trace_is_unchanged_bit_for_bit() {
    let (trace, fault) = paper().run_engine(2.0).unwrap();
    assert!(fault.is_none());
    let s = trace.summary();
    assert_eq!(s.final_error_m, 0.07137893398567627);
    assert_eq!(
        s.peak_torque_nm,
        [0.7882811478745287, 0.4189677127854131, 0.7765744686525775]
    );
    assert_eq!(s.torque_share[0], 0.3727865417274149);
}
