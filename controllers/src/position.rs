//! The outer position loop for load position references and trajectories (docs/controller.md 9):
//! `ξ̇_pd ← ξ̇_pd,traj + K_p (ξ_pd − ξ̂_p)`, with the trajectory's velocity and acceleration fed
//! forward. It wraps any controller's velocity reference, so every controller flies positions
//! the same way.

use nalgebra::Vector3;

use crate::kinematics::{body_to_inertial, cable_direction, load_position};
use crate::{Estimate, Reference, VehicleModel};

/// Gains of the position loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGains {
    /// `K_p` [1/s] per NED axis: desired load velocity per metre of position error.
    pub k_load_position: Vector3<f64>,
}

impl Default for PositionGains {
    /// A third of the proposed velocity loop's bandwidth per axis or less (1.4, 1.4, 4 1/s), so
    /// the cascade stays separated: 0.5, 0.5, 1 1/s.
    fn default() -> Self {
        Self {
            k_load_position: Vector3::new(0.5, 0.5, 1.0),
        }
    }
}

crate::gains::tunable!(PositionGains {
    "k_load_position" => k_load_position: 3, Positive, "1/s", "load position gain K_p (N, E, D): desired load velocity per metre of error";
});

/// The position loop.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LoadPositionLoop {
    /// Gains.
    pub gains: PositionGains,
}

impl LoadPositionLoop {
    /// The load position the estimate implies for the vehicle model `v`:
    /// `ξ_q + R_b^i L + l n(σ)`.
    pub fn estimated_load_position(v: &VehicleModel, e: &Estimate) -> Vector3<f64> {
        load_position(
            &e.uav_position,
            &body_to_inertial(&e.attitude),
            &v.suspension_point,
            &cable_direction(&e.swing_angles),
            v.cable_length,
        )
    }

    /// The velocity reference for one tick: unchanged without a position, otherwise the
    /// trajectory's velocity plus `K_p (ξ_pd − ξ̂_p)`.
    pub fn velocity_reference(&self, v: &VehicleModel, e: &Estimate, r: &Reference) -> Reference {
        let Some(p_d) = r.load_position else {
            return *r;
        };
        let err = p_d - Self::estimated_load_position(v, e);
        Reference {
            load_velocity: r.load_velocity + self.gains.k_load_position.component_mul(&err),
            ..*r
        }
    }
}
