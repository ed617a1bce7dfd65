//! Steps 10, 12-14: inner attitude loop (acc_eta), cable torque (tauq, corrected F6) and the
//! attitude law (taueta), docs/controller.md 3.

use nalgebra::Vector3;

use super::{tracking_law, CableTorque, CascadeGains, Frame};
use crate::kinematics::wrap_angle;
use crate::{Estimate, VehicleModel};

/// Step 10: `η̈_tr = (I − K²) e_η + (K + K_p) e_pη`, `e_pη = η̇_d − η̇ + K e_η`, ψ error wrapped (P4).
pub(crate) fn tracking_accel(
    g: &CascadeGains,
    e: &Estimate,
    eta_d: &Vector3<f64>,
    eta_dot_d: &Vector3<f64>,
) -> Vector3<f64> {
    let mut err = eta_d - e.attitude;
    err.z = wrap_angle(err.z);
    tracking_law(&g.k_eta, &g.kp_eta, &err, &(eta_dot_d - e.attitude_rates))
}

/// Steps 12-14: returns `(τ_Ft, τ_b)`.
/// `τ_Ft = R_vᵀ(−L × (R_b^i)ᵀ F_t)` (F6) and
/// `τ_b = I ω̇_cmd + ω × I ω + L × (R_i^b F_t)` (= R_v⁻ᵀ τ_η, D_η = 0).
pub(crate) fn body_torque(
    v: &VehicleModel,
    f: &Frame,
    e: &Estimate,
    eta_dd_cmd: &Vector3<f64>,
    ft: &Vector3<f64>,
    form: CableTorque,
) -> (Vector3<f64>, Vector3<f64>) {
    let l = v.suspension_point;
    let ft_body = match form {
        CableTorque::Corrected => f.r.transpose() * ft,
        // As printed (F6): rotates the inertial force the wrong way.
        CableTorque::Paper => f.r * ft,
    };
    let tau_ft = f.rv.transpose() * (-l.cross(&ft_body));
    let i = v.uav_inertia;
    let w_dot = f.rv * eta_dd_cmd + f.rv_dot * e.attitude_rates;
    let tau_b = i.component_mul(&w_dot) + f.w.cross(&i.component_mul(&f.w)) + l.cross(&ft_body);
    (tau_ft, tau_b)
}
