//! Disturbances from outside the loop, the same on both models: force pulses and steps on the
//! end effector, and a payload picked up mid-run.

use super::SetupError;
use super::error::setting;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// One disturbance. Flat (a `kind` and its fields) so that a scene error names the field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// `force` (on the end effector, in the robot frame) or `payload` (a point mass added at
    /// the end effector, moving with it: no impulse).
    pub kind: DisturbanceKind,
    /// When it starts, s.
    pub start: f64,
    /// How long a force lasts, s (absent: a step to the end of the run).
    #[serde(default)]
    pub duration: Option<f64>,
    /// The force, N (`force`).
    #[serde(default, deserialize_with = "crate::robot::exact::option")]
    pub force: Option<[f64; 2]>,
    /// The mass picked up, kg (`payload`).
    #[serde(default)]
    pub mass: Option<f64>,
}

/// What a disturbance does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum DisturbanceKind {
    /// A force on the end effector.
    Force,
    /// A payload picked up.
    Payload,
}

/// Checked disturbances of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Disturbances {
    forces: Vec<(f64, f64, Vector2<f64>)>,
    payloads: Vec<(f64, f64)>,
}

impl Disturbances {
    /// Checks each entry (index `i` in errors as `disturbance[i].field`).
    pub fn new(list: &[Disturbance]) -> Result<Self, SetupError> {
        let mut d = Self::default();
        for (i, e) in list.iter().enumerate() {
            let bad = |f: &str, why: String| setting_at(i, f, why);
            if !(e.start.is_finite() && e.start >= 0.0) {
                return Err(bad(
                    "start",
                    format!("must be finite and >= 0, got {}", e.start),
                ));
            }
            match e.kind {
                DisturbanceKind::Force => {
                    let f = e
                        .force
                        .ok_or_else(|| bad("force", "missing: a force needs it".into()))?;
                    if !f.iter().all(|v| v.is_finite()) {
                        return Err(bad("force", format!("must be finite, got {f:?}")));
                    }
                    let end = match e.duration {
                        Some(t) if t.is_finite() && t > 0.0 => e.start + t,
                        Some(t) => {
                            return Err(bad(
                                "duration",
                                format!("must be finite and > 0, got {t}"),
                            ));
                        }
                        None => f64::INFINITY,
                    };
                    d.forces.push((e.start, end, Vector2::from(f)));
                }
                DisturbanceKind::Payload => {
                    let m = e
                        .mass
                        .ok_or_else(|| bad("mass", "missing: a payload needs it".into()))?;
                    if !(m.is_finite() && m > 0.0) {
                        return Err(bad("mass", format!("must be finite and > 0, got {m}")));
                    }
                    d.payloads.push((e.start, m));
                }
            }
        }
        Ok(d)
    }

    /// Whether there is nothing to apply.
    pub fn is_empty(&self) -> bool {
        self.forces.is_empty() && self.payloads.is_empty()
    }

    /// The total force on the end effector over the step starting at `t`, N (robot frame).
    pub fn force_at(&self, t: f64) -> Vector2<f64> {
        self.forces
            .iter()
            .filter(|(s, e, _)| *s <= t && t < *e)
            .map(|(_, _, f)| *f)
            .sum()
    }

    /// The payload mass picked up by time `t`, kg.
    pub fn payload_at(&self, t: f64) -> f64 {
        self.payloads
            .iter()
            .filter(|(s, _)| *s <= t)
            .map(|(_, m)| m)
            .sum()
    }

    /// The times something starts or ends, with a line saying what (for recordings).
    pub fn events(&self) -> Vec<(f64, String)> {
        let mut e: Vec<(f64, String)> = Vec::new();
        for (s, end, f) in &self.forces {
            e.push((
                *s,
                format!("force ({:.3}, {:.3}) N on the end effector", f.x, f.y),
            ));
            if end.is_finite() {
                e.push((*end, "force released".into()));
            }
        }
        for (s, m) in &self.payloads {
            e.push((*s, format!("payload of {m} kg picked up")));
        }
        e.sort_by(|a, b| a.0.total_cmp(&b.0));
        e
    }
}

fn setting_at(i: usize, f: &str, why: String) -> SetupError {
    setting(format!("disturbance[{i}].{f}"), why)
}
