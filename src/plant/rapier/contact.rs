//! The rapier plant's colliders (docs/contact.md 3): parry3d shapes for the ground, the
//! obstacles, the load and the UAV's gear and frame, and the load's contact read back from the
//! narrow phase after each step.
//!
//! - **Pairs.** Three collision groups: the surfaces (fixed), the load, the UAV. The surfaces
//!   touch the load and the UAV, and the load touches the UAV (the rope joint's contacts are
//!   on), so every pair that can touch does and nothing else is tested.
//! - **Coefficients.** The bodies' colliders carry friction 0 and restitution 0 and every
//!   collider combines by [`CoefficientCombineRule::Max`]: a contact takes the surface's own μ
//!   and e, as the analytic plant does. Load against UAV is then frictionless and inelastic.
//! - **Mass.** The bodies' colliders have density 0: the masses and inertias stay the ones the
//!   plant gave the bodies.
//! - **Orientation.** The load's rotations are locked, so its shape stays upright: it translates
//!   as the point mass of the paper's model does, and cannot roll or tip over.

use nalgebra::Vector3;
use rapier3d_f64::math::{Pose, Rotation as DQuat, Vector as DVec3};
use rapier3d_f64::prelude::{
    CoefficientCombineRule, ColliderBuilder, ColliderHandle, Group, InteractionGroups,
    InteractionTestMode, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};

use crate::contact::{
    frame_half_extents, ContactReport, GearPart, LoadContact, LoadShape, Terrain, SLIDE_SPEED_M_S,
};
use crate::model::Params;

use super::{to_glam, to_na};

/// Half-extents of the ground's slab [m]: 10 km square, 1 m thick.
pub const GROUND_SLAB_HALF_EXTENTS: [f64; 3] = [1e4, 1e4, 1.0];

/// The colliders of a rapier plant with contact, and the load's contact after the last step.
#[derive(Clone, Debug)]
pub(super) struct Colliders {
    /// The load's collider.
    load: ColliderHandle,
    /// The surfaces' colliders (ground first, then the obstacles in order).
    surfaces: Vec<ColliderHandle>,
    /// The surfaces.
    pub terrain: Terrain,
    /// The load's contact after the last step.
    pub report: ContactReport,
    /// The surfaces' force on the load over the last engine step [N], world (NED): normal and
    /// friction.
    pub force: Vector3<f64>,
}

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

const SURFACES: Group = Group::GROUP_1;
const LOAD: Group = Group::GROUP_2;
const UAV: Group = Group::GROUP_3;

/// A body's collider: no friction, no restitution, no mass of its own, combining by the maximum.
fn body_collider(b: ColliderBuilder, member: Group, filter: Group) -> ColliderBuilder {
    b.density(0.0)
        .friction(0.0)
        .restitution(0.0)
        .friction_combine_rule(CoefficientCombineRule::Max)
        .restitution_combine_rule(CoefficientCombineRule::Max)
        .collision_groups(groups(member, filter))
}

impl Colliders {
    /// Adds the surfaces of `terrain` and the colliders of the vehicle `params` (UAV `uav`, load
    /// `load`) to `world`, and locks the load's rotations.
    pub fn insert(
        world: &mut PhysicsWorld,
        params: &Params,
        terrain: &Terrain,
        uav: RigidBodyHandle,
        load: RigidBodyHandle,
    ) -> Self {
        let fixed = world.bodies.insert(RigidBodyBuilder::fixed().build());
        let surface = |b: ColliderBuilder, friction: f64, restitution: f64| {
            b.friction(friction)
                .restitution(restitution)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .restitution_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(groups(SURFACES, LOAD | UAV))
        };
        let mut surfaces = Vec::new();
        if let Some((height, s)) = terrain.ground {
            // A slab, not a half-space: a half-space's bounding box is unbounded, so the broad
            // phase would pair it with every collider at every height and the narrow phase test
            // each pair every step; a slab's box pairs only what comes within the prediction
            // distance of it. Its top is the ground (NED: +z is down into it).
            let h = GROUND_SLAB_HALF_EXTENTS;
            let b = ColliderBuilder::cuboid(h[0], h[1], h[2]).translation(DVec3::new(
                0.0,
                0.0,
                height + h[2],
            ));
            let c = surface(b, s.friction, s.restitution).build();
            surfaces.push(
                world
                    .colliders
                    .insert_with_parent(c, fixed, &mut world.bodies),
            );
        }
        for o in &terrain.obstacles {
            let h = o.half_extents();
            let b = ColliderBuilder::cuboid(h.x, h.y, h.z).translation(to_glam(&o.center.into()));
            let c = surface(b, o.friction, o.restitution).build();
            surfaces.push(
                world
                    .colliders
                    .insert_with_parent(c, fixed, &mut world.bodies),
            );
        }
        let shape = match params.shapes.load {
            LoadShape::Sphere { radius } => ColliderBuilder::ball(radius),
            LoadShape::Box { size } => {
                ColliderBuilder::cuboid(0.5 * size[0], 0.5 * size[1], 0.5 * size[2])
            }
            // parry's cylinder runs along y: turned a quarter about x, its axis is z.
            LoadShape::Cylinder { radius, height } => {
                ColliderBuilder::cylinder(0.5 * height, radius).position(Pose::from_parts(
                    DVec3::ZERO,
                    DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
                ))
            }
        };
        let load_collider = world.colliders.insert_with_parent(
            body_collider(shape, LOAD, SURFACES | UAV).build(),
            load,
            &mut world.bodies,
        );
        for part in params.shapes.gear.parts() {
            let b = match part {
                GearPart::Foot(c, r) => ColliderBuilder::ball(r).translation(to_glam(&c)),
                GearPart::Skid(c, half, r) => {
                    ColliderBuilder::capsule_x(half, r).translation(to_glam(&c))
                }
            };
            let c = body_collider(b, UAV, SURFACES | LOAD).build();
            world
                .colliders
                .insert_with_parent(c, uav, &mut world.bodies);
        }
        let h = frame_half_extents(params.arm_length, params.aero.rotor_radius);
        let frame = body_collider(ColliderBuilder::cuboid(h.x, h.y, h.z), UAV, SURFACES | LOAD);
        world
            .colliders
            .insert_with_parent(frame.build(), uav, &mut world.bodies);
        let body = &mut world.bodies[load];
        body.lock_rotations(true, true);
        body.set_angvel(DVec3::ZERO, true);
        Self {
            load: load_collider,
            surfaces,
            terrain: terrain.clone(),
            report: ContactReport::default(),
            force: Vector3::zeros(),
        }
    }

    /// The load's contact before any step, from the geometry alone: resting when its shape's
    /// bottom at `load` is on a surface of `terrain` (within 1 µm), with no force known yet.
    pub fn before_any_step(&mut self, params: &Params, terrain: &Terrain, load: Vector3<f64>) {
        let on = terrain
            .resting_on(&load, params.shapes.load.half_height())
            .is_some();
        self.report = ContactReport {
            state: if on {
                LoadContact::Resting
            } else {
                LoadContact::Airborne
            },
            ..ContactReport::default()
        };
    }

    /// The load's contact after a step of `engine_dt` [s] (the narrow phase's last step): the
    /// summed normal impulse of its pairs with the surfaces over the step's length, the
    /// deepest point, and resting or sliding by the load's horizontal speed `load_velocity`.
    pub fn update(&mut self, world: &PhysicsWorld, engine_dt: f64, load_velocity: DVec3) {
        let mut impulse = 0.0;
        let mut depth: f64 = 0.0;
        let mut on_load = DVec3::ZERO;
        for pair in world.contact_pairs_with(self.load) {
            let (other, sign) = if pair.collider1 == self.load {
                (pair.collider2, -1.0)
            } else {
                (pair.collider1, 1.0)
            };
            if !self.surfaces.contains(&other) || !pair.has_any_active_contact() {
                continue;
            }
            impulse += pair.total_impulse_magnitude();
            for m in pair.manifolds() {
                for p in &m.points {
                    depth = depth.max(-p.dist);
                    // The step's normal impulse, and its friction impulse: the step's total
                    // (`tangent_impulse`, in the solver's tangent basis) along the world
                    // direction of the last substep's (`warmstart_tangent_world`).
                    let t = p.data.warmstart_tangent_world;
                    let total = p.data.tangent_impulse.norm();
                    let friction = if t.length() > 0.0 {
                        t * (total / t.length())
                    } else {
                        DVec3::ZERO
                    };
                    on_load += (m.data.normal * p.data.impulse + friction) * sign;
                }
            }
        }
        self.force = if engine_dt > 0.0 {
            to_na(on_load) / engine_dt
        } else {
            Vector3::zeros()
        };
        let normal_force = if engine_dt > 0.0 {
            impulse / engine_dt
        } else {
            0.0
        };
        let state = if impulse <= 0.0 {
            LoadContact::Airborne
        } else if to_na(load_velocity).xy().norm() > SLIDE_SPEED_M_S {
            LoadContact::Sliding
        } else {
            LoadContact::Resting
        };
        self.report = ContactReport {
            state,
            normal_force,
            penetration: if state.on_surface() { depth } else { 0.0 },
        };
    }
}
