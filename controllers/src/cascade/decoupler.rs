//! Steps 5-8: hook acceleration (Solveddxi), thrust vector (Fld), the thrust constraint and the
//! attitude inversion (solveFld1), docs/controller.md 3.

#[allow(unused_imports)] // supplies sin_cos etc. when built without std
use nalgebra::ComplexField;
use nalgebra::{Vector2, Vector3};

use super::{CascadeOptions, Frame, Kappa, ThrustFrom};
use crate::kinematics::{swing_rotation_of, SwingTrig};
use crate::{Estimate, VehicleModel};

/// Output of the decoupler.
pub(crate) struct Decoupled {
    pub hook_accel: Vector3<f64>,
    pub thrust_vector: Vector3<f64>,
    pub attitude: Vector3<f64>,
    pub collective: f64,
    pub limited: bool,
}

/// Step 7 (F17): `F_lzd ≤ −F_min`, then `‖F^r‖ ≤ F_up` keeping the vertical part.
pub fn thrust_constraint(fld: &Vector3<f64>, f_min: f64, f_up: f64) -> (Vector3<f64>, bool) {
    let mut f = *fld;
    let mut limited = false;
    if f.z > -f_min {
        f.z = -f_min;
        limited = true;
    }
    if f.z < -f_up {
        return (Vector3::new(0.0, 0.0, -f_up), true);
    }
    if f.norm() > f_up {
        let horiz = (f.x * f.x + f.y * f.y).sqrt();
        let h = (f_up * f_up - f.z * f.z).sqrt() / horiz;
        return (Vector3::new(h * f.x, h * f.y, f.z), true);
    }
    (f, limited)
}

/// Step 8 (solveFld1): desired roll and pitch from the thrust vector at the measured yaw ψ.
/// Needs `F^r_z < 0` (P2). Returns `(φ_d, θ_d)`.
pub fn attitude_from_thrust(fr: &Vector3<f64>, psi: f64) -> (f64, f64) {
    let (sp, cp) = psi.sin_cos();
    attitude_from_thrust_at(fr, sp, cp)
}

/// [`attitude_from_thrust`] from `sin ψ, cos ψ`.
fn attitude_from_thrust_at(fr: &Vector3<f64>, sp: f64, cp: f64) -> (f64, f64) {
    let ux = cp * fr.x + sp * fr.y;
    let uy = -sp * fr.x + cp * fr.y;
    let theta = (ux / fr.z).atan();
    let phi = -(uy * theta.cos() / fr.z).atan();
    (phi, theta)
}

/// (Solveddxi): the hook acceleration that gives the swing acceleration `σ̈_v` and the cable
/// acceleration `κ`: `ξ̈_d = R_p^i [−l cα β̈_v, l α̈_v, κ]ᵀ` (F15).
pub fn hook_acceleration(
    sigma: &Vector2<f64>,
    l: f64,
    sigma_dd_v: &Vector2<f64>,
    kappa: f64,
) -> Vector3<f64> {
    hook_acceleration_of(&SwingTrig::new(sigma), l, sigma_dd_v, kappa)
}

/// [`hook_acceleration`] from the swing angles' sines and cosines.
fn hook_acceleration_of(
    sw: &SwingTrig,
    l: f64,
    sigma_dd_v: &Vector2<f64>,
    kappa: f64,
) -> Vector3<f64> {
    swing_rotation_of(sw) * Vector3::new(-l * sw.ca * sigma_dd_v.y, l * sigma_dd_v.x, kappa)
}

pub(crate) fn attitude_and_thrust(
    v: &VehicleModel,
    o: &CascadeOptions,
    f: &Frame,
    e: &Estimate,
    f_td: f64,
    sigma_dd_v: &Vector2<f64>,
    yaw_d: f64,
) -> Decoupled {
    let (mq, mp, l) = (v.uav_mass, v.load_mass, v.cable_length);
    let ca = f.sw.ca;
    // (Solveddxi:1): κ, with the centripetal term when exact (F14). D_ξp = 0.
    let mut kappa = (f_td + f.n.dot(&Vector3::z()) * mp * v.gravity) / mp;
    if o.kappa == Kappa::Exact {
        let (ad, bd) = (e.swing_rates.x, e.swing_rates.y);
        kappa += l * (ad * ad + ca * ca * bd * bd);
    }
    let hook_accel = hook_acceleration_of(&f.sw, l, sigma_dd_v, kappa);
    // (Fld), corrected (F16): the hook is offset, so subtract the velocity part of R̈_b^i L (P7).
    let fld = (hook_accel - f.hook_accel_vel) * mq + f.n * f_td - Vector3::z() * (mq * v.gravity);
    let (fr, mut limited) = thrust_constraint(&fld, o.min_collective, o.max_collective);
    // The measured yaw's sine and cosine, from step 0.
    let (mut phi_d, mut theta_d) = attitude_from_thrust_at(&fr, f.et.sp, f.et.cp);
    let lim = o.max_tilt;
    if phi_d.abs() > lim || theta_d.abs() > lim {
        phi_d = phi_d.clamp(-lim, lim);
        theta_d = theta_d.clamp(-lim, lim);
        limited = true;
        // The vertical thrust is kept: the collective below follows the clamped tilt.
    }
    let collective = match o.thrust_from {
        ThrustFrom::Desired => fr.z / (phi_d.cos() * theta_d.cos()),
        ThrustFrom::Actual => fr.z / (e.attitude.x.cos() * e.attitude.y.cos()).max(0.05),
    };
    Decoupled {
        hook_accel,
        thrust_vector: fr,
        attitude: Vector3::new(phi_d, theta_d, yaw_d),
        collective,
        limited,
    }
}
