//! What the paper's model leaves out, as rapier bodies and joints (docs/model_form.md 3): the
//! load as a rigid body tied to the cable at a point on its surface, and a cable of `N`
//! segments with mass, inextensible or elastic, or a massless elastic cable.
//!
//! - **Segments.** A cable of rest length `l` and mass `μ l` is `N` beads of mass `μ l / N`,
//!   each at the middle of its segment, joined to each other, to the hook and to the load's
//!   attachment by `N + 1` massless links (`l/2N`, `l/N`, …, `l/N`, `l/2N`). Each segment's
//!   mass sits at its own centre, so the chain's mass distribution is right to second order
//!   in `1/N`.
//! - **Links.** An inextensible link is a rope joint: at most its length, free to go slack, as
//!   the plant's rope is. An elastic link is a joint motor on the distance (force-based: a real
//!   spring of stiffness `k_j = k l / l_j` and damping `c_j = c l / l_j`, so the `N + 1` in
//!   series are the cable's `k` and `c`) that only pulls (a one-sided motor, our rapier patch,
//!   vendor/rapier3d-f64/UOSL-PATCH.md): slack below its rest length, spring-damper above, and
//!   never a push, not even from the damper while it shortens fast. rapier's motor is implicit,
//!   so a stiff cable stays stable at any step (and is damped a little by the scheme itself).
//!   Switching a motor on and off instead (modifying the joint) broke the conservation of
//!   momentum in rapier's rebuilt joint assembly (docs/model_form.md 3).
//! - **Start.** The cable hangs straight along the swing direction at the static stretch of a
//!   hover (each link stretched by the weight below it), the load beyond the attachment along
//!   the same line, and all of it turns about the hook with the swing's rate: the paper's
//!   initial state, whose load is at the hook-to-centre-of-mass distance of a static hover.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rapier3d_f64::math::Vector as DVec3;
use rapier3d_f64::prelude::{
    GenericJointBuilder, ImpulseJointHandle, JointAxesMask, JointAxis, MassProperties, MotorModel,
    PhysicsWorld, RigidBodyBuilder, RigidBodyHandle, RopeJointBuilder,
};

use super::{rotation_to_quat, to_glam, to_na, Vehicle};
use crate::model::{Kinematics, Params, State};

/// A bead's own inertia, as a fraction of its mass times the square of its segment's length:
/// the links are tied at its centre, so it has no lever and its rotation never couples to
/// anything; a tiny value keeps the body well defined.
const BEAD_INERTIA_FRACTION: f64 = 1e-6;

/// The bodies and joints of the load and cable beyond the paper's (see the module docs).
#[derive(Clone, Debug)]
pub(crate) struct FormBodies {
    /// The beads, from the hook down.
    pub beads: Vec<RigidBodyHandle>,
    /// Each link's rest length [m].
    pub rest: Vec<f64>,
    /// Each link's stiffness [N/m] and damping [N·s/m], for an elastic cable.
    pub elastic: Option<Vec<(f64, f64)>>,
    /// The cable's attachment on the load, in the load's frame [m] (0: its centre).
    pub attachment: Vector3<f64>,
    /// Each bead's mass [kg].
    pub bead_mass: f64,
    /// The load's principal inertia [kg·m²] (its own frame).
    pub load_inertia: Vector3<f64>,
    /// The beads' raw (engine) velocities before the last engine step, for the staggered
    /// velocities (`RapierOptions::staggered_velocities`).
    pub previous_raw: Vec<DVec3>,
}

/// The links' rest lengths of a cable of `length` in `n` segments (module docs).
fn link_lengths(length: f64, n: usize) -> Vec<f64> {
    if n == 0 {
        return vec![length];
    }
    let seg = length / n as f64;
    let mut r = vec![seg; n + 1];
    r[0] = 0.5 * seg;
    r[n] = 0.5 * seg;
    r
}

/// Adds the UAV, the load and the cable of `params`' model form at `initial` to `world`.
pub(super) fn insert(
    world: &mut PhysicsWorld,
    params: &Params,
    initial: &State,
    segments: usize,
) -> (Vehicle, FormBodies) {
    let form = &params.form;
    let k = Kinematics::new(params, initial);
    let uav = world.bodies.insert(super::uav_body(params, initial, &k));
    let n = k.cable_direction;
    let n_dot = k.swing_jacobian * initial.swing_rates();
    // The line turns about the hook at the swing's rate.
    let omega = n.cross(&n_dot);
    let hook = k.suspension_point;
    let hook_vel = k.suspension_point_velocity;
    let along = |d: f64| (hook + n * d, hook_vel + omega.cross(&(n * d)));

    let beads_n = if form.cable.mass_per_length > 0.0 {
        segments
    } else {
        0
    };
    let rest = link_lengths(params.cable_length, beads_n);
    let bead_mass = if beads_n > 0 {
        form.cable.mass(params.cable_length) / beads_n as f64
    } else {
        0.0
    };
    let elastic = form.cable.stiffness.map(|stiffness| {
        rest.iter()
            .map(|r| {
                let scale = params.cable_length / r;
                (stiffness * scale, form.cable.damping * scale)
            })
            .collect::<Vec<_>>()
    });
    // Static stretch of each link: the weight below it over its stiffness.
    let stretch: Vec<f64> = (0..rest.len())
        .map(|j| match &elastic {
            Some(e) => {
                let below = params.load_mass + bead_mass * (beads_n - j.min(beads_n)) as f64;
                params.gravity * below / e[j].0
            }
            None => 0.0,
        })
        .collect();

    let mut distance = 0.0;
    let mut beads = Vec::with_capacity(beads_n);
    for j in 0..beads_n {
        distance += rest[j] + stretch[j];
        let (x, v) = along(distance);
        let seg = params.cable_length / beads_n as f64;
        let inertia = BEAD_INERTIA_FRACTION * bead_mass * seg * seg;
        let body = RigidBodyBuilder::dynamic()
            .translation(to_glam(&x))
            .linvel(to_glam(&v))
            .additional_mass_properties(MassProperties::new(
                DVec3::ZERO,
                bead_mass,
                DVec3::splat(inertia),
            ))
            .can_sleep(false)
            .linear_damping(0.0)
            .angular_damping(0.0)
            .build();
        beads.push(world.bodies.insert(body));
    }
    distance += rest[beads_n] + stretch[beads_n];

    let (centre, centre_vel) = along(distance);
    let (load, attachment, load_inertia) =
        insert_load(world, params, &n, &omega, centre, centre_vel);

    // The links, hook → beads → attachment.
    let mut nodes: Vec<(RigidBodyHandle, DVec3)> = vec![(uav, to_glam(&params.suspension_point))];
    nodes.extend(beads.iter().map(|&b| (b, DVec3::ZERO)));
    nodes.push((load, to_glam(&attachment)));
    let links: Vec<ImpulseJointHandle> = nodes
        .windows(2)
        .enumerate()
        .map(|(j, w)| {
            let ((b1, a1), (b2, a2)) = (w[0], w[1]);
            let joint = match &elastic {
                None => {
                    RopeJointBuilder::new(rest[j])
                        .local_anchor1(a1)
                        .local_anchor2(a2)
                        .contacts_enabled(false)
                        .build()
                        .data
                }
                Some(e) => {
                    let (kj, cj) = e[j];
                    let mut joint = GenericJointBuilder::new(JointAxesMask::empty())
                        .coupled_axes(JointAxesMask::LIN_AXES)
                        .motor_position(JointAxis::LinX, rest[j], kj, cj)
                        .motor_model(JointAxis::LinX, MotorModel::ForceBased)
                        .local_anchor1(a1)
                        .local_anchor2(a2)
                        .contacts_enabled(false)
                        .build();
                    // The spring only pulls (our rapier patch's one-sided motor): slack when
                    // shorter than its rest length, and never a push from its damper.
                    joint.motors[JointAxis::LinX as usize].min_force = 0.0;
                    joint
                }
            };
            world.impulse_joints.insert(b1, b2, joint, true)
        })
        .collect();
    let bodies = FormBodies {
        previous_raw: vec![DVec3::ZERO; beads.len()],
        beads,
        rest,
        elastic,
        attachment,
        bead_mass,
        load_inertia,
    };
    let vehicle = Vehicle {
        uav,
        load,
        cable: *links.last().expect("a cable has a link"),
        load_anchor: attachment,
    };
    (vehicle, bodies)
}

/// Adds the load tied to the cable's end at `end` (moving at `end_vel`, the cable along `n`
/// turning at `omega`): its centre of mass beyond the attachment along the cable. Returns its
/// handle, the attachment in its frame and its principal inertia.
fn insert_load(
    world: &mut PhysicsWorld,
    params: &Params,
    n: &Vector3<f64>,
    omega: &Vector3<f64>,
    end: Vector3<f64>,
    end_vel: Vector3<f64>,
) -> (RigidBodyHandle, Vector3<f64>, Vector3<f64>) {
    let (attachment, load_inertia, rotation) = match &params.form.rigid_load {
        Some(r) => {
            // Turn the body so that attachment → centre of mass points along the cable.
            let down = -r.attachment.normalize();
            let rot = Rotation3::rotation_between(&down, n).unwrap_or_else(|| {
                Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
            (r.attachment, r.inertia, rot.into_inner())
        }
        None => (
            Vector3::zeros(),
            Vector3::repeat(params.load_inertia),
            Matrix3::identity(),
        ),
    };
    let arm = n * attachment.norm();
    let mut body = RigidBodyBuilder::dynamic()
        .translation(to_glam(&(end + arm)))
        .linvel(to_glam(&(end_vel + omega.cross(&arm))))
        .angvel(to_glam(omega))
        .additional_mass_properties(MassProperties::new(
            DVec3::ZERO,
            params.load_mass,
            to_glam(&load_inertia),
        ))
        .can_sleep(false)
        .linear_damping(0.0)
        .angular_damping(0.0)
        .build();
    body.set_rotation(rotation_to_quat(&rotation), true);
    (world.bodies.insert(body), attachment, load_inertia)
}

impl FormBodies {
    /// The cable's nodes in the world [m]: the hook, the beads, the attachment on the load.
    pub fn nodes(
        &self,
        world: &PhysicsWorld,
        load: RigidBodyHandle,
        hook: &Vector3<f64>,
    ) -> Vec<Vector3<f64>> {
        let mut out = Vec::with_capacity(self.beads.len() + 2);
        out.push(*hook);
        out.extend(
            self.beads
                .iter()
                .map(|&b| to_na(world.bodies[b].translation())),
        );
        out.push(self.attachment_world(world, load));
        out
    }

    /// The attachment on the load, in the world [m].
    pub fn attachment_world(&self, world: &PhysicsWorld, load: RigidBodyHandle) -> Vector3<f64> {
        let body = &world.bodies[load];
        to_na(body.position().transform_point(to_glam(&self.attachment)))
    }

    /// Before an engine step: the beads' raw velocities, kept for the staggered velocities.
    pub fn before_engine_step(&mut self, world: &PhysicsWorld) {
        for (v, &b) in self.previous_raw.iter_mut().zip(&self.beads) {
            *v = world.bodies[b].linvel();
        }
    }

    /// The cable's path length through its nodes less its rest length [m]: its stretch
    /// (negative while a link is slack).
    pub fn stretch(&self, nodes: &[Vector3<f64>]) -> f64 {
        let path: f64 = nodes.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        path - self.rest.iter().sum::<f64>()
    }

    /// The springs' energy `Σ ½ k_j s_j²` over the stretched links [J].
    pub fn spring_energy(&self, nodes: &[Vector3<f64>]) -> f64 {
        let Some(e) = &self.elastic else {
            return 0.0;
        };
        nodes
            .windows(2)
            .zip(&self.rest)
            .zip(e)
            .map(|((w, r), (k, _))| {
                let s = ((w[1] - w[0]).norm() - r).max(0.0);
                0.5 * k * s * s
            })
            .sum()
    }
}
