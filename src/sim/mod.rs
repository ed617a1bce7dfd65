//! The one simulation loop (docs/architecture.md 1): true state → driver (sensors → controller
//! → mixer) → actuators → + disturbances → plant, and a sample to the recorders, which only
//! listen. Its parts are passed in, already built (`crate::assemble`).

mod team;
mod timing;

pub use team::TeamRun;
pub use timing::{sample_ratio, RunTiming};

use thiserror::Error;

use crate::drive::Driver;
use crate::environment::{Context, Environment};
use crate::model::{ExternalWrench, State};
use crate::plant::{Plant, PlantError, PlantInput};
use crate::record::{Recorder, Sample};
use uosl_controllers::Command;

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

/// One step's data path before the plant moves: true state → driver (sensors → controller →
/// mixer) → actuators → + disturbances, into `input`. Returns the state and the command, or
/// why the run cannot go on (a body below a ground that does not hold it).
pub fn prepare<D: Driver + ?Sized>(
    plant: &dyn Plant,
    driver: &mut D,
    env: &mut Environment,
    input: &mut PlantInput,
    k: u64,
    dt: f64,
) -> Result<(State, Option<Command>), PlantError> {
    let t = k as f64 * dt;
    let state = plant.state();
    let (thrusts, command) = driver.drive(k, t, &state, plant.cable());
    input.rotor_thrusts = env.actuators.apply(&thrusts, dt);
    let context = Context {
        params: &env.params,
        state: &state,
        load_position: plant.load_position(),
        load_velocity: plant.load_velocity(),
        rotor_thrusts: &input.rotor_thrusts,
    };
    if let Some(reason) = env.disturbances.below_ground(&context) {
        return Err(PlantError::OutOfDomain {
            plant: plant.name(),
            time: t,
            reason,
        });
    }
    input.external = env.disturbances.wrench(t, dt, &context);
    Ok((state, command))
}

/// A run ready to go: its plant, driver, environment and timing, and where it is. The driver
/// is any [`Driver`] (`Run` alone is `Run<dyn Driver>`); a concrete one stays reachable, as
/// the learning environment's agent driver must (`crate::episode`).
pub struct Run<D: Driver + ?Sized = dyn Driver> {
    /// The system being simulated.
    pub plant: Box<dyn Plant>,
    /// What decides the rotor thrusts.
    pub driver: Box<D>,
    /// Disturbances and motors.
    pub environment: Environment,
    /// Step, length, sample grid.
    pub timing: RunTiming,
    input: PlantInput,
    k: u64,
}

impl<D: Driver + ?Sized> Run<D> {
    /// A run of these parts, at step 0.
    pub fn new(
        plant: Box<dyn Plant>,
        driver: Box<D>,
        environment: Environment,
        timing: RunTiming,
    ) -> Self {
        Self {
            plant,
            driver,
            environment,
            timing,
            input: PlantInput::default(),
            k: 0,
        }
    }

    /// One step of the whole loop, nothing recorded (what the benchmarks time).
    pub fn step(&mut self) -> Result<(), PlantError> {
        self.prepare_at(self.k)?;
        self.plant.step(&self.input, self.timing.dt)?;
        self.k += 1;
        Ok(())
    }

    /// [`Run::step`] in two parts, for a batch that steps many plants together
    /// (`crate::episode`): the data path and the plant's step up to the part that goes
    /// together. `true`: that part is pending, a rapier plant's last engine step
    /// (`crate::plant::rapier::step_engines_together`) or an analytic plant's RK4 step
    /// (`crate::plant::analytic::step_together`); after it comes [`Run::finish_step`].
    /// `false`: the plant is of another kind and the step has been taken whole.
    pub(crate) fn begin_step(&mut self) -> Result<bool, PlantError> {
        self.prepare_at(self.k)?;
        let dt = self.timing.dt;
        if let Some(rapier) = self.plant.rapier_mut() {
            rapier.begin_step(&self.input, dt)?;
            return Ok(true);
        }
        if let Some(analytic) = self.plant.analytic_mut() {
            analytic.begin_step(&self.input, dt)?;
            return Ok(true);
        }
        self.plant.step(&self.input, dt)?;
        self.k += 1;
        Ok(false)
    }

    /// The rest of a step begun by [`Run::begin_step`] that left a part pending.
    pub(crate) fn finish_step(&mut self) -> Result<(), PlantError> {
        if let Some(rapier) = self.plant.rapier_mut() {
            rapier.finish_step()?;
        } else {
            self.plant
                .analytic_mut()
                .expect("Run::finish_step follows a pending Run::begin_step")
                .finish_step()?;
        }
        self.k += 1;
        Ok(())
    }

    /// [`prepare`] for step `k` of this run: the state and the driver's command.
    fn prepare_at(&mut self, k: u64) -> Result<(State, Option<Command>), PlantError> {
        prepare(
            self.plant.as_ref(),
            self.driver.as_mut(),
            &mut self.environment,
            &mut self.input,
            k,
            self.timing.dt,
        )
    }

    /// The step the run is at (the next to be taken).
    pub fn step_index(&self) -> u64 {
        self.k
    }

    /// Simulated time [s] at the current step.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.timing.dt
    }

    /// The input the plant was last given (rotor thrusts after the motors, external wrench).
    pub fn last_input(&self) -> &PlantInput {
        &self.input
    }

    /// A push acts on the step that starts at `t`.
    fn pushing(&self, t: f64, dt: f64) -> bool {
        self.environment.disturbances.pushes.iter().any(|p| {
            let mut w = ExternalWrench::default();
            p.add_to(&mut w, t, dt);
            w != ExternalWrench::default()
        })
    }

    /// What the recorders get at step `k`: the plant as it is, the input prepared for the
    /// step that starts there, and the driver's command and reference.
    pub fn sample(
        &self,
        k: u64,
        state: State,
        command: Option<Command>,
        on_grid: bool,
        pushing: bool,
    ) -> Sample {
        let t = k as f64 * self.timing.dt;
        let plant = self.plant.as_ref();
        let balance = plant.energy_balance();
        Sample {
            step: k,
            time: t,
            on_grid,
            state,
            load_position: plant.load_position(),
            load_velocity: plant.load_velocity(),
            cable_force: plant.cable_tension(),
            energy: balance.energy,
            input_work: balance.input_work,
            rotor_thrusts: self.input.rotor_thrusts,
            external: self.input.external,
            pushing,
            air: self.environment.disturbances.air,
            command,
            reference: self.driver.reference(t),
            cable: plant.cable(),
            contact: plant.contact(),
            form: plant.form(),
        }
    }

    /// One step of the whole loop that also hands `recorder` the step's sample where
    /// [`Run::run`] would (the sample grid, pushes, and where the recorder asks).
    pub fn step_recorded(&mut self, recorder: &mut dyn Recorder) -> Result<(), SimError> {
        let dt = self.timing.dt;
        let k = self.k;
        let (state, command) = self.prepare_at(k)?;
        let on_grid = k.is_multiple_of(self.timing.sample_every);
        let pushing = self.pushing(k as f64 * dt, dt);
        if on_grid || pushing || recorder.wants(k, k as f64 * dt) {
            recorder
                .record(&self.sample(k, state, command, on_grid, pushing))
                .map_err(SimError::Recorder)?;
        }
        self.plant.step(&self.input, dt)?;
        self.k = k + 1;
        Ok(())
    }

    /// Hands `recorder` the sample of the step the run is at, without stepping, as [`Run::run`]
    /// records a run's last step: for a run stepped from outside ([`Run::step_recorded`])
    /// that ends here. It prepares that step's input (the driver and the disturbances move on
    /// by one step), so the run should not step again after it.
    pub fn record_end(&mut self, recorder: &mut dyn Recorder) -> Result<(), SimError> {
        let k = self.k;
        let (state, command) = self.prepare_at(k)?;
        let on_grid = k.is_multiple_of(self.timing.sample_every);
        if on_grid {
            let dt = self.timing.dt;
            let pushing = self.pushing(k as f64 * dt, dt);
            recorder
                .record(&self.sample(k, state, command, on_grid, pushing))
                .map_err(SimError::Recorder)?;
        }
        Ok(())
    }

    /// Runs to the end from where it is, handing `recorder` a sample every `sample_every`
    /// steps (and wherever it or a push asks for one); `progress(k, n)` every few hundred
    /// steps.
    pub fn run(
        &mut self,
        recorder: &mut dyn Recorder,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<(), SimError> {
        let timing = self.timing;
        let dt = timing.dt;
        for k in self.k..=timing.steps {
            let t = k as f64 * dt;
            let (state, command) = self.prepare_at(k)?;
            let on_grid = k % timing.sample_every == 0;
            // A push may be shorter than any grid: offer its steps to the recorders.
            let pushing = self.pushing(t, dt);
            if on_grid || pushing || recorder.wants(k, t) {
                let sample = self.sample(k, state, command, on_grid, pushing);
                recorder.record(&sample).map_err(SimError::Recorder)?;
            }
            self.k = k;
            if k == timing.steps {
                break;
            }
            self.plant.step(&self.input, dt)?;
            self.k = k + 1;
            if k % 256 == 0 {
                progress(k, timing.steps);
            }
        }
        progress(timing.steps, timing.steps);
        Ok(())
    }
}
