//! Laws of the user's own, by name: a law registered here is `law = "its_name"` in scenes, in a
//! sweep's `[[laws]]`, in the task suite and in `compare`, with its parameters in
//! `[controller.params]` read by its own serde type. A law is registered for one kind of robot
//! ([`Registry::with_law`]) or, written once against any kind ([`GenericLaw`]), for all
//! ([`Registry::with_generic_law`]).
//!
//! Names are one namespace per process, as scene files are: [`Registry::install`] adds a
//! registry's laws to it, and every scene built afterwards (on any thread) sees them. The
//! command-line tool's `main_with` installs the registry it is given before it reads anything.
//!
//! ```
//! use parallel_npd::control::{Controller, ZeroTorque};
//! use parallel_npd::scene::{self, ControllerSpec, Kind, Law, Prepared, Registry, Source};
//!
//! /// The law's parameters: none (a stray key in `[controller.params]` is an error).
//! #[derive(serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct Idle {}
//!
//! Registry::new()
//!     .with_law("idle_doc_example", |_: &Idle, at: &scene::LawContext| {
//!         Ok(Controller::fixed(ZeroTorque::new(at.actuators())))
//!     })?
//!     .install()?;
//! let paper = scene::open(&Source::resolve("paper", Kind::Scene)?)?;
//! let mut idle = paper.scene().clone();
//! idle.controller = ControllerSpec::of(Law::from_name("idle_doc_example"));
//! let idle: Prepared = Prepared::new(idle)?; // a point robot's scene
//! assert_eq!(idle.law_name(), "idle_doc_example");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::spec::{Law, LawParams};
use crate::control::{ControlError, Controller, Target};
use crate::robot::{Mechanism, PlatformRobot, Robot, RobotKind};
use nalgebra::SVector;
use serde::de::DeserializeOwned;
use std::sync::{Arc, RwLock};

/// What a registered law is built from: the controller's estimated robot (of kind `R`, task
/// coordinates of dimension `D`) and the target, never the true robot (a law sees only its
/// observations and its own model).
#[derive(Debug, Clone, Copy)]
pub struct LawContext<'a, R = Robot, const D: usize = 2> {
    estimated: &'a R,
    target: &'a Target<D>,
    control_period: f64,
}

impl<'a, R: Mechanism<D>, const D: usize> LawContext<'a, R, D> {
    pub(super) fn new(estimated: &'a R, target: &'a Target<D>, control_period: f64) -> Self {
        Self {
            estimated,
            target,
            control_period,
        }
    }

    /// The controller's estimate of the robot (the scene's `[estimate]` applied).
    pub fn estimated(&self) -> &'a R {
        self.estimated
    }

    /// The kind of robot the law is built for.
    pub fn kind(&self) -> RobotKind {
        R::KIND
    }

    /// The target the law will be given references of.
    pub fn target(&self) -> &'a Target<D> {
        self.target
    }

    /// The reference at `t = 0` (where gains computed at one point are taken): m (and rad).
    pub fn x_d(&self) -> SVector<f64, D> {
        self.target.reference(0.0).x
    }

    /// Number of actuators `m`, the length of the torque vector.
    pub fn actuators(&self) -> usize {
        self.estimated.n()
    }

    /// The control period, s.
    pub fn control_period(&self) -> f64 {
        self.control_period
    }
}

/// A law of one's own written once for every kind of robot: its parameters, and how it is
/// built for a robot of any kind (`R`, with `D` task coordinates). Registered with
/// [`Registry::with_generic_law`], it works in point and platform scenes alike; a law that
/// accepts only some kinds says so from [`LawContext::kind`] with an error.
pub trait GenericLaw: Send + Sync + 'static {
    /// The parameters, read from `[controller.params]`.
    type Params: DeserializeOwned + 'static;
    /// The controller for one run.
    fn build<R: Mechanism<D>, const D: usize>(
        &self,
        params: &Self::Params,
        at: &LawContext<'_, R, D>,
    ) -> Result<Controller<D>, ControlError>;
}

/// Why a law cannot be registered or built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RegistryError {
    /// Not lowercase letters, digits and `_`, starting with a letter.
    #[error(
        "law name `{0}`: use lowercase letters, digits and `_`, starting with a letter (it is written in scene files)"
    )]
    BadName(String),
    /// One of the crate's own laws.
    #[error("law name `{0}` is a built-in law's")]
    BuiltIn(String),
    /// Registered already.
    #[error("law name `{0}` is registered already")]
    Taken(String),
}

/// Parameters read, the law built, or the field and reason it failed at (a path inside
/// `[controller.params]`, empty for the table itself).
type BuildResult<const D: usize> = Result<Controller<D>, (String, String)>;

/// How a law's parameters become a controller for a robot of kind `R`.
type Build<R, const D: usize> =
    Box<dyn Fn(&LawParams, &LawContext<'_, R, D>) -> BuildResult<D> + Send + Sync>;

/// A law's entry: its name and how it is built for each kind of robot it is registered for.
#[doc(hidden)]
pub struct Entry {
    name: String,
    point: Option<Build<Robot, 2>>,
    platform: Option<Build<PlatformRobot, 3>>,
}

/// The kinds of robot the registry builds laws for: where each kind's builder is kept.
pub trait RegistryKind<const D: usize>: Mechanism<D> + Sized {
    /// This kind's builder of `entry`.
    #[doc(hidden)]
    fn builder(entry: &Entry) -> Option<&Build<Self, D>>;
    /// This kind's builder slot of `entry`.
    #[doc(hidden)]
    fn slot(entry: &mut Entry) -> &mut Option<Build<Self, D>>;
}

impl RegistryKind<2> for Robot {
    fn builder(entry: &Entry) -> Option<&Build<Self, 2>> {
        entry.point.as_ref()
    }
    fn slot(entry: &mut Entry) -> &mut Option<Build<Self, 2>> {
        &mut entry.point
    }
}

impl RegistryKind<3> for PlatformRobot {
    fn builder(entry: &Entry) -> Option<&Build<Self, 3>> {
        entry.platform.as_ref()
    }
    fn slot(entry: &mut Entry) -> &mut Option<Build<Self, 3>> {
        &mut entry.platform
    }
}

/// A law's error as the field and reason in `[controller.params]`.
fn params_error(e: ControlError) -> (String, String) {
    match e {
        ControlError::Setting { field, reason } => (field.to_string(), reason),
        ControlError::Gain(g) => (g.name.to_string(), g.problem.to_string()),
        e => (String::new(), e.to_string()),
    }
}

/// Laws to add to the process's namespace of law names.
#[derive(Default)]
pub struct Registry {
    entries: Vec<Entry>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.entries.iter().map(|e| &e.name))
            .finish()
    }
}

impl Registry {
    /// No laws.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the law `name` for robots of kind `R` (a point robot: `Robot, 2`; a platform
    /// robot: `PlatformRobot, 3`): its parameters are a `P` read from `[controller.params]`
    /// (an absent table reads as an empty one; `#[serde(deny_unknown_fields)]` makes a stray
    /// key an error), and `build` makes the controller for one run from them. One name may
    /// have a law for each kind; [`Registry::with_generic_law`] registers one law for all.
    pub fn with_law<R, const D: usize, P, F>(
        mut self,
        name: &str,
        build: F,
    ) -> Result<Self, RegistryError>
    where
        R: RegistryKind<D>,
        P: DeserializeOwned + 'static,
        F: Fn(&P, &LawContext<'_, R, D>) -> Result<Controller<D>, ControlError>
            + Send
            + Sync
            + 'static,
    {
        let build = move |params: &LawParams, at: &LawContext<'_, R, D>| -> BuildResult<D> {
            let params: P = read_params(params)?;
            build(&params, at).map_err(params_error)
        };
        let entry = self.entry(name, |e| R::builder(e).is_some())?;
        *R::slot(entry) = Some(Box::new(build));
        Ok(self)
    }

    /// Adds the law `name` for every kind of robot: `law` written once ([`GenericLaw`]),
    /// built for a point robot in point scenes and for a platform robot in platform scenes.
    pub fn with_generic_law<L: GenericLaw>(
        self,
        name: &str,
        law: L,
    ) -> Result<Self, RegistryError> {
        let law = Arc::new(law);
        let for_platform = law.clone();
        self.with_law::<Robot, 2, L::Params, _>(name, move |p, at| law.build(p, at))?
            .with_law::<PlatformRobot, 3, L::Params, _>(name, move |p, at| {
                for_platform.build(p, at)
            })
    }

    /// The entry of `name` (new if absent); `Taken` when `taken` says that kind is there.
    fn entry(
        &mut self,
        name: &str,
        taken: impl Fn(&Entry) -> bool,
    ) -> Result<&mut Entry, RegistryError> {
        check_name(name)?;
        let i = match self.entries.iter().position(|e| e.name == name) {
            Some(i) if taken(&self.entries[i]) => {
                return Err(RegistryError::Taken(name.to_string()));
            }
            Some(i) => i,
            None => {
                self.entries.push(Entry {
                    name: name.to_string(),
                    point: None,
                    platform: None,
                });
                self.entries.len() - 1
            }
        };
        Ok(&mut self.entries[i])
    }

    /// The names of its laws, in the order they were added.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|e| e.name.as_str())
    }

    /// Adds its laws to the process's law names, all or none.
    pub fn install(self) -> Result<(), RegistryError> {
        let mut installed = INSTALLED.write().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = self
            .entries
            .iter()
            .find(|e| installed.iter().any(|i| i.name == e.name))
        {
            return Err(RegistryError::Taken(e.name.clone()));
        }
        installed.extend(self.entries.into_iter().map(Arc::new));
        Ok(())
    }
}

static INSTALLED: RwLock<Vec<Arc<Entry>>> = RwLock::new(Vec::new());

/// The names of the laws installed in this process, in the order they were installed.
pub fn registered_laws() -> Vec<String> {
    let installed = INSTALLED.read().unwrap_or_else(|e| e.into_inner());
    installed.iter().map(|e| e.name.clone()).collect()
}

fn check_name(name: &str) -> Result<(), RegistryError> {
    let mut chars = name.chars();
    let first_ok = chars.next().is_some_and(|c| c.is_ascii_lowercase());
    let rest_ok = chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if !(first_ok && rest_ok) {
        return Err(RegistryError::BadName(name.to_string()));
    }
    if Law::BUILT_IN.iter().any(|l| l.name() == name) {
        return Err(RegistryError::BuiltIn(name.to_string()));
    }
    Ok(())
}

/// `P` from the table, or the path inside it and the reason, in the scenes' plain words.
fn read_params<P: DeserializeOwned>(params: &LawParams) -> Result<P, (String, String)> {
    let value = toml::Value::Table(params.0.clone());
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        // toml's own message ends with "\nin `key`": the path says it already.
        let message = e.into_inner().to_string();
        let first_line = message.lines().next().unwrap_or_default();
        (path, super::plain(first_line))
    })
}

/// Builds the registered law `name` for a robot of kind `R`, or says why (the field path is
/// under `controller.params`); `None` when no law of that name is installed.
pub(super) fn build_registered<R: RegistryKind<D>, const D: usize>(
    name: &str,
    params: &LawParams,
    at: &LawContext<'_, R, D>,
) -> Option<BuildResult<D>> {
    let entry = installed(name)?;
    let Some(build) = R::builder(&entry) else {
        return Some(Err((
            String::new(),
            format!(
                "`{name}` is registered for other kinds of robot, not {} robots",
                R::KIND
            ),
        )));
    };
    Some(build(params, at))
}

/// The installed entry of `name`.
fn installed(name: &str) -> Option<Arc<Entry>> {
    let installed = INSTALLED.read().unwrap_or_else(|e| e.into_inner());
    installed.iter().find(|e| e.name == name).cloned()
}
