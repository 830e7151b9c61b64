//! An excitation trajectory for dynamic identification: a finite Fourier series of every task
//! coordinate about a centre (periodic, so a log can average periods; Swevers, Ganseman,
//! Tukel, De Schutter and Van Brussel 1997), its coefficients chosen within a region of the
//! workspace, a distance from singularities and a torque limit on the nominal model for one of
//! two criteria over a period ([`Criterion`]): the condition number of the column-normalised
//! base regressor (Armstrong 1989; Gautier and Khalil 1992; the condition
//! [`super::identify_dynamics`] reports), or the determinant of its information matrix
//! (D-optimality, Swevers et al. 1997: the volume of the parameters' confidence ellipsoid under
//! torque noise, whatever the parameters' units).
//!
//! The coefficients are searched by Nelder and Mead's simplex (the `argmin` crate: the
//! condition number has no useful gradient where singular values cross) from seeded random
//! starts, the limits as a penalty that any feasible trajectory beats.

use super::CalibrationError;
use super::dynamics::{base_columns, sample_rows, unit_columns};
use crate::control::{MAX_HARMONICS, Trajectory};
use crate::model::Resolution;
use crate::robot::{BranchMotion, MAX_BRANCHES, Mechanism};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, SVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Where the trajectory may go: within `half_width` of `centre` (per coordinate: m, and rad
/// for a platform's orientation), farther than `margin` from a singularity (the distance of
/// [`crate::robot::SingularityMeasure`], in [0, 1]), and with every actuator's torque on the
/// nominal model (least-norm resolution of eq. 8) within `torque_limit` N m.
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationLimits<const D: usize> {
    /// The centre, also the series' constant term.
    pub centre: SVector<f64, D>,
    /// Half-widths of the region.
    pub half_width: SVector<f64, D>,
    /// Least distance from a singularity.
    pub margin: f64,
    /// Peak actuator torque, N m (infinite: none).
    pub torque_limit: f64,
}

/// What the search minimises over the base regressor `Y_b` of one period.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// `cond(Y_b)` with unit columns: every base parameter as well determined as the others,
    /// relative to its own column.
    #[default]
    Condition,
    /// `-log det(Y_b^T Y_b)`: the smallest confidence ellipsoid of the parameters for a given
    /// torque noise (the precision of the fit, not its balance).
    DOptimal,
}

impl std::str::FromStr for Criterion {
    type Err = String;
    /// `condition` or `d-optimal` (or `d_optimal`, as Python spells it).
    fn from_str(s: &str) -> Result<Self, String> {
        match s.replace('_', "-").as_str() {
            "condition" => Ok(Criterion::Condition),
            "d-optimal" => Ok(Criterion::DOptimal),
            _ => Err(format!(
                "`{s}` is not a criterion: expected `condition` or `d-optimal`"
            )),
        }
    }
}

/// How the trajectory is made and searched for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcitationDesign {
    /// What the search minimises.
    pub criterion: Criterion,
    /// Harmonics of the series, `1..=`[`MAX_HARMONICS`].
    pub harmonics: usize,
    /// Its period, s.
    pub period: f64,
    /// Samples per period the condition and the limits are evaluated at.
    pub samples: usize,
    /// Seeded random starts of the search.
    pub starts: usize,
    /// Simplex iterations per start.
    pub iterations: u64,
    /// Seed of the starts.
    pub seed: u64,
}

impl Default for ExcitationDesign {
    fn default() -> Self {
        Self {
            criterion: Criterion::Condition,
            harmonics: 5,
            period: 5.0,
            samples: 100,
            starts: 4,
            iterations: 3000,
            seed: 1,
        }
    }
}

/// A designed excitation trajectory and what it achieves.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation<const D: usize> {
    /// The constant term (the region's centre).
    pub offset: SVector<f64, D>,
    /// Sine coefficients, one per harmonic.
    pub sine: Vec<SVector<f64, D>>,
    /// Cosine coefficients, one per harmonic.
    pub cosine: Vec<SVector<f64, D>>,
    /// The period, s.
    pub period: f64,
    /// Condition number of the column-normalised base regressor over one period.
    pub condition: f64,
    /// The same for the best random start, before the search.
    pub start_condition: f64,
    /// The geometric mean of the singular values of the base regressor over one period (the
    /// D-criterion's `det(Y_b^T Y_b)^(1 / 2r)`): larger is more precise under the same torque
    /// noise; comparable between trajectories of one robot.
    pub information: f64,
    /// Peak actuator torque on the nominal model, N m.
    pub peak_torque: f64,
    /// Least distance from a singularity along the trajectory.
    pub least_distance: f64,
    /// Cost evaluations the search made.
    pub evaluations: u64,
}

impl<const D: usize> Excitation<D> {
    /// The trajectory, as a scene's `target.path` of kind `fourier` follows it.
    pub fn trajectory(&self) -> Result<Trajectory<D>, CalibrationError> {
        Trajectory::fourier(self.offset, &self.sine, &self.cosine, self.period)
            .map_err(|e| excitation("coefficients", e.to_string()))
    }
}

fn excitation(field: &'static str, reason: impl Into<String>) -> CalibrationError {
    CalibrationError::Excitation {
        field,
        reason: reason.into(),
    }
}

/// The settings checked: a usable number of harmonics, samples and starts, a finite positive
/// period, region, margin and torque limit.
fn check<const D: usize>(
    limits: &ExcitationLimits<D>,
    design: &ExcitationDesign,
) -> Result<(), CalibrationError> {
    if !(1..=MAX_HARMONICS).contains(&design.harmonics) {
        let reason = format!("1 to {MAX_HARMONICS}, got {}", design.harmonics);
        return Err(excitation("harmonics", reason));
    }
    if !(design.period.is_finite() && (0.01..=3600.0).contains(&design.period)) {
        let reason = format!(
            "a time in [0.01, 3600] s, got {}",
            crate::robot::readable(design.period)
        );
        return Err(excitation("period", reason));
    }
    if !(4 * design.harmonics..=100_000).contains(&design.samples) {
        let reason = format!(
            "4 per harmonic ({}) to 100000 per period, got {}",
            4 * design.harmonics,
            design.samples
        );
        return Err(excitation("samples", reason));
    }
    if !(1..=1000).contains(&design.starts) || !(1..=1_000_000).contains(&design.iterations) {
        return Err(excitation(
            "starts",
            "1 to 1000 starts and 1 to 1000000 iterations",
        ));
    }
    if limits
        .half_width
        .iter()
        .any(|h| !(h.is_finite() && *h > 0.0))
    {
        return Err(excitation("region", "finite half-widths > 0 (m, and rad)"));
    }
    if !(limits.margin.is_finite() && (0.0..1.0).contains(&limits.margin)) {
        return Err(excitation("margin", "a distance in [0, 1)"));
    }
    if limits.torque_limit.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        || limits.centre.iter().any(|c| !c.is_finite())
    {
        return Err(excitation(
            "torque_limit",
            "a torque > 0 N m (infinite: none) about a finite centre",
        ));
    }
    Ok(())
}

/// The excitation trajectory of `robot` (its nominal dynamics and kinematics) within `limits`;
/// the search ends early, with [`CalibrationError::Interrupted`], once `stop` returns true.
pub fn design_excitation<R: Mechanism<D>, const D: usize>(
    robot: &R,
    limits: &ExcitationLimits<D>,
    design: &ExcitationDesign,
    stop: &dyn Fn() -> bool,
) -> Result<Excitation<D>, CalibrationError> {
    check(limits, design)?;
    let n = robot.n();
    let resolution = Resolution::new(n).map_err(|e| excitation("robot", e.to_string()))?;
    let problem = Problem {
        robot,
        limits,
        design,
        rank: region_rank(robot, limits, design.seed)?,
        evaluations: std::cell::Cell::new(0),
        stop,
        resolution,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(design.seed);
    let starts: Vec<Vec<f64>> = (0..design.starts)
        .map(|_| problem.random_start(&mut rng))
        .collect();
    let start_conditions: Vec<f64> = starts
        .iter()
        .map(|p| problem.evaluate(p).condition)
        .collect();
    let mut best: Option<(Vec<f64>, f64)> = None;
    for start in starts {
        let (p, cost) = problem.search(start)?;
        if best.as_ref().is_none_or(|(_, c)| cost < *c) {
            best = Some((p, cost));
        }
    }
    let (p, _) = best.ok_or_else(|| excitation("starts", "no start"))?;
    let eval = problem.evaluate(&p);
    if eval.violation > 0.0 || !eval.condition.is_finite() {
        return Err(excitation(
            "region",
            "no trajectory found within the limits: widen `region`, lower `margin` or raise \
             `torque_limit`",
        ));
    }
    let (sine, cosine) = problem.coefficients(&p);
    let start_condition = start_conditions
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    Ok(Excitation {
        offset: limits.centre,
        sine,
        cosine,
        period: design.period,
        condition: eval.condition,
        start_condition,
        information: eval.information,
        peak_torque: eval.peak_torque,
        least_distance: eval.least_distance,
        evaluations: problem.evaluations.get(),
    })
}

/// How many base parameters the regressor has: structural, so found from random velocities and
/// accelerations (seeded) at `poses`, which excite every column the robot has there.
fn structural_rank<R: Mechanism<D>, const D: usize>(
    robot: &R,
    poses: &[SVector<f64, D>],
    seed: u64,
) -> Result<usize, CalibrationError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(7));
    let cols = crate::model::parameter_count(robot) + 2;
    let mut y = DMatrix::zeros(D * poses.len(), cols);
    let mut motions = [BranchMotion::<D>::default(); MAX_BRANCHES];
    for (k, x) in poses.iter().enumerate() {
        let mut draw = || SVector::<f64, D>::from_fn(|_, _| 2.0 * rng.random::<f64>() - 1.0);
        let (v, a) = (draw(), draw());
        sample_rows(robot, (x, &v, &a), &mut motions, &mut y, D * k)
            .map_err(|e| excitation("region", e.to_string()))?;
    }
    Ok(base_columns(&unit_columns(&y)).0.len())
}

/// The condition number of `robot`'s column-normalised base regressor along `path` at
/// `samples` instants over `[0, span]` (the base columns the robot has, found at the same
/// poses): what [`design_excitation`] minimises, for any path; infinite where the path leaves
/// the reachable workspace.
pub fn excitation_condition<R: Mechanism<D>, const D: usize>(
    robot: &R,
    path: &Trajectory<D>,
    samples: usize,
) -> Result<f64, CalibrationError> {
    if !(2..=100_000).contains(&samples) {
        return Err(excitation("samples", format!("2 to 100000, got {samples}")));
    }
    let span = path.span();
    let refs: Vec<_> = (0..samples)
        .map(|k| path.reference(span * k as f64 / samples as f64))
        .collect();
    let poses: Vec<SVector<f64, D>> = refs.iter().map(|r| r.x).collect();
    let Ok(rank) = structural_rank(robot, &poses, 1) else {
        return Ok(f64::INFINITY);
    };
    let cols = crate::model::parameter_count(robot) + 2;
    let mut y = DMatrix::zeros(D * samples, cols);
    let mut motions = [BranchMotion::<D>::default(); MAX_BRANCHES];
    for (k, r) in refs.iter().enumerate() {
        if sample_rows(
            robot,
            (&r.x, &r.xdot, &r.xddot),
            &mut motions,
            &mut y,
            D * k,
        )
        .is_err()
        {
            return Ok(f64::INFINITY);
        }
    }
    Ok(at_rank(&y, rank).0)
}

/// The condition number of the `rank` base columns column-pivoted QR picks from `y`'s
/// column-normalised form, as [`super::identify_dynamics`] picks them (a path that leaves a
/// structural column unexcited has a near-dependent one among them, and a large condition), and
/// the geometric mean of those columns' singular values unnormalised.
fn at_rank(y: &DMatrix<f64>, rank: usize) -> (f64, f64) {
    let normed = unit_columns(y);
    let mut base = super::fit::pivot_order(&normed);
    base.truncate(rank);
    base.sort_unstable();
    let s = y.select_columns(&base).singular_values();
    let mean_log = s.iter().map(|v| v.max(1e-300).ln()).sum::<f64>() / s.len().max(1) as f64;
    (
        super::fit::condition(&normed.select_columns(&base)),
        mean_log.exp(),
    )
}

/// The number of base parameters at seeded poses in the region.
fn region_rank<R: Mechanism<D>, const D: usize>(
    robot: &R,
    limits: &ExcitationLimits<D>,
    seed: u64,
) -> Result<usize, CalibrationError> {
    let poses = super::workspace_poses(
        robot,
        &limits.centre,
        &limits.half_width,
        (60, limits.margin),
        seed,
    )
    .map_err(|e| excitation("region", e.to_string()))?;
    structural_rank(robot, &poses, seed)
}

/// What one trajectory achieves.
struct Evaluation {
    condition: f64,
    information: f64,
    /// How far it leaves the limits (0 within them).
    violation: f64,
    peak_torque: f64,
    least_distance: f64,
}

struct Problem<'a, R, const D: usize> {
    robot: &'a R,
    limits: &'a ExcitationLimits<D>,
    design: &'a ExcitationDesign,
    rank: usize,
    resolution: Resolution,
    evaluations: std::cell::Cell<u64>,
    stop: &'a dyn Fn() -> bool,
}

impl<R: Mechanism<D>, const D: usize> Problem<'_, R, D> {
    /// The sine and cosine coefficients of the parameter vector (harmonic-major).
    fn coefficients(&self, p: &[f64]) -> (Vec<SVector<f64, D>>, Vec<SVector<f64, D>>) {
        let l = self.design.harmonics;
        let row = |k: usize| SVector::<f64, D>::from_column_slice(&p[D * k..D * (k + 1)]);
        ((0..l).map(row).collect(), (l..2 * l).map(row).collect())
    }

    /// Coefficients of at most `half_width / (2 L)` each, so that the start stays within the
    /// region.
    fn random_start(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let l = self.design.harmonics;
        (0..2 * l * D)
            .map(|i| {
                let h = self.limits.half_width[i % D] / (2 * l) as f64;
                h * (2.0 * rng.random::<f64>() - 1.0)
            })
            .collect()
    }

    /// `log10` of the condition number or of the inverse information, plus a penalty beyond
    /// the limits that any feasible trajectory beats.
    fn objective(&self, p: &[f64]) -> f64 {
        let e = self.evaluate(p);
        if e.violation > 0.0
            || !e.condition.is_finite()
            || e.information.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return 1e3 + e.violation.min(1e6);
        }
        match self.design.criterion {
            Criterion::Condition => e.condition.log10(),
            Criterion::DOptimal => -e.information.log10(),
        }
    }

    fn evaluate(&self, p: &[f64]) -> Evaluation {
        self.evaluations.set(self.evaluations.get() + 1);
        let infeasible = |violation: f64| Evaluation {
            condition: f64::INFINITY,
            information: 0.0,
            violation,
            peak_torque: f64::NAN,
            least_distance: 0.0,
        };
        let (sine, cosine) = self.coefficients(p);
        let Ok(path) = Trajectory::fourier(self.limits.centre, &sine, &cosine, self.design.period)
        else {
            return infeasible(1e6);
        };
        let m = self.design.samples;
        let cols = crate::model::parameter_count(self.robot) + 2;
        let mut y = DMatrix::zeros(D * m, cols);
        let mut motions = [BranchMotion::<D>::default(); MAX_BRANCHES];
        let mut tau = [0.0; MAX_BRANCHES];
        let (mut violation, mut peak, mut least) = (0.0, 0.0_f64, 1.0_f64);
        for k in 0..m {
            let r = path.reference(self.design.period * k as f64 / m as f64);
            violation += self.region_violation(&r.x);
            let Ok(q) = self.robot.ik(&r.x) else {
                violation += 10.0;
                continue;
            };
            let distance = self.robot.singularity_at(&q, &r.x).distance();
            least = least.min(distance);
            if distance <= self.limits.margin {
                violation += 1.0 + (self.limits.margin - distance) / self.limits.margin.max(1e-9);
                continue;
            }
            if sample_rows(
                self.robot,
                (&r.x, &r.xdot, &r.xddot),
                &mut motions,
                &mut y,
                D * k,
            )
            .is_err()
            {
                violation += 10.0;
                continue;
            }
            let n = self.robot.n();
            let (f, s) =
                crate::model::force_from(self.robot, &motions[..n], (&r.x, &r.xdot), &r.xddot);
            if self.resolution.min_norm(&s, &f, &mut tau[..n]).is_err() {
                violation += 10.0;
                continue;
            }
            let worst = tau[..n].iter().fold(0.0_f64, |w, t: &f64| w.max(t.abs()));
            peak = peak.max(worst);
            violation += (worst / self.limits.torque_limit - 1.0).max(0.0);
        }
        if violation > 0.0 {
            return infeasible(violation);
        }
        let (condition, information) = at_rank(&y, self.rank);
        Evaluation {
            condition,
            information,
            violation,
            peak_torque: peak,
            least_distance: least,
        }
    }

    /// How far `x` is beyond the region, in half-widths summed over the coordinates.
    fn region_violation(&self, x: &SVector<f64, D>) -> f64 {
        (0..D)
            .map(|c| {
                let d = (x[c] - self.limits.centre[c]).abs() / self.limits.half_width[c];
                (d - 1.0).max(0.0)
            })
            .sum()
    }

    /// The simplex search from `start`: the best parameters and their cost.
    fn search(&self, start: Vec<f64>) -> Result<(Vec<f64>, f64), CalibrationError> {
        let l = self.design.harmonics;
        let mut simplex = vec![start.clone()];
        for i in 0..start.len() {
            let mut v = start.clone();
            v[i] += 0.5 * self.limits.half_width[i % D] / (2 * l) as f64;
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-10)
            .map_err(|e| excitation("starts", e.to_string()))?;
        let result = Executor::new(Cost(self), solver)
            .configure(|s| s.max_iters(self.design.iterations))
            .run()
            .map_err(|e| match (self.stop)() {
                true => CalibrationError::Interrupted,
                false => excitation("starts", e.to_string()),
            })?;
        let state = result.state();
        let best = state.get_best_param().cloned().unwrap_or(start);
        Ok((best, state.get_best_cost()))
    }
}

/// The objective as `argmin` asks for it.
struct Cost<'p, 'a, R, const D: usize>(&'p Problem<'a, R, D>);

impl<R: Mechanism<D>, const D: usize> CostFunction for Cost<'_, '_, R, D> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        if (self.0.stop)() {
            return Err(argmin::core::Error::msg("stopped"));
        }
        Ok(self.0.objective(p))
    }
}
