//! Shared test helpers: a deterministic RNG and random well-conditioned states of a preset.
#![allow(dead_code)]

use nalgebra::Vector2;
use parallel_npd::robot::Robot;

/// xorshift64*: deterministic, no dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub const PRESETS: [&str; 3] = ["paper", "five_bar", "four_branch"];

/// Random `(X, X')` near the preset's home, each with every branch reachable, away from branch
/// singularities and with a well-conditioned S.
pub fn random_states(name: &str, count: usize, seed: u64) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    let robot = Robot::preset(name).unwrap();
    let home = Robot::preset_home(name).unwrap();
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    while out.len() < count {
        let x = home + Vector2::new(rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04));
        let Ok(q) = robot.ik(&x) else { continue };
        let s = robot.singularity(&q);
        if s.cond_s > 20.0 || s.min_abs_sin_phi < 0.2 {
            continue;
        }
        let v = Vector2::new(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
        out.push((x, v));
    }
    out
}
