//! A law the crate does not ship, registered under a name, in the tool's every subcommand.
//!
//! `pid_gravity`: a task-space PID with the estimated model's gravity,
//! `tau = (S-hat^T)^+ [T (kp T e + ki T z - kd T X') + G-hat(q)]`, `z' = e` (the integral held
//! within `windup`), with `S-hat` and `G-hat` of the estimated model at the measured angles
//! (eq. 14 with an integral, damped in the task space) and `T = diag(task_scale)` the task
//! metric (the identity for a point robot; `diag(1, 1, L)` for a platform, so that the gains
//! act on `(x, y, L psi)`, all in metres). The integral removes the steady error an unknown
//! payload leaves under PD + gravity (eq. 14), the way the neural PD's weights do, without a
//! network.
//!
//! Written once against the crate's `Mechanism` ([`GenericLaw`]), it runs on point and
//! platform robots alike. This file is a user's whole `main`: the law, its parameters, and
//! `main_with`. Run it like the tool, from the repository's root:
//!
//! ```text
//! cargo run --release -p parallel_npd_cli --example custom_law -- suite examples/custom_law/suite.toml
//! cargo run --release -p parallel_npd_cli --example custom_law -- sweep examples/custom_law/payload.toml --out out/custom_law
//! ```

use nalgebra::SVector;
use parallel_npd::control::{AdaptiveLaw, ControlError, Controller, Observation};
use parallel_npd::model::gravity_at;
use parallel_npd::robot::Mechanism;
use parallel_npd::scene::{GenericLaw, LawContext, Registry, RegistryError};
use serde::Deserialize;

/// `[controller.params]` of `law = "pid_gravity"`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGravityParams {
    /// Proportional gain, N/m.
    pub kp: f64,
    /// Integral gain, N/(m s).
    pub ki: f64,
    /// Derivative gain on the measured velocity, N s/m.
    pub kd: f64,
    /// The largest integral per axis, m s (anti-windup; in the task metric).
    #[serde(default = "default_windup")]
    pub windup: f64,
}

fn default_windup() -> f64 {
    0.05
}

/// The law: gains and the estimated model (of any kind `R`, `D` task coordinates) it computes
/// `S-hat` and `G-hat` from.
#[derive(Debug, Clone)]
pub struct PidGravity<R> {
    model: R,
    params: PidGravityParams,
}

impl<R> PidGravity<R> {
    /// Checks every gain: finite and > 0 (`ki` may be 0).
    pub fn new(model: R, params: PidGravityParams) -> Result<Self, ControlError> {
        let checks = [
            ("kp", params.kp, false),
            ("ki", params.ki, true),
            ("kd", params.kd, false),
            ("windup", params.windup, false),
        ];
        for (field, v, zero_ok) in checks {
            if !v.is_finite() || v < 0.0 || (v == 0.0 && !zero_ok) {
                let bound = if zero_ok { ">= 0" } else { "> 0" };
                return Err(ControlError::Setting {
                    field,
                    reason: format!("must be finite and {bound}, got {v}"),
                });
            }
        }
        Ok(Self { model, params })
    }
}

impl<R: Mechanism<D>, const D: usize> AdaptiveLaw<D> for PidGravity<R> {
    fn actuators(&self) -> usize {
        self.model.n()
    }
    fn state_dim(&self) -> usize {
        D
    }
    fn initial_state(&self, state: &mut [f64]) {
        state.fill(0.0);
    }
    fn evaluate(
        &self,
        obs: &Observation<D>,
        z: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let p = &self.params;
        let t = self.model.task_scale();
        let e = obs.x_tilde();
        let z = SVector::<f64, D>::from_column_slice(&z[..D]);
        let pid = p.kp * e.component_mul(&t) + p.ki * z.component_mul(&t)
            - p.kd * obs.xdot.component_mul(&t);
        let f = pid.component_mul(&t) + gravity_at(&self.model, &obs.q, &obs.x)?;
        obs.s_matrix(&self.model)?.pinv_t_mul(&f, tau)?;
        // Integrate the error, but not past the windup bound (nor further out once there).
        for k in 0..D {
            let held = (z[k] * t[k]).abs() >= p.windup && z[k] * e[k] > 0.0;
            rate[k] = if held { 0.0 } else { e[k] };
        }
        Ok(())
    }
}

/// `pid_gravity` for every kind of robot.
pub struct PidGravityLaw;

impl GenericLaw for PidGravityLaw {
    type Params = PidGravityParams;
    fn build<R: Mechanism<D>, const D: usize>(
        &self,
        params: &PidGravityParams,
        at: &LawContext<'_, R, D>,
    ) -> Result<Controller<D>, ControlError> {
        let law = PidGravity::new(at.estimated().clone(), params.clone())?;
        Ok(Controller::adaptive(law))
    }
}

/// The laws this program adds to the tool's.
pub fn laws() -> Result<Registry, RegistryError> {
    Registry::new().with_generic_law("pid_gravity", PidGravityLaw)
}

#[allow(dead_code)] // The tests compile this file for `laws` alone.
fn main() {
    match laws() {
        Ok(laws) => parallel_npd_cli::main_with(laws),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
