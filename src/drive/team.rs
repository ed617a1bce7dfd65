//! What decides a team's rotor thrusts (docs/team.md 4): each vehicle's own single-vehicle
//! controller on its share of the load ([`Decentralised`]), or the cooperative geometric law
//! ([`Cooperative`]). Both see each vehicle through perfect state feedback and follow the
//! load's reference.

use nalgebra::Vector3;

use super::measure;
use super::ReferenceProfile;
use crate::model::State;
use crate::plant::CableReport;
use uosl_controllers::kinematics::{
    body_to_inertial, euler_rate_matrix, load_velocity, swing_jacobian,
};
use uosl_controllers::position::LoadPositionLoop;
use uosl_controllers::team::{distribute, CableFollower, LoadForceLaw};
use uosl_controllers::{Command, Controller, Estimate, Reference, VehicleModel};

/// A team's driver.
pub trait TeamDriver: Send {
    /// Each vehicle's rotor thrusts for the step that starts at step `k` (time `t`), and its
    /// controller's command, into `out` (one per vehicle).
    fn drive(
        &mut self,
        k: u64,
        t: f64,
        states: &[State],
        cables: &[Option<CableReport>],
        out: &mut Vec<Command>,
    );
    /// The load's reference at `t`.
    fn reference(&self, t: f64) -> Reference;
    /// A short name for reports: `decentralised_<law>` or `cooperative`.
    fn label(&self) -> String;
}

/// When the controllers tick: every `control_every` steps, holding the commands between.
#[derive(Clone, Debug)]
pub struct TeamClock {
    /// Plant steps per controller tick.
    pub control_every: u64,
    /// Step [s].
    pub dt: f64,
}

impl TeamClock {
    fn ticks(&self, k: u64, held: &[Command]) -> bool {
        k.is_multiple_of(self.control_every) || held.is_empty()
    }

    fn period(&self) -> f64 {
        self.dt * self.control_every as f64
    }
}

/// One member of a decentralised team: its controller, and the acceleration feedforward that
/// makes that controller ask its cable for the vehicle's share of the internal force.
pub struct Member {
    /// The vehicle's single-vehicle controller, modelling its share of the load.
    pub controller: Box<dyn Controller>,
    /// Added to the reference's load acceleration [m/s²]: the nominal cable force's horizontal
    /// part over the law's [`Controller::feedforward_mass`] (docs/team.md 4.1).
    pub internal_acceleration: Vector3<f64>,
}

/// Each vehicle flies its own single-vehicle controller on its share of the load: the load's
/// reference, the load mass of its share (its vertical pull at the nominal hover), and the
/// nominal cable force's horizontal part fed forward as an acceleration, which holds the
/// vehicles apart (docs/team.md 4.1). No vehicle knows of another.
pub struct Decentralised {
    /// The vehicles' controllers.
    pub members: Vec<Member>,
    /// The load's reference.
    pub reference: ReferenceProfile,
    /// When they tick.
    pub clock: TeamClock,
    held: Vec<Command>,
}

impl Decentralised {
    /// A decentralised team of `members`.
    pub fn new(members: Vec<Member>, reference: ReferenceProfile, clock: TeamClock) -> Self {
        Self {
            members,
            reference,
            clock,
            held: Vec::new(),
        }
    }
}

impl TeamDriver for Decentralised {
    fn drive(
        &mut self,
        k: u64,
        t: f64,
        states: &[State],
        cables: &[Option<CableReport>],
        out: &mut Vec<Command>,
    ) {
        if self.clock.ticks(k, &self.held) {
            let r = self.reference.at(t);
            let period = self.clock.period();
            self.held = self
                .members
                .iter_mut()
                .zip(states.iter().zip(cables))
                .map(|(m, (s, c))| {
                    let mut mine = r;
                    mine.load_acceleration += m.internal_acceleration;
                    m.controller.update(&measure(None, t, s, *c), &mine, period)
                })
                .collect();
        }
        out.clone_from(&self.held);
    }

    fn reference(&self, t: f64) -> Reference {
        self.reference.at(t)
    }

    fn label(&self) -> String {
        let first = self.members.first().map(|m| m.controller.name());
        let same = self
            .members
            .iter()
            .all(|m| Some(m.controller.name()) == first);
        match (first, same) {
            (Some(name), true) => format!("decentralised_{name}"),
            _ => "decentralised_mixed".into(),
        }
    }
}

/// The cooperative geometric law (Lee, Sreenath and Kumar 2013; docs/team.md 4.2): the load's
/// force law, its distribution over the cables with the nominal internal forces, and each
/// vehicle's cable-direction and attitude law.
pub struct Cooperative {
    /// The load's force law.
    pub law: LoadForceLaw,
    /// Each vehicle's part.
    pub followers: Vec<CableFollower>,
    /// Each cable's force on the load at the nominal hover `μ_i0` [N].
    pub nominal: Vec<Vector3<f64>>,
    /// The load's reference.
    pub reference: ReferenceProfile,
    /// When it ticks.
    pub clock: TeamClock,
    held: Vec<Command>,
    shares: Vec<Vector3<f64>>,
}

impl Cooperative {
    /// The cooperative law of `followers` around the hover of `nominal`.
    pub fn new(
        law: LoadForceLaw,
        followers: Vec<CableFollower>,
        nominal: Vec<Vector3<f64>>,
        reference: ReferenceProfile,
        clock: TeamClock,
    ) -> Self {
        let n = nominal.len();
        Self {
            law,
            followers,
            nominal,
            reference,
            clock,
            held: Vec::new(),
            shares: vec![Vector3::zeros(); n],
        }
    }
}

/// The load's position and velocity as vehicle `e` sees them through its cable.
fn load_seen(v: &VehicleModel, e: &Estimate) -> (Vector3<f64>, Vector3<f64>) {
    let r = body_to_inertial(&e.attitude);
    let w = euler_rate_matrix(&e.attitude) * e.attitude_rates;
    (
        LoadPositionLoop::estimated_load_position(v, e),
        load_velocity(
            &e.uav_velocity,
            &r,
            &w,
            &v.suspension_point,
            &swing_jacobian(&e.swing_angles),
            &e.swing_rates,
            v.cable_length,
        ),
    )
}

impl TeamDriver for Cooperative {
    fn drive(
        &mut self,
        k: u64,
        t: f64,
        states: &[State],
        cables: &[Option<CableReport>],
        out: &mut Vec<Command>,
    ) {
        if self.clock.ticks(k, &self.held) {
            let r = self.reference.at(t);
            let estimates: Vec<Estimate> = states
                .iter()
                .zip(cables)
                .map(|(s, c)| measure(None, t, s, *c))
                .collect();
            // The load as the vehicles see it, averaged (each sees it through its cable).
            let n = estimates.len() as f64;
            let (mut p, mut v) = (Vector3::zeros(), Vector3::zeros());
            for (f, e) in self.followers.iter().zip(&estimates) {
                let (pi, vi) = load_seen(&f.vehicle, e);
                p += pi / n;
                v += vi / n;
            }
            let force = self.law.force(&p, &v, &r);
            distribute(&force, &self.nominal, &mut self.shares);
            let accel = force / self.law.load_mass;
            self.held = self
                .followers
                .iter()
                .zip(&estimates)
                .zip(&self.shares)
                .map(|((f, e), mu)| f.update(e, mu, &accel, r.yaw))
                .collect();
        }
        out.clone_from(&self.held);
    }

    fn reference(&self, t: f64) -> Reference {
        self.reference.at(t)
    }

    fn label(&self) -> String {
        "cooperative".into()
    }
}

/// Each vehicle's rotor thrusts [N], shared between a [`TeamAgent`] and whoever sets them.
pub type TeamActions = std::sync::Arc<std::sync::Mutex<Vec<[f64; 4]>>>;

/// The rotor thrusts come from outside (a Python agent, `uosl.Simulator`): each vehicle's
/// thrusts as last set, held until set again.
pub struct TeamAgent {
    /// Each vehicle's rotor thrusts [N], shared with whoever sets them.
    pub actions: TeamActions,
    /// The load's reference (what the agent is asked to do).
    pub reference: ReferenceProfile,
}

impl TeamDriver for TeamAgent {
    fn drive(
        &mut self,
        _k: u64,
        _t: f64,
        _states: &[State],
        _cables: &[Option<CableReport>],
        out: &mut Vec<Command>,
    ) {
        let actions = self.actions.lock().unwrap_or_else(|e| e.into_inner());
        out.clear();
        out.extend(actions.iter().map(|&rotor_thrusts| Command {
            rotor_thrusts,
            ..Command::default()
        }));
    }

    fn reference(&self, t: f64) -> Reference {
        self.reference.at(t)
    }

    fn label(&self) -> String {
        "agent".into()
    }
}
