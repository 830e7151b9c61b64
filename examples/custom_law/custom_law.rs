//! A law the crate does not ship, registered under a name, in the tool's every subcommand.
//!
//! `pid_gravity`: a task-space PID with the estimated model's gravity,
//! `tau = (S-hat^T)^+ [Kp e + Ki z - Kd X' + G-hat(q)]`, `z' = e` (the integral held within
//! `windup`), with `S-hat` and `G-hat` of the estimated model at the measured angles (eq. 14
//! with an integral, damped in the task space). The integral removes the
//! steady error an unknown payload leaves under PD + gravity (eq. 14), the way the neural PD's
//! weights do, without a network.
//!
//! This file is a user's whole `main`: the law, its parameters, and `main_with`. Run it like
//! the tool, from the repository's root:
//!
//! ```text
//! cargo run --release -p parallel_npd_cli --example custom_law -- suite examples/custom_law/suite.toml
//! cargo run --release -p parallel_npd_cli --example custom_law -- sweep examples/custom_law/payload.toml --out out/custom_law
//! ```

use nalgebra::Vector2;
use parallel_npd::control::{AdaptiveLaw, ControlError, Controller, Observation};
use parallel_npd::model::gravity_at;
use parallel_npd::robot::Robot;
use parallel_npd::scene::{LawContext, Registry, RegistryError};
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
    /// The largest integral per axis, m s (anti-windup).
    #[serde(default = "default_windup")]
    pub windup: f64,
}

fn default_windup() -> f64 {
    0.05
}

/// The law: gains and the estimated model it computes `S-hat` and `G-hat` from.
#[derive(Debug, Clone)]
pub struct PidGravity {
    model: Robot,
    params: PidGravityParams,
}

impl PidGravity {
    /// Checks every gain: finite and > 0 (`ki` may be 0).
    pub fn new(model: Robot, params: PidGravityParams) -> Result<Self, ControlError> {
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

impl AdaptiveLaw for PidGravity {
    fn actuators(&self) -> usize {
        self.model.n()
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn initial_state(&self, state: &mut [f64]) {
        state.fill(0.0);
    }
    fn evaluate(
        &self,
        obs: &Observation,
        z: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let p = &self.params;
        let e = obs.x_tilde();
        let z = Vector2::new(z[0], z[1]);
        let f = p.kp * e + p.ki * z - p.kd * obs.xdot + gravity_at(&self.model, &obs.q)?;
        obs.s_matrix(&self.model)?.pinv_t_mul(&f, tau)?;
        // Integrate the error, but not past the windup bound (nor further out once there).
        for k in 0..2 {
            let held = z[k].abs() >= p.windup && z[k] * e[k] > 0.0;
            rate[k] = if held { 0.0 } else { e[k] };
        }
        Ok(())
    }
}

/// The laws this program adds to the tool's.
pub fn laws() -> Result<Registry, RegistryError> {
    Registry::new().with_law(
        "pid_gravity",
        |params: &PidGravityParams, at: &LawContext<'_>| {
            let law = PidGravity::new(at.estimated().clone(), params.clone())?;
            Ok(Controller::adaptive(law))
        },
    )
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
