//! Time integration: classic fixed-step RK4 and adaptive Dormand-Prince 5(4) for reference
//! solutions. Both work on flat `f64` state vectors, so a controller's internal state (the neural
//! weights of eq. 20) integrates together with the robot. Work buffers are allocated once, at
//! construction; a step never allocates.

use crate::robot::Real;

/// A first-order system `y' = f(t, y)`, its state of scalars `T` (`f64`, or four systems in
/// SIMD lanes: see [`crate::robot::Real`]).
pub trait OdeSystem<T = f64> {
    /// Error a right-hand side may report (a singular configuration, a non-finite value).
    type Error;
    /// Writes `f(t, y)` into `dy`.
    fn rhs(&mut self, t: f64, y: &[T], dy: &mut [T]) -> Result<(), Self::Error>;
}

/// Classic fourth-order Runge-Kutta with preallocated stages.
#[derive(Debug, Clone)]
pub struct Rk4<T = f64> {
    k: [Vec<T>; 4],
    tmp: Vec<T>,
}

impl<T: Real> Rk4<T> {
    /// Buffers for a state of dimension `dim`.
    pub fn new(dim: usize) -> Self {
        Self {
            k: std::array::from_fn(|_| vec![T::zero(); dim]),
            tmp: vec![T::zero(); dim],
        }
    }

    /// One step of size `h` from `(t, y)`; `y` is updated in place.
    pub fn step<S: OdeSystem<T>>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &mut [T],
        h: f64,
    ) -> Result<(), S::Error> {
        self.step_with_first(sys, t, y, h, |sys, y, k1| sys.rhs(t, y, k1))
    }

    /// As [`Rk4::step`] with the first stage `k1 = f(t, y)` written by `first` (a caller that
    /// already knows it, or part of it, saves an evaluation).
    pub fn step_with_first<S: OdeSystem<T>>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &mut [T],
        h: f64,
        first: impl FnOnce(&mut S, &[T], &mut [T]) -> Result<(), S::Error>,
    ) -> Result<(), S::Error> {
        let [k1, k2, k3, k4] = &mut self.k;
        let tmp = &mut self.tmp;
        first(sys, y, k1)?;
        axpy_into(tmp, y, T::of(0.5 * h), k1);
        sys.rhs(t + 0.5 * h, tmp, k2)?;
        axpy_into(tmp, y, T::of(0.5 * h), k2);
        sys.rhs(t + 0.5 * h, tmp, k3)?;
        axpy_into(tmp, y, T::of(h), k3);
        sys.rhs(t + h, tmp, k4)?;
        let (sixth, two) = (T::of(h / 6.0), T::of(2.0));
        for i in 0..y.len() {
            y[i] += sixth * (k1[i] + two * k2[i] + two * k3[i] + k4[i]);
        }
        Ok(())
    }
}

fn axpy_into<T: Real>(out: &mut [T], y: &[T], a: T, k: &[T]) {
    for ((o, yi), ki) in out.iter_mut().zip(y).zip(k) {
        *o = *yi + a * *ki;
    }
}

/// Dormand-Prince 5(4) with local extrapolation and a standard step-size controller.
#[derive(Debug, Clone)]
pub struct Dopri5 {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest number of accepted plus rejected steps in one [`Dopri5::integrate`] call.
    pub max_steps: usize,
    h: f64,
    k: [Vec<f64>; 7],
    tmp: Vec<f64>,
    y_new: Vec<f64>,
}

/// Why an adaptive integration stopped early.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Dopri5Error<E> {
    /// The right-hand side failed.
    Rhs(E),
    /// More than `max_steps` were needed.
    TooManySteps {
        /// Time reached.
        t: f64,
    },
    /// The step size underflowed (stiffness or a singularity).
    StepTooSmall {
        /// Time reached.
        t: f64,
    },
}

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order minus fourth-order weights (the error estimate).
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

impl Dopri5 {
    /// Buffers for `dim` components and the tolerances.
    pub fn new(dim: usize, rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            max_steps: 1_000_000,
            h: 0.0,
            k: std::array::from_fn(|_| vec![0.0; dim]),
            tmp: vec![0.0; dim],
            y_new: vec![0.0; dim],
        }
    }

    /// Integrates `y` from `t0` to exactly `t1`; the step size carries over between calls.
    /// Returns the number of accepted steps.
    pub fn integrate<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
    ) -> Result<usize, Dopri5Error<S::Error>> {
        let span = t1 - t0;
        if span <= 0.0 {
            return Ok(0);
        }
        if self.h <= 0.0 {
            self.h = (span * 1e-3).min(1e-4);
        }
        let mut t = t0;
        let mut accepted = 0;
        let mut have_k1 = false;
        for _ in 0..self.max_steps {
            if t >= t1 {
                return Ok(accepted);
            }
            let last = t + self.h >= t1;
            let h = if last { t1 - t } else { self.h };
            if !have_k1 {
                sys.rhs(t, y, &mut self.k[0]).map_err(Dopri5Error::Rhs)?;
            }
            let err = self.stages(sys, t, h, y)?;
            if !err.is_finite() {
                self.h *= 0.2;
                have_k1 = false;
                continue;
            }
            let factor = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            if err <= 1.0 {
                t = if last { t1 } else { t + h };
                y.copy_from_slice(&self.y_new);
                // First-same-as-last: stage 7 is f(t + h, y_new).
                let (first, rest) = self.k.split_at_mut(1);
                first[0].copy_from_slice(&rest[5]);
                have_k1 = true;
                accepted += 1;
                if !last {
                    self.h = h * factor;
                }
            } else {
                self.h = h * factor.min(1.0);
                have_k1 = true; // k1 still valid for the same (t, y)
            }
            if self.h < 1e-14 * t1.abs().max(1.0) {
                return Err(Dopri5Error::StepTooSmall { t });
            }
        }
        Err(Dopri5Error::TooManySteps { t })
    }

    /// Stages 2..7 of one step of `h` from `(t, y)` (stage 1 in `k[0]`): the fifth-order
    /// solution into `y_new`, and the RMS of the embedded error estimate scaled by the
    /// tolerances.
    fn stages<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &[f64],
    ) -> Result<f64, Dopri5Error<S::Error>> {
        for s in 1..7 {
            for (i, (tmp, yi)) in self.tmp.iter_mut().zip(y.iter()).enumerate() {
                *tmp = yi
                    + h * A[s][..s]
                        .iter()
                        .zip(&self.k)
                        .map(|(a, k)| a * k[i])
                        .sum::<f64>();
            }
            if s == 6 {
                self.y_new.copy_from_slice(&self.tmp);
            }
            let (_, after) = self.k.split_at_mut(s);
            sys.rhs(t + C[s] * h, &self.tmp, &mut after[0])
                .map_err(Dopri5Error::Rhs)?;
        }
        let mut err2 = 0.0;
        for (i, (yi, yn)) in y.iter().zip(&self.y_new).enumerate() {
            let e: f64 = h * E.iter().zip(&self.k).map(|(e, k)| e * k[i]).sum::<f64>();
            let sc = self.atol + self.rtol * yi.abs().max(yn.abs());
            err2 += (e / sc) * (e / sc);
        }
        Ok((err2 / y.len() as f64).sqrt())
    }
}
