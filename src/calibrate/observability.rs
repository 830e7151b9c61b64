//! How well a pose set determines the parameters: the observability indices of the
//! identification Jacobian's singular values `s_1 >= ... >= s_L` over `m` residuals
//! (Sun and Hollerbach, "Observability index selection for robot calibration", ICRA 2008):
//! `O1 = (s_1 ... s_L)^(1/L) / sqrt(m)` (Borm and Menq), `O2 = s_L / s_1` (the inverse
//! condition number, Driels and Pathre), `O3 = s_L` (Nahvi et al.), `O4 = s_L^2 / s_1` (the
//! noise amplification index, Nahvi and Hollerbach, ICRA 1996) and
//! `O5 = 1 / (1/s_1 + ... + 1/s_L)`. Larger is better for each. The Jacobian is the weighted
//! one of the fit (residuals over their predicted standard deviation), parameters in SI units.

use nalgebra::DMatrix;

/// The five observability indices of a pose set.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Observability {
    /// O1: the geometric mean of the singular values over `sqrt(m)`.
    pub o1: f64,
    /// O2: the inverse condition number.
    pub o2: f64,
    /// O3: the smallest singular value.
    pub o3: f64,
    /// O4: the noise amplification index, `s_min^2 / s_max`.
    pub o4: f64,
    /// O5: the harmonic sum's inverse.
    pub o5: f64,
}

/// Which index a pose selection maximises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Index {
    /// [`Observability::o1`].
    O1,
    /// [`Observability::o2`].
    O2,
    /// [`Observability::o3`].
    O3,
    /// [`Observability::o4`], the noise amplification index.
    O4,
    /// [`Observability::o5`].
    O5,
}

impl Observability {
    /// The indices of Jacobian `j` (zero when it has fewer rows than columns, or none).
    pub fn of(j: &DMatrix<f64>) -> Self {
        if j.ncols() == 0 || j.nrows() < j.ncols() {
            return Self::of_singular_values(&[], j.nrows());
        }
        Self::of_singular_values(j.singular_values().as_slice(), j.nrows())
    }

    /// The indices of a Jacobian of `rows` residuals with singular values `s` (zero when there
    /// are none).
    pub fn of_singular_values(s: &[f64], rows: usize) -> Self {
        let zero = Self {
            o1: 0.0,
            o2: 0.0,
            o3: 0.0,
            o4: 0.0,
            o5: 0.0,
        };
        if s.is_empty() || rows < s.len() {
            return zero;
        }
        let max = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = s.iter().copied().fold(f64::INFINITY, f64::min);
        if !(max > 0.0 && max.is_finite()) {
            return zero;
        }
        let l = s.len() as f64;
        let log_mean = s.iter().map(|v| v.max(f64::MIN_POSITIVE).ln()).sum::<f64>() / l;
        Self {
            o1: log_mean.exp() / (rows as f64).sqrt(),
            o2: min / max,
            o3: min,
            o4: min * min / max,
            o5: 1.0
                / s.iter()
                    .map(|v| 1.0 / v.max(f64::MIN_POSITIVE))
                    .sum::<f64>(),
        }
    }

    /// One index.
    pub fn get(&self, index: Index) -> f64 {
        match index {
            Index::O1 => self.o1,
            Index::O2 => self.o2,
            Index::O3 => self.o3,
            Index::O4 => self.o4,
            Index::O5 => self.o5,
        }
    }
}
