//! Outputs of platform-robot runs: a CSV of every recorded sample (feature `record`) and a
//! rerun recording (feature `rerun`) that draws the branches, the platform as a polygon
//! through its attachment points with an arrow along its x axis, the target pose, and plots
//! the position error, the orientation and its reference, the torques, the loop gap and the
//! weights' norm, on the `sim_time` timeline.

use super::RecordError;
use crate::runner::{ModelKind, PlatformRun, PlatformSample};

/// The CSV columns after `model,t`: pose, twist, error, then `tau_1..tau_k`, `loop_gap`,
/// `state_norm`.
const COLUMNS: [&str; 9] = ["x", "y", "psi", "vx", "vy", "omega", "ex", "ey", "epsi"];

/// Writes every `every`-th sample of each run (and each run's last) to `path` as CSV:
/// `model,t,x,y,psi,vx,vy,omega,ex,ey,epsi,tau_1..tau_k,loop_gap,state_norm` (m, rad, s, N m).
#[cfg(feature = "record")]
pub fn write_platform_csv(
    path: &std::path::Path,
    runs: &[(ModelKind, &PlatformRun)],
    every: usize,
) -> Result<(), RecordError> {
    let name = path.display().to_string();
    let csv_error = super::failed(super::OutputKind::Csv, &name);
    let k = runs
        .iter()
        .find_map(|(_, r)| r.samples.first())
        .map_or(0, |s| s.tau.len());
    let mut w = csv::Writer::from_path(path).map_err(&csv_error)?;
    let mut header: Vec<String> = ["model", "t"].iter().map(|s| s.to_string()).collect();
    header.extend(COLUMNS.iter().map(|s| s.to_string()));
    header.extend((1..=k).map(|i| format!("tau_{i}")));
    header.extend(["loop_gap".to_string(), "state_norm".to_string()]);
    w.write_record(&header).map_err(&csv_error)?;
    for (model, run) in runs {
        for s in thinned(&run.samples, every) {
            w.write_record(row(*model, s)).map_err(&csv_error)?;
        }
    }
    w.flush().map_err(super::io_failed(&name))
}

#[cfg(feature = "record")]
fn row(model: ModelKind, s: &PlatformSample) -> Vec<String> {
    let e = s.x_desired - s.x;
    let mut values = vec![s.t, s.x[0], s.x[1], s.x[2], s.xdot[0], s.xdot[1], s.xdot[2]];
    values.extend([e[0], e[1], e[2]]);
    values.extend(&s.tau);
    values.extend([s.loop_gap, s.state_norm]);
    std::iter::once(model.as_str().to_string())
        .chain(values.iter().map(|v| match v.is_finite() {
            true => v.to_string(),
            false => String::new(),
        }))
        .collect()
}

/// Every `every`-th sample and the last.
fn thinned(samples: &[PlatformSample], every: usize) -> impl Iterator<Item = &PlatformSample> {
    let every = every.max(1);
    let last = samples.len().saturating_sub(1);
    samples
        .iter()
        .enumerate()
        .filter(move |(i, _)| i % every == 0 || *i == last)
        .map(|(_, s)| s)
}

#[cfg(feature = "rerun")]
pub use recording::{platform_layout, record_platform};

#[cfg(feature = "rerun")]
mod recording {
    use super::{RecordError, thinned};
    use crate::record::rerun_out::{colour, screen, time_panel};
    use crate::record::{OutputKind, RecordingTarget, failed};
    use crate::robot::{PlatformPose, PlatformRobot};
    use crate::runner::{ModelKind, PlatformRun, PlatformSample};
    use nalgebra::Vector2;

    type Logged = Result<(), rerun::RecordingStreamError>;

    /// The layout of a platform recording: the robot large on the left; on the right the
    /// position error, the orientation with its reference, the torques, and a row of the
    /// engine's loop gap and the weights' norm.
    pub fn platform_layout() -> rerun::blueprint::Blueprint {
        use rerun::blueprint::components::PanelState;
        use rerun::blueprint::{
            Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView, TimeSeriesView,
            Vertical,
        };
        let series = |name: &str, origin: &str| TimeSeriesView::new(name).with_origin(origin);
        let small = Horizontal::new([
            series("engine loop gap (m)", "plots/loop_gap").into(),
            series("weights |V-hat|", "plots/weights_norm").into(),
        ]);
        let right = Vertical::new([
            series("position error (m), every model", "plots/error").into(),
            series("orientation psi and psi_d (rad)", "plots/orientation").into(),
            series("torques tau (N m)", "plots/torque").into(),
            small.into(),
        ])
        .with_row_shares([0.28, 0.28, 0.26, 0.18]);
        let robot = Spatial2DView::new("platform robot (engine solid, analytic ghost), target red")
            .with_origin("world");
        Blueprint::new(
            Horizontal::new([robot.into(), right.into()]).with_column_shares([0.45, 0.55]),
        )
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(time_panel())
    }

    /// Records `runs` of `robot` to `target`: every `every`-th sample, the engine solid and
    /// the analytic model as a ghost.
    pub fn record_platform(
        target: &RecordingTarget,
        robot: &PlatformRobot,
        runs: &[(ModelKind, &PlatformRun)],
        every: usize,
    ) -> Result<(), RecordError> {
        let rec = open(target)?;
        let err = failed(OutputKind::Recording, "the recording");
        for (model, run) in runs {
            let ghost = *model != ModelKind::Engine && runs.len() > 1;
            let mut path: Vec<[f32; 2]> = Vec::new();
            let mut last_target: Option<PlatformPose> = None;
            for s in thinned(&run.samples, every) {
                rec.set_duration_secs("sim_time", s.t);
                path.push(screen(s.x[0], s.x[1]));
                log_sample(&rec, robot, model.as_str(), s, ghost, &path).map_err(&err)?;
                if last_target != Some(s.x_desired) && *model == runs[0].0 {
                    log_target(&rec, robot, &s.x_desired).map_err(&err)?;
                    last_target = Some(s.x_desired);
                }
            }
            if let Some(f) = &run.fault {
                rec.log(
                    "events",
                    &rerun::TextLog::new(format!("{}: {f}", model.as_str()))
                        .with_level(rerun::TextLogLevel::WARN),
                )
                .map_err(&err)?;
            }
        }
        rec.flush_blocking()
            .map_err(failed(OutputKind::Recording, "the recording"))
    }

    fn open(target: &RecordingTarget) -> Result<rerun::RecordingStream, RecordError> {
        let builder = rerun::RecordingStreamBuilder::new("parallel_npd");
        let rec = match target {
            RecordingTarget::File(p) => builder
                .save(p)
                .map_err(failed(OutputKind::Recording, &p.display().to_string())),
            RecordingTarget::Spawn => builder
                .spawn()
                .map_err(failed(OutputKind::Recording, "the viewer")),
            RecordingTarget::Connect(addr) => builder
                .connect_grpc_opts(addr.clone())
                .map_err(failed(OutputKind::Recording, addr)),
            #[cfg(feature = "web_viewer")]
            RecordingTarget::ServeWeb => Err(RecordError::new(
                OutputKind::Recording,
                "the web viewer",
                "not offered for platform scenes: save a recording (--rrd) instead",
            )),
        }?;
        let blueprint = rerun::blueprint::BlueprintOpts {
            blueprint: platform_layout(),
            activation: rerun::blueprint::BlueprintActivation::default(),
        };
        rec.send_blueprint_opts(&blueprint)
            .map_err(failed(OutputKind::Recording, "the recording's layout"))?;
        Ok(rec)
    }

    /// The platform's outline at pose `x`: its attachment points in order, closed.
    fn outline(robot: &PlatformRobot, x: &PlatformPose) -> Vec<[f32; 2]> {
        let mut pts: Vec<[f32; 2]> = (0..robot.k())
            .map(|i| {
                let p = robot.attachment_point(i, x);
                screen(p[0], p[1])
            })
            .collect();
        if let Some(first) = pts.first().copied() {
            pts.push(first);
        }
        pts
    }

    fn log_sample(
        rec: &rerun::RecordingStream,
        robot: &PlatformRobot,
        model: &str,
        s: &PlatformSample,
        ghost: bool,
        path: &[[f32; 2]],
    ) -> Logged {
        let c = colour(ghost);
        let (width, order) = if ghost { (0.008, 10.0) } else { (0.003, 20.0) };
        let mut strips = Vec::new();
        let mut joints = Vec::new();
        for (i, br) in robot.branches().iter().enumerate() {
            let (theta, phi) = (s.q.theta(i), s.q.phi(i));
            let f = |v: Vector2<f64>| screen(v[0], v[1]);
            let (a, e, p) = (
                br.links.base_point(),
                br.links.elbow_point(theta),
                br.links.tip(theta, phi),
            );
            strips.push(vec![f(a), f(e), f(p)]);
            joints.extend([f(a), f(e), f(p)]);
        }
        strips.push(outline(robot, &s.x));
        rec.log(
            format!("world/{model}/robot"),
            &rerun::LineStrips2D::new(strips)
                .with_colors([c])
                .with_radii([width])
                .with_draw_order(order),
        )?;
        rec.log(
            format!("world/{model}/joints"),
            &rerun::Points2D::new(joints)
                .with_colors([c])
                .with_radii([width + 0.002])
                .with_draw_order(order + 1.0),
        )?;
        let l = robot.characteristic_length() as f32;
        let (sn, cs) = (s.x[2] as f32).sin_cos();
        rec.log(
            format!("world/{model}/heading"),
            &rerun::Arrows2D::from_vectors([[l * cs, -l * sn]])
                .with_origins([screen(s.x[0], s.x[1])])
                .with_colors([c])
                .with_radii([0.0012])
                .with_draw_order(order + 2.0),
        )?;
        rec.log(
            format!("world/{model}/path"),
            &rerun::LineStrips2D::new([path.to_vec()])
                .with_colors([c])
                .with_radii([0.0008]),
        )?;
        log_scalars(rec, model, s)
    }

    fn log_target(rec: &rerun::RecordingStream, robot: &PlatformRobot, x: &PlatformPose) -> Logged {
        let red = rerun::Color::from_rgb(220, 40, 40);
        rec.log(
            "world/target",
            &rerun::LineStrips2D::new([outline(robot, x)])
                .with_colors([red])
                .with_radii([0.0008])
                .with_draw_order(30.0),
        )
    }

    fn log_scalars(rec: &rerun::RecordingStream, model: &str, s: &PlatformSample) -> Logged {
        let e = s.x_desired - s.x;
        let mut series = vec![
            (format!("error/{model}/x"), e[0]),
            (format!("error/{model}/y"), e[1]),
            (format!("error/{model}/norm"), e[0].hypot(e[1])),
            (format!("orientation/{model}/psi"), s.x[2]),
            (format!("orientation/{model}/psi_error"), e[2]),
            ("orientation/psi_d".to_string(), s.x_desired[2]),
            (format!("weights_norm/{model}"), s.state_norm),
        ];
        for (i, t) in s.tau.iter().enumerate() {
            series.push((format!("torque/{model}/tau_{}", i + 1), *t));
        }
        if model == ModelKind::Engine.as_str() {
            series.push((format!("loop_gap/{model}"), s.loop_gap));
        }
        for (name, v) in series {
            rec.log(format!("plots/{name}"), &rerun::Scalars::single(v))?;
        }
        Ok(())
    }
}
