//! What flies the UAV while its load is on the ground (`[ground_phase]`, docs/contact.md 5).
//!
//! The built-in controllers assume a taut cable carrying the load; a load resting on a surface
//! on a slack cable is none of that. So a mission with pick-up and set-down runs in phases,
//! switched by what the UAV measures of its cable (the hook-load distance, as a slack-cable
//! run's sensors give it):
//!
//! 1. **Pick-up.** A UAV-position hold (the cascaded PID's velocity loop around a position
//!    P loop, [`CascadedPid`]) climbs the UAV straight up at `climb_speed_m_s`, slowing to
//!    `handover_speed_m_s` over the last `slow_down_m` of slack, until the cable is taut
//!    (distance ≥ l − `taut_tolerance_m`). The cable then comes taut gently, and the load stays
//!    on the ground.
//! 2. **Carry.** The configured controller takes over and flies its reference; it lifts the
//!    load as the reference rises (the load lifts off when the cable's vertical pull reaches its
//!    weight), carries it and lowers it.
//! 3. **Hold.** Once the load has been set down (the distance falls `slack_distance_m` short of
//!    the cable's length after at least `min_carry_s` of carry), the position hold takes the UAV
//!    back and holds it where it is.
//! 4. **Landing** (with `land_at`). After `land_after_s` of hold the UAV flies to `land_at` while
//!    it descends at half `descent_speed_m_s` (at most `descent_speed_m_s` in all); once it is
//!    over the point and has stopped descending for 0.5 s (its gear on the ground), the motors
//!    stop. The landing point should be within the cable's length of the load, or the cable
//!    comes taut again.
//!
//! A load that hangs at t = 0 starts in the carry phase.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use uosl_controllers::baselines::{CascadedPid, PidGains};
use uosl_controllers::{Command, Controller, Estimate, Reference, VehicleModel};

/// The phases' settings (`[ground_phase]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundPhaseSettings {
    /// Climb speed of the pick-up while the cable is well slack [m/s].
    pub climb_speed_m_s: f64,
    /// Climb speed as the cable comes taut [m/s].
    pub handover_speed_m_s: f64,
    /// Slack over which the climb slows from `climb_speed_m_s` to `handover_speed_m_s` [m].
    pub slow_down_m: f64,
    /// The cable counts as taut within this of its length [m].
    pub taut_tolerance_m: f64,
    /// The load counts as set down once the distance is this short of the cable's length [m].
    pub slack_distance_m: f64,
    /// Least carry before a set-down can be detected [s].
    pub min_carry_s: f64,
    /// Gain of the position hold [1/s]: velocity setpoint per metre of position error.
    pub hold_gain: f64,
    /// Where the UAV lands after the set-down, `[x, y]` NED [m]; `None`: it holds.
    pub land_at: Option<[f64; 2]>,
    /// Hold before flying to `land_at` [s].
    pub land_after_s: f64,
    /// Largest speed of the flight to `land_at`; it descends at half of it [m/s].
    pub descent_speed_m_s: f64,
}

impl Default for GroundPhaseSettings {
    fn default() -> Self {
        Self {
            climb_speed_m_s: 0.3,
            handover_speed_m_s: 0.005,
            slow_down_m: 0.25,
            taut_tolerance_m: 1e-3,
            slack_distance_m: 0.02,
            min_carry_s: 1.0,
            hold_gain: 1.5,
            land_at: None,
            land_after_s: 2.0,
            descent_speed_m_s: 0.3,
        }
    }
}

/// The phase the mission is in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// Climbing until the cable is taut, over the horizontal position [m] it started from
    /// (`None` before the first tick).
    PickUp(Option<Vector2<f64>>),
    /// The configured controller flies.
    Carry,
    /// Holding the UAV at a position [m] after the set-down.
    Hold(Vector3<f64>),
    /// Flying to the landing point and descending; the UAV's target [m].
    Landing(Vector3<f64>),
    /// On the ground, motors off.
    Landed,
}

/// A controller that flies a pick-up and set-down mission around `inner` (module doc).
pub struct GroundPhases {
    inner: Box<dyn Controller>,
    hold: CascadedPid,
    settings: GroundPhaseSettings,
    cable_length: f64,
    phase: Phase,
    /// Time in the current phase [s].
    in_phase: f64,
    /// How long the UAV has not been descending while it should [s].
    stalled: f64,
}

impl GroundPhases {
    /// `inner` inside the phases, the position hold built for `model` (with no load: the
    /// cable carries nothing while it holds).
    pub fn new(
        inner: Box<dyn Controller>,
        model: VehicleModel,
        settings: GroundPhaseSettings,
    ) -> Self {
        let alone = VehicleModel {
            load_mass: 0.0,
            ..model
        };
        Self {
            inner,
            hold: CascadedPid::new(alone, PidGains::default()),
            settings,
            cable_length: model.cable_length,
            phase: Phase::PickUp(None),
            in_phase: 0.0,
            stalled: 0.0,
        }
    }

    /// The phase now.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    fn enter(&mut self, phase: Phase) {
        self.phase = phase;
        self.in_phase = 0.0;
        self.stalled = 0.0;
        self.hold.reset();
    }

    /// The position hold towards `target` with the velocity setpoint `v_ff` added, its speed
    /// limited to `max_speed`.
    fn hold_at(
        &mut self,
        e: &Estimate,
        r: &Reference,
        target: &Vector3<f64>,
        v_ff: Vector3<f64>,
        max_speed: f64,
        dt: f64,
    ) -> Command {
        let mut v = (target - e.uav_position) * self.settings.hold_gain + v_ff;
        if v.norm() > max_speed {
            v *= max_speed / v.norm();
        }
        let hold_ref = Reference {
            load_velocity: v,
            load_acceleration: Vector3::zeros(),
            load_position: None,
            yaw: r.yaw,
            ..*r
        };
        self.hold.update(e, &hold_ref, dt)
    }
}

impl Controller for GroundPhases {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.enter(Phase::PickUp(None));
    }

    fn update(&mut self, e: &Estimate, r: &Reference, dt: f64) -> Command {
        let s = self.settings;
        let l = self.cable_length;
        let distance = e.cable_distance.unwrap_or(l);
        self.in_phase += dt;
        match self.phase {
            Phase::PickUp(_) if distance >= l - s.taut_tolerance_m => self.enter(Phase::Carry),
            Phase::PickUp(None) => self.phase = Phase::PickUp(Some(e.uav_position.xy())),
            Phase::Carry if self.in_phase >= s.min_carry_s && distance < l - s.slack_distance_m => {
                self.enter(Phase::Hold(e.uav_position))
            }
            Phase::Hold(at) if self.in_phase >= s.land_after_s => {
                if let Some([x, y]) = s.land_at {
                    self.enter(Phase::Landing(Vector3::new(x, y, at.z)));
                }
            }
            _ => {}
        }
        match self.phase {
            Phase::PickUp(start) => {
                // Straight up, slowing as the slack runs out.
                let slack = (l - distance).max(0.0);
                let k = (slack / s.slow_down_m).min(1.0);
                let speed = s.handover_speed_m_s + (s.climb_speed_m_s - s.handover_speed_m_s) * k;
                let xy = start.unwrap_or(e.uav_position.xy());
                let target = Vector3::new(xy.x, xy.y, e.uav_position.z);
                self.hold_at(e, r, &target, -Vector3::z() * speed, speed, dt)
            }
            Phase::Carry => self.inner.update(e, r, dt),
            Phase::Hold(at) => self.hold_at(e, r, &at, Vector3::zeros(), s.climb_speed_m_s, dt),
            Phase::Landing(at) => {
                // Towards the landing point and down at once (a level flight first could pull
                // the slack cable taut again over the load).
                let level = Vector2::new(at.x - e.uav_position.x, at.y - e.uav_position.y);
                let over = level.norm() < 0.05;
                let target = Vector3::new(at.x, at.y, e.uav_position.z);
                let descent = Vector3::z() * (0.5 * s.descent_speed_m_s);
                if over && e.uav_velocity.z < 0.1 * s.descent_speed_m_s {
                    self.stalled += dt;
                } else {
                    self.stalled = 0.0;
                }
                if self.stalled > 0.5 {
                    self.enter(Phase::Landed);
                    return Command::default();
                }
                self.hold_at(e, r, &target, descent, s.descent_speed_m_s, dt)
            }
            Phase::Landed => Command::default(),
        }
    }
}
