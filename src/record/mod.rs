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
pub use csv_out::{CsvStream, write_csv};
#[cfg(feature = "record")]
pub(crate) use plots::{Figure, Root, axes, colour, finish, range, save_figure};
#[cfg(feature = "record")]
pub use plots::{plot_error, plot_path};
#[cfg(feature = "rerun")]
pub use rerun_out::{
    ENTITY_PATHS, RecordingTarget, RerunStream, RunInfo, layout, layout_samples, layout_with,
    probe_viewer_address, record_rerun,
};
#[cfg(feature = "rerun")]
pub use world_out::WorldRecorder;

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
