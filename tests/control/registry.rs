//! Laws registered by name: what names are accepted, how a registered law's parameters are
//! read (errors with their field paths), and that such a law runs like a built-in one.

use parallel_npd::prelude::*;
use parallel_npd::control::{ControlError, Controller, PdGravity};
use parallel_npd::runner::ModelKind;
use parallel_npd::scene::{
    self, ControllerSpec, Kind, Law, LawParams, Prepared, Registry, RegistryError, SceneError,
    Source,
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
        .with_law(name, |g: &Gains, at| {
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
    let base = scene::open(&Source::resolve("baseline_pd_gravity_tuned", Kind::Scene).unwrap())?;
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
    let built_in =
        scene::open(&Source::resolve("baseline_pd_gravity_tuned", Kind::Scene).unwrap()).unwrap();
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
    let e = Prepared::new(s.clone()).unwrap_err().to_string();
    assert_eq!(e, "`controller.kd`: the `pd_listed` law does not use it");
    s.controller.law = Law::ZeroTorque;
    s.controller.kd = None;
    let e = Prepared::new(s).unwrap_err().to_string();
    assert_eq!(
        e,
        "`controller.params`: the `zero_torque` law does not use it"
    );
}
