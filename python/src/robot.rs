//! `Robot`: a robot of either kind (a point robot, `X = (x, y)`; a platform robot, `X = (x, y,
//! psi)`) with its kinematics (eqs. 3-7), its task-space dynamics (eq. 8), the inverse dynamics
//! and redundancy resolution, every array a numpy array of the task dimension. Each method is
//! written once, generic over the kind.

use crate::convert::{json_to_py, matrix, task_vector, vector};
use crate::errors;
use nalgebra::SVector;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use parallel_npd::model::{
    Resolution, ResolutionError, forward_dynamics, inverse_dynamics, required_force, task_space_at,
};
use parallel_npd::robot::{
    AssemblyMode, MAX_BRANCHES, Mechanism, ModelError, PlatformRobot, Robot as PointRobot,
};
use parallel_npd::scene::PLATFORM_PRESETS;
use pyo3::prelude::*;

/// A robot of either kind.
#[derive(Debug, Clone)]
pub(crate) enum AnyRobot {
    /// Branches meeting at the end effector.
    Point(PointRobot),
    /// Branches holding a platform.
    Platform(PlatformRobot),
}

/// Evaluates `$body` with `$r` bound to the typed robot inside an [`AnyRobot`].
macro_rules! with_robot {
    ($robot:expr, $r:ident => $body:expr) => {
        match $robot {
            AnyRobot::Point($r) => $body,
            AnyRobot::Platform($r) => $body,
        }
    };
}

/// A robot: `N` two-link branches whose tips meet at the end effector (a point robot) or hold
/// a platform at its attachment points (a platform robot), `N` actuated base joints. Positions
/// in m, angles in rad, torques in N m; task vectors have the robot's `dim` (2 or 3) entries.
#[pyclass(module = "parallel_npd", frozen)]
pub struct Robot {
    pub(crate) robot: AnyRobot,
}

/// `M`, `C` and `G` as arrays.
type Mcg<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
);

fn model_error(e: ModelError) -> PyErr {
    errors::argument("robot", e)
}

fn resolution_error(e: ResolutionError) -> PyErr {
    errors::argument("resolution", e)
}

/// A task-space vector argument of the robot's dimension.
fn arg<const D: usize>(v: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<SVector<f64, D>> {
    let unit = if D == 2 { "m" } else { "m, m, rad" };
    task_vector(v.as_slice()?, name, unit)
}

fn square<'py, const D: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, D, D>,
) -> Bound<'py, PyArray2<f64>> {
    matrix(
        py,
        (0..D).map(|i| m.row(i).iter().copied().collect()).collect(),
        D,
    )
}

/// The joint angles at `x`: the inverse kinematics (eq. 3).
fn ik_at<R: Mechanism<D>, const D: usize>(
    r: &R,
    x: &SVector<f64, D>,
) -> PyResult<parallel_npd::robot::Configuration> {
    r.ik(x).map_err(model_error)
}

/// `S` (N x D) at `x`.
fn s_of<'py, R: Mechanism<D>, const D: usize>(
    py: Python<'py>,
    r: &R,
    x: &SVector<f64, D>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let s = r.s_at(&ik_at(r, x)?, x).map_err(model_error)?;
    Ok(matrix(
        py,
        s.rows()
            .iter()
            .map(|row| row.iter().copied().collect())
            .collect(),
        D,
    ))
}

/// `W` (2N x D) at `x`: the actuated rows then the passive ones, as `q = [theta.., phi..]`.
fn w_of<'py, R: Mechanism<D>, const D: usize>(
    py: Python<'py>,
    r: &R,
    x: &SVector<f64, D>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let w = r.w_at(&ik_at(r, x)?, x).map_err(model_error)?;
    let rows = w
        .row_iter()
        .map(|row| row.iter().copied().collect())
        .collect();
    Ok(matrix(py, rows, D))
}

/// A resolution of `r`'s drives within `limits`, with `preload` on the internal force's sides
/// at `at`.
fn resolution_at<R: Mechanism<D>, const D: usize>(
    r: &R,
    at: &SVector<f64, D>,
    (limits, preload): (Option<Vec<f64>>, Option<f64>),
) -> PyResult<Resolution> {
    let mut res = Resolution::new(r.n()).map_err(resolution_error)?;
    if let Some(l) = limits {
        res = res.with_limits(&l).map_err(resolution_error)?;
    }
    let Some(p) = preload else { return Ok(res) };
    let s = r.s_at(&ik_at(r, at)?, at).map_err(model_error)?;
    let sides = Resolution::null_space_sides(&s).map_err(resolution_error)?;
    res.with_preload(&sides, p).map_err(resolution_error)
}

fn check_tau<R: Mechanism<D>, const D: usize>(r: &R, tau: &[f64]) -> PyResult<()> {
    if tau.len() != r.n() || !tau.iter().all(|t| t.is_finite()) {
        return Err(errors::argument(
            "tau",
            format!("needs {} finite torques (N m), got {tau:?}", r.n()),
        ));
    }
    Ok(())
}

impl Robot {
    pub(crate) fn point(robot: PointRobot) -> Self {
        Self {
            robot: AnyRobot::Point(robot),
        }
    }
    pub(crate) fn platform(robot: PlatformRobot) -> Self {
        Self {
            robot: AnyRobot::Platform(robot),
        }
    }

    /// Forward kinematics of a point robot: both assemblies of branches 1 and 2, the one the
    /// other branches close on within `tol` and nearest to `guess`.
    fn point_fk(
        r: &PointRobot,
        theta: &[f64],
        guess: SVector<f64, 2>,
        tol: f64,
    ) -> PyResult<SVector<f64, 2>> {
        let mut found: Vec<SVector<f64, 2>> = [AssemblyMode::Left, AssemblyMode::Right]
            .into_iter()
            .filter_map(|mode| r.fk(theta, mode, tol).ok())
            .collect();
        found.sort_by(|a, b| (a - guess).norm().total_cmp(&(b - guess).norm()));
        match found.first() {
            Some(x) => Ok(*x),
            None => Err(model_error(
                r.fk_near_within(theta, &guess, tol).err().unwrap_or(
                    ModelError::BadRobotParameter {
                        field: "theta",
                        reason: "no assembly closes every branch".into(),
                    },
                ),
            )),
        }
    }

    /// The mean of the base points (a point robot's default guess) or the platform's home.
    fn centre<R: Mechanism<D>, const D: usize>(r: &R) -> SVector<f64, D> {
        let b = r.branches();
        let c = b
            .iter()
            .map(|br| br.base_point())
            .sum::<nalgebra::Vector2<f64>>()
            / b.len() as f64;
        if D == 2 {
            SVector::from_fn(|i, _| c[i])
        } else {
            SVector::zeros()
        }
    }
}

#[pymethods]
impl Robot {
    /// A preset: point robots `"paper"` (Table I), `"five_bar"`, `"four_branch"`; platform
    /// robots `"three_rrr"`, `"four_rrr"`.
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        match name {
            "three_rrr" => return Ok(Self::platform(PlatformRobot::three_rrr())),
            "four_rrr" => return Ok(Self::platform(PlatformRobot::four_rrr())),
            _ => {}
        }
        PointRobot::preset(name).map(Self::point).ok_or_else(|| {
            errors::argument(
                "preset",
                format!(
                    "`{name}`: expected one of {}, {}",
                    parallel_npd::robot::PRESET_NAMES.join(", "),
                    PLATFORM_PRESETS.join(", ")
                ),
            )
        })
    }

    /// `"point"` or `"platform"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match &self.robot {
            AnyRobot::Point(_) => "point",
            AnyRobot::Platform(_) => "platform",
        }
    }

    /// The task dimension: 2 (`(x, y)`) or 3 (`(x, y, psi)`).
    #[getter]
    fn dim(&self) -> usize {
        match &self.robot {
            AnyRobot::Point(_) => 2,
            AnyRobot::Platform(_) => 3,
        }
    }

    /// Number of branches `N` (= actuators `m`).
    #[getter]
    fn n(&self) -> usize {
        with_robot!(&self.robot, r => r.n())
    }

    /// The length of each task coordinate's unit, m: `[1, 1]`, or a platform's `[1, 1, L]`
    /// (sizes of task vectors are taken as `|(x, y, L psi)|`).
    fn task_scale<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        with_robot!(&self.robot, r => vector(py, &r.task_scale()))
    }

    /// The description (branches, gravity, payload or platform, damping) as a dict.
    fn description(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = match &self.robot {
            AnyRobot::Point(r) => serde_json::to_value(r.description()),
            AnyRobot::Platform(r) => serde_json::to_value(r.description()),
        }
        .map_err(errors::internal)?;
        json_to_py(py, &v)
    }

    /// Inverse kinematics (eq. 3) at `X`: `q = [theta_1 .. theta_N, phi_1 .. phi_N]` (rad; the
    /// actuated angles first, then the elbows' relative angles).
    fn ik<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        with_robot!(&self.robot, r => {
            let q = ik_at(r, &arg(&x, "x")?)?;
            Ok(PyArray1::from_slice(py, q.as_slice()))
        })
    }

    /// Forward kinematics from the active angles `theta` (N, rad): the pose nearest to `guess`
    /// (default the base points' centre, a platform's home); a point robot's other branches
    /// must close within `tol` m.
    #[pyo3(signature = (theta, guess = None, tol = 1e-9))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        theta: Vec<f64>,
        guess: Option<PyReadonlyArray1<'_, f64>>,
        tol: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        if theta.len() != n {
            return Err(errors::argument(
                "theta",
                format!("needs {n} angles (rad), got {}", theta.len()),
            ));
        }
        match &self.robot {
            AnyRobot::Point(r) => {
                let guess = match &guess {
                    Some(g) => arg(g, "guess")?,
                    None => Self::centre(r),
                };
                Ok(vector(py, &Self::point_fk(r, &theta, guess, tol)?))
            }
            AnyRobot::Platform(r) => {
                let guess = match &guess {
                    Some(g) => arg(g, "guess")?,
                    None => Self::centre(r),
                };
                let x = r.fk_near(&theta, &guess).map_err(model_error)?;
                Ok(vector(py, &x))
            }
        }
    }

    /// The actuation Jacobian `S` (eq. 6, N x D) at `X`: `theta' = S X'`.
    #[allow(non_snake_case)]
    fn S<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        with_robot!(&self.robot, r => s_of(py, r, &arg(&x, "x")?))
    }

    /// `W` (eq. 4, 2N x D) at `X`: all joint rates `q' = W X'`.
    #[allow(non_snake_case)]
    fn W<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        with_robot!(&self.robot, r => w_of(py, r, &arg(&x, "x")?))
    }

    /// Task-space `M` (D x D), `C` (D x D) and `G` (D) of eq. (8) at `(X, X')`.
    #[allow(non_snake_case)]
    #[pyo3(signature = (x, xdot = None))]
    fn MCG<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        xdot: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Mcg<'py>> {
        with_robot!(&self.robot, r => {
            let v = match &xdot {
                Some(v) => arg(v, "xdot")?,
                None => SVector::zeros(),
            };
            let (ts, _) = task_space_at(r, &arg(&x, "x")?, &v).map_err(model_error)?;
            Ok((square(py, &ts.m), square(py, &ts.c), vector(py, &ts.g)))
        })
    }

    /// Singularity measures at `X`: `{"cond_s": cond(S) in the task metric, "min_abs_sin_phi":
    /// min |sin phi_i|, "distance": the smaller of 1/cond(S) and min |sin phi_i|}`.
    fn singularity(&self, py: Python<'_>, x: PyReadonlyArray1<'_, f64>) -> PyResult<Py<PyAny>> {
        let m = with_robot!(&self.robot, r => {
            let x = arg(&x, "x")?;
            r.singularity_at(&ik_at(r, &x)?, &x)
        });
        let v = serde_json::json!({
            "cond_s": m.cond_s, "min_abs_sin_phi": m.min_abs_sin_phi, "distance": m.distance()
        });
        json_to_py(py, &v)
    }

    /// `X''` under torques `tau` (N m) at `(X, X')`: the forward dynamics of eq. (8).
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        xdot: PyReadonlyArray1<'_, f64>,
        tau: Vec<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        with_robot!(&self.robot, r => {
            check_tau(r, &tau)?;
            let a = forward_dynamics(r, &arg(&x, "x")?, &arg(&xdot, "xdot")?, &tau)
                .map_err(model_error)?;
            Ok(vector(py, &a))
        })
    }

    /// The task-space force (a platform's wrench) eq. (8) needs for `X''` at `(X, X')`.
    fn required_force<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        xdot: PyReadonlyArray1<'_, f64>,
        xddot: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        with_robot!(&self.robot, r => {
            let state = (&arg(&x, "x")?, &arg(&xdot, "xdot")?, &arg(&xddot, "xddot")?);
            let (f, _) = required_force(r, state.0, state.1, state.2).map_err(model_error)?;
            Ok(vector(py, &f))
        })
    }

    /// The closed chain's inverse dynamics: torques (N m) that give `X''` at `(X, X')`, of
    /// least norm, or within `limits` (N m per drive) with every drive held to its side by
    /// `preload` N m; an error naming the direction when no torque within them does.
    #[pyo3(signature = (x, xdot, xddot, limits = None, preload = None))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        xdot: PyReadonlyArray1<'_, f64>,
        xddot: PyReadonlyArray1<'_, f64>,
        limits: Option<Vec<f64>>,
        preload: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        with_robot!(&self.robot, r => {
            let state = (arg(&x, "x")?, arg(&xdot, "xdot")?, arg(&xddot, "xddot")?);
            let res = resolution_at(r, &state.0, (limits, preload))?;
            let mut tau = [0.0; MAX_BRANCHES];
            inverse_dynamics(r, (&state.0, &state.1, &state.2), &res, &mut tau[..r.n()])
                .map_err(|e| errors::argument("inverse_dynamics", e))?;
            Ok(PyArray1::from_slice(py, &tau[..r.n()]))
        })
    }

    /// Redundancy resolution at `X`: torques with `S^T tau = force` (N; a platform's wrench, N
    /// and N m), of least norm, or within `limits` with the `preload` (as `inverse_dynamics`).
    #[pyo3(signature = (x, force, limits = None, preload = None))]
    fn resolve<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        force: PyReadonlyArray1<'_, f64>,
        limits: Option<Vec<f64>>,
        preload: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        with_robot!(&self.robot, r => {
            let x = arg(&x, "x")?;
            let res = resolution_at(r, &x, (limits, preload))?;
            let s = r.s_at(&ik_at(r, &x)?, &x).map_err(model_error)?;
            let mut tau = [0.0; MAX_BRANCHES];
            res.solve(&s, &arg(&force, "force")?, &mut tau[..r.n()])
                .map_err(resolution_error)?;
            Ok(PyArray1::from_slice(py, &tau[..r.n()]))
        })
    }

    fn __repr__(&self) -> String {
        format!("Robot(kind={:?}, n={})", self.kind(), self.n())
    }
}
