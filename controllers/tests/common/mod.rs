//! Shared test fixtures.

use nalgebra::Vector3;
use uosl_controllers::VehicleModel;

/// The paper's Table I with the EQUATIONS.md 5.4 assumptions and L = [−0.12, 0, −0.05] m.
pub fn paper_vehicle(max_rotor_thrust: f64) -> VehicleModel {
    VehicleModel {
        gravity: 9.81,
        uav_mass: 1.32,
        uav_inertia: Vector3::new(12.71e-3, 12.71e-3, 2.37e-3),
        load_mass: 0.066,
        cable_length: 1.0,
        suspension_point: Vector3::new(-0.12, 0.0, -0.05),
        arm_length: 0.225,
        torque_ratio: 0.016,
        max_rotor_thrust,
    }
}
