//! Steps 1-2: outer loop on the load velocity, (Ftd) and (Ftd:solve) (docs/controller.md 3).

#[allow(unused_imports)] // supplies atan etc. when built without std
use nalgebra::ComplexField;
use nalgebra::{Vector2, Vector3};

use super::{CascadeGains, CascadeOptions, Frame, OuterCTerm, VelocityGain};
use crate::kinematics::cable_accel_bias_of;
use crate::{Estimate, Reference, VehicleModel};

/// Desired tension and swing.
pub(crate) struct Outer {
    /// `F_td` vector [N] (cable on load, inertial).
    pub vector: Vector3<f64>,
    /// Scalar `F_td` [N] (< 0).
    pub scalar: f64,
    /// `σ_d = [α_d, β_d]` [rad].
    pub swing: Vector2<f64>,
    /// A guard (P2) or the swing limit engaged.
    pub guarded: bool,
}

/// (Ftd:solve): desired swing angles and scalar tension from the desired tension vector,
/// `β_d = atan(F_x/F_z)`, `α_d = −atan(F_y cos β_d / F_z)`, `F_td = F_z/(cα_d cβ_d)` (< 0).
/// `atan`, not `atan2`: the sign is carried by `F_td < 0` (F20, P3). Needs `F_z < 0` (P2).
pub fn swing_from_tension(ftd: &Vector3<f64>) -> (Vector2<f64>, f64) {
    let beta = (ftd.x / ftd.z).atan();
    let cb = beta.cos();
    let alpha = -(ftd.y * cb / ftd.z).atan();
    (Vector2::new(alpha, beta), ftd.z / (alpha.cos() * cb))
}

pub(crate) fn desired_tension(
    v: &VehicleModel,
    g: &CascadeGains,
    o: &CascadeOptions,
    f: &Frame,
    est: &Estimate,
    r: &Reference,
) -> Outer {
    let mp = v.load_mass;
    let e = r.load_velocity - f.load_velocity;
    let k = match o.velocity_gain {
        VelocityGain::Literal => g.k_xi,
        VelocityGain::PerUnitMass => g.k_xi * mp, // F27
    };
    // (Ftd), docs/controller.md 3 step 1, without the C_ξ q̇ term (F19); D_ξp = 0.
    let mut ftd = k.component_mul(&e) + r.load_acceleration * mp - Vector3::z() * (mp * v.gravity);
    if o.outer_c_term == OuterCTerm::Paper {
        // As printed: + C_ξ q̇ = m_p J̇_p q̇, the velocity part of the load's acceleration
        // (hook part plus l Ṅ_σ σ̇, docs/model.md 2.4).
        let cable = cable_accel_bias_of(&f.sw, &est.swing_rates) * v.cable_length;
        ftd += (f.hook_accel_vel + cable) * mp;
    }
    let mut guarded = false;
    // P2: the cable can only pull, F_tzd ≤ −ε.
    let eps = 0.2 * mp * v.gravity;
    if ftd.z > -eps {
        ftd.z = -eps;
        guarded = true;
    }
    let (sigma, scalar) = swing_from_tension(&ftd);
    let (mut alpha, mut beta) = (sigma.x, sigma.y);
    let lim = o.max_swing;
    if alpha.abs() > lim || beta.abs() > lim {
        alpha = alpha.clamp(-lim, lim);
        beta = beta.clamp(-lim, lim);
        guarded = true;
    }
    Outer {
        vector: ftd,
        scalar,
        swing: Vector2::new(alpha, beta),
        guarded,
    }
}
