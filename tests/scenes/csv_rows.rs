//! The CSV trace: numbers read back bit for bit, non-finite values as empty cells, a second
//! writer of the same file refused.
#![cfg(feature = "record")]

use parallel_npd::record::{CsvStream, write_csv};
use parallel_npd::runner::{ModelKind, Sample, Trace};

fn sample(t: f64, v: f64) -> Sample {
    Sample {
        t,
        x: [v, -v * 1e-7].into(),
        xdot: [v * 3.0, f64::MIN_POSITIVE].into(),
        x_d: [0.1, 0.24].into(),
        tau: vec![v, 1.0 / 3.0, -v * 1e300],
        q: vec![0.0; 6],
        loop_gap: Some(v * 1e-9),
        cond_s: 1.0 + v,
        weights: vec![],
        lyapunov: None,
        saturated: vec![false; 3],
        internal_force: v / 7.0,
    }
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "parallel_npd_csvrows_{}_{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_number_reads_back_as_the_same_f64() {
    // A fixed sequence of awkward values: thirds, tiny and huge magnitudes, negatives.
    let mut v = 0.123_456_789_012_345_67_f64;
    let mut trace = Trace::new(ModelKind::Engine);
    for k in 0..500 {
        v = (v * 1_103_515.245 + 0.123_45).fract() * if k % 2 == 0 { 1.0 } else { -1e-3 };
        trace.samples.push(sample(k as f64 * 1e-3, v));
    }
    let path = scratch("roundtrip").join("t.csv");
    write_csv(&path, std::slice::from_ref(&trace)).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for (line, s) in lines.zip(&trace.samples) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len());
        let got = |i: usize| cells[i].parse::<f64>().unwrap();
        assert_eq!(got(1).to_bits(), s.t.to_bits());
        assert_eq!(got(2).to_bits(), s.x[0].to_bits());
        assert_eq!(got(3).to_bits(), s.x[1].to_bits());
        assert_eq!(got(5).to_bits(), s.xdot[1].to_bits());
        assert_eq!(got(8).to_bits(), s.tau[0].to_bits());
        assert_eq!(got(9).to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(got(10).to_bits(), s.tau[2].to_bits());
        assert_eq!(got(11).to_bits(), s.loop_gap.unwrap().to_bits());
        assert_eq!(got(15).to_bits(), s.internal_force.to_bits());
        assert_eq!(cells[14], "", "no weights: no Lyapunov value");
    }
}

#[test]
fn a_value_that_is_not_finite_is_an_empty_cell() {
    let mut trace = Trace::new(ModelKind::Analytic);
    let mut s = sample(0.0, 0.5);
    s.x[0] = f64::NAN;
    s.tau[1] = f64::INFINITY;
    trace.samples.push(s);
    let path = scratch("nan").join("t.csv");
    write_csv(&path, &[trace]).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    assert_eq!((row[2], row[9]), ("", ""));
    assert!(!text.contains("NaN") && !text.contains("inf"));
}

#[test]
fn a_second_writer_of_the_same_file_is_refused_naming_it() {
    let path = scratch("two").join("t.csv");
    let first = CsvStream::create(&path, 3, 2).unwrap();
    let e = match CsvStream::create(&path, 3, 2) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a second writer was let in"),
    };
    assert!(
        e.contains("t.csv") && e.contains("another run is writing this file"),
        "{e}"
    );
    drop(first);
    CsvStream::create(&path, 3, 2).unwrap();
}
