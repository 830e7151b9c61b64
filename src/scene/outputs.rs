//! The streamed outputs of a [`super::Run`]: CSV rows and rerun recordings, checked and opened
//! before the run, written as samples arrive, completed at its end. Without the `record` and
//! `rerun` features there is nothing to stream and every call does nothing.

use super::robots::SceneRobot;
use super::{Prepared, Run};
#[cfg(feature = "record")]
use crate::record::CsvStream;
#[cfg(feature = "rerun")]
use crate::record::OutputKind;
use crate::record::RecordError;
#[cfg(feature = "rerun")]
use crate::record::{RecordingTarget, RerunStream, RunInfo};
use crate::runner::{ModelKind, Sample, Stop};

/// Every output a run streams to.
pub(super) struct Streams<R, const D: usize> {
    #[cfg(feature = "record")]
    csv: Option<CsvStream>,
    #[cfg(feature = "rerun")]
    recordings: Vec<RerunStream<R, D>>,
    warnings: Vec<String>,
    #[cfg(not(feature = "rerun"))]
    kind: std::marker::PhantomData<R>,
}

impl<R: SceneRobot<D>, const D: usize> Streams<R, D> {
    /// Checks every output of `run` (directories made, files writable, a viewer listening at
    /// each address) and opens them.
    pub(super) fn open(run: &Run<'_, R, D>) -> Result<Self, RecordError> {
        check(run)?;
        let mut warnings = Vec::new();
        #[cfg(feature = "record")]
        let csv = match &run.outputs.csv {
            Some(f) => Some(CsvStream::create(f, run.scene.robot().n(), D)?),
            None => None,
        };
        #[cfg(feature = "rerun")]
        let recordings = open_recordings(run, &mut warnings)?;
        Ok(Self {
            #[cfg(feature = "record")]
            csv,
            #[cfg(feature = "rerun")]
            recordings,
            warnings: std::mem::take(&mut warnings),
            #[cfg(not(feature = "rerun"))]
            kind: std::marker::PhantomData,
        })
    }

    /// What the recordings know before the run: the scene and its settings, the events at
    /// known times, a path target's reference.
    pub(super) fn introduce(&mut self, scene: &Prepared<R, D>) -> Result<(), RecordError> {
        #[cfg(feature = "rerun")]
        {
            let info = run_info(scene);
            self.recordings.iter().try_for_each(|r| r.describe(&info))?;
            let events = scene.events().map_err(|e| {
                RecordError::new(OutputKind::Events, "the recording's events", e.to_string())
            })?;
            for (t, text) in events {
                self.note(t, &text, false)?;
            }
            if scene.target().as_path().is_some() {
                let points: Vec<_> = scene.target().points().iter().map(|(_, x)| *x).collect();
                self.recordings
                    .iter()
                    .try_for_each(|r| r.reference_path(&points))?;
            }
        }
        let _ = scene;
        Ok(())
    }

    /// A model's run starts; about `expected` samples follow.
    pub(super) fn begin(&mut self, model: ModelKind, expected: usize) {
        #[cfg(feature = "rerun")]
        self.recordings
            .iter_mut()
            .for_each(|r| r.begin(model, expected));
        let _ = (model, expected);
    }

    /// One recorded sample of `model`.
    pub(super) fn write(&mut self, model: ModelKind, s: &Sample<D>) -> Result<(), RecordError> {
        #[cfg(feature = "record")]
        if let Some(c) = &mut self.csv {
            c.write(model, s)?;
        }
        #[cfg(feature = "rerun")]
        self.recordings.iter_mut().try_for_each(|r| r.log(s))?;
        let _ = (model, s);
        Ok(())
    }

    /// Everything written so far reaches the files.
    pub(super) fn flush(&mut self) -> Result<(), RecordError> {
        #[cfg(feature = "record")]
        if let Some(c) = &mut self.csv {
            c.flush()?;
        }
        #[cfg(feature = "rerun")]
        self.recordings.iter_mut().try_for_each(|r| r.flush())?;
        Ok(())
    }

    /// The run's end: why it stopped early (an event on the timeline) and its summary (a
    /// recording property), then everything flushed.
    pub(super) fn finish(&mut self, stop: &Stop, summary_json: &str) -> Result<(), RecordError> {
        if let Some(t) = stop.time() {
            self.note(t, &format!("run stopped: {stop}"), !stop.is_interrupted())?;
        }
        #[cfg(feature = "rerun")]
        self.recordings
            .iter()
            .try_for_each(|r| r.summary(summary_json))?;
        let _ = summary_json;
        self.flush()
    }

    /// What the run went on without.
    pub(super) fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    fn note(&mut self, t: f64, text: &str, warning: bool) -> Result<(), RecordError> {
        #[cfg(feature = "rerun")]
        self.recordings
            .iter_mut()
            .try_for_each(|r| r.note(t, text, warning))?;
        let _ = (t, text, warning);
        self.flush()
    }
}

/// Finds output problems before the run: directories that cannot be made, files that cannot
/// be written, no viewer at a `Connect` address.
fn check<R: SceneRobot<D>, const D: usize>(run: &Run<'_, R, D>) -> Result<(), RecordError> {
    #[cfg(feature = "record")]
    {
        if let Some(f) = &run.outputs.csv {
            prepare_file(f)?;
        }
        if let Some((d, _)) = &run.outputs.plots {
            prepare_dir(d)?;
        }
    }
    #[cfg(feature = "rerun")]
    for t in &run.outputs.recordings {
        match t {
            RecordingTarget::File(f) => prepare_file(f)?,
            RecordingTarget::Connect(addr) => crate::record::probe_viewer_address(addr)?,
            _ => {}
        }
    }
    let _ = run;
    Ok(())
}

/// The figure directory made, and shown to take files (a probe written and removed): a
/// read-only directory fails here, before the run, not when the figures are drawn.
#[cfg(feature = "record")]
fn prepare_dir(dir: &std::path::Path) -> Result<(), RecordError> {
    use crate::record::io_failed;
    let what = format!("cannot create plot directory {}", dir.display());
    crate::record::create_output_dir(dir, &what)?;
    let probe = dir.join(format!(".parallel_npd_probe_{}", std::process::id()));
    let what = format!("cannot write figures into {}", dir.display());
    std::fs::write(&probe, b"").map_err(io_failed(&what))?;
    std::fs::remove_file(&probe).map_err(io_failed(&what))
}

/// The file's directory made and the file opened for writing (without truncating it yet).
#[cfg(any(feature = "record", feature = "rerun"))]
fn prepare_file(path: &std::path::Path) -> Result<(), RecordError> {
    use crate::record::io_failed;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        let what = format!("cannot create output directory {}", dir.display());
        crate::record::create_output_dir(dir, &what)?;
    }
    let what = format!("cannot write {}", path.display());
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(io_failed(&what))?;
    Ok(())
}

/// Every recording of `run`; a viewer to spawn that is not installed is a warning, not an
/// error (the other outputs still get written).
#[cfg(feature = "rerun")]
fn open_recordings<R: SceneRobot<D>, const D: usize>(
    run: &Run<'_, R, D>,
    warnings: &mut Vec<String>,
) -> Result<Vec<RerunStream<R, D>>, RecordError> {
    let both = run.model_list().len() > 1;
    let mut out = Vec::new();
    for t in &run.outputs.recordings {
        if matches!(t, RecordingTarget::Spawn) && !crate::record::viewer_installed() {
            warnings.push(
                "--spawn: the rerun viewer is not installed (pip install rerun-sdk==0.36.3); \
                 recording not shown"
                    .into(),
            );
            continue;
        }
        out.push(RerunStream::open(t, run.scene.robot(), both)?);
    }
    Ok(out)
}

/// The scene, its resolved settings and the versions of the build, for the recording's
/// properties.
#[cfg(feature = "rerun")]
fn run_info<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> RunInfo {
    let s = p.scene();
    let settings = serde_json::json!({
        "description": s.description,
        "law": p.law_name(),
        "kind": R::KIND,
        "robot": p.robot().described(),
        "estimated": p.estimated().described(),
        "base_pose": s.robot.base_pose,
        "controller": s.controller,
        "simulation": s.simulation,
        "limits": s.limits,
        "versions": crate::build_info(),
    });
    RunInfo {
        scene_file: p.name().to_string(),
        scene_text: p.text(),
        settings_json: serde_json::to_string_pretty(&settings).unwrap_or_default(),
    }
}
