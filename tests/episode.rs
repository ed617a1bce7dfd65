//! Learning episodes (docs/learning.md): an agent flies the same run as a controller, batches
//! are deterministic whatever the thread count, and termination, truncation, autoreset,
//! action bounds and the reward mean what the documentation says.

mod common;

use uosl::assemble::{self, EpisodeOptions, RunOptions};
use uosl::config::Scenario;
use uosl::drive::ActionKind;
use uosl::episode::{
    Episode, EpisodeBatch, EpisodeError, InitialSpread, RewardWeights, ACTION_DIM, OBSERVATION_DIM,
};
use uosl::plant::PlantKind;

fn load(name: &str, sets: &[(&str, &str)]) -> Scenario {
    let sets: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scenario::load_with(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("assets/scenarios/{name}.toml")),
        &sets,
    )
    .expect("loads")
}

fn options(plant: PlantKind, action: ActionKind) -> EpisodeOptions {
    EpisodeOptions {
        plant,
        action,
        spread: InitialSpread::default(),
        reward: RewardWeights::default(),
        engine_per_thread: false,
        input_work: true,
    }
}

/// The proposed controller as an agent (rotor thrusts normalised to [−1, 1]) reproduces the
/// closed-loop run of the same scenario: the agent sees the sensors' estimate and the reference
/// the built-in controller sees, at the same steps. Only the normalisation's round-off (1e-16
/// relative) separates them, so 1e-9 over 2 s is a strict bound.
#[test]
fn a_controller_as_agent_flies_the_closed_loop_run() {
    for plant in PlantKind::ALL {
        let sc = load("gust_step", &[]);
        let mut ep = assemble::episode(&sc, &options(plant, ActionKind::RotorThrusts)).unwrap();
        let cl = sc.closed_loop().unwrap();
        let mut c = assemble::controller(cl, &sc, cl.controller).unwrap();
        let f_max = sc.params.max_rotor_thrust;
        let period = 1.0 / cl.rate_hz;
        let mut obs = [0.0; OBSERVATION_DIM];
        ep.reset(Some(0), &mut obs).unwrap();
        // The episode's run seed comes from its stream; give the reference run the same seed.
        let mut sc_seeded = sc.clone();
        sc_seeded.seed = ep.seed();
        let mut run = assemble::run(
            &sc_seeded,
            &RunOptions {
                plant,
                ..RunOptions::of(&sc)
            },
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            let e = ep.estimate();
            let r = ep.reference();
            let f = c.update(&e, &r, period).rotor_thrusts;
            let a: Vec<f64> = f.iter().map(|x| 2.0 * x / f_max - 1.0).collect();
            let out = ep.step(&a, &mut obs, None).unwrap();
            assert!(!out.terminated, "{:?}", out.failure);
            run.step().unwrap();
            let (x, y) = (ep.run().plant.state(), run.plant.state());
            worst = worst.max((x.q - y.q).amax()).max((x.qdot - y.qdot).amax());
        }
        assert!(worst < 1e-9, "{plant:?}: {worst:e}");
    }
}

fn random_actions(n: usize, step: u64) -> Vec<f64> {
    // A fixed pseudo-random sequence (no shared RNG state between threads).
    (0..n * ACTION_DIM)
        .map(|i| {
            let h = (i as u64 + 1)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add(step.wrapping_mul(0xD1B5_4A32_D192_ED03));
            ((h >> 11) as f64 / (1u64 << 53) as f64) * 0.4 - 0.2 + 0.05
        })
        .collect()
}

fn batch(sc: &Scenario, plant: PlantKind, n: usize) -> EpisodeBatch {
    batch_with(sc, plant, n, false)
}

/// With `as_vector_env`, the batch the vector environment builds: rapier plants on one engine
/// world per thread, no input work.
fn batch_with(sc: &Scenario, plant: PlantKind, n: usize, as_vector_env: bool) -> EpisodeBatch {
    let mut o = options(plant, ActionKind::RotorThrusts);
    o.engine_per_thread = as_vector_env;
    o.input_work = !as_vector_env;
    o.spread.q[6] = 5f64.to_radians();
    o.spread.qdot[0] = 0.2;
    EpisodeBatch::new((0..n).map(|_| assemble::episode(sc, &o).unwrap()).collect())
}

/// A rayon pool of `threads` threads.
fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn roll_out(
    sc: &Scenario,
    plant: PlantKind,
    n: usize,
    steps: u64,
    as_vector_env: bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut b = batch_with(sc, plant, n, as_vector_env);
    let mut obs = vec![0.0; n * OBSERVATION_DIM];
    b.reset(Some(42), &mut obs).unwrap();
    let mut all_obs = obs.clone();
    let mut rewards = Vec::new();
    for k in 0..steps {
        let out = b.step(&random_actions(n, k), &mut obs).unwrap();
        all_obs.extend_from_slice(&obs);
        rewards.extend(out.iter().map(|o| o.reward));
    }
    (all_obs, rewards)
}

/// Same seed, same batch, bit for bit, on one to three threads and from outside any rayon
/// pool (the caller and helper threads, as from Python), and with the rapier plants on
/// their own worlds and integrating the input work, or as the vector environment builds them
/// (`EpisodeOptions::engine_per_thread`, no `input_work`); episode `i` of a batch seeded `s`
/// is the single episode seeded `s + i`. gust_step has turbulence and sensor noise, and the
/// spread randomises the initial state (so the rapier plants differ in structure too: the
/// cable's anchor follows the initial swing), so every random process is exercised.
#[test]
fn batches_are_deterministic_whatever_the_thread_count() {
    let sc = load("gust_step", &[("duration", "0.1")]);
    for plant in PlantKind::ALL {
        let (one, two, three) = (pool(1), pool(2), pool(3));
        let a = one.install(|| roll_out(&sc, plant, 6, 150, false));
        let runs = [(&two, false), (&one, true), (&two, true), (&three, true)];
        let stepped_in_pools = runs
            .into_iter()
            .map(|(pool, shared)| pool.install(|| roll_out(&sc, plant, 6, 150, shared)));
        // Stepped from outside any pool, as from Python: the caller and its helper threads.
        let outside = roll_out(&sc, plant, 6, 150, true);
        for b in stepped_in_pools.chain([outside]) {
            assert_eq!(a.0.len(), b.0.len());
            assert!(a
                .0
                .iter()
                .zip(&b.0)
                .all(|(x, y)| x.to_bits() == y.to_bits()));
            assert!(a
                .1
                .iter()
                .zip(&b.1)
                .all(|(x, y)| x.to_bits() == y.to_bits()));
        }
        // Envs differ from each other (their seeds and spread differ).
        assert_ne!(
            a.0[0..OBSERVATION_DIM],
            a.0[OBSERVATION_DIM..2 * OBSERVATION_DIM]
        );
        // Env 3 of the batch is the single episode seeded 45, with the same actions.
        let mut single = batch(&sc, plant, 1);
        let mut obs = vec![0.0; OBSERVATION_DIM];
        single.reset(Some(45), &mut obs).unwrap();
        assert_eq!(obs[..], a.0[3 * OBSERVATION_DIM..4 * OBSERVATION_DIM]);
        for k in 0..20 {
            let acts = random_actions(6, k);
            single
                .step(&acts[3 * ACTION_DIM..4 * ACTION_DIM], &mut obs)
                .unwrap();
        }
        let at = (20 * 6 + 3) * OBSERVATION_DIM;
        assert_eq!(obs[..], a.0[at..at + OBSERVATION_DIM]);
    }
}

/// A batch's rapier plants on one engine world per thread step their engines together, a
/// chunk of episodes at a time in one world of the thread (`plant::step_engines_together`),
/// where their structure is the same: here the spread moves only position and velocity, not the
/// swing that sets the cable's anchor, so the plants group. Four plant steps per agent step
/// (`controller.rate_hz` 250) go in lockstep, with autoresets; 70 episodes make chunks of 16
/// (and one of 6) on one thread, of 8 (and one of 6) on two. The batch is bit for bit the batch
/// of plants on their own worlds, on one to three threads and from outside any pool.
#[test]
fn rapier_plants_stepped_together_match_their_own_worlds() {
    let sc = load(
        "gust_step",
        &[("duration", "0.12"), ("controller.rate_hz", "250")],
    );
    let n = 70;
    let roll = |shared: bool| {
        let mut o = options(PlantKind::Rapier, ActionKind::RotorThrusts);
        o.engine_per_thread = shared;
        o.spread.q[0] = 0.5;
        o.spread.qdot[0] = 0.2;
        o.spread.qdot[5] = 0.1;
        let mut b = EpisodeBatch::new(
            (0..n)
                .map(|_| assemble::episode(&sc, &o).unwrap())
                .collect(),
        );
        let mut obs = vec![0.0; n * OBSERVATION_DIM];
        b.reset(Some(7), &mut obs).unwrap();
        let mut all = obs.clone();
        let mut ends = 0;
        for k in 0..80 {
            let out = b.step(&random_actions(n, k), &mut obs).unwrap();
            all.extend_from_slice(&obs);
            all.extend(out.iter().map(|o| o.reward));
            ends += out.iter().filter(|o| o.truncated || o.terminated).count();
        }
        (all, ends)
    };
    let (one, two) = (pool(1), pool(2));
    let (own, ends) = one.install(|| roll(false));
    assert!(
        ends >= 2 * n,
        "{ends} episode ends: autoreset not exercised"
    );
    let three = pool(3);
    // In pools of one to three threads, and from outside any pool (as from Python).
    let stepped = [&one, &two, &three]
        .into_iter()
        .map(|pool| pool.install(|| roll(true)))
        .chain([roll(true)]);
    for (shared, _) in stepped {
        assert_eq!(own.len(), shared.len());
        let same = own
            .iter()
            .zip(&shared)
            .all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(
            same,
            "the batch stepped together differs from its plants stepped alone"
        );
    }
}

/// The spread draws every component within its half-width, differently per seed, the same for
/// the same seed; a spread that reaches ±90° is refused.
#[test]
fn the_initial_spread_is_uniform_within_its_bounds() {
    let sc = load("hover_swing", &[]);
    let mut o = options(PlantKind::Analytic, ActionKind::RotorThrusts);
    o.spread.q = [0.5, 0.5, 0.5, 0.1, 0.1, 0.2, 0.2, 0.2];
    o.spread.qdot = [0.3; 8];
    let mut ep = assemble::episode(&sc, &o).unwrap();
    let mut obs = [0.0; OBSERVATION_DIM];
    let mut starts = Vec::new();
    for seed in 0..200 {
        ep.reset(Some(seed), &mut obs).unwrap();
        let s = ep.run().plant.state();
        for i in 0..8 {
            assert!((s.q[i] - sc.initial.q[i]).abs() <= o.spread.q[i] + 1e-12);
            assert!((s.qdot[i] - sc.initial.qdot[i]).abs() <= o.spread.qdot[i] + 1e-12);
        }
        starts.push(s.q[6] - sc.initial.q[6]);
    }
    ep.reset(Some(7), &mut obs).unwrap();
    let again = ep.run().plant.state().q[6] - sc.initial.q[6];
    assert_eq!(again, starts[7]);
    // Uniform on ±0.2: mean 0 (σ/√n = 0.0082), variance h²/3 = 0.01333 (within 20 %).
    let mean = starts.iter().sum::<f64>() / 200.0;
    let var = starts.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 199.0;
    assert!(mean.abs() < 0.03, "{mean}");
    assert!((var / (0.04 / 3.0) - 1.0).abs() < 0.2, "{var}");
    o.spread.q[6] = 1.5;
    let err = assemble::episode(&sc, &o)
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("swing alpha") && err.contains("90"), "{err}");
}

/// The attitude action flies the attitude loop: a 10° roll command at the hover collective is
/// reached (the loop's steady state, within 0.3°); a 30° command past a 20° tilt bound
/// terminates the episode with the reason.
#[test]
fn the_attitude_action_is_flown_and_the_tilt_bound_terminates() {
    let sc = load(
        "hover_swing",
        &[
            ("initial.swing_deg", "[0.0, 0.0]"),
            ("limits.failure_tilt_deg", "20.0"),
        ],
    );
    let mut ep =
        assemble::episode(&sc, &options(PlantKind::Analytic, ActionKind::Attitude)).unwrap();
    let hover = (sc.params.uav_mass + sc.params.load_mass) * sc.params.gravity;
    let mut obs = [0.0; OBSERVATION_DIM];
    ep.reset(Some(1), &mut obs).unwrap();
    let roll = 10f64.to_radians();
    for _ in 0..1500 {
        let out = ep.step(&[roll, 0.0, 0.0, hover], &mut obs, None).unwrap();
        assert!(!out.terminated, "{:?}", out.failure);
    }
    let phi = ep.run().plant.state().q[3];
    assert!(
        (phi - roll).abs() < 0.3f64.to_radians(),
        "{}",
        phi.to_degrees()
    );
    assert!(
        (obs[6] - phi).abs() < 1e-12,
        "the observation's roll is the estimate's"
    );
    // Rotors 2 and 3 above hover, 1 and 4 below: a positive roll torque, past 20° soon.
    let mut ep =
        assemble::episode(&sc, &options(PlantKind::Analytic, ActionKind::RotorThrusts)).unwrap();
    ep.reset(Some(1), &mut obs).unwrap();
    let mut ended = None;
    for k in 0..3000 {
        let out = ep.step(&[-0.3, 0.0, 0.0, -0.3], &mut obs, None).unwrap();
        if out.terminated {
            ended = Some((k, out));
            break;
        }
        assert!(ep.run().plant.state().q[3] <= 20f64.to_radians());
    }
    let (k, out) = ended.expect("terminates");
    let phi = ep.run().plant.state().q[3];
    assert!(phi > 20f64.to_radians(), "{}", phi.to_degrees());
    assert!(out.failure.as_deref().unwrap().contains("tilt"), "{out:?}");
    assert!(k > 10, "not at once: {k}");
    assert_eq!(ep.step(&[0.0; 4], &mut obs, None), Err(EpisodeError::Ended));
}

/// Truncation at the scenario's duration (50 agent steps of 1 ms), the next-step autoreset of a
/// batch (reward 0, the reset observation), and bad actions named.
#[test]
fn truncation_autoreset_and_bad_actions() {
    let sc = load("hover_swing", &[("duration", "0.05")]);
    let mut b = EpisodeBatch::new(vec![assemble::episode(
        &sc,
        &options(PlantKind::Analytic, ActionKind::RotorThrusts),
    )
    .unwrap()]);
    let mut obs = vec![0.0; OBSERVATION_DIM];
    b.reset(Some(3), &mut obs).unwrap();
    let first = obs.clone();
    let hover_a = {
        let f = (sc.params.uav_mass + sc.params.load_mass) * sc.params.gravity / 4.0;
        2.0 * f / sc.params.max_rotor_thrust - 1.0
    };
    for k in 1..=50 {
        let out = b.step(&[hover_a; 4], &mut obs).unwrap();
        assert_eq!(out[0].truncated, k == 50, "step {k}");
        assert!(!out[0].terminated);
    }
    let out = b.step(&[hover_a; 4], &mut obs).unwrap();
    assert_eq!(out[0].reward, 0.0);
    assert!(!out[0].truncated && !out[0].terminated);
    // Reset from the stream's next seed: no initial spread, no noise, so the same start.
    assert_eq!(obs, first);
    let err = b.step(&[0.0, f64::NAN, 0.0, 0.0], &mut obs).unwrap_err();
    assert!(err.to_string().contains("component 1"), "{err}");
    assert!(b.step(&[0.0; 3], &mut obs).is_err());
}

/// The wrench bounds are what the rotors can give (the mixer's allocation at [0, F_max]), and
/// the attitude bounds are the scenario's tilt bound.
#[test]
fn action_bounds_are_the_vehicle_s() {
    let sc = load("hover_swing", &[]);
    let ep: Episode =
        assemble::episode(&sc, &options(PlantKind::Analytic, ActionKind::Wrench)).unwrap();
    let (lo, hi) = ep.action_bounds();
    let f = sc.params.max_rotor_thrust;
    let m = sc.params.mixer();
    let mut best = [0.0f64; 4];
    let mut worst = [0.0f64; 4];
    for bits in 0..16u32 {
        let thrusts: [f64; 4] = std::array::from_fn(|i| if bits >> i & 1 == 1 { f } else { 0.0 });
        let w = m.wrench(&thrusts);
        let u = [-w.collective, w.torque.x, w.torque.y, w.torque.z];
        for i in 0..4 {
            best[i] = best[i].max(u[i]);
            worst[i] = worst[i].min(u[i]);
        }
    }
    for i in 0..4 {
        assert!(
            (hi[i] - best[i]).abs() < 1e-12,
            "{i}: {} vs {}",
            hi[i],
            best[i]
        );
        assert!(
            (lo[i] - worst[i]).abs() < 1e-12,
            "{i}: {} vs {}",
            lo[i],
            worst[i]
        );
    }
    let ep = assemble::episode(&sc, &options(PlantKind::Analytic, ActionKind::Attitude)).unwrap();
    let (lo, hi) = ep.action_bounds();
    assert!((hi[0] - 45f64.to_radians()).abs() < 1e-15 && lo[1] == -hi[1]);
    assert!(assemble::episode(
        &load("hover_trim", &[]),
        &options(PlantKind::Analytic, ActionKind::Wrench)
    )
    .is_err());
}

/// The default reward at the start of a hover with a 10°, −10° swing: alive 1 minus the swing
/// term ‖σ‖² = 2 (10°)² = 0.0609 rad², with the rotors at hover (no effort) and the load nearly
/// at rest after one step (its tracking term below 1e-3).
#[test]
fn the_default_reward_is_the_documented_sum() {
    let sc = load("hover_swing", &[]);
    let mut ep =
        assemble::episode(&sc, &options(PlantKind::Analytic, ActionKind::RotorThrusts)).unwrap();
    let mut obs = [0.0; OBSERVATION_DIM];
    ep.reset(Some(0), &mut obs).unwrap();
    let f = (sc.params.uav_mass + sc.params.load_mass) * sc.params.gravity / 4.0;
    let a = 2.0 * f / sc.params.max_rotor_thrust - 1.0;
    let out = ep.step(&[a; 4], &mut obs, None).unwrap();
    let swing = 2.0 * 10f64.to_radians().powi(2);
    assert!((out.reward - (1.0 - swing)).abs() < 1e-3, "{}", out.reward);
    // Full thrust on every rotor: effort ¼ Σ ((F_max − F_h)/F_max)² weighted 0.1.
    ep.reset(Some(0), &mut obs).unwrap();
    let out2 = ep.step(&[1.0; 4], &mut obs, None).unwrap();
    let effort = 0.1 * ((sc.params.max_rotor_thrust - f) / sc.params.max_rotor_thrust).powi(2);
    assert!(
        (out.reward - out2.reward - effort).abs() < 2e-3,
        "{} {}",
        out.reward,
        out2.reward
    );
}

/// A batch's first reset without a seed seeds episode `i` from the scenario's seed + i: the
/// episodes differ (their spread and noise) and the batch is the one seeded explicitly.
#[test]
fn an_unseeded_batch_differs_per_episode_and_is_reproducible() {
    let sc = load("gust_step", &[]);
    let mut a = batch(&sc, PlantKind::Analytic, 3);
    let mut b = batch(&sc, PlantKind::Analytic, 3);
    let mut oa = vec![0.0; 3 * OBSERVATION_DIM];
    let mut ob = oa.clone();
    a.reset(None, &mut oa).unwrap();
    b.reset(Some(sc.seed), &mut ob).unwrap();
    assert_eq!(oa, ob);
    assert_ne!(
        oa[..OBSERVATION_DIM],
        oa[OBSERVATION_DIM..2 * OBSERVATION_DIM]
    );
}
