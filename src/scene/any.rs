//! A scene of any kind of robot: the kind chosen once, where the scene is read, and everything
//! after it generic. [`crate::for_any_scene`] runs one generic expression on whichever kind a
//! scene is; a third kind of robot is a third variant.

use super::{Prepared, Scene, SceneError, build::field, robots::kind_of};
use crate::robot::{PlatformRobot, Robot, RobotKind};

/// A validated scene of a point robot or of a platform robot. Matched exhaustively
/// ([`crate::for_any_scene`]): a third kind of robot is a third variant, and the compiler then
/// names every place that must learn it.
#[derive(Debug, Clone)]
pub enum AnyScene {
    /// Branches meeting at the end effector: `X = (x, y)`.
    Point(Prepared<Robot, 2>),
    /// Branches holding a platform: `X = (x, y, psi)`.
    Platform(Prepared<PlatformRobot, 3>),
}

/// Evaluates `$body` with `$p` bound to the typed [`Prepared`] scene inside an [`AnyScene`],
/// whichever kind it is: the one place a front end chooses the kind.
///
/// ```
/// use parallel_npd::scene::{self, Kind, Source};
/// let scene = scene::open(&Source::resolve("four_rrr", Kind::Scene)?)?;
/// let branches = parallel_npd::for_any_scene!(&scene, p => {
///     use parallel_npd::robot::Mechanism;
///     p.robot().n()
/// });
/// assert_eq!(branches, 4);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[macro_export]
macro_rules! for_any_scene {
    ($scene:expr, $p:ident => $body:expr) => {
        match $scene {
            $crate::scene::AnyScene::Point($p) => $body,
            $crate::scene::AnyScene::Platform($p) => $body,
        }
    };
}

impl AnyScene {
    /// Checks everything that can be checked before a run, for the kind `[robot]` describes.
    pub fn new(scene: Scene) -> Result<Self, SceneError> {
        match kind_of(&scene.robot)? {
            RobotKind::Platform => Prepared::new(scene).map(AnyScene::Platform),
            _ => Prepared::new(scene).map(AnyScene::Point),
        }
    }

    /// Named `name` in messages and outputs, parsed from `text`.
    pub(super) fn with_origin(self, name: &str, text: &str) -> Self {
        match self {
            AnyScene::Point(p) => AnyScene::Point(p.with_origin(name, text)),
            AnyScene::Platform(p) => AnyScene::Platform(p.with_origin(name, text)),
        }
    }

    /// With `record_every` steps between records instead of the scene's (at least 1).
    pub fn with_record_every(self, n: usize) -> Result<Self, SceneError> {
        Ok(match self {
            AnyScene::Point(p) => AnyScene::Point(p.with_record_every(n)?),
            AnyScene::Platform(p) => AnyScene::Platform(p.with_record_every(n)?),
        })
    }

    /// With the engine's accuracy preset `a` (see [`Prepared::with_accuracy`]).
    pub fn with_accuracy(self, a: crate::runner::Accuracy) -> Self {
        match self {
            AnyScene::Point(p) => AnyScene::Point(p.with_accuracy(a)),
            AnyScene::Platform(p) => AnyScene::Platform(p.with_accuracy(a)),
        }
    }

    /// The kind of robot.
    pub fn kind(&self) -> RobotKind {
        match self {
            AnyScene::Point(_) => RobotKind::Point,
            AnyScene::Platform(_) => RobotKind::Platform,
        }
    }

    /// The scene as parsed.
    pub fn scene(&self) -> &Scene {
        for_any_scene!(self, p => p.scene())
    }

    /// Its name in messages: the file it was read from.
    pub fn name(&self) -> &str {
        for_any_scene!(self, p => p.name())
    }

    /// The text it was parsed from.
    pub fn text(&self) -> String {
        for_any_scene!(self, p => p.text())
    }

    /// Non-fatal findings (eq. 21 violated, ...).
    pub fn warnings(&self) -> &[String] {
        for_any_scene!(self, p => p.warnings())
    }

    /// The scene's law, as in scene files.
    pub fn law_name(&self) -> &str {
        for_any_scene!(self, p => p.law_name())
    }

    /// Checks that `duration` (a command-line override) is a run this scene can take.
    pub fn check_duration(&self, duration: f64) -> Result<(), SceneError> {
        for_any_scene!(self, p => p.check_duration(duration))
    }

    /// Theorem 4 at the targets, for neural PD scenes.
    pub fn theorem4(&self) -> Result<Option<crate::analysis::Theorem4Report>, SceneError> {
        for_any_scene!(self, p => p.theorem4())
    }

    /// The scene of kind `R`, or the error that it describes another kind.
    pub fn into_kind<R: super::SceneRobot<D>, const D: usize>(
        self,
    ) -> Result<Prepared<R, D>, SceneError> {
        R::from_any(self).map_err(|other| wrong_kind(other, R::KIND))
    }
}

fn wrong_kind(is: RobotKind, wanted: RobotKind) -> SceneError {
    field(
        "robot",
        format!("the scene describes a {is} robot where a {wanted} robot's is needed"),
    )
}
