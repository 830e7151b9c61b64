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

/// The legend, then the file.
pub(crate) fn finish<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    root: &Root<DB>,
) -> Result<(), RecordError> {
    chart
        .configure_series_labels()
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

struct ErrorFigure<'a>(&'a str, &'a [Trace]);
impl Figure for ErrorFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        draw_error(root, self.0, self.1)
    }
}

struct PathFigure<'a>(&'a str, &'a [Trace]);
impl Figure for PathFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: Root<DB>) -> Result<(), RecordError> {
        draw_path(root, self.0, self.1)
    }
}

/// Fig. 3: `X~_x` and `X~_y` (m) against time (s).
pub fn plot_error(path: &Path, title: &str, traces: &[Trace]) -> Result<(), RecordError> {
    save_figure(path, (1000, 600), &ErrorFigure(title, traces))
}

fn draw_error<DB: DrawingBackend>(
    root: Root<DB>,
    title: &str,
    traces: &[Trace],
) -> Result<(), RecordError> {
    let t_max = traces
        .iter()
        .flat_map(|t| t.samples.last())
        .map(|s| s.t)
        .fold(0.0, f64::max)
        .max(1e-3);
    let (lo, hi) = range(
        traces
            .iter()
            .flat_map(|t| t.samples.iter())
            .flat_map(|s| [s.x_d[0] - s.x[0], s.x_d[1] - s.x[1]]),
    );
    let mut chart = axes(
        &root,
        title,
        0.0..t_max,
        lo..hi,
        ("time t [s]", "position error X~ [m]"),
    )?;
    for (i, tr) in traces.iter().enumerate() {
        for (k, (label, style)) in [("x", 0usize), ("y", 1usize)].iter().enumerate() {
            let c = colour(2 * i + k);
            let pts: Vec<(f64, f64)> = tr
                .samples
                .iter()
                .map(|s| (s.t, s.x_d[*style] - s.x[*style]))
                .collect();
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(failed(OutputKind::Figure, "figure"))?
                .label(format!("{} X~_{label}", tr.model))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
    }
    finish(&mut chart, &root)
}

/// Fig. 4: the end-effector path `y` against `x` (m), with start and target.
pub fn plot_path(path: &Path, title: &str, traces: &[Trace]) -> Result<(), RecordError> {
    save_figure(path, (800, 800), &PathFigure(title, traces))
}

fn draw_path<DB: DrawingBackend>(
    root: Root<DB>,
    title: &str,
    traces: &[Trace],
) -> Result<(), RecordError> {
    let all = || traces.iter().flat_map(|t| t.samples.iter());
    let (xl, xh) = range(all().flat_map(|s| [s.x[0], s.x_d[0]]));
    let (yl, yh) = range(all().flat_map(|s| [s.x[1], s.x_d[1]]));
    let mut chart = axes(&root, title, xl..xh, yl..yh, ("x [m]", "y [m]"))?;
    for (i, tr) in traces.iter().enumerate() {
        let c = colour(2 * i);
        chart
            .draw_series(LineSeries::new(
                tr.samples.iter().map(|s| (s.x[0], s.x[1])),
                c.stroke_width(2),
            ))
            .map_err(failed(OutputKind::Figure, "figure"))?
            .label(format!("{} path", tr.model))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    if let Some(s) = traces.first().and_then(|t| t.samples.first()) {
        chart
            .draw_series([Circle::new((s.x[0], s.x[1]), 6, BLACK.filled())])
            .map_err(failed(OutputKind::Figure, "figure"))?
            .label("X(t0)")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.filled()));
    }
    let targets: Vec<(f64, f64)> = traces
        .first()
        .map(|t| t.samples.iter().map(|s| (s.x_d[0], s.x_d[1])).collect())
        .unwrap_or_default();
    chart
        .draw_series(
            targets
                .iter()
                .map(|p| Cross::new(*p, 8, RED.stroke_width(3))),
        )
        .map_err(failed(OutputKind::Figure, "figure"))?
        .label("X_d")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(2)));
    finish(&mut chart, &root)
}
