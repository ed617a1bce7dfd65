//! Steps 3-4: middle loop on the swing angles, (Fsigmad) with C̃_σ (F12), docs/controller.md 3.

#[allow(unused_imports)] // supplies sin_cos etc. when built without std
use nalgebra::ComplexField;
use nalgebra::Vector2;

use super::{tracking_law, CascadeGains};
use crate::kinematics::SwingTrig;
use crate::{Estimate, VehicleModel};

/// Smallest cos α the β row divides by (docs/controller.md P1).
pub(crate) const MIN_COS: f64 = 0.05;

/// Swing accelerations of one tick.
pub(crate) struct Swing {
    /// `σ̈_cmd` [rad/s²]: what the loop imposes.
    pub accel_cmd: Vector2<f64>,
    /// `σ̈_v` [rad/s²]: the virtual input handed to the decoupler.
    pub accel_virtual: Vector2<f64>,
    /// The cos α guard engaged.
    pub guarded: bool,
}

pub(crate) fn virtual_input(
    v: &VehicleModel,
    g: &CascadeGains,
    e: &Estimate,
    sw: &SwingTrig,
    sigma_d: &Vector2<f64>,
    sigma_dot_d: &Vector2<f64>,
    paper_c: Option<&Vector2<f64>>,
) -> Swing {
    // σ̈_cmd = σ̈_d + (I − K²) e_σ + (K + K_p) e_pσ, σ̈_d = 0.
    let e_s = sigma_d - e.swing_angles;
    let accel_cmd = tracking_law(
        &g.k_sigma,
        &g.kp_sigma,
        &e_s,
        &(sigma_dot_d - e.swing_rates),
    );
    let (sa, ca) = (sw.sa, sw.ca);
    // P1: the β row divides by cos α; keep it at least 0.05 (|α| ≤ 87°).
    let ca_g = ca.max(MIN_COS);
    let (sb, cb) = (sw.sb, sw.cb);
    let (ad, bd) = (e.swing_rates.x, e.swing_rates.y);
    let gl = v.gravity / v.cable_length;
    // σ̈_v = σ̈_cmd + M_σ1⁻¹(C̃_σ q̃̇ + G_σ), D_σ = 0 (docs/controller.md 3 step 4).
    let mut accel_virtual = accel_cmd
        + Vector2::new(
            sa * ca * bd * bd + gl * sa * cb,
            -2.0 * (sa / ca_g) * ad * bd + gl * sb / ca_g,
        );
    if let Some(extra) = paper_c {
        // F12 as printed: M_σ1⁻¹ m_p l N_σᵀ (R̈_b^i L)_vel, M_σ1 = m_p l² diag(1, cos²α).
        let l = v.cable_length;
        accel_virtual += Vector2::new(extra.x / l, extra.y / (l * ca_g * ca_g));
    }
    Swing {
        accel_cmd,
        accel_virtual,
        guarded: ca < MIN_COS,
    }
}
