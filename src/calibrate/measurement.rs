//! A measurement set: at each pose, the actuated joint angles the encoders read and the pose
//! `X` a camera (or a laser tracker) measured. Written and read as CSV:
//!
//! ```text
//! pose,theta_1,theta_2,theta_3,x,y        (a point robot: N actuated angles, then X)
//! 0,1.9163,0.5421,-0.9018,0.1470,0.2180
//! ```
//!
//! a platform robot adds `psi` after `y`. Where the passive (elbow) joints carry encoders too,
//! their readings `phi_1..phi_N` follow the actuated ones (`pose,theta_1..theta_N,
//! phi_1..phi_N,x,y[,psi]`): the angle of link 2 against link 1, as the paper's `phi_i`.
//! Angles in rad, positions in m; `pose` is an index (or a time stamp in s) kept for the
//! reader. A real robot's log in this form is read the same way as the one `collect` writes.

use crate::robot::{Mechanism, RobotKind};
use nalgebra::SVector;

/// What is wrong with a measurement set: the row (1 = the first data row) and column, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{column}: {reason}", row.map(|r| format!("row {r}, ")).unwrap_or_default())]
#[non_exhaustive]
pub struct DataError {
    /// The data row (from 1), or `None` for the header or the whole set.
    pub row: Option<usize>,
    /// The column (`theta_2`, `x`, ...) or what the reason is about.
    pub column: String,
    /// Why.
    pub reason: String,
}

impl DataError {
    pub(crate) fn new(row: Option<usize>, column: &str, reason: impl Into<String>) -> Self {
        Self {
            row,
            column: column.to_string(),
            reason: reason.into(),
        }
    }
}

/// One pose: its label, the measured actuated angles `theta_i` (rad, as the encoders read
/// them), the passive angles `phi_i` where they are measured, and the measured task
/// coordinates `X`.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement<const D: usize> {
    /// The pose's index or time stamp.
    pub pose: f64,
    /// Actuated joint angles, rad, one per branch.
    pub theta: Vec<f64>,
    /// Passive (elbow) joint angles `phi_i`, rad, one per branch, as their encoders read them;
    /// `None` where the robot has no elbow encoders.
    pub phi: Option<Vec<f64>>,
    /// The measured pose `X`.
    pub x: SVector<f64, D>,
}

/// Which joints' encoders a measurement set reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasuredJoints {
    /// The actuated joints `theta_i` only (the paper's robot).
    #[default]
    Actuated,
    /// The actuated and the passive (elbow) joints, `theta_i` and `phi_i`.
    All,
}

impl MeasuredJoints {
    /// Loop residuals per branch and pose: the loop's length, and with the elbow's angle also
    /// its direction.
    pub fn residuals_per_branch(self) -> usize {
        match self {
            Self::Actuated => 1,
            Self::All => 2,
        }
    }
}

/// Measurements of a robot with `n` branches, every value finite. Build it with
/// [`MeasurementSet::new`] (or read it with `read_csv`): invalid data cannot exist further in.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementSet<const D: usize> {
    rows: Vec<Measurement<D>>,
    n: usize,
    joints: MeasuredJoints,
}

/// The kind of robot whose task coordinates have `D` entries.
pub(crate) fn kind_of_dimension<const D: usize>() -> RobotKind {
    if D == 3 {
        RobotKind::Platform
    } else {
        RobotKind::Point
    }
}

/// A CSV text's header cells and its other non-empty lines.
pub(crate) fn header_and_rows(
    text: &str,
) -> Result<(Vec<&str>, impl Iterator<Item = &str>), DataError> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines
        .next()
        .ok_or_else(|| DataError::new(None, "header", "the file is empty"))?
        .split(',')
        .map(str::trim)
        .collect();
    Ok((header, lines))
}

/// The columns of a measurement set of `n` branches and `D` task coordinates whose encoders
/// read `joints`.
pub fn columns<const D: usize>(n: usize, joints: MeasuredJoints) -> Vec<String> {
    let kind = kind_of_dimension::<D>();
    let mut c = vec!["pose".to_string()];
    c.extend((1..=n).map(|i| format!("theta_{i}")));
    if joints == MeasuredJoints::All {
        c.extend((1..=n).map(|i| format!("phi_{i}")));
    }
    c.extend(kind.coordinates().iter().map(|(name, _)| name.to_string()));
    c
}

/// A row's values in the columns' order.
fn values<const D: usize>(r: &Measurement<D>) -> impl Iterator<Item = f64> + '_ {
    std::iter::once(r.pose)
        .chain(r.theta.iter().copied())
        .chain(r.phi.iter().flatten().copied())
        .chain(r.x.iter().copied())
}

impl<const D: usize> MeasurementSet<D> {
    /// The set, checked: at least one row, `n` actuated angles in every row, `n` passive ones
    /// in every row or in none, every value finite.
    pub fn new(rows: Vec<Measurement<D>>, n: usize) -> Result<Self, DataError> {
        let Some(first) = rows.first() else {
            return Err(DataError::new(None, "rows", "no measurements"));
        };
        let joints = if first.phi.is_some() {
            MeasuredJoints::All
        } else {
            MeasuredJoints::Actuated
        };
        let names = columns::<D>(n, joints);
        for (k, r) in rows.iter().enumerate() {
            let row = Some(k + 1);
            if r.theta.len() != n {
                let reason = format!("{} actuated angles where the robot has {n}", r.theta.len());
                return Err(DataError::new(row, "theta", reason));
            }
            match (&r.phi, joints) {
                (Some(phi), MeasuredJoints::All) if phi.len() != n => {
                    let reason = format!("{} passive angles where the robot has {n}", phi.len());
                    return Err(DataError::new(row, "phi", reason));
                }
                (None, MeasuredJoints::All) | (Some(_), MeasuredJoints::Actuated) => {
                    let reason = "passive angles in some rows and not in others";
                    return Err(DataError::new(row, "phi", reason));
                }
                _ => {}
            }
            if let Some((c, v)) = values(r).enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(DataError::new(row, &names[c], format!("{v} is not finite")));
            }
        }
        Ok(Self { rows, n, joints })
    }

    /// Which joints the set's encoders read.
    pub fn joints(&self) -> MeasuredJoints {
        self.joints
    }

    /// Loop residuals the set gives (poses x branches x residuals per branch).
    pub fn residual_count(&self) -> usize {
        self.rows.len() * self.n * self.joints.residuals_per_branch()
    }

    /// The poses.
    pub fn rows(&self) -> &[Measurement<D>] {
        &self.rows
    }

    /// The number of branches (actuated angles per row).
    pub fn n(&self) -> usize {
        self.n
    }

    /// The number of poses.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Never: a set has at least one pose.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The set split for validation: every `k`-th pose (from the `k`-th) held out, the rest
    /// to fit; `None` when either part would be empty.
    pub fn split_every(&self, k: usize) -> Option<(Self, Self)> {
        if k < 2 {
            return None;
        }
        let (test, train): (Vec<_>, Vec<_>) = self
            .rows
            .iter()
            .cloned()
            .enumerate()
            .partition(|(i, _)| (i + 1) % k == 0);
        let strip = |v: Vec<(usize, Measurement<D>)>| v.into_iter().map(|(_, r)| r).collect();
        let (train, test): (Vec<_>, Vec<_>) = (strip(train), strip(test));
        if train.is_empty() || test.is_empty() {
            return None;
        }
        Some((
            Self {
                rows: train,
                ..self.clone()
            },
            Self {
                rows: test,
                ..self.clone()
            },
        ))
    }

    /// The set as CSV text (shortest round-trip numbers).
    pub fn to_csv(&self) -> String {
        let mut out = columns::<D>(self.n, self.joints).join(",");
        out.push('\n');
        for r in &self.rows {
            let values: Vec<String> = values(r).map(|v| format!("{v}")).collect();
            out.push_str(&values.join(","));
            out.push('\n');
        }
        out
    }

    /// A set read from CSV text for a robot of `n` branches: the header must name the columns
    /// of [`columns`], with or without the passive angles; a cell that is not a number is
    /// refused by row and column.
    pub fn from_csv(text: &str, n: usize) -> Result<Self, DataError> {
        let (header, lines) = header_and_rows(text)?;
        let joints = [MeasuredJoints::Actuated, MeasuredJoints::All]
            .into_iter()
            .find(|j| header == columns::<D>(n, *j));
        let Some(joints) = joints else {
            let reason = format!(
                "the columns are `{}`; this robot's measurements have `{}` (or `{}` with its \
                 passive angles)",
                header.join(","),
                columns::<D>(n, MeasuredJoints::Actuated).join(","),
                columns::<D>(n, MeasuredJoints::All).join(",")
            );
            return Err(DataError::new(None, "header", reason));
        };
        let names = columns::<D>(n, joints);
        let mut rows = Vec::new();
        for (k, line) in lines.enumerate() {
            rows.push(parse_row::<D>(line, k + 1, &names, (n, joints))?);
        }
        Self::new(rows, n)
    }
}

/// One CSV row.
fn parse_row<const D: usize>(
    line: &str,
    row: usize,
    names: &[String],
    (n, joints): (usize, MeasuredJoints),
) -> Result<Measurement<D>, DataError> {
    let cells: Vec<&str> = line.split(',').map(str::trim).collect();
    if cells.len() != names.len() {
        let reason = format!("{} cells where the header has {}", cells.len(), names.len());
        return Err(DataError::new(Some(row), "row", reason));
    }
    let mut values = Vec::with_capacity(cells.len());
    for (cell, name) in cells.iter().zip(names) {
        let v: f64 = cell
            .parse()
            .map_err(|_| DataError::new(Some(row), name, format!("`{cell}` is not a number")))?;
        values.push(v);
    }
    let angles = n * joints.residuals_per_branch();
    Ok(Measurement {
        pose: values[0],
        theta: values[1..=n].to_vec(),
        phi: (joints == MeasuredJoints::All).then(|| values[n + 1..=angles].to_vec()),
        x: SVector::from_iterator(values[angles + 1..].iter().copied()),
    })
}

/// The measurement `robot` predicts, without noise, at `x` for encoders that read `joints`.
pub(crate) fn predicted<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
    pose: f64,
    joints: MeasuredJoints,
) -> Result<Measurement<D>, crate::robot::ModelError> {
    let q = robot.ik(x)?;
    let n = robot.n();
    Ok(Measurement {
        pose,
        theta: q.active().to_vec(),
        phi: (joints == MeasuredJoints::All).then(|| (0..n).map(|i| q.phi(i)).collect()),
        x: *x,
    })
}
