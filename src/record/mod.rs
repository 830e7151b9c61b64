//! Outputs of a run: CSV traces, PNG figures (the paper's Figs. 3 and 4) and rerun recordings.

mod csv_out;
mod plots;
mod rerun_out;

pub use csv_out::write_csv;
pub use plots::{plot_error, plot_path};
pub use rerun_out::{ENTITY_PATHS, RecordingTarget, record_rerun};
