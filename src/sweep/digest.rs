//! The summary and the figures' data of a sweep, gathered one row at a time: what a sweep keeps
//! of each run is a few numbers (a settle time, a final error, a target when the target
//! varies), never the rows themselves, so memory stays flat in the number of samples but for
//! those numbers.

use super::outcome::Outcome;
use super::plan::SweepPlan;
use super::summary::{
    Bin, BinRate, Eq21Table, LawSummary, Quantiles, Rate, SweepSummary, bin_of, edges, worst_order,
};
use std::collections::BTreeMap;

/// Worst samples kept per law.
const WORST: usize = 5;

/// What the figures draw of one law's runs (rejected samples excluded).
#[derive(Debug, Clone, Default)]
pub(super) struct LawPoints {
    /// Settle times of the settled runs, sorted, s.
    pub settle_times: Vec<f64>,
    /// Runs with a valid draw.
    pub runs: usize,
    /// (target x, target y, final error, faulted), when the figures need them.
    pub targets: Vec<(f64, f64, f64, bool)>,
}

#[derive(Default)]
struct Counts {
    runs: u64,
    settled: u64,
}

impl Counts {
    fn add(&mut self, o: &Outcome) {
        if o.fault.as_deref() != Some("rejected") {
            self.runs += 1;
            self.settled += u64::from(o.settled);
        }
    }

    fn rate(&self) -> Rate {
        Rate::from_counts(self.settled, self.runs)
    }
}

#[derive(Default)]
struct LawDigest {
    counts: Counts,
    faults: BTreeMap<String, u64>,
    eq21: Option<Eq21Table>,
    settle_times: Vec<f64>,
    final_errors: Vec<f64>,
    worst: Vec<Outcome>,
    points: LawPoints,
}

/// The summary of a sweep's rows, fed one at a time ([`Digest::add`]).
pub(super) struct Digest<'p> {
    plan: &'p SweepPlan,
    keep_targets: bool,
    laws: Vec<LawDigest>,
    edges: Vec<Vec<(f64, f64)>>,
    /// Per swept parameter, per bin, per law.
    bins: Vec<Vec<Vec<Counts>>>,
    samples: u64,
    rejected_draws: u64,
}

impl<'p> Digest<'p> {
    /// An empty digest of `plan`'s rows; `keep_targets` keeps each run's target for the
    /// workspace figure.
    pub(super) fn new(plan: &'p SweepPlan, keep_targets: bool) -> Self {
        let laws = plan.laws.len();
        let edges: Vec<_> = plan.vary.iter().map(|v| edges(&v.dist)).collect();
        let bins = edges
            .iter()
            .map(|e| {
                (0..e.len())
                    .map(|_| (0..laws).map(|_| Counts::default()).collect())
                    .collect()
            })
            .collect();
        Self {
            plan,
            keep_targets,
            laws: (0..laws).map(|_| LawDigest::default()).collect(),
            edges,
            bins,
            samples: 0,
            rejected_draws: 0,
        }
    }

    /// Takes one row in.
    pub(super) fn add(&mut self, o: &Outcome) {
        let Some(k) = self.plan.laws.iter().position(|(n, _)| *n == o.law) else {
            return;
        };
        if k == 0 {
            self.samples += 1;
            self.rejected_draws += u64::from(o.rejected_draws);
        }
        for (p, edges) in self.edges.iter().enumerate() {
            let value = o.values.get(p).copied().unwrap_or(f64::NAN);
            if let Some(b) = bin_of(edges, value) {
                self.bins[p][b][k].add(o);
            }
        }
        self.laws[k].add(o, self.keep_targets);
    }

    /// The summary, and each law's figure data in the sweep's order.
    pub(super) fn finish(self) -> (SweepSummary, Vec<LawPoints>) {
        let plan = self.plan;
        let mut bins = BTreeMap::new();
        for ((v, edges), counts) in plan.vary.iter().zip(&self.edges).zip(&self.bins) {
            let list = edges
                .iter()
                .zip(counts)
                .map(|((lo, hi), per_law)| Bin {
                    lo: *lo,
                    hi: *hi,
                    laws: plan
                        .laws
                        .iter()
                        .zip(per_law)
                        .map(|((n, _), c)| BinRate {
                            law: n.clone(),
                            rate: c.rate(),
                        })
                        .collect(),
                })
                .collect();
            bins.insert(v.name.clone(), list);
        }
        let (laws, points) = plan
            .laws
            .iter()
            .zip(self.laws)
            .map(|((name, _), d)| d.finish(name))
            .unzip();
        let summary = SweepSummary {
            sweep: plan.name.clone(),
            description: plan.file.description.clone(),
            model: plan.model.as_str().into(),
            seed: plan.seed,
            samples: self.samples,
            duration_s: plan.duration,
            tolerance_m: plan.tolerance,
            rejected_draws: self.rejected_draws,
            laws,
            bins,
        };
        (summary, points)
    }
}

impl LawDigest {
    fn add(&mut self, o: &Outcome, keep_targets: bool) {
        self.counts.add(o);
        if let Some(f) = &o.fault {
            *self.faults.entry(f.clone()).or_insert(0) += 1;
        }
        if let Some(holds) = o.eq21_worst {
            let t = self.eq21.get_or_insert_with(Default::default);
            match (holds, o.settled) {
                (true, true) => t.holds_settled += 1,
                (true, false) => t.holds_failed += 1,
                (false, true) => t.violated_settled += 1,
                (false, false) => t.violated_failed += 1,
            }
        }
        // A rejected sample never settles: the settle times are those of runs only.
        self.settle_times.extend(o.settle_time);
        self.final_errors.push(o.final_error);
        self.keep_if_worst(o);
        if keep_targets && o.fault.as_deref() != Some("rejected") {
            let target = (o.x_d[0], o.x_d[1], o.final_error, o.fault.is_some());
            self.points.targets.push(target);
        }
    }

    fn keep_if_worst(&mut self, o: &Outcome) {
        let at = self
            .worst
            .partition_point(|w| worst_order(w, o) == std::cmp::Ordering::Less);
        if at < WORST {
            self.worst.insert(at, o.clone());
            self.worst.truncate(WORST);
        }
    }

    fn finish(mut self, law: &str) -> (LawSummary, LawPoints) {
        self.settle_times.retain(|t| !t.is_nan());
        self.settle_times.sort_by(f64::total_cmp);
        let summary = LawSummary {
            law: law.to_string(),
            rate: self.counts.rate(),
            settle_time_s: Quantiles::of_sorted(&self.settle_times),
            final_error_m: Quantiles::of(self.final_errors),
            faults: self.faults,
            eq21: self.eq21,
            worst_ids: self.worst.iter().map(|o| o.id).collect(),
        };
        self.points.settle_times = self.settle_times;
        self.points.runs = self.counts.runs as usize;
        (summary, self.points)
    }
}
