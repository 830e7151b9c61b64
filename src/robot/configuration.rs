//! Joint-space bookkeeping: the configuration `q = [theta_1..theta_N, phi_1..phi_N]` in a
//! fixed-size buffer, and the angle wrapping every reading uses.

use super::{BranchTrig, MAX_BRANCHES, ModelError, Real};
use simba::simd::SimdBool;
use std::f64::consts::PI;

/// The angle equal to `a` modulo 2 pi in `[-pi, pi)`: principal values, and the shortest
/// difference between two angles.
pub(crate) fn wrap_to_pi(a: f64) -> f64 {
    if (-PI..PI).contains(&a) {
        return a;
    }
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// [`wrap_to_pi`] lane by lane, with the lanes' own fast path: angles already in `[-pi, pi)`
/// (a step's rotation continued from the last angles) are returned as they are.
pub(crate) fn wrap_to_pi_of<T: Real>(a: T) -> T {
    let inside = a.simd_ge(T::of(-PI)) & a.simd_lt(T::of(PI));
    if inside.all() {
        return a;
    }
    T::from_lanes(|l| wrap_to_pi(a.lane(l)))
}

/// The principal angles at the branches' sines and cosines `trig`, and the same continued
/// from `q_ref` (as [`Configuration::unwrap_near`]), for any scalar: `[theta.., phi..]` each (the
/// analytic runner's angles after a step, one run or four in lanes).
#[allow(clippy::type_complexity)]
pub(crate) fn continued_angles<T: Real>(
    trig: &[BranchTrig<T>],
    q_ref: &[T],
) -> ([T; 2 * MAX_BRANCHES], [T; 2 * MAX_BRANCHES]) {
    let n = trig.len();
    let mut raw = [T::zero(); 2 * MAX_BRANCHES];
    for (i, t) in trig.iter().enumerate() {
        (raw[i], raw[n + i]) = t.principal_angles();
    }
    let mut q = raw;
    for (v, r) in q[..2 * n].iter_mut().zip(q_ref) {
        *v = *r + wrap_to_pi_of(*v - *r);
    }
    (raw, q)
}

/// Joint angles of every branch, `q = [theta_1..theta_N, phi_1..phi_N]`, in a fixed-size buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    n: usize,
    q: [f64; 2 * MAX_BRANCHES],
}

impl Configuration {
    /// All zeros for `n` branches (`n <= MAX_BRANCHES`).
    pub fn zeros(n: usize) -> Result<Self, ModelError> {
        if n > MAX_BRANCHES {
            return Err(ModelError::BadRobotParameter {
                field: "branches",
                reason: format!("at most {MAX_BRANCHES} branches, got {n}"),
            });
        }
        Ok(Self {
            n,
            q: [0.0; 2 * MAX_BRANCHES],
        })
    }
    /// From a slice `[theta..., phi...]` of even length `2n`, `n <= MAX_BRANCHES`.
    pub fn from_slice(q: &[f64]) -> Result<Self, ModelError> {
        if !q.len().is_multiple_of(2) {
            return Err(ModelError::BadRobotParameter {
                field: "q",
                reason: format!(
                    "a configuration has 2 angles per branch, got {} values",
                    q.len()
                ),
            });
        }
        let mut c = Self::zeros(q.len() / 2)?;
        c.q[..q.len()].copy_from_slice(q);
        Ok(c)
    }
    /// Number of branches.
    pub fn n(&self) -> usize {
        self.n
    }
    /// `theta_i` (0-based branch).
    pub fn theta(&self, i: usize) -> f64 {
        self.q[i]
    }
    /// `phi_i` (0-based branch).
    pub fn phi(&self, i: usize) -> f64 {
        self.q[self.n + i]
    }
    /// Set `theta_i` and `phi_i`.
    pub fn set(&mut self, i: usize, theta: f64, phi: f64) {
        self.q[i] = theta;
        self.q[self.n + i] = phi;
    }
    /// The active joints `q_a = [theta_1..theta_N]`.
    pub fn active(&self) -> &[f64] {
        &self.q[..self.n]
    }
    /// The whole `q` as a slice of length `2N`.
    pub fn as_slice(&self) -> &[f64] {
        &self.q[..2 * self.n]
    }
    /// Mutable `q`.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.q[..2 * self.n]
    }
    /// Shift every angle by a multiple of 2 pi so that it is the nearest to `reference`:
    /// keeps `q` continuous along a run (the network of eq. 16 is fed `q`).
    pub fn unwrap_near(&mut self, reference: &Configuration) {
        for (v, r) in self.q[..2 * self.n]
            .iter_mut()
            .zip(&reference.q[..2 * self.n])
        {
            *v = *r + wrap_to_pi(*v - *r);
        }
    }
}
