//! Small fixed-size linear algebra written once for any task dimension `D` (2 for a point
//! robot's `X`, 3 for a platform's pose): the extreme eigenvalues of a symmetric `D x D`
//! matrix, the inverse and the determinant of a `D x D` one. Each dispatches on `D` at compile time to the
//! closed forms of the small sizes, so a point robot computes exactly what its 2 x 2 formulas
//! always did.

use super::Real;
use nalgebra::{Matrix2, Matrix3, SMatrix};

/// Symmetric 2x2 eigenvalues `(min, max)`, for any scalar.
pub(crate) fn sym2_eigenvalues<T: Real>(m: &Matrix2<T>) -> (T, T) {
    let (half, quarter) = (T::of(0.5), T::of(0.25));
    let tr = m[(0, 0)] + m[(1, 1)];
    let d = m[(0, 0)] - m[(1, 1)];
    let off = half * (m[(0, 1)] + m[(1, 0)]);
    let r = (quarter * d * d + off * off).simd_sqrt();
    (half * tr - r, half * tr + r)
}

/// The smallest and largest eigenvalue `(min, max)` of the symmetric part of `m`: the closed
/// form for `D = 2`, nalgebra's symmetric eigen-decomposition otherwise (at most 200
/// iterations: a matrix with a NaN gives NaNs, never a hang).
pub fn sym_eigen_range<const D: usize>(m: &SMatrix<f64, D, D>) -> (f64, f64) {
    if D == 2 {
        return sym2_eigenvalues(&Matrix2::from_fn(|i, j| m[(i, j)]));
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
    if D == 3 {
        return nalgebra::SymmetricEigen::try_new(Matrix3::from_fn(sym), f64::EPSILON, 200)
            .map_or(nan, |e| range(e.eigenvalues.as_slice()));
    }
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
    use nalgebra::Matrix3;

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
