//! Outputs of a run: CSV traces, PNG figures (the paper's Figs. 3 and 4) and rerun recordings
//! (with the default `rerun` feature).

mod csv_out;
mod plots;
#[cfg(feature = "rerun")]
mod rerun_out;

pub use csv_out::write_csv;
pub use plots::{plot_error, plot_path};
#[cfg(feature = "rerun")]
pub use rerun_out::{ENTITY_PATHS, RecordingTarget, probe_viewer_address, record_rerun};
