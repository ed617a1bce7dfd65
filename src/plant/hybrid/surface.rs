//! The load on a surface, in the hybrid analytic plant (docs/contact.md 4): the modes beside
//! taut and slack in which the load rests or slides on the ground or an obstacle's top, with
//! the cable slack or taut (tethering the UAV), and the impacts that start them.
//!
//! - **State.** The free bodies ([`Free`]) with the load's centre held at the surface's height
//!   less its shape's half-height, and its vertical velocity zero.
//! - **Cable.** Slack: no force. Taut: a force `λ n` on the UAV at the hook and `−λ n` on the
//!   load (`n` hook → load), with `λ` from the constraint's second derivative,
//!   `|u|² + d·(ξ̈_p − ξ̈_hook) = 0` (`d` hook → load, `u` its rate), which is linear in `λ`.
//! - **Ground.** The normal force `N = m_p g + f_pz − λ n_z` (up); resting, static friction
//!   holds the load where it is while `|F_h| ≤ μ N` (`F_h` the horizontal force on the load
//!   without friction); sliding, `m_p ξ̈_p = F_h − μ N ŝ` with `ŝ` the sliding direction.
//! - **Events** (each located within a step by bisection, as the cable's are): the cable goes
//!   slack (`λ` reaches 0) or comes taut (the distance reaches `l`); the load lifts off (`N`
//!   reaches 0); it starts to slide (`|F_h|` reaches `μ N`) or stops (its velocity reverses);
//!   it leaves an obstacle's top over an edge.
//! - **Impact.** A load that reaches a surface moving down at `v_n` leaves it at `e v_n` (Newton),
//!   or rests when that is below [`BOUNCE_MIN_SPEED_M_S`]; the normal impulse `m_p (1 + e) v_n`
//!   bounds a friction impulse on its horizontal velocity (Coulomb).

use nalgebra::{Matrix3, Vector3};

use super::{free_derivative, jerk, rk4_free, Free, FreeDerivative};
use crate::contact::{Support, Terrain};
use crate::model::kinematics::{body_to_inertial, euler_rate_matrix, euler_rate_matrix_dot};
use crate::model::{Params, State};
use crate::plant::PlantInput;
use uosl_controllers::kinematics::euler_rates_from_body_rates;

/// A rebound slower than this [m/s] rests instead (it would rise less than 5 µm), as does a
/// cable jerk that would lift a load off its surface slower than this: without the bound a
/// bouncing load's ever shorter hops would take ever more events (the Zeno cascade of a
/// restitution model).
pub const BOUNCE_MIN_SPEED_M_S: f64 = 0.01;

/// The load on a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnSurface {
    /// The bodies (the load at the surface, its vertical velocity zero).
    pub free: Free,
    /// The surface.
    pub support: Support,
    /// The cable is taut (at its length, pulling).
    pub taut: bool,
    /// The load slides, along `slide` at the mode's start.
    pub sliding: bool,
    /// The sliding direction when the slide began (unit, horizontal).
    pub slide: Vector3<f64>,
}

/// What ends a surface mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceEvent {
    /// The taut cable's pull reached 0.
    Slack,
    /// The slack cable reached its length.
    Taut,
    /// The normal force reached 0.
    LiftOff,
    /// The friction needed reached μ N.
    Slip,
    /// The sliding velocity reversed.
    Stop,
    /// The load left its obstacle's top.
    Edge,
}

/// The forces of a surface mode at a state.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceTerms {
    /// The bodies' derivative.
    pub derivative: FreeDerivative,
    /// The cable's pull [N] (0 when slack).
    pub pull: f64,
    /// The surface's normal force on the load [N], up.
    pub normal: f64,
    /// The horizontal force on the load other than friction [N].
    pub demand: Vector3<f64>,
}

/// The world inverse inertia of the UAV at `eta`.
fn world_inverse_inertia(p: &Params, eta: &Vector3<f64>) -> Matrix3<f64> {
    let r_b = body_to_inertial(eta);
    r_b * Matrix3::from_diagonal(&p.uav_inertia.map(|x| 1.0 / x)) * r_b.transpose()
}

/// The derivative and forces of `s` under `input` (module doc).
pub fn surface_terms(p: &Params, s: &OnSurface, input: &PlantInput) -> SurfaceTerms {
    // The free bodies' derivative, then the load held on the surface and the cable added.
    let mut d = free_derivative(p, &s.free, input);
    let f = &s.free;
    let (x, eta, v, eta_dot) = f.uav_state();
    let r_b = body_to_inertial(&eta);
    let rv = euler_rate_matrix(&eta);
    let w = rv * eta_dot;
    let w_w = r_b * w;
    let r = r_b * p.suspension_point;
    let hook = x + r;
    let hook_v = v + w_w.cross(&r);
    let dvec = f.load - hook;
    let n = dvec / dvec.norm().max(f64::MIN_POSITIVE);
    let e = &input.external;
    let weight = p.load_mass * p.gravity + e.load_force.z;
    let mu = s.support.surface.friction;
    let horizontal = |a: Vector3<f64>| Vector3::new(a.x, a.y, 0.0);
    let f_h = horizontal(e.load_force);
    // Friction opposes the sliding velocity; past its reversal within a step (located as the
    // stop) it keeps its direction, so an RK4 stage beyond the stop cannot flip it.
    let slide = if s.sliding {
        let vh = horizontal(f.load_velocity);
        let speed = vh.norm();
        if speed > 1e-12 && vh.dot(&s.slide) > 0.0 {
            vh / speed
        } else {
            s.slide
        }
    } else {
        Vector3::zeros()
    };
    // The load's acceleration: p0 + λ p1 (horizontal; resting: none).
    let (p0, p1) = if s.sliding {
        (
            (f_h - slide * (mu * weight)) / p.load_mass,
            (-horizontal(n) + slide * (mu * n.z)) / p.load_mass,
        )
    } else {
        (Vector3::zeros(), Vector3::zeros())
    };
    let pull = if s.taut {
        // The UAV's acceleration and body angular acceleration: a0, ẇ0 (free) + λ (a1, ẇ1).
        let a0 = Vector3::new(d.1[0], d.1[1], d.1[2]);
        let eta_dd0 = Vector3::new(d.1[3], d.1[4], d.1[5]);
        let w_dot0 = rv * eta_dd0 + euler_rate_matrix_dot(&eta, &eta_dot) * eta_dot;
        let a1 = n / p.uav_mass;
        let w_dot1 = (r_b.transpose() * r.cross(&n)).component_div(&p.uav_inertia);
        let h0 = a0 + (r_b * w_dot0).cross(&r) + w_w.cross(&w_w.cross(&r));
        let h1 = a1 + (r_b * w_dot1).cross(&r);
        let u = f.load_velocity - hook_v;
        let lambda = -(u.norm_squared() + dvec.dot(&(p0 - h0))) / dvec.dot(&(p1 - h1));
        // Add λ's share to the UAV's accelerations.
        let a = a0 + a1 * lambda;
        let w_dot = w_dot0 + w_dot1 * lambda;
        let eta_dd = euler_rates_from_body_rates(
            &eta,
            &(w_dot - euler_rate_matrix_dot(&eta, &eta_dot) * eta_dot),
        );
        for k in 0..3 {
            d.1[k] = a[k];
            d.1[3 + k] = eta_dd[k];
        }
        lambda
    } else {
        0.0
    };
    d.2 = horizontal(f.load_velocity);
    d.3 = p0 + p1 * pull;
    SurfaceTerms {
        derivative: d,
        pull,
        normal: weight - pull * n.z,
        demand: f_h - horizontal(n) * pull,
    }
}

/// One RK4 step of `h` of a surface mode: the bodies after it and the input work.
pub fn surface_rk4(p: &Params, s: &OnSurface, input: &PlantInput, h: f64) -> (Free, f64) {
    rk4_free(&s.free, h, |f| {
        surface_terms(p, &OnSurface { free: *f, ..*s }, input).derivative
    })
}

/// The event functions of `s` (each negative inside the mode), largest first: which and its value.
/// `at_start` leaves out the stop of a slide (its velocity starts at the reversal).
pub fn surface_event(
    p: &Params,
    s: &OnSurface,
    input: &PlantInput,
    terrain: &Terrain,
    at_start: bool,
) -> (SurfaceEvent, f64) {
    let t = surface_terms(p, s, input);
    let weight = p.load_mass * p.gravity;
    // A margin of 1e-9 of the weight keeps an exact balance (a pull of zero, friction just
    // sufficient) inside the mode rather than flickering out of it on round-off.
    let eps = 1e-9 * weight;
    let mut best = (SurfaceEvent::LiftOff, -t.normal - eps);
    let mut consider = |e: SurfaceEvent, g: f64| {
        if g > best.1 {
            best = (e, g);
        }
    };
    if s.taut {
        consider(SurfaceEvent::Slack, -t.pull - eps);
    } else {
        consider(SurfaceEvent::Taut, s.free.distance(p) - p.cable_length);
    }
    let mu = s.support.surface.friction;
    if s.sliding {
        if !at_start {
            consider(SurfaceEvent::Stop, -s.free.load_velocity.dot(&s.slide));
        }
    } else {
        consider(
            SurfaceEvent::Slip,
            t.demand.norm() - mu * t.normal.max(0.0) - eps,
        );
    }
    if let Some(i) = s.support.obstacle {
        consider(
            SurfaceEvent::Edge,
            terrain.obstacles[i].outside_footprint(&s.free.load),
        );
    }
    best
}

/// The UAV's part of a jerk of the cable with the load held where it is (on its surface): the
/// impulse `j = m_eff v_r` along the cable, `1/m_eff = 1/m_q + (r × n)ᵀ I_w⁻¹ (r × n)`, on the
/// UAV alone. Returns the bodies after it, the impulse [N s] and the energy lost [J]; `None`
/// when the cable is not stretching.
pub fn held_jerk(p: &Params, f: &Free) -> Option<(Free, f64, f64)> {
    let (x, eta, v, eta_dot) = f.uav_state();
    let r_b = body_to_inertial(&eta);
    let w_world = r_b * (euler_rate_matrix(&eta) * eta_dot);
    let r = r_b * p.suspension_point;
    let n = (f.load - (x + r)).normalize();
    let v_rel = n.dot(&(f.load_velocity - (v + w_world.cross(&r))));
    if v_rel <= 0.0 {
        return None;
    }
    let i_inv = world_inverse_inertia(p, &eta);
    let rn = r.cross(&n);
    let m_eff = 1.0 / (1.0 / p.uav_mass + rn.dot(&(i_inv * rn)));
    let j = m_eff * v_rel;
    let v = v + n * (j / p.uav_mass);
    let w_world = w_world + i_inv * rn * j;
    let eta_dot = euler_rates_from_body_rates(&eta, &(r_b.transpose() * w_world));
    let mut g = *f;
    for k in 0..3 {
        g.uav_qdot[k] = v[k];
        g.uav_qdot[3 + k] = eta_dot[k];
    }
    Some((g, j, 0.5 * m_eff * v_rel * v_rel))
}

/// What an impact or a jerk on a surface leads to.
#[derive(Clone, Copy, Debug)]
pub enum After {
    /// The load on the surface.
    Surface(OnSurface),
    /// The load in the air, the cable slack.
    Slack(Free),
    /// The load in the air, the cable taut (the 8-DOF state).
    Taut(State),
}

/// One impulse's bookkeeping.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Impulses {
    /// The surface's impulse on the load (normal and friction) [N s], NED.
    pub ground: Vector3<f64>,
    /// The cable's jerk [N s] and the energy it took [J], when it jerked.
    pub jerk: Option<(f64, f64)>,
}

/// The cable coming taut (`f` at the cable's length) while the load is on `support`: the free
/// jerk when it lifts the load off faster than [`BOUNCE_MIN_SPEED_M_S`], else the jerk with the
/// load held, which leaves the load resting on a taut cable.
pub fn surface_jerk(p: &Params, f: &Free, support: Support) -> (After, Impulses) {
    let on = |free: Free, taut: bool| OnSurface {
        free,
        support,
        taut,
        sliding: false,
        slide: Vector3::zeros(),
    };
    if let Some((s, j, lost)) = jerk(p, f) {
        let load_v = f.load_velocity - (f.load - f.hook(p).0).normalize() * (j / p.load_mass);
        if -load_v.z > BOUNCE_MIN_SPEED_M_S {
            return (
                After::Taut(s),
                Impulses {
                    ground: Vector3::zeros(),
                    jerk: Some((j, lost)),
                },
            );
        }
    }
    match held_jerk(p, f) {
        Some((g, j, lost)) => (
            After::Surface(on(g, true)),
            Impulses {
                ground: Vector3::zeros(),
                jerk: Some((j, lost)),
            },
        ),
        // At its length and not stretching: taut, and the pull decides from here.
        None => (After::Surface(on(*f, true)), Impulses::default()),
    }
}

/// A load reaching `support` moving down (`f`, its bottom at the surface), the cable taut before
/// if `taut`: Newton's restitution and Coulomb's friction impulse on the load, then the cable,
/// which jerks if the load's rebound stretches it and goes slack if it does not.
pub fn touchdown(
    p: &Params,
    f: &Free,
    support: Support,
    half_height: f64,
    taut: bool,
) -> (After, Impulses) {
    let s = support.surface;
    let v_n = f.load_velocity.z.max(0.0);
    let rebound = s.restitution * v_n;
    let rests = rebound < BOUNCE_MIN_SPEED_M_S;
    let v_z = if rests { 0.0 } else { -rebound };
    let normal = p.load_mass * (v_n - v_z);
    let mut g = *f;

    let vt = Vector3::new(f.load_velocity.x, f.load_velocity.y, 0.0);
    let speed = vt.norm();
    let stop = (s.friction * normal / p.load_mass).min(speed);
    let vt = if speed > 0.0 {
        vt * (1.0 - stop / speed)
    } else {
        vt
    };
    g.load_velocity = Vector3::new(vt.x, vt.y, v_z);
    g.load.z = support.height - half_height;
    let on = |free: Free, taut: bool| {
        let vh = Vector3::new(free.load_velocity.x, free.load_velocity.y, 0.0);
        let sliding = vh.norm() > 0.0;
        OnSurface {
            free,
            support,
            taut,
            sliding,
            slide: if sliding { vh.normalize() } else { vh },
        }
    };
    let stretching = taut && {
        let (h, hv) = g.hook(p);
        (g.load - h).dot(&(g.load_velocity - hv)) > 0.0
    };
    let mut imp = Impulses {
        ground: (g.load_velocity - f.load_velocity) * p.load_mass,
        jerk: None,
    };
    let after = match (rests, stretching) {
        (true, false) => After::Surface(on(g, false)),
        (false, false) => After::Slack(g),
        (true, true) => {
            let (a, j) = surface_jerk(p, &g, support);
            imp.jerk = j.jerk;
            a
        }
        (false, true) => match jerk(p, &g) {
            Some((st, j, lost)) => {
                imp.jerk = Some((j, lost));
                After::Taut(st)
            }
            None => After::Slack(g),
        },
    };
    (after, imp)
}

/// The bodies at lift-off or over an edge, into the air: the 8-DOF state when taut.
pub fn leave(p: &Params, s: &OnSurface) -> After {
    if s.taut {
        After::Taut(s.free.reported(p))
    } else {
        After::Slack(s.free)
    }
}

/// The bodies `free` with the load resting on `support`: taut when it is at the cable's length.
pub fn resting(p: &Params, free: Free, support: Support) -> OnSurface {
    let taut = free.distance(p) >= p.cable_length * (1.0 - 1e-9);
    OnSurface {
        free,
        support,
        taut,
        sliding: false,
        slide: Vector3::zeros(),
    }
}

impl SurfaceTerms {
    /// The surface's force on the load [N], NED: the normal force up and friction.
    pub fn ground_force(&self, s: &OnSurface) -> Vector3<f64> {
        let friction = if s.sliding {
            let vh = Vector3::new(s.free.load_velocity.x, s.free.load_velocity.y, 0.0);
            let dir = if vh.norm() > 1e-12 && vh.dot(&s.slide) > 0.0 {
                vh.normalize()
            } else {
                s.slide
            };
            -dir * (s.support.surface.friction * self.normal)
        } else {
            -self.demand
        };
        friction - Vector3::z() * self.normal
    }
}
