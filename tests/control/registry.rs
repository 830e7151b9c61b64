//! Laws registered by name: what names are accepted, how a registered law's parameters are
//! read (errors with their field paths), that such a law runs like a built-in one, and that a
//! law written once ([`GenericLaw`]) runs on every kind of robot while a law registered for one
//! kind is refused on the other.

use nalgebra::DMatrix;
use parallel_npd::control::{ControlError, Controller, JointPd, PdGravity, ZeroTorque};
use parallel_npd::prelude::*;
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::ModelKind;
use parallel_npd::scene::{
    self, ControllerSpec, GenericLaw, Kind, Law, LawContext, LawParams, Prepared, Registry,
    RegistryError, SceneError, SceneRobot, Source,
};
use serde::Deserialize;

/// PD + gravity of the estimated model, its gains as parameters.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Gains {
    kp: f64,
    #[serde(default = "half")]
    kd: f64,
}

fn half() -> f64 {
    0.5
}

fn pd_law(name: &str) -> Registry {
    Registry::new()
        .with_law(name, |g: &Gains, at: &LawContext<'_, Robot, 2>| {
            let m = at.actuators();
            let kp = nalgebra::Matrix2::identity() * g.kp;
            let kd = nalgebra::DMatrix::identity(m, m) * g.kd;
            Ok(Controller::fixed(PdGravity::new(
                at.estimated().clone(),
                kp,
                kd,
            )?))
        })
        .unwrap()
}

fn tuned_with(law: &str, params: Option<&str>) -> Result<Prepared, SceneError> {
    let base = scene::open_as::<Robot, 2>(
        &Source::resolve("baseline_pd_gravity_tuned", Kind::Scene).unwrap(),
    )?;
    let mut s = base.scene().clone();
    s.controller = ControllerSpec::of(Law::from_name(law));
    s.controller.params = params.map(|p| LawParams(toml::from_str(p).unwrap()));
    Prepared::new(s)
}

#[test]
fn names_are_scene_words_not_built_in_and_unique() {
    let build = |_: &Gains, _: &scene::LawContext<'_>| -> Result<Controller, ControlError> {
        unreachable!()
    };
    for bad in ["", "PID", "2pid", "pid-gravity", "pid gravity"] {
        let e = Registry::new().with_law(bad, build).unwrap_err();
        assert_eq!(e, RegistryError::BadName(bad.to_string()));
    }
    let e = Registry::new().with_law("slotine_li", build).unwrap_err();
    assert_eq!(e, RegistryError::BuiltIn("slotine_li".into()));
    let e = Registry::new()
        .with_law("twice", build)
        .and_then(|r| r.with_law("twice", build))
        .unwrap_err();
    assert_eq!(e, RegistryError::Taken("twice".into()));
    // Installing is all or none: the clash leaves the other law out as well.
    pd_law("installed_once").install().unwrap();
    let clash = pd_law("installed_once")
        .with_law("left_out", build)
        .unwrap();
    assert_eq!(
        clash.install(),
        Err(RegistryError::Taken("installed_once".into()))
    );
    assert!(!scene::registered_laws().contains(&"left_out".to_string()));
}

#[test]
fn a_registered_law_reads_its_parameters_and_runs_like_the_built_in_one() {
    pd_law("pd_registered").install().unwrap();
    let registered = tuned_with("pd_registered", Some("kp = 400.0\nkd = 0.5")).unwrap();
    let built_in = scene::open_as::<Robot, 2>(
        &Source::resolve("baseline_pd_gravity_tuned", Kind::Scene).unwrap(),
    )
    .unwrap();
    assert_eq!(registered.law_name(), "pd_registered");
    // The built-in scene uses the true model's gravity; the estimate is exact here, so the
    // registered law (on the estimate) gives the same run to the bit.
    let a = registered.run(ModelKind::Analytic, 0.5).unwrap();
    let b = built_in.run(ModelKind::Analytic, 0.5).unwrap();
    assert!(a.stop.is_finished());
    let last = |t: &parallel_npd::runner::Trace| t.samples.last().unwrap().x;
    assert_eq!(last(&a.trace), last(&b.trace));
    // Defaults fill what the table leaves out.
    tuned_with("pd_registered", Some("kp = 400.0")).unwrap();
}

#[test]
fn parameter_errors_name_their_field_under_controller_params() {
    pd_law("pd_checked").install().unwrap();
    let err = |params: Option<&str>| tuned_with("pd_checked", params).unwrap_err().to_string();
    assert_eq!(
        err(Some("kp = \"x\"")),
        "`controller.params.kp`: expected a number, found the string \"x\""
    );
    assert!(err(None).starts_with("`controller.params`: missing field `kp`"));
    assert!(err(Some("kp = 1.0\nki = 2.0")).contains("unknown field `ki`"));
    // The law's own checks, at the field they name.
    assert_eq!(
        err(Some("kp = -1.0")),
        "`controller.params.kp`: must be positive definite"
    );
}

#[test]
fn an_unknown_law_is_named_with_the_laws_there_are() {
    pd_law("pd_listed").install().unwrap();
    let e = tuned_with("no_such_law", None).unwrap_err().to_string();
    assert!(
        e.starts_with("`controller.law`: `no_such_law` is not a law: expected one of neural_pd,")
    );
    assert!(e.contains("slotine_li") && e.contains("pd_listed"), "{e}");
    // Built-in laws take no `params`, registered ones no built-in gains.
    let mut s = tuned_with("pd_listed", Some("kp = 1.0"))
        .unwrap()
        .scene()
        .clone();
    s.controller.kd = Some(scene::Diagonal::Scalar(0.5));
    let e = Prepared::<Robot, 2>::new(s.clone())
        .unwrap_err()
        .to_string();
    assert_eq!(e, "`controller.kd`: the `pd_listed` law does not use it");
    s.controller.law = Law::ZeroTorque;
    s.controller.kd = None;
    let e = Prepared::<Robot, 2>::new(s).unwrap_err().to_string();
    assert_eq!(
        e,
        "`controller.params`: the `zero_torque` law does not use it"
    );
}

/// A joint-space spring written once for every kind of robot: `tau = -kq (theta - theta_d) -
/// kd theta'` at every actuated joint, as the built-in `joint_pd`.
struct Spring;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SpringParams {
    kq: f64,
    kd: f64,
}

impl GenericLaw for Spring {
    type Params = SpringParams;
    fn build<R: Mechanism<D>, const D: usize>(
        &self,
        p: &SpringParams,
        at: &LawContext<'_, R, D>,
    ) -> Result<Controller<D>, ControlError> {
        let m = at.actuators();
        let (kq, kd) = (
            DMatrix::identity(m, m) * p.kq,
            DMatrix::identity(m, m) * p.kd,
        );
        Ok(Controller::fixed(JointPd::new(
            at.estimated().clone(),
            kq,
            kd,
        )?))
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NoParams {}

fn install_kind_laws() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        Registry::new()
            .with_generic_law("my_spring", Spring)
            .and_then(|r| {
                r.with_law(
                    "my_point_idle",
                    |_: &NoParams, at: &LawContext<'_, Robot, 2>| {
                        Ok(Controller::fixed(ZeroTorque::new(at.actuators())))
                    },
                )
            })
            .and_then(|r| {
                r.with_law(
                    "my_platform_idle",
                    |_: &NoParams, at: &LawContext<'_, PlatformRobot, 3>| {
                        Ok(Controller::fixed(ZeroTorque::new(at.actuators())))
                    },
                )
            })
            .and_then(Registry::install)
            .unwrap();
    });
}

/// The shipped scene `name` with its controller replaced by `controller` (TOML lines).
fn with_controller<R: SceneRobot<D>, const D: usize>(
    name: &str,
    controller: &str,
) -> Result<Prepared<R, D>, SceneError> {
    let source = Source::resolve(name, Kind::Scene).unwrap();
    let text = source.read().unwrap();
    let start = text.find("[controller]").unwrap();
    let end = text[start..]
        .find("\n[s")
        .map_or(text.len(), |i| start + i + 1);
    let text = format!(
        "{}[controller]\n{controller}\n{}",
        &text[..start],
        &text[end..]
    );
    scene::parse_as::<R, D>(&text, "test.toml")
}

/// The generic law and the built-in joint PD with the same gains, 0.5 s on both models: the
/// same runs, to the bit.
fn generic_law_runs_as_built_in<R: SceneRobot<D>, const D: usize>(scene: &str) {
    let mine = with_controller::<R, D>(
        scene,
        "law = \"my_spring\"\nparams = { kq = 50.0, kd = 0.5 }",
    )
    .unwrap();
    let built_in =
        with_controller::<R, D>(scene, "law = \"joint_pd\"\nkq = 50.0\nkd = 0.5").unwrap();
    assert_eq!(mine.law_name(), "my_spring");
    for model in [ModelKind::Analytic, ModelKind::Engine] {
        let (a, b) = (
            mine.run(model, 0.5).unwrap(),
            built_in.run(model, 0.5).unwrap(),
        );
        assert!(a.stop.is_finished(), "{scene}");
        assert_eq!(
            a.trace.samples, b.trace.samples,
            "{scene} {model:?}: bit for bit"
        );
    }
}

#[test]
fn a_law_written_once_runs_on_every_kind_of_robot_as_the_built_in_law() {
    install_kind_laws();
    generic_law_runs_as_built_in::<Robot, 2>("paper");
    generic_law_runs_as_built_in::<PlatformRobot, 3>("three_rrr");
    generic_law_runs_as_built_in::<PlatformRobot, 3>("four_rrr");
}

/// Every error of a registered law's controller table on the scene `name`, with what it says.
fn refusals<R: SceneRobot<D>, const D: usize>(
    name: &str,
    other_kind: &str,
) -> Vec<(String, String)> {
    [
        (
            "law = \"my_spring\"\nparams = { kq = 50.0 }",
            "controller.params",
        ),
        (
            "law = \"my_spring\"\nparams = { kq = 50.0, kd = 0.5, ki = 1.0 }",
            "unknown field `ki`",
        ),
        (
            "law = \"my_spring\"\nparams = { kq = -50.0, kd = 0.5 }",
            "controller.params.kq",
        ),
        (other_kind, "is registered for other kinds of robot"),
        ("law = \"nobody_s_law\"", "`nobody_s_law` is not a law"),
        (
            "law = \"joint_pd\"\nkq = 50.0\nkd = 0.5\nparams = { kq = 1.0 }",
            "`controller.params`: the `joint_pd` law does not use it",
        ),
    ]
    .iter()
    .map(|(controller, says)| {
        let e = with_controller::<R, D>(name, controller)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        (e, says.to_string())
    })
    .collect()
}

#[test]
fn bad_parameters_and_the_wrong_kind_of_robot_are_refused_naming_the_field() {
    install_kind_laws();
    let point = refusals::<Robot, 2>("paper", "law = \"my_platform_idle\"");
    let platform = refusals::<PlatformRobot, 3>("three_rrr", "law = \"my_point_idle\"");
    for (e, says) in point.iter().chain(&platform) {
        assert!(e.contains(says.as_str()), "{says}: {e}");
    }
    assert!(point[3].0.contains("not point robots"), "{}", point[3].0);
    assert!(
        platform[3].0.contains("not platform robots"),
        "{}",
        platform[3].0
    );
}

#[test]
fn zero_torque_lets_every_kind_fall() {
    install_kind_laws();
    let fall = |x: &[f64], tau: &[f64]| {
        assert!(tau.iter().all(|t| *t == 0.0));
        x[1]
    };
    let point = with_controller::<Robot, 2>("paper", "law = \"my_point_idle\"").unwrap();
    let platform =
        with_controller::<PlatformRobot, 3>("three_rrr", "law = \"my_platform_idle\"").unwrap();
    for model in [ModelKind::Analytic, ModelKind::Engine] {
        let p = point.run(model, 0.1).unwrap().trace;
        let q = platform.run(model, 0.1).unwrap().trace;
        let (p0, p1) = (p.samples[0].x[1], p.samples.last().unwrap());
        let (q0, q1) = (q.samples[0].x[1], q.samples.last().unwrap());
        // Falling under gravity: both have dropped within 0.1 s.
        assert!(
            fall(p1.x.as_slice(), &p1.tau) < p0 - 1e-3,
            "{model:?} point"
        );
        assert!(
            fall(q1.x.as_slice(), &q1.tau) < q0 - 1e-3,
            "{model:?} platform"
        );
    }
}
