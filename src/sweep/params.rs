//! Swept parameters and their distributions, parsed from [`VarySpec`] so that a bad entry is an
//! error naming `vary[i].field` and nothing invalid reaches a draw.

use super::SweepError;
use super::spec::VarySpec;
use rand::RngExt;
use rand_distr::{Distribution, Normal};

/// What a swept value changes. Relative errors and factors are dimensionless, distances in m,
/// angles in rad, masses in kg, damping in N m s/rad.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Param {
    /// The controller's link lengths: each `x (1 +- v)` (`per = "link"`, random signs) or all
    /// `x (1 + v)` (`common`).
    EstimateLengths,
    /// The controller's link lengths, each `x +- v` m (random signs) or all `x + v` (`common`).
    EstimateLengthsAbsolute,
    /// The controller's base points, each moved by `v` m in a random direction (or all in one).
    EstimateBases,
    /// The true link lengths, like `EstimateLengths` (the estimate keeps its own error).
    RobotLengths,
    /// The true base points, like `EstimateBases`.
    RobotBases,
    /// The true bases on an equilateral triangle of side `v` about their centroid.
    RobotBaseSide,
    /// All true bases shifted by `v` along x.
    RobotBaseShiftX,
    /// All true bases shifted by `v` along y.
    RobotBaseShiftY,
    /// The true bases turned by `v` rad about their centroid.
    RobotBaseRotation,
    /// Link masses times `v` (`common`) or times `v` or `1/v` each (`link`).
    RobotMasses,
    /// Link inertias, like `RobotMasses`.
    RobotInertias,
    /// Centre-of-mass distances `a_c`, `b_c`, like `RobotMasses`.
    RobotCom,
    /// A point payload of `v` kg at the end effector (unknown to the estimate).
    RobotPayload,
    /// Viscous damping on the active joints.
    RobotFrictionActive,
    /// Viscous damping on the passive joints.
    RobotFrictionPassive,
    /// X(t0), x coordinate.
    InitialX0,
    /// X(t0), y coordinate.
    InitialX1,
    /// X_d, x coordinate.
    TargetX0,
    /// X_d, y coordinate.
    TargetX1,
    /// A gain on every law that has it (the whole diagonal).
    Gain(Gain),
    /// The control period, rounded to a multiple of dt.
    ControlPeriod,
    /// The camera's noise (standard deviation), m.
    CameraNoise,
    /// The camera's latency, frames (rounded).
    CameraLatency,
    /// The camera's frame time, s (rounded to a whole number of control periods).
    CameraPeriod,
    /// The encoders' noise, rad.
    EncoderNoise,
    /// The drives' lag time constant, s.
    ActuatorLag,
    /// Every disturbance of the base scene starts at this time, s.
    DisturbanceStart,
    /// Every disturbance's force and mass times this factor.
    DisturbanceScale,
    /// A platform's true mass, kg.
    PlatformMass,
    /// A platform's true inertia about its centre of mass, kg m^2.
    PlatformInertia,
    /// A platform's true centre of mass moved off its origin by `v` m, in a random direction.
    PlatformComOffset,
    /// A platform's true attachment points' distances from its origin times `v`.
    AttachScale,
    /// The controller's attachment points each moved by `v` m in a random direction (or all
    /// in one).
    EstimateAttach,
    /// The controller's every length (links and attachment radii) times `1 + v`.
    EstimateRelativeError,
    /// `X(t0)`'s position moved by `v` m, in a random direction.
    InitialOffset,
    /// A platform's `X(t0)` turned by `v` rad.
    InitialPsi,
    /// Every target point (a schedule's, or a path's centre) moved by `v` m, all in one
    /// random direction.
    TargetOffset,
    /// Every target orientation of a platform (a path's mean one) turned by `v` rad.
    TargetPsi,
    /// Every entry of every law's `kp` times `v` (the only way to scale a platform's `Kp`,
    /// whose rows have different units).
    KpScale,
}

/// The gains a sweep can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Gain {
    /// `Kp`.
    Kp,
    /// `Kd`.
    Kd,
    /// `Kv`.
    Kv,
    /// `Kq`.
    Kq,
    /// `mu`.
    Mu,
    /// `kappa_1`.
    Kappa1,
    /// `kappa_2`.
    Kappa2,
    /// The model-based laws' natural frequency `omega`, rad/s.
    Omega,
    /// The model-based laws' damping ratio `zeta`.
    Zeta,
    /// Slotine-Li's adaptation gain `gamma`.
    Gamma,
}

impl Gain {
    /// Its unit in scene files.
    pub fn unit(self) -> &'static str {
        match self {
            Gain::Kp => "N/m",
            Gain::Kd => "N m s/rad",
            Gain::Kq => "N m/rad",
            Gain::Omega => "rad/s",
            Gain::Gamma => "1/(s m^2)",
            _ => "1",
        }
    }
}

/// Every parameter name a sweep file may use, with its meaning.
pub const PARAM_NAMES: [(&str, Param); 48] = [
    ("estimate.lengths", Param::EstimateLengths),
    ("estimate.lengths_abs", Param::EstimateLengthsAbsolute),
    ("estimate.bases", Param::EstimateBases),
    ("robot.lengths", Param::RobotLengths),
    ("robot.bases", Param::RobotBases),
    ("robot.base_side", Param::RobotBaseSide),
    ("robot.base_shift_x", Param::RobotBaseShiftX),
    ("robot.base_shift_y", Param::RobotBaseShiftY),
    ("robot.base_rotation", Param::RobotBaseRotation),
    ("robot.masses", Param::RobotMasses),
    ("robot.inertias", Param::RobotInertias),
    ("robot.com", Param::RobotCom),
    ("robot.payload", Param::RobotPayload),
    ("robot.friction_active", Param::RobotFrictionActive),
    ("robot.friction_passive", Param::RobotFrictionPassive),
    ("initial.x0", Param::InitialX0),
    ("initial.x1", Param::InitialX1),
    ("target.x0", Param::TargetX0),
    ("target.x1", Param::TargetX1),
    ("controller.kp", Param::Gain(Gain::Kp)),
    ("controller.kd", Param::Gain(Gain::Kd)),
    ("controller.kv", Param::Gain(Gain::Kv)),
    ("controller.kq", Param::Gain(Gain::Kq)),
    ("controller.mu", Param::Gain(Gain::Mu)),
    ("controller.kappa1", Param::Gain(Gain::Kappa1)),
    ("controller.kappa2", Param::Gain(Gain::Kappa2)),
    ("controller.omega", Param::Gain(Gain::Omega)),
    ("controller.zeta", Param::Gain(Gain::Zeta)),
    ("controller.gamma", Param::Gain(Gain::Gamma)),
    ("simulation.control_period", Param::ControlPeriod),
    ("sensing.camera.noise", Param::CameraNoise),
    ("sensing.camera.latency", Param::CameraLatency),
    ("sensing.camera.period", Param::CameraPeriod),
    ("sensing.encoders.noise", Param::EncoderNoise),
    ("actuation.lag", Param::ActuatorLag),
    ("disturbance.start", Param::DisturbanceStart),
    ("disturbance.scale", Param::DisturbanceScale),
    ("platform.mass", Param::PlatformMass),
    ("platform.inertia", Param::PlatformInertia),
    ("platform.com_offset", Param::PlatformComOffset),
    ("robot.attach_scale", Param::AttachScale),
    ("estimate.attach", Param::EstimateAttach),
    ("estimate.relative_error", Param::EstimateRelativeError),
    ("initial.offset", Param::InitialOffset),
    ("initial.psi", Param::InitialPsi),
    ("target.offset", Param::TargetOffset),
    ("target.psi", Param::TargetPsi),
    ("controller.kp_scale", Param::KpScale),
];

impl Param {
    /// The unit of a swept value, as an axis label shows it (`1` for relative errors, factors
    /// and counts).
    pub fn unit(self) -> &'static str {
        match self {
            Param::EstimateLengths | Param::RobotLengths => "1 (relative)",
            Param::EstimateRelativeError => "1 (relative)",
            Param::RobotMasses | Param::RobotInertias | Param::RobotCom => "1 (factor)",
            Param::DisturbanceScale | Param::AttachScale | Param::KpScale => "1 (factor)",
            Param::RobotBaseRotation | Param::InitialPsi | Param::TargetPsi => "rad",
            Param::RobotPayload | Param::PlatformMass => "kg",
            Param::PlatformInertia => "kg m^2",
            Param::RobotFrictionActive | Param::RobotFrictionPassive => "N m s/rad",
            Param::ControlPeriod | Param::CameraPeriod | Param::ActuatorLag => "s",
            Param::DisturbanceStart => "s",
            Param::CameraLatency => "frames",
            Param::EncoderNoise => "rad",
            Param::Gain(g) => g.unit(),
            _ => "m",
        }
    }

    /// The scene section whose errors a rejected draw blames on this parameter.
    pub fn section(self) -> &'static str {
        match self {
            Param::EstimateLengths
            | Param::EstimateLengthsAbsolute
            | Param::EstimateBases
            | Param::EstimateAttach
            | Param::EstimateRelativeError => "estimate",
            Param::InitialX0 | Param::InitialX1 | Param::InitialOffset | Param::InitialPsi => {
                "initial"
            }
            Param::TargetX0 | Param::TargetX1 | Param::TargetOffset | Param::TargetPsi => "target",
            Param::Gain(_) | Param::KpScale => "controller",
            Param::ControlPeriod => "simulation",
            Param::CameraNoise
            | Param::CameraLatency
            | Param::CameraPeriod
            | Param::EncoderNoise => "sensing",
            Param::ActuatorLag => "actuation",
            Param::DisturbanceStart | Param::DisturbanceScale => "disturbance",
            _ => "robot",
        }
    }

    /// For the robot parameters that draw random signs or directions: the value that leaves
    /// the robot as the base scene has it (applying it keeps the random stream aligned).
    pub(super) fn neutral(self) -> Option<f64> {
        match self {
            Param::EstimateLengths
            | Param::EstimateLengthsAbsolute
            | Param::EstimateBases
            | Param::EstimateAttach
            | Param::RobotLengths
            | Param::RobotBases
            | Param::PlatformComOffset => Some(0.0),
            Param::RobotMasses | Param::RobotInertias | Param::RobotCom => Some(1.0),
            _ => None,
        }
    }

    /// Whether it changes what only a platform robot has (its platform, attachment points,
    /// orientation).
    pub fn platform_only(self) -> bool {
        matches!(
            self,
            Param::PlatformMass
                | Param::PlatformInertia
                | Param::PlatformComOffset
                | Param::AttachScale
                | Param::EstimateAttach
                | Param::InitialPsi
                | Param::TargetPsi
        )
    }

    /// Whether its values are distances, `>= 0` m (moved in a random direction).
    fn distance(self) -> bool {
        matches!(
            self,
            Param::PlatformComOffset
                | Param::EstimateAttach
                | Param::InitialOffset
                | Param::TargetOffset
        )
    }

    /// Whether the value cannot be negative (a noise, a latency, a time, a mass, a friction).
    fn non_negative(self) -> bool {
        matches!(
            self,
            Param::CameraNoise
                | Param::EncoderNoise
                | Param::CameraLatency
                | Param::DisturbanceStart
                | Param::RobotPayload
                | Param::RobotFrictionActive
                | Param::RobotFrictionPassive
        )
    }

    /// Whether the value must be positive (a factor, a gain, a length, a period).
    fn positive(self) -> bool {
        matches!(
            self,
            Param::RobotBaseSide
                | Param::RobotMasses
                | Param::RobotInertias
                | Param::RobotCom
                | Param::Gain(_)
                | Param::ControlPeriod
                | Param::CameraPeriod
                | Param::ActuatorLag
                | Param::PlatformMass
                | Param::PlatformInertia
                | Param::AttachScale
                | Param::KpScale
        )
    }
}

/// How a value is drawn.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Dist {
    /// Uniform on `[lo, hi]`.
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Normal, redrawn until within `[lo, hi]`.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        sd: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// `exp` of a uniform on `[ln lo, ln hi]`.
    LogUniform {
        /// Lower bound (> 0).
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Every value in turn, one grid axis.
    Grid(Vec<f64>),
}

impl Dist {
    /// A draw (grids are enumerated, not drawn: `None`).
    pub fn draw(&self, rng: &mut impl rand::Rng) -> Option<f64> {
        match *self {
            Dist::Uniform { lo, hi } => Some(lo + (hi - lo) * rng.random::<f64>()),
            Dist::LogUniform { lo, hi } => {
                Some((lo.ln() + (hi.ln() - lo.ln()) * rng.random::<f64>()).exp())
            }
            Dist::Normal { mean, sd, lo, hi } => {
                let normal = Normal::new(mean, sd).ok()?;
                // The bounds keep at least 1e-6 of the mass (checked when parsed).
                (0..10_000_000)
                    .map(|_| normal.sample(rng))
                    .find(|v| (lo..=hi).contains(v))
            }
            Dist::Grid(_) => None,
        }
    }

    /// The range the summary bins the drawn values over.
    pub fn span(&self) -> (f64, f64) {
        match self {
            Dist::Uniform { lo, hi } | Dist::LogUniform { lo, hi } => (*lo, *hi),
            Dist::Normal { mean, sd, lo, hi } => (lo.max(mean - 3.0 * sd), hi.min(mean + 3.0 * sd)),
            Dist::Grid(v) => v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                }),
        }
    }
}

/// One swept parameter, parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// Its name as in the file (the CSV column).
    pub name: String,
    /// What it changes.
    pub param: Param,
    /// How it is drawn.
    pub dist: Dist,
    /// One random sign or direction per link or base (`true`), or one for all.
    pub per_link: bool,
}

impl Vary {
    /// Parses entry `index` of `vary`.
    pub fn parse(spec: &VarySpec, index: usize) -> Result<Self, SweepError> {
        let at = |f: &str| format!("vary[{index}].{f}");
        let err = |f: &str, reason: String| SweepError::field(at(f), reason);
        let param = PARAM_NAMES
            .iter()
            .find(|(n, _)| *n == spec.param)
            .map(|(_, p)| *p)
            .ok_or_else(|| {
                let known: Vec<&str> = PARAM_NAMES.iter().map(|(n, _)| *n).collect();
                err(
                    "param",
                    format!(
                        "unknown parameter `{}` (known: {})",
                        spec.param,
                        known.join(", ")
                    ),
                )
            })?;
        let per_link = match spec.per.as_deref() {
            None | Some("link") => true,
            Some("common") => false,
            Some(other) => {
                return Err(err(
                    "per",
                    format!("`{other}`: expected `link` or `common`"),
                ));
            }
        };
        let dist = parse_dist(spec, &at)?;
        let (lo, _) = dist.span();
        if param.distance() && lo < 0.0 {
            return Err(err(
                "lo",
                format!(
                    "`{}` is a distance (m) and cannot be negative, got {lo}",
                    spec.param
                ),
            ));
        }
        if param.non_negative() && lo < 0.0 {
            return Err(err(
                "lo",
                format!(
                    "`{}` cannot be negative ({}), got {lo}",
                    spec.param,
                    param.unit()
                ),
            ));
        }
        if param.positive() && lo <= 0.0 {
            return Err(err(
                "lo",
                format!(
                    "`{}` must stay positive, the range starts at {lo}",
                    spec.param
                ),
            ));
        }
        Ok(Self {
            name: spec.param.clone(),
            param,
            dist,
            per_link,
        })
    }
}

/// The value of a field the distribution needs: present and finite.
fn need(v: Option<f64>, name: &str, at: &dyn Fn(&str) -> String) -> Result<f64, SweepError> {
    let v = v.ok_or_else(|| SweepError::field(at(name), "missing: the distribution needs it"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SweepError::field(
            at(name),
            format!("must be finite, got {v}"),
        ))
    }
}

fn ordered(lo: f64, hi: f64, at: &dyn Fn(&str) -> String) -> Result<(), SweepError> {
    if lo < hi {
        Ok(())
    } else {
        Err(SweepError::field(
            at("hi"),
            format!("the range is empty or reversed: lo = {lo}, hi = {hi}"),
        ))
    }
}

fn parse_dist(spec: &VarySpec, at: &dyn Fn(&str) -> String) -> Result<Dist, SweepError> {
    match spec.dist.as_str() {
        "uniform" => {
            let (lo, hi) = (need(spec.lo, "lo", at)?, need(spec.hi, "hi", at)?);
            ordered(lo, hi, at)?;
            Ok(Dist::Uniform { lo, hi })
        }
        "log_uniform" => {
            let (lo, hi) = (need(spec.lo, "lo", at)?, need(spec.hi, "hi", at)?);
            ordered(lo, hi, at)?;
            if lo <= 0.0 {
                return Err(SweepError::field(
                    at("lo"),
                    format!("must be > 0, got {lo}"),
                ));
            }
            Ok(Dist::LogUniform { lo, hi })
        }
        "normal" => parse_normal(spec, at),
        "grid" => parse_grid(spec, at),
        other => Err(SweepError::field(
            at("dist"),
            format!("`{other}`: expected `uniform`, `normal`, `log_uniform` or `grid`"),
        )),
    }
}

fn parse_normal(spec: &VarySpec, at: &dyn Fn(&str) -> String) -> Result<Dist, SweepError> {
    let mean = need(spec.mean, "mean", at)?;
    let sd = need(spec.sd, "sd", at)?;
    if sd <= 0.0 {
        return Err(SweepError::field(
            at("sd"),
            format!("must be > 0, got {sd}"),
        ));
    }
    let lo = spec.lo.unwrap_or(f64::NEG_INFINITY);
    let hi = spec.hi.unwrap_or(f64::INFINITY);
    if lo.is_nan() || hi.is_nan() {
        return Err(SweepError::field(at("lo"), "bounds must be numbers"));
    }
    ordered(lo, hi, at)?;
    // Redrawing until inside the bounds must end: keep the bounds within 5 sd of the mean.
    if hi < mean - 5.0 * sd || lo > mean + 5.0 * sd {
        return Err(SweepError::field(
            at("lo"),
            format!("[{lo}, {hi}] lies more than 5 sd from the mean {mean}"),
        ));
    }
    Ok(Dist::Normal { mean, sd, lo, hi })
}

fn parse_grid(spec: &VarySpec, at: &dyn Fn(&str) -> String) -> Result<Dist, SweepError> {
    let values = match (&spec.values, spec.n) {
        (Some(v), None) => v.clone(),
        (None, Some(n)) => {
            let (lo, hi) = (need(spec.lo, "lo", at)?, need(spec.hi, "hi", at)?);
            ordered(lo, hi, at)?;
            if n < 2 {
                return Err(SweepError::field(at("n"), format!("must be >= 2, got {n}")));
            }
            (0..n)
                .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
                .collect()
        }
        _ => {
            return Err(SweepError::field(
                at("values"),
                "a grid needs `values`, or `lo`, `hi` and `n`",
            ));
        }
    };
    if values.is_empty() {
        return Err(SweepError::field(at("values"), "is empty"));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(SweepError::field(
            at("values"),
            format!("must be finite, got {v}"),
        ));
    }
    Ok(Dist::Grid(values))
}
