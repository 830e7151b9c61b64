//! One controller with its reference, internal state, torque limits and saturation counts:
//! the piece that the engine plugin and the analytic runner share, so both apply the law
//! identically.

use super::{ControlError, Controller, Observation, Target};
use crate::robot::{ActuationJacobian, MAX_BRANCHES, Mechanism, ModelError};
use nalgebra::SVector;
use std::sync::Arc;

/// How often the torque limits were hit.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SaturationStats {
    /// Control samples taken.
    pub samples: u64,
    /// Samples in which at least one actuator was clamped.
    pub saturated_samples: u64,
    /// Clamps per actuator.
    pub per_actuator: Vec<u64>,
}

/// Per-actuator torque limits `|tau_i| <= limit_i`, N m: finite and positive.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueLimits(Vec<f64>);

impl TorqueLimits {
    /// Checks every limit.
    pub fn new(limits: Vec<f64>) -> Result<Self, ControlError> {
        if let Some(l) = limits.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
            return Err(ControlError::Setting {
                field: "torque_limit",
                reason: format!("limits must be finite and positive N m, got {l}"),
            });
        }
        Ok(Self(limits))
    }
    /// The limits, one per actuator.
    pub fn as_slice(&self) -> &[f64] {
        &self.0
    }
}

/// A controller, its reference, its internal state, and the torque it currently commands, for
/// a robot whose task coordinates have dimension `D`.
pub struct ControlLoop<const D: usize = 2> {
    controller: Controller<D>,
    target: Target<D>,
    state: Vec<f64>,
    rate: Vec<f64>,
    tau: Vec<f64>,
    limits: Option<TorqueLimits>,
    stats: SaturationStats,
    clamped: Vec<bool>,
    preload: Option<Preload<D>>,
    sampled_q: Option<crate::robot::Configuration>,
    sampled_x: Option<SVector<f64, D>>,
    sensing: Option<Box<dyn super::sensing::Sensing<D>>>,
    /// What `sensing` measured at the last sample (its buffer, written in place).
    measured: Option<Observation<D>>,
    drives: Option<super::drives::Drives>,
    applied: Vec<f64>,
}

/// A constant internal force added to any law: `p` N m along the null space of `S-hat^T`, as
/// redundantly actuated rigs preload their loops against backlash. Its direction is the
/// internal force at a reference pose (see [`crate::robot::ActuationJacobian::internal_direction`])
/// projected into the current null space at every sample, so that it turns smoothly with the
/// motion and keeps its sign. It does not move the end effector when `S-hat = S`.
#[derive(Clone)]
pub struct Preload<const D: usize = 2> {
    magnitude: f64,
    actuators: usize,
    /// `S-hat` of the controller's kinematics at an observation.
    s_hat: SHat<D>,
    reference: [f64; MAX_BRANCHES],
}

/// `S-hat` at an observation, of the kinematics a [`Preload`] was built with.
type SHat<const D: usize> =
    Arc<dyn Fn(&Observation<D>) -> Result<ActuationJacobian<D>, ModelError> + Send + Sync>;

impl<const D: usize> std::fmt::Debug for Preload<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Preload")
            .field("magnitude", &self.magnitude)
            .field("actuators", &self.actuators)
            .field("reference", &&self.reference[..self.actuators])
            .finish()
    }
}

impl<const D: usize> Preload<D> {
    /// `magnitude` N m (finite) in the null space of the S of `kinematics` (the controller's
    /// estimate), which must be redundantly actuated (more branches than task coordinates);
    /// the internal force at the task coordinates `at` (the first target) fixes its direction.
    pub fn new<R: Mechanism<D>>(
        magnitude: f64,
        kinematics: R,
        at: &SVector<f64, D>,
    ) -> Result<Self, ControlError> {
        let bad = |reason: String| ControlError::Setting {
            field: "preload",
            reason,
        };
        if !magnitude.is_finite() {
            return Err(bad(format!("must be finite, got {magnitude} N m")));
        }
        let n = kinematics.n();
        if n <= D {
            return Err(bad(format!(
                "a robot with {n} branches and {D} task coordinates has no internal forces \
                 (needs more than {D} branches)"
            )));
        }
        let s = kinematics.s_at(&kinematics.ik(at)?, at)?;
        let mut reference = [0.0; MAX_BRANCHES];
        if !s.internal_direction(None, &mut reference[..n]) {
            return Err(bad(format!(
                "S is singular at {:?}: no internal force there",
                at.as_slice()
            )));
        }
        Ok(Self {
            magnitude,
            actuators: n,
            s_hat: Arc::new(move |obs: &Observation<D>| obs.s_matrix(&kinematics)),
            reference,
        })
    }

    /// The preload, N m.
    pub fn magnitude(&self) -> f64 {
        self.magnitude
    }

    /// Adds the preload at the measured angles to `tau`. Where `S-hat` loses rank the law's own
    /// torque is already in trouble: nothing is added.
    fn add(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        let s = (self.s_hat)(obs)?;
        let m = tau.len().min(MAX_BRANCHES);
        let mut n = [0.0; MAX_BRANCHES];
        if s.internal_direction(Some(&self.reference[..m]), &mut n[..m]) {
            for (t, v) in tau.iter_mut().zip(&n[..m]) {
                *t += self.magnitude * v;
            }
        }
        Ok(())
    }
}

impl<const D: usize> ControlLoop<D> {
    /// Wraps `controller` following `target`; `limits` (one per actuator) clamp every torque it
    /// commands.
    pub fn new(
        controller: Controller<D>,
        target: Target<D>,
        limits: Option<TorqueLimits>,
    ) -> Result<Self, ControlError> {
        let m = controller.actuators();
        if let Some(l) = &limits
            && l.as_slice().len() != m
        {
            return Err(ControlError::Setting {
                field: "torque_limit",
                reason: format!(
                    "needs {m} limits (one per actuator), got {}",
                    l.as_slice().len()
                ),
            });
        }
        let mut state = vec![0.0; controller.state_dim()];
        if let Controller::Adaptive(law) = &controller {
            law.initial_state(&mut state);
        }
        Ok(Self {
            rate: vec![0.0; state.len()],
            state,
            tau: vec![0.0; m],
            limits,
            stats: SaturationStats {
                per_actuator: vec![0; m],
                ..Default::default()
            },
            controller,
            target,
            clamped: vec![false; m],
            preload: None,
            sampled_q: None,
            sampled_x: None,
            sensing: None,
            measured: None,
            drives: None,
            applied: vec![0.0; m],
        })
    }

    /// With a sensor model between the plant and the law: [`ControlLoop::sample`] then gives
    /// the law what `sensing` measures instead of the true state.
    pub fn with_sensing(mut self, sensing: Box<dyn super::sensing::Sensing<D>>) -> Self {
        self.sensing = Some(sensing);
        self
    }

    /// With drive dynamics between the command and the joints (see [`super::DriveModel`]).
    pub fn with_actuation(mut self, actuation: super::DriveModel) -> Result<Self, ControlError> {
        let m = self.actuators();
        if let Some(n) = actuation.actuators()
            && n != m
        {
            return Err(ControlError::Setting {
                field: "actuation.inner_damping",
                reason: format!("needs {m} Kd entries, got {n}"),
            });
        }
        self.drives = Some(super::drives::Drives::new(actuation, m));
        Ok(self)
    }

    /// Whether the drives need the active-joint rates at every physics step.
    pub fn drives_need_rates(&self) -> bool {
        self.drives.as_ref().is_some_and(|d| d.needs_rates())
    }

    /// The torque applied over the next physics step of `dt`: the held command through the
    /// drives (lag, rate limit, inner damping with the active-joint rates `rates_now`), clamped
    /// to the torque limits; without drives the command itself.
    pub fn actuate(&mut self, rates_now: Option<&[f64]>, dt: f64) -> &[f64] {
        match self.drives.as_mut() {
            Some(d) => {
                let applied = d.step(&self.tau, rates_now, dt);
                self.applied.copy_from_slice(applied);
                saturate(self.limits.as_ref(), &mut self.applied, None);
                &self.applied
            }
            None => &self.tau,
        }
    }

    /// The torque the last [`ControlLoop::actuate`] applied (the command without drives).
    pub fn applied(&self) -> &[f64] {
        if self.drives.is_some() {
            &self.applied
        } else {
            &self.tau
        }
    }

    /// Whether a sensor model is in the loop (the analytic runner then holds the weights' rate
    /// over each control period, as the engine does).
    pub fn has_sensing(&self) -> bool {
        self.sensing.is_some()
    }

    /// The internal state's rate at the last control sample.
    pub fn rate(&self) -> &[f64] {
        &self.rate
    }

    /// With a constant null-space preload added to every torque the law commands.
    pub fn with_preload(mut self, preload: Preload<D>) -> Result<Self, ControlError> {
        if preload.actuators != self.actuators() {
            return Err(ControlError::Setting {
                field: "preload",
                reason: format!(
                    "the preload's robot has {} actuators, the law {}",
                    preload.actuators,
                    self.actuators()
                ),
            });
        }
        self.preload = Some(preload);
        Ok(self)
    }

    /// Evaluates the law at `obs` with the current internal state; the saturated torque is held
    /// in [`ControlLoop::tau`] and the state's rate is kept for [`ControlLoop::advance`].
    pub fn sample(&mut self, truth: &Observation<D>) -> Result<&[f64], ControlError> {
        let obs = match self.sensing.as_mut() {
            Some(s) => {
                let out = self.measured.get_or_insert(*truth);
                s.measure_into(truth, out);
                &*out
            }
            None => truth,
        };
        self.controller
            .evaluate(obs, &self.state, &mut self.tau, &mut self.rate)?;
        if let Some(p) = &self.preload {
            p.add(obs, &mut self.tau)?;
        }
        if let Some(d) = self.drives.as_mut() {
            d.sampled(obs.qdot.active());
        }
        Ok(self.count_sample(&truth.q, &truth.x))
    }

    /// Whether the law sees the true state and its torque reaches the drives unchanged (no
    /// sensor model or preload; a drive model is this loop's own, after the law): what a law
    /// evaluated in SIMD lanes needs ([`ControlLoop::sample_evaluated`]).
    pub fn is_direct(&self) -> bool {
        self.sensing.is_none() && self.preload.is_none()
    }

    /// A sample whose law was evaluated elsewhere on the true angles `q` at `x`, the active
    /// joints moving at `qdot_active` (a loop that [`ControlLoop::is_direct`]; four laws in the
    /// lanes of one core): its torque `tau` and its state's rate `rate` as the law gave them,
    /// then this loop's own bookkeeping, as [`ControlLoop::sample`]'s (the drives' sampled
    /// rates, the sampled angles, the torque limits, the counts).
    pub fn sample_evaluated(
        &mut self,
        (q, x): (&crate::robot::Configuration, &SVector<f64, D>),
        qdot_active: &[f64],
        (tau, rate): (&[f64], &[f64]),
    ) -> &[f64] {
        self.tau.copy_from_slice(tau);
        self.rate.copy_from_slice(rate);
        if let Some(d) = self.drives.as_mut() {
            d.sampled(qdot_active);
        }
        self.count_sample(q, x)
    }

    /// After the law: the sampled angles, the torque limits and the counts.
    fn count_sample(&mut self, q: &crate::robot::Configuration, x: &SVector<f64, D>) -> &[f64] {
        // The torque acts on the true robot: its internal part is taken at the true angles.
        self.sampled_q = Some(*q);
        self.sampled_x = Some(*x);
        self.stats.samples += 1;
        if saturate(self.limits.as_ref(), &mut self.tau, Some(&mut self.clamped)) {
            self.stats.saturated_samples += 1;
        }
        for (count, c) in self.stats.per_actuator.iter_mut().zip(&self.clamped) {
            *count += u64::from(*c);
        }
        &self.tau
    }

    /// Explicit Euler step of the internal state over one control period (the engine's scheme).
    pub fn advance(&mut self, dt: f64) {
        for (s, r) in self.state.iter_mut().zip(&self.rate) {
            *s += dt * r;
        }
    }

    /// Evaluates torque and state rate at an arbitrary internal state, without side effects
    /// (the analytic runner's RK4 stages); the torque is clamped to the limits but not counted:
    /// only sampled torques are applied.
    pub fn evaluate_at(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        self.controller.evaluate(obs, state, tau, rate)?;
        if let Some(p) = &self.preload {
            p.add(obs, tau)?;
        }
        saturate(self.limits.as_ref(), tau, None);
        Ok(())
    }

    /// The state's rate alone at an arbitrary internal state, without side effects: what
    /// [`ControlLoop::evaluate_at`] gives in `rate`, without computing the torque (the analytic
    /// runner's RK4 stages under a held torque).
    pub fn rate_at(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        self.controller.rate(obs, state, rate)
    }

    /// The commanded (saturated) torque.
    pub fn tau(&self) -> &[f64] {
        &self.tau
    }
    /// The internal state (the network weights for the neural PD).
    pub fn state(&self) -> &[f64] {
        &self.state
    }
    /// Mutable internal state (the analytic runner writes back its integrated weights).
    pub fn state_mut(&mut self) -> &mut [f64] {
        &mut self.state
    }
    /// The law.
    pub fn controller(&self) -> &Controller<D> {
        &self.controller
    }
    /// The reference the law follows.
    pub fn target(&self) -> &Target<D> {
        &self.target
    }
    /// Number of actuators.
    pub fn actuators(&self) -> usize {
        self.tau.len()
    }
    /// The measured joint angles of the last control sample (None before the first): where
    /// the held torque was computed.
    pub fn sampled_q(&self) -> Option<&crate::robot::Configuration> {
        self.sampled_q.as_ref()
    }
    /// The task coordinates of the last control sample (None before the first).
    pub fn sampled_x(&self) -> Option<&SVector<f64, D>> {
        self.sampled_x.as_ref()
    }
    /// Which actuators the last control sample clamped.
    pub fn clamped(&self) -> &[bool] {
        &self.clamped
    }
    /// Saturation counts so far.
    pub fn stats(&self) -> &SaturationStats {
        &self.stats
    }
}

/// Clamps `tau` to the limits; `clamped`, when given, says which were. Whether any was.
fn saturate(
    limits: Option<&TorqueLimits>,
    tau: &mut [f64],
    mut clamped: Option<&mut Vec<bool>>,
) -> bool {
    let Some(limits) = limits else { return false };
    let mut any = false;
    for (i, (t, l)) in tau.iter_mut().zip(limits.as_slice()).enumerate() {
        let over = t.abs() > *l;
        if over {
            *t = t.clamp(-l, *l);
            any = true;
        }
        if let Some(c) = clamped.as_deref_mut() {
            c[i] = over;
        }
    }
    any
}
