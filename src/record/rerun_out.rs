//! Rerun recording of a run on the `sim_time` timeline.
//!
//! Entity paths (`{model}` is `engine` or `analytic`; with both, the analytic robot is the ghost):
//! - `world/{model}/links`: the links as line strips, `world/{model}/joints`: bases, elbows and
//!   the end effector as points, `world/{model}/path`: the end-effector path so far (updated
//!   about 200 times per run);
//! - `world/target`: the set point;
//! - `plots/error/{model}/{x,y,norm}`, `plots/velocity/{model}/{x,y}`,
//!   `plots/torque/{model}/tau_{i}`, `plots/weights_norm/{model}`,
//!   `plots/lyapunov/{model}/{kinetic,potential,cross,weights}` (the terms of eq. 22),
//!   `plots/cond_s/{model}`, and `plots/loop_gap/engine` (the analytic model has no loops).

use super::{RecordError, failed};
use crate::robot::{Configuration, Robot};
use crate::runner::{ModelKind, Sample, Trace};
use nalgebra::Vector2;

/// Entity path prefixes every recording has (for docs and tests).
pub const ENTITY_PATHS: [&str; 4] = [
    "world/target",
    "plots/error",
    "plots/torque",
    "plots/cond_s",
];

/// Where a recording goes.
#[derive(Debug, Clone)]
pub enum RecordingTarget {
    /// An `.rrd` file.
    File(std::path::PathBuf),
    /// Start the viewer.
    Spawn,
    /// A running viewer at this gRPC address (e.g. `rerun+http://127.0.0.1:9876/proxy`).
    Connect(String),
}

/// Checks, before a run, that something listens at a viewer's gRPC address
/// (`rerun+http://HOST:PORT/proxy`): a TCP connection within one second, or an error naming the
/// address and the reason.
pub fn probe_viewer_address(addr: &str) -> Result<(), RecordError> {
    let bad = |reason: String| RecordError {
        what: "viewer".to_string(),
        reason,
    };
    let rest = addr.split_once("://").map_or(addr, |(_, rest)| rest);
    let host_port = rest.split('/').next().unwrap_or_default();
    let sockets: Vec<std::net::SocketAddr> = std::net::ToSocketAddrs::to_socket_addrs(host_port)
        .map_err(|e| bad(format!("`{addr}` is not a HOST:PORT viewer address ({e})")))?
        .collect();
    let timeout = std::time::Duration::from_secs(1);
    let mut last = String::from("no address");
    for s in &sockets {
        match std::net::TcpStream::connect_timeout(s, timeout) {
            Ok(_) => return Ok(()),
            Err(e) => last = e.to_string(),
        }
    }
    Err(bad(format!(
        "nothing is listening at {addr} ({last}); start a viewer first (`rerun`) or drop --connect"
    )))
}

/// Records the traces (robot geometry from `robot`).
pub fn record_rerun(
    target: &RecordingTarget,
    robot: &Robot,
    traces: &[Trace],
) -> Result<(), RecordError> {
    let builder = rerun::RecordingStreamBuilder::new("parallel_npd");
    let rec = match target {
        RecordingTarget::File(p) => builder.save(p).map_err(failed(&p.display().to_string())),
        RecordingTarget::Spawn => builder.spawn().map_err(failed("the viewer")),
        RecordingTarget::Connect(addr) => builder
            .connect_grpc_opts(addr.clone())
            .map_err(failed(addr)),
    }?;
    let err = failed("the recording");
    log_traces(&rec, robot, traces).map_err(&err)?;
    rec.flush_blocking().map_err(failed("the recording"))?;
    Ok(())
}

type Logged = Result<(), rerun::RecordingStreamError>;

fn log_traces(rec: &rerun::RecordingStream, robot: &Robot, traces: &[Trace]) -> Logged {
    for (ti, tr) in traces.iter().enumerate() {
        let model = tr.model.as_str();
        let ghost = traces.len() > 1 && tr.model == ModelKind::Analytic;
        let colour = if ghost {
            rerun::Color::from_unmultiplied_rgba(150, 150, 150, 120)
        } else {
            rerun::Color::from_rgb(40, 110, 220)
        };
        let mut path: Vec<[f32; 2]> = Vec::new();
        // The path so far is re-logged whole; about 200 updates keep long runs linear in size.
        let stride = (tr.samples.len() / 200).max(1);
        let last = tr.samples.len().saturating_sub(1);
        for (k, s) in tr.samples.iter().enumerate() {
            rec.set_duration_secs("sim_time", s.t);
            log_robot(rec, model, robot, s, colour)?;
            path.push([s.x[0] as f32, s.x[1] as f32]);
            if k % stride == 0 || k == last {
                rec.log(
                    format!("world/{model}/path"),
                    &rerun::LineStrips2D::new([path.clone()])
                        .with_colors([colour])
                        .with_radii([0.001]),
                )?;
            }
            if ti == 0 {
                rec.log(
                    "world/target",
                    &rerun::Points2D::new([[s.x_d[0] as f32, s.x_d[1] as f32]])
                        .with_colors([rerun::Color::from_rgb(220, 40, 40)])
                        .with_radii([0.006]),
                )?;
            }
            log_scalars(rec, model, s)?;
        }
    }
    Ok(())
}

/// The links (line strips) and joints (points) of one sample, from its joint angles.
fn log_robot(
    rec: &rerun::RecordingStream,
    model: &str,
    robot: &Robot,
    s: &Sample,
    colour: rerun::Color,
) -> Logged {
    let Ok(q) = Configuration::from_slice(&s.q) else {
        return Ok(());
    };
    let f = |v: Vector2<f64>| [v[0] as f32, v[1] as f32];
    let mut strips = Vec::new();
    let mut joints = Vec::new();
    for (i, br) in robot.branches.iter().enumerate() {
        let a = br.base_point();
        let e = br.elbow_point(q.theta(i));
        let p = br.tip(q.theta(i), q.phi(i));
        strips.push(vec![f(a), f(e), f(p)]);
        joints.extend([f(a), f(e)]);
    }
    joints.push([s.x[0] as f32, s.x[1] as f32]);
    rec.log(
        format!("world/{model}/links"),
        &rerun::LineStrips2D::new(strips)
            .with_colors([colour])
            .with_radii([0.003]),
    )?;
    rec.log(
        format!("world/{model}/joints"),
        &rerun::Points2D::new(joints)
            .with_colors([colour])
            .with_radii([0.005]),
    )
}

/// The time series of one sample under `plots/`.
fn log_scalars(rec: &rerun::RecordingStream, model: &str, s: &Sample) -> Logged {
    let (ex, ey) = (s.x_d[0] - s.x[0], s.x_d[1] - s.x[1]);
    let mut series = vec![
        (format!("error/{model}/x"), ex),
        (format!("error/{model}/y"), ey),
        (format!("error/{model}/norm"), ex.hypot(ey)),
        (format!("velocity/{model}/x"), s.xdot[0]),
        (format!("velocity/{model}/y"), s.xdot[1]),
        (format!("weights_norm/{model}"), s.weights_norm()),
        (format!("cond_s/{model}"), s.cond_s),
    ];
    for (i, t) in s.tau.iter().enumerate() {
        series.push((format!("torque/{model}/tau_{}", i + 1), *t));
    }
    if let Some(gap) = s.loop_gap {
        series.push((format!("loop_gap/{model}"), gap));
    }
    if let Some(l) = s.lyapunov {
        for (term, v) in [
            ("kinetic", l.kinetic),
            ("potential", l.potential),
            ("cross", l.cross),
            ("weights", l.weights),
        ] {
            series.push((format!("lyapunov/{model}/{term}"), v));
        }
    }
    for (name, v) in series {
        rec.log(format!("plots/{name}"), &rerun::Scalars::single(v))?;
    }
    Ok(())
}
