//! The sweep's figures: success rate against each swept value per law (with Wilson 95 %
//! intervals), the settle-time ECDF per law, and a workspace map of the final error by target.

use super::SweepError;
use super::digest::LawPoints;
use super::params::Param;
use super::plan::SweepPlan;
use super::summary::{SweepSummary, edges};
use crate::record::{Figure, RecordError, Root, axes, colour, finish, range, save_figure};
use plotters::prelude::*;
use std::path::Path;

/// plotters' errors as the record layer names them.
fn failed<E: std::fmt::Display>(e: E) -> RecordError {
    crate::record::failed(crate::record::OutputKind::Figure, "figure")(e)
}

fn legend(c: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
}

/// One law's points: (bin centre, success rate, Wilson interval).
type RatePoints = Vec<(f64, f64, [f64; 2])>;

/// One law's targets: (x, y, final error, faulted).
type TargetPoints = Vec<(f64, f64, f64, bool)>;

/// Whether a swept value is shown on a log axis: log-uniform draws, and positive grids over
/// two decades or more.
fn log_axis(dist: &super::params::Dist) -> bool {
    let (lo, hi) = dist.span();
    match dist {
        super::params::Dist::LogUniform { .. } => true,
        super::params::Dist::Grid(_) => lo > 0.0 && hi / lo >= 100.0,
        _ => false,
    }
}

/// Success rate against one swept value.
struct SuccessFigure<'a> {
    name: &'a str,
    /// The tolerance settling is judged by, m.
    tolerance: f64,
    /// Per law: (bin centre, rate, interval).
    series: Vec<(String, RatePoints)>,
}

impl Figure for SuccessFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        let xs = self.series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0));
        let (lo, hi) = range(xs);
        let title = format!(
            "Settled within {} mm against {} (bars: Wilson 95 % interval)",
            1e3 * self.tolerance,
            self.name
        );
        let mut chart = axes(
            &root,
            &title,
            lo..hi,
            // Room above the rates for the legend: it covers no point or bar.
            -0.02..1.45,
            (self.name, "success rate"),
        )?;
        for (i, (law, points)) in self.series.iter().enumerate() {
            let c = colour(i);
            let bars = points.iter().map(|(x, _, [l, h])| {
                PathElement::new(vec![(*x, *l), (*x, *h)], c.stroke_width(1))
            });
            chart.draw_series(bars).map_err(failed)?;
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (p.0, p.1)),
                    c.stroke_width(2),
                ))
                .map_err(failed)?
                .label(law.as_str())
                .legend(legend(c));
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|p| Circle::new((p.0, p.1), 4, c.filled())),
                )
                .map_err(failed)?;
        }
        finish(&mut chart, &root, SeriesLabelPosition::UpperMiddle)
    }
}

/// The empirical distribution of settle times per law (unsettled runs never arrive).
struct EcdfFigure {
    duration: f64,
    series: Vec<(String, Vec<f64>, usize)>,
}

impl Figure for EcdfFigure {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        let title = "Settle times: share of runs settled by t (ECDF; never-settled runs stay out)";
        let mut chart = axes(
            &root,
            title,
            0.0..self.duration,
            0.0..1.02,
            ("settle time [s]", "share of runs settled"),
        )?;
        for (i, (law, times, runs)) in self.series.iter().enumerate() {
            let c = colour(i);
            let n = (*runs).max(1) as f64;
            let mut pts = vec![(0.0, 0.0)];
            for (k, t) in times.iter().enumerate() {
                pts.push((*t, k as f64 / n));
                pts.push((*t, (k + 1) as f64 / n));
            }
            pts.push((self.duration, times.len() as f64 / n));
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(failed)?
                .label(law.as_str())
                .legend(legend(c));
        }
        finish(&mut chart, &root, SeriesLabelPosition::MiddleRight)
    }
}

/// Targets coloured by the final error (log scale), one panel per law.
struct WorkspaceFigure {
    laws: Vec<(String, TargetPoints)>,
    tolerance: f64,
}

/// Blue (far below the tolerance) to red (100x above it, or a fault).
fn heat(error: f64, tolerance: f64) -> RGBColor {
    let u = ((error / tolerance).log10() + 2.0) / 4.0;
    let u = if u.is_nan() { 1.0 } else { u.clamp(0.0, 1.0) };
    RGBColor(
        (255.0 * u) as u8,
        (80.0 * (1.0 - (2.0 * u - 1.0).abs())) as u8,
        (255.0 * (1.0 - u)) as u8,
    )
}

impl Figure for WorkspaceFigure {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        root.fill(&WHITE).map_err(failed)?;
        let caption = format!(
            "Final |X_d - X| by target X_d: blue <= {:.0e} m, red >= {:.0e} m (log scale), black: fault",
            self.tolerance / 100.0,
            self.tolerance * 100.0
        );
        let root = root.titled(&caption, ("sans-serif", 20)).map_err(failed)?;
        let panels = root.split_evenly((1, self.laws.len().max(1)));
        let all = || self.laws.iter().flat_map(|(_, p)| p.iter());
        let (xl, xh) = range(all().map(|p| p.0));
        let (yl, yh) = range(all().map(|p| p.1));
        for ((law, points), panel) in self.laws.iter().zip(panels) {
            let mut chart = axes(&panel, law, xl..xh, yl..yh, ("X_d x [m]", "X_d y [m]"))?;
            let dots = points.iter().map(|(x, y, e, fault)| {
                let c = if *fault {
                    BLACK
                } else {
                    heat(*e, self.tolerance)
                };
                Circle::new((*x, *y), 4, c.filled())
            });
            chart.draw_series(dots).map_err(failed)?;
        }
        root.present().map_err(failed)
    }
}

fn output(e: RecordError) -> SweepError {
    SweepError::Output {
        what: e.what,
        reason: e.reason,
    }
}

/// Writes every figure of a sweep into `dir` as `ext` (`png` or `svg`).
pub(super) fn write_all(
    plan: &SweepPlan,
    summary: &SweepSummary,
    mut points: Vec<LawPoints>,
    dir: &Path,
    ext: &str,
    observer: &dyn crate::runner::Observer,
) -> Result<(), SweepError> {
    for v in &plan.vary {
        if observer.stop_requested() {
            return Ok(());
        }
        success_figure(plan, summary, v, dir, ext)?;
    }
    if observer.stop_requested() {
        return Ok(());
    }
    ecdf_figure(plan, &mut points, dir, ext)?;
    if wants_targets(plan) {
        workspace_figure(plan, &mut points, dir, ext)?;
    }
    Ok(())
}

/// `success_PARAM.EXT`: the success rate of every law per bin of one swept value.
fn success_figure(
    plan: &SweepPlan,
    summary: &SweepSummary,
    v: &super::params::Vary,
    dir: &Path,
    ext: &str,
) -> Result<(), SweepError> {
    let Some(bins) = summary.bins.get(&v.name) else {
        return Ok(());
    };
    let edges = edges(&v.dist);
    let log = log_axis(&v.dist);
    let axis = |x: f64| if log { x.log10() } else { x };
    let centres: Vec<f64> = edges.iter().map(|(l, h)| axis(0.5 * (l + h))).collect();
    // Laws side by side within a bin, so that equal rates do not hide each other.
    let (lo, hi) = v.dist.span();
    let step = (axis(hi) - axis(lo)) / edges.len().max(1) as f64;
    let laws = plan.laws.len() as f64;
    let shift = |i: usize| (i as f64 - 0.5 * (laws - 1.0)) * 0.6 * step / laws.max(1.0);
    let series = plan
        .laws
        .iter()
        .enumerate()
        .map(|(i, (law, _))| {
            let pts = bins
                .iter()
                .zip(&centres)
                .filter(|(b, _)| b.laws[i].rate.runs > 0)
                .map(|(b, x)| {
                    let r = &b.laws[i].rate;
                    (*x + shift(i), r.success_rate, r.wilson95)
                })
                .collect();
            (law.clone(), pts)
        })
        .collect();
    let file = dir.join(format!("success_{}.{ext}", v.name.replace('.', "_")));
    let unit = v.param.unit();
    let what = format!("{} ({}) [{unit}]", v.param.meaning(), v.name);
    let name = if log { format!("log10 {what}") } else { what };
    let figure = SuccessFigure {
        name: &name,
        tolerance: plan.tolerance,
        series,
    };
    save_figure(&file, (900, 560), &figure).map_err(output)
}

/// Whether the workspace figure is drawn (the target varies): the digest then keeps targets.
pub(super) fn wants_targets(plan: &SweepPlan) -> bool {
    let varies = |p| plan.vary.iter().any(|v| v.param == p);
    varies(Param::TargetX0) || varies(Param::TargetX1)
}

/// `settle_ecdf.EXT`.
fn ecdf_figure(
    plan: &SweepPlan,
    points: &mut [LawPoints],
    dir: &Path,
    ext: &str,
) -> Result<(), SweepError> {
    let ecdf = EcdfFigure {
        duration: plan.duration,
        series: plan
            .laws
            .iter()
            .zip(points.iter_mut())
            .map(|((law, _), p)| (law.clone(), std::mem::take(&mut p.settle_times), p.runs))
            .collect(),
    };
    save_figure(&dir.join(format!("settle_ecdf.{ext}")), (900, 560), &ecdf).map_err(output)
}

/// `workspace.EXT`: the final error by target, a panel per law.
fn workspace_figure(
    plan: &SweepPlan,
    points: &mut [LawPoints],
    dir: &Path,
    ext: &str,
) -> Result<(), SweepError> {
    let laws = plan
        .laws
        .iter()
        .zip(points.iter_mut())
        .map(|((law, _), p)| (law.clone(), std::mem::take(&mut p.targets)))
        .collect();
    let fig = WorkspaceFigure {
        laws,
        tolerance: plan.tolerance,
    };
    let width = 520 * plan.laws.len().max(1) as u32;
    save_figure(&dir.join(format!("workspace.{ext}")), (width, 560), &fig).map_err(output)
}

/// The median of finite values (NaN when there are none).
#[cfg(feature = "calibrate")]
fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite() && *x > 0.0);
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The study's figure: per camera noise, the median set-point error and circle RMS of each law
/// on the calibrated (solid) and the uncalibrated (dashed) estimate against the poses measured,
/// at the largest encoder offset.
#[cfg(feature = "calibrate")]
struct StudyFigure {
    points: Vec<super::calibration::StudyRow>,
}

#[cfg(feature = "calibrate")]
impl Figure for StudyFigure {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        let mut sigmas: Vec<f64> = self.points.iter().map(|p| p.sigma).collect();
        sigmas.sort_by(f64::total_cmp);
        sigmas.dedup();
        let offset = self.points.iter().map(|p| p.offset).fold(0.0, f64::max);
        let panels = root.split_evenly((2, sigmas.len().max(1)));
        for (k, panel) in panels.iter().enumerate() {
            let sigma = sigmas[k % sigmas.len().max(1)];
            let circle = k >= sigmas.len();
            self.panel(panel, sigma, offset, circle)?;
        }
        root.present().map_err(failed)
    }
}

#[cfg(feature = "calibrate")]
impl StudyFigure {
    fn panel<DB: DrawingBackend>(
        &self,
        panel: &Root<DB>,
        sigma: f64,
        offset: f64,
        circle: bool,
    ) -> Result<(), RecordError> {
        let metric =
            |p: &super::calibration::StudyRow| if circle { p.circle_rms } else { p.final_error };
        let mine = |p: &&super::calibration::StudyRow| p.sigma == sigma && p.offset == offset;
        let ys = self
            .points
            .iter()
            .filter(mine)
            .map(metric)
            .filter(|v| v.is_finite() && *v > 0.0)
            .map(f64::log10);
        let (lo, hi) = range(ys);
        let xs = self.points.iter().map(|p| p.poses);
        let (xl, xh) = range(xs);
        let what = if circle {
            "circle RMS"
        } else {
            "set point, final error"
        };
        let title = format!("{what}; camera {} mm", 1e3 * sigma);
        // Room above the lines for the legend.
        let top = hi + 0.9 * (hi - lo).max(0.5);
        let mut chart = axes(
            panel,
            &title,
            xl..xh,
            lo..top,
            ("poses measured", "log10 of the median [m]"),
        )?;
        let mut laws: Vec<&str> = self.points.iter().map(|p| p.law.as_str()).collect();
        laws.dedup();
        laws.sort_unstable();
        laws.dedup();
        for (i, law) in laws.iter().enumerate() {
            for estimate in ["calibrated", "uncalibrated"] {
                let mut poses: Vec<f64> = self.points.iter().map(|p| p.poses).collect();
                poses.sort_by(f64::total_cmp);
                poses.dedup();
                let line: Vec<(f64, f64)> = poses
                    .iter()
                    .map(|n| {
                        let v = self
                            .points
                            .iter()
                            .filter(mine)
                            .filter(|p| p.poses == *n && p.law == *law && p.estimate == estimate)
                            .map(metric)
                            .collect();
                        (*n, median(v).log10())
                    })
                    .filter(|(_, y)| y.is_finite())
                    .collect();
                let c = colour(i);
                let label = if estimate == "calibrated" {
                    format!("{law}, calibrated")
                } else {
                    format!("{law}, uncalibrated (dashed)")
                };
                if estimate == "calibrated" {
                    chart
                        .draw_series(LineSeries::new(line, c.stroke_width(2)))
                        .map_err(failed)?
                        .label(label)
                        .legend(legend(c));
                } else {
                    chart
                        .draw_series(DashedLineSeries::new(line, 6, 4, c.stroke_width(1)))
                        .map_err(failed)?
                        .label(label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 8, y)], c.stroke_width(1))
                        });
                }
            }
        }
        finish(&mut chart, panel, SeriesLabelPosition::UpperRight)
    }
}

/// The calibration study's figure from its `rows.csv`.
#[cfg(feature = "calibrate")]
pub(crate) fn calibration_figure(rows: &Path, file: &Path) -> Result<(), SweepError> {
    let figure = StudyFigure {
        points: {
            let text = std::fs::read_to_string(rows)
                .map_err(|e| SweepError::field("out", format!("{}: {e}", rows.display())))?;
            super::calibration::read_study_rows(&text)
        },
    };
    let columns = figure
        .points
        .iter()
        .map(|p| p.sigma.to_bits())
        .collect::<std::collections::HashSet<_>>()
        .len()
        .max(1) as u32;
    save_figure(file, (560 * columns, 900), &figure).map_err(output)
}
