//! Set points: a fixed `X_d`, or a schedule of set points over time.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// One set point of a schedule, active from `t` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetPoint {
    /// Start time in s.
    pub t: f64,
    /// Position in m.
    pub x: [f64; 2],
}

/// The desired end-effector position over time (piecewise constant: the paper's targets are static).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    points: Vec<(f64, Vector2<f64>)>,
}

impl Target {
    /// A single static set point.
    pub fn fixed(x: Vector2<f64>) -> Self {
        Self {
            points: vec![(0.0, x)],
        }
    }
    /// A schedule; points are sorted by time and the first applies from `t = 0`.
    pub fn schedule(points: &[TargetPoint]) -> Self {
        let mut p: Vec<(f64, Vector2<f64>)> = points
            .iter()
            .map(|p| (p.t, Vector2::new(p.x[0], p.x[1])))
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        Self { points: p }
    }
    /// `X_d(t)`.
    pub fn at(&self, t: f64) -> Vector2<f64> {
        let mut x = self.points[0].1;
        for (ti, xi) in &self.points {
            if *ti <= t {
                x = *xi;
            }
        }
        x
    }
    /// All set points in order.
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
