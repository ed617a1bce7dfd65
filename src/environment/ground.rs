//! The ground (`[ground]`, docs/disturbances.md 4.4, docs/contact.md): a level plane at a given
//! height. It acts on the air, through the rotors' ground effect and the wake spreading along
//! it, and on the bodies through contact (`crate::contact`) with its friction and restitution,
//! in the plants whose cable can go slack; with a rigid cable the bodies do not touch it, and a
//! run whose UAV or load goes below it stops with an error rather than fly through it.

use serde::{Deserialize, Serialize};

/// The ground's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ground {
    /// Height of the ground plane, as an NED `z` [m] (0: the origin's level; the UAV flies at
    /// negative `z` above it).
    pub height: f64,
    /// Raise each rotor's thrust in ground effect (Cheeseman and Bennett).
    pub ground_effect: bool,
    /// Coulomb friction coefficient μ of the ground (static and kinetic).
    pub friction: f64,
    /// Coefficient of restitution e of an impact on the ground, in [0, 1].
    pub restitution: f64,
}

impl Default for Ground {
    fn default() -> Self {
        Self {
            height: 0.0,
            ground_effect: true,
            friction: crate::contact::default_friction(),
            restitution: crate::contact::default_restitution(),
        }
    }
}

impl Ground {
    /// How far above the ground a point at NED `z` [m] is [m] (negative: below it).
    pub fn clearance(&self, z: f64) -> f64 {
        self.height - z
    }

    /// Rotor thrust in ground effect over thrust out of it, at `height` [m] of a rotor of
    /// radius `rotor_radius` [m] above the ground: Cheeseman and Bennett (1955, ARC R&M 3021),
    /// `T_IGE/T_OGE = 1/(1 − (R/4z)²)` at constant power. Their image-source model holds down
    /// to about `z = R/2` (a gain of 4/3); closer, the gain is held there rather than let go
    /// to its pole at `z = R/4`.
    pub fn thrust_gain(rotor_radius: f64, height: f64) -> f64 {
        let z = height.max(0.5 * rotor_radius);
        let q = rotor_radius / (4.0 * z);
        1.0 / (1.0 - q * q)
    }
}
