//! Set points: a fixed `X_d`, or a schedule of set points over time. The reference is an input
//! of the law (in its [`super::Observation`]), not part of it, so the same law follows any
//! target and a runner can record `X_d` without asking the law.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One set point of a schedule, active from `t` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetPoint {
    /// Start time in s.
    pub t: f64,
    /// Position in m.
    pub x: [f64; 2],
}

/// A target that cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TargetError {
    /// A schedule with no point.
    #[error("the schedule is empty")]
    Empty,
    /// A path with a non-finite or non-positive parameter.
    #[error("{0}")]
    BadPath(String),
    /// A non-finite position or a negative or non-finite time.
    #[error("point {index}: {reason}")]
    BadPoint {
        /// 0-based index in the schedule.
        index: usize,
        /// Why.
        reason: String,
    },
}

/// The desired motion at one instant: `X_d`, `X_d'` and `X_d''` (zero for set points).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// `X_d`, m.
    pub x: Vector2<f64>,
    /// `X_d'`, m/s.
    pub xdot: Vector2<f64>,
    /// `X_d''`, m/s^2.
    pub xddot: Vector2<f64>,
}

/// A path the end effector should follow, with its velocity and acceleration in closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Path {
    /// `c + r (cos w, sin w)`, `w = 2 pi t / period + phase`, counter-clockwise.
    Circle {
        /// Centre, m.
        centre: Vector2<f64>,
        /// Radius, m.
        radius: f64,
        /// Time per turn, s.
        period: f64,
        /// Angle at t = 0, rad.
        phase: f64,
    },
    /// Gerono's figure-eight `c + (a sin w, a sin w cos w)`, `w = 2 pi t / period`.
    Lemniscate {
        /// Centre (the crossing point), m.
        centre: Vector2<f64>,
        /// Half width `a`, m (half height a / 2).
        half_width: f64,
        /// Time per figure, s.
        period: f64,
    },
    /// Minimum-jerk point-to-point motion from `from` to `to` over `[start, start + duration]`.
    MinJerk {
        /// Start point, m.
        from: Vector2<f64>,
        /// End point, m.
        to: Vector2<f64>,
        /// When the motion starts, s.
        start: f64,
        /// How long it lasts, s.
        duration: f64,
    },
}

impl Path {
    /// Checks every number: finite, periods, radii and durations positive, start >= 0.
    pub fn checked(self) -> Result<Self, TargetError> {
        let bad = |what: &str, v: f64| {
            TargetError::BadPath(format!("{what} must be finite and > 0, got {v}"))
        };
        let finite = |v: &Vector2<f64>| v.iter().all(|x| x.is_finite());
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(what, v))
            }
        };
        match self {
            Path::Circle {
                centre,
                radius,
                period,
                phase,
            } => {
                positive("radius", radius)?;
                positive("period", period)?;
                if !(finite(&centre) && phase.is_finite()) {
                    return Err(TargetError::BadPath(
                        "centre and phase must be finite".into(),
                    ));
                }
            }
            Path::Lemniscate {
                centre,
                half_width,
                period,
            } => {
                positive("half_width", half_width)?;
                positive("period", period)?;
                if !finite(&centre) {
                    return Err(TargetError::BadPath("centre must be finite".into()));
                }
            }
            Path::MinJerk {
                from,
                to,
                start,
                duration,
            } => {
                positive("duration", duration)?;
                if !(finite(&from) && finite(&to) && start.is_finite() && start >= 0.0) {
                    return Err(TargetError::BadPath(
                        "from, to and start must be finite, start >= 0".into(),
                    ));
                }
            }
        }
        Ok(self)
    }

    /// Position, velocity and acceleration at `t`.
    pub fn reference(&self, t: f64) -> Reference {
        use std::f64::consts::TAU;
        match *self {
            Path::Circle {
                centre,
                radius,
                period,
                phase,
            } => {
                let w = TAU / period;
                let (s, c) = (w * t + phase).sin_cos();
                Reference {
                    x: centre + radius * Vector2::new(c, s),
                    xdot: radius * w * Vector2::new(-s, c),
                    xddot: -radius * w * w * Vector2::new(c, s),
                }
            }
            Path::Lemniscate {
                centre,
                half_width: a,
                period,
            } => {
                let w = TAU / period;
                let (s, c) = (w * t).sin_cos();
                let (s2, c2) = (2.0 * w * t).sin_cos();
                Reference {
                    x: centre + a * Vector2::new(s, 0.5 * s2),
                    xdot: a * w * Vector2::new(c, c2),
                    xddot: -a * w * w * Vector2::new(s, 2.0 * s2),
                }
            }
            Path::MinJerk {
                from,
                to,
                start,
                duration,
            } => {
                let u = ((t - start) / duration).clamp(0.0, 1.0);
                let moving = t > start && t < start + duration;
                let p = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let v = 30.0 * u * u * (1.0 - u) * (1.0 - u) / duration;
                let a = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (duration * duration);
                let d = to - from;
                Reference {
                    x: from + p * d,
                    xdot: if moving { v * d } else { Vector2::zeros() },
                    xddot: if moving { a * d } else { Vector2::zeros() },
                }
            }
        }
    }

    /// How long the path takes to repeat (or to end, for a point-to-point motion), s.
    pub fn span(&self) -> f64 {
        match *self {
            Path::Circle { period, .. } | Path::Lemniscate { period, .. } => period,
            Path::MinJerk {
                start, duration, ..
            } => start + duration,
        }
    }
}

/// Points at which a path is sampled for its checks and for the targets' list.
const PATH_SAMPLES: usize = 200;

/// The desired end-effector position over time: a set point, a schedule of set points, or a
/// path. Never empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    points: Vec<(f64, Vector2<f64>)>,
    path: Option<Path>,
}

impl Target {
    /// A single static set point.
    pub fn fixed(x: Vector2<f64>) -> Result<Self, TargetError> {
        Self::schedule(&[TargetPoint {
            t: 0.0,
            x: [x[0], x[1]],
        }])
    }

    /// A schedule; points are sorted by time and the first applies from `t = 0`.
    pub fn schedule(points: &[TargetPoint]) -> Result<Self, TargetError> {
        if points.is_empty() {
            return Err(TargetError::Empty);
        }
        for (index, p) in points.iter().enumerate() {
            let bad = |reason: String| TargetError::BadPoint { index, reason };
            if !(p.t.is_finite() && p.t >= 0.0) {
                return Err(bad(format!("time must be finite and >= 0, got {}", p.t)));
            }
            if !p.x.iter().all(|v| v.is_finite()) {
                return Err(bad(format!("position must be finite, got {:?}", p.x)));
            }
        }
        let mut p: Vec<(f64, Vector2<f64>)> = points
            .iter()
            .map(|p| (p.t, Vector2::new(p.x[0], p.x[1])))
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Self {
            points: p,
            path: None,
        })
    }

    /// A path (its parameters checked); [`Target::points`] then samples one period of it.
    pub fn path(path: Path) -> Result<Self, TargetError> {
        let path = path.checked()?;
        let span = path.span();
        let points = (0..=PATH_SAMPLES)
            .map(|k| {
                let t = span * k as f64 / PATH_SAMPLES as f64;
                (t, path.reference(t).x)
            })
            .collect();
        Ok(Self {
            points,
            path: Some(path),
        })
    }

    /// The path, if the target is one.
    pub fn as_path(&self) -> Option<&Path> {
        self.path.as_ref()
    }

    /// `X_d(t)`: on a path its point at `t`; else the last set point whose time has come (the
    /// first one before that).
    pub fn at(&self, t: f64) -> Vector2<f64> {
        match &self.path {
            Some(p) => p.reference(t).x,
            None => self.points[self.index_at(t)].1,
        }
    }

    /// The reference at `t` (set points: zero derivatives).
    pub fn reference(&self, t: f64) -> Reference {
        match &self.path {
            Some(p) => p.reference(t),
            None => Reference {
                x: self.at(t),
                ..Reference::default()
            },
        }
    }

    /// The set points in time order (at least one); for a path, one period of it sampled
    /// (the points every check before a run goes through).
    pub fn points(&self) -> &[(f64, Vector2<f64>)] {
        &self.points
    }

    /// The index of the active point at `t` (for a path, the sample at or before `t` within
    /// its period).
    pub fn index_at(&self, t: f64) -> usize {
        self.points
            .iter()
            .rposition(|(ti, _)| *ti <= t)
            .unwrap_or(0)
    }
}
