//! The one simulation loop (docs/architecture.md 1): true state → driver (sensors → controller
//! → mixer) → actuators → + disturbances → plant, and a sample to the recorders, which only
//! listen. Its parts are passed in, already built (`crate::assemble`).

mod timing;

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
/// mixer) → actuators → + disturbances, into `input`. Returns the state and the command.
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
    let (thrusts, command) = driver.drive(k, t, &state, plant.cable());
    input.rotor_thrusts = env.actuators.apply(&thrusts, dt);
    let context = Context {
        params: &env.params,
        state: &state,
        load_position: plant.load_position(),
        load_velocity: plant.load_velocity(),
        rotor_thrusts: &input.rotor_thrusts,
    };
    input.external = env.disturbances.wrench(t, dt, &context);
    (state, command)
}

/// A run ready to go: its plant, driver, environment and timing, and where it is.
pub struct Run {
    /// The system being simulated.
    pub plant: Box<dyn Plant>,
    /// What decides the rotor thrusts.
    pub driver: Box<dyn Driver>,
    /// Disturbances and motors.
    pub environment: Environment,
    /// Step, length, sample grid.
    pub timing: RunTiming,
    input: PlantInput,
    k: u64,
}

impl Run {
    /// A run of these parts, at step 0.
    pub fn new(
        plant: Box<dyn Plant>,
        driver: Box<dyn Driver>,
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
        let dt = self.timing.dt;
        prepare(
            self.plant.as_ref(),
            self.driver.as_mut(),
            &mut self.environment,
            &mut self.input,
            self.k,
            dt,
        );
        self.plant.step(&self.input, dt)?;
        self.k += 1;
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
            let (state, command) = prepare(
                self.plant.as_ref(),
                self.driver.as_mut(),
                &mut self.environment,
                &mut self.input,
                k,
                dt,
            );
            let on_grid = k % timing.sample_every == 0;
            // A push may be shorter than any grid: offer its steps to the recorders.
            let pushing = self.environment.disturbances.pushes.iter().any(|p| {
                let mut w = ExternalWrench::default();
                p.add_to(&mut w, t, dt);
                w != ExternalWrench::default()
            });
            if on_grid || pushing || recorder.wants(k, t) {
                let plant = self.plant.as_ref();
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
                    rotor_thrusts: self.input.rotor_thrusts,
                    external: self.input.external,
                    pushing,
                    air: self.environment.disturbances.air,
                    command,
                    reference: self.driver.reference(t),
                    cable: plant.cable(),
                };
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
