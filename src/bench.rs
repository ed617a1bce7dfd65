//! `uosl bench`: each scenario's whole loop (controller, sensors, motors, disturbances, plant;
//! nothing recorded) timed on a plant, beside the rapier cable world alone as the same-run
//! reference.

use serde::Serialize;

use crate::assemble::{self, RunOptions};
use crate::config::Scenario;
use crate::model::Params;
use nalgebra::Vector3;

use crate::plant::{trimmed_hover, Plant, PlantKind, RapierOptions, RapierPlant};

/// One row of `uosl bench`.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// Scenario name.
    pub scenario: String,
    /// Plant.
    pub plant: String,
    /// Steps timed per pass.
    pub steps: u64,
    /// Passes timed (the figures are their median).
    pub passes: usize,
    /// Steps per second (wall).
    pub steps_per_s: f64,
    /// Wall time per step [µs].
    pub us_per_step: f64,
    /// Simulated time / wall time.
    pub real_time_factor: f64,
    /// For rapier rows: µs/step over that of the rapier cable world alone, measured in the
    /// same run ([`engine_reference`]).
    pub vs_engine: Option<f64>,
    /// Why it did not run, when it did not.
    pub skipped: Option<String>,
}

/// At least this many passes per row...
const BENCH_MIN_PASSES: usize = 5;
/// ...and at least this much timed wall [s], so that a burst of load on a shared machine
/// moves the median of a short scenario no more than it moves a long one's.
const BENCH_MIN_WALL_S: f64 = 0.5;
/// Cap on the passes of a very short scenario.
const BENCH_MAX_PASSES: usize = 200;

impl BenchRow {
    fn new(scenario: &str, plant: &str, steps: u64) -> Self {
        Self {
            scenario: scenario.into(),
            plant: plant.into(),
            steps,
            passes: 0,
            steps_per_s: f64::NAN,
            us_per_step: f64::NAN,
            real_time_factor: f64::NAN,
            vs_engine: None,
            skipped: None,
        }
    }

    /// Times `pass` (one pass of `steps` steps of `dt` [s], returning its wall time [s])
    /// until both minimums are met, and fills the row from the median pass.
    fn time_passes(mut self, dt: f64, mut pass: impl FnMut() -> Result<f64, String>) -> Self {
        let mut times = Vec::new();
        while times.len() < BENCH_MIN_PASSES
            || (times.iter().sum::<f64>() < BENCH_MIN_WALL_S && times.len() < BENCH_MAX_PASSES)
        {
            match pass() {
                Ok(t) => times.push(t),
                Err(why) => {
                    self.skipped = Some(why);
                    return self;
                }
            }
        }
        self.with_median(times, dt)
    }

    /// The row's figures from the median of `times` (each a pass of `steps` steps of `dt` [s]).
    fn with_median(mut self, mut times: Vec<f64>, dt: f64) -> Self {
        times.sort_by(f64::total_cmp);
        let wall = times[times.len() / 2];
        self.passes = times.len();
        self.steps_per_s = self.steps as f64 / wall;
        self.us_per_step = wall * 1e6 / self.steps as f64;
        self.real_time_factor = self.steps as f64 * dt / wall;
        self
    }
}

/// Times `sc`'s whole loop (nothing recorded) on `plant` over its duration: the median of at
/// least 5 passes and 0.5 s of timed wall, each pass from a fresh start.
pub fn bench(sc: &Scenario, plant: PlantKind) -> BenchRow {
    // Nothing reads the input work of a timed run.
    let o = RunOptions {
        plant,
        input_work: false,
        ..RunOptions::of(sc)
    };
    let steps = (sc.duration / sc.dt()).round() as u64;
    let row = BenchRow::new(&sc.name, plant.name(), steps);
    if sc.team.is_some() {
        return row.time_passes(sc.dt(), || team_pass(sc, &o, steps));
    }
    row.time_passes(sc.dt(), || {
        let mut run = assemble::run(sc, &o).map_err(|e| format!("{e:#}"))?;
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            run.step().map_err(|e| e.to_string())?;
        }
        Ok(t0.elapsed().as_secs_f64())
    })
}

/// The same-run reference for the rapier rows: the rapier cable world alone (the UAV of `p`,
/// its load and the cable joint with the default solver settings, stepping a trimmed hover at
/// 1 ms) with none of our force application, state reading, controller or disturbances.
pub fn engine_reference(p: &Params, steps: u64) -> BenchRow {
    let (s0, input) = trimmed_hover(p, 10.0);
    let row = BenchRow::new("(rapier cable world alone)", "rapier", steps);
    row.time_passes(1e-3, || {
        let mut plant = RapierPlant::new(p.clone(), s0, RapierOptions::default());
        // One full plant step sets the hover's forces (they persist in the engine).
        plant.step(&input, 1e-3).map_err(|e| e.to_string())?;
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            plant.engine_step_only();
        }
        Ok(t0.elapsed().as_secs_f64())
    })
}

/// The wake models whose stage [`downwash_stage`] times, with their labels.
const STAGE_MODELS: [(&str, Option<crate::environment::WakeModel>, bool); 4] = [
    ("no downwash", None, false),
    ("tophat", Some(crate::environment::WakeModel::TopHat), false),
    (
        "merged_jet",
        Some(crate::environment::WakeModel::MergedJet),
        false,
    ),
    (
        "merged_jet over a ground 1.5 m below",
        Some(crate::environment::WakeModel::MergedJet),
        true,
    ),
];

/// Rounds of [`downwash_stage`]: every model is timed once per round, in turn, so that a
/// change in the machine's load moves every row alike.
const STAGE_ROUNDS: usize = 21;

/// The disturbance stage of `sc` alone (pushes, wind, drag, downwash: `Disturbances::wrench`,
/// what a closed-loop step spends on them) with each wake model in turn, on the same hovering
/// state with the load hanging under its hook: 100 000 calls per pass, the models' passes
/// interleaved over 21 rounds, the median pass of each. Rows are labelled
/// `downwash stage: MODEL`; their difference is the stage's cost in a step.
pub fn downwash_stage(sc: &Scenario) -> Vec<BenchRow> {
    use crate::environment::{Context, Ground};
    let steps = 100_000u64;
    let (state, input) = trimmed_hover(&sc.params, 10.0);
    let load = crate::model::kinematics::Kinematics::new(&sc.params, &state).load_position;
    let scenarios: Vec<Scenario> = STAGE_MODELS
        .iter()
        .map(|&(_, model, over_ground)| {
            let mut s = sc.clone();
            s.disturbances.downwash = model.is_some();
            if let Some(m) = model {
                s.disturbances.downwash_settings.model = m;
            }
            s.disturbances.ground = over_ground.then_some(Ground {
                height: load.z + 0.5,
                ground_effect: true,
                ..Ground::default()
            });
            s
        })
        .collect();
    let pass = |s: &Scenario| {
        let mut env = assemble::environment(s);
        let params = env.params.clone();
        let c = Context {
            params: &params,
            state: &state,
            load_position: load,
            load_velocity: nalgebra::Vector3::zeros(),
            rotor_thrusts: &input.rotor_thrusts,
        };
        let t0 = std::time::Instant::now();
        let mut sink = 0.0;
        for k in 0..steps {
            let w = env.disturbances.wrench(k as f64 * s.dt(), s.dt(), &c);
            sink += w.load_force.z;
        }
        std::hint::black_box(sink);
        t0.elapsed().as_secs_f64()
    };
    let mut times = vec![Vec::with_capacity(STAGE_ROUNDS); scenarios.len()];
    for _ in 0..STAGE_ROUNDS {
        for (s, t) in scenarios.iter().zip(&mut times) {
            t.push(pass(s));
        }
    }
    STAGE_MODELS
        .iter()
        .zip(times)
        .map(|(&(name, ..), mut t)| {
            t.sort_by(f64::total_cmp);
            let wall = t[t.len() / 2];
            let mut row = BenchRow::new(&format!("downwash stage: {name}"), "any", steps);
            row.passes = t.len();
            row.steps_per_s = steps as f64 / wall;
            row.us_per_step = wall * 1e6 / steps as f64;
            row.real_time_factor = steps as f64 * sc.dt() / wall;
            row
        })
        .collect()
}

/// Rounds of [`contact_cost`]: each variant's whole run is timed once per round, in turn.
const CONTACT_ROUNDS: usize = 11;

/// What contact costs a rapier step (docs/contact.md 8): `sc`'s whole loop on rapier as written
/// (its ground, obstacles and the load's start on them) and the same mission in free air (the
/// same controller, phases and path, no surfaces, the load hanging from the start on the same
/// rope), their runs interleaved over 11 rounds, the median of each. Rows are labelled
/// `contact: SCENARIO ...`; `vs_engine` of the first holds its cost over the second's.
pub fn contact_cost(sc: &Scenario) -> Vec<BenchRow> {
    let mut free = sc.clone();
    free.terrain = crate::contact::Terrain::default();
    free.initial_load_position = None;
    free.disturbances.ground = None;
    let variants = [
        (
            format!("contact: {} with its surfaces", sc.name),
            sc.clone(),
        ),
        (format!("contact: {} in free air", sc.name), free),
    ];
    let mut rows = interleaved(&variants, CONTACT_ROUNDS);
    if rows.iter().all(|r| r.skipped.is_none()) {
        rows[0].vs_engine = Some(rows[0].us_per_step / rows[1].us_per_step);
    }
    rows
}

/// Rounds of [`cable_cost`]: each variant's whole run is timed once per round, in turn.
const CABLE_ROUNDS: usize = 7;

/// Segments of the rows of [`cable_cost`].
pub const CABLE_SEGMENTS: [usize; 4] = [1, 4, 16, 32];

/// What the model form costs a rapier step (docs/model_form.md 7): `sc`'s whole loop on rapier
/// with its cable massless (its rigid load and stretch kept), then with its cable's mass (a
/// quarter of the load's where it has none) in 1, 4, 16 and 32 segments, the runs interleaved
/// over 7 rounds, the median of each, over the first 5 s of the scenario. Rows are labelled
/// `cable: SCENARIO ...`; `vs_engine` holds each row's cost over the massless one's.
pub fn cable_cost(sc: &Scenario) -> Vec<BenchRow> {
    let mut sc = sc.clone();
    sc.duration = sc.duration.min(5.0);
    sc.plant.rapier.cable = crate::plant::CableKind::Rope;
    let mu = match sc.params.form.cable.mass_per_length {
        m if m > 0.0 => m,
        _ => 0.25 * sc.params.load_mass / sc.params.cable_length,
    };
    let mut massless = sc.clone();
    massless.params.form.cable.mass_per_length = 0.0;
    massless.plant.rapier.cable_segments = None;
    let mut variants = vec![(format!("cable: {} massless", sc.name), massless)];
    for n in CABLE_SEGMENTS {
        let mut v = sc.clone();
        v.params.form.cable.mass_per_length = mu;
        v.plant.rapier.cable_segments = Some(n);
        variants.push((format!("cable: {} in {n} segments", sc.name), v));
    }
    let mut rows = interleaved(&variants, CABLE_ROUNDS);
    if rows.iter().all(|r| r.skipped.is_none()) {
        let base = rows[0].us_per_step;
        for r in &mut rows[1..] {
            r.vs_engine = Some(r.us_per_step / base);
        }
    }
    rows
}

/// Times each of `variants` (a row's label and its scenario) on rapier, their whole runs (nothing
/// recorded) interleaved over `rounds` rounds so that a drift of the machine's speed reaches every
/// variant alike, and gives each row the median; if one run fails, every row is skipped with its
/// reason.
fn interleaved(variants: &[(String, Scenario)], rounds: usize) -> Vec<BenchRow> {
    let pass = |s: &Scenario| -> Result<f64, String> {
        let o = RunOptions {
            plant: PlantKind::Rapier,
            input_work: false,
            ..RunOptions::of(s)
        };
        let steps = (s.duration / s.dt()).round() as u64;
        let mut run = assemble::run(s, &o).map_err(|e| format!("{e:#}"))?;
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            run.step().map_err(|e| e.to_string())?;
        }
        Ok(t0.elapsed().as_secs_f64())
    };
    let mut times = vec![Vec::with_capacity(rounds); variants.len()];
    let mut skipped = None;
    'rounds: for _ in 0..rounds {
        for ((_, s), t) in variants.iter().zip(&mut times) {
            match pass(s) {
                Ok(x) => t.push(x),
                Err(e) => {
                    skipped = Some(e);
                    break 'rounds;
                }
            }
        }
    }
    variants
        .iter()
        .zip(times)
        .map(|((name, s), t)| {
            let steps = (s.duration / s.dt()).round() as u64;
            let mut row = BenchRow::new(name, "rapier", steps);
            if let Some(why) = &skipped {
                row.skipped = Some(why.clone());
                return row;
            }
            row.with_median(t, s.dt())
        })
        .collect()
}

/// One timed pass of `steps` steps of a team's whole loop.
fn team_pass(sc: &Scenario, o: &RunOptions, steps: u64) -> Result<f64, String> {
    let mut run = assemble::team_run(sc, o).map_err(|e| format!("{e:#}"))?;
    let t0 = std::time::Instant::now();
    for _ in 0..steps {
        run.step().map_err(|e| e.to_string())?;
    }
    Ok(t0.elapsed().as_secs_f64())
}

/// Team sizes of [`team_cost`].
pub const TEAM_SIZES: [usize; 4] = [1, 2, 4, 8];

/// Rounds of [`team_cost`].
const TEAM_ROUNDS: usize = 5;

/// `sc`'s team (its first vehicle's airframe and hook) as `n` vehicles evenly around a load of
/// 0.4 kg each, cables 30° in (straight down for one), hovering under the cooperative law.
fn team_of(sc: &Scenario, n: usize) -> Option<Scenario> {
    let mut out = sc.clone();
    let t = out.team.as_mut()?;
    let lead = t.params.vehicles.first()?.clone();
    t.params.vehicles = vec![lead; n];
    t.params.load_mass = 0.4 * n as f64;
    let tilt = if n == 1 { 0.0 } else { 30f64.to_radians() };
    t.directions = (0..n)
        .map(|i| {
            let b = i as f64 * std::f64::consts::TAU / n as f64;
            nalgebra::Vector3::new(-tilt.sin() * b.cos(), -tilt.sin() * b.sin(), tilt.cos())
        })
        .collect();
    t.yaws = vec![0.0; n];
    t.faults = vec![None; n];
    t.law = crate::config::TeamLaw::Cooperative(Vec::new());
    let (tensions, _) = crate::model::team::hover_tensions(&t.params, &t.directions, None)?;
    let g = t.params.gravity;
    for ((v, tension), d) in t
        .params
        .vehicles
        .iter_mut()
        .zip(tensions)
        .zip(&t.directions)
    {
        v.load_mass = tension * d.z / g;
    }
    out.disturbances = Default::default();
    out.duration = out.duration.min(3.0);
    Some(out)
}

/// What a team costs (docs/team.md 7.3): for 1, 2, 4 and 8 vehicles of `sc`'s team hovering
/// ([`team_of`]), the plant step alone (the hover's thrusts held) on both plants, today's
/// one-vehicle plants at the same hover, and the team's whole loop under the cooperative law,
/// each timed over 3 s of flight, interleaved over 5 rounds, the median of each. A team of one
/// flies today's plant (`plant::OneVehicle`); its generic N-vehicle plants are timed at N = 1
/// too. Rows are labelled `team: ...`; `vs_engine` holds each plant row's cost over today's
/// one-vehicle plant on the same plant.
pub fn team_cost(sc: &Scenario) -> Vec<BenchRow> {
    use crate::plant::{AnalyticPlant, RapierTeamPlant, TeamAnalyticPlant, TeamPlant};
    let dt = 1e-3;
    let steps = 3000u64;
    type Make = Box<dyn Fn() -> Result<Box<dyn FnMut() -> Result<(), String>>, String>>;
    let mut variants: Vec<(String, String, Make)> = Vec::new();
    for plant in [PlantKind::Analytic, PlantKind::Rapier] {
        // Today's plant at the one-vehicle hover.
        let p = match &sc.team {
            Some(t) => {
                let mut p = t.params.vehicles[0].clone();
                p.load_mass = 0.4;
                p
            }
            None => return Vec::new(),
        };
        let (s0, input) = trimmed_hover(&p, 10.0);
        variants.push((
            "team: one vehicle, today's plant alone".into(),
            plant.name().into(),
            Box::new(move || {
                let mut plant: Box<dyn Plant> = match plant {
                    PlantKind::Analytic => {
                        Box::new(AnalyticPlant::new(p.clone(), s0).without_input_work())
                    }
                    PlantKind::Rapier => Box::new(RapierPlant::new(
                        p.clone(),
                        s0,
                        RapierOptions {
                            cable: crate::plant::CableKind::Rope,
                            ..Default::default()
                        },
                    )),
                };
                Ok(Box::new(move || {
                    plant
                        .step(&input, dt)
                        .map(|_| ())
                        .map_err(|e| e.to_string())
                }))
            }),
        ));
        for n in TEAM_SIZES {
            let Some(team) = team_of(sc, n) else {
                return Vec::new();
            };
            let t = team.team.clone().expect("a team");
            let (initial, thrusts) =
                crate::model::team::hover(&t.params, t.load_position, &t.directions, &t.yaws)
                    .expect("a hover");
            let input = crate::plant::TeamInput {
                rotor_thrusts: thrusts,
                ..crate::plant::TeamInput::zero(n)
            };
            let params = t.params.clone();
            variants.push((
                format!(
                    "team: {n} vehicle{}, the team plant alone",
                    if n == 1 { "" } else { "s" }
                ),
                plant.name().into(),
                Box::new(move || {
                    let mut plant: Box<dyn TeamPlant> = match plant {
                        PlantKind::Analytic => {
                            Box::new(TeamAnalyticPlant::new(params.clone(), initial.clone()))
                        }
                        PlantKind::Rapier => Box::new(RapierTeamPlant::new(
                            params.clone(),
                            &initial,
                            RapierOptions::default(),
                        )),
                    };
                    let input = input.clone();
                    Ok(Box::new(move || {
                        plant.step(&input, dt).map_err(|e| e.to_string())
                    }))
                }),
            ));
            if n == 2 && plant == PlantKind::Rapier {
                // The same two vehicles with a rigid bar for their load, tied at its ends.
                let rigid = crate::model::team::SharedRigidLoad {
                    inertia: Vector3::new(0.0024, 0.0962, 0.0962) * (t.params.load_mass / 0.8),
                    attachments: vec![
                        Vector3::new(0.6, 0.0, -0.03),
                        Vector3::new(-0.6, 0.0, -0.03),
                    ],
                };
                let (states, thrusts) = crate::model::team::hover_states(
                    &t.params,
                    t.load_position,
                    &t.directions,
                    Some(&rigid.attachments),
                    &t.yaws,
                )
                .expect("a symmetric hover");
                let params = t.params.clone();
                let load = t.load_position;
                let held = crate::plant::TeamInput {
                    rotor_thrusts: thrusts,
                    ..crate::plant::TeamInput::zero(2)
                };
                variants.push((
                    "team: 2 vehicles and a rigid 1.2 m bar, the team plant alone".into(),
                    plant.name().into(),
                    Box::new(move || {
                        let mut plant = RapierTeamPlant::with_rigid_load(
                            params.clone(),
                            load,
                            &rigid,
                            &states,
                            RapierOptions::default(),
                        );
                        let input = held.clone();
                        Ok(Box::new(move || {
                            plant.step(&input, dt).map_err(|e| e.to_string())
                        }))
                    }),
                ));
            }
            let o = RunOptions {
                plant,
                dt,
                ..RunOptions::of(&team)
            };
            variants.push((
                format!(
                    "team: {n} vehicle{}, whole loop (cooperative)",
                    if n == 1 { "" } else { "s" }
                ),
                plant.name().into(),
                Box::new(move || {
                    let mut run = assemble::team_run(&team, &o).map_err(|e| format!("{e:#}"))?;
                    Ok(Box::new(move || run.step().map_err(|e| e.to_string())))
                }),
            ));
        }
    }
    let mut times = vec![Vec::with_capacity(TEAM_ROUNDS); variants.len()];
    let mut skipped = None;
    'rounds: for _ in 0..TEAM_ROUNDS {
        for ((_, _, make), t) in variants.iter().zip(&mut times) {
            let pass = make().and_then(|mut step| {
                let t0 = std::time::Instant::now();
                for _ in 0..steps {
                    step()?;
                }
                Ok(t0.elapsed().as_secs_f64())
            });
            match pass {
                Ok(x) => t.push(x),
                Err(e) => {
                    skipped = Some(e);
                    break 'rounds;
                }
            }
        }
    }
    let mut rows: Vec<BenchRow> = variants
        .iter()
        .zip(times)
        .map(|((name, plant, _), t)| {
            let mut row = BenchRow::new(name, plant, steps);
            if let Some(why) = &skipped {
                row.skipped = Some(why.clone());
                return row;
            }
            row.with_median(t, dt)
        })
        .collect();
    // Each plant row over today's plant on the same plant.
    for plant in ["analytic", "rapier"] {
        let base = rows
            .iter()
            .find(|r| r.plant == plant && r.scenario.contains("today's"))
            .map(|r| r.us_per_step);
        if let Some(base) = base {
            for r in rows
                .iter_mut()
                .filter(|r| r.plant == plant && r.scenario.contains("alone"))
            {
                r.vs_engine = Some(r.us_per_step / base);
            }
        }
    }
    rows
}
