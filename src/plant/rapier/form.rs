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
//!   series are the cable's `k` and `c`), switched on while the link is longer than its rest
//!   length and off below it: slack below, spring-damper above. rapier's motor is implicit, so
//!   a stiff cable stays stable at any step (and is damped a little by the scheme itself).
//! - **Start.** The cable hangs straight along the swing direction at the static stretch of a
//!   hover (each link stretched by the weight below it), the load beyond the attachment along
//!   the same line, and all of it turns about the hook with the swing's rate: the paper's
//!   initial state, whose load is at the hook-to-centre-of-mass distance of a static hover.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rapier3d_f64::math::{Pose, Vector as DVec3};
use rapier3d_f64::prelude::{
    GenericJointBuilder, ImpulseJointHandle, JointAxesMask, JointAxis, MassProperties, MotorModel,
    PhysicsWorld, RigidBodyBuilder, RigidBodyHandle, RopeJointBuilder, SphericalJointBuilder,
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
    /// The links, from the hook down: hook-bead 1, …, bead N-load (one link without beads).
    pub links: Vec<ImpulseJointHandle>,
    /// Each link's rest length [m].
    pub rest: Vec<f64>,
    /// Each link's stiffness [N/m] and damping [N·s/m], for an elastic cable.
    pub elastic: Option<Vec<(f64, f64)>>,
    /// Whether each elastic link's spring is on (the link is stretched).
    pub stretched: Vec<bool>,
    /// The cable's attachment on the load, in the load's frame [m] (0: its centre).
    pub attachment: Vector3<f64>,
    /// Each bead's mass [kg].
    pub bead_mass: f64,
    /// The load's principal inertia [kg·m²] (its own frame).
    pub load_inertia: Vector3<f64>,
    /// The beads' raw (engine) velocities before the last engine step, for the staggered
    /// velocities (`RapierOptions::staggered_velocities`).
    pub previous_raw: Vec<DVec3>,
    /// The cable is a multibody of rods (an inextensible cable with mass): its bodies move in
    /// the multibody's joint coordinates.
    pub multibody: bool,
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
    if beads_n > 0 && form.cable.stiffness.is_none() {
        return insert_rods(world, params, &k, initial, beads_n, uav);
    }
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
                    GenericJointBuilder::new(JointAxesMask::empty())
                        .coupled_axes(JointAxesMask::LIN_AXES)
                        .motor_position(JointAxis::LinX, rest[j], kj, cj)
                        .motor_model(JointAxis::LinX, MotorModel::ForceBased)
                        .local_anchor1(a1)
                        .local_anchor2(a2)
                        .contacts_enabled(false)
                        .build()
                }
            };
            world.impulse_joints.insert(b1, b2, joint, true)
        })
        .collect();
    let stretched = vec![true; if elastic.is_some() { links.len() } else { 0 }];
    let bodies = FormBodies {
        previous_raw: vec![DVec3::ZERO; beads.len()],
        beads,
        rest,
        elastic,
        stretched,
        attachment,
        bead_mass,
        load_inertia,
        links: links.clone(),
        multibody: false,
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

/// An inextensible cable with mass as a multibody (docs/model_form.md 3): `n` rods of length
/// `l/n` and mass `μ l/n` (inertia `m a²/12` about every axis: exact across the rod, and a
/// spin about its own axis that no joint force can drive), joined end to end by spherical
/// joints, the first to the hook, the last to the load's attachment, the UAV the root. The
/// multibody solves the chain in its joint coordinates, so its links keep their lengths
/// exactly at any mass ratio, where an impulse chain of light beads between a heavy UAV and
/// load does not converge (docs/model_form.md 3 has the measurements).
fn insert_rods(
    world: &mut PhysicsWorld,
    params: &Params,
    k: &Kinematics,
    initial: &State,
    n_rods: usize,
    uav: RigidBodyHandle,
) -> (Vehicle, FormBodies) {
    let n = k.cable_direction;
    let n_dot = k.swing_jacobian * initial.swing_rates();
    let omega = n.cross(&n_dot);
    let (hook, hook_vel) = (k.suspension_point, k.suspension_point_velocity);
    let along = |d: f64| (hook + n * d, hook_vel + omega.cross(&(n * d)));
    let a = params.cable_length / n_rods as f64;
    let rod_mass = params.form.cable.mass(params.cable_length) / n_rods as f64;
    // The rods' frame: body z along the cable.
    let rod_rot = Rotation3::rotation_between(&Vector3::z(), &n)
        .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI))
        .into_inner();
    let mut rods = Vec::with_capacity(n_rods);
    for j in 0..n_rods {
        let (x, v) = along((j as f64 + 0.5) * a);
        let mut body = RigidBodyBuilder::dynamic()
            .translation(to_glam(&x))
            .linvel(to_glam(&v))
            .angvel(to_glam(&omega))
            .additional_mass_properties(MassProperties::new(
                DVec3::ZERO,
                rod_mass,
                DVec3::splat(rod_mass * a * a / 12.0),
            ))
            .can_sleep(false)
            .linear_damping(0.0)
            .angular_damping(0.0)
            .build();
        body.set_rotation(rotation_to_quat(&rod_rot), true);
        rods.push(world.bodies.insert(body));
    }
    let (end, end_vel) = along(params.cable_length);
    let (load, attachment, load_inertia) = insert_load(world, params, &n, &omega, end, end_vel);

    // Joints: each one's first frame turned so that its zero coordinates are the bodies' poses
    // now (a multibody places its links from its joint coordinates, not from their poses).
    let half = DVec3::new(0.0, 0.0, 0.5 * a);
    let mut parents = vec![uav];
    parents.extend(rods.iter().copied());
    let mut children = rods.clone();
    children.push(load);
    let mut links = Vec::with_capacity(children.len());
    for (i, (&parent, &child)) in parents.iter().zip(&children).enumerate() {
        let anchor1 = if i == 0 {
            to_glam(&params.suspension_point)
        } else {
            half
        };
        let anchor2 = if i == n_rods {
            to_glam(&attachment)
        } else {
            -half
        };
        let r1 = *world.bodies[parent].rotation();
        let r2 = *world.bodies[child].rotation();
        let frame1 = Pose::from_parts(anchor1, (r1.inverse() * r2).normalize());
        let joint = SphericalJointBuilder::new()
            .local_frame1(frame1)
            .local_anchor2(anchor2)
            .contacts_enabled(false);
        let handle = world
            .multibody_joints
            .insert(parent, child, joint, true)
            .expect("a chain is a tree");
        links.push(handle);
    }
    // No joint damping (rapier gives spherical multibody joints 0.1 by default), and the
    // bodies' velocities as joint velocities: the root's free joint takes the UAV's, the first
    // rod turns relative to the UAV, the rest of the line moves rigidly with it.
    let uav_ang = world.bodies[uav].angvel();
    let uav_lin = world.bodies[uav].linvel();
    let r_uav = *world.bodies[uav].rotation();
    let frame1_rot = (r_uav.inverse() * *world.bodies[rods[0]].rotation()).normalize();
    if let Some((mb, _)) = world.multibody_joints.get_mut(links[0]) {
        mb.damping_mut().fill(0.0);
        let mut v = mb.generalized_velocity_mut();
        v.fill(0.0);
        for i in 0..3 {
            v[i] = uav_lin[i];
            v[3 + i] = uav_ang[i];
        }
        // The first joint's angular velocity, in its first frame's axes.
        let rel = (r_uav * frame1_rot).inverse() * (to_glam(&omega) - uav_ang);
        for i in 0..3 {
            v[6 + i] = rel[i];
        }
    }
    let bodies = FormBodies {
        previous_raw: vec![DVec3::ZERO; rods.len()],
        beads: rods,
        rest: vec![a; n_rods],
        elastic: None,
        stretched: Vec::new(),
        attachment,
        bead_mass: rod_mass,
        load_inertia,
        links: Vec::new(),
        multibody: true,
    };
    let vehicle = Vehicle {
        uav,
        load,
        // A multibody has no impulse joint: the handle is never read for it.
        cable: ImpulseJointHandle::invalid(),
        load_anchor: attachment,
    };
    (vehicle, bodies)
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
        if self.multibody {
            // The rods' lower ends but the last's (the attachment).
            let n = self.beads.len();
            out.extend(self.beads[..n - 1].iter().zip(&self.rest).map(|(&b, a)| {
                let body = &world.bodies[b];
                to_na(
                    body.position()
                        .transform_point(DVec3::new(0.0, 0.0, 0.5 * a)),
                )
            }));
        } else {
            out.extend(
                self.beads
                    .iter()
                    .map(|&b| to_na(world.bodies[b].translation())),
            );
        }
        out.push(self.attachment_world(world, load));
        out
    }

    /// The attachment on the load, in the world [m].
    pub fn attachment_world(&self, world: &PhysicsWorld, load: RigidBodyHandle) -> Vector3<f64> {
        let body = &world.bodies[load];
        to_na(body.position().transform_point(to_glam(&self.attachment)))
    }

    /// Before an engine step: each elastic link's spring on while it is longer than its rest
    /// length, off below (only the links that change are touched: a change marks the joint
    /// modified, which rebuilds rapier's joint caches), and the beads' raw velocities kept.
    pub fn before_engine_step(
        &mut self,
        world: &mut PhysicsWorld,
        hook: &Vector3<f64>,
        load: RigidBodyHandle,
    ) {
        for (v, &b) in self.previous_raw.iter_mut().zip(&self.beads) {
            *v = world.bodies[b].linvel();
        }
        if self.elastic.is_none() {
            return;
        }
        let nodes = self.nodes(world, load, hook);
        for j in 0..self.links.len() {
            let on = (nodes[j + 1] - nodes[j]).norm() > self.rest[j];
            if on != self.stretched[j] {
                self.stretched[j] = on;
                if let Some(joint) = world.impulse_joints.get_mut(self.links[j], false) {
                    joint.data.motor_axes = if on {
                        JointAxesMask::LIN_X
                    } else {
                        JointAxesMask::empty()
                    };
                }
            }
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
