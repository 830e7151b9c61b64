//! The paper's Fig. 3 (end-effector position errors against time) and Fig. 4 (end-effector path),
//! every model overlaid: PNG, or SVG for papers when the file name ends in `.svg`.

use super::{OutputKind, RecordError, failed};
use crate::runner::Trace;
use plotters::prelude::*;
use std::path::Path;

/// DejaVu Sans, embedded so that figures need no system font library (its licence is
/// `src/record/fonts/LICENSE-DejaVu.txt`).
const FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Registers the embedded font as plotters' `sans-serif`, once.
fn register_font() -> Result<(), RecordError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(RecordError::new(
            OutputKind::Figure,
            "the embedded font",
            "plotters could not read it",
        ))
    }
}

pub(crate) fn colour(i: usize) -> RGBColor {
    [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
    ][i % 4]
}

/// The finite values' range, padded by 5 % (at least 1e-6); `(0, 1)` when there is none, so
/// an axis is never empty or infinite (plotters' tick search would not end).
pub(crate) fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6 * lo.abs().max(hi.abs()).max(1.0));
    (lo - pad, hi + pad)
}

pub(crate) type Root<DB> = DrawingArea<DB, plotters::coord::Shift>;
pub(crate) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A white canvas with the title, the ranges and the labelled axes both figures share.
pub(crate) fn axes<'a, DB: DrawingBackend + 'a>(
    root: &'a Root<DB>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    (x_desc, y_desc): (&str, &str),
) -> Result<Chart<'a, DB>, RecordError> {
    root.fill(&WHITE)
        .map_err(failed(OutputKind::Figure, "figure"))?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x, y)
        .map_err(failed(OutputKind::Figure, "figure"))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(failed(OutputKind::Figure, "figure"))?;
    Ok(chart)
}

/// The legend at `position`, then the file (the sweep figures).
#[cfg_attr(not(feature = "sweep"), allow(dead_code))]
pub(crate) fn finish<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    root: &Root<DB>,
    position: SeriesLabelPosition,
) -> Result<(), RecordError> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(failed(OutputKind::Figure, "figure"))?;
    root.present()
        .map_err(failed(OutputKind::Figure, "figure"))?;
    Ok(())
}

/// Draws into a temporary file beside `path` and renames it into place, so that a figure is
/// never seen half written; an error names the file.
fn atomically(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("png");
    let tmp = path.with_extension(format!("partial.{ext}"));
    match draw(&tmp) {
        Ok(()) => {
            std::fs::rename(&tmp, path).map_err(super::io_failed(&path.display().to_string()))
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(RecordError::new(
                e.kind,
                path.display().to_string(),
                e.reason,
            ))
        }
    }
}

/// Whether `path` asks for SVG.
fn is_svg(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"))
}

/// A figure that can be drawn on any plotters backend (PNG or SVG).
pub(crate) trait Figure {
    /// Draws the whole figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError>;
}

/// Saves a figure as SVG when `path` ends in `.svg`, as PNG otherwise, atomically.
pub(crate) fn save_figure(
    path: &Path,
    size: (u32, u32),
    figure: &impl Figure,
) -> Result<(), RecordError> {
    register_font()?;
    atomically(path, |tmp| {
        if is_svg(path) {
            figure.draw(SVGBackend::new(tmp, size).into_drawing_area())
        } else {
            figure.draw(BitMapBackend::new(tmp, size).into_drawing_area())
        }
    })
}

struct ErrorFigure<'a, const D: usize>(&'a str, &'a [Trace<D>]);
impl<const D: usize> Figure for ErrorFigure<'_, D> {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        draw_error(root, self.0, self.1)
    }
}

struct PathFigure<'a, const D: usize>(&'a str, &'a [Trace<D>]);
impl<const D: usize> Figure for PathFigure<'_, D> {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        draw_path(root, self.0, self.1)
    }
}

/// Fig. 3 in three panels against time (s): the error `X_d - X` per axis (mm; the engine solid,
/// the analytic model dashed, so both show where they coincide), its norm on a log scale with
/// the 1 mm tolerance (settling in the last millimetre visible), and the engine-minus-analytic
/// distance (m, log scale) when both models ran.
pub fn plot_error<const D: usize>(
    path: &Path,
    title: &str,
    traces: &[Trace<D>],
) -> Result<(), RecordError> {
    save_figure(path, (1000, 1000), &ErrorFigure(title, traces))
}

/// The engine: a wide line in `c`; the analytic model: a thin dashed line in a dark shade of
/// it, drawn on top, so that where the models agree both stay visible.
fn model_style(c: RGBColor, dashed: bool) -> ShapeStyle {
    if dashed {
        RGBColor(c.0 / 3, c.1 / 3, c.2 / 3).stroke_width(2)
    } else {
        c.mix(0.55).stroke_width(5)
    }
}

/// The model's line style: the engine solid, the analytic model dashed.
fn model_line<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    model: crate::runner::ModelKind,
    pts: Vec<(f64, f64)>,
    colour: RGBColor,
    label: String,
) -> Result<(), RecordError> {
    let fail = failed(OutputKind::Figure, "figure");
    let dashed = model == crate::runner::ModelKind::Analytic;
    let style = model_style(colour, dashed);
    let anno = if dashed {
        chart
            .draw_series(DashedLineSeries::new(pts, 8, 5, style))
            .map_err(&fail)?
    } else {
        chart
            .draw_series(LineSeries::new(pts, style))
            .map_err(&fail)?
    };
    anno.label(label).legend(move |(x, y)| {
        if dashed {
            PathElement::new(vec![(x, y), (x + 8, y)], style)
        } else {
            PathElement::new(vec![(x, y), (x + 22, y)], style)
        }
    });
    Ok(())
}

/// The upper panel: `X_d - X` per axis, mm, with room above the data for the legend.
fn error_panel<DB: DrawingBackend, const D: usize>(
    area: &Root<DB>,
    title: &str,
    traces: &[Trace<D>],
    t_max: f64,
) -> Result<(), RecordError> {
    let mm = |s: &crate::runner::Sample<D>, k: usize| 1e3 * (s.x_d[k] - s.x[k]);
    let all = || traces.iter().flat_map(|t| t.samples.iter());
    let (lo, hi) = range(all().flat_map(|s| [mm(s, 0), mm(s, 1)]));
    let hi = hi + 0.45 * (hi - lo);
    let mut chart = axes(
        area,
        title,
        0.0..t_max,
        lo..hi,
        ("time t [s]", "error X_d - X [mm]"),
    )?;
    for tr in traces {
        for (k, axis) in [(0usize, "x"), (1usize, "y")] {
            let pts = tr.samples.iter().map(|s| (s.t, mm(s, k))).collect();
            let label =
                format!("{}: x_d - x", tr.model).replace("x_d - x", &format!("{axis}_d - {axis}"));
            model_line(&mut chart, tr.model, pts, colour(k), label)?;
        }
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// One line of a log panel: its model (the line style), points, colour and label.
type LogSeries = (crate::runner::ModelKind, Vec<(f64, f64)>, RGBColor, String);

/// A log-scale panel of `values(trace)` against time, with an optional horizontal line.
fn log_panel<DB: DrawingBackend>(
    area: &Root<DB>,
    traces: &[LogSeries],
    t_max: f64,
    y_desc: &str,
    line: Option<(f64, &str)>,
) -> Result<(), RecordError> {
    let fail = failed(OutputKind::Figure, "figure");
    let positive = traces
        .iter()
        .flat_map(|t| t.1.iter().map(|p| p.1))
        .filter(|v| *v > 0.0);
    let (lo, hi) = positive.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (1e-9, 1.0) };
    let lo = lo.max(hi * 1e-12).min(line.map_or(lo, |l| l.0)) / 2.0;
    let hi = hi.max(line.map_or(hi, |l| l.0)) * 30.0;
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_max, (lo..hi).log_scale())
        .map_err(&fail)?;
    chart
        .configure_mesh()
        .x_desc("time t [s]")
        .y_desc(y_desc)
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(&fail)?;
    for (model, pts, c, label) in traces {
        let pts = pts.iter().filter(|p| p.1 > 0.0).copied().collect();
        model_line(&mut chart, *model, pts, *c, label.clone())?;
    }
    if let Some((v, label)) = line {
        let style = BLACK.mix(0.6).stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new([(0.0, v), (t_max, v)], 4, 4, style))
            .map_err(&fail)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// The engine-minus-analytic distance at the times both recorded, m.
fn difference<const D: usize>(traces: &[Trace<D>]) -> Option<Vec<(f64, f64)>> {
    use crate::runner::ModelKind;
    let e = traces.iter().find(|t| t.model == ModelKind::Engine)?;
    let a = traces.iter().find(|t| t.model == ModelKind::Analytic)?;
    let mut j = 0;
    let mut out = Vec::new();
    for s in &e.samples {
        while j < a.samples.len() && a.samples[j].t < s.t - 1e-9 {
            j += 1;
        }
        if let Some(b) = a.samples.get(j).filter(|b| (b.t - s.t).abs() <= 1e-9) {
            out.push((
                s.t,
                ((s.x[0] - b.x[0]).powi(2) + (s.x[1] - b.x[1]).powi(2)).sqrt(),
            ));
        }
    }
    Some(out)
}

fn draw_error<DB: DrawingBackend, const D: usize>(
    root: Root<DB>,
    title: &str,
    traces: &[Trace<D>],
) -> Result<(), RecordError> {
    let t_max = traces
        .iter()
        .flat_map(|t| t.samples.last())
        .map(|s| s.t)
        .fold(0.0, f64::max)
        .max(1e-3);
    root.fill(&WHITE)
        .map_err(failed(OutputKind::Figure, "figure"))?;
    let diff = difference(traces).filter(|d| !d.is_empty());
    let (top, rest) = root.split_vertically(if diff.is_some() { 460 } else { 600 });
    error_panel(&top, title, traces, t_max)?;
    let norms: Vec<_> = traces
        .iter()
        .map(|tr| {
            let pts = tr.samples.iter().map(|s| (s.t, s.error_norm())).collect();
            (tr.model, pts, colour(2), format!("{}: |X_d - X|", tr.model))
        })
        .collect();
    let (middle, bottom) = rest.split_vertically(if diff.is_some() { 270 } else { 400 });
    log_panel(
        &middle,
        &norms,
        t_max,
        "|X_d - X| [m]",
        Some((1e-3, "1 mm")),
    )?;
    if let Some(d) = diff {
        let series = [(
            crate::runner::ModelKind::Engine,
            d,
            colour(3),
            "|X_engine - X_analytic|".to_string(),
        )];
        log_panel(&bottom, &series, t_max, "engine - analytic [m]", None)?;
    }
    root.present()
        .map_err(failed(OutputKind::Figure, "figure"))?;
    Ok(())
}

/// The legend at `position`, on a white box.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), RecordError> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(failed(OutputKind::Figure, "figure"))?;
    Ok(())
}

/// Fig. 4: the end-effector path `y` against `x` (m), equal scales on both axes, with the start,
/// the reference (a path as a line, set points as crosses) and the legend above the data.
pub fn plot_path<const D: usize>(
    path: &Path,
    title: &str,
    traces: &[Trace<D>],
) -> Result<(), RecordError> {
    save_figure(path, (800, 800), &PathFigure(title, traces))
}

/// Square ranges about the data (equal metres per pixel on both axes of a square plot), with
/// the top quarter kept for the legend.
fn square_ranges<const D: usize>(
    traces: &[Trace<D>],
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let all = || traces.iter().flat_map(|t| t.samples.iter());
    let (xl, xh) = range(all().flat_map(|s| [s.x[0], s.x_d[0]]));
    let (yl, yh) = range(all().flat_map(|s| [s.x[1], s.x_d[1]]));
    let span = (xh - xl).max(yh - yl) * 1.35;
    let xc = 0.5 * (xl + xh);
    let y0 = yl - 0.05 * span;
    (xc - span / 2.0..xc + span / 2.0, y0..y0 + span)
}

fn draw_path<DB: DrawingBackend, const D: usize>(
    root: Root<DB>,
    title: &str,
    traces: &[Trace<D>],
) -> Result<(), RecordError> {
    let fail = failed(OutputKind::Figure, "figure");
    let (xr, yr) = square_ranges(traces);
    root.fill(&WHITE).map_err(&fail)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(xr, yr)
        .map_err(&fail)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .draw()
        .map_err(&fail)?;
    for tr in traces {
        let pts = tr.samples.iter().map(|s| (s.x[0], s.x[1])).collect();
        model_line(
            &mut chart,
            tr.model,
            pts,
            colour(0),
            format!("{}: X", tr.model),
        )?;
    }
    reference(&mut chart, traces)?;
    if let Some(s) = traces.first().and_then(|t| t.samples.first()) {
        chart
            .draw_series([Circle::new((s.x[0], s.x[1]), 6, BLACK.filled())])
            .map_err(&fail)?
            .label("X(t0)")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.filled()));
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(&fail)?;
    Ok(())
}

/// The reference: a moving one as a thin red line, each set point held as one cross.
fn reference<'a, DB: DrawingBackend + 'a, const D: usize>(
    chart: &mut Chart<'a, DB>,
    traces: &[Trace<D>],
) -> Result<(), RecordError> {
    let fail = failed(OutputKind::Figure, "figure");
    let Some(first) = traces.first() else {
        return Ok(());
    };
    let mut points: Vec<(f64, f64)> = first.samples.iter().map(|s| (s.x_d[0], s.x_d[1])).collect();
    points.dedup();
    let red = RGBColor(200, 30, 30);
    if points.len() > 8 {
        chart
            .draw_series(LineSeries::new(points, red.stroke_width(1)))
            .map_err(&fail)?
            .label("X_d(t)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], red.stroke_width(1)));
    } else {
        chart
            .draw_series(
                points
                    .iter()
                    .map(|p| Cross::new(*p, 8, red.stroke_width(2))),
            )
            .map_err(&fail)?
            .label("X_d")
            .legend(move |(x, y)| Cross::new((x + 10, y), 5, red.stroke_width(2)));
    }
    Ok(())
}
