//! Where the files a sweep or suite names may live. A sweep's `scene = "..."` and a suite's
//! `robots = [...]` are paths written in a file that may come from anyone (a colleague's sweep,
//! a cluster job's input): left alone they could read any file the process can (`/etc/...`,
//! `../../..`) and print its text in a parse error. So a named file must resolve, with every
//! symbolic link followed, to a place under the naming file's own directory, under the working
//! directory (where the user works: the shipped sweeps in `sweeps/` name `../scenes/...`), or
//! under a root the user allowed on the command line (`--allow-root DIR`).

use super::SceneError;
use std::path::{Path, PathBuf};

/// The directories, besides the naming file's own and the working directory, under which its
/// files may live; each held resolved (absolute, links followed), so a link cannot lead out
/// of them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Roots(Vec<PathBuf>);

impl Roots {
    /// No root besides the naming file's directory.
    pub fn none() -> Self {
        Self::default()
    }

    /// The directories `dirs` as roots: each must exist and be a directory (`field` names the
    /// option in the error, e.g. `--allow-root`).
    pub fn new<P: AsRef<Path>>(dirs: &[P], field: &str) -> Result<Self, SceneError> {
        let mut roots = Vec::with_capacity(dirs.len());
        for d in dirs {
            let d = d.as_ref();
            let resolved = std::fs::canonicalize(d).map_err(|e| SceneError::Io {
                file: format!("{field} {}", d.display()),
                reason: e.to_string(),
            })?;
            if !resolved.is_dir() {
                return Err(SceneError::Io {
                    file: format!("{field} {}", d.display()),
                    reason: "not a directory".into(),
                });
            }
            roots.push(resolved);
        }
        Ok(Self(roots))
    }

    /// The roots, resolved.
    pub fn dirs(&self) -> &[PathBuf] {
        &self.0
    }

    /// These roots and the working directory (what a sweep's manifest keeps, so that a resume
    /// or merge from another directory reads the same files).
    pub fn with_working_dir(&self) -> Self {
        let mut roots = self.0.clone();
        if let Some(cwd) = working_dir().filter(|c| !roots.contains(c)) {
            roots.push(cwd);
        }
        Self(roots)
    }

    /// The roots as text (a sweep's manifest keeps them, so that a resume or merge reads the
    /// files the first run was allowed to).
    pub fn to_strings(&self) -> Vec<String> {
        self.0.iter().map(|p| p.display().to_string()).collect()
    }

    /// `candidate` (as given, for messages), named as `written` in the file in directory
    /// `home`, if it resolves to a file under `home`, the working directory or one of the
    /// roots; else an error saying where it leads and
    /// how to allow it.
    pub(crate) fn admit(
        &self,
        home: &Path,
        candidate: &Path,
        written: &str,
    ) -> Result<PathBuf, SceneError> {
        let io = |reason: String| SceneError::Io {
            file: written.to_string(),
            reason,
        };
        let resolved = std::fs::canonicalize(candidate)
            .map_err(|e| io(format!("{} ({e})", candidate.display())))?;
        let home = std::fs::canonicalize(home).map_err(|e| io(e.to_string()))?;
        let cwd = working_dir();
        let mut allowed = std::iter::once(&home).chain(cwd.as_ref()).chain(&self.0);
        if allowed.any(|r| resolved.starts_with(r)) {
            return Ok(candidate.to_path_buf());
        }
        let leads = if resolved.as_path() == candidate {
            "is".to_string()
        } else {
            format!("resolves to {},", resolved.display())
        };
        Err(io(format!(
            "{leads} outside {} (the directory of the file that names it) and the working \
             directory; allow its directory with --allow-root DIR",
            home.display()
        )))
    }
}

/// The working directory, resolved (None if it cannot be: then it allows nothing).
fn working_dir() -> Option<PathBuf> {
    std::env::current_dir().and_then(std::fs::canonicalize).ok()
}
