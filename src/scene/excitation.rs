//! An excitation trajectory as a scene (feature `calibrate`): the base scene's robot and law
//! follow the designed Fourier series from its own state at t = 0, logged at every step, so
//! that `run --csv` gives the log `identify dynamics` reads.

use super::spec::{InitialSpec, PathKind, PathSpec, Scene, TargetSpec};
use super::{SceneError, SceneRobot};
use crate::calibrate::{Excitation, ExcitationDesign, ExcitationLimits, design_excitation};
use nalgebra::SVector;

/// What `parallel-npd excite` is asked for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExciteOptions {
    /// The series and its search.
    pub design: ExcitationDesign,
    /// Half-widths of the region around X(t0): m, m (and rad); default 0.03, 0.03 (and 0.3).
    pub region: Option<Vec<f64>>,
    /// Least distance from a singularity, in [0, 1) (default 0.1).
    pub margin: Option<f64>,
    /// Peak actuator torque on the nominal model, N m (default: the scene's smallest
    /// `torque_limit`, else none).
    pub torque_limit: Option<f64>,
    /// How long the scene runs, s (default: the base scene's duration).
    pub duration: Option<f64>,
}

impl<R: SceneRobot<D>, const D: usize> super::Prepared<R, D> {
    /// The excitation trajectory of the scene's estimate (the model an identification starts
    /// from) about X(t0), and the scene that follows it; the search ends early once `stop`
    /// returns true.
    pub fn excite(
        &self,
        o: &ExciteOptions,
        stop: &dyn Fn() -> bool,
    ) -> Result<(Excitation<D>, Scene), SceneError> {
        let limits = ExcitationLimits {
            centre: self.x0(),
            half_width: half_widths::<D>(o.region.as_deref())?,
            margin: o.margin.unwrap_or(0.1),
            torque_limit: o.torque_limit.unwrap_or_else(|| self.scene_torque_limit()),
        };
        let e = design_excitation(self.estimated(), &limits, &o.design, stop)
            .map_err(|e| super::build::field("excite", e.to_string()))?;
        let scene = excitation_scene::<R, D>(self.scene(), &e, o.duration)?;
        Ok((e, scene))
    }

    /// The smallest of the scene's `[controller] torque_limit`, N m (infinite: none).
    fn scene_torque_limit(&self) -> f64 {
        use super::spec::Diagonal;
        match &self.scene().controller.torque_limit {
            Some(Diagonal::Scalar(v)) => *v,
            Some(Diagonal::Entries(v)) => v.iter().copied().fold(f64::INFINITY, f64::min),
            None => f64::INFINITY,
        }
    }
}

/// `base` following `e` from the series' own state at t = 0, every step recorded, a CSV log.
fn excitation_scene<R: SceneRobot<D>, const D: usize>(
    base: &Scene,
    e: &Excitation<D>,
    duration: Option<f64>,
) -> Result<Scene, SceneError> {
    let path = e
        .trajectory()
        .map_err(|err| super::build::field("excite", err.to_string()))?;
    let start = path.reference(0.0);
    let list = |v: &SVector<f64, D>| v.iter().copied().collect::<Vec<f64>>();
    let mut scene = base.clone();
    scene.description = format!(
        "Excitation trajectory for dynamic identification: {} harmonics, period {} s, \
         condition {:.1}, peak torque {:.3} N m on the nominal model (parallel-npd excite)",
        e.sine.len(),
        e.period,
        e.condition,
        e.peak_torque
    );
    scene.initial = InitialSpec {
        x: list(&start.x),
        xdot: Some(list(&start.xdot)),
    };
    scene.target = TargetSpec {
        path: Some(PathSpec {
            offset: Some(list(&e.offset)),
            sine: Some(e.sine.iter().map(list).collect()),
            cosine: Some(e.cosine.iter().map(list).collect()),
            period: Some(e.period),
            ..PathSpec::of_kind(PathKind::Fourier)
        }),
        ..TargetSpec::default()
    };
    scene.simulation.record_every = Some(1);
    if let Some(d) = duration {
        scene.simulation.duration = d;
    }
    if scene.outputs.csv.is_none() {
        scene.outputs.csv = Some("out/{scene}.csv".into());
    }
    // Refused here, not when the user runs it: a duration the scene cannot take, say.
    super::Prepared::<R, D>::new(scene.clone())?;
    Ok(scene)
}

/// The region's half-widths, checked against the task's dimension.
fn half_widths<const D: usize>(given: Option<&[f64]>) -> Result<SVector<f64, D>, SceneError> {
    let default = [0.03, 0.03, 0.3];
    let values: Vec<f64> = given.map_or_else(|| default[..D].to_vec(), <[f64]>::to_vec);
    if values.len() != D || values.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        let units = if D > 2 { "m, m, rad" } else { "m, m" };
        return Err(super::build::field(
            "region",
            format!("expected {D} finite half-widths > 0 ({units}), got {values:?}"),
        ));
    }
    Ok(SVector::from_column_slice(&values))
}
