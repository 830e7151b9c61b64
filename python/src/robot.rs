//! `Robot`: a robot description with its kinematics (eqs. 3-7), its task-space dynamics
//! (eq. 8), the inverse dynamics and redundancy resolution, every array a numpy array.

use crate::convert::json_to_py;
use crate::errors;
use nalgebra::Vector2;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use parallel_npd::model::{
    Resolution, ResolutionError, forward_dynamics, inverse_dynamics, required_force, task_space_at,
};
use parallel_npd::robot::{AssemblyMode, ModelError, Robot as RustRobot};
use pyo3::prelude::*;

/// A robot: `N` two-link branches whose tips meet at the end effector `X` (m), `N` actuated
/// base joints. Positions in m, angles in rad, torques in N m.
#[pyclass(module = "parallel_npd", frozen)]
pub struct Robot {
    pub(crate) robot: RustRobot,
}

fn model_error(e: ModelError) -> PyErr {
    errors::argument("robot", e)
}

fn resolution_error(e: ResolutionError) -> PyErr {
    errors::argument("resolution", e)
}

/// A length-2 point from an array.
fn point(v: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<Vector2<f64>> {
    match v.as_slice()? {
        [a, b] if a.is_finite() && b.is_finite() => Ok(Vector2::new(*a, *b)),
        [_, _] => Err(errors::argument(name, "must be finite")),
        s => Err(errors::argument(
            name,
            format!("needs 2 values (m), got {}", s.len()),
        )),
    }
}

/// `M`, `C` and `G` as arrays.
type Mcg<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
);

fn vec2<'py>(py: Python<'py>, v: Vector2<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, vec![v.x, v.y])
}

fn mat2<'py>(py: Python<'py>, m: &nalgebra::Matrix2<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, vec![m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]).reshape([2, 2])
}

impl Robot {
    pub(crate) fn of(robot: RustRobot) -> Self {
        Self { robot }
    }

    fn resolution(&self, limits: Option<Vec<f64>>, preload: Option<f64>) -> PyResult<Resolution> {
        let mut r = Resolution::new(self.robot.n()).map_err(resolution_error)?;
        if let Some(l) = limits {
            r = r.with_limits(&l).map_err(resolution_error)?;
        }
        Ok(match preload {
            Some(p) => {
                let sides = self.sides_at_home()?;
                r.with_preload(&sides, p).map_err(resolution_error)?
            }
            None => r,
        })
    }

    /// The sides of the internal force at the preset's home (or the workspace centre).
    fn sides_at_home(&self) -> PyResult<Vec<f64>> {
        let c = self.centre();
        let q = self.robot.ik(&c).map_err(model_error)?;
        let s = self.robot.s_matrix(&q).map_err(model_error)?;
        Resolution::null_space_sides(&s).map_err(resolution_error)
    }

    /// The mean of the base points: inside the workspace of the shipped robots.
    fn centre(&self) -> Vector2<f64> {
        let b = self.robot.branches();
        b.iter().map(|br| br.base_point()).sum::<Vector2<f64>>() / b.len() as f64
    }
}

#[pymethods]
impl Robot {
    /// A preset: `"paper"` (Table I), `"five_bar"`, `"four_branch"`.
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        RustRobot::preset(name).map(Self::of).ok_or_else(|| {
            errors::argument(
                "preset",
                format!("`{name}`: expected \"paper\", \"five_bar\" or \"four_branch\""),
            )
        })
    }

    /// Number of branches `N` (= actuators `m`).
    #[getter]
    fn n(&self) -> usize {
        self.robot.n()
    }

    /// The description (branches, gravity, payload, damping) as a dict.
    fn description(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = serde_json::to_value(self.robot.description()).map_err(errors::internal)?;
        json_to_py(py, &v)
    }

    /// Inverse kinematics (eq. 3) at `X`: `q = [theta_1 .. theta_N, phi_1 .. phi_N]` (rad; the
    /// actuated angles first, then the elbows' relative angles).
    fn ik<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.robot.ik(&point(&x, "x")?).map_err(model_error)?;
        Ok(PyArray1::from_slice(py, q.as_slice()))
    }

    /// Forward kinematics from the active angles `theta` (N, rad): the assembly nearest to
    /// `guess` (m; default the base points' centre); the other branches must close within
    /// `tol` m.
    #[pyo3(signature = (theta, guess = None, tol = 1e-9))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        theta: Vec<f64>,
        guess: Option<PyReadonlyArray1<'_, f64>>,
        tol: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if theta.len() != self.robot.n() {
            return Err(errors::argument(
                "theta",
                format!("needs {} angles (rad), got {}", self.robot.n(), theta.len()),
            ));
        }
        let guess = match guess {
            Some(g) => point(&g, "guess")?,
            None => self.centre(),
        };
        // Both assemblies of branches 1 and 2; the ones the other branches close on, the
        // nearest to `guess` first.
        let mut found: Vec<Vector2<f64>> = [AssemblyMode::Left, AssemblyMode::Right]
            .into_iter()
            .filter_map(|mode| self.robot.fk(&theta, mode, tol).ok())
            .collect();
        found.sort_by(|a, b| (a - guess).norm().total_cmp(&(b - guess).norm()));
        match found.first() {
            Some(x) => Ok(vec2(py, *x)),
            None => Err(model_error(
                self.robot.fk_near(&theta, &guess, tol).err().unwrap_or(
                    ModelError::BadRobotParameter {
                        field: "theta",
                        reason: "no assembly closes every branch".into(),
                    },
                ),
            )),
        }
    }

    /// The actuation Jacobian `S` (eq. 6, N x 2) at `X`: `theta' = S X'`.
    #[allow(non_snake_case)]
    fn S<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.robot.ik(&point(&x, "x")?).map_err(model_error)?;
        let s = self.robot.s_matrix(&q).map_err(model_error)?;
        let flat: Vec<f64> = (0..s.m())
            .flat_map(|i| [s.row(i)[0], s.row(i)[1]])
            .collect();
        PyArray1::from_vec(py, flat).reshape([s.m(), 2])
    }

    /// `W` (eq. 4, 2N x 2) at `X`: all joint rates `q' = W X'`.
    #[allow(non_snake_case)]
    fn W<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.robot.ik(&point(&x, "x")?).map_err(model_error)?;
        let w = self.robot.w_matrix(&q).map_err(model_error)?;
        let flat: Vec<f64> = (0..w.nrows())
            .flat_map(|i| [w[(i, 0)], w[(i, 1)]])
            .collect();
        PyArray1::from_vec(py, flat).reshape([w.nrows(), 2])
    }

    /// Task-space `M` (2 x 2), `C` (2 x 2) and `G` (2) of eq. (8) at `(X, X')`.
    #[allow(non_snake_case)]
    #[pyo3(signature = (x, xdot = None))]
    fn MCG<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        xdot: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Mcg<'py>> {
        let v = match xdot {
            Some(v) => point(&v, "xdot")?,
            None => Vector2::zeros(),
        };
        let (ts, _) = task_space_at(&self.robot, &point(&x, "x")?, &v).map_err(model_error)?;
        Ok((mat2(py, &ts.m)?, mat2(py, &ts.c)?, vec2(py, ts.g)))
    }

    /// Singularity measures at `X`: `{"cond_s": cond(S), "min_abs_sin_phi": min |sin phi_i|,
    /// "distance": the smaller of 1/cond(S) and min |sin phi_i|}`.
    fn singularity(&self, py: Python<'_>, x: PyReadonlyArray1<'_, f64>) -> PyResult<Py<PyAny>> {
        let q = self.robot.ik(&point(&x, "x")?).map_err(model_error)?;
        let m = self.robot.singularity(&q);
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
        self.check_tau(&tau)?;
        let a = forward_dynamics(&self.robot, &point(&x, "x")?, &point(&xdot, "xdot")?, &tau)
            .map_err(model_error)?;
        Ok(vec2(py, a))
    }

    /// The task-space force eq. (8) needs for `X''` at `(X, X')`, N.
    fn required_force<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        xdot: PyReadonlyArray1<'_, f64>,
        xddot: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (f, _) = required_force(
            &self.robot,
            &point(&x, "x")?,
            &point(&xdot, "xdot")?,
            &point(&xddot, "xddot")?,
        )
        .map_err(model_error)?;
        Ok(vec2(py, f))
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
        let r = self.resolution(limits, preload)?;
        let mut tau = vec![0.0; self.robot.n()];
        let state = (
            &point(&x, "x")?,
            &point(&xdot, "xdot")?,
            &point(&xddot, "xddot")?,
        );
        inverse_dynamics(&self.robot, state, &r, &mut tau)
            .map_err(|e| errors::argument("inverse_dynamics", e))?;
        Ok(PyArray1::from_vec(py, tau))
    }

    /// Redundancy resolution at `X`: torques with `S^T tau = force` (N), of least norm, or
    /// within `limits` with the `preload` (as `inverse_dynamics`).
    #[pyo3(signature = (x, force, limits = None, preload = None))]
    fn resolve<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        force: PyReadonlyArray1<'_, f64>,
        limits: Option<Vec<f64>>,
        preload: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let r = self.resolution(limits, preload)?;
        let q = self.robot.ik(&point(&x, "x")?).map_err(model_error)?;
        let s = self.robot.s_matrix(&q).map_err(model_error)?;
        let mut tau = vec![0.0; self.robot.n()];
        r.solve(&s, &point(&force, "force")?, &mut tau)
            .map_err(resolution_error)?;
        Ok(PyArray1::from_vec(py, tau))
    }

    fn __repr__(&self) -> String {
        format!("Robot(n={})", self.robot.n())
    }
}

impl Robot {
    fn check_tau(&self, tau: &[f64]) -> PyResult<()> {
        if tau.len() != self.robot.n() || !tau.iter().all(|t| t.is_finite()) {
            return Err(errors::argument(
                "tau",
                format!(
                    "needs {} finite torques (N m), got {:?}",
                    self.robot.n(),
                    tau
                ),
            ));
        }
        Ok(())
    }
}
