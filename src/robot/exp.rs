//! The exponential written once over the scalar ([`exp_of`]), so that the network's
//! activations (eq. 9) of four samples in SIMD lanes are one instruction stream and each lane's
//! bits are its scalar run's (libm's `exp`, called lane by lane, was a twenty-fifth of a lane
//! step).
//!
//! The method is Cephes' `exp` (S. L. Moshier, *Methods and Programs for Mathematical
//! Functions*, 1989): `x = n ln 2 + r` with `n` the nearest integer (rounded by adding and
//! subtracting `1.5 * 2^52`, correctly rounded operations) and `ln 2` in two parts, `e^r =
//! 1 + 2 r P(r^2) / (Q(r^2) - r P(r^2))` (a Pade form), then `2^n` in two exact factors so that
//! results near overflow and in the subnormal range are rounded once. Only correctly rounded
//! operations, selections and exact integer scalings, so lanes cannot differ from the scalar.

use super::Real;

/// `ln 2` in two parts: `C1` exact in few bits, `C1 + C2` to double precision (Cephes).
#[allow(clippy::excessive_precision)]
const LN2_HI: f64 = 6.93145751953125E-1;
#[allow(clippy::excessive_precision)]
const LN2_LO: f64 = 1.42860682030941723212E-6;
/// Numerator coefficients in `r^2`, highest power first (Cephes).
#[allow(clippy::excessive_precision)]
const P: [f64; 3] = [
    1.26177193074810590878E-4,
    3.02994407707441961300E-2,
    9.99999999999999999910E-1,
];
/// Denominator coefficients in `r^2`, highest power first (Cephes).
#[allow(clippy::excessive_precision)]
const Q: [f64; 4] = [
    3.00198505138664455042E-6,
    2.52448340349684104192E-3,
    2.27265548208155028766E-1,
    2.00000000000000000009E0,
];
/// Above it `e^x` overflows (ln of the largest `f64`).
#[allow(clippy::excessive_precision)]
const MAX_ARGUMENT: f64 = 7.09782712893383996843E2;
/// Below it `e^x` rounds to zero (ln of half the smallest subnormal).
const MIN_ARGUMENT: f64 = -745.2;
/// Adding and subtracting it rounds a value below `2^51` to the nearest integer.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// `e^x`, lane by lane: within a few ulp of the correctly rounded value (2 from libm's over the
/// test's draws), `+inf` above 709.78, `0` below -745.2, NaN for NaN.
pub fn exp_of<T: Real>(x: T) -> T {
    let overflow = x.simd_gt(T::of(MAX_ARGUMENT));
    let underflow = x.simd_lt(T::of(MIN_ARGUMENT));
    // Arguments kept finite and in range for the reduction (selections, so NaN stays NaN).
    let v = T::of(MAX_ARGUMENT).select(overflow, T::of(MIN_ARGUMENT).select(underflow, x));
    let n = (v * T::of(std::f64::consts::LOG2_E) + T::of(ROUNDER)) - T::of(ROUNDER);
    let r = (v - n * T::of(LN2_HI)) - n * T::of(LN2_LO);
    let rr = r * r;
    let p = r * P.iter().fold(T::zero(), |acc, c| acc * rr + T::of(*c));
    let q = Q.iter().fold(T::zero(), |acc, c| acc * rr + T::of(*c));
    let e = T::one() + T::of(2.0) * (p / (q - p));
    let (low, high) = power_of_two_factors(n);
    let e = e * low * high;
    T::of(f64::INFINITY).select(overflow, T::zero().select(underflow, e))
}

/// `2^n` as two normal powers of two whose product is `2^n` (`n` an integer within
/// [-1075, 1025]; 1 for a NaN lane).
fn power_of_two_factors<T: Real>(n: T) -> (T, T) {
    let power = |k: i64| f64::from_bits(((k + 1023) as u64) << 52);
    let split = |l: usize| {
        // A saturating cast: a NaN lane gives 0, a lane out of range is clamped.
        let k = (n.lane(l) as i64).clamp(-2044, 2046);
        let half = k / 2;
        (half, k - half)
    };
    (
        T::from_lanes(|l| power(split(l).0)),
        T::from_lanes(|l| power(split(l).1)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{F64x4, LANES};

    /// Representable `f64` between two positive values.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn exp_is_within_two_ulp_of_libm() {
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut worst = 0;
        for k in 0..400_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            // Mostly the network's range (-50, 1), the rest up to the limits.
            let x = match k % 4 {
                0 => -708.0 + 1417.0 * u,
                _ => -50.0 + 51.0 * u,
            };
            worst = worst.max(ulps(exp_of(x), x.exp()));
        }
        println!("exp_of: largest difference from libm {worst} ulp");
        // Measured 2 ulp.
        assert!((1..=4).contains(&worst), "{worst}");
    }

    #[test]
    fn exp_keeps_libm_special_values() {
        for x in [
            0.0, -0.0, 1.0, -1.0, 709.7, 709.78, -708.0, -720.0, -745.0, 1e-300,
        ] {
            let (ours, libm) = (exp_of(x), x.exp());
            assert!(ulps(ours, libm) <= 1, "exp({x}): {ours} against {libm}");
        }
        assert_eq!(exp_of(0.0), 1.0);
        assert_eq!(exp_of(710.0), f64::INFINITY);
        assert_eq!(exp_of(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp_of(-746.0), 0.0);
        assert_eq!(exp_of(f64::NEG_INFINITY), 0.0);
        assert!(exp_of(f64::NAN).is_nan());
    }

    #[test]
    fn exp_in_lanes_gives_each_lane_its_scalar_bits() {
        let xs = [[-0.5, 3.0, -720.0, f64::NAN], [709.0, -1e-9, 0.0, -40.0]];
        for x in &xs {
            let lanes = exp_of(F64x4::from(*x));
            for (l, v) in x.iter().enumerate().take(LANES) {
                let scalar = exp_of(*v);
                assert_eq!(lanes.lane(l).to_bits(), scalar.to_bits(), "lane {l}");
            }
        }
    }
}
