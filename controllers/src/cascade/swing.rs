//! Steps 3-4: middle loop on the swing angles, (Fsigmad) with C̃_σ (F12), EQUATIONS.md 3.

#[allow(unused_imports)] // supplies sin_cos etc. when built without std
use nalgebra::ComplexField;
use nalgebra::{Matrix2, Vector2};

use super::{diag2, CascadeGains};
use crate::{Estimate, VehicleModel};

/// Swing accelerations of one tick.
pub(crate) struct Swing {
    /// `σ̈_cmd` [rad/s²]: what the loop imposes.
    pub accel_cmd: Vector2<f64>,
    /// `σ̈_v` [rad/s²]: the virtual input handed to the decoupler.
    pub accel_virtual: Vector2<f64>,
}

pub(crate) fn virtual_input(
    v: &VehicleModel,
    g: &CascadeGains,
    e: &Estimate,
    sigma_d: &Vector2<f64>,
    sigma_dot_d: &Vector2<f64>,
) -> Swing {
    let k = diag2(&g.k_sigma);
    let kp = diag2(&g.kp_sigma);
    let e_s = sigma_d - e.swing_angles;
    let e_p = sigma_dot_d - e.swing_rates + k * e_s;
    // σ̈_cmd = σ̈_d + (I − K²) e_σ + (K + K_p) e_pσ, σ̈_d = 0.
    let accel_cmd = (Matrix2::identity() - k * k) * e_s + (k + kp) * e_p;
    let (sa, ca) = e.swing_angles.x.sin_cos();
    let (sb, cb) = e.swing_angles.y.sin_cos();
    let (ad, bd) = (e.swing_rates.x, e.swing_rates.y);
    let gl = v.gravity / v.cable_length;
    // σ̈_v = σ̈_cmd + M_σ1⁻¹(C̃_σ q̃̇ + G_σ), D_σ = 0 (EQUATIONS.md 3 step 4).
    let accel_virtual = accel_cmd
        + Vector2::new(
            sa * ca * bd * bd + gl * sa * cb,
            -2.0 * (sa / ca) * ad * bd + gl * sb / ca,
        );
    Swing {
        accel_cmd,
        accel_virtual,
    }
}
