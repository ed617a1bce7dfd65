//! Step 11: tension estimate (xi_calculation)/(Ft), docs/controller.md 3 (F23, F24, P9).

#[allow(unused_imports)] // supplies cos etc. when built without std
use nalgebra::ComplexField;
use nalgebra::Vector3;

use super::Frame;
use crate::kinematics::{cable_accel_bias, hook_acceleration};
use crate::{Estimate, VehicleModel};

/// `R̈_b^i L` for a body angular acceleration `ω̇` (F24: the proposed controller passes
/// `ω̇_cmd = R_v η̈_cmd + Ṙ_v η̇`).
fn hook_accel(v: &VehicleModel, f: &Frame, w_dot: &Vector3<f64>) -> Vector3<f64> {
    hook_acceleration(&f.r, w_dot, &f.w, &v.suspension_point)
}

/// Exact closed form (recommended): projects both Newton equations on `n`; needs only σ̇.
/// `F_t = μ [n·R e3 F_l/m_q + n·R̈L − l(α̇² + cα² β̇²)]`, `μ = m_q m_p/(m_q+m_p)`, drag = 0.
pub(crate) fn exact(
    v: &VehicleModel,
    f: &Frame,
    e: &Estimate,
    collective: f64,
    w_dot: &Vector3<f64>,
) -> Vector3<f64> {
    let (mq, mp) = (v.uav_mass, v.load_mass);
    let mu = mq * mp / (mq + mp);
    let ca = f.sw.ca;
    let (ad, bd) = (e.swing_rates.x, e.swing_rates.y);
    let thrust = f.r.column(2) * collective;
    let scalar = mu
        * (f.n.dot(&thrust) / mq + f.n.dot(&hook_accel(v, f, w_dot))
            - v.cable_length * (ad * ad + ca * ca * bd * bd));
    f.n * scalar
}

/// The paper's route: `ξ̈_p` from the total momentum with `σ̈ = σ̈_cmd`, then
/// `F_t = m_p ξ̈_p − m_p g e3` (keeps the tangential residue P9 describes).
pub(crate) fn paper(
    v: &VehicleModel,
    f: &Frame,
    e: &Estimate,
    collective: f64,
    w_dot: &Vector3<f64>,
    sigma_dd: &nalgebra::Vector2<f64>,
) -> Vector3<f64> {
    let (mq, mp, l) = (v.uav_mass, v.load_mass, v.cable_length);
    let a_n = cable_accel_bias(&e.swing_angles, &e.swing_rates);
    let cable_accel = (f.ns * sigma_dd + a_n) * l;
    let load_accel = (f.r.column(2) * collective + (hook_accel(v, f, w_dot) + cable_accel) * mq)
        / (mq + mp)
        + Vector3::z() * v.gravity;
    load_accel * mp - Vector3::z() * (mp * v.gravity)
}
