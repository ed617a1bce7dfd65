//! Episodes for learning agents (docs/learning.md): one run of a scenario stepped one controller
//! period at a time by an agent's action, with an observation (the sensors' estimate and the
//! reference), a reward, and termination on the scenario's failure bounds or divergence. The
//! run is the composition root's (`crate::assemble::episode`), so an agent flies the same plant,
//! sensors, disturbances and motors as every controller. [`EpisodeBatch`] steps many episodes in
//! parallel (rayon), each independent of the others and of the thread count.

mod observation;
mod reward;

pub use observation::{observation_bounds, OBSERVATION_DIM, OBSERVATION_NAMES};
pub use reward::RewardWeights;

use arrayvec::ArrayVec;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use crate::drive::{ActionKind, AgentDriver};
use crate::model::State;
use crate::plant::rapier::step_engines_together;
use crate::plant::{analytic, AnalyticPlant, RapierPlant};
use crate::record::Recorder;
use crate::sim::Run;
use uosl_controllers::{Estimate, Reference, VehicleModel};

/// The number of action components of every kind.
pub const ACTION_DIM: usize = 4;

/// Half-widths of the uniform spread added to the scenario's initial state at each reset
/// (zero: every episode starts where the scenario does).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InitialSpread {
    /// For `q` [m, rad].
    pub q: [f64; 8],
    /// For `q̇` [m/s, rad/s].
    pub qdot: [f64; 8],
}

impl InitialSpread {
    /// `base` moved by a uniform draw in ±half-width per component (all 16 drawn, whatever
    /// their widths, so a width changes no other component's draw).
    pub fn apply(&self, base: &State, rng: &mut Xoshiro256PlusPlus) -> State {
        let mut s = *base;
        for i in 0..8 {
            s.q[i] += self.q[i] * (2.0 * rng.random::<f64>() - 1.0);
        }
        for i in 0..8 {
            s.qdot[i] += self.qdot[i] * (2.0 * rng.random::<f64>() - 1.0);
        }
        s
    }
}

/// Where an episode has failed: the scenario's `[limits] failure_swing_deg` and
/// `failure_tilt_deg`, in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailureBounds {
    /// Largest |α|, |β| [rad].
    pub swing: f64,
    /// Largest |φ|, |θ| [rad].
    pub tilt: f64,
}

/// How episodes run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeSettings {
    /// The action.
    pub action: ActionKind,
    /// Agent steps (controller periods) before truncation.
    pub max_steps: u64,
    /// Initial-state randomisation.
    pub spread: InitialSpread,
    /// The default reward's weights.
    pub reward: RewardWeights,
    /// Termination bounds.
    pub failure: FailureBounds,
}

/// What the vehicle's numbers mean to the agent: action bounds and the effort reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleFacts {
    /// Largest rotor thrust `F_max` [N].
    pub max_rotor_thrust: f64,
    /// Rotor thrust of a trimmed hover, `(m_q + m_p) g / 4` [N].
    pub hover_rotor_thrust: f64,
    /// Largest roll and pitch torque the rotors give, `2 l_r/√2 F_max` [N·m].
    pub max_tilt_torque: f64,
    /// Largest yaw torque, `2 c_q F_max` [N·m].
    pub max_yaw_torque: f64,
    /// The vehicle as the controllers believe it (for the load position estimate).
    pub believed: VehicleModel,
}

/// Where an episode starts: its seed (for every random process of the run) and initial state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStart {
    /// The run's seed.
    pub seed: u64,
    /// The initial state.
    pub initial: State,
}

/// Builds one episode's run (the composition root's closure over its scenario).
pub type RunFactory =
    Box<dyn FnMut(&EpisodeStart) -> Result<Run<AgentDriver>, String> + Send + Sync>;

/// Why an episode cannot go on.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum EpisodeError {
    /// The action is not one the space holds (wrong length or not finite).
    #[error("action: {0}")]
    Action(String),
    /// A step after the episode ended, before a reset.
    #[error("the episode has ended: reset it before stepping")]
    Ended,
    /// The run could not be built or recorded.
    #[error("{0}")]
    Run(String),
}

/// What one agent step gave.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepOutcome {
    /// The reward of the step (docs/learning.md 4).
    pub reward: f64,
    /// The episode failed: past the failure bounds, or the plant left its domain.
    pub terminated: bool,
    /// The episode reached its length.
    pub truncated: bool,
    /// Why it terminated.
    pub failure: Option<String>,
}

/// One episode: a run driven by an agent.
pub struct Episode {
    factory: RunFactory,
    base: State,
    settings: EpisodeSettings,
    facts: VehicleFacts,
    stream: Xoshiro256PlusPlus,
    run: Run<AgentDriver>,
    steps: u64,
    ended: bool,
    seed: u64,
    base_seed: u64,
}

impl Episode {
    /// An episode of the runs `factory` builds from `base` (the scenario's initial state),
    /// its seed stream started from `seed` (the scenario's).
    pub fn new(
        mut factory: RunFactory,
        base: State,
        settings: EpisodeSettings,
        facts: VehicleFacts,
        seed: u64,
    ) -> Result<Self, EpisodeError> {
        let run = factory(&EpisodeStart {
            seed,
            initial: base,
        })
        .map_err(EpisodeError::Run)?;
        Ok(Self {
            factory,
            base,
            settings,
            facts,
            stream: Xoshiro256PlusPlus::seed_from_u64(seed),
            run,
            steps: 0,
            ended: false,
            seed,
            base_seed: seed,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &EpisodeSettings {
        &self.settings
    }

    /// The vehicle facts.
    pub fn facts(&self) -> &VehicleFacts {
        &self.facts
    }

    /// The run as it is (plant, driver, environment).
    pub fn run(&self) -> &Run<AgentDriver> {
        &self.run
    }

    /// The seed of the current episode's run.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The seed the episode was created with (the scenario's).
    pub fn base_seed(&self) -> u64 {
        self.base_seed
    }

    /// Agent steps taken in this episode.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Lowest and highest action of the episode's kind (docs/learning.md 2): rotor thrusts
    /// normalised to [−1, 1]; wrench and attitude in physical units.
    pub fn action_bounds(&self) -> ([f64; ACTION_DIM], [f64; ACTION_DIM]) {
        let f = &self.facts;
        let up = 4.0 * f.max_rotor_thrust;
        match self.settings.action {
            ActionKind::RotorThrusts => ([-1.0; 4], [1.0; 4]),
            ActionKind::Wrench => (
                [
                    0.0,
                    -f.max_tilt_torque,
                    -f.max_tilt_torque,
                    -f.max_yaw_torque,
                ],
                [up, f.max_tilt_torque, f.max_tilt_torque, f.max_yaw_torque],
            ),
            ActionKind::Attitude => {
                let tilt = self.settings.failure.tilt;
                let pi = std::f64::consts::PI;
                ([-tilt, -tilt, -pi, 0.0], [tilt, tilt, pi, up])
            }
        }
    }

    /// The action in physical units, clipped to the bounds; an action that is not 4 finite
    /// numbers is an error.
    pub fn physical_action(&self, action: &[f64]) -> Result<[f64; 4], EpisodeError> {
        if action.len() != ACTION_DIM {
            return Err(EpisodeError::Action(format!(
                "{} numbers given, the {} space has {ACTION_DIM}",
                action.len(),
                self.settings.action
            )));
        }
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return Err(EpisodeError::Action(format!(
                "component {i} is {} (actions must be finite)",
                action[i]
            )));
        }
        let (lo, hi) = self.action_bounds();
        let a: [f64; 4] = std::array::from_fn(|i| action[i].clamp(lo[i], hi[i]));
        Ok(match self.settings.action {
            // [−1, 1] onto [0, F_max].
            ActionKind::RotorThrusts => a.map(|x| 0.5 * (x + 1.0) * self.facts.max_rotor_thrust),
            _ => a,
        })
    }

    /// Starts a new episode; `seed` restarts the seed stream (as gymnasium's `reset(seed=)`),
    /// otherwise the stream goes on. Writes the first observation into `obs`.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EpisodeError> {
        if let Some(s) = seed {
            self.stream = Xoshiro256PlusPlus::seed_from_u64(s);
        }
        let run_seed = self.stream.random::<u64>();
        let mut init_rng = Xoshiro256PlusPlus::seed_from_u64(run_seed ^ 0x494E_4954_5354_4154);
        let initial = self.settings.spread.apply(&self.base, &mut init_rng);
        self.run = (self.factory)(&EpisodeStart {
            seed: run_seed,
            initial,
        })
        .map_err(EpisodeError::Run)?;
        self.seed = run_seed;
        self.steps = 0;
        self.ended = false;
        self.observe(obs);
        Ok(())
    }

    /// The sensors' estimate now (what the observation is made of).
    pub fn estimate(&mut self) -> Estimate {
        estimate_now(&mut self.run)
    }

    /// The reference now.
    pub fn reference(&self) -> Reference {
        self.run.driver.reference.at(self.run.time())
    }

    /// The observation now (docs/learning.md 3) into `obs` ([`OBSERVATION_DIM`] numbers).
    pub fn observe(&mut self, obs: &mut [f64]) {
        let r = self.reference();
        self.observe_with(&r, obs);
    }

    /// [`Episode::observe`] with the reference now.
    fn observe_with(&mut self, r: &Reference, obs: &mut [f64]) {
        let e = self.estimate();
        observation::write(&e, r, &self.facts.believed, obs);
    }

    /// One agent step: the action held for one controller period, then the observation into
    /// `obs`. With `recorder`, each plant step's sample goes to it where a run would record.
    pub fn step(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        mut recorder: Option<&mut dyn Recorder>,
    ) -> Result<StepOutcome, EpisodeError> {
        let mut failure = None;
        for _ in 0..self.begin_step(action)? {
            let r = match recorder.as_deref_mut() {
                Some(rec) => self.run.step_recorded(rec).map_err(|e| e.to_string()),
                None => self.run.step().map_err(|e| e.to_string()),
            };
            if let Err(e) = r {
                failure = Some(e);
                break;
            }
        }
        Ok(self.finish_step(failure, obs))
    }

    /// The start of an agent step (see [`Episode::step`]): the action set. Returns the plant
    /// steps it holds for.
    fn begin_step(&mut self, action: &[f64]) -> Result<u64, EpisodeError> {
        if self.ended {
            return Err(EpisodeError::Ended);
        }
        let a = self.physical_action(action)?;
        self.run.driver.set_action(a);
        Ok(self.run.driver.control_every())
    }

    /// The end of an agent step after its plant steps, which stopped on `failure` if one
    /// failed: the bounds, the observation into `obs`, the reward, the end.
    fn finish_step(&mut self, mut failure: Option<String>, obs: &mut [f64]) -> StepOutcome {
        self.steps += 1;
        if failure.is_none() {
            failure = self.past_bounds(&self.run.plant.state());
        }
        let r = self.reference();
        self.observe_with(&r, obs);
        let reward = reward::default_reward(&self.settings.reward, &self.run, &r, &self.facts);
        let terminated = failure.is_some();
        let truncated = !terminated && self.steps >= self.settings.max_steps;
        self.ended = terminated || truncated;
        StepOutcome {
            reward,
            terminated,
            truncated,
            failure,
        }
    }

    /// Hands `recorder` the sample of the current step (the end of an episode).
    pub fn record_now(&self, recorder: &mut dyn Recorder) -> Result<(), EpisodeError> {
        let k = self.run.step_index();
        let sample = self
            .run
            .sample(k, self.run.plant.state(), None, true, false);
        recorder
            .record(&sample)
            .map_err(|e| EpisodeError::Run(format!("recording failed: {e:#}")))
    }

    /// The failure the true state shows, if any.
    fn past_bounds(&self, s: &State) -> Option<String> {
        let b = self.settings.failure;
        let swing = s.q[6].abs().max(s.q[7].abs());
        let tilt = s.q[3].abs().max(s.q[4].abs());
        if swing.is_nan() || swing > b.swing {
            Some(format!(
                "swing {:.1}° past the failure bound {:.1}° at t = {:.3} s",
                swing.to_degrees(),
                b.swing.to_degrees(),
                self.run.time()
            ))
        } else if tilt.is_nan() || tilt > b.tilt {
            Some(format!(
                "tilt {:.1}° past the failure bound {:.1}° at t = {:.3} s",
                tilt.to_degrees(),
                b.tilt.to_degrees(),
                self.run.time()
            ))
        } else {
            None
        }
    }
}

/// The sensors' estimate of an agent-driven run at its current step (measured once per step:
/// the next tick reuses it).
pub fn estimate_now(run: &mut Run<AgentDriver>) -> Estimate {
    let (k, t) = (run.step_index(), run.time());
    run.driver.sensors.observe_plant(k, t, run.plant.as_ref())
}

/// Many independent episodes stepped together, in parallel, with gymnasium's next-step
/// autoreset: the step after an episode ends resets it (reward 0, not terminated, not
/// truncated) instead of stepping it. Every episode has its own seed stream, so a batch is
/// bit-identical whatever the number of threads.
pub struct EpisodeBatch {
    /// The episodes.
    pub episodes: Vec<Episode>,
    autoreset: Vec<bool>,
    started: bool,
}

impl EpisodeBatch {
    /// A batch of these episodes.
    pub fn new(episodes: Vec<Episode>) -> Self {
        let n = episodes.len();
        Self {
            episodes,
            autoreset: vec![false; n],
            started: false,
        }
    }

    /// Number of episodes.
    pub fn len(&self) -> usize {
        self.episodes.len()
    }

    /// No episodes.
    pub fn is_empty(&self) -> bool {
        self.episodes.is_empty()
    }

    /// Resets every episode; with `seed`, episode `i` restarts its stream from `seed + i`
    /// (gymnasium's convention for vector environments). The first reset without a seed uses
    /// the scenario's seed the same way, so that episodes differ from each other and a batch is still
    /// reproducible. `obs` holds `len × OBSERVATION_DIM`.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EpisodeError> {
        let seed = match (seed, self.started, self.episodes.first()) {
            (None, false, Some(e)) => Some(e.base_seed()),
            _ => seed,
        };
        self.started = true;
        let mut results: Vec<Result<(), EpisodeError>> = Vec::new();
        results.resize_with(self.episodes.len(), || Ok(()));
        let chunk = chunk_len(self.episodes.len());
        let chunks = self
            .episodes
            .chunks_mut(chunk)
            .zip(obs.chunks_mut(chunk * OBSERVATION_DIM))
            .zip(results.chunks_mut(chunk))
            .enumerate();
        in_place_chunks(chunks, |(c, ((eps, obs), res))| {
            for (j, ((e, o), r)) in eps
                .iter_mut()
                .zip(obs.chunks_mut(OBSERVATION_DIM))
                .zip(res)
                .enumerate()
            {
                let i = c * chunk + j;
                *r = e.reset(seed.map(|s| s.wrapping_add(i as u64)), o);
            }
        });
        self.autoreset.iter_mut().for_each(|a| *a = false);
        results.into_iter().collect()
    }

    /// One step of every episode with `actions` (`len × ACTION_DIM`); observations into `obs`,
    /// every episode's row of it written when the step succeeds. Episodes that ended on the
    /// previous step are reset instead (their action is ignored).
    /// The first bad action (by index) is the error, and then no episode has moved.
    pub fn step(
        &mut self,
        actions: &[f64],
        obs: &mut [f64],
    ) -> Result<Vec<StepOutcome>, EpisodeError> {
        let n = self.episodes.len();
        if actions.len() != n * ACTION_DIM {
            return Err(EpisodeError::Action(format!(
                "{} numbers given for {n} environments of {ACTION_DIM}",
                actions.len()
            )));
        }
        // Finite actions everywhere, checked before any episode moves (an episode clips the
        // rest to its bounds).
        if let Some(j) = actions.iter().position(|a| !a.is_finite()) {
            let (i, c) = (j / ACTION_DIM, j % ACTION_DIM);
            if !self.autoreset[i] {
                return Err(EpisodeError::Action(format!(
                    "environment {i}: component {c} is {} (actions must be finite)",
                    actions[j]
                )));
            }
        }
        let mut results: Vec<Result<StepOutcome, EpisodeError>> = Vec::new();
        results.resize_with(n, || Ok(StepOutcome::default()));
        let chunk = chunk_len(n);
        let chunks = self
            .episodes
            .chunks_mut(chunk)
            .zip(self.autoreset.chunks(chunk))
            .zip(actions.chunks(chunk * ACTION_DIM))
            .zip(obs.chunks_mut(chunk * OBSERVATION_DIM))
            .zip(results.chunks_mut(chunk));
        in_place_chunks(chunks, |((((eps, resets), acts), obs), res)| {
            step_chunk(eps, resets, acts, obs, res);
        });
        let mut out = Vec::with_capacity(n);
        for (i, r) in results.into_iter().enumerate() {
            let r = r?;
            self.autoreset[i] = r.terminated || r.truncated;
            out.push(r);
        }
        Ok(out)
    }

    /// Episodes that will reset at the next step.
    pub fn pending_resets(&self) -> &[bool] {
        &self.autoreset
    }
}

/// The most episodes in a chunk (see [`chunk_len`]).
const MAX_CHUNK: usize = 16;

/// Episodes per chunk of a batch of `n` that a thread takes at a time in [`in_place_chunks`],
/// and whose rapier plants' engines step together ([`step_chunk`]): one rapier step of 16
/// vehicles costs about half of 16 steps of one, of 4 about two thirds (docs/learning.md 7),
/// so as large as [`MAX_CHUNK`] while each thread of the pool still gets 4 chunks or more to
/// balance cores of unequal speed, and 4 or more however small the batch. How the episodes
/// are chunked changes none of their numbers.
fn chunk_len(n: usize) -> usize {
    (n / (4 * rayon::current_num_threads().max(1))).clamp(4, MAX_CHUNK)
}

/// One step of a chunk of the batch: each episode resets (where `resets` says) or takes one
/// agent step with its action, as [`Episode::reset`] and [`Episode::step`] do, into `obs` and
/// `res`. The stepping episodes take their plant steps in lockstep, so that at each, the
/// pending engine steps of their rapier plants go together
/// ([`crate::plant::rapier::step_engines_together`]) and their analytic plants' RK4 steps go
/// four at a time in SIMD lanes ([`crate::plant::analytic::step_together`]); each episode's
/// numbers are those it has stepped alone.
fn step_chunk(
    eps: &mut [Episode],
    resets: &[bool],
    acts: &[f64],
    obs: &mut [f64],
    res: &mut [Result<StepOutcome, EpisodeError>],
) {
    debug_assert!(eps.len() <= MAX_CHUNK);
    // Plant steps left in each episode's agent step, and the failure that ended them.
    let mut left = [0u64; MAX_CHUNK];
    let mut failure: [Option<String>; MAX_CHUNK] = Default::default();
    let mut stepping = [false; MAX_CHUNK];
    for (i, (((e, &reset), a), o)) in eps
        .iter_mut()
        .zip(resets)
        .zip(acts.chunks(ACTION_DIM))
        .zip(obs.chunks_mut(OBSERVATION_DIM))
        .enumerate()
    {
        res[i] = if reset {
            e.reset(None, o).map(|_| StepOutcome::default())
        } else {
            e.begin_step(a).map(|n| {
                left[i] = n;
                stepping[i] = true;
                StepOutcome::default()
            })
        };
    }
    // Every round takes one plant step of each episode with steps left (or ends its steps).
    while left.iter().any(|&n| n > 0) {
        let mut pending = [false; MAX_CHUNK];
        for (i, e) in eps.iter_mut().enumerate() {
            if left[i] == 0 {
                continue;
            }
            match e.run.begin_step() {
                Ok(true) => pending[i] = true,
                Ok(false) => left[i] -= 1,
                Err(err) => {
                    failure[i] = Some(err.to_string());
                    left[i] = 0;
                }
            }
        }
        if !pending.contains(&true) {
            continue;
        }
        {
            let mut engines = ArrayVec::<&mut RapierPlant, MAX_CHUNK>::new();
            let mut analytic = ArrayVec::<&mut AnalyticPlant, MAX_CHUNK>::new();
            for (e, _) in eps.iter_mut().zip(pending).filter(|(_, p)| *p) {
                if e.run.plant.rapier_mut().is_some() {
                    engines.extend(e.run.plant.rapier_mut());
                } else {
                    analytic.extend(e.run.plant.analytic_mut());
                }
            }
            step_engines_together(&mut engines);
            analytic::step_together(&mut analytic);
        }
        for (i, e) in eps.iter_mut().enumerate() {
            if !pending[i] {
                continue;
            }
            match e.run.finish_step() {
                Ok(()) => left[i] -= 1,
                Err(err) => {
                    failure[i] = Some(err.to_string());
                    left[i] = 0;
                }
            }
        }
    }
    for (i, (e, o)) in eps
        .iter_mut()
        .zip(obs.chunks_mut(OBSERVATION_DIM))
        .enumerate()
    {
        if stepping[i] {
            res[i] = Ok(e.finish_step(failure[i].take(), o));
        }
    }
}

/// Calls `f` on every item of `items`, on the calling thread and on helper threads, so that as
/// many threads work as the current rayon pool has (`rayon::current_num_threads`). The calling
/// thread works instead of waiting: called from outside any pool (Python's thread), a step
/// wakes no thread that is not to work and never waits for one to start. Which thread takes
/// an item changes nothing of its result (each episode is stepped alone).
///
/// **Threads keep their items.** Participant `t` of `T` first takes, in order, the `t`-th of
/// `T` equal blocks of the items, then what is left of the others' blocks from their ends
/// (where their owners come last). A batch is stepped again and again, so each thread steps
/// nearly the same episodes every time and finds them in its own core's cache: 256 analytic
/// environments do not fit one core's L2 (1 MiB here), half of them do. Taken in turn from
/// one queue instead, they moved between the cores from step to step, and the batch stepped
/// 15 % slower (docs/learning.md 7).
///
/// **Helpers.** Inside a pool the helpers are that pool's other threads. Outside, they are the
/// threads of [`outside_helpers`], one fewer than the global pool's: the caller is the last.
/// (Spawned on the global pool, the helper's task also woke its idle worker at every step, a
/// third thread on the cores.)
fn in_place_chunks<I, F>(items: I, f: F)
where
    I: Iterator + Send,
    I::Item: Send,
    F: Fn(I::Item) + Sync,
{
    // One lock per item, each taken once by whichever participant comes to it first; a panic
    // in `f` happens outside the lock, so no lock is ever poisoned by one.
    let slots: Vec<Mutex<Option<I::Item>>> = items.map(|i| Mutex::new(Some(i))).collect();
    let inside = rayon::current_thread_index().is_some();
    let outside = if inside { None } else { outside_helpers() };
    let helpers = match (inside, outside) {
        (true, _) => rayon::current_num_threads().saturating_sub(1),
        (false, Some(pool)) => pool.current_num_threads(),
        (false, None) => 0,
    };
    let parties = helpers + 1;
    let block = |b: usize| (b * slots.len() / parties)..((b + 1) * slots.len() / parties);
    let take =
        |i: usize| -> Option<I::Item> { slots[i].lock().unwrap_or_else(|p| p.into_inner()).take() };
    let work = |t: usize| {
        let t = t % parties;
        let own = block(t);
        let others = (1..parties).flat_map(|k| block((t + k) % parties).rev());
        for item in own.chain(others).filter_map(take) {
            f(item);
        }
    };
    let started = CALLS_STARTED.fetch_add(1, Ordering::Relaxed) + 1;
    if inside {
        // A pool thread's index is its participant number: the caller's too.
        let me = || rayon::current_thread_index().unwrap_or(0);
        rayon::in_place_scope(|s| {
            for _ in 0..helpers {
                s.spawn(|_| work(me()));
            }
            work(me());
        });
        for _ in 0..helpers {
            rayon::spawn(move || linger(started));
        }
    } else if let Some(pool) = outside {
        // The caller is participant 0, helper thread `i` participant `i + 1`.
        pool.in_place_scope(|s| {
            for _ in 0..helpers {
                s.spawn(|_| work(rayon::current_thread_index().map_or(0, |i| i + 1)));
            }
            work(0);
        });
        for _ in 0..helpers {
            pool.spawn(move || linger(started));
        }
    } else {
        work(0);
    }
}

/// The helper threads of [`in_place_chunks`] called from outside any rayon pool: a pool of one
/// thread fewer than the global pool (so `RAYON_NUM_THREADS` sets both), built at the first
/// such call; `None` for a global pool of one thread, or if the threads cannot be started
/// (then the caller steps the batch alone: the same numbers, slower).
fn outside_helpers() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        let helpers = rayon::current_num_threads().saturating_sub(1);
        (helpers > 0)
            .then(|| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(helpers)
                    .thread_name(|i| format!("uosl-batch-{i}"))
                    .build()
                    .ok()
            })
            .flatten()
    })
    .as_ref()
}

/// Calls of [`in_place_chunks`] begun in this process.
static CALLS_STARTED: AtomicU64 = AtomicU64::new(0);

/// How long a helper thread waits for the next call of [`in_place_chunks`] after one ends,
/// spinning (see [`linger`]).
const LINGER: Duration = Duration::from_micros(200);

/// Keeps a pool thread awake for up to [`LINGER`] after call `started` of [`in_place_chunks`],
/// until the next call begins: a batch is stepped again and again with a little of the caller's
/// work between (Python's, a policy's), and a pool thread that has gone to sleep takes tens of
/// microseconds to wake (more on a virtual machine, whose idle core the host must wake first),
/// which on this machine cost a 256-environment analytic step 10-25 % (docs/learning.md 7).
/// Costs up to [`LINGER`] of one core per helper thread after each call; returns at once when the
/// next call begins, and its thread then takes that call's task.
fn linger(started: u64) {
    let t0 = Instant::now();
    while CALLS_STARTED.load(Ordering::Relaxed) == started {
        for _ in 0..64 {
            std::hint::spin_loop();
        }
        if t0.elapsed() >= LINGER {
            break;
        }
    }
}
