//! Aerodynamic drag: linear on the UAV, quadratic on the load (docs/parameters.md 5.4), both relative
//! to the local air velocity (wind, plus the rotor wake for the load).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Drag coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DragModel {
    /// Linear UAV drag `D_ξq = −diag(k) (ξ̇_q − v_air)` [N·s/m] (docs/parameters.md 5.4: 0.25, 0.25, 0.35).
    pub uav_linear: [f64; 3],
    /// Load drag area `C_d A` [m²]: `D_ξp = ½ ρ C_d A |v_rel| v_rel` (5.4: ρ C_d A/2 ≈ 6e-4 kg/m).
    pub load_cd_area: f64,
    /// Air density `ρ` [kg/m³].
    pub air_density: f64,
}

impl Default for DragModel {
    fn default() -> Self {
        Self {
            uav_linear: [0.25, 0.25, 0.35],
            load_cd_area: 2.0 * 6e-4 / 1.225,
            air_density: 1.225,
        }
    }
}

impl DragModel {
    /// Force on the UAV [N] at velocity `v` in air moving at `air` [m/s].
    pub fn uav_force(&self, v: &Vector3<f64>, air: &Vector3<f64>) -> Vector3<f64> {
        -Vector3::from(self.uav_linear).component_mul(&(v - air))
    }

    /// Force on the load [N] at velocity `v` in air moving at `air` [m/s]:
    /// `½ ρ C_d A |v_rel| v_rel`, `v_rel = air − v`.
    pub fn load_force(&self, v: &Vector3<f64>, air: &Vector3<f64>) -> Vector3<f64> {
        let rel = air - v;
        rel * (0.5 * self.air_density * self.load_cd_area * rel.norm())
    }
}
