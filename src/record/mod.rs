//! Outputs of a run: CSV traces and PNG figures (the paper's Figs. 3 and 4) with the `record`
//! feature, rerun recordings with the `rerun` feature.

#[cfg(feature = "record")]
mod csv_out;
#[cfg(feature = "record")]
mod plots;
#[cfg(feature = "rerun")]
mod rerun_out;
#[cfg(feature = "rerun")]
mod world_out;

#[cfg(feature = "record")]
pub(crate) use csv_out::estimated_csv_bytes;
#[cfg(feature = "record")]
pub use csv_out::{CsvStream, write_csv};
#[cfg(feature = "sweep")]
pub(crate) use plots::{Figure, Root, axes, colour, finish, range, save_figure};
#[cfg(feature = "record")]
pub use plots::{plot_error, plot_path};
#[cfg(feature = "rerun")]
pub(crate) use rerun_out::estimated_recording_bytes;
#[cfg(feature = "rerun")]
pub use rerun_out::{
    ENTITY_PATHS, RecordingTarget, RerunStream, RunInfo, layout, layout_samples, layout_with,
    probe_viewer_address, record_rerun, viewer_installed,
};
#[cfg(feature = "rerun")]
pub use world_out::WorldRecorder;

/// The file format of figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum PlotFormat {
    /// PNG (1000 x 600 px).
    #[default]
    Png,
    /// SVG, for papers.
    Svg,
}

impl PlotFormat {
    /// `png` or `svg`.
    pub fn extension(self) -> &'static str {
        match self {
            PlotFormat::Png => "png",
            PlotFormat::Svg => "svg",
        }
    }
}

impl std::str::FromStr for PlotFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "png" => Ok(PlotFormat::Png),
            "svg" => Ok(PlotFormat::Svg),
            _ => Err(format!(
                "`{s}` is not a figure format: expected `png` or `svg`"
            )),
        }
    }
}

/// An output that could not be written, naming it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}: {reason}")]
pub struct RecordError {
    /// The file, address or figure.
    pub what: String,
    /// Why.
    pub reason: String,
}

/// `map_err` for any displayable error of the output `what`.
#[cfg(any(feature = "record", feature = "rerun"))]
pub(crate) fn failed<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> RecordError + '_ {
    move |e| RecordError {
        what: what.to_string(),
        reason: e.to_string(),
    }
}
