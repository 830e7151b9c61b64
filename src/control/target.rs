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

/// The desired end-effector position over time (piecewise constant: the paper's targets are
/// static). Never empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    points: Vec<(f64, Vector2<f64>)>,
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
        Ok(Self { points: p })
    }

    /// `X_d(t)`: the last point whose time has come (the first one before that).
    pub fn at(&self, t: f64) -> Vector2<f64> {
        self.points[self.index_at(t)].1
    }

    /// The reference at `t` (set points: zero derivatives).
    pub fn reference(&self, t: f64) -> Reference {
        Reference {
            x: self.at(t),
            ..Reference::default()
        }
    }

    /// All set points in time order (at least one).
    pub fn points(&self) -> &[(f64, Vector2<f64>)] {
        &self.points
    }

    /// The index of the active point at `t`.
    pub fn index_at(&self, t: f64) -> usize {
        self.points
            .iter()
            .rposition(|(ti, _)| *ti <= t)
            .unwrap_or(0)
    }
}
