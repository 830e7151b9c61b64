//! Four samples per core: on the analytic model a shard's samples run in groups of
//! [`LANES`], each law's runs of a group in the SIMD lanes of one core where
//! [`AnalyticLanes`] takes them (the neural PD, Slotine-Li, or a law without state, on robots
//! of either kind), one at a time otherwise. A lane computes exactly what its run alone computes, so the rows are the same either way,
//! whichever samples share a group (only `wall_s`, the group's wall time shared out, differs);
//! [`SweepPlan::with_lanes`] turns the lanes off.

use super::draw::Draw;
use super::outcome::{Outcome, OutcomeSink};
use super::plan::SweepPlan;
use crate::robot::{LANES, PlatformRobot, Robot};
use crate::runner::{AnalyticLanes, AnalyticSim, ModelKind, SampleSink};
use crate::scene::{AnyScene, Prepared, SceneRobot};
use std::time::Instant;

impl SweepPlan {
    /// How many samples a worker takes at once: [`LANES`] on the analytic model, one
    /// otherwise (an engine sweep keeps its finest grain).
    pub(super) fn group_size(&self) -> usize {
        match (self.lanes, self.model) {
            (true, ModelKind::Analytic) => LANES,
            _ => 1,
        }
    }

    /// The rows of samples `ids`, in order (`None` for a sample a stop interrupted; a sample
    /// without a valid draw gives its rejected rows).
    pub(super) fn group_rows(
        &self,
        ids: &[u64],
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<Option<Vec<Outcome>>> {
        let draws: Vec<Option<Draw>> = ids.iter().map(|id| self.draw(*id).ok()).collect();
        let valid: Vec<&Draw> = draws.iter().flatten().collect();
        let mut per_law: Vec<std::vec::IntoIter<Option<Outcome>>> = (0..self.laws.len())
            .map(|k| self.law_rows(&valid, k, stop).into_iter())
            .collect();
        ids.iter()
            .zip(&draws)
            .map(|(id, draw)| match draw {
                None => Some(self.rejected_rows(*id)),
                Some(_) => per_law
                    .iter_mut()
                    .map(|rows| rows.next().flatten())
                    .collect(),
            })
            .collect()
    }

    /// Law `law` on each of `draws`: in lanes when they can share them.
    fn law_rows(
        &self,
        draws: &[&Draw],
        law: usize,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<Option<Outcome>> {
        if let Some(rows) = self.lane_rows(draws, law, stop) {
            return rows;
        }
        draws.iter().map(|d| self.run_law(d, law, stop)).collect()
    }

    /// Law `law` on `draws` in the lanes of one core, or `None` when the lanes cannot take
    /// these runs (then they run one at a time).
    fn lane_rows(
        &self,
        draws: &[&Draw],
        law: usize,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Option<Vec<Option<Outcome>>> {
        if !self.lanes || self.model != ModelKind::Analytic || draws.len() < 2 {
            return None;
        }
        match &draws.first()?.scenes[law] {
            AnyScene::Point(_) => self.kind_lane_rows::<Robot, 2>(draws, law, stop),
            AnyScene::Platform(_) => self.kind_lane_rows::<PlatformRobot, 3>(draws, law, stop),
        }
    }

    /// [`SweepPlan::lane_rows`] on scenes of one kind.
    fn kind_lane_rows<R: SceneRobot<D>, const D: usize>(
        &self,
        draws: &[&Draw],
        law: usize,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Option<Vec<Option<Outcome>>> {
        let scenes: Vec<&Prepared<R, D>> = draws
            .iter()
            .map(|d| R::of_any(&d.scenes[law]))
            .collect::<Option<_>>()?;
        let every = scenes.first()?.record_every();
        if scenes.iter().any(|s| s.record_every() != every) {
            return None;
        }
        let start = Instant::now();
        let sims: Vec<AnalyticSim<R, D>> = scenes
            .iter()
            .map(|s| s.analytic().ok())
            .collect::<Option<_>>()?;
        let mut lanes = AnalyticLanes::pack(sims).ok()?;
        let tolerances = (self.tolerance, self.angle_tolerance);
        let mut sinks: Vec<OutcomeSink<D>> = scenes
            .iter()
            .map(|_| OutcomeSink::new(tolerances, stop))
            .collect();
        let mut refs: Vec<&mut dyn SampleSink<D>> = sinks
            .iter_mut()
            .map(|s| s as &mut dyn SampleSink<D>)
            .collect();
        let ends = lanes.run_into(self.duration, every, &mut refs).ok()?;
        let wall_s = start.elapsed().as_secs_f64() / scenes.len() as f64;
        let runs = draws.iter().zip(&scenes).zip(sinks.iter().zip(ends));
        Some(
            runs.map(|((d, s), (sink, end))| self.outcome(d, law, s, (sink, Ok(end)), wall_s))
                .collect(),
        )
    }
}
