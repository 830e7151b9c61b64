//! Scene files, shipped scenes, outputs, sweeps and the suite, for every kind of robot; the golden trace, the docs' maps, the examples.
//!
//! One test binary per area (each links the library and rapier once); one module per subject.

#[path = "../common/mod.rs"]
mod common;

mod accuracy;
mod api_map;
mod csv_rows;
mod encoder_offsets;
mod examples_run;
mod field_fuzz;
mod format_doc;
mod fuzz;
mod golden;
mod lanes;
#[cfg(all(feature = "record", feature = "rerun"))]
mod outputs;
mod platform_scenes;
#[cfg(feature = "sweep")]
mod platform_sweep;
mod printable;
mod roots;
mod shipped;
mod stop_at_figures;
mod suite_platform;
