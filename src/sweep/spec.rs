//! The serde shape of a sweep file: a base scene, the laws to compare, and what varies.

use crate::scene::ControllerSpec;
use serde::{Deserialize, Serialize};

/// A whole sweep file (`sweeps/*.toml`). Unknown fields are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// One line saying what the sweep asks.
    pub description: String,
    /// The base scene, relative to the sweep file's directory; it must lie under that directory
    /// or the working directory unless a root is allowed ([`crate::scene::Roots`]).
    pub scene: String,
    /// Random draws per grid cell (the whole sweep when nothing is a grid; default 1 when
    /// everything is).
    #[serde(default)]
    pub samples: Option<u64>,
    /// The seed of every draw.
    #[serde(default)]
    pub seed: u64,
    /// Which model runs each sample: `analytic` (default) or `engine`.
    #[serde(default)]
    pub model: Option<String>,
    /// Length of each run, s (default: the base scene's).
    #[serde(default)]
    pub duration: Option<f64>,
    /// A run has settled when it enters and stays within this distance of X_d, m (default 1 mm).
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// ... and, on a platform robot, within this angle of its orientation, rad (default 1 mrad).
    #[serde(default)]
    pub angle_tolerance: Option<f64>,
    /// Start and target points must keep this distance from the singularities.
    #[serde(default)]
    pub margin: Margin,
    /// The laws run on every draw (default: the base scene's controller alone).
    #[serde(default)]
    pub laws: Vec<LawEntry>,
    /// What varies.
    #[serde(default)]
    pub vary: Vec<VarySpec>,
}

/// The singularity margin of drawn start and target points (on the true robot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Margin {
    /// Largest condition number of S.
    pub max_cond_s: f64,
    /// Smallest `|sin phi_i|` of every branch.
    pub min_sin_phi: f64,
}

impl Default for Margin {
    fn default() -> Self {
        Self {
            max_cond_s: 1e3,
            min_sin_phi: 0.05,
        }
    }
}

/// One law of the comparison: a name for the outputs and its `[controller]` table, inline or
/// taken from another scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawEntry {
    /// The name in the outputs (`neural_pd`, `pd_estimated_gravity`, ...).
    pub name: String,
    /// A scene file whose `[controller]` is used (relative to the sweep file).
    #[serde(default)]
    pub scene: Option<String>,
    /// The controller, inline.
    #[serde(default)]
    pub controller: Option<ControllerSpec>,
}

/// A swept parameter and how it is drawn. Flat so that an error names the field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VarySpec {
    /// Which parameter (see [`super::Param`] for the names).
    pub param: String,
    /// `uniform`, `normal`, `log_uniform` or `grid`.
    pub dist: String,
    /// Lower bound (`uniform`, `log_uniform`, `normal` truncation, `grid` with `n`).
    #[serde(default)]
    pub lo: Option<f64>,
    /// Upper bound.
    #[serde(default)]
    pub hi: Option<f64>,
    /// Mean (`normal`).
    #[serde(default)]
    pub mean: Option<f64>,
    /// Standard deviation (`normal`).
    #[serde(default)]
    pub sd: Option<f64>,
    /// Grid values (`grid`), or use `lo`, `hi` and `n`.
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    /// Grid points between `lo` and `hi` (`grid`).
    #[serde(default)]
    pub n: Option<usize>,
    /// `link` (default: each link or base its own random sign or direction) or `common` (one
    /// for all).
    #[serde(default)]
    pub per: Option<String>,
}
