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

/// The values a parameter accepts (checked on its range when parsed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Accepts {
    /// Any finite value.
    Any,
    /// `>= 0` (a noise, a latency, a time, a mass, a friction).
    NonNegative,
    /// `> 0` (a factor, a gain, a length, a period).
    Positive,
    /// A distance `>= 0` m, moved in a random direction.
    Distance,
}

/// One parameter a sweep file may name: the name, what it changes, the unit an axis label
/// shows (`1` for relative errors, factors and counts), the values it accepts, for the robot
/// parameters that draw random signs or directions the value that leaves the robot as the
/// base scene has it (applying it keeps the random stream aligned), and whether it changes
/// what only a platform robot has (its platform, attachment points, orientation).
#[derive(Debug, Clone, Copy)]
pub struct ParamInfo {
    /// Its name in a sweep file.
    pub name: &'static str,
    /// What it changes.
    pub param: Param,
    /// Its unit.
    pub unit: &'static str,
    accepts: Accepts,
    neutral: Option<f64>,
    /// Only platform robots have it.
    pub platform_only: bool,
}

const fn row(
    name: &'static str,
    param: Param,
    unit: &'static str,
    accepts: Accepts,
    neutral: Option<f64>,
    platform_only: bool,
) -> ParamInfo {
    ParamInfo {
        name,
        param,
        unit,
        accepts,
        neutral,
        platform_only,
    }
}

use Accepts::{Any, Distance, NonNegative, Positive};
use Param as P;
const REL: &str = "1 (relative)";
const FACTOR: &str = "1 (factor)";
const BOTH: bool = false;
const PLATFORM: bool = true;
const ZERO: Option<f64> = Some(0.0);
const ONE: Option<f64> = Some(1.0);

/// Every parameter a sweep file may name, with its unit and the values it accepts.
#[rustfmt::skip] // a table: one parameter a line
pub const PARAMS: [ParamInfo; 48] = [
    row("estimate.lengths", P::EstimateLengths, REL, Any, ZERO, BOTH),
    row("estimate.lengths_abs", P::EstimateLengthsAbsolute, "m", Any, ZERO, BOTH),
    row("estimate.bases", P::EstimateBases, "m", Any, ZERO, BOTH),
    row("robot.lengths", P::RobotLengths, REL, Any, ZERO, BOTH),
    row("robot.bases", P::RobotBases, "m", Any, ZERO, BOTH),
    row("robot.base_side", P::RobotBaseSide, "m", Positive, None, BOTH),
    row("robot.base_shift_x", P::RobotBaseShiftX, "m", Any, None, BOTH),
    row("robot.base_shift_y", P::RobotBaseShiftY, "m", Any, None, BOTH),
    row("robot.base_rotation", P::RobotBaseRotation, "rad", Any, None, BOTH),
    row("robot.masses", P::RobotMasses, FACTOR, Positive, ONE, BOTH),
    row("robot.inertias", P::RobotInertias, FACTOR, Positive, ONE, BOTH),
    row("robot.com", P::RobotCom, FACTOR, Positive, ONE, BOTH),
    row("robot.payload", P::RobotPayload, "kg", NonNegative, None, BOTH),
    row("robot.friction_active", P::RobotFrictionActive, "N m s/rad", NonNegative, None, BOTH),
    row("robot.friction_passive", P::RobotFrictionPassive, "N m s/rad", NonNegative, None, BOTH),
    row("initial.x0", P::InitialX0, "m", Any, None, BOTH),
    row("initial.x1", P::InitialX1, "m", Any, None, BOTH),
    row("target.x0", P::TargetX0, "m", Any, None, BOTH),
    row("target.x1", P::TargetX1, "m", Any, None, BOTH),
    row("controller.kp", P::Gain(Gain::Kp), "N/m", Positive, None, BOTH),
    row("controller.kd", P::Gain(Gain::Kd), "N m s/rad", Positive, None, BOTH),
    row("controller.kv", P::Gain(Gain::Kv), "1", Positive, None, BOTH),
    row("controller.kq", P::Gain(Gain::Kq), "N m/rad", Positive, None, BOTH),
    row("controller.mu", P::Gain(Gain::Mu), "1", Positive, None, BOTH),
    row("controller.kappa1", P::Gain(Gain::Kappa1), "1", Positive, None, BOTH),
    row("controller.kappa2", P::Gain(Gain::Kappa2), "1", Positive, None, BOTH),
    row("controller.omega", P::Gain(Gain::Omega), "rad/s", Positive, None, BOTH),
    row("controller.zeta", P::Gain(Gain::Zeta), "1", Positive, None, BOTH),
    row("controller.gamma", P::Gain(Gain::Gamma), "1/(s m^2)", Positive, None, BOTH),
    row("simulation.control_period", P::ControlPeriod, "s", Positive, None, BOTH),
    row("sensing.camera.noise", P::CameraNoise, "m", NonNegative, None, BOTH),
    row("sensing.camera.latency", P::CameraLatency, "frames", NonNegative, None, BOTH),
    row("sensing.camera.period", P::CameraPeriod, "s", Positive, None, BOTH),
    row("sensing.encoders.noise", P::EncoderNoise, "rad", NonNegative, None, BOTH),
    row("actuation.lag", P::ActuatorLag, "s", Positive, None, BOTH),
    row("disturbance.start", P::DisturbanceStart, "s", NonNegative, None, BOTH),
    row("disturbance.scale", P::DisturbanceScale, FACTOR, Any, None, BOTH),
    row("platform.mass", P::PlatformMass, "kg", Positive, None, PLATFORM),
    row("platform.inertia", P::PlatformInertia, "kg m^2", Positive, None, PLATFORM),
    row("platform.com_offset", P::PlatformComOffset, "m", Distance, ZERO, PLATFORM),
    row("robot.attach_scale", P::AttachScale, FACTOR, Positive, None, PLATFORM),
    row("estimate.attach", P::EstimateAttach, "m", Distance, ZERO, PLATFORM),
    row("estimate.relative_error", P::EstimateRelativeError, REL, Any, None, BOTH),
    row("initial.offset", P::InitialOffset, "m", Distance, None, BOTH),
    row("initial.psi", P::InitialPsi, "rad", Any, None, PLATFORM),
    row("target.offset", P::TargetOffset, "m", Distance, None, BOTH),
    row("target.psi", P::TargetPsi, "rad", Any, None, PLATFORM),
    row("controller.kp_scale", P::KpScale, FACTOR, Positive, None, BOTH),
];

impl Param {
    /// Its row of [`PARAMS`].
    pub fn info(self) -> &'static ParamInfo {
        // Every variant has its row (a test walks the table).
        PARAMS
            .iter()
            .find(|r| r.param == self)
            .unwrap_or(&PARAMS[0])
    }

    /// The unit of a swept value, as an axis label shows it.
    pub fn unit(self) -> &'static str {
        self.info().unit
    }

    /// The scene section whose errors a rejected draw blames on this parameter: its name's
    /// first part, a platform's own parameters the robot's.
    pub fn section(self) -> &'static str {
        match self.info().name.split('.').next() {
            Some("platform") | None => "robot",
            Some(section) => section,
        }
    }

    /// For the robot parameters that draw random signs or directions: the value that leaves
    /// the robot as the base scene has it.
    pub(super) fn neutral(self) -> Option<f64> {
        self.info().neutral
    }

    /// Whether it changes what only a platform robot has.
    pub fn platform_only(self) -> bool {
        self.info().platform_only
    }

    /// What it is, in words (figure axes and `sweep --help`).
    pub fn meaning(self) -> &'static str {
        use Param::*;
        match self {
            EstimateLengths | EstimateRelativeError => "estimated lengths, relative error",
            EstimateLengthsAbsolute => "estimated link lengths, error",
            EstimateBases => "estimated base points, offset",
            EstimateAttach => "estimated attachment points, offset",
            RobotLengths => "true link lengths, relative change",
            RobotBases => "true base points, offset",
            RobotBaseSide => "side of the base triangle",
            RobotBaseShiftX => "bases shifted along x",
            RobotBaseShiftY => "bases shifted along y",
            RobotBaseRotation => "bases turned about their centroid",
            RobotMasses => "link masses, factor",
            RobotInertias => "link inertias, factor",
            RobotCom => "links' centres of mass, factor",
            RobotPayload => "payload carried",
            RobotFrictionActive => "active joints' damping",
            RobotFrictionPassive => "passive joints' damping",
            InitialX0 => "start, x",
            InitialX1 => "start, y",
            InitialOffset => "start moved",
            InitialPsi => "start turned",
            TargetX0 => "target, x",
            TargetX1 => "target, y",
            TargetOffset => "target moved",
            TargetPsi => "target turned",
            Gain(g) => g.meaning(),
            KpScale => "Kp, factor",
            ControlPeriod => "control period",
            CameraNoise => "camera noise (sd)",
            CameraLatency => "camera latency",
            CameraPeriod => "camera frame time",
            EncoderNoise => "encoder noise (sd)",
            ActuatorLag => "drives' lag time constant",
            DisturbanceStart => "disturbances' start",
            DisturbanceScale => "disturbances' size, factor",
            PlatformMass => "platform mass",
            PlatformInertia => "platform inertia",
            PlatformComOffset => "platform's centre of mass moved",
            AttachScale => "attachment radii, factor",
        }
    }
}

impl Gain {
    /// What it is, in words.
    pub fn meaning(self) -> &'static str {
        match self {
            Gain::Kp => "gain Kp",
            Gain::Kd => "gain Kd",
            Gain::Kv => "gain Kv",
            Gain::Kq => "gain Kq",
            Gain::Mu => "gain mu",
            Gain::Kappa1 => "gain kappa_1",
            Gain::Kappa2 => "gain kappa_2",
            Gain::Omega => "natural frequency omega",
            Gain::Zeta => "damping ratio zeta",
            Gain::Gamma => "adaptation gain gamma",
        }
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
        let info = PARAMS
            .iter()
            .find(|r| r.name == spec.param)
            .ok_or_else(|| {
                let known: Vec<&str> = PARAMS.iter().map(|r| r.name).collect();
                let known = known.join(", ");
                err(
                    "param",
                    format!("unknown parameter `{}` (known: {known})", spec.param),
                )
            })?;
        let param = info.param;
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
        let refused = match info.accepts {
            Accepts::Distance if lo < 0.0 => "is a distance and cannot be negative",
            Accepts::NonNegative if lo < 0.0 => "cannot be negative",
            Accepts::Positive if lo <= 0.0 => "must stay positive",
            _ => "",
        };
        if !refused.is_empty() {
            let (name, unit) = (&spec.param, info.unit);
            return Err(err("lo", format!("`{name}` {refused} ({unit}), got {lo}")));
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
