//! The four-quadrant arctangent written once over the scalar ([`atan2_of`]), so that the
//! principal joint angles of four samples in SIMD lanes are one instruction stream and each
//! lane's bits are its scalar run's (libm's `atan2`, called lane by lane, was a tenth of a
//! lane step).
//!
//! The method is Cephes' `atan` (S. L. Moshier, *Methods and Programs for Mathematical
//! Functions*, 1989): the argument reduced to `|t| <= 0.66` by `atan z = pi/4 +
//! atan((z - 1)/(z + 1))` or `pi/2 - atan(1/z)`, then a (4, 5) rational approximation of
//! `(atan t - t)/t^3` in `t^2`, the reduction's constant carried in two parts. Here the
//! reduced argument is formed from `y` and `x` directly (one division, not a division of the
//! ratio `y/x`), and the quadrant by the signs of `x` and `y` (signed zeros as C's `atan2`).
//! Only correctly rounded operations and selections, so lanes cannot differ from the scalar.

use super::Real;

/// `tan(3 pi / 8)`: above it the reduction by `pi/2 - atan(1/z)`.
#[allow(clippy::excessive_precision)]
const TAN_3PI_8: f64 = 2.41421356237309504880;
/// Below it no reduction.
const NO_REDUCTION: f64 = 0.66;
/// `pi/2 - FRAC_PI_2` as `f64`: the low part of `pi/2`.
#[allow(clippy::excessive_precision)]
const PI_2_LO: f64 = 6.123233995736765886130E-17;
/// Numerator coefficients of `(atan t - t)/t^3` in `t^2`, highest power first (Cephes).
#[allow(clippy::excessive_precision)]
const P: [f64; 5] = [
    -8.750608600031904122785E-1,
    -1.615753718733365076637E1,
    -7.500855792314704667340E1,
    -1.228866684490136173410E2,
    -6.485021904942025371773E1,
];
/// Denominator coefficients after the leading 1 (monic), highest power first (Cephes).
#[allow(clippy::excessive_precision)]
const Q: [f64; 5] = [
    2.485846490142306297962E1,
    1.650270098316988542046E2,
    4.328810604912902668951E2,
    4.853903996359136964868E2,
    1.945506571482613964425E2,
];

/// `atan2(y, x)` in `(-pi, pi]`, lane by lane: within 2 ulp of the correctly rounded value
/// (the test measures the largest difference from libm's), the signs of zeros as C's `atan2`
/// (`atan2(+-0, -0) = +-pi`), both infinite giving the odd multiples of `pi/4`, NaN for NaN.
pub fn atan2_of<T: Real>(y: T, x: T) -> T {
    let (ax, ay) = (x.simd_abs(), y.simd_abs());
    let both_infinite = ax.simd_eq(T::of(f64::INFINITY)) & ay.simd_eq(T::of(f64::INFINITY));
    let (ax, ay) = (
        T::one().select(both_infinite, ax),
        T::one().select(both_infinite, ay),
    );
    let r = first_quadrant(ay, ax);
    let x_negative = T::one().simd_copysign(x).simd_lt(T::zero());
    let pi = T::of(std::f64::consts::PI);
    let r = ((pi - r) + T::of(2.0 * PI_2_LO)).select(x_negative, r);
    r.simd_copysign(y)
}

/// `atan(ay / ax)` in `[0, pi/2]` for `ay, ax >= 0` (NaN for NaN, 0 for both zero).
fn first_quadrant<T: Real>(ay: T, ax: T) -> T {
    let steep = ay.simd_gt(T::of(TAN_3PI_8) * ax);
    let flat = ay.simd_le(T::of(NO_REDUCTION) * ax);
    // atan(ay/ax) = base + atan(num/den) in each range.
    let num = (T::zero() - ax).select(steep, ay.select(flat, ay - ax));
    let den = ay.select(steep, ax.select(flat, ay + ax));
    let den = T::one().select(den.simd_eq(T::zero()), den);
    // The base angle of the range and its low part (pi/2's, half of it, none).
    let by_range = |steep_value: f64, middle_value: f64| {
        T::of(steep_value).select(steep, T::zero().select(flat, T::of(middle_value)))
    };
    let base = by_range(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_4);
    let lo = by_range(PI_2_LO, 0.5 * PI_2_LO);
    let t = num / den;
    let z = t * t;
    let p = P.iter().fold(T::zero(), |acc, c| acc * z + T::of(*c));
    let q = Q.iter().fold(T::one(), |acc, c| acc * z + T::of(*c));
    base + ((t * (z * p / q) + t) + lo)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{F64x4, LANES};

    /// Representable `f64` between `a` and `b` (of one sign, both finite): units in the last
    /// place.
    fn ulps(a: f64, b: f64) -> u64 {
        match a.is_sign_negative() == b.is_sign_negative() {
            true => a.to_bits().abs_diff(b.to_bits()),
            false => u64::MAX,
        }
    }

    /// A small reproducible generator (xorshift), uniform in [0, 1).
    fn uniform(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn atan2_is_within_two_ulp_of_libm_in_every_quadrant() {
        let mut state = 0x9e37_79b9_7f4a_7c15;
        let mut worst = 0;
        for _ in 0..400_000 {
            let angle = std::f64::consts::PI * (2.0 * uniform(&mut state) - 1.0);
            let radius = 10f64.powf(8.0 * uniform(&mut state) - 4.0);
            let (y, x) = (radius * angle.sin(), radius * angle.cos());
            worst = worst.max(ulps(atan2_of(y, x), y.atan2(x)));
        }
        println!("atan2_of: largest difference from libm {worst} ulp");
        // Measured 1 ulp (libm's is correctly rounded: ours is faithful).
        assert!((1..=2).contains(&worst), "{worst}");
    }

    #[test]
    fn atan2_keeps_libm_special_values() {
        let (pi, inf) = (std::f64::consts::PI, f64::INFINITY);
        let cases = [
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (-1.0, -0.0),
            (inf, 1.0),
            (1.0, inf),
            (1.0, -inf),
            (inf, inf),
            (-inf, -inf),
            (1e-300, 1e300),
            (1e300, 1e-300),
        ];
        for (y, x) in cases {
            let (ours, libm) = (atan2_of(y, x), y.atan2(x));
            assert!(
                ulps(ours, libm) <= 1,
                "atan2({y}, {x}): {ours} against {libm}"
            );
        }
        assert!(atan2_of(f64::NAN, 1.0).is_nan() && atan2_of(1.0, f64::NAN).is_nan());
        assert!((atan2_of(0.0, -1.0) - pi).abs() == 0.0);
    }

    #[test]
    fn atan2_in_lanes_gives_each_lane_its_scalar_bits() {
        let ys = [[0.3, -0.0, 1e-20, f64::NAN], [-2.0, 5.0, 0.0, -1.0]];
        let xs = [[-0.7, -1.0, 3.0, 1.0], [-1e-3, 2.0, -0.0, f64::INFINITY]];
        for (y, x) in ys.iter().zip(&xs) {
            let lanes = atan2_of(F64x4::from(*y), F64x4::from(*x));
            for l in 0..LANES {
                let scalar = atan2_of(y[l], x[l]);
                assert_eq!(lanes.lane(l).to_bits(), scalar.to_bits(), "lane {l}");
            }
        }
    }
}
