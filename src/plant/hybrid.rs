//! The hybrid taut/slack analytic plant (docs/model.md 2.11): the paper's 8-DOF model while the
//! cable pulls, a free rigid body and a free point mass while it is slack, the same RK4 in
//! both, and an inelastic jerk when the cable comes taut again.
//!
//! - **Taut → slack** when the cable force would push: `n·F_t` (negative when taut) reaches 0.
//!   The instant is located within the step by bisection on the RK4 sub-step from the step's
//!   start (the tension of the taut model at the state a sub-step of `τ` reaches).
//! - **Slack**: `m_q ξ̈_q = R_b^i e3 F_l + f_q + m_q g e3`, `I ω̇ + ω × I ω = τ_b + τ_q`,
//!   `m_p ξ̈_p = f_p + m_p g e3`; the state is `(ξ_q, η, ξ̇_q, η̇, ξ_p, ξ̇_p)`.
//! - **Slack → taut** when the hook-load distance reaches `l` while they separate, located by
//!   bisection on the slack sub-step. The jerk is an impulse `j` along the cable that brings the
//!   radial relative velocity `v_r = n·(ξ̇_p − ξ̇_hook)` to zero: `j = m_eff v_r` with
//!   `1/m_eff = 1/m_p + 1/m_q + (r × n)ᵀ I_w⁻¹ (r × n)`, `r = R_b^i L`, `I_w = R I Rᵀ` (the
//!   UAV's rotational effective mass through the offset hook). The load gets `−j n`, the UAV
//!   `+j n` at the hook, so linear and angular momentum of the pair are conserved; the energy
//!   lost is `½ m_eff v_r²`, reported by [`HybridPlant::jerk_losses`].
//!
//! In slack the reported swing angles are the direction of hook → load and their rates the
//! direction's, and [`Plant::cable`] gives the mode and the distance.

mod elastic;
mod surface;

pub use surface::{OnSurface, BOUNCE_MIN_SPEED_M_S};

use nalgebra::{Matrix3, Vector2, Vector3};

use super::analytic::rk4;
use super::{CableReport, EnergyBalance, FormReport, Plant, PlantError, PlantInput};
use crate::contact::{ContactReport, LoadContact, Support, Terrain};
use crate::model::kinematics::{
    body_to_inertial, cable_direction, euler_rate_matrix, euler_rate_matrix_dot,
    swing_from_direction, swing_jacobian,
};
use crate::model::{self, Energy, Kinematics, ModelAt, Params, State, Vector8};
use surface::{After, Impulses, SurfaceEvent};
use uosl_controllers::kinematics::euler_rates_from_body_rates;

/// Most mode changes within one step (a cable that jerks taut and at once goes slack again
/// changes twice); beyond it the step ends in the mode it is in.
const MAX_EVENTS_PER_STEP: usize = 8;
/// Most mode changes within one step with contact: a touchdown, its cable jerk, a slip and a
/// stop can all fall in one step.
const MAX_EVENTS_PER_STEP_WITH_CONTACT: usize = 16;
/// How far into a surface a load's bottom is when its touchdown is located [m].
const TOUCHDOWN_DEPTH_M: f64 = 1e-9;
/// Bisection steps of an event time: `dt · 2⁻⁴⁸`, far below any physical time.
const BISECTIONS: usize = 48;

/// The state of the free bodies while the cable is slack.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Free {
    /// UAV `(ξ_q, η)` [m, rad] (the first six of `q`).
    pub uav_q: [f64; 6],
    /// UAV `(ξ̇_q, η̇)` [m/s, rad/s] (the first six of `q̇`).
    pub uav_qdot: [f64; 6],
    /// Load position [m], NED.
    pub load: Vector3<f64>,
    /// Load velocity [m/s], NED.
    pub load_velocity: Vector3<f64>,
}

/// The cable's mode (plain data, no heap: copied once per step without allocating).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // one per plant
enum Mode {
    /// The 8-DOF model, with its input-independent terms at the state.
    Taut(State, ModelAt),
    /// Free bodies.
    Slack(Free),
    /// The load on a surface (`surface`), the cable taut or slack.
    Surface(OnSurface),
    /// Free bodies on an elastic cable (`elastic`; docs/model_form.md 2).
    Elastic(Free),
}

/// One finished jerk: when, the impulse and the energy it took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jerk {
    /// Time [s].
    pub time: f64,
    /// Impulse along the cable [N·s] (on the load, towards the hook).
    pub impulse: f64,
    /// Kinetic energy lost [J].
    pub energy_lost: f64,
}

/// The paper's model while the cable pulls, free bodies while it is slack.
#[derive(Clone, Debug)]
pub struct HybridPlant {
    /// Shared, so that a step's own handle on them (while it changes the plant) is a count,
    /// not a copy.
    params: std::sync::Arc<Params>,
    mode: Mode,
    input_work: f64,
    tension: Vector3<f64>,
    time: f64,
    steps: u64,
    jerks: Vec<Jerk>,
    slack_since: Vec<(f64, Option<f64>)>,
    /// The surfaces, when the plant has contact ([`HybridPlant::with_contact`]).
    terrain: Option<Terrain>,
    /// The load's contact after the last step.
    contact: ContactReport,
}

impl Free {
    /// `(ξ_q, η, ξ̇_q, η̇)`.
    pub fn uav_state(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let q = &self.uav_q;
        let v = &self.uav_qdot;
        (
            Vector3::new(q[0], q[1], q[2]),
            Vector3::new(q[3], q[4], q[5]),
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        )
    }

    /// Hook position and velocity [m, m/s].
    pub fn hook(&self, p: &Params) -> (Vector3<f64>, Vector3<f64>) {
        let (x, eta, v, eta_dot) = self.uav_state();
        let r = body_to_inertial(&eta);
        let w = euler_rate_matrix(&eta) * eta_dot;
        let l = p.suspension_point;
        (x + r * l, v + r * w.cross(&l))
    }

    /// Hook-load distance [m].
    pub fn distance(&self, p: &Params) -> f64 {
        (self.load - self.hook(p).0).norm()
    }

    /// The state both plants report: the UAV's coordinates, and the direction of hook → load
    /// and its rates as the swing angles.
    pub(crate) fn reported(&self, p: &Params) -> State {
        let (h, hv) = self.hook(p);
        let d = self.load - h;
        let dist = d.norm().max(1e-12);
        let sigma = swing_from_direction(&d);
        let n_s = swing_jacobian(&sigma);
        let u = self.load_velocity - hv;
        let ca = sigma.x.cos();
        let sigma_dot = Vector2::new(
            n_s.column(0).dot(&u) / dist,
            n_s.column(1).dot(&u) / (dist * ca * ca),
        );
        let mut q = Vector8::zeros();
        let mut qd = Vector8::zeros();
        for i in 0..6 {
            q[i] = self.uav_q[i];
            qd[i] = self.uav_qdot[i];
        }
        q[6] = sigma.x;
        q[7] = sigma.y;
        qd[6] = sigma_dot.x;
        qd[7] = sigma_dot.y;
        State::new(q, qd)
    }

    /// Kinetic and potential energy [J].
    pub fn energy(&self, p: &Params) -> Energy {
        let (x, eta, v, eta_dot) = self.uav_state();
        let w = euler_rate_matrix(&eta) * eta_dot;
        Energy {
            kinetic: 0.5 * p.uav_mass * v.norm_squared()
                + 0.5 * w.dot(&p.uav_inertia.component_mul(&w))
                + 0.5 * p.load_mass * self.load_velocity.norm_squared(),
            potential: -p.gravity * (p.uav_mass * x.z + p.load_mass * self.load.z),
        }
    }
}

/// The free bodies of a taut state (the same positions and velocities).
fn free_of(s: &State, at: &ModelAt) -> Free {
    let mut uav_q = [0.0; 6];
    let mut uav_qdot = [0.0; 6];
    for i in 0..6 {
        uav_q[i] = s.q[i];
        uav_qdot[i] = s.qdot[i];
    }
    Free {
        uav_q,
        uav_qdot,
        load: at.load_position(),
        load_velocity: at.load_velocity(),
    }
}

/// The free bodies' derivative: `(q̇, q̈)` of the UAV's six coordinates, the load's velocity
/// and acceleration, and the input power.
pub(crate) type FreeDerivative = ([f64; 6], [f64; 6], Vector3<f64>, Vector3<f64>, f64);

/// Derivative of the free bodies and the input power.
pub(crate) fn free_derivative(p: &Params, f: &Free, input: &PlantInput) -> FreeDerivative {
    let (_, eta, v, eta_dot) = f.uav_state();
    let wrench = p.mixer().wrench(&input.rotor_thrusts);
    let r = body_to_inertial(&eta);
    let rv = euler_rate_matrix(&eta);
    let w = rv * eta_dot;
    let e = &input.external;
    let thrust = r.column(2) * wrench.collective;
    let accel = (thrust + e.uav_force) / p.uav_mass + Vector3::z() * p.gravity;
    let torque = wrench.torque + e.uav_torque;
    let i = p.uav_inertia;
    let w_dot = (torque - w.cross(&i.component_mul(&w))).component_div(&i);
    // η̈ = R_v⁻¹ (ω̇ − Ṙ_v η̇).
    let eta_dd = euler_rates_from_body_rates(
        &eta,
        &(w_dot - euler_rate_matrix_dot(&eta, &eta_dot) * eta_dot),
    );
    let load_accel = e.load_force / p.load_mass + Vector3::z() * p.gravity;
    let power =
        (thrust + e.uav_force).dot(&v) + torque.dot(&w) + e.load_force.dot(&f.load_velocity);
    (
        [v.x, v.y, v.z, eta_dot.x, eta_dot.y, eta_dot.z],
        [accel.x, accel.y, accel.z, eta_dd.x, eta_dd.y, eta_dd.z],
        f.load_velocity,
        load_accel,
        power,
    )
}

/// One RK4 step of `h` of the free bodies: the new state and the input work.
fn free_rk4(p: &Params, f0: &Free, input: &PlantInput, h: f64) -> (Free, f64) {
    rk4_free(f0, h, |f| free_derivative(p, f, input))
}

/// One RK4 step of `h` of bodies in the coordinates of [`Free`] with the derivative
/// `derivative`: the new state and the input work.
pub(crate) fn rk4_free(
    f0: &Free,
    h: f64,
    derivative: impl Fn(&Free) -> FreeDerivative,
) -> (Free, f64) {
    let add = |f: &Free, d: &FreeDerivative, k: f64| {
        let mut g = *f;
        for i in 0..6 {
            g.uav_q[i] += d.0[i] * k;
            g.uav_qdot[i] += d.1[i] * k;
        }
        g.load += d.2 * k;
        g.load_velocity += d.3 * k;
        g
    };
    let k1 = derivative(f0);
    let k2 = derivative(&add(f0, &k1, 0.5 * h));
    let k3 = derivative(&add(f0, &k2, 0.5 * h));
    let k4 = derivative(&add(f0, &k3, h));
    let mut f = *f0;
    let h6 = h / 6.0;
    for i in 0..6 {
        f.uav_q[i] += (k1.0[i] + 2.0 * (k2.0[i] + k3.0[i]) + k4.0[i]) * h6;
        f.uav_qdot[i] += (k1.1[i] + 2.0 * (k2.1[i] + k3.1[i]) + k4.1[i]) * h6;
    }
    f.load += (k1.2 + (k2.2 + k3.2) * 2.0 + k4.2) * h6;
    f.load_velocity += (k1.3 + (k2.3 + k3.3) * 2.0 + k4.3) * h6;
    (f, (k1.4 + 2.0 * (k2.4 + k3.4) + k4.4) * h6)
}

/// The taut model's scalar tension `n·F_t` [N] at `s` under `input` (negative when taut).
fn tension_at(p: &Params, s: &State, input: &PlantInput) -> Result<f64, model::ModelError> {
    let wrench = p.mixer().wrench(&input.rotor_thrusts);
    let qdd = ModelAt::new(p, s).accelerations(p, s, &wrench, &input.external)?;
    let k = Kinematics::new(p, s);
    let ft = model::tension(p, &k, &qdd, &input.external);
    Ok(cable_direction(&s.swing_angles()).dot(&ft))
}

/// The inelastic jerk of a free pair whose distance is `l` (module doc): the taut state after
/// it, the impulse [N·s] and the energy lost [J]. `None` when they are not separating.
pub fn jerk(p: &Params, f: &Free) -> Option<(State, f64, f64)> {
    let (x, eta, v, eta_dot) = f.uav_state();
    let r_b = body_to_inertial(&eta);
    let rv = euler_rate_matrix(&eta);
    let w_body = rv * eta_dot;
    let r = r_b * p.suspension_point;
    let hook = x + r;
    let n = (f.load - hook).normalize();
    let w_world = r_b * w_body;
    let hook_v = v + w_world.cross(&r);
    let v_rel = n.dot(&(f.load_velocity - hook_v));
    if v_rel <= 0.0 {
        return None;
    }
    let i_world_inv =
        r_b * Matrix3::from_diagonal(&p.uav_inertia.map(|x| 1.0 / x)) * r_b.transpose();
    let rn = r.cross(&n);
    let inv_m = 1.0 / p.load_mass + 1.0 / p.uav_mass + rn.dot(&(i_world_inv * rn));
    let m_eff = 1.0 / inv_m;
    let j = m_eff * v_rel;
    let load_v = f.load_velocity - n * (j / p.load_mass);
    let uav_v = v + n * (j / p.uav_mass);
    let w_world = w_world + i_world_inv * rn * j;
    let eta_dot = euler_rates_from_body_rates(&eta, &(r_b.transpose() * w_world));
    // The taut coordinates: σ from the direction, σ̇ from the (now tangential) relative velocity.
    let sigma = swing_from_direction(&n);
    let n_s = swing_jacobian(&sigma);
    let u = load_v - (uav_v + w_world.cross(&r));
    let l = p.cable_length;
    let ca = sigma.x.cos();
    let sigma_dot = Vector2::new(
        n_s.column(0).dot(&u) / l,
        n_s.column(1).dot(&u) / (l * ca * ca),
    );
    let mut q = Vector8::zeros();
    let mut qd = Vector8::zeros();
    for k in 0..3 {
        q[k] = x[k];
        q[3 + k] = eta[k];
        qd[k] = uav_v[k];
        qd[3 + k] = eta_dot[k];
    }
    q[6] = sigma.x;
    q[7] = sigma.y;
    qd[6] = sigma_dot.x;
    qd[7] = sigma_dot.y;
    Some((State::new(q, qd), j, 0.5 * m_eff * v_rel * v_rel))
}

/// Bisection for the first `τ ∈ (0, h]` where `f(τ) ≥ 0`, given `f(0) < 0 ≤ f(h)`.
fn locate(h: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, h);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if f(mid) >= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

impl HybridPlant {
    /// A plant at `initial`, taut (a cable that pushes at t = 0 goes slack in the first step).
    pub fn new(params: Params, initial: State) -> Self {
        let here = ModelAt::new(&params, &initial);
        let mode = if params.form.cable.stiffness.is_some() {
            // An elastic cable starts at its static stretch along the swing direction.
            let f = free_of(&initial, &here);
            let length = params.cable_length + params.static_stretch();
            Mode::Elastic(elastic::at_length(&params, &f, length))
        } else {
            Mode::Taut(initial, here)
        };
        Self {
            params: std::sync::Arc::new(params),
            mode,
            input_work: 0.0,
            tension: Vector3::zeros(),
            time: 0.0,
            steps: 0,
            jerks: Vec::new(),
            slack_since: Vec::new(),
            terrain: None,
            contact: ContactReport::default(),
        }
    }

    /// Adds the load's contact with the surfaces of `terrain` (docs/contact.md 4): the load rests,
    /// slides and bounces on the ground and on the obstacles' tops. The UAV's own contact is not
    /// modelled: a step that takes its gear into a surface fails with a named error, as does one
    /// that takes the load into an obstacle's side.
    pub fn with_contact(mut self, terrain: Terrain) -> Self {
        if !terrain.is_empty() {
            self.terrain = Some(terrain);
            self.contact = self.contact_now(0.0);
        }
        self
    }

    /// Puts the load's centre at `position` [m], NED, at rest, instead of at the cable's end:
    /// on a surface (with contact) when its bottom is there, else in the air; the cable taut if
    /// the load is at its length, slack if closer.
    pub fn with_load_at(mut self, position: Vector3<f64>) -> Self {
        let p = &self.params;
        let mut free = match &self.mode {
            Mode::Taut(s, at) => free_of(s, at),
            Mode::Slack(f) | Mode::Elastic(f) => *f,
            Mode::Surface(o) => o.free,
        };
        free.load = position;
        free.load_velocity = Vector3::zeros();
        let half = p.shapes.load.half_height();
        let support = self
            .terrain
            .as_ref()
            .and_then(|t| t.resting_on(&position, half));
        self.mode = match support {
            Some(s) => {
                free.load.z = s.height - half;
                Mode::Surface(surface::resting(p, free, s))
            }
            None if free.distance(p) >= p.cable_length * (1.0 - 1e-9) => {
                let st = free.reported(p);
                let at = ModelAt::new(p, &st);
                Mode::Taut(st, at)
            }
            None => Mode::Slack(free),
        };
        let slack = match &self.mode {
            Mode::Taut(..) | Mode::Elastic(_) => false,
            Mode::Slack(_) => true,
            Mode::Surface(o) => !o.taut,
        };
        if slack {
            self.slack_since.push((0.0, None));
        }
        self.tension = Vector3::zeros();
        self.contact = self.contact_now(0.0);
        self
    }

    /// The contact report of the current mode, with the mean normal force of the last step [N].
    /// A load that touched a surface during the step and left it again (a bounce) counts as on
    /// it, resting or sliding by its horizontal speed, as rapier's contact over a step does.
    fn contact_now(&self, normal_force: f64) -> ContactReport {
        let (_, v) = self.load_motion();
        let by_speed = if v.xy().norm() > crate::contact::SLIDE_SPEED_M_S {
            LoadContact::Sliding
        } else {
            LoadContact::Resting
        };
        ContactReport {
            state: match &self.mode {
                Mode::Surface(o) if o.sliding => LoadContact::Sliding,
                Mode::Surface(_) => LoadContact::Resting,
                _ if normal_force > 0.0 => by_speed,
                _ => LoadContact::Airborne,
            },
            normal_force,
            penetration: 0.0,
        }
    }

    /// The surface under the load now, where its bottom would land (contact only).
    fn support_under(&self, load: &Vector3<f64>) -> Option<Support> {
        let half = self.params.shapes.load.half_height();
        self.terrain
            .as_ref()
            .and_then(|t| t.support_below(load, load.z + half, 1e-6))
    }

    /// The mode after an impact or a jerk on a surface, with its bookkeeping at `time`.
    fn enter(&mut self, after: After, imp: Impulses, time: f64) {
        if let Some((impulse, energy_lost)) = imp.jerk {
            self.jerks.push(Jerk {
                time,
                impulse,
                energy_lost,
            });
        }
        let was_slack = matches!(self.mode, Mode::Slack(_) | Mode::Elastic(_))
            || matches!(self.mode, Mode::Surface(o) if !o.taut);
        let now_slack = match &after {
            After::Surface(o) => !o.taut,
            After::Slack(_) => true,
            After::Taut(_) => false,
        };
        if was_slack && !now_slack {
            if let Some(last) = self.slack_since.last_mut() {
                last.1.get_or_insert(time);
            }
        } else if !was_slack && now_slack {
            self.slack_since.push((time, None));
        }
        self.mode = match after {
            After::Surface(o) => Mode::Surface(o),
            After::Slack(f) => Mode::Slack(f),
            After::Taut(s) => {
                let at = ModelAt::new(&self.params, &s);
                Mode::Taut(s, at)
            }
        };
    }

    /// Leaves the surface mode `o` by `event` at `time`.
    fn surface_transition(
        &mut self,
        o: &OnSurface,
        event: SurfaceEvent,
        input: &PlantInput,
        time: f64,
        ground: &mut Vector3<f64>,
    ) {
        let p = self.params.clone();
        match event {
            SurfaceEvent::Slack => {
                self.mode = Mode::Surface(OnSurface { taut: false, ..*o });
                self.slack_since.push((time, None));
            }
            SurfaceEvent::Taut => {
                let (after, imp) = surface::surface_jerk(&p, &o.free, o.support);
                *ground += imp.ground;
                self.enter(after, imp, time);
            }
            SurfaceEvent::LiftOff | SurfaceEvent::Edge => {
                let after = surface::leave(&p, o);
                self.enter(after, Impulses::default(), time);
            }
            SurfaceEvent::Slip => {
                let t = surface::surface_terms(&p, o, input);
                let n = t.demand.norm();
                let slide = if n > 0.0 { t.demand / n } else { Vector3::x() };
                self.mode = Mode::Surface(OnSurface {
                    sliding: true,
                    slide,
                    ..*o
                });
            }
            SurfaceEvent::Stop => {
                let mut free = o.free;
                free.load_velocity = Vector3::zeros();
                self.mode = Mode::Surface(OnSurface {
                    free,
                    sliding: false,
                    slide: Vector3::zeros(),
                    ..*o
                });
            }
        }
    }

    /// The checks of a step's end that only contact has: the load not in an obstacle's side, the
    /// UAV's gear not in a surface (the analytic plant does not model the UAV's contact).
    fn check_contact(&self, time: f64) -> Result<(), PlantError> {
        let Some(t) = &self.terrain else {
            return Ok(());
        };
        let out = |reason: String| PlantError::OutOfDomain {
            plant: "analytic",
            time,
            reason,
        };
        let p = &self.params;
        let (load, _) = self.load_motion();
        if let Some(i) = t.side_overlap(&load, p.shapes.load.half_height()) {
            return Err(out(format!(
                "the load struck the side of obstacles[{i}]: the analytic plant models the \
                 obstacles' tops only (docs/contact.md 4); run it on rapier"
            )));
        }
        let s = self.state();
        let r = crate::model::kinematics::body_to_inertial(&s.attitude());
        let x = s.uav_position();
        for (at, radius) in p.shapes.gear.world_points(&r, &x) {
            if let Some(sup) = t.support_below(&at, f64::NEG_INFINITY, 0.0) {
                if at.z + radius > sup.height {
                    return Err(out(format!(
                        "the UAV's landing gear reached the surface at z = {} m: the analytic \
                         plant does not model the UAV's own contact (its landing; \
                         docs/contact.md 4); run it on rapier",
                        sup.height
                    )));
                }
            }
        }
        Ok(())
    }

    /// Every jerk so far.
    pub fn jerk_losses(&self) -> &[Jerk] {
        &self.jerks
    }

    /// Slack intervals so far: `(start, end)` [s], `end = None` while slack.
    pub fn slack_intervals(&self) -> &[(f64, Option<f64>)] {
        &self.slack_since
    }

    fn load_motion(&self) -> (Vector3<f64>, Vector3<f64>) {
        match &self.mode {
            Mode::Taut(_, at) => (at.load_position(), at.load_velocity()),
            Mode::Slack(f) | Mode::Elastic(f) => (f.load, f.load_velocity),
            Mode::Surface(o) => (o.free.load, o.free.load_velocity),
        }
    }
}

impl Plant for HybridPlant {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn state(&self) -> State {
        match &self.mode {
            Mode::Taut(s, _) => *s,
            Mode::Slack(f) | Mode::Elastic(f) => f.reported(&self.params),
            Mode::Surface(o) => o.free.reported(&self.params),
        }
    }

    fn step(&mut self, input: &PlantInput, dt: f64) -> Result<(), PlantError> {
        let plant = "analytic";
        let time = self.time;
        if !input.is_finite() {
            return Err(PlantError::InputNotFinite { plant, time });
        }
        let diverged = |_| PlantError::Diverged { plant, time };
        let p = self.params.clone();
        let previous = self.state();
        let (load0, v_load0) = self.load_motion();
        // The surface the load would land on this step (contact only), and its depth there.
        let support = self.support_under(&load0);
        let half = p.shapes.load.half_height();
        // A touchdown is a crossing of 1 nm into the surface: a load that has just left it (its
        // 8-DOF state's load position rebuilt from the swing angles) may sit a round-off below.
        let depth = |load: &Vector3<f64>| match support {
            Some(s) => load.z + half - s.height - TOUCHDOWN_DEPTH_M,
            None => f64::NEG_INFINITY,
        };
        let max_events = if self.terrain.is_some() {
            MAX_EVENTS_PER_STEP_WITH_CONTACT
        } else {
            MAX_EVENTS_PER_STEP
        };
        // The surfaces' impulse on the load over the step [N s].
        let mut ground = Vector3::zeros();
        let mut left = dt;
        let mut events = 0;
        while left > 0.0 {
            let now = time + (dt - left);
            match self.mode.clone() {
                Mode::Taut(s0, here) => {
                    // Pushes from the start: the cable goes slack at once.
                    let t0 = tension_at(&p, &s0, input).map_err(diverged)?;
                    if t0 >= 0.0 && events < max_events {
                        self.mode = Mode::Slack(free_of(&s0, &here));
                        self.slack_since.push((now, None));
                        events += 1;
                        continue;
                    }
                    let (s1, at1, w) = rk4(&p, &s0, &here, input, left, true).map_err(diverged)?;
                    let t1 = tension_at(&p, &s1, input).map_err(diverged)?;
                    let d1 = depth(&at1.load_position());
                    if (t1 < 0.0 && d1 < 0.0) || events >= max_events {
                        self.input_work += w;
                        self.mode = Mode::Taut(s1, at1);
                        left = 0.0;
                        continue;
                    }
                    let tau = locate(left, |h| {
                        rk4(&p, &s0, &here, input, h, true)
                            .ok()
                            .and_then(|(s, at, _)| {
                                let t = tension_at(&p, &s, input).ok()?;
                                Some(t.max(depth(&at.load_position())))
                            })
                            .unwrap_or(f64::INFINITY)
                    });
                    let (s, at, w) = rk4(&p, &s0, &here, input, tau, true).map_err(diverged)?;
                    self.input_work += w;
                    left -= tau;
                    events += 1;
                    let t = tension_at(&p, &s, input).map_err(diverged)?;
                    match support {
                        Some(sup) if t < 0.0 => {
                            let f = free_of(&s, &at);
                            let (after, imp) = surface::touchdown(&p, &f, sup, half, true);
                            ground += imp.ground;
                            self.enter(after, imp, now + tau);
                        }
                        _ => {
                            self.mode = Mode::Slack(free_of(&s, &at));
                            self.slack_since.push((now + tau, None));
                        }
                    }
                }
                Mode::Slack(f0) => {
                    let l = p.cable_length;
                    let (f1, w) = free_rk4(&p, &f0, input, left);
                    if (f1.distance(&p) < l && depth(&f1.load) < 0.0) || events >= max_events {
                        self.input_work += w;
                        self.mode = Mode::Slack(f1);
                        left = 0.0;
                        continue;
                    }
                    let tau = locate(left, |h| {
                        let f = free_rk4(&p, &f0, input, h).0;
                        (f.distance(&p) - l).max(depth(&f.load))
                    });
                    let (f, w) = free_rk4(&p, &f0, input, tau);
                    self.input_work += w;
                    left -= tau;
                    events += 1;
                    let t_event = now + tau;
                    if let Some(sup) = support.filter(|_| f.distance(&p) < l) {
                        let (after, imp) = surface::touchdown(&p, &f, sup, half, false);
                        ground += imp.ground;
                        self.enter(after, imp, t_event);
                        continue;
                    }
                    match jerk(&p, &f) {
                        Some((s, impulse, energy_lost)) => {
                            self.jerks.push(Jerk {
                                time: t_event,
                                impulse,
                                energy_lost,
                            });
                            if let Some(last) = self.slack_since.last_mut() {
                                last.1 = Some(t_event);
                            }
                            let at = ModelAt::new(&p, &s);
                            self.mode = Mode::Taut(s, at);
                        }
                        None => self.mode = Mode::Slack(f),
                    }
                }
                Mode::Elastic(f0) => {
                    let (f1, w) = elastic::step(&p, &f0, input, left);
                    self.input_work += w;
                    self.mode = Mode::Elastic(f1);
                    left = 0.0;
                }
                Mode::Surface(mut o0) => {
                    // A slide's direction is its velocity's at the start of each stretch.
                    let vh = Vector3::new(o0.free.load_velocity.x, o0.free.load_velocity.y, 0.0);
                    if o0.sliding && vh.norm() > 0.0 {
                        o0.slide = vh.normalize();
                    }
                    let terrain = self.terrain.clone().unwrap_or_default();
                    let event = |o: &OnSurface, at_start: bool| {
                        surface::surface_event(&p, o, input, &terrain, at_start)
                    };
                    let (e0, g0) = event(&o0, true);
                    if g0 >= 0.0 && events < max_events {
                        events += 1;
                        self.surface_transition(&o0, e0, input, now, &mut ground);
                        continue;
                    }
                    let terms0 = surface::surface_terms(&p, &o0, input);
                    let (f1, w) = surface::surface_rk4(&p, &o0, input, left);
                    let o1 = OnSurface { free: f1, ..o0 };
                    let located = event(&o1, false).1 >= 0.0 && events < max_events;
                    let h = if located {
                        locate(left, |h| {
                            let f = surface::surface_rk4(&p, &o0, input, h).0;
                            event(&OnSurface { free: f, ..o0 }, false).1
                        })
                    } else {
                        left
                    };
                    let (o, w) = if h == left {
                        (o1, w)
                    } else {
                        let (f, w) = surface::surface_rk4(&p, &o0, input, h);
                        (OnSurface { free: f, ..o0 }, w)
                    };
                    let terms = surface::surface_terms(&p, &o, input);
                    ground += (terms0.ground_force(&o0) + terms.ground_force(&o)) * (0.5 * h);
                    self.input_work += w;
                    self.mode = Mode::Surface(o);
                    left -= h;
                    if located {
                        events += 1;
                        let (e, _) = event(&o, false);
                        self.surface_transition(&o, e, input, now + h, &mut ground);
                    }
                }
            }
        }
        let (_, v_load1) = self.load_motion();
        // Mean cable force over the step, by the load's momentum balance (as the other plants),
        // less what the surfaces did.
        self.tension = (v_load1 - v_load0) * (p.load_mass / dt)
            - Vector3::z() * (p.load_mass * p.gravity)
            - input.external.load_force;
        if self.terrain.is_some() {
            self.tension -= ground / dt;
            self.contact = self.contact_now((-ground.z / dt).max(0.0));
        }
        self.steps += 1;
        self.time = self.steps as f64 * dt;
        let state = self.state();
        super::check_domain(
            plant,
            self.time,
            &state,
            &previous,
            dt,
            &v_load1,
            self.input_work,
            None,
        )?;
        self.check_contact(self.time)
    }

    fn cable_tension(&self) -> Vector3<f64> {
        self.tension
    }

    fn load_position(&self) -> Vector3<f64> {
        self.load_motion().0
    }

    fn load_velocity(&self) -> Vector3<f64> {
        self.load_motion().1
    }

    fn energy_balance(&self) -> EnergyBalance {
        let energy = match &self.mode {
            Mode::Taut(s, _) => model::energy(&self.params, &Kinematics::new(&self.params, s), s),
            Mode::Slack(f) => f.energy(&self.params),
            Mode::Surface(o) => o.free.energy(&self.params),
            Mode::Elastic(f) => {
                let mut e = f.energy(&self.params);
                e.potential += elastic::spring_energy(&self.params, f);
                e
            }
        };
        EnergyBalance {
            energy,
            input_work: self.input_work,
        }
    }

    fn cable(&self) -> Option<CableReport> {
        Some(match &self.mode {
            Mode::Taut(..) => CableReport {
                taut: true,
                distance: self.params.cable_length,
            },
            Mode::Slack(f) => CableReport {
                taut: false,
                distance: f.distance(&self.params),
            },
            Mode::Surface(o) => CableReport {
                taut: o.taut,
                distance: o.free.distance(&self.params),
            },
            Mode::Elastic(f) => CableReport {
                taut: elastic::stretch(&self.params, f).0 > 0.0,
                distance: f.distance(&self.params),
            },
        })
    }

    fn contact(&self) -> Option<ContactReport> {
        self.terrain.as_ref().map(|_| self.contact)
    }

    fn form(&self) -> Option<FormReport> {
        match &self.mode {
            Mode::Elastic(f) => Some(FormReport::new(
                None,
                None,
                elastic::stretch(&self.params, f).0,
                f.load,
            )),
            _ => None,
        }
    }
}
