//! The elastic massless cable in the hybrid analytic plant (docs/model_form.md 2): the UAV and
//! the load are free bodies joined by a spring-damper along the cable while it is longer than
//! its rest length `l`, and by nothing while it is shorter.
//!
//! - **Force.** With `d` hook → load, `s = |d| − l` the stretch and `ṡ = d̂·(ξ̇_p − ξ̇_hook)`:
//!   the tension `T = max(0, k s + c ṡ)` while `s > 0` (Kelvin-Voigt, `k` and `c` of the whole
//!   cable; a cable cannot push, not even through its damper while it shortens fast), on the
//!   load `−T d̂`, on the UAV `+T d̂` at the hook (so a torque `r × T d̂` through the offset
//!   hook, `r = R_b^i L`). Slack, `T = 0`.
//! - **Steps.** The same RK4 as the slack mode's, in sub-steps short enough for the bounce:
//!   at most a twentieth of its period `2π/ω`, `ω² = k (1/m_p + 1/m_q + |L|²/I_min)` (the
//!   stiffest the hook's effective mass makes it), and at most `0.1 m_eff / c` for the damper.
//! - **Events.** The force is continuous in `s` but its damping part jumps at `s = 0`, so each
//!   crossing of the rest length is located by bisection on the sub-step (as the slack events
//!   are) and the sub-step goes on from there.

use nalgebra::Vector3;

use super::{free_derivative, locate, rk4_free, Free, FreeDerivative};
use crate::model::kinematics::body_to_inertial;
use crate::model::Params;
use crate::plant::PlantInput;
use uosl_controllers::kinematics::euler_rates_from_body_rates;

/// Most sub-steps of one plant step: a cable stiffer than the bound of the files
/// (`MAX_STIFFNESS_N_M`) on the lightest load would need more.
const MAX_SUBSTEPS: usize = 4096;

/// The stretch `s` [m] and its rate `ṡ` [m/s] of the cable between the bodies of `f`, and
/// the unit vector hook → load.
pub fn stretch(p: &Params, f: &Free) -> (f64, f64, Vector3<f64>) {
    let (hook, hook_v) = f.hook(p);
    let d = f.load - hook;
    let dist = d.norm().max(f64::MIN_POSITIVE);
    let n = d / dist;
    (dist - p.cable_length, n.dot(&(f.load_velocity - hook_v)), n)
}

/// The cable's tension [N] at `f` (module doc): `max(0, k s + c ṡ)` while stretched, else 0.
pub fn tension(p: &Params, f: &Free) -> f64 {
    let (s, s_dot, _) = stretch(p, f);
    let c = &p.form.cable;
    match c.stiffness {
        Some(k) if s > 0.0 => (k * s + c.damping * s_dot).max(0.0),
        _ => 0.0,
    }
}

/// The spring's energy `½ k s²` while stretched [J].
pub fn spring_energy(p: &Params, f: &Free) -> f64 {
    let (s, _, _) = stretch(p, f);
    match p.form.cable.stiffness {
        Some(k) if s > 0.0 => 0.5 * k * s * s,
        _ => 0.0,
    }
}

/// The free bodies' derivative with the cable's force (module doc).
fn derivative(p: &Params, f: &Free, input: &PlantInput) -> FreeDerivative {
    let mut d = free_derivative(p, f, input);
    let t = tension(p, f);
    if t == 0.0 {
        return d;
    }
    let (_, _, n) = stretch(p, f);
    let (_, eta, _, _) = f.uav_state();
    let r_b = body_to_inertial(&eta);
    let r = r_b * p.suspension_point;
    let pull = n * t;
    // The UAV: +T n at the hook. Its body angular acceleration gains I⁻¹ Rᵀ (r × T n), and
    // η̈ = R_v⁻¹ (ω̇ − Ṙ_v η̇) is linear in ω̇.
    let a = pull / p.uav_mass;
    let w_dot = (r_b.transpose() * r.cross(&pull)).component_div(&p.uav_inertia);
    let eta_dd = euler_rates_from_body_rates(&eta, &w_dot);
    for k in 0..3 {
        d.1[k] += a[k];
        d.1[3 + k] += eta_dd[k];
    }
    d.3 -= pull / p.load_mass;
    d
}

/// Sub-steps of a plant step of `dt` (module doc).
pub fn substeps(p: &Params, dt: f64) -> usize {
    let c = &p.form.cable;
    let Some(k) = c.stiffness else {
        return 1;
    };
    let inv_mass = 1.0 / p.load_mass
        + 1.0 / p.uav_mass
        + p.suspension_point.norm_squared() / p.uav_inertia.min();
    let omega = (k * inv_mass).sqrt();
    let by_bounce = dt * omega / (2.0 * std::f64::consts::PI / 20.0);
    let by_damper = dt * c.damping * inv_mass / 0.1;
    (by_bounce.max(by_damper).ceil() as usize).clamp(1, MAX_SUBSTEPS)
}

/// One plant step of `dt` of the bodies `f0` under `input`: the bodies after it and the input
/// work.
pub fn step(p: &Params, f0: &Free, input: &PlantInput, dt: f64) -> (Free, f64) {
    let n = substeps(p, dt);
    let h = dt / n as f64;
    let rk4 = |f: &Free, h: f64| rk4_free(f, h, |g| derivative(p, g, input));
    let mut f = *f0;
    let mut work = 0.0;
    for _ in 0..n {
        let (f1, w) = rk4(&f, h);
        let (s0, s1) = (stretch(p, &f).0, stretch(p, &f1).0);
        if (s0 > 0.0) == (s1 > 0.0) {
            f = f1;
            work += w;
            continue;
        }
        // The rest length is crossed: go to it, then on from there.
        let sign = if s0 > 0.0 { -1.0 } else { 1.0 };
        let tau = locate(h, |t| sign * stretch(p, &rk4(&f, t).0).0);
        let (fa, wa) = rk4(&f, tau);
        let (fb, wb) = rk4(&fa, h - tau);
        f = fb;
        work += wa + wb;
    }
    (f, work)
}

/// The bodies of a taut cable at `length` along the swing direction: the load of `f` moved out
/// along the cable to that distance from the hook, turning with the cable.
pub fn at_length(p: &Params, f: &Free, length: f64) -> Free {
    let (hook, hook_v) = f.hook(p);
    let d = f.load - hook;
    let dist = d.norm();
    let n = d / dist;
    let mut g = *f;
    g.load = hook + n * length;
    g.load_velocity = hook_v + (f.load_velocity - hook_v) * (length / dist);
    g
}
