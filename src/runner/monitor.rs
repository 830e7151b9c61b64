//! The one fault monitor and sample recorder both runners share: every run-time check and the
//! construction of a [`Sample`] are written once, here.

use super::{Fault, Limits, Sample};
use crate::control::ControlLoop;
use crate::robot::{Configuration, MAX_BRANCHES, Mechanism, SingularityMeasure};
use nalgebra::SVector;

/// The measured state of the robot at one instant, as either runner knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState<const D: usize = 2> {
    /// `X`, m (rad).
    pub x: SVector<f64, D>,
    /// `X'`, m/s (rad/s).
    pub xdot: SVector<f64, D>,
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

    /// The limits it checks against.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The commanded torque before it is applied.
    pub fn check_torque(&self, tau: &[f64], t: f64) -> Result<(), Fault> {
        check_finite(tau, "torque", t)
    }

    /// After a step: a finite state and controller state, the loop closed, away from the
    /// singularities. Returns `cond(S)`.
    pub fn check_step<const D: usize>(
        &self,
        state: &RobotState<D>,
        singularity: &SingularityMeasure,
        control_state: &[f64],
        t: f64,
    ) -> Result<f64, Fault> {
        let mut values = [0.0; 16];
        let both = state.x.iter().chain(state.xdot.iter());
        let count = values.iter_mut().zip(both).map(|(v, s)| *v = *s).count();
        check_finite(&values[..count], "state", t)?;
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

/// `|tau_int|`: the norm of the internal-force part of `tau` on `robot` at `(q, x)` (0 when S
/// is singular there: the run stops on that anyway).
pub fn internal_force<R: Mechanism<D>, const D: usize>(
    robot: &R,
    (q, x): (&Configuration, &SVector<f64, D>),
    tau: &[f64],
) -> f64 {
    let mut part = [0.0; MAX_BRANCHES];
    let n = tau.len().min(part.len());
    let ok = robot
        .s_at(q, x)
        .and_then(|s| s.internal_part(tau, &mut part[..n]));
    match ok {
        Ok(()) => part[..n].iter().map(|v| v * v).sum::<f64>().sqrt(),
        Err(_) => 0.0,
    }
}

/// The recorded instant at `t` of `robot`: the state, the reference and the torque `control`
/// applies (its command through the drives, when it has any), `cond(S)`, and the torque's
/// internal-force part.
pub fn record_sample<R: Mechanism<D>, const D: usize>(
    t: f64,
    robot: &R,
    state: &RobotState<D>,
    cond_s: f64,
    control: &ControlLoop<D>,
) -> Sample<D> {
    // The held torque's internal part at the angles it was computed at.
    let at = (
        control.sampled_q().unwrap_or(&state.q),
        control.sampled_x().unwrap_or(&state.x),
    );
    Sample {
        internal_force: internal_force(robot, at, control.applied()),
        t,
        x: state.x,
        xdot: state.xdot,
        x_d: control.target().at(t),
        tau: control.applied().to_vec(),
        q: state.q.as_slice().to_vec(),
        loop_gap: state.loop_gap,
        cond_s,
        weights: control.state().to_vec(),
        lyapunov: None,
        saturated: control.clamped().to_vec(),
    }
}
