//! Small fixed-size linear algebra written once for any task dimension `D` (2 for a point
//! robot's `X`, 3 for a platform's pose): the extreme eigenvalues of a symmetric `D x D`
//! matrix, the inverse and the determinant of a `D x D` one. Each dispatches on `D` at compile time to the
//! closed forms of the small sizes, so a point robot computes exactly what its 2 x 2 formulas
//! always did.

use super::Real;
use nalgebra::{Matrix2, Matrix3, SMatrix};
use simba::simd::SimdBool;

/// The product `a b` of small fixed-size matrices, for any scalar: nalgebra's own order of
/// operations (`c_ij = a_i0 b_0j`, then `+ a_ik b_kj` for k = 1, 2, .., as its column by column
/// `gemv`), so every product is the same bits as `a * b`, written where the compiler inlines it
/// (on four lanes nalgebra's generic loops stayed calls: a twentieth of a lane step).
#[inline]
pub(crate) fn mul<T: Real, const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<T, R, K>,
    b: &SMatrix<T, K, C>,
) -> SMatrix<T, R, C> {
    const { assert!(K > 0, "a product of matrices with no inner dimension") };
    SMatrix::from_fn(|i, j| {
        let term = |k: usize| a[(i, k)] * b[(k, j)];
        (1..K).fold(term(0), |acc, k| term(k) + acc)
    })
}

/// Symmetric 2x2 eigenvalues `(min, max)`, for any scalar.
pub(crate) fn sym2_eigenvalues<T: Real>(m: &Matrix2<T>) -> (T, T) {
    let (half, quarter) = (T::of(0.5), T::of(0.25));
    let tr = m[(0, 0)] + m[(1, 1)];
    let d = m[(0, 0)] - m[(1, 1)];
    let off = half * (m[(0, 1)] + m[(1, 0)]);
    let r = (quarter * d * d + off * off).simd_sqrt();
    (half * tr - r, half * tr + r)
}

/// The most cyclic Jacobi sweeps [`sym3_eigenvalues`] makes; a symmetric 3 x 3 matrix meets
/// the zero test within a few (the convergence is quadratic), a NaN never.
const JACOBI_SWEEPS: usize = 12;

/// The Jacobi rotation that zeroes `a_pq` of a symmetric matrix, `(t, c, s)` (tan, cos, sin of
/// the angle; Rutishauser's form, Golub and Van Loan, Matrix Computations, sec. 8.5.2): none
/// (`t = 0`) where `a_pq` is already zero or negligible against both diagonal entries (set to
/// zero there, as Rutishauser does, so that a converged lane turns by exactly nothing).
fn jacobi_rotation<T: Real>(a_pp: T, a_qq: T, a_pq: &mut T) -> (T, T, T) {
    let (zero, one) = (T::zero(), T::one());
    let g = T::of(100.0) * a_pq.simd_abs();
    let negligible = (a_pp.simd_abs() + g).simd_eq(a_pp.simd_abs())
        & (a_qq.simd_abs() + g).simd_eq(a_qq.simd_abs());
    *a_pq = zero.select(negligible, *a_pq);
    let theta = (a_qq - a_pp) / (T::of(2.0) * *a_pq);
    let sign = one.select(theta.simd_ge(zero), -one);
    let t = sign / (theta.simd_abs() + (theta * theta + one).simd_sqrt());
    // No rotation where a_pq is zero (theta is infinite or 0/0); where theta^2 overflows, t
    // is already zero.
    let t = zero.select(a_pq.simd_eq(zero), t);
    let c = one / (t * t + one).simd_sqrt();
    (t, c, t * c)
}

/// The smallest and largest eigenvalue `(min, max)` of the symmetric part of a 3 x 3 matrix by
/// cyclic Jacobi rotations (Golub and Van Loan, sec. 8.5), for any scalar: every operation is a
/// correctly rounded one (no library sine or cosine), so four matrices in lanes give each
/// lane's scalar bits, and a lane's rotations never depend on its neighbours' (a converged
/// lane's are exact identities, a zero's sign aside). Jacobi keeps a positive definite matrix's small eigenvalues
/// to high relative accuracy (Demmel and Veselic 1992), which cond(S) near a singularity needs.
/// A NaN gives NaNs.
pub(crate) fn sym3_eigenvalues<T: Real>(m: &Matrix3<T>) -> (T, T) {
    let half = T::of(0.5);
    let mut a = Matrix3::from_fn(|i, j| half * (m[(i, j)] + m[(j, i)]));
    let zero = T::zero();
    for _ in 0..JACOBI_SWEEPS {
        for (p, q, r) in [(0, 1, 2), (0, 2, 1), (1, 2, 0)] {
            let mut a_pq = a[(p, q)];
            let (t, c, s) = jacobi_rotation(a[(p, p)], a[(q, q)], &mut a_pq);
            let h = t * a_pq;
            a[(p, p)] -= h;
            a[(q, q)] += h;
            let (g, k) = (a[(r, p)], a[(r, q)]);
            let (rp, rq) = (c * g - s * k, s * g + c * k);
            (a[(r, p)], a[(p, r)], a[(r, q)], a[(q, r)]) = (rp, rp, rq, rq);
            (a[(p, q)], a[(q, p)]) = (zero, zero);
        }
        let off = a[(0, 1)].simd_eq(zero) & a[(0, 2)].simd_eq(zero) & a[(1, 2)].simd_eq(zero);
        if off.all() {
            break;
        }
    }
    let d = [a[(0, 0)], a[(1, 1)], a[(2, 2)]];
    let lo = d[0].simd_min(d[1]).simd_min(d[2]);
    let hi = d[0].simd_max(d[1]).simd_max(d[2]);
    // simd_min and simd_max drop a NaN (and differ in which); the contract is NaNs.
    let numbers = d[0].simd_eq(d[0]) & d[1].simd_eq(d[1]) & d[2].simd_eq(d[2]);
    let nan = T::of(f64::NAN);
    (lo.select(numbers, nan), hi.select(numbers, nan))
}

/// The extreme eigenvalues `(min, max)` of a symmetric `D x D` matrix for any scalar, for `D`
/// of 2 or 3 (the closed form, [`sym3_eigenvalues`]); NaNs for another `D`.
pub(crate) fn sym_eigen_range_lanes<T: Real, const D: usize>(m: &SMatrix<T, D, D>) -> (T, T) {
    match D {
        2 => sym2_eigenvalues(&Matrix2::from_fn(|i, j| m[(i, j)])),
        3 => sym3_eigenvalues(&Matrix3::from_fn(|i, j| m[(i, j)])),
        _ => (T::of(f64::NAN), T::of(f64::NAN)),
    }
}

/// The smallest and largest eigenvalue `(min, max)` of the symmetric part of `m`: the closed
/// form for `D = 2`, cyclic Jacobi for `D = 3` ([`sym3_eigenvalues`], the same bits as in
/// lanes), nalgebra's symmetric eigen-decomposition otherwise (at most 200 iterations: a
/// matrix with a NaN gives NaNs, never a hang).
pub fn sym_eigen_range<const D: usize>(m: &SMatrix<f64, D, D>) -> (f64, f64) {
    if D == 2 || D == 3 {
        return sym_eigen_range_lanes(m);
    }
    let nan = (f64::NAN, f64::NAN);
    let range = |e: &[f64]| match e.iter().any(|v| v.is_nan()) {
        true => nan,
        false => e
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            }),
    };
    let sym = |i: usize, j: usize| 0.5 * (m[(i, j)] + m[(j, i)]);
    nalgebra::SymmetricEigen::try_new(nalgebra::DMatrix::from_fn(D, D, sym), f64::EPSILON, 200)
        .map_or(nan, |e| range(e.eigenvalues.as_slice()))
}

/// `m^-1`, or none when `m` is singular: nalgebra's closed forms for `D` of 2 and 3, its LU
/// decomposition otherwise.
pub fn small_inverse<const D: usize>(m: &SMatrix<f64, D, D>) -> Option<SMatrix<f64, D, D>> {
    match D {
        2 => {
            let (inv, det) = inverse2(&Matrix2::from_fn(|i, j| m[(i, j)]));
            (det != 0.0).then(|| SMatrix::from_fn(|i, j| inv[(i, j)]))
        }
        3 => {
            let (inv, det) = inverse3(&Matrix3::from_fn(|i, j| m[(i, j)]));
            (det != 0.0).then(|| SMatrix::from_fn(|i, j| inv[(i, j)]))
        }
        _ => nalgebra::DMatrix::from_fn(D, D, |i, j| m[(i, j)])
            .try_inverse()
            .map(|inv| SMatrix::from_fn(|i, j| inv[(i, j)])),
    }
}

/// `(m^-1, det m)` of a 2 x 2 matrix for any scalar, in nalgebra's closed form (operation for
/// operation); unchecked: a lane with `det m = 0` gets infinities.
pub(crate) fn inverse2<T: Real>(m: &Matrix2<T>) -> (Matrix2<T>, T) {
    let (m11, m12, m21, m22) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    let det = m11 * m22 - m21 * m12;
    (
        Matrix2::new(m22 / det, -m12 / det, -m21 / det, m11 / det),
        det,
    )
}

/// `(m^-1, det m)` of a 3 x 3 matrix for any scalar, in nalgebra's closed form (its cofactors,
/// operation for operation); unchecked: a lane with `det m = 0` gets infinities or NaNs.
pub(crate) fn inverse3<T: Real>(m: &Matrix3<T>) -> (Matrix3<T>, T) {
    let [m11, m12, m13] = [m[(0, 0)], m[(0, 1)], m[(0, 2)]];
    let [m21, m22, m23] = [m[(1, 0)], m[(1, 1)], m[(1, 2)]];
    let [m31, m32, m33] = [m[(2, 0)], m[(2, 1)], m[(2, 2)]];
    let minor_m12_m23 = m22 * m33 - m32 * m23;
    let minor_m11_m23 = m21 * m33 - m31 * m23;
    let minor_m11_m22 = m21 * m32 - m31 * m22;
    let det = m11 * minor_m12_m23 - m12 * minor_m11_m23 + m13 * minor_m11_m22;
    #[rustfmt::skip]
    let inv = Matrix3::new(
        minor_m12_m23 / det, (m13 * m32 - m33 * m12) / det, (m12 * m23 - m22 * m13) / det,
        -minor_m11_m23 / det, (m11 * m33 - m31 * m13) / det, (m13 * m21 - m23 * m11) / det,
        minor_m11_m22 / det, (m12 * m31 - m32 * m11) / det, (m11 * m22 - m21 * m12) / det,
    );
    (inv, det)
}

/// `(m^-1, det m)` for any scalar and `D` of 2 or 3 ([`inverse2`], [`inverse3`]; a lane
/// with `det m = 0` gets infinities); `None` for a larger `D`.
pub(crate) fn inverse_lanes<T: Real, const D: usize>(
    m: &SMatrix<T, D, D>,
) -> Option<(SMatrix<T, D, D>, T)> {
    match D {
        2 => {
            let (inv, det) = inverse2(&Matrix2::from_fn(|i, j| m[(i, j)]));
            Some((SMatrix::from_fn(|i, j| inv[(i, j)]), det))
        }
        3 => {
            let (inv, det) = inverse3(&Matrix3::from_fn(|i, j| m[(i, j)]));
            Some((SMatrix::from_fn(|i, j| inv[(i, j)]), det))
        }
        _ => None,
    }
}

/// `det m`: nalgebra's closed forms for `D` of 2 and 3, its LU decomposition otherwise.
pub fn small_determinant<const D: usize>(m: &SMatrix<f64, D, D>) -> f64 {
    match D {
        2 => Matrix2::from_fn(|i, j| m[(i, j)]).determinant(),
        3 => Matrix3::from_fn(|i, j| m[(i, j)]).determinant(),
        _ => nalgebra::DMatrix::from_fn(D, D, |i, j| m[(i, j)]).determinant(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{F64x4, LANES};
    use nalgebra::Matrix3;

    /// `mul` against nalgebra's `*`, bit for bit, in `f64` and in lanes.
    fn products_agree<const R: usize, const K: usize, const C: usize>(seed: u64) {
        let mut state = seed;
        let mut draw = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let a = SMatrix::<f64, R, K>::from_fn(|_, _| draw() * 1e3);
        let b = SMatrix::<f64, K, C>::from_fn(|_, _| draw() / 7.0);
        let bits = |m: &SMatrix<f64, R, C>| m.map(f64::to_bits);
        assert_eq!(bits(&mul(&a, &b)), bits(&(a * b)), "{R}x{K} by {K}x{C}");
        let lanes = |m: &SMatrix<f64, R, K>| m.map(|v| F64x4::from_lanes(|l| v * (l + 1) as f64));
        let lb = b.map(F64x4::of);
        let (ours, theirs) = (mul(&lanes(&a), &lb), lanes(&a) * lb);
        for l in 0..LANES {
            assert_eq!(
                ours.map(|v| v.lane(l).to_bits()),
                theirs.map(|v| v.lane(l).to_bits())
            );
        }
    }

    #[test]
    fn the_inlined_product_is_nalgebras_bit_for_bit() {
        for seed in 1..50 {
            products_agree::<2, 2, 2>(seed);
            products_agree::<2, 2, 1>(seed);
            products_agree::<3, 2, 2>(seed);
            products_agree::<2, 2, 3>(seed);
            products_agree::<2, 3, 1>(seed);
            products_agree::<3, 1, 3>(seed);
        }
    }

    #[test]
    fn the_extreme_eigenvalues_of_symmetric_three_by_three_matrices() {
        let m = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 1.0);
        let (lo, hi) = sym_eigen_range(&m);
        let e = m.symmetric_eigenvalues();
        let (want_lo, want_hi) = (e.min(), e.max());
        assert!((lo - want_lo).abs() < 1e-13, "{lo} vs {want_lo}");
        assert!((hi - want_hi).abs() < 1e-13, "{hi} vs {want_hi}");
        let diagonal = Matrix3::from_diagonal(&nalgebra::Vector3::new(2.0, -1.0, 5.0));
        assert_eq!(sym_eigen_range(&diagonal), (-1.0, 5.0));
        let (lo, hi) = sym_eigen_range(&Matrix3::from_element(f64::NAN));
        assert!(lo.is_nan() && hi.is_nan());
    }

    /// `Q diag(l) Q^T` for the rotation `Q` of three angles: a symmetric matrix of known
    /// eigenvalues.
    fn with_eigenvalues(l: [f64; 3], angles: [f64; 3]) -> Matrix3<f64> {
        use nalgebra::{Rotation3, Vector3};
        let q = Rotation3::from_euler_angles(angles[0], angles[1], angles[2]).into_inner();
        q * Matrix3::from_diagonal(&Vector3::from(l)) * q.transpose()
    }

    #[test]
    fn jacobi_keeps_the_smallest_eigenvalue_to_relative_accuracy() {
        // cond(S)^2 up to 1e12: the smallest eigenvalue of S^T S near a singularity, against
        // nalgebra's iterative solver (which cond(S) used before) on the same matrices.
        for (k, small) in [1e-2, 1e-4, 1e-6, 1e-9, 1e-12].into_iter().enumerate() {
            let a = 0.3 + k as f64;
            let m = with_eigenvalues([2.0, 0.5, small], [a, 0.7 * a, -1.1 * a]);
            let (lo, hi) = sym3_eigenvalues(&m);
            let ours = ((lo - small) / small).abs();
            let theirs = ((m.symmetric_eigenvalues().min() - small) / small).abs();
            // Measured: 0.4 to 1.5 times nalgebra's error (1e-2 to 1e-12; at 1e-6 4e-13
            // against 4e-11); both are the matrix's own rounding at 1e-9 and 1e-12.
            assert!(
                ours <= 2.0 * theirs.max(f64::EPSILON),
                "{small:e}: {ours:e} {theirs:e}"
            );
            assert!((hi - 2.0).abs() <= 2.0 * f64::EPSILON, "{hi}");
        }
        let identity = Matrix3::<f64>::identity();
        assert_eq!(sym3_eigenvalues(&identity), (1.0, 1.0));
        let repeated = Matrix3::new(2.0, 1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 1.0, 2.0);
        let (lo, hi) = sym3_eigenvalues(&repeated);
        assert!(
            (lo - 1.0).abs() < 4e-16 && (hi - 4.0).abs() < 1e-15,
            "{lo} {hi}"
        );
    }

    #[test]
    fn jacobi_in_lanes_gives_each_lane_its_scalar_bits() {
        use crate::robot::F64x4;
        let ms = [
            with_eigenvalues([3.0, 1.0, 1e-6], [0.1, 0.2, 0.3]),
            Matrix3::from_diagonal(&nalgebra::Vector3::new(2.0, -1.0, 5.0)),
            Matrix3::from_element(f64::NAN),
            with_eigenvalues([1.0, 1.0, 0.25], [1.0, -0.4, 2.0]),
        ];
        let lanes = Matrix3::from_fn(|i, j| F64x4::from_lanes(|l| ms[l][(i, j)]));
        let (lo, hi) = sym3_eigenvalues(&lanes);
        for (l, m) in ms.iter().enumerate() {
            let (want_lo, want_hi) = sym3_eigenvalues(m);
            assert_eq!(lo.lane(l).to_bits(), want_lo.to_bits(), "lane {l}");
            assert_eq!(hi.lane(l).to_bits(), want_hi.to_bits(), "lane {l}");
        }
        assert!(lo.lane(2).is_nan() && hi.lane(2).is_nan());
    }

    #[test]
    fn the_two_by_two_form_is_the_closed_one() {
        let m = Matrix2::new(2.0, 0.3, 0.3, 1.0);
        assert_eq!(sym_eigen_range(&m), sym2_eigenvalues(&m));
        let inv = small_inverse(&m);
        assert_eq!(inv, m.try_inverse());
        let m3 = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 1.0);
        assert_eq!(small_inverse(&m3), m3.try_inverse());
        assert_eq!(small_inverse(&Matrix3::<f64>::from_element(1.0)), None);
        assert_eq!(small_inverse(&Matrix2::new(1.0, 2.0, 2.0, 4.0)), None);
    }
}
