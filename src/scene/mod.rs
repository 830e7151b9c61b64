//! Scene files: human-edited TOML that holds the true robot, the controller's estimated
//! kinematics, the initial state, the target, the controller and its gains, the simulation
//! settings and the outputs. Unknown fields are rejected; errors name the file and line (syntax,
//! types) or the field path and the reason (semantics).

mod build;
mod controllers;
mod runs;
mod spec;

pub use build::{MAX_STEPS, Prepared, SceneError};
pub use spec::*;

use std::path::Path;

/// Reads and validates a scene file.
pub fn load(path: &Path) -> Result<Prepared, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
        file: path.display().to_string(),
        reason: e.to_string(),
    })?;
    parse(&text, &path.display().to_string())
}

/// Parses and validates scene text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Prepared, SceneError> {
    let scene: Scene = toml::from_str(text).map_err(|e| {
        let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
        SceneError::Syntax {
            file: file.to_string(),
            line,
            col,
            reason: e.message().to_string(),
        }
    })?;
    Prepared::new(scene)
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
