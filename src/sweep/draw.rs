//! One sample: its values drawn from its own random stream and applied to the base scene, the
//! draw redrawn from the same stream until every law's scene is valid. The draws change the
//! scene as written (the robot written out as branches, a platform's platform and attachment
//! points), so they are the same for every kind of robot.

use super::SweepError;
use super::params::{Gain, Param, Vary};
use super::plan::SweepPlan;
use crate::robot::{PlatformRobot, Robot, RobotKind};
use crate::scene::{
    AnyScene, BranchSpec, ControllerSpec, Diagonal, EstimateSpec, RobotSpec, Scene, SceneError,
    SceneRobot, kind_of,
};
use nalgebra::{Rotation2, SVector, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Draws tried for one sample before the sweep gives up on it.
pub const MAX_TRIES: u32 = 1000;

/// A valid draw: the values, and one prepared scene per law.
#[derive(Debug, Clone)]
pub struct Draw {
    /// The sample id.
    pub id: u64,
    /// One value per swept parameter.
    pub values: Vec<f64>,
    /// Draws rejected before this one.
    pub rejected: u32,
    /// The reason of each rejected draw, blamed on a parameter.
    pub rejections: Vec<Rejection>,
    /// One scene per law, in the plan's order.
    pub scenes: Vec<AnyScene>,
}

/// Why a draw was rejected, and the swept parameter responsible.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// The parameter's name (or `the base scene`).
    pub param: String,
    /// The reason, with the field.
    pub reason: String,
}

/// The random stream of sample `id`: independent of threads and shards.
fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}

fn sign(rng: &mut ChaCha8Rng) -> f64 {
    if rng.random::<bool>() { 1.0 } else { -1.0 }
}

fn direction(rng: &mut ChaCha8Rng) -> Vector2<f64> {
    let a = rng.random::<f64>() * std::f64::consts::TAU;
    Vector2::new(a.cos(), a.sin())
}

impl SweepPlan {
    /// Draws sample `id`: its values and scenes, redrawn until valid (at most [`MAX_TRIES`]).
    pub fn draw(&self, id: u64) -> Result<Draw, SweepError> {
        let mut rng = stream(self.seed, id);
        let grid = self.grid_values(id);
        let mut rejections = Vec::new();
        for _ in 0..MAX_TRIES {
            let values: Vec<f64> = self
                .vary
                .iter()
                .zip(&grid)
                .map(|(v, g)| g.or_else(|| v.dist.draw(&mut rng)).unwrap_or(f64::NAN))
                .collect();
            let before = rng.clone();
            match self.scenes_for(&values, &mut rng, None) {
                Ok(scenes) => {
                    return Ok(Draw {
                        id,
                        values,
                        rejected: rejections.len() as u32,
                        rejections,
                        scenes,
                    });
                }
                Err(mut r) => {
                    if let Some(k) = self.culprit(&values, &before, &r) {
                        r.param = self.vary[k].name.clone();
                    }
                    rejections.push(r);
                }
            }
        }
        let last = rejections.last().cloned().unwrap_or(Rejection {
            param: "the base scene".into(),
            reason: "no draw".into(),
        });
        Err(SweepError::Rejected {
            rejected: rejections.len() as u64,
            draws: rejections.len() as u64,
            param: last.param,
            reason: format!("sample {id}: {}", last.reason),
        })
    }

    /// When several swept parameters share the failing section, the one whose value alone
    /// (left at the base scene's) makes the draw valid.
    fn culprit(&self, values: &[f64], rng: &ChaCha8Rng, r: &Rejection) -> Option<usize> {
        let section = |k: usize| self.vary[k].param.section();
        let blamed = self.vary.iter().position(|v| v.name == r.param)?;
        let candidates: Vec<usize> = (0..self.vary.len())
            .filter(|k| section(*k) == section(blamed))
            .collect();
        if candidates.len() < 2 {
            return None;
        }
        candidates
            .into_iter()
            .find(|k| self.scenes_for(values, &mut rng.clone(), Some(*k)).is_ok())
    }

    /// The scenes of one draw (with parameter `skip` left at the base scene's value), or why
    /// it is rejected.
    fn scenes_for(
        &self,
        values: &[f64],
        rng: &mut ChaCha8Rng,
        skip: Option<usize>,
    ) -> Result<Vec<AnyScene>, Rejection> {
        let kept = |k: usize| Some(k) != skip;
        let mut scene = self.base.scene().clone();
        scene.outputs = Default::default();
        let mut laws: Vec<ControllerSpec> = self.laws.iter().map(|(_, c)| c.clone()).collect();
        let (truth, estimated) = self.robots_for(values, rng, &kept);
        if self
            .vary
            .iter()
            .any(|v| matches!(v.param.section(), "robot" | "estimate"))
        {
            write_robots(&mut scene, &truth, &estimated);
        }
        for (k, (v, value)) in self.vary.iter().zip(values).enumerate() {
            if kept(k) {
                apply_point_or_setting(&mut scene, &mut laws, (v, *value), rng);
            }
        }
        self.check_margin(&scene)?;
        laws.into_iter()
            .map(|controller| {
                let mut s = scene.clone();
                s.controller = controller;
                AnyScene::new(s).map_err(|e| self.blame(e))
            })
            .collect()
    }

    /// The drawn true robot and estimate. The estimate follows the truth with the base scene's
    /// kinematic errors, keeps the base scene's (nominal) dynamics, and then takes its own
    /// swept errors.
    fn robots_for(
        &self,
        values: &[f64],
        rng: &mut ChaCha8Rng,
        kept: &dyn Fn(usize) -> bool,
    ) -> (RobotSpec, RobotSpec) {
        let (nominal, estimated) = crate::for_any_scene!(&self.base, p => {
            (p.robot().write_out(), p.estimated().write_out())
        });
        let mut truth = nominal.clone();
        for (k, (v, value)) in self.vary.iter().zip(values).enumerate() {
            // A skipped parameter still draws its signs, so that the others keep theirs.
            match (kept(k), v.param.neutral()) {
                (true, _) => perturb_truth(&mut truth, v, *value, rng),
                (false, Some(n)) => perturb_truth(&mut truth, v, n, rng),
                (false, None) => {}
            }
        }
        let mut est = estimated;
        let branches = |r: &RobotSpec| r.branches.clone().unwrap_or_default();
        let (truth_branches, nominal_branches) = (branches(&truth), branches(&nominal));
        for ((e, t), n) in est
            .branches
            .iter_mut()
            .flatten()
            .zip(&truth_branches)
            .zip(&nominal_branches)
        {
            let (ratio_a, ratio_b) = (e.a / n.a, e.b / n.b);
            let (com_a, com_b) = (e.a_c / e.a, e.b_c / e.b);
            e.a = t.a * ratio_a;
            e.b = t.b * ratio_b;
            e.a_c = e.a * com_a;
            e.b_c = e.b * com_b;
            e.base = [
                t.base[0] + e.base[0] - n.base[0],
                t.base[1] + e.base[1] - n.base[1],
            ];
            if let (Some(ea), Some(ta), Some(na)) = (e.attach, t.attach, n.attach) {
                e.attach = Some([ta[0] + ea[0] - na[0], ta[1] + ea[1] - na[1]]);
            }
        }
        let est_branches = est.branches.get_or_insert_with(Vec::new);
        for (k, (v, value)) in self.vary.iter().zip(values).enumerate() {
            let value = if kept(k) { *value } else { 0.0 };
            match v.param {
                Param::EstimateLengths => scale_lengths(est_branches, value, v.per_link, rng),
                Param::EstimateLengthsAbsolute => {
                    offset_lengths(est_branches, value, v.per_link, rng)
                }
                Param::EstimateBases => move_bases(est_branches, value, v.per_link, rng),
                Param::EstimateAttach => move_attach(est_branches, value, v.per_link, rng),
                _ => {}
            }
        }
        (truth, est)
    }

    /// X(t0) and the static target inside the singularity margin of the true robot.
    fn check_margin(&self, scene: &Scene) -> Result<(), Rejection> {
        let result = match kind_of(&scene.robot) {
            Ok(RobotKind::Platform) => margin_check::<PlatformRobot, 3>(scene, &self.file.margin),
            Ok(_) => margin_check::<Robot, 2>(scene, &self.file.margin),
            // An invalid robot is rejected by the scene's own checks, with its field named.
            Err(_) => Ok(()),
        };
        result.map_err(|e| self.blame(e))
    }

    /// The swept parameter a scene error is blamed on: the first one of the failing section,
    /// else the first one that changes the robot (which moves what is reachable).
    fn blame(&self, e: SceneError) -> Rejection {
        let section = match &e {
            SceneError::Field { path, .. } => path.split('.').next().unwrap_or("").to_string(),
            _ => String::new(),
        };
        let param = self
            .vary
            .iter()
            .find(|v| v.param.section() == section)
            .or_else(|| {
                self.vary
                    .iter()
                    .find(|v| matches!(v.param.section(), "robot" | "estimate"))
            })
            .map_or("the base scene".to_string(), |v| v.name.clone());
        Rejection {
            param,
            reason: e.to_string(),
        }
    }
}

/// X(t0) and a static target of `scene` inside `margin` of its true robot (of kind `R`).
fn margin_check<R: SceneRobot<D>, const D: usize>(
    scene: &Scene,
    margin: &super::Margin,
) -> Result<(), SceneError> {
    let Ok(truth) = R::from_spec(&scene.robot) else {
        return Ok(());
    };
    let points = [
        ("initial.x", Some(&scene.initial.x)),
        ("target.x", scene.target.x.as_ref()),
    ];
    for (path, x) in points {
        let Some(x) = x.filter(|x| x.len() == D) else {
            continue; // The scene names a point of the wrong size.
        };
        let x = SVector::<f64, D>::from_column_slice(x);
        let Ok(q) = truth.ik(&x) else {
            continue; // The scene's checks name the unreachable point.
        };
        let m = truth.singularity_at(&q, &x);
        if m.cond_s > margin.max_cond_s || m.min_abs_sin_phi < margin.min_sin_phi {
            return Err(SceneError::Field {
                path: path.into(),
                reason: format!(
                    "inside the singularity margin: cond(S) = {:.3e}, min |sin phi| = {:.3e}",
                    m.cond_s, m.min_abs_sin_phi
                ),
            });
        }
    }
    Ok(())
}

fn perturb_truth(truth: &mut RobotSpec, v: &Vary, value: f64, rng: &mut ChaCha8Rng) {
    let factor = |rng: &mut ChaCha8Rng| {
        if v.per_link {
            value.powf(sign(rng))
        } else {
            value
        }
    };
    let branches = truth.branches.get_or_insert_with(Vec::new);
    match v.param {
        Param::RobotLengths => scale_lengths(branches, value, v.per_link, rng),
        Param::RobotBases => move_bases(branches, value, v.per_link, rng),
        Param::RobotBaseSide => reshape_bases(branches, |d, side1| d * (value / side1)),
        Param::RobotBaseRotation => {
            let r = Rotation2::new(value);
            reshape_bases(branches, |d, _| r * d);
        }
        Param::RobotBaseShiftX | Param::RobotBaseShiftY => {
            let k = usize::from(v.param == Param::RobotBaseShiftY);
            branches.iter_mut().for_each(|b| b.base[k] += value);
        }
        Param::RobotMasses => branches.iter_mut().for_each(|b| {
            b.m1 *= factor(rng);
            b.m2 *= factor(rng);
        }),
        Param::RobotInertias => branches.iter_mut().for_each(|b| {
            b.i1 *= factor(rng);
            b.i2 *= factor(rng);
        }),
        Param::RobotCom => branches.iter_mut().for_each(|b| {
            b.a_c *= factor(rng);
            b.b_c *= factor(rng);
        }),
        Param::AttachScale => branches.iter_mut().for_each(|b| {
            b.attach = b.attach.map(|a| [a[0] * value, a[1] * value]);
        }),
        Param::RobotPayload => {
            truth.payload = (value > 0.0).then_some(crate::robot::Payload { mass: value });
        }
        Param::RobotFrictionActive => {
            truth.damping.get_or_insert_with(Default::default).active = value
        }
        Param::RobotFrictionPassive => {
            truth.damping.get_or_insert_with(Default::default).passive = value
        }
        Param::PlatformMass | Param::PlatformInertia | Param::PlatformComOffset => {
            perturb_platform(truth, v.param, value, rng)
        }
        _ => {}
    }
}

/// A platform's mass, inertia or centre of mass as drawn.
fn perturb_platform(truth: &mut RobotSpec, p: Param, value: f64, rng: &mut ChaCha8Rng) {
    // The direction is drawn whether or not the robot has a platform, keeping the stream.
    let offset = (p == Param::PlatformComOffset).then(|| direction(rng) * value);
    let Some(platform) = truth.platform.as_mut() else {
        return;
    };
    match (p, offset) {
        (Param::PlatformMass, _) => platform.mass = value,
        (Param::PlatformInertia, _) => platform.inertia = value,
        (_, Some(d)) => platform.com = [d.x, d.y],
        _ => {}
    }
}

/// Every link `x (1 + s v)`, with `s = +-1` per link or `s = 1` for all; centres of mass follow.
fn scale_lengths(branches: &mut [BranchSpec], v: f64, per_link: bool, rng: &mut ChaCha8Rng) {
    change_lengths(branches, per_link, rng, |_, s| 1.0 + s * v);
}

/// Every link `x + s v` m, with `s = +-1` per link or `s = 1` for all; centres of mass follow.
fn offset_lengths(branches: &mut [BranchSpec], v: f64, per_link: bool, rng: &mut ChaCha8Rng) {
    change_lengths(branches, per_link, rng, |length, s| 1.0 + s * v / length);
}

/// Every link length (and its centre of mass) times `factor(length, sign)`, the sign random
/// per link (`per_link`) or +1.
fn change_lengths(
    branches: &mut [BranchSpec],
    per_link: bool,
    rng: &mut ChaCha8Rng,
    factor: impl Fn(f64, f64) -> f64,
) {
    for b in branches {
        let (sa, sb) = if per_link {
            (sign(rng), sign(rng))
        } else {
            (1.0, 1.0)
        };
        let (fa, fb) = (factor(b.a, sa), factor(b.b, sb));
        b.a *= fa;
        b.a_c *= fa;
        b.b *= fb;
        b.b_c *= fb;
    }
}

/// Every base moved by `v` m, each in its own random direction or all in one.
fn move_bases(branches: &mut [BranchSpec], v: f64, per_link: bool, rng: &mut ChaCha8Rng) {
    let common = direction(rng);
    for b in branches {
        let d = if per_link { direction(rng) } else { common } * v;
        b.base = [b.base[0] + d.x, b.base[1] + d.y];
    }
}

/// Every attachment point moved by `v` m, each in its own random direction or all in one.
fn move_attach(branches: &mut [BranchSpec], v: f64, per_link: bool, rng: &mut ChaCha8Rng) {
    let common = direction(rng);
    for b in branches {
        let d = if per_link { direction(rng) } else { common } * v;
        b.attach = b.attach.map(|a| [a[0] + d.x, a[1] + d.y]);
    }
}

/// The bases' offsets from their centroid mapped by `f(offset, |base 2 - base 1|)`.
fn reshape_bases(branches: &mut [BranchSpec], f: impl Fn(Vector2<f64>, f64) -> Vector2<f64>) {
    let n = branches.len() as f64;
    let bases: Vec<Vector2<f64>> = branches.iter().map(|b| Vector2::from(b.base)).collect();
    let centroid = bases.iter().sum::<Vector2<f64>>() / n;
    let side1 = bases.get(1).map_or(1.0, |b1| (b1 - bases[0]).norm());
    for (b, p) in branches.iter_mut().zip(&bases) {
        let q = centroid + f(p - centroid, side1);
        b.base = [q.x, q.y];
    }
}

/// The drawn robots into the scene, explicitly (no preset).
fn write_robots(scene: &mut Scene, truth: &RobotSpec, estimated: &RobotSpec) {
    let base_pose = scene.robot.base_pose;
    // What the robot's description does not hold stays the base scene's: its encoders' offsets
    // and the controller's estimate of them.
    let encoder_offsets = scene.robot.encoder_offsets.clone();
    let estimated_offsets = scene
        .estimate
        .as_ref()
        .and_then(|e| e.encoder_offsets.clone());
    let estimated_damping = scene.estimate.as_ref().and_then(|e| e.damping);
    scene.robot = RobotSpec {
        base_pose,
        encoder_offsets,
        ..truth.clone()
    };
    // The written estimate holds the base scene's estimated errors already.
    scene.estimate = Some(EstimateSpec {
        branches: estimated.branches.clone(),
        platform: estimated.platform.clone(),
        payload: estimated.payload.clone(),
        encoder_offsets: estimated_offsets,
        // An estimate's own damping stays; without one it follows the drawn truth's.
        damping: estimated_damping.and(estimated.damping),
        ..EstimateSpec::default()
    });
}

/// A point moved by `d` (m) on its position and turned by `turn` (rad) on a platform's
/// orientation.
fn moved(x: &mut [f64], d: Vector2<f64>, turn: f64) {
    for (v, s) in x.iter_mut().zip([d.x, d.y]) {
        *v += s;
    }
    if let Some(psi) = x.get_mut(2) {
        *psi += turn;
    }
}

/// Every target moved by `d` and turned by `turn`: a set point, a schedule's points, a path's
/// centre (a platform's mean heading) or a minimum-jerk move's ends.
fn move_target(scene: &mut Scene, d: Vector2<f64>, turn: f64) {
    let target = &mut scene.target;
    if let Some(x) = &mut target.x {
        moved(x, d, turn);
    }
    for step in target.schedule.iter_mut().flatten() {
        moved(&mut step.x, d, turn);
    }
    if let Some(p) = &mut target.path {
        p.centre = p.centre.map(|c| [c[0] + d.x, c[1] + d.y]);
        for end in [&mut p.from, &mut p.to].into_iter().flatten() {
            moved(end, d, turn);
        }
        if turn != 0.0 && p.from.is_none() {
            p.psi = Some(p.psi.unwrap_or(0.0) + turn);
        }
    }
}

fn apply_point_or_setting(
    scene: &mut Scene,
    laws: &mut [ControllerSpec],
    (vary, v): (&Vary, f64),
    rng: &mut ChaCha8Rng,
) {
    let p = vary.param;
    let set = |x: &mut Vec<f64>, k: usize| {
        if let Some(c) = x.get_mut(k) {
            *c = v;
        }
    };
    match p {
        Param::InitialX0 => set(&mut scene.initial.x, 0),
        Param::InitialX1 => set(&mut scene.initial.x, 1),
        Param::TargetX0 | Param::TargetX1 => {
            if let Some(x) = scene.target.x.as_mut() {
                set(x, usize::from(p == Param::TargetX1));
            }
        }
        Param::InitialOffset => moved(&mut scene.initial.x, direction(rng) * v, 0.0),
        Param::InitialPsi => moved(&mut scene.initial.x, Vector2::zeros(), v),
        Param::TargetOffset => move_target(scene, direction(rng) * v, 0.0),
        Param::TargetPsi => move_target(scene, Vector2::zeros(), v),
        Param::EstimateRelativeError => {
            scene
                .estimate
                .get_or_insert_with(EstimateSpec::default)
                .relative_error = Some(v);
        }
        Param::KpScale => laws.iter_mut().for_each(|c| {
            c.kp = c.kp.take().map(|kp| match kp {
                Diagonal::Scalar(s) => Diagonal::Scalar(s * v),
                Diagonal::Entries(e) => Diagonal::Entries(e.iter().map(|k| k * v).collect()),
            });
        }),
        Param::ControlPeriod => {
            let dt = scene.simulation.dt;
            scene.simulation.control_period = Some((v / dt).round().max(1.0) * dt);
        }
        Param::Gain(g) => laws.iter_mut().for_each(|c| set_gain(c, g, v)),
        Param::CameraNoise | Param::CameraLatency | Param::CameraPeriod | Param::EncoderNoise => {
            set_sensing(scene, p, v)
        }
        Param::ActuatorLag => scene.actuation.get_or_insert_with(Default::default).lag = Some(v),
        Param::DisturbanceStart => scene.disturbance.iter_mut().for_each(|d| d.start = v),
        Param::DisturbanceScale => scene.disturbance.iter_mut().for_each(|d| {
            d.force = d.force.map(|f| [f[0] * v, f[1] * v]);
            d.mass = d.mass.map(|m| m * v);
        }),
        _ => {}
    }
}

/// A sensing setting, creating the channel (ideal otherwise) when the base scene has none.
fn set_sensing(scene: &mut Scene, p: Param, v: f64) {
    let sensing = scene.sensing.get_or_insert_with(Default::default);
    let channel = match p {
        Param::EncoderNoise => sensing.encoders.get_or_insert_with(Default::default),
        _ => sensing.camera.get_or_insert_with(Default::default),
    };
    match p {
        Param::CameraNoise | Param::EncoderNoise => channel.noise = v,
        Param::CameraLatency => channel.latency = v.round().max(0.0) as u32,
        Param::CameraPeriod => {
            let sim = &scene.simulation;
            let control = sim.control_period.unwrap_or(sim.dt);
            channel.period = Some((v / control).round().max(1.0) * control);
        }
        _ => {}
    }
}

/// The gain on a law that has it (laws without it are left alone).
/// Whether `c` sets the gain `g` (what [`set_gain`] then changes).
pub(super) fn sets_gain(c: &ControllerSpec, g: Gain) -> bool {
    match g {
        Gain::Kp => c.kp.is_some(),
        Gain::Kd => c.kd.is_some(),
        Gain::Kv => c.kv.is_some(),
        Gain::Kq => c.kq.is_some(),
        Gain::Mu => c.mu.is_some(),
        Gain::Kappa1 => c.kappa1.is_some(),
        Gain::Kappa2 => c.kappa2.is_some(),
        Gain::Omega => c.omega.is_some(),
        Gain::Zeta => c.zeta.is_some(),
        Gain::Gamma => c.gamma.is_some(),
    }
}

fn set_gain(c: &mut ControllerSpec, g: Gain, v: f64) {
    let diagonal = |d: &mut Option<Diagonal>| {
        if d.is_some() {
            *d = Some(Diagonal::Scalar(v));
        }
    };
    let scalar = |s: &mut Option<f64>| {
        if s.is_some() {
            *s = Some(v);
        }
    };
    match g {
        Gain::Kp => diagonal(&mut c.kp),
        Gain::Kd => diagonal(&mut c.kd),
        Gain::Kv => diagonal(&mut c.kv),
        Gain::Kq => diagonal(&mut c.kq),
        Gain::Mu => scalar(&mut c.mu),
        Gain::Kappa1 => scalar(&mut c.kappa1),
        Gain::Kappa2 => scalar(&mut c.kappa2),
        Gain::Omega => scalar(&mut c.omega),
        Gain::Zeta => scalar(&mut c.zeta),
        Gain::Gamma => scalar(&mut c.gamma),
    }
}
