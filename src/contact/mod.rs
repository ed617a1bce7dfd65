//! What the bodies can touch (docs/contact.md): the ground plane and obstacle boxes of a
//! scenario, the load's and the UAV's collision shapes from the vehicle file, and the load's
//! contact state as both plants report it. The rapier plant turns these into parry3d colliders;
//! the hybrid analytic plant reads the surfaces' tops as the planes its load rests and slides on.

mod shapes;

pub use shapes::{
    frame_half_extents, GearKind, GearPart, LandingGear, LoadShape, VehicleShapes,
    FRAME_THICKNESS_M,
};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Friction and restitution of a surface. Both plants use the surface's own coefficients for
/// any body on it (the bodies' colliders carry none; rapier combines by the maximum).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Coulomb friction coefficient μ (one coefficient, static and kinetic).
    pub friction: f64,
    /// Newton's coefficient of restitution e in [0, 1].
    pub restitution: f64,
}

/// A box obstacle, edges along the NED axes (`[[obstacles]]`): a platform, a table, a wall.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Centre [m], NED.
    pub center: [f64; 3],
    /// Edge lengths `[x, y, z]` [m].
    pub size: [f64; 3],
    /// Coulomb friction coefficient μ.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Coefficient of restitution.
    #[serde(default = "default_restitution")]
    pub restitution: f64,
}

/// Default friction of a surface: μ = 0.5 (dry wood or concrete on plastic).
pub fn default_friction() -> f64 {
    0.5
}

/// Default restitution of a surface: e = 0.2 (a payload case on a hard floor).
pub fn default_restitution() -> f64 {
    0.2
}

impl Obstacle {
    /// The box's top face as an NED `z` [m] (up is −z).
    pub fn top(&self) -> f64 {
        self.center[2] - 0.5 * self.size[2]
    }

    /// Half the edge lengths [m].
    pub fn half_extents(&self) -> Vector3<f64> {
        Vector3::from(self.size) * 0.5
    }

    /// How far the point `p` is outside the box's footprint (its x-y rectangle) [m]: negative
    /// inside.
    pub fn outside_footprint(&self, p: &Vector3<f64>) -> f64 {
        let h = self.half_extents();
        ((p.x - self.center[0]).abs() - h.x).max((p.y - self.center[1]).abs() - h.y)
    }

    /// Signed distance of `p` from the box [m]: negative inside.
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        let d = (p - Vector3::from(self.center)).abs() - self.half_extents();
        let outside = d.map(|x| x.max(0.0)).norm();
        outside + d.max().min(0.0)
    }

    /// The surface of its faces.
    pub fn surface(&self) -> Surface {
        Surface {
            friction: self.friction,
            restitution: self.restitution,
        }
    }
}

/// The ground plane and the obstacles of a scenario.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Terrain {
    /// The ground: its NED height and surface, when the scenario has a `[ground]`.
    pub ground: Option<(f64, Surface)>,
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
}

/// Where a body at a horizontal position would rest: the highest surface under it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    /// The surface's height, NED `z` [m].
    pub height: f64,
    /// Its coefficients.
    pub surface: Surface,
    /// Which: `None` the ground, `Some(i)` obstacle `i`'s top.
    pub obstacle: Option<usize>,
}

impl Terrain {
    /// The highest surface under the point `p` whose top is at or below `bottom` (an NED z,
    /// `p.z` plus the body's half-height) within `tolerance` [m]: the ground, or the top of an
    /// obstacle whose footprint holds `p`'s horizontal position.
    pub fn support_below(&self, p: &Vector3<f64>, bottom: f64, tolerance: f64) -> Option<Support> {
        let mut best = self.ground.map(|(height, surface)| Support {
            height,
            surface,
            obstacle: None,
        });
        for (i, o) in self.obstacles.iter().enumerate() {
            let top = o.top();
            if o.outside_footprint(p) <= 0.0
                && top >= bottom - tolerance
                && best.is_none_or(|b| top < b.height)
            {
                best = Some(Support {
                    height: top,
                    surface: o.surface(),
                    obstacle: Some(i),
                });
            }
        }
        best
    }

    /// The surface a body centred at `p` with half-height `half_height` rests on: its bottom on
    /// the surface's top within [`RESTING_TOLERANCE_M`].
    pub fn resting_on(&self, p: &Vector3<f64>, half_height: f64) -> Option<Support> {
        let bottom = p.z + half_height;
        self.support_below(p, bottom, RESTING_TOLERANCE_M)
            .filter(|s| (bottom - s.height).abs() <= RESTING_TOLERANCE_M)
    }

    /// The obstacle whose side a body at `p` (half-height `half_height`) overlaps, if any:
    /// inside its footprint, below its top and above its bottom.
    pub fn side_overlap(&self, p: &Vector3<f64>, half_height: f64) -> Option<usize> {
        self.obstacles.iter().position(|o| {
            let bottom = p.z + half_height;
            let top_of_body = p.z - half_height;
            o.outside_footprint(p) < 0.0
                && bottom > o.top() + 1e-6
                && top_of_body < o.center[2] + 0.5 * o.size[2]
        })
    }

    /// Whether anything can be touched.
    pub fn is_empty(&self) -> bool {
        self.ground.is_none() && self.obstacles.is_empty()
    }
}

/// Horizontal speed [m/s] below which a load on a surface counts as resting, not sliding, in a
/// plant that does not know its friction state (rapier; the hybrid plant for a bounce within a
/// step): rapier's friction holds a resting body to within round-off of zero velocity, far below
/// this; a load that slides at under 1 mm/s moves less than a millimetre a second.
pub const SLIDE_SPEED_M_S: f64 = 1e-3;

/// A body's bottom within this of a surface's top rests on it [m].
pub const RESTING_TOLERANCE_M: f64 = 1e-6;

/// What the load is doing with respect to the surfaces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadContact {
    /// Off every surface.
    #[default]
    Airborne,
    /// On a surface, held by static friction.
    Resting,
    /// On a surface, sliding under Coulomb friction.
    Sliding,
}

impl LoadContact {
    /// 0 airborne, 1 resting, 2 sliding: the trajectory column's code.
    pub fn code(&self) -> u8 {
        match self {
            LoadContact::Airborne => 0,
            LoadContact::Resting => 1,
            LoadContact::Sliding => 2,
        }
    }

    /// On a surface (resting or sliding).
    pub fn on_surface(&self) -> bool {
        *self != LoadContact::Airborne
    }
}

/// The load's contact as a plant has it after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactReport {
    /// Airborne, resting or sliding.
    pub state: LoadContact,
    /// The surfaces' normal force on the load, mean over the last step [N] (up, ≥ 0).
    pub normal_force: f64,
    /// How deep the load's shape is in the surface under it [m] (0 when clear; the analytic
    /// plant's is 0 by construction).
    pub penetration: f64,
}
