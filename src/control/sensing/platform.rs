//! The camera and encoders of a platform robot (feature `sensing`): the camera sees the pose
//! `(x, y, psi)`, the encoders all 2k joint angles, each a [`super::Channel`] with seeded noise.

use super::super::platform::PlatformObservation;
use super::{Channel, ChannelState, PlatformSensing, SensingError};

/// A camera for the platform's pose and encoders for its joints.
///
/// The camera's `noise` and `step` are in metres; the orientation it estimates from markers
/// about the characteristic length `L` apart gets `noise / L` and `step / L` radians.
#[derive(Debug, Clone)]
pub struct PlatformSensorModel {
    position: ChannelState,
    angle: ChannelState,
    encoders: ChannelState,
}

impl PlatformSensorModel {
    /// The sensors of a robot with `k` branches and characteristic length `length` (m, > 0),
    /// sampled at a control period of `control_s` s, the noise seeded by `seed` (position,
    /// encoders and orientation on their own streams).
    pub fn new(
        camera: Channel,
        encoders: Channel,
        (k, length): (usize, f64),
        control_s: f64,
        seed: u64,
    ) -> Result<Self, SensingError> {
        let (camera, encoders) = super::model::checked(camera, encoders, control_s)?;
        if !(length.is_finite() && length > 0.0) {
            return Err(SensingError {
                field: "characteristic_length".into(),
                reason: format!("must be finite and > 0 m, got {length}"),
            });
        }
        let angular = Channel {
            noise: camera.noise / length,
            step: camera.step / length,
            ..camera
        };
        Ok(Self {
            position: ChannelState::new(camera, 2, control_s, seed, 0),
            angle: ChannelState::new(angular, 1, control_s, seed, 2),
            encoders: ChannelState::new(encoders, 2 * k, control_s, seed, 1),
        })
    }
}

impl PlatformSensing for PlatformSensorModel {
    fn measure(&mut self, truth: &PlatformObservation) -> PlatformObservation {
        let mut obs = *truth;
        let (p, v) = self
            .position
            .sample(&truth.x.as_slice()[..2], &truth.xdot.as_slice()[..2]);
        (obs.x[0], obs.x[1], obs.xdot[0], obs.xdot[1]) = (p[0], p[1], v[0], v[1]);
        let (a, w) = self.angle.sample(&[truth.x[2]], &[truth.xdot[2]]);
        (obs.x[2], obs.xdot[2]) = (a[0], w[0]);
        let (q, qdot) = self
            .encoders
            .sample(truth.q.as_slice(), truth.qdot.as_slice());
        obs.q.as_mut_slice().copy_from_slice(q);
        obs.qdot.as_mut_slice().copy_from_slice(qdot);
        obs
    }
}
