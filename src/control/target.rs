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
#[non_exhaustive]
pub enum TargetError {
    /// A schedule with no point.
    #[error("the schedule is empty")]
    Empty,
    /// A trajectory parameter out of its range.
    #[error("{field}: {reason}")]
    Trajectory {
        /// The parameter (`radius`, `period`, ...).
        field: &'static str,
        /// Why.
        reason: String,
    },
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
/// Made only by its checked constructors ([`Trajectory::circle`], [`Trajectory::lemniscate`],
/// [`Trajectory::min_jerk`]), so every one in a program has finite, positive sizes and times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory {
    shape: Shape,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Circle {
        centre: Vector2<f64>,
        radius: f64,
        period: f64,
        phase: f64,
    },
    Lemniscate {
        centre: Vector2<f64>,
        half_width: f64,
        period: f64,
    },
    MinJerk {
        from: Vector2<f64>,
        to: Vector2<f64>,
        start: f64,
        duration: f64,
    },
}

/// `v` if finite and positive, else the error naming `field` (with its unit).
fn positive(field: &'static str, v: f64, unit: &str) -> Result<f64, TargetError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(TargetError::Trajectory {
            field,
            reason: format!("must be finite and > 0 {unit}, got {v}"),
        })
    }
}

/// `v` if every coordinate is finite, else the error naming `field`.
fn finite_point(field: &'static str, v: Vector2<f64>) -> Result<Vector2<f64>, TargetError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(TargetError::Trajectory {
            field,
            reason: format!("must be finite m, got ({}, {})", v[0], v[1]),
        })
    }
}

impl Trajectory {
    /// `c + r (cos w, sin w)`, `w = 2 pi t / period + phase`, counter-clockwise: centre (m),
    /// radius (m, > 0), time per turn (s, > 0), angle at t = 0 (rad, finite).
    pub fn circle(
        centre: Vector2<f64>,
        radius: f64,
        period: f64,
        phase: f64,
    ) -> Result<Self, TargetError> {
        if !phase.is_finite() {
            return Err(TargetError::Trajectory {
                field: "phase",
                reason: format!("must be finite rad, got {phase}"),
            });
        }
        let shape = Shape::Circle {
            centre: finite_point("centre", centre)?,
            radius: positive("radius", radius, "m")?,
            period: positive("period", period, "s")?,
            phase,
        };
        Ok(Self { shape })
    }

    /// Gerono's figure-eight `c + (a sin w, a sin w cos w)`, `w = 2 pi t / period`: the
    /// crossing point (m), half width `a` (m, > 0; half height `a / 2`), time per figure (s).
    pub fn lemniscate(
        centre: Vector2<f64>,
        half_width: f64,
        period: f64,
    ) -> Result<Self, TargetError> {
        let shape = Shape::Lemniscate {
            centre: finite_point("centre", centre)?,
            half_width: positive("half_width", half_width, "m")?,
            period: positive("period", period, "s")?,
        };
        Ok(Self { shape })
    }

    /// Minimum-jerk point-to-point motion from `from` to `to` (m) over
    /// `[start, start + duration]` (s; `start >= 0`, `duration > 0`).
    pub fn min_jerk(
        from: Vector2<f64>,
        to: Vector2<f64>,
        start: f64,
        duration: f64,
    ) -> Result<Self, TargetError> {
        if !(start.is_finite() && start >= 0.0) {
            return Err(TargetError::Trajectory {
                field: "start",
                reason: format!("must be finite and >= 0 s, got {start}"),
            });
        }
        let shape = Shape::MinJerk {
            from: finite_point("from", from)?,
            to: finite_point("to", to)?,
            start,
            duration: positive("duration", duration, "s")?,
        };
        Ok(Self { shape })
    }

    /// Position, velocity and acceleration at `t`.
    pub fn reference(&self, t: f64) -> Reference {
        use std::f64::consts::TAU;
        match self.shape {
            Shape::Circle {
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
            Shape::Lemniscate {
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
            Shape::MinJerk {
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
        match self.shape {
            Shape::Circle { period, .. } | Shape::Lemniscate { period, .. } => period,
            Shape::MinJerk {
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
    path: Option<Trajectory>,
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

    /// A trajectory; [`Target::points`] then samples one period of it.
    pub fn path(path: Trajectory) -> Self {
        let span = path.span();
        let points = (0..=PATH_SAMPLES)
            .map(|k| {
                let t = span * k as f64 / PATH_SAMPLES as f64;
                (t, path.reference(t).x)
            })
            .collect();
        Self {
            points,
            path: Some(path),
        }
    }

    /// The trajectory, if the target is one.
    pub fn as_path(&self) -> Option<&Trajectory> {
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
