//! The rapier plant: the same system built independently from rigid bodies and a joint
//! (docs/rapier.md 1). The UAV is one dynamic body; the load is a second, point-like body; the
//! cable is an impulse `SphericalJoint` (a rigid link, the paper's model) or a `RopeJoint`
//! (may go slack). Nothing of the analytic model is used while stepping: only the initial
//! tension at t = 0, before any step exists to measure it, comes from the model.

use nalgebra::{Matrix3, Vector2, Vector3};
use rapier3d_f64::math::{Matrix as DMat3, Pose, Rotation as DQuat, Vector as DVec3};
use rapier3d_f64::prelude::{
    ImpulseJointHandle, MassProperties, PhysicsWorld, RevoluteJointBuilder, RigidBody,
    RigidBodyBuilder, RigidBodyHandle, RigidBodySet, RopeJointBuilder, SphericalJointBuilder,
};
use serde::{Deserialize, Serialize};

mod contact;
mod form;
mod team;

pub use team::RapierTeamPlant;

use super::{CableReport, EnergyBalance, FormReport, Plant, PlantError, PlantInput};
use crate::contact::{ContactReport, Terrain};
use crate::model::kinematics::{euler_from_rotation, swing_from_direction};
use crate::model::{self, Energy, Kinematics, Params, State, Vector8};
use uosl_controllers::kinematics::{euler_rates_from_body_rates, swing_jacobian, wrap_angle};
use uosl_controllers::ROTOR_YAW_SIGN;

/// A rope counts as taut while it pulls the load with more than this fraction of the load's
/// weight (its impulse over the last engine step, from the load's momentum balance in the
/// engine's own velocities): far above the balance's round-off (~1e-12 of the weight), far
/// below any pull that moves the load. The rope's force,
/// not its length, decides: a rope whose tension fades to zero by itself parts from its limit
/// only as t³, so a distance band (0.1 mm) held it "taut" some 26 ms after it had stopped
/// pulling.
pub const ROPE_TAUT_PULL: f64 = 1e-6;

/// How the cable is modelled in rapier.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CableKind {
    /// Impulse spherical joint anchored `l` from the load's centre: a rigid link (the paper's model).
    #[default]
    Spherical,
    /// Rope joint (maximum distance `l`): taut like a link, but may go slack.
    Rope,
}

/// Solver settings of the rapier world, exposed so users can trade speed for accuracy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RapierOptions {
    /// Cable joint kind.
    pub cable: CableKind,
    /// `IntegrationParameters::num_solver_iterations`: rapier's substeps per step.
    pub substeps: usize,
    /// `num_internal_stabilization_iterations` (position-error correction passes per substep).
    pub stabilization_iterations: usize,
    /// `num_internal_pgs_iterations` (velocity iterations per substep).
    pub pgs_iterations: usize,
    /// Apply rotor forces along the attitude predicted at mid-step instead of the attitude at
    /// the start of the step. Rapier holds user forces fixed in world axes over a step; the
    /// thrust direction then lags the body by dt/2, a first-order error in dt.
    pub midpoint_forces: bool,
    /// Treat rapier's symplectic Euler as the leapfrog scheme it is conjugate to: start the
    /// bodies from the velocity half a substep back, `v(−h/2) = v(0) − a(0) h/2`, and report
    /// velocities moved forward by half a substep, `v(t) = u + a h/2`. Positions then converge
    /// at second order in dt instead of first (free fall: the ½·g·t·h offset disappears).
    /// Nothing inside the engine changes.
    pub staggered_velocities: bool,
    /// Pre-scale the UAV's user torque so the engine's step-start world inertia acts like the
    /// mid-step one (see `apply_forces`).
    pub midpoint_inertia: bool,
    /// rapier steps per plant step: the engine runs at `dt / engine_steps`. rapier builds its
    /// constraints with the world inertia at the start of each engine step, an error of first
    /// order in the engine step that substeps do not remove; this does.
    pub engine_steps: usize,
    /// Segments of a cable with mass (docs/model_form.md 3): `None` takes
    /// [`DEFAULT_CABLE_SEGMENTS`]; a massless cable has none.
    pub cable_segments: Option<usize>,
}

/// Segments of a cable with mass when the scenario does not say.
pub const DEFAULT_CABLE_SEGMENTS: usize = 8;
/// Most segments of a cable: the step's cost grows linearly with them, about 1.3 µs a segment,
/// and at 16 the first swing frequency's discretisation error is already below rapier's own
/// (docs/model_form.md 3 has the measurements); the trajectory has three columns for each.
pub const MAX_CABLE_SEGMENTS: usize = 32;

/// The lightest bead of an inextensible cable with mass, as a fraction of the UAV's mass, at
/// 4 substeps: rapier's impulse solver does not converge on a chain of lighter beads between a
/// heavy UAV and load (measured: docs/model_form.md 3). More substeps lower it in proportion.
pub const MIN_BEAD_MASS_RATIO: f64 = 1e-4;

/// The lightest bead [kg] of an inextensible cable with mass on a UAV of `uav_mass` [kg] at
/// `substeps` substeps (see [`MIN_BEAD_MASS_RATIO`]).
pub fn min_bead_mass(uav_mass: f64, substeps: usize) -> f64 {
    MIN_BEAD_MASS_RATIO * uav_mass * 4.0 / substeps.max(1) as f64
}

impl Default for RapierOptions {
    fn default() -> Self {
        Self {
            cable: CableKind::Spherical,
            substeps: 4,
            stabilization_iterations: 0,
            pgs_iterations: 1,
            midpoint_forces: true,
            staggered_velocities: true,
            midpoint_inertia: false,
            engine_steps: 1,
            cable_segments: None,
        }
    }
}

/// A UAV and its slung load as rapier rigid bodies.
pub struct RapierPlant {
    params: Params,
    options: RapierOptions,
    /// The plant's own world, boxed: 7 kB that a plant stepping through the thread's world
    /// does not touch, kept out of the plant's own few cache lines.
    world: Box<PhysicsWorld>,
    /// The length of the engine steps of the current plant step [s] (what the own world's
    /// `integration_parameters.dt` is set to before it steps).
    engine_dt: f64,
    uav: RigidBodyHandle,
    load: RigidBodyHandle,
    cable: ImpulseJointHandle,
    /// Last reported yaw [rad], for unwrapping ψ so it is continuous like the model's.
    last_yaw: f64,
    /// The state read back from the bodies after the last change of the world (construction,
    /// a step): what [`Plant::state`] returns, read once per step.
    reported: State,
    tension: Vector3<f64>,
    /// The cable's pull on the load along the rope, towards the hook, over the last engine
    /// step [N]: its impulse in that step (the load's raw momentum change less gravity and the
    /// external force) over the step's length. What decides a rope taut or slack.
    rope_pull: f64,
    input_work: f64,
    steps: u64,
    time: f64,
    /// Raw rapier velocities before the last step, and that step's length.
    previous: Option<(BodyVelocities, f64)>,
    /// While the load is not yet hung: the time it will be [s].
    attach_at: Option<f64>,
    /// How the world was built, and whether its steps may go through the thread's shared
    /// world (see [`RapierPlant::with_engine_per_thread`]).
    engine: EngineUse,
    /// The two bodies (UAV, load) while the plant steps through the thread's world: their
    /// state is kept here, next to the plant's other numbers, and the own world's bodies are
    /// left as they were until the own world is needed again ([`RapierPlant::own_world`]).
    /// `None`: the own world's bodies are the plant's.
    held: Option<[RigidBody; 2]>,
    /// A step begun and not yet finished (see [`RapierPlant::begin_step`]).
    in_step: Option<StepInProgress>,
    /// The colliders, when the plant has contact ([`RapierPlant::with_contact`]).
    colliders: Option<contact::Colliders>,
    /// The rigid load's and the cable's bodies and joints beyond the paper's model
    /// (docs/model_form.md 3), when the vehicle has them. Boxed: one word in the plant, whose
    /// hot numbers stay together (docs/rapier.md 5).
    form: Option<Box<form::FormBodies>>,
    /// rapier set a body aside in an own-world step (a divergence; see `own_world_step`).
    quarantined: bool,
}

/// What builds a rapier world of this plant, and whether it may step in a shared world.
#[derive(Clone, Debug)]
struct EngineUse {
    /// Step through the thread's shared world.
    per_thread: bool,
    /// The worlds' solver warm-starts joints (`IntegrationParameters::warmstart_joints`, as
    /// built): then the joint's impulses are motion too.
    warmstart_joints: bool,
    /// Built as [`RapierPlant::new`] builds it and never changed in structure since (no roll
    /// bench, no load hung later): only such a world has a twin built from its recipe.
    plain: bool,
    /// The own world has stepped (see `RapierPlant::engine_step`).
    primed: bool,
    /// The state the world was built at (with the plant's parameters and options).
    initial: State,
    /// Identifies worlds of the same structure: the bits of every number the construction
    /// reads that is not motion (see [`engine_key`]).
    key: EngineKey,
}

/// The bits of the numbers that make a world's structure (see [`engine_key`]).
type EngineKey = [u64; 18];

/// The structure of the world [`build_world`] makes of `params`, `options` and the cable's
/// anchor on the load: masses, inertias, gravity, hook, cable, solver counts. Two worlds with
/// equal keys differ only in motion.
fn engine_key(params: &Params, options: &RapierOptions, load_anchor: &Vector3<f64>) -> EngineKey {
    let p = params;
    let f = [
        p.gravity,
        p.uav_mass,
        p.uav_inertia.x,
        p.uav_inertia.y,
        p.uav_inertia.z,
        p.load_mass,
        p.load_inertia,
        p.suspension_point.x,
        p.suspension_point.y,
        p.suspension_point.z,
        p.cable_length,
        load_anchor.x,
        load_anchor.y,
        load_anchor.z,
    ];
    let mut key = [0u64; 18];
    for (k, v) in key.iter_mut().zip(f) {
        *k = v.to_bits();
    }
    key[14] = options.cable as u64;
    key[15] = options.substeps.max(1) as u64;
    key[16] = options.stabilization_iterations as u64;
    key[17] = options.pgs_iterations.max(1) as u64;
    key
}

/// A world of vehicles of one structure that a thread's plants step through, several at a time
/// (see [`step_engines_together`]).
struct GroupEngine {
    /// The structure of every vehicle in it.
    key: EngineKey,
    world: PhysicsWorld,
    /// Each vehicle's UAV, load and cable.
    slots: Vec<(RigidBodyHandle, RigidBodyHandle, ImpulseJointHandle)>,
}

/// Group worlds a thread keeps: a batch steps its plants in groups of one size, and its last
/// group may be smaller.
const GROUP_ENGINES_KEPT: usize = 4;

thread_local! {
    static GROUP_ENGINES: std::cell::RefCell<Vec<GroupEngine>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// A rapier world of the plant at `initial` and its handles.
struct BuiltWorld {
    world: PhysicsWorld,
    uav: RigidBodyHandle,
    load: RigidBodyHandle,
    cable: ImpulseJointHandle,
    /// The cable's anchor on the load, in the load's frame [m].
    load_anchor: Vector3<f64>,
    /// The load and cable beyond the paper's, when the vehicle has them.
    form: Option<Box<form::FormBodies>>,
}

/// Builds the world at `initial` (NED gravity, no colliders, nothing can sleep).
fn build_world(params: &Params, initial: &State, options: &RapierOptions) -> BuiltWorld {
    let mut world = empty_world(params, options);
    let (vehicle, form) = if params.form.is_paper() {
        (insert_vehicle(&mut world, params, initial, options), None)
    } else {
        let segments = options.cable_segments.unwrap_or(DEFAULT_CABLE_SEGMENTS);
        let (v, f) = form::insert(&mut world, params, initial, segments);
        (v, Some(Box::new(f)))
    };
    let Vehicle {
        uav,
        load,
        cable,
        load_anchor,
    } = vehicle;
    BuiltWorld {
        world,
        uav,
        load,
        cable,
        load_anchor,
        form,
    }
}

/// A world with the plant's gravity (NED) and solver counts, and no bodies.
fn empty_world(params: &Params, options: &RapierOptions) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = DVec3::new(0.0, 0.0, params.gravity);
    let ip = &mut world.integration_parameters;
    ip.num_solver_iterations = options.substeps.max(1);
    ip.num_internal_stabilization_iterations = options.stabilization_iterations;
    ip.num_internal_pgs_iterations = options.pgs_iterations.max(1);
    world
}

/// The handles of one UAV, its load and their cable in a world.
struct Vehicle {
    uav: RigidBodyHandle,
    load: RigidBodyHandle,
    cable: ImpulseJointHandle,
    /// The cable's anchor on the load, in the load's frame [m].
    load_anchor: Vector3<f64>,
}

/// The UAV's body at `initial` (`k` its kinematics): its mass and inertia, nothing can sleep.
fn uav_body(params: &Params, initial: &State, k: &Kinematics) -> RigidBody {
    let mut uav_body = RigidBodyBuilder::dynamic()
        .translation(to_glam(&initial.uav_position()))
        .linvel(to_glam(&initial.uav_velocity()))
        .angvel(to_glam(&(k.rotation * k.body_rate)))
        .additional_mass_properties(MassProperties::new(
            DVec3::ZERO,
            params.uav_mass,
            to_glam(&params.uav_inertia),
        ))
        .can_sleep(false)
        .linear_damping(0.0)
        .angular_damping(0.0)
        .build();
    uav_body.set_rotation(rotation_to_quat(&k.rotation), true);
    uav_body
}

/// Adds the UAV, the load and the cable at `initial` to `world` (nothing can sleep).
fn insert_vehicle(
    world: &mut PhysicsWorld,
    params: &Params,
    initial: &State,
    options: &RapierOptions,
) -> Vehicle {
    let k = Kinematics::new(params, initial);
    let uav_body = uav_body(params, initial, &k);

    // The load swings about the hook: its angular velocity is the cable's, n × ṅ.
    let n = k.cable_direction;
    let n_dot = k.swing_jacobian * initial.swing_rates();
    let load_body = RigidBodyBuilder::dynamic()
        .translation(to_glam(&k.load_position))
        .linvel(to_glam(&k.load_velocity))
        .angvel(to_glam(&n.cross(&n_dot)))
        .additional_mass_properties(MassProperties::new(
            DVec3::ZERO,
            params.load_mass,
            DVec3::splat(params.load_inertia),
        ))
        .can_sleep(false)
        .linear_damping(0.0)
        .angular_damping(0.0)
        .build();

    let uav = world.bodies.insert(uav_body);
    let load = world.bodies.insert(load_body);
    let hook_local = to_glam(&params.suspension_point);
    let (cable, load_anchor) = match options.cable {
        CableKind::Spherical => {
            // Anchor on the load at −l n (load frame = world frame at t = 0).
            let anchor = -n * params.cable_length;
            let joint = SphericalJointBuilder::new()
                .local_anchor1(hook_local)
                .local_anchor2(to_glam(&anchor))
                .contacts_enabled(false);
            (world.impulse_joints.insert(uav, load, joint, true), anchor)
        }
        CableKind::Rope => {
            let joint = RopeJointBuilder::new(params.cable_length)
                .local_anchor1(hook_local)
                .local_anchor2(DVec3::ZERO)
                .contacts_enabled(false);
            (
                world.impulse_joints.insert(uav, load, joint, true),
                Vector3::zeros(),
            )
        }
    };
    Vehicle {
        uav,
        load,
        cable,
        load_anchor,
    }
}

/// One engine step of each of `plants`, each with its own forces set and step length. Those
/// that step through a thread's world ([`RapierPlant::with_engine_per_thread`]) and agree in
/// structure and step length step together, in one world of the thread that holds a vehicle
/// for each: their motion is copied in, the world steps once, and the motion is copied back.
/// One rapier step of `n` vehicles costs much less than `n` steps of one, as the step's fixed
/// work is shared. The vehicles are islands that share no constraint, and a step reads nothing
/// of a body or joint but its motion and structure, so each plant's trajectory is bit for bit
/// its own world's however the plants are grouped (docs/rapier.md 5; `tests/plants.rs`). The
/// rest step their own worlds.
pub(crate) fn step_engines_together(plants: &mut [&mut RapierPlant]) {
    let mut rest = plants;
    while !rest.is_empty() {
        if !rest[0].shares_engine() {
            rest[0].own_world_step();
            rest[0].engine.primed = true;
            rest = &mut std::mem::take(&mut rest)[1..];
            continue;
        }
        // Gather the plants that can share the first one's world at the front.
        let (key, dt) = (rest[0].engine.key, rest[0].engine_dt.to_bits());
        let mut n = 1;
        // Warm-started joint impulses are copied by joint handle, which only a world of one
        // vehicle has in common with the plant's own.
        if !rest[0].engine.warmstart_joints {
            for i in 1..rest.len() {
                let p = &rest[i];
                if p.shares_engine()
                    && !p.engine.warmstart_joints
                    && p.engine.key == key
                    && p.engine_dt.to_bits() == dt
                {
                    rest.swap(n, i);
                    n += 1;
                }
            }
        }
        let (group, tail) = std::mem::take(&mut rest).split_at_mut(n);
        step_group(group);
        rest = tail;
    }
}

/// One plant step of each of `plants` with its input, as [`Plant::step`] takes each alone, but
/// with their engine steps together ([`step_engines_together`]): the same numbers, and each
/// result is that plant's. `inputs` has one input per plant.
pub fn step_together(
    plants: &mut [&mut RapierPlant],
    inputs: &[PlantInput],
    dt: f64,
) -> Vec<Result<(), PlantError>> {
    assert_eq!(plants.len(), inputs.len(), "one input per plant");
    let results: Vec<_> = plants
        .iter_mut()
        .zip(inputs)
        .map(|(p, input)| p.begin_step(input, dt))
        .collect();
    let mut pending: Vec<&mut RapierPlant> = plants
        .iter_mut()
        .zip(&results)
        .filter(|(_, r)| r.is_ok())
        .map(|(p, _)| &mut **p)
        .collect();
    step_engines_together(&mut pending);
    plants
        .iter_mut()
        .zip(results)
        .map(|(p, r)| r.and_then(|()| p.finish_step()))
        .collect()
}

/// One step of `group` (plants of one structure and step length that share a thread's world)
/// in the thread's world of that many vehicles; if the world cannot take them or the step
/// diverges, each steps its own world instead, from the motion it had.
fn step_group(group: &mut [&mut RapierPlant]) {
    for p in group.iter_mut() {
        p.hold_bodies();
    }
    let stepped = GROUP_ENGINES.with(|cell| {
        let mut engines = cell.borrow_mut();
        let lead = &*group[0];
        let found = engines
            .iter()
            .position(|e| e.key == lead.engine.key && e.slots.len() == group.len());
        let at = found.unwrap_or_else(|| {
            if engines.len() == GROUP_ENGINES_KEPT {
                engines.remove(0);
            }
            engines.push(GroupEngine::new(lead, group.len()));
            engines.len() - 1
        });
        let stepped = engines[at].step(group);
        if !stepped {
            // Never step a world again after it declined or diverged: build it afresh.
            engines.remove(at);
        }
        stepped
    });
    if !stepped {
        for p in group.iter_mut() {
            p.own_world_step();
        }
    }
}

impl GroupEngine {
    /// A world of `n` vehicles built as `lead`'s own world was, stepped once.
    fn new(lead: &RapierPlant, n: usize) -> Self {
        let (params, options) = (&lead.params, &lead.options);
        let mut world = empty_world(params, options);
        let slots = (0..n)
            .map(|_| {
                let v = insert_vehicle(&mut world, params, &lead.engine.initial, options);
                (v.uav, v.load, v.cable)
            })
            .collect();
        // Its first step derives the mass properties; the copies replace its motion.
        world.integration_parameters = lead.world.integration_parameters;
        world.step();
        Self {
            key: lead.engine.key,
            world,
            slots,
        }
    }

    /// One step of `group`'s plants (as many as the slots, of this structure, holding their
    /// bodies): their motion in, one step, their motion back. `false` if a copy declined or a
    /// body was quarantined: then the plants' bodies are as they were.
    fn step(&mut self, group: &mut [&mut RapierPlant]) -> bool {
        let world = &mut self.world;
        let warm_joints = group[0].engine.warmstart_joints;
        // The key fixes every number of the world but the bodies' motion, the step length and
        // the joints' impulses; the impulses are read only as a warm start, which is off unless
        // asked for (`IntegrationParameters::warmstart_joints`).
        let copied = group
            .iter()
            .zip(&self.slots)
            .all(|(p, &(uav, load, cable))| {
                let [uav_body, load_body] = p.held.as_ref().expect("held bodies");
                world.bodies.copy_motion_untracked(uav, uav_body)
                    && world.bodies.copy_motion_untracked(load, load_body)
                    && (!warm_joints
                        || p.world.impulse_joints.get(p.cable).is_some_and(|j| {
                            world.impulse_joints.copy_impulses_untracked(cable, j)
                        }))
            });
        if !copied {
            // Not the structure the key promised: never step a mismatched world.
            return false;
        }
        world.integration_parameters.dt = group[0].engine_dt;
        world.integration_parameters.warmstart_joints = warm_joints;
        world.step();
        if !world.quarantine().is_empty() {
            // The step diverged and rapier set a body aside. The held bodies still have the
            // motion from before the step: each plant steps its own world from it instead, as
            // an own-world plant would (quarantine included).
            return false;
        }
        for (p, &(uav, load, cable)) in group.iter_mut().zip(&self.slots) {
            let p = &mut **p;
            let [uav_body, load_body] = p.held.as_mut().expect("held bodies");
            // Cannot decline: the copy in checked that the bodies agree in type, enabled state
            // and mass properties (a symmetric relation), and a step without quarantine changes
            // none of them.
            let back = uav_body.copy_motion_from(&world.bodies[uav])
                && load_body.copy_motion_from(&world.bodies[load])
                && (!warm_joints
                    || world.impulse_joints.get(cable).is_some_and(|j| {
                        p.world.impulse_joints.copy_impulses_untracked(p.cable, j)
                    }));
            debug_assert!(back, "a rapier body declined its twin's motion");
        }
        true
    }
}

/// Linear and angular (world) velocities of both bodies as rapier holds them.
#[derive(Clone, Copy, Debug)]
struct BodyVelocities {
    uav_lin: DVec3,
    uav_ang: DVec3,
    load_lin: DVec3,
    load_ang: DVec3,
}

impl BodyVelocities {
    fn map2(&self, o: &Self, f: impl Fn(DVec3, DVec3) -> DVec3) -> Self {
        Self {
            uav_lin: f(self.uav_lin, o.uav_lin),
            uav_ang: f(self.uav_ang, o.uav_ang),
            load_lin: f(self.load_lin, o.load_lin),
            load_ang: f(self.load_ang, o.load_ang),
        }
    }
}

fn to_glam(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

fn to_na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn rotation_to_quat(r: &Matrix3<f64>) -> DQuat {
    let m = DMat3::from_cols(
        to_glam(&r.column(0).into_owned()),
        to_glam(&r.column(1).into_owned()),
        to_glam(&r.column(2).into_owned()),
    );
    DQuat::from_mat3(&m).normalize()
}

fn quat_to_rotation(q: &DQuat) -> Matrix3<f64> {
    let m = DMat3::from_quat(*q);
    Matrix3::from_columns(&[to_na(m.x_axis), to_na(m.y_axis), to_na(m.z_axis)])
}

/// The UAV's total user force and torque (world axes) for one engine step: rotor thrusts
/// along body −z at the rotors, yaw reactions ±c_q F_i (docs/conventions.md 1.5), and the
/// external wrench, with the body at `q_force`. Summed here and handed to rapier as one force
/// and one torque (what add_force_at_point would accumulate, with fewer calls).
fn uav_wrench(
    p: &Params,
    q_force: DQuat,
    thrusts: &[f64; 4],
    ext: &model::ExternalWrench,
) -> (DVec3, DVec3) {
    let mixer = p.mixer();
    let body_z = q_force * DVec3::Z;
    let mut force = to_glam(&ext.uav_force);
    let mut torque = q_force * to_glam(&ext.uav_torque);
    for (i, r_i) in mixer.rotor_positions().iter().enumerate() {
        let f_i = thrusts[i];
        let f = body_z * (-f_i);
        force += f;
        // Arm × thrust, plus the yaw reaction ±c_q F_i (docs/conventions.md 1.5).
        torque +=
            (q_force * to_glam(r_i)).cross(f) + body_z * (ROTOR_YAW_SIGN[i] * p.torque_ratio * f_i);
    }
    (force, torque)
}

/// A vehicle's state in the paper's coordinates from its body (`rotation`, `position`, the
/// reported velocity `v_q` and world angular velocity `w_world`) and its load's position and
/// velocity (`None`: a load not hung yet, taken at the hook's `l` below). `last_yaw` unwraps ψ.
fn vehicle_state(
    params: &Params,
    rotation: &DQuat,
    position: DVec3,
    last_yaw: f64,
    v_q: Vector3<f64>,
    w_world: Vector3<f64>,
    load: Option<(Vector3<f64>, Vector3<f64>)>,
) -> State {
    let r = quat_to_rotation(rotation);
    let mut eta = euler_from_rotation(&r);
    eta.z = last_yaw + wrap_angle(eta.z - last_yaw);
    let w = r.transpose() * w_world;
    // η̇ = R_v⁻¹ ω (docs/conventions.md 1.2)
    let eta_dot = euler_rates_from_body_rates(&eta, &w);

    let x_q = to_na(position);
    let hook_arm = r * params.suspension_point;
    let hook = x_q + hook_arm;
    let hook_vel = v_q + w_world.cross(&hook_arm);
    let (load_pos, load_vel) =
        load.unwrap_or_else(|| (hook + Vector3::z() * params.cable_length, hook_vel));
    let d = load_pos - hook;
    let sigma = swing_from_direction(&d);
    let n = d.normalize();
    let v_rel = load_vel - hook_vel;
    let n_dot = (v_rel - n * v_rel.dot(&n)) / d.norm();
    // ṅ = N_σ σ̇ with orthogonal columns of norms 1 and cos α (docs/model.md 2.1).
    let ns = swing_jacobian(&sigma);
    let ca = sigma.x.cos();
    let sigma_dot = Vector2::new(
        ns.column(0).dot(&n_dot),
        ns.column(1).dot(&n_dot) / (ca * ca),
    );

    let mut q = Vector8::zeros();
    let mut qd = Vector8::zeros();
    q.fixed_rows_mut::<3>(0).copy_from(&x_q);
    q.fixed_rows_mut::<3>(3).copy_from(&eta);
    q.fixed_rows_mut::<2>(6).copy_from(&sigma);
    qd.fixed_rows_mut::<3>(0).copy_from(&v_q);
    qd.fixed_rows_mut::<3>(3).copy_from(&eta_dot);
    qd.fixed_rows_mut::<2>(6).copy_from(&sigma_dot);
    State::new(q, qd)
}

impl RapierPlant {
    /// Builds the world at `initial` (NED gravity, no colliders, nothing can sleep).
    pub fn new(params: Params, initial: State, options: RapierOptions) -> Self {
        let BuiltWorld {
            world,
            uav,
            load,
            cable,
            load_anchor,
            form,
        } = build_world(&params, &initial, &options);

        // No step has happened yet: take the tension at t = 0 from the model at zero input
        // (the paper's model of a richer load and cable, docs/model_form.md 4).
        let zero = PlantInput::default();
        let paper = params.paper_model();
        let k = Kinematics::new(&paper, &initial);
        let wrench = paper.mixer().wrench(&zero.rotor_thrusts);
        let qg = model::generalized_force(&paper, &k, &wrench, &zero.external);
        let tension = model::forward_dynamics(&paper, &k, &initial, &qg)
            .map(|qdd| model::tension(&paper, &k, &qdd, &zero.external))
            .unwrap_or_else(|_| Vector3::repeat(f64::NAN));

        let engine = EngineUse {
            warmstart_joints: world.integration_parameters.warmstart_joints,
            per_thread: false,
            plain: form.is_none(),
            primed: false,
            key: engine_key(&params, &options, &load_anchor),
            initial,
        };
        let engine_dt = world.integration_parameters.dt;
        let mut plant = Self {
            last_yaw: initial.q[5],
            reported: initial,
            params,
            options,
            world: Box::new(world),
            engine_dt,
            uav,
            load,
            cable,
            tension,
            rope_pull: 0.0,
            input_work: 0.0,
            steps: 0,
            time: 0.0,
            previous: None,
            attach_at: None,
            engine,
            held: None,
            in_step: None,
            colliders: None,
            form,
            quarantined: false,
        };
        plant.reported = plant.read_state();
        plant
    }

    /// Mounts the UAV on a revolute joint to the ground about its body x axis through the CoM
    /// (the paper's roll test bench, E2). The UAV's initial pose is the bench's frame.
    pub fn with_roll_bench(mut self) -> Self {
        let uav = self.uav;
        let world = self.own_world();
        let pose = *world.bodies[uav].position();
        let ground = world
            .bodies
            .insert(RigidBodyBuilder::fixed().pose(pose).build());
        let joint = RevoluteJointBuilder::new(DVec3::X)
            .local_anchor1(DVec3::ZERO)
            .local_anchor2(DVec3::ZERO)
            .contacts_enabled(false);
        world.impulse_joints.insert(ground, uav, joint, true);
        self.engine.plain = false;
        self.reported = self.read_state();
        self
    }

    /// Adds contact (docs/contact.md 3): parry3d colliders for the surfaces of `terrain`, the
    /// load's shape and the UAV's gear and frame, with the load's rotations locked. Needs the
    /// rope cable (a rigid link cannot rest a load on the ground); nothing changes when the
    /// terrain is empty.
    pub fn with_contact(mut self, terrain: &Terrain) -> Self {
        if terrain.is_empty() {
            return self;
        }
        debug_assert_eq!(
            self.options.cable,
            CableKind::Rope,
            "contact needs the rope"
        );
        self.engine.plain = false;
        let (uav, load, cable) = (self.uav, self.load, self.cable);
        let params = self.params.clone();
        let world = self.own_world();
        let colliders = contact::Colliders::insert(world, &params, terrain, uav, load);
        // A few primitive colliders: no clustering of manifolds, and every contact determined
        // afresh each step, so the contact data read back (depth, impulses) is this step's.
        world.integration_parameters.contact_clustering = false;
        world.integration_parameters.contact_recycling = false;
        // One Coulomb cone per contact point (the default approximates it per manifold).
        world.integration_parameters.friction_model = rapier3d_f64::prelude::FrictionModel::Coulomb;
        // The load may strike the frame.
        if let Some(j) = world.impulse_joints.get_mut(cable, false) {
            j.data.set_contacts_enabled(true);
        }
        self.colliders = Some(colliders);
        self.reported = self.read_state();
        self.initial_contact();
        self
    }

    /// The contact report before any step (see `contact::Colliders::before_any_step`).
    fn initial_contact(&mut self) {
        let load = self.load_position();
        if let Some(c) = self.colliders.as_mut() {
            let terrain = c.terrain.clone();
            c.before_any_step(&self.params, &terrain, load);
        }
    }

    /// Puts the load's centre at `position` [m], NED, at rest, instead of at the cable's end
    /// (the rope then starts slack: docs/contact.md 2). Needs the rope cable.
    pub fn with_load_at(mut self, position: Vector3<f64>) -> Self {
        debug_assert_eq!(
            self.options.cable,
            CableKind::Rope,
            "a placed load needs the rope"
        );
        self.engine.plain = false;
        let load = self.load;
        let world = self.own_world();
        let body = &mut world.bodies[load];
        body.set_position(Pose::from_parts(to_glam(&position), DQuat::IDENTITY), true);
        body.set_linvel(DVec3::ZERO, true);
        body.set_angvel(DVec3::ZERO, true);
        // At rest on a slack cable: no pull yet.
        self.tension = Vector3::zeros();
        self.reported = self.read_state();
        self.initial_contact();
        self
    }

    /// Keeps the load off the UAV until `t` [s], then hangs it plumb below the hook at rest
    /// relative to it (E2: "load hung at 5 s without swing"). Before then the state reports
    /// σ = 0 and a virtual load position `ξ + l e3`.
    pub fn with_load_attached_at(mut self, t: f64) -> Self {
        if t > 0.0 {
            self.attach_at = Some(t);
            self.engine.plain = false;
            let (load, cable) = (self.load, self.cable);
            let world = self.own_world();
            world.bodies[load].set_enabled(false);
            if let Some(j) = world.impulse_joints.get_mut(cable, false) {
                j.data.set_enabled(false);
            }
        }
        self.reported = self.read_state();
        self
    }

    /// Steps through one rapier world per thread instead of the plant's own, when the plant's
    /// world is as [`Self::new`] builds it (no roll bench, no load hung later; otherwise it
    /// keeps stepping its own). For many plants stepped in turn on a thread, as a vector
    /// environment's are: each own world holds ~46 kB that a step walks through, so a few
    /// hundred of them overflow the caches and every step waits on memory, where one world
    /// per thread stays in cache and each plant's step only copies its bodies' motion in and
    /// out (docs/rapier.md 5). A step reads nothing else of a world of the same construction,
    /// so the trajectory is bit for bit the own world's (`tests/plants.rs`). Plants stepped
    /// together ([`step_together`], a batch's chunk) share one step of a thread's world that
    /// holds a vehicle for each.
    pub fn with_engine_per_thread(mut self) -> Self {
        self.engine.per_thread = true;
        self
    }

    /// One step of the engine: the plant's own world, or (see
    /// [`Self::with_engine_per_thread`]) a world of the thread with this world's motion copied
    /// in and back.
    fn engine_step(&mut self) {
        step_engines_together(&mut [self]);
    }

    /// The next engine step may go through a thread's world: asked for, a world of the
    /// construction of [`Self::new`], and the own world has stepped once (rapier derives a
    /// body's mass properties from its builder at its world's first step, and a copy carries
    /// only derived values).
    fn shares_engine(&self) -> bool {
        self.engine.per_thread && self.engine.plain && self.engine.primed
    }

    /// Keeps the two bodies in the plant (see `held`), from clones of the own world's.
    fn hold_bodies(&mut self) {
        if self.held.is_none() {
            self.held = Some([
                self.world.bodies[self.uav].clone(),
                self.world.bodies[self.load].clone(),
            ]);
        }
    }

    /// One step of the own world (see [`Self::own_world`]) at the current engine step length.
    fn own_world_step(&mut self) {
        let dt = self.engine_dt;
        let world = self.own_world();
        world.integration_parameters.dt = dt;
        world.step();
        // rapier sets a body whose state went non-finite aside with a finite one and goes
        // on: that is a divergence, never a step to report.
        self.quarantined |= !world.quarantine().bodies().is_empty();
    }

    /// The plant's own world, holding the plant's bodies again: the held bodies' motion (see
    /// `held`) is copied back into it first. For what the thread's world is not for: a change
    /// of structure, a user change of the bodies, a step that cannot go through it.
    fn own_world(&mut self) -> &mut PhysicsWorld {
        if let Some([uav, load]) = self.held.take() {
            // Cannot decline: the held bodies are clones of these, and only motion has been
            // copied into them since (from bodies that agree in structure, checked).
            let synced = self.world.bodies.copy_motion_untracked(self.uav, &uav)
                && self.world.bodies.copy_motion_untracked(self.load, &load);
            debug_assert!(synced, "a rapier body declined its own held motion");
        }
        &mut self.world
    }

    /// The UAV's body, wherever the plant keeps it (see `held`).
    fn uav_body(&self) -> &RigidBody {
        match &self.held {
            Some([uav, _]) => uav,
            None => &self.world.bodies[self.uav],
        }
    }

    /// The load's body, wherever the plant keeps it (see `held`).
    fn load_body(&self) -> &RigidBody {
        match &self.held {
            Some([_, load]) => load,
            None => &self.world.bodies[self.load],
        }
    }

    /// Hook position and velocity (world) from the raw body state.
    fn hook(&self) -> (Vector3<f64>, Vector3<f64>) {
        let uav = self.uav_body();
        let arm = quat_to_rotation(uav.rotation()) * self.params.suspension_point;
        let w = to_na(self.velocities().uav_ang);
        (
            to_na(uav.translation()) + arm,
            to_na(self.velocities().uav_lin) + w.cross(&arm),
        )
    }

    /// Hangs the load (see [`Self::with_load_attached_at`]).
    fn attach_load(&mut self) {
        let (hook, hook_vel) = self.hook();
        let l = self.params.cable_length;
        let (load_handle, cable) = (self.load, self.cable);
        let cable_kind = self.options.cable;
        let world = self.own_world();
        let load = &mut world.bodies[load_handle];
        load.set_enabled(true);
        load.set_position(
            Pose::from_parts(to_glam(&(hook + Vector3::z() * l)), DQuat::IDENTITY),
            true,
        );
        load.set_linvel(to_glam(&hook_vel), true);
        load.set_angvel(DVec3::ZERO, true);
        if let Some(j) = world.impulse_joints.get_mut(cable, true) {
            j.data.set_enabled(true);
            if cable_kind == CableKind::Spherical {
                j.data.set_local_anchor2(DVec3::new(0.0, 0.0, -l));
            }
        }
        // The raw-velocity history belongs to the UAV alone; restart it.
        self.previous = None;
        self.attach_at = None;
    }

    fn raw_velocities(&self) -> BodyVelocities {
        let (uav, load) = (self.uav_body(), self.load_body());
        BodyVelocities {
            uav_lin: uav.linvel(),
            uav_ang: uav.angvel(),
            load_lin: load.linvel(),
            load_ang: load.angvel(),
        }
    }

    fn set_raw_velocities(&mut self, v: &BodyVelocities) {
        let (uav_handle, load_handle) = (self.uav, self.load);
        let world = self.own_world();
        let uav = &mut world.bodies[uav_handle];
        uav.set_linvel(v.uav_lin, true);
        uav.set_angvel(v.uav_ang, true);
        let load = &mut world.bodies[load_handle];
        load.set_linvel(v.load_lin, true);
        load.set_angvel(v.load_ang, true);
    }

    /// Substep length `h` [s].
    fn substep(&self, dt: f64) -> f64 {
        // The world's `num_solver_iterations` (see `build_world`), without touching the world.
        dt / self.options.substeps.max(1) as f64
    }

    /// Velocities at the current time: the raw (half-substep-behind) ones moved forward by
    /// `a h/2`, with `a` the mean acceleration of the last step (see `staggered_velocities`).
    fn velocities(&self) -> BodyVelocities {
        let raw = self.raw_velocities();
        match (self.options.staggered_velocities, self.previous) {
            (true, Some((prev, dt))) => {
                let k = 0.5 * self.substep(dt) / dt;
                raw.map2(&prev, |u, p| u + (u - p) * k)
            }
            _ => raw,
        }
    }

    /// Sets the user forces of one step: rotor thrusts along body −z at the rotors, yaw
    /// reactions ±c_q F_i (docs/conventions.md 1.5), external wrenches. Returns the UAV's total user
    /// force and torque (world axes).
    fn apply_forces(&mut self, input: &PlantInput, dt: f64, w_world: DVec3) -> (DVec3, DVec3) {
        let p = &self.params;
        let ext = &input.external;
        let q_now = *self.uav_body().rotation();
        // Attitude at mid-step (see `RapierOptions::midpoint_forces`).
        let q_force = if self.options.midpoint_forces {
            (DQuat::from_scaled_axis(w_world * (0.5 * dt)) * q_now).normalize()
        } else {
            q_now
        };
        let (force, mut torque) = uav_wrench(p, q_force, &input.rotor_thrusts, ext);
        if self.options.midpoint_inertia {
            // rapier turns the torque into Δω = I_w(R_start)⁻¹ τ h at every substep, with the
            // world inertia of the step's start. The mid-step inertia is the second-order
            // choice, so hand it τ' = I_w(R_start) I_w(R_mid)⁻¹ τ (exact compensation).
            let inertia = to_glam(&p.uav_inertia);
            let in_mid = q_force * ((q_force.inverse() * torque) / inertia);
            torque = q_now * ((q_now.inverse() * in_mid) * inertia);
        }
        let f_load = to_glam(&ext.load_force);
        let held = self.held.as_mut().is_some_and(|[uav, load]| {
            uav.set_user_force_and_torque_untracked(force, torque)
                && load.set_user_force_and_torque_untracked(f_load, DVec3::ZERO)
        });
        if !held {
            let (uav, load) = (self.uav, self.load);
            let world = self.own_world();
            Self::set_user_wrench(&mut world.bodies, uav, force, torque);
            Self::set_user_wrench(&mut world.bodies, load, f_load, DVec3::ZERO);
        }
        if let Some(f) = self.form.as_mut() {
            f.before_engine_step(&self.world);
        }
        (force, torque)
    }

    /// Replaces a body's user force and torque (world axes). The forces change at every step,
    /// so they go through the untracked setter of our rapier patch (vendor/rapier3d-f64,
    /// UOSL-PATCH.md): `get_mut` would mark the body modified, which makes rapier rebuild its
    /// joint assembly and active-set caches and allocate, every step, for a change its solver
    /// reads afresh anyway. The setter declines only for a sleeping or non-dynamic body or a
    /// non-finite value; ours never sleep (`can_sleep(false)`) and `step` refuses non-finite
    /// inputs, but should it decline, the tracked path sets the force, so none is left stale.
    fn set_user_wrench(bodies: &mut RigidBodySet, body: RigidBodyHandle, f: DVec3, t: DVec3) {
        if !bodies.set_user_force_and_torque(body, f, t) {
            let rb = &mut bodies[body];
            rb.reset_forces(true);
            rb.reset_torques(true);
            rb.add_force(f, true);
            rb.add_torque(t, true);
        }
    }

    /// Before the first step: replace v(0) by v(−h/2) = v(0) − a(0) h/2, with a(0) measured by
    /// a trial step of the engine itself (then undone).
    fn stagger_initial_velocities(&mut self, input: &PlantInput, dt: f64) {
        let v0 = self.raw_velocities();
        let poses = (*self.uav_body().position(), *self.load_body().position());
        // The beads of a cable with mass, likewise: their poses and velocities.
        let beads: Vec<(RigidBodyHandle, Pose, DVec3)> = self
            .form
            .iter()
            .flat_map(|f| f.beads.iter())
            .map(|&b| {
                let body = &self.world.bodies[b];
                (b, *body.position(), body.linvel())
            })
            .collect();
        self.apply_forces(input, dt, v0.uav_ang);
        self.engine_step();
        let v1 = self.raw_velocities();
        let (uav, load) = (self.uav, self.load);
        let k = 0.5 * self.substep(dt) / dt;
        let world = self.own_world();
        world.bodies[uav].set_position(poses.0, true);
        world.bodies[load].set_position(poses.1, true);
        for (b, pose, v) in beads {
            let body = &mut world.bodies[b];
            let v1 = body.linvel();
            body.set_position(pose, true);
            body.set_linvel(v - (v1 - v) * k, true);
        }
        let shifted = v0.map2(&v1, |a, b| a - (b - a) * k);
        self.set_raw_velocities(&shifted);
    }

    /// The beads' velocities at the current time [m/s] (staggered like the bodies', see
    /// [`Self::velocities`]); empty without beads.
    fn bead_velocities(&self) -> Vec<Vector3<f64>> {
        let Some(f) = &self.form else {
            return Vec::new();
        };
        let k = match (self.options.staggered_velocities, self.previous) {
            (true, Some((_, dt))) => 0.5 * self.substep(dt) / dt,
            _ => 0.0,
        };
        f.beads
            .iter()
            .zip(&f.previous_raw)
            .map(|(&b, &p)| {
                let u = self.world.bodies[b].linvel();
                to_na(u + (u - p) * k)
            })
            .collect()
    }

    /// The total linear momentum of the bodies [kg·m/s]: UAV, load and the cable's beads (a
    /// check of the joints, which only exchange momentum between the bodies).
    pub fn linear_momentum(&self) -> Vector3<f64> {
        let v = self.velocities();
        let mut p =
            to_na(v.uav_lin) * self.params.uav_mass + to_na(v.load_lin) * self.params.load_mass;
        if let Some(f) = &self.form {
            p += self.bead_velocities().iter().sum::<Vector3<f64>>() * f.bead_mass;
        }
        p
    }

    /// The cable's nodes [m], NED: the hook, each bead of a cable with mass, and the point
    /// where the cable is tied to the load (its centre for a point load).
    pub fn cable_nodes(&self) -> Vec<Vector3<f64>> {
        let hook = self.hook().0;
        match &self.form {
            Some(f) => f.nodes(&self.world, self.load, &hook),
            None => vec![hook, self.load_position()],
        }
    }

    /// Holds the UAV still where it is (a fixed body: the rotors and the cable cannot move
    /// it), for the closed forms of a load and cable hanging from a fixed hook
    /// (docs/model_form.md 8), as the roll bench holds the UAV but for all six freedoms.
    pub fn with_uav_held(mut self) -> Self {
        let uav = self.uav;
        self.engine.plain = false;
        let world = self.own_world();
        let body = &mut world.bodies[uav];
        body.set_linvel(DVec3::ZERO, true);
        body.set_angvel(DVec3::ZERO, true);
        body.set_body_type(rapier3d_f64::prelude::RigidBodyType::Fixed, true);
        self.reported = self.read_state();
        self
    }

    /// The state in the model's coordinates, read from the bodies: ZYX Euler angles from the
    /// quaternion (ψ unwrapped against the last report), Euler rates from the body rates,
    /// swing angles and rates from the hook-to-load direction and relative velocity.
    fn read_state(&self) -> State {
        let (uav, load) = (self.uav_body(), self.load_body());
        let vel = self.velocities();
        let hung = self.attach_at.is_none();
        vehicle_state(
            &self.params,
            uav.rotation(),
            uav.translation(),
            self.last_yaw,
            to_na(vel.uav_lin),
            to_na(vel.uav_ang),
            hung.then(|| (to_na(load.translation()), to_na(vel.load_lin))),
        )
    }

    /// One bare engine step, nothing else (the reference cost in benchmarks).
    pub fn engine_step_only(&mut self) {
        self.own_world().step();
    }

    /// Distance between the hook on the UAV and the cable's anchor on the load [m]: the joint's
    /// constraint error (0 for an exact rigid link; for a rope it is the slack).
    pub fn joint_gap(&self) -> f64 {
        let (uav, load) = (self.uav_body(), self.load_body());
        let joint = &self
            .world
            .impulse_joints
            .get(self.cable)
            .expect("cable joint")
            .data;
        let a1 = uav
            .position()
            .transform_point(joint.local_frame1.translation);
        let a2 = load
            .position()
            .transform_point(joint.local_frame2.translation);
        match self.options.cable {
            CableKind::Spherical => (a1 - a2).length(),
            CableKind::Rope => (a1 - a2).length() - self.params.cable_length,
        }
    }

    /// Power of a force through the CoM and a torque, both in world axes.
    fn uav_power(force: DVec3, torque: DVec3, v: DVec3, w: DVec3) -> f64 {
        force.dot(v) + torque.dot(w)
    }
}

/// A plant step between [`RapierPlant::begin_step`] and [`RapierPlant::finish_step`]: what the
/// step keeps across its last engine step.
#[derive(Clone, Copy, Debug)]
struct StepInProgress {
    /// The reported state before the step.
    before: State,
    /// The plant step's length [s].
    dt: f64,
    /// The load's velocity at the start of the step.
    load_v_start: DVec3,
    /// The external force on the load over the step (world axes) [N].
    load_force: DVec3,
    /// The last engine step, set up.
    engine: EngineStepInProgress,
}

/// An engine step whose forces are set: the velocities before it and the UAV's user wrench.
#[derive(Clone, Copy, Debug)]
struct EngineStepInProgress {
    /// Velocities at the start (reported, see [`RapierPlant::velocities`]).
    v0: BodyVelocities,
    /// rapier's own velocities at the start.
    raw0: BodyVelocities,
    /// The UAV's total user force (world axes) [N].
    force: DVec3,
    /// The UAV's total user torque (world axes) [N m].
    torque: DVec3,
}

impl RapierPlant {
    /// A plant step ([`Plant::step`]) up to its last engine step, whose forces are then set:
    /// next comes that engine step (alone, or with other plants', [`step_engines_together`]),
    /// then [`Self::finish_step`].
    pub(crate) fn begin_step(&mut self, input: &PlantInput, dt: f64) -> Result<(), PlantError> {
        if !input.is_finite() {
            return Err(PlantError::InputNotFinite {
                plant: "rapier",
                time: self.time,
            });
        }
        let before = self.reported;
        let n = self.options.engine_steps.max(1);
        let h = dt / n as f64;
        self.engine_dt = h;
        if self.attach_at.is_some_and(|t| self.time >= t - 1e-9) {
            self.attach_load();
        }
        if self.steps == 0 && self.options.staggered_velocities {
            self.stagger_initial_velocities(input, h);
        }
        let load_force = to_glam(&input.external.load_force);
        let mut v1 = self.velocities();
        let load_v_start = v1.load_lin;
        for i in 0..n {
            let v0 = v1;
            let raw0 = self.raw_velocities();
            let (force, torque) = self.apply_forces(input, h, v0.uav_ang);
            let engine = EngineStepInProgress {
                v0,
                raw0,
                force,
                torque,
            };
            if i + 1 == n {
                self.in_step = Some(StepInProgress {
                    before,
                    dt,
                    load_v_start,
                    load_force,
                    engine,
                });
                break;
            }
            self.engine_step();
            v1 = self.after_engine_step(&engine, load_force);
        }
        Ok(())
    }

    /// After an engine step set up as `e`: the raw-velocity history, and the work of the held
    /// forces over it (trapezoidal rule on their power). Returns the velocities now.
    fn after_engine_step(&mut self, e: &EngineStepInProgress, load_force: DVec3) -> BodyVelocities {
        let h = self.engine_dt;
        self.previous = Some((e.raw0, h));
        let (v0, v1) = (e.v0, self.velocities());
        self.input_work += 0.5
            * h
            * (Self::uav_power(e.force, e.torque, v0.uav_lin, v0.uav_ang)
                + Self::uav_power(e.force, e.torque, v1.uav_lin, v1.uav_ang)
                + load_force.dot(v0.load_lin + v1.load_lin));
        v1
    }

    /// The rest of a plant step after its last engine step (see [`Self::begin_step`]): the
    /// tension, the state read back, the checks of finiteness and domain.
    pub(crate) fn finish_step(&mut self) -> Result<(), PlantError> {
        let s = self
            .in_step
            .take()
            .expect("RapierPlant::finish_step follows begin_step");
        let v1 = self.after_engine_step(&s.engine, s.load_force);
        let dt = s.dt;
        let (mass, gravity) = (self.params.load_mass, self.params.gravity);
        // The surfaces' force on the load, with contact (so neither the rope's pull nor the
        // tension counts it).
        let contact_force = self.colliders.as_mut().map(|c| {
            c.update(&self.world, self.engine_dt, v1.load_lin);
            c.force
        });
        if self.options.cable == CableKind::Rope && self.attach_at.is_none() {
            // The engine's own (half-step) velocities change over an engine step by exactly
            // the step's impulses: gravity, the external force and the rope's. The reported
            // velocities are reconstructions at the step's ends, which spread an impulse over
            // two steps; the raw ones do not.
            let h = self.engine_dt;
            let raw1 = self.raw_velocities();
            let mut impulse = to_na(raw1.load_lin - s.engine.raw0.load_lin) * mass
                - (Vector3::z() * (mass * gravity) + to_na(s.load_force)) * h;
            if let Some(f) = contact_force {
                impulse -= f * h;
            }
            // Towards the cable's last node but one (the hook, or the last bead) from where
            // it is tied (the load's centre, or its attachment).
            let towards_hook = match &self.form {
                None => self.hook().0 - to_na(self.load_body().translation()),
                Some(f) => {
                    let nodes = f.nodes(&self.world, self.load, &self.hook().0);
                    nodes[nodes.len() - 2] - nodes[nodes.len() - 1]
                }
            };
            self.rope_pull =
                impulse.dot(&towards_hook) / (towards_hook.norm().max(f64::MIN_POSITIVE) * h);
        }
        // Mean cable force on the load over the step, from its momentum balance (less the
        // surfaces' force, with contact).
        self.tension = match self.attach_at {
            Some(_) => Vector3::zeros(), // not hung yet
            None => {
                to_na(v1.load_lin - s.load_v_start) * (mass / dt)
                    - Vector3::z() * (mass * gravity)
                    - to_na(s.load_force)
            }
        };
        if let Some(f) = contact_force {
            self.tension -= f;
        }
        self.steps += 1;
        self.time = self.steps as f64 * dt;

        let (uav, load) = (self.uav_body(), self.load_body());
        let finite = !self.quarantined
            && uav.translation().is_finite()
            && uav.rotation().is_finite()
            && v1.uav_lin.is_finite()
            && v1.uav_ang.is_finite()
            && load.translation().is_finite()
            && v1.load_lin.is_finite();
        if !finite {
            return Err(PlantError::Diverged {
                plant: "rapier",
                time: self.time,
            });
        }
        // ψ of the ZYX angles straight from the quaternion: atan2(R21, R11).
        let q = uav.rotation();
        let yaw = (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
        self.last_yaw += wrap_angle(yaw - self.last_yaw);
        // The same domain as the analytic plant: the state it reports is in the same
        // coordinates, singular at the same angles.
        self.reported = self.read_state();
        super::check_domain(
            "rapier",
            self.time,
            &self.reported,
            &s.before,
            dt,
            &self.load_velocity(),
            self.input_work,
            None,
        )
    }
}

impl Plant for RapierPlant {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn state(&self) -> State {
        self.reported
    }

    fn step(&mut self, input: &PlantInput, dt: f64) -> Result<(), PlantError> {
        self.begin_step(input, dt)?;
        self.engine_step();
        self.finish_step()
    }

    fn rapier_mut(&mut self) -> Option<&mut RapierPlant> {
        Some(self)
    }

    fn cable_tension(&self) -> Vector3<f64> {
        self.tension
    }

    fn load_position(&self) -> Vector3<f64> {
        match self.attach_at {
            None => to_na(self.load_body().translation()),
            Some(_) => self.hook().0 + Vector3::z() * self.params.cable_length,
        }
    }

    fn load_velocity(&self) -> Vector3<f64> {
        match self.attach_at {
            None => to_na(self.velocities().load_lin),
            Some(_) => self.hook().1,
        }
    }

    fn contact(&self) -> Option<ContactReport> {
        self.colliders.as_ref().map(|c| c.report)
    }

    fn form(&self) -> Option<FormReport> {
        let f = self.form.as_ref()?;
        let rigid = self.params.form.rigid_load.map(|_| {
            let body = self.load_body();
            let r = quat_to_rotation(body.rotation());
            let w = r.transpose() * to_na(self.velocities().load_ang);
            (euler_from_rotation(&r), w)
        });
        let nodes = f.nodes(&self.world, self.load, &self.hook().0);
        let end = nodes[nodes.len() - 1];
        let mut report = FormReport::new(
            rigid.map(|r| r.0),
            rigid.map(|r| r.1),
            f.stretch(&nodes),
            end,
        );
        report.segments = f.beads.len().min(super::rapier::MAX_CABLE_SEGMENTS);
        for (slot, x) in report
            .segment_positions
            .iter_mut()
            .zip(&nodes[1..nodes.len() - 1])
        {
            *slot = [x.x, x.y, x.z];
        }
        Some(report)
    }

    fn cable(&self) -> Option<CableReport> {
        if self.options.cable != CableKind::Rope {
            return None;
        }
        if self.form.is_some() {
            // The distance of the load's centre from the hook, and the last link's pull on the
            // load; it starts hanging at its static stretch, so taut.
            let distance = (self.load_position() - self.hook().0).norm();
            let taut = self.steps == 0
                || self.rope_pull > ROPE_TAUT_PULL * self.params.load_mass * self.params.gravity;
            return Some(CableReport { taut, distance });
        }
        // From the bodies, not the joint: the distance of the load's centre from the hook, and
        // the rope's pull on the load over the last engine step. Before any step there is no
        // pull to measure: a rope at its length then counts as taut.
        let distance = (self.load_position() - self.hook().0).norm();
        let taut = if self.steps == 0 {
            distance >= self.params.cable_length * (1.0 - 1e-9)
        } else {
            self.rope_pull > ROPE_TAUT_PULL * self.params.load_mass * self.params.gravity
        };
        Some(CableReport { taut, distance })
    }

    fn energy_balance(&self) -> EnergyBalance {
        let p = &self.params;
        let (uav, load) = (self.uav_body(), self.load_body());
        let vel = self.velocities();
        let r = quat_to_rotation(uav.rotation());
        let w = r.transpose() * to_na(vel.uav_ang);
        let wp = to_na(vel.load_ang);
        // A load not yet hung is not part of the system.
        let m_load = if self.attach_at.is_some() { 0.0 } else { 1.0 };
        let kinetic = 0.5 * p.uav_mass * to_na(vel.uav_lin).norm_squared()
            + 0.5 * w.dot(&p.uav_inertia.component_mul(&w))
            + m_load
                * (0.5 * p.load_mass * to_na(vel.load_lin).norm_squared()
                    + 0.5 * p.load_inertia * wp.norm_squared());
        let mut potential = -p.gravity
            * (p.uav_mass * uav.translation().z + m_load * p.load_mass * load.translation().z);
        let mut kinetic = kinetic;
        if let Some(f) = &self.form {
            // The load's own rotation with its full inertia (in its frame), the beads, and
            // the springs (docs/model_form.md 3).
            let r_load = quat_to_rotation(load.rotation());
            let wb = r_load.transpose() * wp;
            kinetic += 0.5 * wb.dot(&f.load_inertia.component_mul(&wb))
                - 0.5 * p.load_inertia * wp.norm_squared();
            for (&b, v) in f.beads.iter().zip(self.bead_velocities()) {
                kinetic += 0.5 * f.bead_mass * v.norm_squared();
                potential -= p.gravity * f.bead_mass * self.world.bodies[b].translation().z;
            }
            potential += f.spring_energy(&f.nodes(&self.world, self.load, &self.hook().0));
        }
        EnergyBalance {
            energy: Energy { kinetic, potential },
            input_work: self.input_work,
        }
    }
}
