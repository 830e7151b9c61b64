//! Named engine settings that sit on the engine's work-precision front: the joint model and
//! the solver iterations that reach an accuracy at the least cost.
//!
//! rapier 0.36 runs its solver iterations as substeps, and the engine's error is first order in
//! the substep `dt / iterations` whatever else is set; impulse joints make each substep about
//! half as dear as multibody joints at the same error, and more iterations are cheaper than a
//! smaller step (the step's fixed work is paid once). So every preset uses impulse joints at the
//! scene's step and differs in its iterations. Measured by `cargo run --release --example
//! work_precision` at dt = 1 ms with the law held over it (docs/performance.md; error is the
//! largest end-effector distance over 2 s from a converged reference, cost the wall time per
//! simulated ms on a 2-core x86_64 host):
//!
//! | preset | joints, iterations | joint PD set point | swing | cost |
//! |---|---|---|---|---|
//! | `fast` | impulse, 1 | 5.0e-4 m | 1.5e-3 m | 3 us |
//! | `balanced` | impulse, 4 | 1.1e-4 m | 4.0e-4 m | 6 us |
//! | `precise` | impulse, 32 | 1.3e-5 m | 5.1e-5 m | 28 us |
//!
//! against the scenes' default (multibody, 4 iterations) at 2.4e-4 m, 7.0e-4 m and 12 us.

use crate::engine::JointModel;

/// An accuracy preset of the engine (`[simulation] accuracy` in a scene).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Accuracy {
    /// One substep per step: the cheapest run, about 0.5 mm off on a controlled move.
    Fast,
    /// Four substeps: the default scenes' accuracy at half their cost.
    Balanced,
    /// 32 substeps: about 10 um off on a controlled move, near the f32 engine's rounding.
    Precise,
}

impl Accuracy {
    /// Every preset, cheapest first.
    pub const ALL: [Accuracy; 3] = [Accuracy::Fast, Accuracy::Balanced, Accuracy::Precise];

    /// The joint model it uses.
    pub fn joints(self) -> JointModel {
        JointModel::Impulse
    }

    /// rapier's solver iterations (substeps) per step.
    pub fn solver_iterations(self) -> usize {
        match self {
            Accuracy::Fast => 1,
            Accuracy::Balanced => 4,
            Accuracy::Precise => 32,
        }
    }

    /// Its name, as a scene writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Accuracy::Fast => "fast",
            Accuracy::Balanced => "balanced",
            Accuracy::Precise => "precise",
        }
    }
}

impl std::str::FromStr for Accuracy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Accuracy::ALL
            .into_iter()
            .find(|a| a.as_str() == s)
            .ok_or_else(|| {
                format!("`{s}` is not a preset: expected `fast`, `balanced` or `precise`")
            })
    }
}
