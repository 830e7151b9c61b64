//! Named robots: the paper's (Table I), a five-bar and a four-branch robot.

use super::{Branch, ElbowMode, JointDamping, Robot, RobotDescription};
use nalgebra::Vector2;

/// Table I of the paper: every branch has a = b = 0.1 m, a_c = b_c = 0.05 m, m = 0.5 kg,
/// I = 4e-4 kg m^2.
pub fn table_i_branch(base: [f64; 2], elbow: ElbowMode) -> Branch {
    Branch {
        base,
        a: 0.1,
        b: 0.1,
        a_c: 0.05,
        b_c: 0.05,
        m1: 0.5,
        m2: 0.5,
        i1: 4e-4,
        i2: 4e-4,
        elbow,
    }
}

/// The names accepted by [`Robot::preset`].
pub const PRESET_NAMES: [&str; 3] = [PRESETS[0].0, PRESETS[1].0, PRESETS[2].0];

/// The gravity of every preset and of described robots without their own: 9.8 m/s^2 along -y
/// (the paper's value).
pub const STANDARD_GRAVITY: [f64; 2] = [0.0, -9.8];

/// A preset: its name, its robot, and a reachable, well-conditioned home position.
type Preset = (&'static str, fn() -> Robot, [f64; 2]);

/// Every preset.
const PRESETS: [Preset; 3] = [
    ("paper", Robot::paper, [0.147, 0.218]),
    ("five_bar", Robot::five_bar, [0.1, 0.15]),
    ("four_branch", Robot::four_branch, [0.125, 0.125]),
];

impl Robot {
    /// The paper's robot (Table I) in the vertical plane, g = 9.8 m/s^2 along -y.
    ///
    /// The paper gives no base positions; ours form an equilateral triangle of side 0.25 m:
    /// A1 = (0, 0.15), A2 = (0.25, 0.15), A3 = (0.125, 0.15 + 0.125 sqrt 3), every `phi_i > 0`.
    pub fn paper() -> Robot {
        let top = 0.15 + 0.125 * 3f64.sqrt();
        Robot::trusted(RobotDescription {
            branches: vec![
                table_i_branch([0.0, 0.15], ElbowMode::Positive),
                table_i_branch([0.25, 0.15], ElbowMode::Positive),
                table_i_branch([0.125, top], ElbowMode::Positive),
            ],
            gravity: STANDARD_GRAVITY,
            payload: None,
            damping: JointDamping::default(),
        })
    }

    /// A five-bar linkage: two Table I branches, bases 0.2 m apart (not redundant, m = 2).
    pub fn five_bar() -> Robot {
        Robot::trusted(RobotDescription {
            branches: vec![
                table_i_branch([0.0, 0.0], ElbowMode::Negative),
                table_i_branch([0.2, 0.0], ElbowMode::Positive),
            ],
            gravity: STANDARD_GRAVITY,
            payload: None,
            damping: JointDamping::default(),
        })
    }

    /// Four Table I branches with bases on the corners of a 0.25 m square.
    pub fn four_branch() -> Robot {
        Robot::trusted(RobotDescription {
            branches: vec![
                table_i_branch([0.0, 0.0], ElbowMode::Positive),
                table_i_branch([0.25, 0.0], ElbowMode::Positive),
                table_i_branch([0.25, 0.25], ElbowMode::Positive),
                table_i_branch([0.0, 0.25], ElbowMode::Positive),
            ],
            gravity: STANDARD_GRAVITY,
            payload: None,
            damping: JointDamping::default(),
        })
    }

    /// A preset by name (see [`PRESET_NAMES`]).
    pub fn preset(name: &str) -> Option<Robot> {
        PRESETS.iter().find(|p| p.0 == name).map(|p| (p.1)())
    }

    /// A reachable, well-conditioned point of a preset's workspace (the paper's X(t0) for the
    /// paper robot), used as a default start.
    pub fn preset_home(name: &str) -> Option<Vector2<f64>> {
        PRESETS
            .iter()
            .find(|p| p.0 == name)
            .map(|p| Vector2::from(p.2))
    }
}
