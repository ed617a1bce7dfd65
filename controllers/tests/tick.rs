//! One tick of the proposed controller against the docs/controller.md 7 vector (tolerance 1e-6:
//! the sheet rounds to 6-7 significant digits), and the unit checks of §7.

mod common;

use nalgebra::{Vector2, Vector3};
use uosl_controllers::cascade::{CascadeOptions, Kappa, TensionEstimate, VelocityGain};
use uosl_controllers::{
    CascadeController, CascadeGains, Controller, Estimate, Reference, VehicleModel,
};

fn vehicle() -> VehicleModel {
    common::paper_vehicle(1e3)
}

fn close(got: &[f64], want: &[f64], what: &str) {
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() < 1e-6, "{what}[{i}]: got {g:.7}, want {w}");
    }
}

#[test]
fn section7_controller_tick() {
    let options = CascadeOptions {
        velocity_gain: VelocityGain::Literal,
        kappa: Kappa::Exact,
        tension: TensionEstimate::Exact,
        max_swing: 1.5,
        max_tilt: 1.5,
        ..CascadeOptions::default()
    };
    let mut c = CascadeController::new(vehicle(), CascadeGains::default(), options);
    let e = Estimate {
        uav_velocity: Vector3::new(0.2, -0.1, 0.05),
        uav_position: Vector3::new(0.0, 0.0, -5.0),
        attitude: Vector3::new(0.05, -0.08, 0.3),
        attitude_rates: Vector3::new(0.1, -0.2, 0.05),
        swing_angles: Vector2::new(0.1, -0.15),
        swing_rates: Vector2::new(0.3, -0.2),
        cable_distance: None,
    };
    let r = Reference {
        load_velocity: Vector3::new(0.07, -0.42, -0.03),
        yaw: 0.3,
        ..Reference::default()
    };
    let cmd = c.update(&e, &r, 1e-3);
    close(
        cmd.tension_desired.as_slice(),
        &[0.071194, -0.033897, -0.638548],
        "F_td",
    );
    close(cmd.swing_desired.as_slice(), &[-0.052709, -0.111036], "σ_d");
    close(
        cmd.swing_accel_cmd.as_slice(),
        &[-3.636453, 1.717960],
        "σ̈_cmd",
    );
    close(
        cmd.swing_accel_virtual.as_slice(),
        &[-2.664111, 0.256652],
        "σ̈_v",
    );
    close(
        cmd.hook_accel_desired.as_slice(),
        &[-0.217593, -2.654050, -0.269138],
        "ξ̈_d",
    );
    close(
        cmd.thrust_vector.as_slice(),
        &[-0.196496, -3.442236, -13.941238],
        "F^r",
    );
    close(
        cmd.attitude_desired.as_slice(),
        &[-0.226882, 0.086218, 0.3],
        "η_d",
    );
    close(&[cmd.collective], &[-14.361257], "F_l");
    close(
        cmd.attitude_accel_tr.as_slice(),
        &[-54.208927, 36.349867, -0.52],
        "η̈_tr",
    );
    close(
        cmd.tension_estimate.unwrap().as_slice(),
        &[0.060324, 0.040503, -0.399142],
        "F_t",
    );
    close(
        &[cmd.tension_scalar(&e.swing_angles).unwrap()],
        &[-0.405701],
        "F_t scalar",
    );
    close(
        cmd.cable_torque.as_slice(),
        &[-3.4e-05, 0.050283, 0.002587],
        "τ_Ft",
    );
    close(
        cmd.body_torque.as_slice(),
        &[-0.689241, 0.410890, -0.005569],
        "τ_b",
    );
    close(
        &cmd.rotor_thrusts,
        &[5.231988, 1.774609, 3.239944, 4.114717],
        "rotors",
    );
    assert!(!cmd.saturated);
}

#[test]
fn section7_unit_checks() {
    use uosl_controllers::cascade::inversions::attitude_from_thrust;
    // (solveFld1)([1, −2, −13], ψ = 0.3) → φ_d = −0.168041, θ_d = −0.028015, F_l = −13.190906.
    let fr = Vector3::new(1.0, -2.0, -13.0);
    let (phi, theta) = attitude_from_thrust(&fr, 0.3);
    close(
        &[phi, theta, fr.z / (phi.cos() * theta.cos())],
        &[-0.168041, -0.028015, -13.190906],
        "solveFld1",
    );
    assert!((fr.z / (phi.cos() * theta.cos()) + fr.norm()).abs() < 1e-12);
}
