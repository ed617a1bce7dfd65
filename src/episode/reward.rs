//! The default reward (docs/learning.md 4): stay alive, track the reference with the load, keep
//! the swing small and the rotors near hover. Evaluated on the true state after each step.

use crate::drive::AgentDriver;
use crate::sim::Run;
use uosl_controllers::Reference;

use super::VehicleFacts;

/// Weights of the default reward
/// `r = alive − tracking e² − swing ‖σ‖² − effort ¼ Σ ((F_i − F_hover)/F_max)²`,
/// with `e` the load's velocity error `‖ξ̇_p − ξ̇_pd‖` [m/s] for a velocity reference or its
/// position error `‖ξ_p − ξ_pd‖` [m] for a position reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    /// Per step alive.
    pub alive: f64,
    /// Per (m/s)² or m² of tracking error.
    pub tracking: f64,
    /// Per rad² of swing.
    pub swing: f64,
    /// Per unit of normalised squared rotor effort.
    pub effort: f64,
}

impl Default for RewardWeights {
    /// alive 1, tracking 1, swing 1, effort 0.1.
    fn default() -> Self {
        Self {
            alive: 1.0,
            tracking: 1.0,
            swing: 1.0,
            effort: 0.1,
        }
    }
}

/// The default reward of the run as it is now.
pub fn default_reward(
    w: &RewardWeights,
    run: &Run<AgentDriver>,
    reference: &Reference,
    facts: &VehicleFacts,
) -> f64 {
    let plant = run.plant.as_ref();
    let state = plant.state();
    let error = match reference.load_position {
        Some(p) => (plant.load_position() - p).norm_squared(),
        None => (plant.load_velocity() - reference.load_velocity).norm_squared(),
    };
    let swing = state.swing_angles().norm_squared();
    let effort = run
        .last_input()
        .rotor_thrusts
        .iter()
        .map(|f| ((f - facts.hover_rotor_thrust) / facts.max_rotor_thrust).powi(2))
        .sum::<f64>()
        / 4.0;
    let r = w.alive - w.tracking * error - w.swing * swing - w.effort * effort;
    if r.is_finite() {
        r
    } else {
        // Only a failed plant step gives this (the episode terminates with it): a large,
        // finite penalty.
        -1e6
    }
}
