//! The robot frame in the world: a rigid placement and the rotations between the two.

use nalgebra::Vector2;

/// A rigid placement of the robot frame in the world.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BasePose {
    /// Translation of the robot frame, m.
    #[serde(deserialize_with = "crate::robot::exact::array")]
    pub translation: [f64; 2],
    /// Rotation of the robot frame, rad.
    pub angle: f64,
}

impl BasePose {
    /// Checks that every value is finite.
    pub fn new(translation: [f64; 2], angle: f64) -> Result<Self, super::EngineError> {
        if !(translation.iter().all(|v| v.is_finite()) && angle.is_finite()) {
            return Err(super::error::setting("base_pose", "must be finite"));
        }
        Ok(Self { translation, angle })
    }
    /// Robot-frame point to world.
    pub fn to_world(&self, p: &Vector2<f64>) -> Vector2<f64> {
        self.rotate(p) + Vector2::from(self.translation)
    }
    /// Robot-frame direction to world.
    pub fn rotate(&self, v: &Vector2<f64>) -> Vector2<f64> {
        rotate(self.angle, v)
    }
    /// World direction to robot frame.
    pub fn unrotate(&self, v: &Vector2<f64>) -> Vector2<f64> {
        rotate(-self.angle, v)
    }
}

/// `v` turned by `angle`.
pub(crate) fn rotate(angle: f64, v: &Vector2<f64>) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c * v[0] - s * v[1], s * v[0] + c * v[1])
}
