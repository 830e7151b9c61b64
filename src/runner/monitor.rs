//! The one fault monitor and sample recorder both runners share: every run-time check and the
//! construction of a [`Sample`] are written once, here.

use super::{Fault, Limits, Sample};
use crate::control::ControlLoop;
use crate::robot::{Configuration, SingularityMeasure};
use nalgebra::Vector2;

/// The measured state of the robot at one instant, as either runner knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// `X`, m.
    pub x: Vector2<f64>,
    /// `X'`, m/s.
    pub xdot: Vector2<f64>,
    /// Continuous joint angles.
    pub q: Configuration,
    /// Loop-closure gap (engine only), m.
    pub loop_gap: Option<f64>,
}

/// Checks a run against its [`Limits`] and for non-finite values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultMonitor {
    limits: Limits,
}

impl FaultMonitor {
    /// With checked limits.
    pub fn new(limits: Limits) -> Result<Self, super::SetupError> {
        limits.check()?;
        Ok(Self { limits })
    }

    /// The commanded torque before it is applied.
    pub fn check_torque(&self, tau: &[f64], t: f64) -> Result<(), Fault> {
        check_finite(tau, "torque", t)
    }

    /// After a step: a finite state and controller state, the loop closed, away from the
    /// singularities. Returns `cond(S)`.
    pub fn check_step(
        &self,
        state: &RobotState,
        singularity: &SingularityMeasure,
        control_state: &[f64],
        t: f64,
    ) -> Result<f64, Fault> {
        let (x, v) = (state.x, state.xdot);
        check_finite(&[x[0], x[1], v[0], v[1]], "state", t)?;
        check_finite(control_state, "controller state (weights)", t)?;
        if let Some(gap) = state.loop_gap
            && (gap.is_nan() || gap > self.limits.max_loop_gap)
        {
            return Err(Fault::LoopGap {
                t,
                gap,
                limit: self.limits.max_loop_gap,
            });
        }
        self.check_singularity(singularity, t)
    }

    /// The singularity limits against a measure; NaN counts as singular. Returns `cond(S)`.
    pub fn check_singularity(&self, s: &SingularityMeasure, t: f64) -> Result<f64, Fault> {
        let l = &self.limits;
        let singular = s.cond_s.is_nan() || s.min_abs_sin_phi.is_nan();
        if singular || s.cond_s > l.max_cond_s || s.min_abs_sin_phi < l.min_sin_phi {
            return Err(Fault::NearSingular {
                t,
                cond_s: s.cond_s,
                max_cond_s: l.max_cond_s,
                min_sin_phi: s.min_abs_sin_phi,
                limit_sin_phi: l.min_sin_phi,
            });
        }
        Ok(s.cond_s)
    }
}

/// Fails on any non-finite value.
pub fn check_finite(values: &[f64], what: &'static str, t: f64) -> Result<(), Fault> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Fault::NonFinite {
            t,
            what,
            values: format!("{values:?}"),
        })
    }
}

/// `|tau_int|`: the norm of the internal-force part of `tau` on `robot` at `q` (0 when S is
/// singular there: the run stops on that anyway).
pub fn internal_force(
    robot: &crate::robot::Robot,
    q: &crate::robot::Configuration,
    tau: &[f64],
) -> f64 {
    let mut part = [0.0; crate::robot::MAX_BRANCHES];
    let n = tau.len().min(part.len());
    let ok = robot
        .s_matrix(q)
        .and_then(|s| s.internal_part(tau, &mut part[..n]));
    match ok {
        Ok(()) => part[..n].iter().map(|v| v * v).sum::<f64>().sqrt(),
        Err(_) => 0.0,
    }
}

/// The recorded instant at `t` of `robot`: the state, the reference and torque of `control`,
/// `cond(S)`, and the internal-force part of the torque.
pub fn record_sample(
    t: f64,
    robot: &crate::robot::Robot,
    state: &RobotState,
    cond_s: f64,
    control: &ControlLoop,
) -> Sample {
    Sample {
        // The held torque's internal part at the angles it was computed at.
        internal_force: internal_force(
            robot,
            control.sampled_q().unwrap_or(&state.q),
            control.tau(),
        ),
        t,
        x: state.x.into(),
        xdot: state.xdot.into(),
        x_d: control.target().at(t).into(),
        tau: control.tau().to_vec(),
        q: state.q.as_slice().to_vec(),
        loop_gap: state.loop_gap,
        cond_s,
        weights: control.state().to_vec(),
        lyapunov: None,
        saturated: control.clamped().to_vec(),
    }
}
