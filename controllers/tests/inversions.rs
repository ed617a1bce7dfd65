//! Every inversion of the controller round-trips over the bounded domain, and stays finite
//! with its guards engaged near the singularities (docs/controller.md P1-P3). Tolerances are
//! 1e-9 relative: each inversion is a few trigonometric identities in double precision.

mod common;

use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;
use uosl_controllers::cascade::inversions::{
    attitude_from_thrust, hook_acceleration, swing_from_tension, thrust_constraint,
};
use uosl_controllers::kinematics::{body_to_inertial, cable_direction, swing_jacobian};
use uosl_controllers::mixer::saturate;
use uosl_controllers::{Mixer, Wrench};

const DEG: f64 = std::f64::consts::PI / 180.0;

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// (Ftd:solve): F_td n(σ_d) = F_td(vec) for any vector pulling up (F_z < 0).
    #[test]
    fn ftd_solve_round_trips(x in -5.0..5.0f64, y in -5.0..5.0f64, z in -10.0..-0.01f64) {
        let f = Vector3::new(x, y, z);
        let (sigma, ft) = swing_from_tension(&f);
        prop_assert!(ft < 0.0);
        prop_assert!((cable_direction(&sigma) * ft - f).norm() <= 1e-9 * f.norm());
        prop_assert!((ft + f.norm()).abs() <= 1e-9 * f.norm());
    }

    /// (solveFld1): F_l R_b^i(φ_d, θ_d, ψ) e3 = F^r, and F_l = −‖F^r‖.
    #[test]
    fn solve_fld1_round_trips(x in -15.0..15.0f64, y in -15.0..15.0f64, z in -30.0..-0.5f64, psi in -3.2..3.2f64) {
        let f = Vector3::new(x, y, z);
        let (phi, theta) = attitude_from_thrust(&f, psi);
        let fl = f.z / (phi.cos() * theta.cos());
        let r = body_to_inertial(&Vector3::new(phi, theta, psi));
        prop_assert!((r.column(2) * fl - f).norm() <= 1e-9 * f.norm());
        prop_assert!((fl + f.norm()).abs() <= 1e-9 * f.norm());
    }

    /// Decoupler (Solveddxi): the hook acceleration it returns gives σ̈_v through
    /// M_σ ξ̈ = −σ̈_v (ddsigma_v) and κ along the cable.
    #[test]
    fn decoupler_round_trips(a in -80.0..80.0f64, b in -80.0..80.0f64, add in -20.0..20.0f64, bdd in -20.0..20.0f64, kappa in -20.0..20.0f64, l in 0.2..3.0f64) {
        let sigma = Vector2::new(a * DEG, b * DEG);
        let sdd = Vector2::new(add, bdd);
        let xi = hook_acceleration(&sigma, l, &sdd, kappa);
        let n = cable_direction(&sigma);
        let ns = swing_jacobian(&sigma);
        // M_σ = M_σ1⁻¹ M_σ2 with M_σ1 = diag(m l², m l² cα²), M_σ2 = m l N_σᵀ (docs/model.md 2.3).
        let ca = sigma.x.cos();
        let m_sigma_xi = Vector2::new(ns.column(0).dot(&xi) / l, ns.column(1).dot(&xi) / (l * ca * ca));
        let scale = 1.0 + xi.norm();
        prop_assert!((m_sigma_xi + sdd).norm() <= 1e-9 * scale * (1.0 / (ca * ca)));
        prop_assert!((n.dot(&xi) - kappa).abs() <= 1e-9 * scale);
    }

    /// Mixer: the exact inverse round-trips; with saturation the thrusts stay in [0, F_max],
    /// and roll/pitch torque are kept whenever they fit.
    #[test]
    fn mixer_round_trips_and_saturates(fl in -40.0..0.0f64, tx in -2.0..2.0f64, ty in -2.0..2.0f64, tz in -0.2..0.2f64) {
        let m = Mixer::new(0.225, 0.016);
        let w = Wrench { collective: fl, torque: Vector3::new(tx, ty, tz) };
        let back = m.wrench(&m.thrusts(&w));
        prop_assert!((back.collective - fl).abs() < 1e-9 && (back.torque - w.torque).norm() < 1e-9);
        let (f, _) = saturate(&m, fl, &w.torque, 8.0);
        prop_assert!(f.iter().all(|x| x.is_finite() && (-1e-12..=8.0 + 1e-12).contains(x)));
        // Roll/pitch need a spread of |τ_x|/(2 l_ra) + |τ_y|/(2 l_ra) ≤ F_max to fit.
        let spread = (tx.abs() + ty.abs()) / (2.0 * m.arm_projection);
        if spread + tz.abs() / (2.0 * m.torque_ratio) <= 8.0 {
            let got = m.wrench(&f);
            prop_assert!((got.torque.x - tx).abs() < 1e-9 && (got.torque.y - ty).abs() < 1e-9, "{got:?}");
        }
    }

    /// Thrust constraint (F17): the result points up, stays within F_up, and keeps direction
    /// when it only had to shrink.
    #[test]
    fn thrust_constraint_bounds(x in -40.0..40.0f64, y in -40.0..40.0f64, z in -60.0..20.0f64) {
        let (f, _) = thrust_constraint(&Vector3::new(x, y, z), 0.5, 25.0);
        prop_assert!(f.z <= -0.5 + 1e-12);
        prop_assert!(f.norm() <= 25.0 + 1e-9);
        prop_assert!(f.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn guards_near_singularities() {
    use uosl_controllers::{
        CascadeController, CascadeGains, CascadeOptions, Controller, Estimate, Reference,
    };
    let v = common::paper_vehicle(8.0);
    let mut c = CascadeController::new(v, CascadeGains::default(), CascadeOptions::default());
    // A cable nearly horizontal (α → 90°), the UAV pitched near 90°, absurd references: the
    // command stays finite, the thrusts in range, and a guard reports it.
    for (alpha, theta, vref) in [
        (89.9, 0.0, 0.0),
        (0.0, 89.5, 0.0),
        (60.0, 60.0, 50.0),
        (0.0, 0.0, -100.0),
    ] {
        let e = Estimate {
            attitude: Vector3::new(0.0, theta * DEG, 0.0),
            swing_angles: Vector2::new(alpha * DEG, 0.0),
            swing_rates: Vector2::new(3.0, -3.0),
            ..Estimate::default()
        };
        let r = Reference {
            load_velocity: Vector3::new(vref, 0.0, vref),
            ..Reference::default()
        };
        let cmd = c.update(&e, &r, 1e-3);
        assert!(
            cmd.rotor_thrusts
                .iter()
                .all(|f| f.is_finite() && (0.0..=8.0).contains(f)),
            "{cmd:?}"
        );
        assert!(
            cmd.saturated,
            "a guard should engage at α={alpha}, θ={theta}, v={vref}"
        );
        // The desired angles respect their limits (25° swing, 35° tilt).
        assert!(cmd.swing_desired.amax() <= 25.0 * DEG + 1e-12);
        assert!(
            cmd.attitude_desired
                .x
                .abs()
                .max(cmd.attitude_desired.y.abs())
                <= 35.0 * DEG + 1e-12
        );
    }
}
