//! Shared test fixtures.

use nalgebra::Vector3;
use uosl_controllers::VehicleModel;

/// The bundled vehicle file (the paper's Table I and the assumed values of
/// docs/parameters.md 5.4), read as the controller knows it, with a rotor thrust limit of
/// `max_rotor_thrust` [N]. The vehicle file is the one copy of Table I: this reads it rather
/// than repeating its numbers.
pub fn paper_vehicle(max_rotor_thrust: f64) -> VehicleModel {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/vehicles/paper_quad.toml"
    );
    let text = std::fs::read_to_string(path).expect("the bundled vehicle file");
    let file: toml::Table = toml::from_str(&text).expect("valid TOML");
    let num = |table: &str, key: &str| -> f64 {
        file[table][key]
            .as_float()
            .unwrap_or_else(|| panic!("{table}.{key} is a number"))
    };
    let vec3 = |table: &str, key: &str| -> Vector3<f64> {
        let a = file[table][key].as_array().expect("an array");
        Vector3::from_fn(|i, _| a[i].as_float().expect("a number"))
    };
    VehicleModel {
        gravity: file["gravity"].as_float().expect("gravity"),
        uav_mass: num("uav", "mass"),
        uav_inertia: vec3("uav", "inertia"),
        load_mass: num("load", "mass"),
        cable_length: num("load", "cable_length"),
        suspension_point: vec3("load", "suspension_point"),
        arm_length: num("uav", "arm_length"),
        torque_ratio: num("uav", "torque_ratio"),
        max_rotor_thrust,
    }
}
