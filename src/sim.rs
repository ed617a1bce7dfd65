//! The one simulation loop (DESIGN.md 1): inputs -> plant -> samples for the recorders.
//!
//! For open-loop runs the input comes from an [`InputSchedule`]; recorders only listen.

use nalgebra::Vector3;
use thiserror::Error;

use crate::disturbance::Disturbances;
use crate::model::{kinematics::body_to_inertial, Energy, Params, State};
use crate::plant::{Plant, PlantError, PlantInput};
use uosl_controllers::{Command, Controller, Estimate, Reference, Wrench};

/// What one open-loop segment applies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SegmentInput {
    /// Rotor thrusts [N].
    RotorThrusts([f64; 4]),
    /// Collective thrust [N, positive up] and body torque [N·m], mixed into rotor thrusts by
    /// the exact inverse mixer (EQUATIONS.md 3 step 15).
    Wrench {
        /// Collective thrust [N], positive up.
        collective_up: f64,
        /// Body torque [N·m], FRD.
        body_torque: Vector3<f64>,
    },
}

/// One segment of an open-loop schedule, active for `t < t_end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputSegment {
    /// End time [s].
    pub t_end: f64,
    /// What it applies.
    pub input: SegmentInput,
}

/// Piecewise-constant open-loop inputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InputSchedule {
    /// Segments in time order; the last one covers the scenario's end.
    pub segments: Vec<InputSegment>,
}

impl InputSchedule {
    /// Rotor thrusts for the step that starts at `t` (sampled at the step's start: a zero-order
    /// hold, so both plants see the same sequence at equal dt).
    pub fn rotor_thrusts(&self, params: &Params, t: f64, dt: f64) -> [f64; 4] {
        let seg = self
            .segments
            .iter()
            .find(|s| t < s.t_end - 1e-6 * dt)
            .or(self.segments.last());
        match seg.map(|s| s.input) {
            None => [0.0; 4],
            Some(SegmentInput::RotorThrusts(f)) => f,
            Some(SegmentInput::Wrench {
                collective_up,
                body_torque,
            }) => params.mixer().thrusts(&Wrench {
                collective: -collective_up,
                torque: body_torque,
            }),
        }
    }
}

/// Hover trim at `state`'s attitude: collective thrust `(m_q+m_p) g` [N, up] and the body
/// torque `−L × R_i^b (m_p g e3)` that cancels the hanging load's torque. At level attitude this
/// is `G_η = m_p g [−l_y, l_x, 0]` (EQUATIONS.md 2.5, 1.4).
pub fn hover_trim(p: &Params, state: &State) -> (f64, Vector3<f64>) {
    let r = body_to_inertial(&state.attitude());
    let pull_on_uav = r.transpose() * Vector3::z() * (p.load_mass * p.gravity);
    (
        p.total_mass() * p.gravity,
        -p.suspension_point.cross(&pull_on_uav),
    )
}

/// A trimmed hover at rest, `height` [m] above the origin (NED z = −height), level, the load
/// hanging straight down, and the rotor thrusts that hold it there ([`hover_trim`] through
/// the mixer): an equilibrium of both plants, so they can step it for ever (benches, tests).
pub fn trimmed_hover(p: &Params, height: f64) -> (State, PlantInput) {
    let mut q = crate::model::Vector8::zeros();
    q[2] = -height;
    let state = State::new(q, crate::model::Vector8::zeros());
    let (up, torque) = hover_trim(p, &state);
    let input = PlantInput {
        rotor_thrusts: p.mixer().thrusts(&Wrench {
            collective: -up,
            torque,
        }),
        ..Default::default()
    };
    (state, input)
}

/// What recorders see at each sample time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Step index.
    pub step: u64,
    /// Simulated time [s] (`step_index · dt`).
    pub time: f64,
    /// On the run's sample grid (every `sample_every` steps). Samples off the grid exist only
    /// because a recorder asked for them ([`Recorder::wants`]).
    pub on_grid: bool,
    /// True state.
    pub state: State,
    /// Load position as the plant holds it [m].
    pub load_position: Vector3<f64>,
    /// Load velocity as the plant holds it [m/s].
    pub load_velocity: Vector3<f64>,
    /// Force of the cable on the load [N], inertial, mean over the last step.
    pub cable_force: Vector3<f64>,
    /// Energy now.
    pub energy: Energy,
    /// Work done by the inputs since t = 0 [J].
    pub input_work: f64,
    /// Rotor thrusts applied from this time on [N].
    pub rotor_thrusts: [f64; 4],
    /// Disturbance wrench applied from this time on (pushes, drag, downwash).
    pub external: crate::model::ExternalWrench,
    /// A push acts during the step from this time.
    pub pushing: bool,
    /// Wind at the UAV and rotor wake at the load [m/s].
    pub air: crate::disturbance::Air,
    /// The controller's last command with its loop internals (closed loop only).
    pub command: Option<Command>,
    /// The reference at this time (closed loop only).
    pub reference: Option<Reference>,
}

impl Sample {
    /// Scalar tension `n·F_t` [N]; negative when taut (EQUATIONS.md 1.3).
    pub fn tension(&self) -> f64 {
        let n = crate::model::kinematics::cable_direction(&self.state.swing_angles());
        n.dot(&self.cable_force)
    }
}

/// Something that listens to samples (csv writer, in-memory trajectory, ...).
pub trait Recorder {
    /// Called with every sample built, in order: those on the run's grid, and those off it that
    /// some recorder asked for (check [`Sample::on_grid`]).
    fn record(&mut self, sample: &Sample) -> anyhow::Result<()>;
    /// Whether this recorder wants a sample at step `step` (time `time`) off the grid, e.g. a
    /// 60 Hz scene (default: no).
    fn wants(&self, _step: u64, _time: f64) -> bool {
        false
    }
}

/// Keeps every sample in memory.
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    /// Samples in time order.
    pub samples: Vec<Sample>,
}

impl Recorder for Trajectory {
    fn record(&mut self, sample: &Sample) -> anyhow::Result<()> {
        if sample.on_grid {
            self.samples.push(*sample);
        }
        Ok(())
    }
}

/// Timing of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunTiming {
    /// Step [s].
    pub dt: f64,
    /// Number of steps.
    pub steps: u64,
    /// Record every this many steps.
    pub sample_every: u64,
}

impl RunTiming {
    /// Timing for `duration` seconds at `dt`, sampling every `sample` seconds.
    pub fn new(duration: f64, dt: f64, sample: f64) -> Result<Self, String> {
        let sample_every = crate::scenario::sample_ratio(sample, dt)?;
        Ok(Self {
            dt,
            steps: (duration / dt).round() as u64,
            sample_every,
        })
    }
}

/// Why a run stopped early.
#[derive(Debug, Error)]
pub enum SimError {
    /// The plant failed (diverged or left the model's domain).
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A recorder failed.
    #[error("recording failed: {0:#}")]
    Recorder(anyhow::Error),
}

/// What decides the rotor thrusts: an input schedule or a controller.
pub trait Driver {
    /// Rotor thrusts for the step that starts at step `k` (time `t`), and the controller's
    /// command when one was computed.
    fn drive(&mut self, k: u64, t: f64, state: &State) -> ([f64; 4], Option<Command>);
    /// The reference at `t`, when there is one.
    fn reference(&self, _t: f64) -> Option<Reference> {
        None
    }
}

/// Open-loop driver: the schedule's thrusts at each step's start.
pub struct OpenLoop {
    /// Vehicle (for the mixer).
    pub params: Params,
    /// The schedule.
    pub inputs: InputSchedule,
    /// Step [s].
    pub dt: f64,
}

impl Driver for OpenLoop {
    fn drive(&mut self, _k: u64, t: f64, _state: &State) -> ([f64; 4], Option<Command>) {
        (self.inputs.rotor_thrusts(&self.params, t, self.dt), None)
    }
}

/// Controllers by time: each stage runs from its start time on (the paper's E2 switches from
/// BS to the proposed controller mid-run).
pub struct ControllerSchedule {
    /// `(t_start [s], controller)` in time order; the first runs from t = 0.
    pub stages: Vec<(f64, Box<dyn Controller>)>,
}

impl ControllerSchedule {
    /// One controller for the whole run.
    pub fn single(c: Box<dyn Controller>) -> Self {
        Self {
            stages: vec![(0.0, c)],
        }
    }

    /// The controller active at `t`.
    pub fn active(&mut self, t: f64) -> &mut dyn Controller {
        let i = self
            .stages
            .iter()
            .rposition(|(t0, _)| *t0 <= t + 1e-12)
            .unwrap_or(0);
        self.stages[i].1.as_mut()
    }
}

/// Closed-loop driver: every `control_every` steps the true state goes through the sensors
/// (perfect for now) to the active controller, whose rotor thrusts are held until its next tick.
pub struct ClosedLoopDriver {
    /// The controllers.
    pub controllers: ControllerSchedule,
    /// The reference.
    pub reference: ReferenceProfile,
    /// Plant steps per controller tick.
    pub control_every: u64,
    /// Step [s].
    pub dt: f64,
    /// What the controllers see; `None` is perfect state feedback.
    pub sensors: Option<crate::sensors::Sensors>,
    held: Option<Command>,
}

impl ClosedLoopDriver {
    /// A driver ticking the scheduled controllers every `control_every` steps of `dt`.
    pub fn new(
        controllers: ControllerSchedule,
        reference: ReferenceProfile,
        control_every: u64,
        dt: f64,
    ) -> Self {
        Self {
            controllers,
            reference,
            control_every: control_every.max(1),
            dt,
            sensors: None,
            held: None,
        }
    }
}

impl Driver for ClosedLoopDriver {
    fn drive(&mut self, k: u64, t: f64, state: &State) -> ([f64; 4], Option<Command>) {
        // The sensors run at every step (their own rates and delays), the controller at its tick.
        let estimate = match self.sensors.as_mut() {
            Some(s) => s.measure(t, state),
            None => perfect_estimate(state),
        };
        if k % self.control_every == 0 || self.held.is_none() {
            let period = self.dt * self.control_every as f64;
            let c = self.controllers.active(t);
            self.held = Some(c.update(&estimate, &self.reference.at(t), period));
        }
        let cmd = self.held.expect("set above");
        (cmd.rotor_thrusts, Some(cmd))
    }

    fn reference(&self, t: f64) -> Option<Reference> {
        Some(self.reference.at(t))
    }
}

/// What surrounds the plant: the vehicle (for the disturbance models), the disturbances and
/// the actuators.
#[derive(Clone, Debug)]
pub struct Environment {
    /// Vehicle.
    pub params: Params,
    /// Disturbances.
    pub disturbances: Disturbances,
    /// Motors.
    pub actuators: crate::actuators::Actuators,
}

impl Environment {
    /// No disturbance, ideal motors.
    pub fn quiet(params: &Params) -> Self {
        Self {
            params: params.clone(),
            disturbances: Disturbances::default(),
            actuators: crate::actuators::Actuators::new(
                Default::default(),
                params.max_rotor_thrust,
            ),
        }
    }
}

/// One step's data path before the plant moves: true state -> driver (sensors -> controller
/// -> mixer) -> actuators -> + disturbances, into `input`. Returns the state and the command.
pub fn prepare(
    plant: &dyn Plant,
    driver: &mut dyn Driver,
    env: &mut Environment,
    input: &mut PlantInput,
    k: u64,
    dt: f64,
) -> (State, Option<Command>) {
    let t = k as f64 * dt;
    let state = plant.state();
    let (thrusts, command) = driver.drive(k, t, &state);
    input.rotor_thrusts = env.actuators.apply(&thrusts, dt);
    let context = crate::disturbance::Context {
        params: &env.params,
        state: &state,
        load_position: plant.load_position(),
        load_velocity: plant.load_velocity(),
        rotor_thrusts: &input.rotor_thrusts,
    };
    input.external = env.disturbances.wrench(t, dt, &context);
    (state, command)
}

/// The one loop (DESIGN.md 1): state -> driver -> rotor thrusts -> plant, a sample to the
/// recorder every `sample_every` steps; `progress(k, n)` is called every few hundred steps.
pub fn run(
    plant: &mut dyn Plant,
    driver: &mut dyn Driver,
    env: &mut Environment,
    timing: &RunTiming,
    recorder: &mut dyn Recorder,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(), SimError> {
    let dt = timing.dt;
    let mut input = PlantInput::default();
    for k in 0..=timing.steps {
        let t = k as f64 * dt;
        let (state, command) = prepare(plant, driver, env, &mut input, k, dt);
        let on_grid = k % timing.sample_every == 0;
        // A push may be shorter than any grid: offer its steps to the recorders.
        let pushing = env.disturbances.pushes.iter().any(|p| {
            let mut w = crate::model::ExternalWrench::default();
            p.add_to(&mut w, t, dt);
            w != crate::model::ExternalWrench::default()
        });
        if on_grid || pushing || recorder.wants(k, t) {
            let balance = plant.energy_balance();
            let sample = Sample {
                step: k,
                time: t,
                on_grid,
                state,
                load_position: plant.load_position(),
                load_velocity: plant.load_velocity(),
                cable_force: plant.cable_tension(),
                energy: balance.energy,
                input_work: balance.input_work,
                rotor_thrusts: input.rotor_thrusts,
                external: input.external,
                pushing,
                air: env.disturbances.air,
                command,
                reference: driver.reference(t),
            };
            recorder.record(&sample).map_err(SimError::Recorder)?;
        }
        if k == timing.steps {
            break;
        }
        plant.step(&input, dt)?;
        if k % 256 == 0 {
            progress(k, timing.steps);
        }
    }
    progress(timing.steps, timing.steps);
    Ok(())
}

/// Runs an open-loop schedule on `plant`, undisturbed (see [`run`]).
pub fn run_open_loop(
    plant: &mut dyn Plant,
    params: &Params,
    inputs: &InputSchedule,
    timing: &RunTiming,
    recorder: &mut dyn Recorder,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(), SimError> {
    let mut driver = OpenLoop {
        params: params.clone(),
        inputs: inputs.clone(),
        dt: timing.dt,
    };
    run(
        plant,
        &mut driver,
        &mut Environment::quiet(params),
        timing,
        recorder,
        progress,
    )
}

/// One reference segment: from `t_start` it moves from the previous segment's values to its
/// own over `ramp` seconds along a quintic (minimum-jerk) path, then holds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceSegment {
    /// Start [s].
    pub t_start: f64,
    /// Transition time [s]; 0 is a step.
    pub ramp: f64,
    /// The values it reaches.
    pub reference: Reference,
}

/// A reference as a sequence of segments in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReferenceProfile {
    /// Segments; before the first, the first applies.
    pub segments: Vec<ReferenceSegment>,
}

impl ReferenceProfile {
    /// The reference at time `t`, with the ramp's rates and accelerations as feedforward
    /// (`load_acceleration`, `attitude_rates`, `attitude_accel`).
    pub fn at(&self, t: f64) -> Reference {
        let Some(i) = self.segments.iter().rposition(|s| s.t_start <= t + 1e-12) else {
            return self
                .segments
                .first()
                .map(|s| s.reference)
                .unwrap_or_default();
        };
        let seg = &self.segments[i];
        let tau = if seg.ramp > 0.0 {
            (t - seg.t_start) / seg.ramp
        } else {
            1.0
        };
        if i == 0 || tau >= 1.0 {
            return seg.reference;
        }
        let (a, b) = (&self.segments[i - 1].reference, &seg.reference);
        // s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its time derivatives.
        let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / seg.ramp;
        let dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (seg.ramp * seg.ramp);
        let mut attitude = a.attitude + (b.attitude - a.attitude) * s;
        attitude.z = a.yaw + (b.yaw - a.yaw) * s;
        let mut d_att = b.attitude - a.attitude;
        d_att.z = b.yaw - a.yaw;
        Reference {
            load_velocity: a.load_velocity + (b.load_velocity - a.load_velocity) * s,
            load_acceleration: (b.load_velocity - a.load_velocity) * ds,
            yaw: attitude.z,
            attitude,
            attitude_rates: d_att * ds,
            attitude_accel: d_att * dds,
            collective: a.collective + (b.collective - a.collective) * s,
        }
    }
}

/// The estimate a perfect sensor suite gives: the true state in the controller's terms.
pub fn perfect_estimate(state: &State) -> Estimate {
    Estimate {
        uav_velocity: state.uav_velocity(),
        uav_position: state.uav_position(),
        attitude: state.attitude(),
        attitude_rates: state.attitude_rates(),
        swing_angles: state.swing_angles(),
        swing_rates: state.swing_rates(),
    }
}
