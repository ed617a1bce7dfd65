//! Plants of several vehicles sharing one load (docs/team.md 3), behind one trait: the analytic
//! team model by RK4 ([`TeamAnalyticPlant`]), rapier's N bodies on N ropes
//! ([`super::rapier::RapierTeamPlant`]), and a team of one, which is today's plant unchanged
//! ([`OneVehicle`]). Every plant reports each vehicle in the paper's coordinates ([`State`]),
//! so the single-vehicle sensors, controllers and recorders read a member as they read a
//! vehicle alone.

use nalgebra::{DVector, Vector3};

use super::{check_domain, Plant, PlantError, PlantInput};
use crate::model::team::{self, TeamForces, TeamParams, TeamState};
use crate::model::{Energy, ExternalWrench, State};

/// What drives a team for one step: each vehicle's rotor thrusts and the external wrenches.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TeamInput {
    /// Each vehicle's rotor thrusts `F_1..F_4` [N] along its body −z.
    pub rotor_thrusts: Vec<[f64; 4]>,
    /// External force on each UAV at its CoM [N], NED.
    pub uav_force: Vec<Vector3<f64>>,
    /// External torque on each UAV [N·m], body axes.
    pub uav_torque: Vec<Vector3<f64>>,
    /// External force on the load [N], NED.
    pub load_force: Vector3<f64>,
}

impl TeamInput {
    /// An input of `n` vehicles, every thrust and force zero.
    pub fn zero(n: usize) -> Self {
        Self {
            rotor_thrusts: vec![[0.0; 4]; n],
            uav_force: vec![Vector3::zeros(); n],
            uav_torque: vec![Vector3::zeros(); n],
            load_force: Vector3::zeros(),
        }
    }

    /// Whether every thrust and force is finite (a plant refuses the step otherwise).
    pub fn is_finite(&self) -> bool {
        self.rotor_thrusts.iter().flatten().all(|f| f.is_finite())
            && self
                .uav_force
                .iter()
                .chain(&self.uav_torque)
                .all(|v| v.iter().all(|x| x.is_finite()))
            && self.load_force.iter().all(|x| x.is_finite())
    }

    /// Vehicle `i`'s share as a one-vehicle input (the load's force with it).
    pub fn vehicle(&self, i: usize) -> PlantInput {
        PlantInput {
            rotor_thrusts: self.rotor_thrusts[i],
            external: ExternalWrench {
                uav_force: self.uav_force[i],
                uav_torque: self.uav_torque[i],
                load_force: self.load_force,
            },
        }
    }
}

/// A team's plant: N vehicles and one load.
pub trait TeamPlant: Send {
    /// `"analytic"` or `"rapier"`.
    fn name(&self) -> &'static str;
    /// Number of vehicles.
    fn vehicles(&self) -> usize;
    /// Each vehicle's true state, in the paper's coordinates (its cable's swing angles).
    fn states(&self) -> Vec<State>;
    /// Load position [m], NED.
    fn load_position(&self) -> Vector3<f64>;
    /// Load velocity [m/s], NED.
    fn load_velocity(&self) -> Vector3<f64>;
    /// Each cable's force on the load [N], NED, averaged over the last step (at t = 0, the
    /// model's at zero input).
    fn cable_tensions(&self) -> Vec<Vector3<f64>>;
    /// Kinetic and potential energy now, and the inputs' work so far [J].
    fn energy(&self) -> (Energy, f64);
    /// Advances by `dt` with `input` held.
    fn step(&mut self, input: &TeamInput, dt: f64) -> Result<(), PlantError>;
    /// Where each cable ends on the load [m], NED: the load's centre, or a rigid load's
    /// attachment.
    fn cable_ends(&self) -> Vec<Vector3<f64>> {
        vec![self.load_position(); self.vehicles()]
    }
    /// A rigid load's attitude, ZYX Euler angles of its frame [rad]; `None` for a point load.
    fn load_attitude(&self) -> Option<Vector3<f64>> {
        None
    }
    /// Each cable's mode and hook-load distance, for cables that can go slack (rapier's
    /// ropes); `None` each for rigid links.
    fn cables(&self) -> Vec<Option<super::CableReport>> {
        vec![None; self.vehicles()]
    }
}

/// The team model (`crate::model::team`) integrated by classical RK4, the rotor thrusts held
/// along each body's axis through the step, as the one-vehicle analytic plant holds them.
#[derive(Clone, Debug)]
pub struct TeamAnalyticPlant {
    params: TeamParams,
    state: TeamState,
    members: Vec<State>,
    /// The members' kinematics at `state`: the next step's first stage.
    here: Option<Vec<team::MemberKinematics>>,
    tensions: Vec<Vector3<f64>>,
    input_work: f64,
    time: f64,
    steps: u64,
}

impl TeamAnalyticPlant {
    /// A plant at `initial`.
    pub fn new(params: TeamParams, initial: TeamState) -> Self {
        let n = params.len();
        let m = team::members(&params, &initial);
        let tensions = model_tensions(&params, &initial, &TeamInput::zero(n));
        Self {
            members: m.iter().map(|k| k.state).collect(),
            here: Some(m),
            params,
            state: initial,
            tensions,
            input_work: 0.0,
            time: 0.0,
            steps: 0,
        }
    }

    /// The team's generalized state.
    pub fn team_state(&self) -> &TeamState {
        &self.state
    }
}

/// The one-vehicle domain check ([`check_domain`]) of every vehicle of a team after a step from
/// `before` to `now`: the same bounds and singularities, failing the same way.
#[allow(clippy::too_many_arguments)] // one check, every fact it reads
pub(crate) fn check_team_domain(
    plant: &'static str,
    time: f64,
    now: &[State],
    before: &[State],
    dt: f64,
    load_velocity: &Vector3<f64>,
    input_work: f64,
) -> Result<(), PlantError> {
    for (s, was) in now.iter().zip(before) {
        check_domain(plant, time, s, was, dt, load_velocity, input_work, None)?;
    }
    Ok(())
}

/// The model's cable forces on the load at `s` under `input` [N]: what a plant reports before
/// its first step, when no step exists to measure them by (NaN outside the model's domain).
pub fn model_tensions(p: &TeamParams, s: &TeamState, input: &TeamInput) -> Vec<Vector3<f64>> {
    let m = team::members(p, s);
    team::accelerations_at(p, s, &m, &forces(p, &m, input))
        .map(|a| a.tensions)
        .unwrap_or_else(|_| vec![Vector3::repeat(f64::NAN); p.len()])
}

/// Forces on the bodies at the members' poses: each rotor wrench through its vehicle's mixer
/// (thrust along its body axis) plus the external wrenches.
fn forces(p: &TeamParams, m: &[team::MemberKinematics], input: &TeamInput) -> TeamForces {
    let mut f = TeamForces {
        uav_force: Vec::with_capacity(m.len()),
        uav_torque: Vec::with_capacity(m.len()),
        load_force: input.load_force,
    };
    for (i, (v, k)) in p.vehicles.iter().zip(m).enumerate() {
        let w = v.mixer().wrench(&input.rotor_thrusts[i]);
        f.uav_force
            .push(k.kinematics.rotation.column(2) * w.collective + input.uav_force[i]);
        f.uav_torque.push(w.torque + input.uav_torque[i]);
    }
    f
}

/// The power of `f` at the members' velocities and the load's [W].
fn power(m: &[team::MemberKinematics], f: &TeamForces, load_velocity: &Vector3<f64>) -> f64 {
    let mut p = f.load_force.dot(load_velocity);
    for (i, k) in m.iter().enumerate() {
        p += f.uav_force[i].dot(&k.state.uav_velocity())
            + f.uav_torque[i].dot(&k.kinematics.body_rate);
    }
    p
}

impl TeamPlant for TeamAnalyticPlant {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn vehicles(&self) -> usize {
        self.params.len()
    }

    fn states(&self) -> Vec<State> {
        self.members.clone()
    }

    fn load_position(&self) -> Vector3<f64> {
        self.state.load_position()
    }

    fn load_velocity(&self) -> Vector3<f64> {
        self.state.load_velocity()
    }

    fn cable_tensions(&self) -> Vec<Vector3<f64>> {
        self.tensions.clone()
    }

    fn energy(&self) -> (Energy, f64) {
        let m = team::members(&self.params, &self.state);
        (team::energy(&self.params, &m, &self.state), self.input_work)
    }

    fn step(&mut self, input: &TeamInput, dt: f64) -> Result<(), PlantError> {
        if !input.is_finite() || input.rotor_thrusts.len() != self.params.len() {
            return Err(PlantError::InputNotFinite {
                plant: "analytic",
                time: self.time,
            });
        }
        let p = &self.params;
        let diverged = PlantError::Diverged {
            plant: "analytic",
            time: self.time,
        };
        // RK4 on (q, q̇); the cable forces and the input power are averaged with the same
        // weights, so the tensions' sum is the load's momentum balance over the step.
        let (q0, qd0) = (self.state.q.clone(), self.state.qdot.clone());
        let mut acc_q = DVector::zeros(q0.len());
        let mut acc_qd = DVector::zeros(q0.len());
        let mut acc_t = vec![Vector3::zeros(); p.len()];
        let mut acc_w = 0.0;
        let mut stage = self.state.clone();
        for (j, (weight, next)) in [(1.0, 0.5), (2.0, 0.5), (2.0, 1.0), (1.0, 0.0)]
            .into_iter()
            .enumerate()
        {
            let m = match (j, self.here.take()) {
                (0, Some(here)) => here,
                _ => team::members(p, &stage),
            };
            let f = forces(p, &m, input);
            let a = team::accelerations_at(p, &stage, &m, &f).map_err(|_| diverged.clone())?;
            acc_q.axpy(weight, &stage.qdot, 1.0);
            acc_qd.axpy(weight, &a.qddot, 1.0);
            for (t, ti) in acc_t.iter_mut().zip(&a.tensions) {
                *t += ti * weight;
            }
            acc_w += weight * power(&m, &f, &stage.load_velocity());
            if j < 3 {
                stage = TeamState {
                    q: &q0 + &stage.qdot * (next * dt),
                    qdot: &qd0 + &a.qddot * (next * dt),
                };
            }
        }
        let before = std::mem::take(&mut self.members);
        self.state = TeamState {
            q: q0 + acc_q * (dt / 6.0),
            qdot: qd0 + acc_qd * (dt / 6.0),
        };
        self.tensions = acc_t.into_iter().map(|t| t / 6.0).collect();
        self.input_work += acc_w * dt / 6.0;
        self.steps += 1;
        self.time = self.steps as f64 * dt;
        if !self.state.is_finite() {
            return Err(diverged);
        }
        let m = team::members(p, &self.state);
        self.members = m.iter().map(|k| k.state).collect();
        self.here = Some(m);
        check_team_domain(
            "analytic",
            self.time,
            &self.members,
            &before,
            dt,
            &self.state.load_velocity(),
            self.input_work,
        )?;
        Ok(())
    }
}

/// A team of one: today's one-vehicle plant, unchanged (so a `[[vehicles]]` scenario of one
/// vehicle flies bit for bit as the same scenario written for one vehicle).
pub struct OneVehicle(pub Box<dyn Plant>);

impl TeamPlant for OneVehicle {
    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn vehicles(&self) -> usize {
        1
    }

    fn states(&self) -> Vec<State> {
        vec![self.0.state()]
    }

    fn load_position(&self) -> Vector3<f64> {
        self.0.load_position()
    }

    fn load_velocity(&self) -> Vector3<f64> {
        self.0.load_velocity()
    }

    fn cable_tensions(&self) -> Vec<Vector3<f64>> {
        vec![self.0.cable_tension()]
    }

    fn energy(&self) -> (Energy, f64) {
        let b = self.0.energy_balance();
        (b.energy, b.input_work)
    }

    fn step(&mut self, input: &TeamInput, dt: f64) -> Result<(), PlantError> {
        self.0.step(&input.vehicle(0), dt)
    }

    fn cables(&self) -> Vec<Option<super::CableReport>> {
        vec![self.0.cable()]
    }
}
