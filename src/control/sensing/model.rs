//! The camera and encoder models (feature `sensing`): sampled, delayed, noisy, quantized
//! positions and estimated velocities, with seeded noise; for every kind of robot (the camera
//! of a platform also sees its orientation).

use super::{Channel, Observation, Sensing, VelocityEstimator};
use crate::robot::MAX_BRANCHES;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

/// Values per channel: 2 for the camera's position, 2N joint angles for the encoders.
const WIDTH: usize = 2 * MAX_BRANCHES;
type Values = [f64; WIDTH];

/// The running state of one channel: the frames in flight and the velocity estimator.
#[derive(Debug, Clone)]
pub struct ChannelState {
    spec: Channel,
    n: usize,
    /// Frame time, s.
    frame_s: f64,
    /// Low-pass coefficient of the difference estimator.
    smoothing: f64,
    samples: u64,
    /// (measured positions, true velocities) of the frames in flight, oldest first.
    frames: VecDeque<(Values, Values)>,
    position: Values,
    velocity: Values,
    previous: Option<Values>,
    rng: ChaCha8Rng,
}

impl ChannelState {
    /// A channel of `n` values sampled every `spec.period` control periods of `control_s`
    /// seconds, its noise drawn from stream `stream` of `seed`.
    pub fn new(spec: Channel, n: usize, control_s: f64, seed: u64, stream: u64) -> Self {
        let frame_s = f64::from(spec.period) * control_s;
        let smoothing = match spec.velocity {
            VelocityEstimator::Difference { cutoff_hz } => {
                1.0 - (-std::f64::consts::TAU * cutoff_hz * frame_s).exp()
            }
            _ => 1.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self {
            spec,
            n: n.min(WIDTH),
            frame_s,
            smoothing,
            samples: 0,
            frames: VecDeque::with_capacity(spec.latency as usize + 2),
            position: [0.0; WIDTH],
            velocity: [0.0; WIDTH],
            previous: None,
            rng,
        }
    }

    fn quantize(&self, v: f64) -> f64 {
        if self.spec.step > 0.0 {
            (v / self.spec.step).round() * self.spec.step
        } else {
            v
        }
    }

    /// One control sample of the true positions `p` and velocities `v`: the measured positions
    /// and the estimated velocities (held between frames).
    pub fn sample(&mut self, p: &[f64], v: &[f64]) -> (&[f64], &[f64]) {
        let n = self.n;
        if self.samples.is_multiple_of(u64::from(self.spec.period)) {
            let mut seen: Values = [0.0; WIDTH];
            let mut rate: Values = [0.0; WIDTH];
            for i in 0..n {
                let noise = if self.spec.noise > 0.0 {
                    self.spec.noise
                        * <StandardNormal as Distribution<f64>>::sample(
                            &StandardNormal,
                            &mut self.rng,
                        )
                } else {
                    0.0
                };
                seen[i] = self.quantize(p[i] + noise);
                rate[i] = v[i];
            }
            self.frames.push_back((seen, rate));
            if self.frames.len() > self.spec.latency as usize + 1 {
                self.frames.pop_front();
            }
            if let Some(&(delivered, true_rate)) = self.frames.front() {
                self.deliver(&delivered, &true_rate);
            }
        }
        self.samples += 1;
        (&self.position[..n], &self.velocity[..n])
    }

    /// A frame reaches the law: its positions, and the velocity estimate updated with them.
    fn deliver(&mut self, p: &Values, true_rate: &Values) {
        let (n, t) = (self.n, self.frame_s);
        match self.spec.velocity {
            VelocityEstimator::Ideal => self.velocity[..n].copy_from_slice(&true_rate[..n]),
            VelocityEstimator::Difference { .. } => {
                if let Some(prev) = self.previous {
                    for i in 0..n {
                        let raw = (p[i] - prev[i]) / t;
                        self.velocity[i] += self.smoothing * (raw - self.velocity[i]);
                    }
                }
            }
            VelocityEstimator::AlphaBeta { alpha, beta } => {
                let est = self.previous.unwrap_or(*p);
                let mut next = est;
                for i in 0..n {
                    let predicted = est[i] + t * self.velocity[i];
                    let r = p[i] - predicted;
                    next[i] = predicted + alpha * r;
                    self.velocity[i] += beta * r / t;
                }
                // The filter's own position estimate is its memory; the law gets the frame.
                self.previous = Some(next);
                self.position[..n].copy_from_slice(&p[..n]);
                return;
            }
        }
        self.previous = Some(*p);
        self.position[..n].copy_from_slice(&p[..n]);
    }
}

/// The camera and encoder channels checked, and the control period (s, > 0).
fn checked(
    camera: Channel,
    encoders: Channel,
    control_s: f64,
) -> Result<(Channel, Channel), super::SensingError> {
    let camera = camera.checked("camera")?;
    let encoders = encoders.checked("encoders")?;
    if !(control_s.is_finite() && control_s > 0.0) {
        return Err(super::SensingError {
            field: "control_period".into(),
            reason: format!("must be finite and > 0 s, got {control_s}"),
        });
    }
    Ok((camera, encoders))
}

/// A camera for `X` and encoders for `q`, each a [`Channel`]. The camera's `noise` and
/// `step` are in metres on the position; a coordinate beyond it (a platform's orientation,
/// estimated from markers about the characteristic length `L` apart) gets them divided by its
/// task scale ([`crate::robot::Mechanism::task_scale`]: `noise / L` radians).
#[derive(Debug, Clone)]
pub struct SensorModel<const D: usize = 2> {
    camera: ChannelState,
    /// The camera's channel for the coordinates beyond the position (none for a point robot).
    angle: Option<ChannelState>,
    encoders: ChannelState,
}

impl<const D: usize> SensorModel<D> {
    /// The camera and encoders of a robot with `n` branches and task scale `scale` (each
    /// finite and > 0), sampled at a control period of `control_s` seconds, the noise seeded by
    /// `seed` (camera position, encoders and orientation on their own streams, so switching one
    /// off leaves the others' draws as they were).
    pub fn new(
        camera: Channel,
        encoders: Channel,
        (n, scale): (usize, &nalgebra::SVector<f64, D>),
        control_s: f64,
        seed: u64,
    ) -> Result<Self, super::SensingError> {
        let (camera, encoders) = checked(camera, encoders, control_s)?;
        if let Some(l) = scale.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
            return Err(super::SensingError {
                field: "characteristic_length".into(),
                reason: format!("must be finite and > 0 m, got {l}"),
            });
        }
        // One orientation channel: the coordinates beyond the position share the third's scale.
        let angle = (D > 2).then(|| {
            let length = scale[D - 1];
            let angular = Channel {
                noise: camera.noise / length,
                step: camera.step / length,
                ..camera
            };
            ChannelState::new(angular, D - 2, control_s, seed, 2)
        });
        Ok(Self {
            camera: ChannelState::new(camera, 2.min(D), control_s, seed, 0),
            angle,
            encoders: ChannelState::new(encoders, 2 * n, control_s, seed, 1),
        })
    }
}

impl<const D: usize> Sensing<D> for SensorModel<D> {
    fn measure(&mut self, truth: &Observation<D>) -> Observation<D> {
        let mut obs = *truth;
        self.measure_into(truth, &mut obs);
        obs
    }

    fn measure_into(&mut self, truth: &Observation<D>, obs: &mut Observation<D>) {
        *obs = *truth;
        let planar = 2.min(D);
        let (x, xdot) = self.camera.sample(
            &truth.x.as_slice()[..planar],
            &truth.xdot.as_slice()[..planar],
        );
        obs.x.as_mut_slice()[..planar].copy_from_slice(x);
        obs.xdot.as_mut_slice()[..planar].copy_from_slice(xdot);
        if let Some(angle) = self.angle.as_mut() {
            let (a, w) = angle.sample(
                &truth.x.as_slice()[planar..],
                &truth.xdot.as_slice()[planar..],
            );
            obs.x.as_mut_slice()[planar..].copy_from_slice(a);
            obs.xdot.as_mut_slice()[planar..].copy_from_slice(w);
        }
        let (q, qdot) = self
            .encoders
            .sample(truth.q.as_slice(), truth.qdot.as_slice());
        obs.q.as_mut_slice().copy_from_slice(q);
        obs.qdot.as_mut_slice().copy_from_slice(qdot);
    }
}
