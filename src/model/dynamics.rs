//! `M(q) q̈ + C(q,q̇) q̇ + G(q) = B u + F_d` (docs/model.md 2.3-2.6).

use nalgebra::{SMatrix, Vector3};
use thiserror::Error;

use super::{Kinematics, Params, State, Vector8};
use uosl_controllers::Wrench;

/// An 8×8 matrix (the mass matrix).
pub type Matrix8 = SMatrix<f64, 8, 8>;

/// Failures of the analytic model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// The mass matrix lost positive definiteness (only near θ = ±90° or α = ±90°).
    #[error("mass matrix is not positive definite at q = {0:?} (θ or α at ±90°: outside the model's domain)")]
    Singular([f64; 8]),
}

/// External forces other than the rotors: on the UAV (at its CoM) and on the load.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExternalWrench {
    /// Force on the UAV at its CoM [N], inertial (NED).
    pub uav_force: Vector3<f64>,
    /// Torque on the UAV about its CoM [N·m], body axes (FRD).
    pub uav_torque: Vector3<f64>,
    /// Force on the load [N], inertial (NED).
    pub load_force: Vector3<f64>,
}

/// Kinetic and potential energy [J] (docs/model.md 2.2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// `T` [J].
    pub kinetic: f64,
    /// `V = −m_q g z_q − m_p g z_p` [J] (NED: z down).
    pub potential: f64,
}

impl Energy {
    /// `T + V` [J].
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// Writes `J_p = [I3 | J_L | l N_σ]` (3×8, docs/model.md 2.3) column by column into a closure.
fn load_jacobian(p: &Params, k: &Kinematics) -> SMatrix<f64, 3, 8> {
    let mut j = SMatrix::<f64, 3, 8>::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
    j.fixed_view_mut::<3, 3>(0, 3).copy_from(&k.hook_jacobian);
    j.fixed_view_mut::<3, 2>(0, 6)
        .copy_from(&(k.swing_jacobian * p.cable_length));
    j
}

/// Mass matrix `M(q) = m_q E_ξᵀE_ξ + E_ηᵀ J_q E_η + m_p J_pᵀ J_p` (docs/model.md 2.3, F2).
pub fn mass_matrix(p: &Params, k: &Kinematics) -> Matrix8 {
    let jp = load_jacobian(p, k);
    let mut m = jp.transpose() * jp * p.load_mass;
    for i in 0..3 {
        m[(i, i)] += p.uav_mass;
    }
    // J_q = R_vᵀ I_q R_v
    let jq =
        k.euler_rate.transpose() * nalgebra::Matrix3::from_diagonal(&p.uav_inertia) * k.euler_rate;
    let mut block = m.fixed_view_mut::<3, 3>(3, 3);
    block += jq;
    m
}

/// Coriolis and centrifugal vector `C(q,q̇) q̇` in closed form (docs/model.md 2.4, F4):
/// `m_p J_pᵀ a_p + [0; R_vᵀ(I_q Ṙ_v η̇ + ω × I_q ω); 0]`.
pub fn coriolis(p: &Params, k: &Kinematics, state: &State) -> Vector8 {
    let jp = load_jacobian(p, k);
    let mut c = jp.transpose() * k.load_accel_bias * p.load_mass;
    let i_q = nalgebra::Matrix3::from_diagonal(&p.uav_inertia);
    let w = k.body_rate;
    let eta_c = k.euler_rate.transpose()
        * (i_q * (k.euler_rate_dot * state.attitude_rates()) + w.cross(&(i_q * w)));
    let mut block = c.fixed_rows_mut::<3>(3);
    block += eta_c;
    c
}

/// Gravity vector `G(q) = ∂V/∂q = −g (m_q E_ξᵀ e3 + m_p J_pᵀ e3)` (docs/model.md 2.5, F3).
pub fn gravity(p: &Params, k: &Kinematics) -> Vector8 {
    let jp = load_jacobian(p, k);
    let mut g = jp.transpose() * Vector3::z() * (-p.gravity * p.load_mass);
    g[2] -= p.gravity * p.uav_mass;
    g
}

/// Generalized force of the rotors and of external wrenches:
/// `B u = [R_b^i e3 F_l; R_vᵀ τ_b; 0]` (docs/model.md 2.6, τ_η = R_vᵀ τ_b) plus
/// `[f_q + f_p; R_vᵀ τ_q + J_Lᵀ f_p; l N_σᵀ f_p]` (F10).
pub fn generalized_force(
    p: &Params,
    k: &Kinematics,
    rotors: &Wrench,
    external: &ExternalWrench,
) -> Vector8 {
    let mut f = Vector8::zeros();
    let thrust = k.rotation.column(2) * rotors.collective;
    let force = thrust + external.uav_force + external.load_force;
    let tau_eta = k.euler_rate.transpose() * (rotors.torque + external.uav_torque)
        + k.hook_jacobian.transpose() * external.load_force;
    let sigma = k.swing_jacobian.transpose() * external.load_force * p.cable_length;
    f.fixed_rows_mut::<3>(0).copy_from(&force);
    f.fixed_rows_mut::<3>(3).copy_from(&tau_eta);
    f.fixed_rows_mut::<2>(6).copy_from(&sigma);
    f
}

/// Forward dynamics `q̈ = M⁻¹ (Q − C q̇ − G)` by Cholesky (docs/model.md 2.6).
pub fn forward_dynamics(
    p: &Params,
    k: &Kinematics,
    state: &State,
    generalized: &Vector8,
) -> Result<Vector8, ModelError> {
    let m = mass_matrix(p, k);
    let rhs = generalized - coriolis(p, k, state) - gravity(p, k);
    match m.cholesky() {
        Some(ch) => Ok(ch.solve(&rhs)),
        None => {
            let mut q = [0.0; 8];
            q.copy_from_slice(state.q.as_slice());
            Err(ModelError::Singular(q))
        }
    }
}

/// Force of the cable on the load `F_t = m_p ξ̈_p − m_p g e3 − f_p` [N], inertial, given `q̈`
/// (docs/model.md 2.7, model_xi1). Its scalar `n·F_t` is negative when the cable is taut.
pub fn tension(
    p: &Params,
    k: &Kinematics,
    qddot: &Vector8,
    external: &ExternalWrench,
) -> Vector3<f64> {
    let jp = load_jacobian(p, k);
    let load_accel = jp * qddot + k.load_accel_bias;
    load_accel * p.load_mass - Vector3::z() * (p.load_mass * p.gravity) - external.load_force
}

/// Kinetic and potential energy at `state` (docs/model.md 2.2).
pub fn energy(p: &Params, k: &Kinematics, state: &State) -> Energy {
    let v = state.uav_velocity();
    let w = k.body_rate;
    let kinetic = 0.5 * p.uav_mass * v.norm_squared()
        + 0.5 * w.dot(&p.uav_inertia.component_mul(&w))
        + 0.5 * p.load_mass * k.load_velocity.norm_squared();
    let potential = -p.gravity * (p.uav_mass * state.q[2] + p.load_mass * k.load_position.z);
    Energy { kinetic, potential }
}
