//! Kinematics of the UAV, hook and load (docs/conventions.md 1.2, docs/model.md 2.1).

use nalgebra::{Matrix3, Matrix3x2, Vector2, Vector3};

use super::{Params, State};

pub use uosl_controllers::kinematics::{
    body_to_inertial, cable_accel_bias, cable_direction, euler_from_rotation, euler_rate_matrix,
    euler_rate_matrix_dot, hook_accel_bias, hook_jacobian, load_position, load_velocity, skew,
    swing_jacobian,
};

/// Swing angles `[α, β]` of a cable direction `n` (any length): `α = −asin(n_y)`, `β = atan2(n_x, n_z)`.
pub fn swing_from_direction(n: &Vector3<f64>) -> Vector2<f64> {
    let u = n.normalize();
    Vector2::new((-u.y).clamp(-1.0, 1.0).asin(), u.x.atan2(u.z))
}

/// All kinematic quantities at one state, computed once and shared by the dynamics.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// `R_b^i`.
    pub rotation: Matrix3<f64>,
    /// `R_v`.
    pub euler_rate: Matrix3<f64>,
    /// `Ṙ_v`.
    pub euler_rate_dot: Matrix3<f64>,
    /// Body rate `ω = R_v η̇` [rad/s], FRD.
    pub body_rate: Vector3<f64>,
    /// `J_L = ∂(R_b^i L)/∂η = −R_b^i [L]× R_v` (docs/conventions.md 1.4).
    pub hook_jacobian: Matrix3<f64>,
    /// Cable direction `n` (unit, hook to load).
    pub cable_direction: Vector3<f64>,
    /// `N_σ = ∂n/∂σ` (docs/model.md 2.1).
    pub swing_jacobian: Matrix3x2<f64>,
    /// `a_n`, the velocity-product part of `n̈` (docs/model.md 2.1).
    pub cable_accel_bias: Vector3<f64>,
    /// Hook (suspension point) position `ξ = ξ_q + R_b^i L` [m].
    pub suspension_point: Vector3<f64>,
    /// Hook velocity `ξ̇ = ξ̇_q + R_b^i (ω × L)` [m/s].
    pub suspension_point_velocity: Vector3<f64>,
    /// Load position `ξ_p = ξ + l n` [m].
    pub load_position: Vector3<f64>,
    /// Load velocity `ξ̇_p = ξ̇ + l N_σ σ̇` [m/s].
    pub load_velocity: Vector3<f64>,
    /// `a_p = J̇_p q̇`, the velocity-product part of `ξ̈_p` (docs/model.md 2.4).
    pub load_accel_bias: Vector3<f64>,
    /// `R_b^i ((Ṙ_v η̇) × L + ω × (ω × L))`, the velocity part of `R̈_b^i L`.
    pub hook_accel_bias: Vector3<f64>,
}

impl Kinematics {
    /// Computes every kinematic quantity at `state`.
    pub fn new(p: &Params, state: &State) -> Self {
        let eta = state.attitude();
        let eta_dot = state.attitude_rates();
        let sigma = state.swing_angles();
        let sigma_dot = state.swing_rates();

        let rotation = body_to_inertial(&eta);
        let euler_rate = euler_rate_matrix(&eta);
        let euler_rate_dot = euler_rate_matrix_dot(&eta, &eta_dot);
        let body_rate = euler_rate * eta_dot;
        let l_vec = p.suspension_point;
        let hook_jacobian = hook_jacobian(&rotation, &l_vec, &euler_rate);

        let n = cable_direction(&sigma);
        let swing_jacobian = swing_jacobian(&sigma);
        let cable_accel_bias = cable_accel_bias(&sigma, &sigma_dot);

        let l = p.cable_length;
        let suspension_point = state.uav_position() + rotation * l_vec;
        let suspension_point_velocity = state.uav_velocity() + rotation * body_rate.cross(&l_vec);
        let load_position = load_position(&state.uav_position(), &rotation, &l_vec, &n, l);
        let load_velocity = load_velocity(
            &state.uav_velocity(),
            &rotation,
            &body_rate,
            &l_vec,
            &swing_jacobian,
            &sigma_dot,
            l,
        );
        let hook_accel_bias =
            hook_accel_bias(&rotation, &euler_rate_dot, &eta_dot, &body_rate, &l_vec);
        let load_accel_bias = hook_accel_bias + cable_accel_bias * l;

        Self {
            rotation,
            euler_rate,
            euler_rate_dot,
            body_rate,
            hook_jacobian,
            cable_direction: n,
            swing_jacobian,
            cable_accel_bias,
            suspension_point,
            suspension_point_velocity,
            load_position,
            load_velocity,
            load_accel_bias,
            hook_accel_bias,
        }
    }
}
