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
    ((centre - half).max(0.0), (centre + half).min(1.0))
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
    fn of(mut v: Vec<f64>) -> Option<Self> {
        v.retain(|x| !x.is_nan());
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Self {
            p50: rank(0.5),
            p90: rank(0.9),
            max: v[v.len() - 1],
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
    fn of<'a>(rows: impl Iterator<Item = &'a Outcome>) -> Self {
        let (mut runs, mut settled) = (0, 0);
        for o in rows.filter(|o| o.fault.as_deref() != Some("rejected")) {
            runs += 1;
            settled += u64::from(o.settled);
        }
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

fn law_summary(law: &str, rows: &[&Outcome]) -> LawSummary {
    let mut faults = BTreeMap::new();
    for f in rows.iter().filter_map(|o| o.fault.clone()) {
        *faults.entry(f).or_insert(0) += 1;
    }
    let mut eq21: Option<Eq21Table> = None;
    for o in rows {
        let Some(holds) = o.eq21_worst else { continue };
        let t = eq21.get_or_insert_with(Default::default);
        match (holds, o.settled) {
            (true, true) => t.holds_settled += 1,
            (true, false) => t.holds_failed += 1,
            (false, true) => t.violated_settled += 1,
            (false, false) => t.violated_failed += 1,
        }
    }
    let mut sorted: Vec<&Outcome> = rows.to_vec();
    sorted.sort_by(|a, b| worst_order(a, b));
    LawSummary {
        law: law.to_string(),
        rate: Rate::of(rows.iter().copied()),
        settle_time_s: Quantiles::of(rows.iter().filter_map(|o| o.settle_time).collect()),
        final_error_m: Quantiles::of(rows.iter().map(|o| o.final_error).collect()),
        faults,
        eq21,
        worst_ids: sorted.iter().take(5).map(|o| o.id).collect(),
    }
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
        let by_law = |law: &str| rows.iter().filter(|o| o.law == law).collect::<Vec<_>>();
        let laws = plan
            .laws
            .iter()
            .map(|(n, _)| law_summary(n, &by_law(n)))
            .collect();
        let mut bins = BTreeMap::new();
        for (k, v) in plan.vary.iter().enumerate() {
            let edges = edges(&v.dist);
            let list = edges
                .iter()
                .enumerate()
                .map(|(b, (lo, hi))| Bin {
                    lo: *lo,
                    hi: *hi,
                    laws: plan
                        .laws
                        .iter()
                        .map(|(n, _)| {
                            let inside = rows
                                .iter()
                                .filter(|o| &o.law == n && bin_of(&edges, o.values[k]) == Some(b));
                            BinRate {
                                law: n.clone(),
                                rate: Rate::of(inside),
                            }
                        })
                        .collect(),
                })
                .collect();
            bins.insert(v.name.clone(), list);
        }
        let first_law = plan.laws.first().map(|(n, _)| n.as_str()).unwrap_or("");
        Self {
            sweep: plan.name.clone(),
            description: plan.file.description.clone(),
            model: plan.model.as_str().into(),
            seed: plan.seed,
            samples: rows.iter().filter(|o| o.law == first_law).count() as u64,
            duration_s: plan.duration,
            tolerance_m: plan.tolerance,
            rejected_draws: rows
                .iter()
                .filter(|o| o.law == first_law)
                .map(|o| u64::from(o.rejected_draws))
                .sum(),
            laws,
            bins,
        }
    }
}
