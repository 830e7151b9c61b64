//! Pose selection: from a candidate set (say, [`super::workspace_poses`]: reachable and away
//! from singularities), the `count` poses whose identification Jacobian maximises an
//! observability index. Greedy forward selection (a D-optimal surrogate, `log det(J^T J + e I)`,
//! until the set determines every parameter, then the index itself), followed by exchange
//! passes that swap a chosen pose for a candidate while the index grows (Sun and Hollerbach's
//! comparison uses such a search; the index is the choice). Every index is a function of the
//! Jacobian's singular values, the square roots of the eigenvalues of `J^T J`, which is the sum
//! of the poses' own: a candidate is scored by adding its small Gram matrix to the set's, never
//! by stacking and decomposing the whole Jacobian.

use super::fit::{identifiable, normalised, weights};
use super::kinematic::{Geometry, Parameter, residuals_and_jacobian};
use super::measurement::{MeasuredJoints, Measurement, MeasurementSet};
use super::observability::{Index, Observability};
use super::{CalibrationError, Noise};
use crate::robot::Mechanism;
use nalgebra::{DMatrix, SVector};

/// A selected pose set.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection<const D: usize> {
    /// The chosen poses, in the order chosen.
    pub poses: Vec<SVector<f64, D>>,
    /// Their indices among the candidates.
    pub chosen: Vec<usize>,
    /// The set's observability.
    pub observability: Observability,
    /// The parameters the candidates can determine at all (the selection's columns).
    pub parameters: Vec<String>,
}

/// Exchange passes at most.
const PASSES: usize = 3;

/// Chooses `count` of `candidates` for calibrating `nominal` with `noise` from encoders that
/// read `joints`, maximising `index`.
pub fn select_poses<R: Mechanism<D>, const D: usize>(
    nominal: &R,
    candidates: &[SVector<f64, D>],
    count: usize,
    (index, noise): (Index, &Noise),
    joints: MeasuredJoints,
) -> Result<Selection<D>, CalibrationError> {
    let noise = &noise.checked()?;
    let g = Geometry::of(nominal).measured_by(joints);
    let rows = predicted(nominal, candidates, joints)?;
    let all = MeasurementSet::new(rows.clone(), nominal.n())
        .map_err(|e| CalibrationError::Candidates(e.to_string()))?;
    let params = g.parameters();
    let w = weights(nominal, &g, &all, noise);
    let (_, j) = residuals_and_jacobian(nominal, &g, all.rows(), &params);
    let (free, _, _) = identifiable(&normalised(&j, &w), &params);
    let blocks = pose_blocks(nominal, &g, &rows, &w, &free);
    let per_pose = nominal.n() * joints.residuals_per_branch();
    if count > blocks.len() || count * per_pose <= free.len() {
        return Err(CalibrationError::TooFewPoses {
            poses: count.min(blocks.len()),
            residuals: count.min(blocks.len()) * per_pose,
            parameters: free.len(),
        });
    }
    let grams: Vec<Gram> = blocks.iter().map(Gram::of).collect();
    let mut chosen = greedy(&grams, count, index);
    exchange(&grams, &mut chosen, index);
    Ok(Selection {
        poses: chosen.iter().map(|&c| candidates[c]).collect(),
        observability: Observability::of(&stack(&blocks, &chosen)),
        parameters: free.iter().map(Parameter::name).collect(),
        chosen,
    })
}

/// The noise-free measurements `nominal` predicts at the candidates.
fn predicted<R: Mechanism<D>, const D: usize>(
    nominal: &R,
    candidates: &[SVector<f64, D>],
    joints: MeasuredJoints,
) -> Result<Vec<Measurement<D>>, CalibrationError> {
    candidates
        .iter()
        .enumerate()
        .map(|(k, x)| {
            super::measurement::predicted(nominal, x, k as f64, joints).map_err(|e| {
                CalibrationError::Candidates(format!("candidate {k} cannot be reached: {e}"))
            })
        })
        .collect()
}

/// Each candidate's weighted Jacobian rows (one per residual) over `free`.
fn pose_blocks<R: Mechanism<D>, const D: usize>(
    nominal: &R,
    g: &Geometry,
    rows: &[Measurement<D>],
    w: &[f64],
    free: &[Parameter],
) -> Vec<DMatrix<f64>> {
    let mut first = 0;
    rows.iter()
        .map(|m| {
            let (_, mut j) = residuals_and_jacobian(nominal, g, std::slice::from_ref(m), free);
            for r in 0..j.nrows() {
                j.row_mut(r).scale_mut(w[first + r]);
            }
            first += j.nrows();
            j
        })
        .collect()
}

/// The blocks of `chosen`, stacked.
fn stack(blocks: &[DMatrix<f64>], chosen: &[usize]) -> DMatrix<f64> {
    let cols = blocks.first().map_or(0, |b| b.ncols());
    let rows: usize = chosen.iter().map(|&c| blocks[c].nrows()).sum();
    let mut out = DMatrix::zeros(rows, cols);
    let mut r = 0;
    for &c in chosen {
        let b = &blocks[c];
        out.rows_mut(r, b.nrows()).copy_from(b);
        r += b.nrows();
    }
    out
}

/// A set of poses as the scores see it: `J^T J` and the number of residual rows.
#[derive(Clone)]
struct Gram {
    matrix: DMatrix<f64>,
    rows: usize,
}

impl Gram {
    fn empty(cols: usize) -> Self {
        Self {
            matrix: DMatrix::zeros(cols, cols),
            rows: 0,
        }
    }

    fn of(block: &DMatrix<f64>) -> Self {
        Self {
            matrix: block.transpose() * block,
            rows: block.nrows(),
        }
    }

    fn plus(&self, other: &Gram) -> Gram {
        Gram {
            matrix: &self.matrix + &other.matrix,
            rows: self.rows + other.rows,
        }
    }

    fn minus(&self, other: &Gram) -> Gram {
        Gram {
            matrix: &self.matrix - &other.matrix,
            rows: self.rows - other.rows,
        }
    }

    /// The set's Jacobian's singular values, from the eigenvalues of `J^T J`.
    fn singular_values(&self) -> Vec<f64> {
        let eig = self.matrix.clone().symmetric_eigenvalues();
        eig.iter().map(|l| l.max(0.0).sqrt()).collect()
    }
}

/// The score of a set: the index once it determines every parameter, before that
/// `log det(J^T J + e I)` shifted below every index value (so full rank always wins).
fn score(g: &Gram, index: Index) -> f64 {
    let s = g.singular_values();
    let max = s.iter().copied().fold(0.0, f64::max);
    let min = s.iter().copied().fold(f64::INFINITY, f64::min);
    // 1e-7 in the singular values: 1e-14 in the eigenvalues, above the Gram matrix's round-off.
    let full = g.rows >= s.len() && min > 1e-7 * max;
    if full {
        return Observability::of_singular_values(&s, g.rows).get(index);
    }
    let logdet: f64 = s.iter().map(|v| (v * v + 1e-12).ln()).sum();
    -1e6 + logdet.max(-1e5)
}

/// Forward selection: each step adds the candidate that scores best with the set.
fn greedy(grams: &[Gram], count: usize, index: Index) -> Vec<usize> {
    let cols = grams.first().map_or(0, |g| g.matrix.ncols());
    let mut set = Gram::empty(cols);
    let mut chosen: Vec<usize> = Vec::with_capacity(count);
    while chosen.len() < count {
        let best = (0..grams.len())
            .filter(|c| !chosen.contains(c))
            .map(|c| (c, score(&set.plus(&grams[c]), index)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((c, _)) => {
                set = set.plus(&grams[c]);
                chosen.push(c);
            }
            None => break,
        }
    }
    chosen
}

/// Swaps a chosen pose for an unchosen one while that raises the score.
fn exchange(grams: &[Gram], chosen: &mut [usize], index: Index) {
    let cols = grams.first().map_or(0, |g| g.matrix.ncols());
    let mut set = chosen
        .iter()
        .fold(Gram::empty(cols), |s, &c| s.plus(&grams[c]));
    let mut current = score(&set, index);
    for _ in 0..PASSES {
        let mut improved = false;
        for slot in 0..chosen.len() {
            for c in 0..grams.len() {
                if chosen.contains(&c) {
                    continue;
                }
                let swapped = set.minus(&grams[chosen[slot]]).plus(&grams[c]);
                let s = score(&swapped, index);
                if s > current * (1.0 + 1e-9) {
                    current = s;
                    set = swapped;
                    chosen[slot] = c;
                    improved = true;
                }
            }
        }
        if !improved {
            break;
        }
    }
}
