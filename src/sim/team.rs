//! The team's loop (docs/team.md 5): the same data path as one vehicle's, once per vehicle —
//! true states → driver → motors → + disturbances → plant — and a sample per grid point to
//! the caller, who only listens.

use super::{RunTiming, SimError};
use crate::drive::TeamDriver;
use crate::environment::TeamEnvironment;
use crate::model::State;
use crate::plant::{TeamInput, TeamPlant};
use crate::record::TeamSample;
use uosl_controllers::Command;

/// A team's run ready to go.
pub struct TeamRun {
    /// The plant.
    pub plant: Box<dyn TeamPlant>,
    /// The driver.
    pub driver: Box<dyn TeamDriver>,
    /// Motors and disturbances.
    pub environment: TeamEnvironment,
    /// Step, length, sample grid.
    pub timing: RunTiming,
    input: TeamInput,
    commands: Vec<Command>,
    k: u64,
}

impl TeamRun {
    /// A run of these parts at step 0.
    pub fn new(
        plant: Box<dyn TeamPlant>,
        driver: Box<dyn TeamDriver>,
        environment: TeamEnvironment,
        timing: RunTiming,
    ) -> Self {
        let n = plant.vehicles();
        Self {
            plant,
            driver,
            environment,
            timing,
            input: TeamInput::zero(n),
            commands: Vec::with_capacity(n),
            k: 0,
        }
    }

    /// The data path of step `k` up to the plant: the states, and the input in `self.input`.
    fn prepare(&mut self, k: u64) -> Vec<State> {
        let t = k as f64 * self.timing.dt;
        let states = self.plant.states();
        let cables = self.plant.cables();
        self.driver
            .drive(k, t, &states, &cables, &mut self.commands);
        let commanded: Vec<[f64; 4]> = self.commands.iter().map(|c| c.rotor_thrusts).collect();
        self.environment.apply(
            t,
            self.timing.dt,
            &states,
            &self.plant.load_position(),
            &self.plant.load_velocity(),
            &commanded,
            &mut self.input,
        );
        states
    }

    /// Each vehicle's rotor thrusts the plant was last given, after the motors [N].
    pub fn rotor_thrusts(&self) -> &[[f64; 4]] {
        &self.input.rotor_thrusts
    }

    /// Simulated time [s] at the current step.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.timing.dt
    }

    /// One step, nothing recorded (what the benchmarks time).
    pub fn step(&mut self) -> Result<(), SimError> {
        self.prepare(self.k);
        self.plant.step(&self.input, self.timing.dt)?;
        self.k += 1;
        Ok(())
    }

    fn sample(&self, k: u64, states: Vec<State>) -> TeamSample {
        let t = k as f64 * self.timing.dt;
        let (e, w) = self.plant.energy();
        TeamSample {
            step: k,
            time: t,
            states,
            load_position: self.plant.load_position(),
            load_velocity: self.plant.load_velocity(),
            tensions: self.plant.cable_tensions(),
            cable_ends: self.plant.cable_ends(),
            load_attitude: self.plant.load_attitude(),
            rotor_thrusts: self.input.rotor_thrusts.clone(),
            commands: self.commands.clone(),
            reference: self.driver.reference(t),
            wind: self.environment.last_wind,
            energy: (e.total(), w),
        }
    }

    /// One step that also hands `record` the step's sample where [`TeamRun::run`] would (on
    /// the sample grid): for a run stepped from outside (`uosl.Simulator` with `record=True`).
    pub fn step_recorded(
        &mut self,
        record: &mut dyn FnMut(TeamSample) -> anyhow::Result<()>,
    ) -> Result<(), SimError> {
        // The data path of this step, and its sample, are those of a run that ended here.
        self.record_end(record)?;
        self.plant.step(&self.input, self.timing.dt)?;
        self.k += 1;
        Ok(())
    }

    /// Hands `record` the sample of the step the run is at, without stepping, as
    /// [`TeamRun::run`] records a run's last step (the driver moves on by one step, so the run
    /// should not step again after it).
    pub fn record_end(
        &mut self,
        record: &mut dyn FnMut(TeamSample) -> anyhow::Result<()>,
    ) -> Result<(), SimError> {
        let k = self.k;
        let states = self.prepare(k);
        if k.is_multiple_of(self.timing.sample_every) {
            record(self.sample(k, states)).map_err(SimError::Recorder)?;
        }
        Ok(())
    }

    /// Runs to the end, handing `record` a sample every `sample_every` steps and
    /// `progress(k, n)` every few hundred steps.
    pub fn run(
        &mut self,
        record: &mut dyn FnMut(TeamSample) -> anyhow::Result<()>,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<(), SimError> {
        let timing = self.timing;
        for k in self.k..=timing.steps {
            let states = self.prepare(k);
            if k % timing.sample_every == 0 {
                record(self.sample(k, states)).map_err(SimError::Recorder)?;
            }
            self.k = k;
            if k == timing.steps {
                break;
            }
            self.plant.step(&self.input, timing.dt)?;
            self.k = k + 1;
            if k % 256 == 0 {
                progress(k, timing.steps);
            }
        }
        progress(timing.steps, timing.steps);
        Ok(())
    }
}
