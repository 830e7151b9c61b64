//! `summary.json`: per law and per bin of each swept value, the success rate with its Wilson
//! 95 % interval, settle-time and final-error quantiles, faults, and how well eq. (21) predicts
//! the failures.

use super::outcome::Outcome;
use super::params::Dist;
use super::plan::SweepPlan;
use serde::Serialize;
use std::collections::BTreeMap;

/// The two-sided 95 % normal quantile.
const Z95: f64 = 1.959_963_984_540_054;

/// Bins per randomly drawn parameter.
pub const BINS: usize = 10;

/// Wilson's score interval (95 %) of `successes` in `n` trials; `(0, 1)` when `n = 0`.
pub fn wilson_interval(successes: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (successes as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    // At no success (every one) the lower (upper) bound is exactly 0 (1); the formula leaves
    // round-off there.
    let lo = if successes == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    (lo, hi)
}

/// Nearest-rank quantiles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quantiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Largest.
    pub max: f64,
}

impl Quantiles {
    /// The quantiles of `v` (NaN left out).
    pub(super) fn of(mut v: Vec<f64>) -> Option<Self> {
        v.retain(|x| !x.is_nan());
        v.sort_by(f64::total_cmp);
        Self::of_sorted(&v)
    }

    /// The quantiles of `v`, sorted and free of NaN.
    pub(super) fn of_sorted(v: &[f64]) -> Option<Self> {
        let last = *v.last()?;
        let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Self {
            p50: rank(0.5),
            p90: rank(0.9),
            max: last,
        })
    }
}

/// Whether mu satisfied eq. (21) along the run, against whether the run settled.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Eq21Table {
    /// (21) held and the run settled.
    pub holds_settled: u64,
    /// (21) held and the run did not settle.
    pub holds_failed: u64,
    /// (21) was violated and the run settled anyway.
    pub violated_settled: u64,
    /// (21) was violated and the run failed.
    pub violated_failed: u64,
}

/// A success rate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rate {
    /// Runs (rejected samples excluded).
    pub runs: u64,
    /// Runs that settled.
    pub settled: u64,
    /// `settled / runs`.
    pub success_rate: f64,
    /// Wilson 95 % interval.
    pub wilson95: [f64; 2],
}

impl Rate {
    /// The rate of `settled` in `runs`, with its Wilson interval.
    pub(super) fn from_counts(settled: u64, runs: u64) -> Self {
        let (lo, hi) = wilson_interval(settled, runs);
        Self {
            runs,
            settled,
            success_rate: if runs > 0 {
                settled as f64 / runs as f64
            } else {
                f64::NAN
            },
            wilson95: [lo, hi],
        }
    }
}

/// One law over the whole sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawSummary {
    /// Its name.
    pub law: String,
    /// Success rate.
    #[serde(flatten)]
    pub rate: Rate,
    /// Settle times of the settled runs, s.
    pub settle_time_s: Option<Quantiles>,
    /// Final errors of all runs, m.
    pub final_error_m: Option<Quantiles>,
    /// Runs per fault kind.
    pub faults: BTreeMap<String, u64>,
    /// Eq. (21) against the outcome (neural PD laws).
    pub eq21: Option<Eq21Table>,
    /// The worst samples: unsettled first, by final error.
    pub worst_ids: Vec<u64>,
}

/// The success rate of each law in one bin of a swept value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bin {
    /// Lower edge (the value itself for a grid).
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// One rate per law, in the sweep's order.
    pub laws: Vec<BinRate>,
}

/// One law's rate in a bin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BinRate {
    /// The law.
    pub law: String,
    /// Its rate there.
    #[serde(flatten)]
    pub rate: Rate,
}

/// The whole summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepSummary {
    /// The sweep's name.
    pub sweep: String,
    /// Its description.
    pub description: String,
    /// The model.
    pub model: String,
    /// The seed.
    pub seed: u64,
    /// Samples summarised.
    pub samples: u64,
    /// Run length, s.
    pub duration_s: f64,
    /// Settling distance, m.
    pub tolerance_m: f64,
    /// Draws rejected and redrawn, over all samples.
    pub rejected_draws: u64,
    /// Per law.
    pub laws: Vec<LawSummary>,
    /// Per swept parameter, its bins.
    pub bins: BTreeMap<String, Vec<Bin>>,
}

/// The worst first: unsettled before settled, larger final error (a fault counts as
/// infinite), then longer settling.
pub fn worst_order(a: &Outcome, b: &Outcome) -> std::cmp::Ordering {
    let badness = |o: &Outcome| {
        let e = if o.fault.is_some() || o.final_error.is_nan() {
            f64::INFINITY
        } else {
            o.final_error
        };
        (o.settled, -e, -o.settle_time.unwrap_or(0.0))
    };
    let (x, y) = (badness(a), badness(b));
    x.0.cmp(&y.0)
        .then(x.1.total_cmp(&y.1))
        .then(x.2.total_cmp(&y.2))
        .then(a.id.cmp(&b.id))
}

/// The bin edges of a swept parameter.
pub(super) fn edges(dist: &Dist) -> Vec<(f64, f64)> {
    match dist {
        Dist::Grid(values) => {
            let mut v = values.clone();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v.into_iter().map(|x| (x, x)).collect()
        }
        d => {
            let (lo, hi) = d.span();
            let w = (hi - lo) / BINS as f64;
            (0..BINS)
                .map(|k| (lo + w * k as f64, lo + w * (k + 1) as f64))
                .collect()
        }
    }
}

/// The bin index of `v` among `edges` (edge bins take the values beyond them).
pub(super) fn bin_of(edges: &[(f64, f64)], v: f64) -> Option<usize> {
    if v.is_nan() || edges.is_empty() {
        return None;
    }
    if edges[0].0 == edges[0].1 {
        return edges.iter().position(|(lo, _)| *lo == v);
    }
    Some(
        edges
            .iter()
            .position(|(_, hi)| v < *hi)
            .unwrap_or(edges.len() - 1),
    )
}

impl SweepSummary {
    /// The summary of `rows` (all from `plan`).
    pub fn of(plan: &SweepPlan, rows: &[Outcome]) -> Self {
        let mut digest = super::digest::Digest::new(plan, false);
        rows.iter().for_each(|o| digest.add(o));
        digest.finish().0
    }
}
