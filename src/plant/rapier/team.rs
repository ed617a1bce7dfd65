//! rapier's team: N UAV bodies, one load body and N rope joints, each from a vehicle's hook to
//! the load (docs/team.md 3.2). Built like the one-vehicle world (the same UAV bodies, the
//! same rotor forces at the mid-step attitude, the same leapfrog reading of rapier's
//! velocities), with nothing of the analytic model used while stepping.
//!
//! The cables are ropes: rapier's spherical joint has coincident anchors, so the one-vehicle
//! plant makes the load body itself the cable's rod, which only one cable can be; and rapier
//! limits a coupled distance only from above. A taut rope is the paper's link; a cable that
//! would push goes slack instead, which the analytic team model (rigid links) cannot show.

use nalgebra::Vector3;
use rapier3d_f64::math::{Rotation as DQuat, Vector as DVec3};
use rapier3d_f64::prelude::{
    MassProperties, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle, RopeJointBuilder,
};

use super::{
    empty_world, quat_to_rotation, to_glam, to_na, uav_body, uav_wrench, vehicle_state,
    RapierOptions, RapierPlant,
};
use crate::model::team::{self, TeamParams, TeamState};
use crate::model::{Energy, ExternalWrench, Kinematics, State};
use crate::plant::team::{check_team_domain, model_tensions, TeamInput, TeamPlant};
use crate::plant::PlantError;
use uosl_controllers::kinematics::wrap_angle;

/// The bodies' raw velocities (rapier's own, half a substep behind): per UAV linear and
/// angular (world), and the load's linear.
#[derive(Clone, Debug)]
struct Velocities {
    uav_lin: Vec<DVec3>,
    uav_ang: Vec<DVec3>,
    load_lin: DVec3,
    load_ang: DVec3,
}

impl Velocities {
    fn map2(&self, o: &Self, f: impl Fn(DVec3, DVec3) -> DVec3) -> Self {
        let zip = |a: &[DVec3], b: &[DVec3]| a.iter().zip(b).map(|(x, y)| f(*x, *y)).collect();
        Self {
            uav_lin: zip(&self.uav_lin, &o.uav_lin),
            uav_ang: zip(&self.uav_ang, &o.uav_ang),
            load_lin: f(self.load_lin, o.load_lin),
            load_ang: f(self.load_ang, o.load_ang),
        }
    }
}

/// N vehicles and their shared load as rapier rigid bodies on ropes.
pub struct RapierTeamPlant {
    params: TeamParams,
    options: RapierOptions,
    world: Box<PhysicsWorld>,
    uavs: Vec<RigidBodyHandle>,
    load: RigidBodyHandle,
    /// Where each cable is tied on the load, in its frame [m] (its centre, for a point load).
    attachments: Vec<Vector3<f64>>,
    /// Whether the load is a rigid body (else a point, whose attitude means nothing).
    rigid: bool,
    last_yaw: Vec<f64>,
    /// Raw velocities at the start of the last engine step, and its length [s].
    previous: Option<(Velocities, f64)>,
    reported: Vec<State>,
    tensions: Vec<Vector3<f64>>,
    input_work: f64,
    steps: u64,
    time: f64,
}

impl RapierTeamPlant {
    /// The world at `initial` (NED gravity, no colliders, nothing can sleep). `options` are
    /// the one-vehicle plant's, its cable kind aside (a team's cables are ropes).
    pub fn new(params: TeamParams, initial: &TeamState, options: RapierOptions) -> Self {
        let members = team::members(&params, initial);
        let states: Vec<State> = members.iter().map(|m| m.state).collect();
        // No step has happened yet: the tensions at t = 0 are the model's at zero input.
        let tensions = model_tensions(&params, initial, &TeamInput::zero(params.len()));
        let inertia = Vector3::repeat(params.vehicles[0].load_inertia);
        let at_centre = vec![Vector3::zeros(); params.len()];
        let mut plant = Self::build(
            params,
            (initial.load_position(), initial.load_velocity()),
            inertia,
            at_centre,
            &states,
            options,
        );
        plant.tensions = tensions;
        plant
    }

    /// The team with a rigid shared load (docs/team.md 3.5): the load at rest at
    /// `load_position`, its frame along the NED axes, each cable tied at its attachment, the
    /// vehicles at `states` (their hover, `model::team::hover_states`).
    pub fn with_rigid_load(
        params: TeamParams,
        load_position: Vector3<f64>,
        rigid: &team::SharedRigidLoad,
        states: &[State],
        options: RapierOptions,
    ) -> Self {
        let mut plant = Self::build(
            params,
            (load_position, Vector3::zeros()),
            rigid.inertia,
            rigid.attachments.clone(),
            states,
            options,
        );
        plant.rigid = true;
        plant
    }

    /// The world: the load (`motion` its position and velocity), the UAVs at `states`, a rope
    /// from each hook to its attachment on the load.
    fn build(
        params: TeamParams,
        motion: (Vector3<f64>, Vector3<f64>),
        inertia: Vector3<f64>,
        attachments: Vec<Vector3<f64>>,
        states: &[State],
        options: RapierOptions,
    ) -> Self {
        let lead = &params.vehicles[0];
        let mut world = empty_world(lead, &options);
        let load = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(to_glam(&motion.0))
                .linvel(to_glam(&motion.1))
                .additional_mass_properties(MassProperties::new(
                    DVec3::ZERO,
                    params.load_mass,
                    to_glam(&inertia),
                ))
                .can_sleep(false)
                .linear_damping(0.0)
                .angular_damping(0.0)
                .build(),
        );
        let mut uavs = Vec::with_capacity(params.len());
        for ((v, s), a) in params.vehicles.iter().zip(states).zip(&attachments) {
            let k = Kinematics::new(v, s);
            let uav = world.bodies.insert(uav_body(v, s, &k));
            let rope = RopeJointBuilder::new(v.cable_length)
                .local_anchor1(to_glam(&v.suspension_point))
                .local_anchor2(to_glam(a))
                .contacts_enabled(false);
            world.impulse_joints.insert(uav, load, rope, true);
            uavs.push(uav);
        }
        let reported = states.to_vec();
        Self {
            last_yaw: reported.iter().map(|s| s.q[5]).collect(),
            tensions: vec![Vector3::zeros(); params.len()],
            reported,
            params,
            options,
            world: Box::new(world),
            uavs,
            load,
            attachments,
            rigid: false,
            previous: None,
            input_work: 0.0,
            steps: 0,
            time: 0.0,
        }
    }

    /// Holds every UAV still (fixed bodies), for checks of the load's own motion against
    /// closed forms.
    pub fn with_uavs_held(mut self) -> Self {
        for &h in &self.uavs {
            let body = &mut self.world.bodies[h];
            body.set_linvel(DVec3::ZERO, true);
            body.set_angvel(DVec3::ZERO, true);
            body.set_body_type(rapier3d_f64::prelude::RigidBodyType::Fixed, true);
        }
        self
    }

    /// Sets the load moving (before the first step): its velocity [m/s] and angular velocity
    /// [rad/s], world axes.
    pub fn with_load_motion(mut self, velocity: Vector3<f64>, angular: Vector3<f64>) -> Self {
        let body = &mut self.world.bodies[self.load];
        body.set_linvel(to_glam(&velocity), true);
        body.set_angvel(to_glam(&angular), true);
        self
    }

    /// Where each cable ends on the load [m], NED, and that point's velocity [m/s].
    fn cable_end_motion(&self, v: &Velocities) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let load = &self.world.bodies[self.load];
        let r = quat_to_rotation(load.rotation());
        let (x, w) = (to_na(load.translation()), to_na(v.load_ang));
        self.attachments
            .iter()
            .map(|a| {
                let arm = r * a;
                (x + arm, to_na(v.load_lin) + w.cross(&arm))
            })
            .collect()
    }

    fn raw(&self) -> Velocities {
        let b = &self.world.bodies;
        Velocities {
            uav_lin: self.uavs.iter().map(|&h| b[h].linvel()).collect(),
            uav_ang: self.uavs.iter().map(|&h| b[h].angvel()).collect(),
            load_lin: b[self.load].linvel(),
            load_ang: b[self.load].angvel(),
        }
    }

    fn set_raw(&mut self, v: &Velocities) {
        for (i, &h) in self.uavs.iter().enumerate() {
            let body = &mut self.world.bodies[h];
            body.set_linvel(v.uav_lin[i], true);
            body.set_angvel(v.uav_ang[i], true);
        }
        let load = &mut self.world.bodies[self.load];
        load.set_linvel(v.load_lin, true);
        load.set_angvel(v.load_ang, true);
    }

    /// Velocities at the current time: the raw ones moved forward by `a h_sub/2`, as the
    /// one-vehicle plant reads them (`RapierOptions::staggered_velocities`).
    fn velocities(&self) -> Velocities {
        let raw = self.raw();
        match (self.options.staggered_velocities, &self.previous) {
            (true, Some((prev, h))) => {
                let k = 0.5 * self.substep(*h) / h;
                raw.map2(prev, |u, p| u + (u - p) * k)
            }
            _ => raw,
        }
    }

    fn substep(&self, h: f64) -> f64 {
        h / self.options.substeps.max(1) as f64
    }

    /// Sets every body's user force for one engine step of `h`; returns each UAV's force and
    /// torque (world axes).
    fn apply_forces(&mut self, input: &TeamInput, h: f64, v: &Velocities) -> Vec<(DVec3, DVec3)> {
        let mut out = Vec::with_capacity(self.uavs.len());
        for (i, &handle) in self.uavs.iter().enumerate() {
            let q_now = *self.world.bodies[handle].rotation();
            let q_force = if self.options.midpoint_forces {
                (DQuat::from_scaled_axis(v.uav_ang[i] * (0.5 * h)) * q_now).normalize()
            } else {
                q_now
            };
            let ext = ExternalWrench {
                uav_force: input.uav_force[i],
                uav_torque: input.uav_torque[i],
                load_force: Vector3::zeros(),
            };
            let (f, t) = uav_wrench(
                &self.params.vehicles[i],
                q_force,
                &input.rotor_thrusts[i],
                &ext,
            );
            RapierPlant::set_user_wrench(&mut self.world.bodies, handle, f, t);
            out.push((f, t));
        }
        let f_load = to_glam(&input.load_force);
        RapierPlant::set_user_wrench(&mut self.world.bodies, self.load, f_load, DVec3::ZERO);
        out
    }

    /// One engine step of `h`; a body that rapier sets aside (its quarantine) is a divergence.
    fn engine_step(&mut self, h: f64) -> Result<(), PlantError> {
        self.world.integration_parameters.dt = h;
        self.world.step();
        if self.world.quarantine().bodies().is_empty() {
            Ok(())
        } else {
            Err(PlantError::Diverged {
                plant: "rapier",
                time: self.time,
            })
        }
    }

    /// Before the first step: v(−h/2) = v(0) − a(0) h/2, a(0) from a trial engine step.
    fn stagger(&mut self, input: &TeamInput, h: f64) -> Result<(), PlantError> {
        let v0 = self.raw();
        let handles: Vec<RigidBodyHandle> = self.uavs.iter().copied().chain([self.load]).collect();
        let poses: Vec<_> = handles
            .iter()
            .map(|&b| *self.world.bodies[b].position())
            .collect();
        self.apply_forces(input, h, &v0);
        self.engine_step(h)?;
        let v1 = self.raw();
        for (&b, pose) in handles.iter().zip(poses) {
            self.world.bodies[b].set_position(pose, true);
        }
        let k = 0.5 * self.substep(h) / h;
        self.set_raw(&v0.map2(&v1, |a, b| a - (b - a) * k));
        Ok(())
    }

    fn read_states(&self) -> Vec<State> {
        let v = self.velocities();
        let ends = self.cable_end_motion(&v);
        self.uavs
            .iter()
            .enumerate()
            .map(|(i, &h)| {
                let b = &self.world.bodies[h];
                vehicle_state(
                    &self.params.vehicles[i],
                    b.rotation(),
                    b.translation(),
                    self.last_yaw[i],
                    to_na(v.uav_lin[i]),
                    to_na(v.uav_ang[i]),
                    Some(ends[i]),
                )
            })
            .collect()
    }
}

impl TeamPlant for RapierTeamPlant {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn vehicles(&self) -> usize {
        self.uavs.len()
    }

    fn states(&self) -> Vec<State> {
        self.reported.clone()
    }

    fn load_position(&self) -> Vector3<f64> {
        to_na(self.world.bodies[self.load].translation())
    }

    fn load_velocity(&self) -> Vector3<f64> {
        to_na(self.velocities().load_lin)
    }

    fn cable_tensions(&self) -> Vec<Vector3<f64>> {
        self.tensions.clone()
    }

    fn cable_ends(&self) -> Vec<Vector3<f64>> {
        self.cable_end_motion(&self.velocities())
            .into_iter()
            .map(|(p, _)| p)
            .collect()
    }

    fn load_attitude(&self) -> Option<Vector3<f64>> {
        self.rigid.then(|| {
            crate::model::kinematics::euler_from_rotation(&quat_to_rotation(
                self.world.bodies[self.load].rotation(),
            ))
        })
    }

    /// Each rope's hook-load distance, taut while it pulls the load with more than
    /// [`super::ROPE_TAUT_PULL`] of the load's weight (the one-vehicle rule, on each cable's
    /// force from its UAV's momentum balance).
    fn cables(&self) -> Vec<Option<crate::plant::CableReport>> {
        let ends = self.cable_ends();
        let weight = self.params.load_mass * self.params.gravity;
        self.reported
            .iter()
            .zip(&self.params.vehicles)
            .zip(self.tensions.iter().zip(&ends))
            .map(|((s, v), (t, end))| {
                let hook = s.uav_position()
                    + crate::model::kinematics::body_to_inertial(&s.attitude())
                        * v.suspension_point;
                let d = end - hook;
                Some(crate::plant::CableReport {
                    taut: -t.dot(&d) / d.norm().max(f64::MIN_POSITIVE)
                        > super::ROPE_TAUT_PULL * weight,
                    distance: d.norm(),
                })
            })
            .collect()
    }

    fn energy(&self) -> (Energy, f64) {
        let g = self.params.gravity;
        let v = self.velocities();
        let p = &self.params;
        let xp = self.load_position();
        let mut kinetic = 0.5 * p.load_mass * to_na(v.load_lin).norm_squared();
        let mut potential = -g * p.load_mass * xp.z;
        for (i, s) in self.reported.iter().enumerate() {
            let veh = &p.vehicles[i];
            let k = Kinematics::new(veh, s);
            let w = k.body_rate;
            kinetic += 0.5 * veh.uav_mass * s.uav_velocity().norm_squared()
                + 0.5 * w.dot(&veh.uav_inertia.component_mul(&w));
            potential -= g * veh.uav_mass * s.q[2];
        }
        (Energy { kinetic, potential }, self.input_work)
    }

    fn step(&mut self, input: &TeamInput, dt: f64) -> Result<(), PlantError> {
        if !input.is_finite() || input.rotor_thrusts.len() != self.uavs.len() {
            return Err(PlantError::InputNotFinite {
                plant: "rapier",
                time: self.time,
            });
        }
        let n = self.options.engine_steps.max(1);
        let h = dt / n as f64;
        if self.steps == 0 && self.options.staggered_velocities {
            self.stagger(input, h)?;
        }
        let start = self.velocities();
        let mut mean_force = vec![DVec3::ZERO; self.uavs.len()];
        let f_load = to_glam(&input.load_force);
        let mut v1 = start.clone();
        for _ in 0..n {
            let v0 = v1;
            let raw0 = self.raw();
            let wrenches = self.apply_forces(input, h, &v0);
            self.engine_step(h)?;
            self.previous = Some((raw0, h));
            v1 = self.velocities();
            // The held forces' work over the engine step (trapezoidal rule on their power).
            let mut power = f_load.dot(v0.load_lin + v1.load_lin);
            for (i, (f, t)) in wrenches.iter().enumerate() {
                power +=
                    f.dot(v0.uav_lin[i] + v1.uav_lin[i]) + t.dot(v0.uav_ang[i] + v1.uav_ang[i]);
                mean_force[i] += *f * (h / dt);
            }
            self.input_work += 0.5 * h * power;
        }
        // Each cable's mean force on the load over the step, from its UAV's momentum balance:
        // F_t,i = f_i + m_i g e3 − m_i Δξ̇_i/Δt (docs/team.md 3.2).
        self.tensions = self
            .params
            .vehicles
            .iter()
            .enumerate()
            .map(|(i, veh)| {
                to_na(mean_force[i]) + Vector3::z() * (veh.uav_mass * veh.gravity)
                    - to_na(v1.uav_lin[i] - start.uav_lin[i]) * (veh.uav_mass / dt)
            })
            .collect();
        self.steps += 1;
        self.time = self.steps as f64 * dt;
        for (i, &h) in self.uavs.iter().enumerate() {
            let q = self.world.bodies[h].rotation();
            let yaw = (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
            self.last_yaw[i] += wrap_angle(yaw - self.last_yaw[i]);
        }
        let now = self.read_states();
        let before = std::mem::replace(&mut self.reported, now);
        check_team_domain(
            "rapier",
            self.time,
            &self.reported,
            &before,
            dt,
            &self.load_velocity(),
            self.input_work,
        )
    }
}
