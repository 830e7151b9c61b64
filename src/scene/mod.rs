//! Scene files: human-edited TOML that holds the true robot, the controller's estimated
//! kinematics, the initial state, the target, the controller and its gains, the simulation
//! settings and the outputs. Unknown fields are rejected; errors name the file and line (syntax,
//! types) or the field path and the reason (semantics).
//!
//! One format for every kind of robot: `[robot]` says which (`kind`, or a preset, or a
//! `[robot.platform]` table), every other section means the same for all kinds, and task
//! coordinates are `[x, y]` or a platform's `[x, y, psi]`. The kind is chosen once, where a
//! scene is read ([`AnyScene`]); everything after is generic ([`Prepared`]).

mod any;
mod build;
#[cfg(feature = "calibrate")]
mod calibrated;
mod catalog;
mod compare;
mod controllers;
#[cfg(feature = "calibrate")]
mod excitation;
mod outputs;
mod registry;
mod robots;
mod roots;
mod run;
mod runs;
mod sensing;
mod spec;

pub use any::AnyScene;
pub use build::{MAX_STEPS, Prepared, SceneError};
#[cfg(feature = "calibrate")]
pub use calibrated::{
    Calibrated, CollectOptions, Collected, dynamics_estimate, estimate_of, estimate_spec_toml,
    estimate_toml, with_geometry,
};
#[cfg(feature = "calibrate")]
pub use excitation::ExciteOptions;

pub use catalog::{Kind, Shipped, Source};
pub use compare::{Comparison, Verdict};
pub use registry::{
    GenericLaw, LawContext, Registry, RegistryError, RegistryKind, registered_laws,
};
pub use robots::{PLATFORM_PRESETS, SceneRobot, kind_of};
pub use roots::Roots;
pub use run::{KEPT_SAMPLES, ModelRun, Run, RunError, RunReport, same_file};
pub use runs::LyapunovEval;
pub use spec::*;

use crate::robot::RobotKind;
use std::path::Path;

/// A scene file read but not validated: its values as written, the kind and robots they
/// resolve to where they do, and why the scene does not build (what `describe` shows of a
/// broken scene).
#[derive(Debug, Clone)]
pub struct Unchecked {
    /// The file's values.
    pub scene: Scene,
    /// The kind of robot, or why `[robot]` names none.
    pub kind: Result<RobotKind, SceneError>,
    /// The true robot's description (JSON), or why `[robot]` does not describe one.
    pub robot: Result<serde_json::Value, SceneError>,
    /// The controller's estimate (JSON), or why `[estimate]` fails (none when the robot fails).
    pub estimated: Option<Result<serde_json::Value, SceneError>>,
    /// Why the whole scene does not build, or none when it does.
    pub error: Option<SceneError>,
}

/// The true robot and the estimate of a scene of kind `R`, as JSON.
type Described = (
    Result<serde_json::Value, SceneError>,
    Option<Result<serde_json::Value, SceneError>>,
);

fn described<R: SceneRobot<D>, const D: usize>(scene: &Scene) -> Described {
    let robot = R::from_spec(&scene.robot);
    let estimated = robot.as_ref().ok().map(|r| match &scene.estimate {
        Some(e) => r.estimate(e).map(|e| e.described()),
        None => Ok(r.described()),
    });
    (robot.map(|r| r.described()), estimated)
}

/// Reads a scene without refusing what does not validate: an error only for a file that cannot
/// be read or parsed.
pub fn read_unchecked(source: &Source) -> Result<Unchecked, SceneError> {
    let name = source.display_name();
    let scene: Scene = parse_toml(&source.read()?, &name)?;
    let kind = kind_of(&scene.robot);
    let (robot, estimated) = match &kind {
        Ok(RobotKind::Platform) => described::<crate::robot::PlatformRobot, 3>(&scene),
        Ok(_) => described::<crate::robot::Robot, 2>(&scene),
        Err(e) => (Err(e.clone()), None),
    };
    let error = AnyScene::new(scene.clone()).err();
    Ok(Unchecked {
        scene,
        kind,
        robot,
        estimated,
        error,
    })
}

/// Reads and validates a scene file of any kind of robot.
pub fn load(path: &Path) -> Result<AnyScene, SceneError> {
    open(&Source::File(path.to_path_buf()))
}

/// Reads and validates a scene from a file, a shipped scene or text.
pub fn open(source: &Source) -> Result<AnyScene, SceneError> {
    parse(&source.read()?, &source.display_name())
}

/// Reads and validates a scene file that must describe a robot of kind `R`.
pub fn load_as<R: SceneRobot<D>, const D: usize>(
    path: &Path,
) -> Result<Prepared<R, D>, SceneError> {
    open_as(&Source::File(path.to_path_buf()))
}

/// Reads and validates a scene that must describe a robot of kind `R`, from a file, a shipped
/// scene or text.
pub fn open_as<R: SceneRobot<D>, const D: usize>(
    source: &Source,
) -> Result<Prepared<R, D>, SceneError> {
    parse_as(&source.read()?, &source.display_name())
}

/// Parses and validates scene text that must describe a robot of kind `R`.
pub fn parse_as<R: SceneRobot<D>, const D: usize>(
    text: &str,
    file: &str,
) -> Result<Prepared<R, D>, SceneError> {
    Prepared::<R, D>::new(parse_toml(text, file)?).map(|p| p.with_origin(file, text))
}

/// The largest scene, sweep or suite file read, bytes: the shipped ones are under 5 KB; a file
/// above this is not a scene (a log, a device, a mistaken path).
pub const MAX_FILE_BYTES: u64 = 4 * 1024 * 1024;

/// The text of a scene, sweep or suite file, or an error naming it: a regular file of at most
/// [`MAX_FILE_BYTES`], read with that cap whatever its reported size.
pub(crate) fn read_text(path: &Path) -> Result<String, SceneError> {
    use std::io::Read as _;
    let io = |reason: String| SceneError::Io {
        file: path.display().to_string(),
        reason,
    };
    let meta = std::fs::metadata(path).map_err(|e| io(e.to_string()))?;
    if !meta.is_file() {
        return Err(io(
            "not a regular file (a directory, a device or a pipe)".into()
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io(e.to_string()))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(io(format!(
            "larger than {MAX_FILE_BYTES} bytes: not a scene, sweep or suite file"
        )));
    }
    String::from_utf8(bytes).map_err(|e| io(format!("not UTF-8 text: {e}")))
}

/// Parses and validates scene text; `file` names it in errors. A type error names the field
/// path and what was expected, at the value's position:
/// `scene.toml:12:6: controller.kp: expected a number or a list of numbers, found the string "x"`.
pub fn parse(text: &str, file: &str) -> Result<AnyScene, SceneError> {
    AnyScene::new(parse_toml(text, file)?).map(|p| p.with_origin(file, text))
}

/// A file of only an `[estimate]` table (as `identify kinematics` writes it).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct EstimateFile {
    estimate: EstimateSpec,
}

/// The `[estimate]` table of a file holding only that table (what `identify kinematics
/// --write` makes), and the file's text.
pub fn read_estimate(estimate: &Source) -> Result<(EstimateSpec, String), SceneError> {
    let text = estimate.read()?.to_string();
    let file: EstimateFile = parse_toml(&text, &estimate.display_name())?;
    Ok((file.estimate, text))
}

/// The scene `source` with its `[estimate]` replaced by the one in `estimate` (a file of only
/// an `[estimate]` table: a calibration's result). The scene's text, as recordings keep it,
/// ends with the replacement as comments.
pub fn open_with_estimate(source: &Source, estimate: &Source) -> Result<AnyScene, SceneError> {
    let (text, name) = (source.read()?, source.display_name());
    let mut scene: Scene = parse_toml(&text, &name)?;
    let (spec, estimate_text) = read_estimate(estimate)?;
    scene.estimate = Some(spec);
    let replaced: String = estimate_text.lines().map(|l| format!("# {l}\n")).collect();
    let origin = format!(
        "{text}\n# [estimate] replaced by {}:\n{replaced}",
        estimate.display_name()
    );
    AnyScene::new(scene).map(|p| p.with_origin(&name, &origin))
}

/// Deserializes any TOML file of the crate (scenes, sweeps) with the scene's error style: the
/// file, line and column, the field path and what was expected, in plain words.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
) -> Result<T, SceneError> {
    let syntax = |e: toml::de::Error, path: Option<String>| {
        let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
        let reason = match path.filter(|p| !p.is_empty() && p != ".") {
            Some(p) => format!("{p}: {}", plain(e.message())),
            None => plain(e.message()),
        };
        SceneError::Syntax {
            file: file.to_string(),
            line,
            col,
            reason,
        }
    };
    let de = toml::Deserializer::parse(text).map_err(|e| syntax(e, None))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        syntax(e.into_inner(), Some(path))
    })
}

pub use crate::robot::readable;

/// A message fit for a terminal: control characters escaped, a number written with more than
/// 24 digits (a huge `f64` printed in full) in exponent form, a value quoted in `"` or `` ` ``
/// longer than 160 characters cut to 100, with its length said.
pub fn printable(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let chars: Vec<char> = message.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_ascii_digit() {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            let run: String = chars[start..i].iter().collect();
            match run.parse::<f64>() {
                Ok(v) if run.len() > 24 => out.push_str(&format!("{v:e}")),
                _ => out.push_str(&run),
            }
            continue;
        }
        if (c == '"' || c == '`')
            && let Some(len) = chars[i + 1..].iter().position(|q| *q == c)
            && len > 160
        {
            let kept: String = chars[i + 1..i + 101].iter().collect();
            out.push_str(&format!("{c}{}...{c} ({len} characters)", printable(&kept)));
            i += len + 2;
            continue;
        }
        if c.is_control() && c != '\n' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
        i += 1;
    }
    out
}

/// serde's messages in plain words: `invalid type: string "x", expected f64` becomes
/// `expected a number, found the string "x"`; `invalid length 1, expected an array of length 2`
/// becomes `expected a list of 2 values, found 1`.
pub(crate) fn plain(message: &str) -> String {
    let words = |e: &str| match e {
        "f64" | "f32" => "a number".to_string(),
        "usize" | "u64" | "u32" => "a whole number >= 0".to_string(),
        "a boolean" | "bool" => "true or false".to_string(),
        e => e
            .strip_prefix("an array of length ")
            .map_or(e.to_string(), |n| format!("a list of {n} values")),
    };
    if let Some(rest) = message.strip_prefix("invalid type: ")
        && let Some((found, expected)) = rest.split_once(", expected ")
    {
        return format!("expected {}, found the {found}", words(expected));
    }
    if let Some(rest) = message.strip_prefix("invalid length ")
        && let Some((found, expected)) = rest.split_once(", expected ")
    {
        return format!("expected {}, found {found}", words(expected));
    }
    message.to_string()
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
