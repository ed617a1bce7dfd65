//! Per-step costs: the model's terms, one plant step, one controller update, one full
//! closed-loop step per plant, and the recording's cost per sample.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uosl::assemble::{self, RunOptions};
use uosl::config::Scenario;
use uosl::drive::ControllerKind;
use uosl::environment::perfect_estimate;
use uosl::model::{self, Kinematics, Params, State, Vector8};
use uosl::plant::{trimmed_hover, AnalyticPlant, Plant, PlantKind, RapierOptions, RapierPlant};
use uosl_controllers::{Reference, Wrench};

fn sheet_state() -> State {
    let q = Vector8::from_column_slice(&[0.0, 0.0, -5.0, 0.05, -0.08, 0.3, 0.1, -0.15]);
    let qd = Vector8::from_column_slice(&[0.2, -0.1, 0.05, 0.1, -0.2, 0.05, 0.3, -0.2]);
    State::new(q, qd)
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(std::path::Path::new(&format!(
        "{}/assets/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap()
}

/// The bundled vehicle (the paper's Table I), from its file.
fn paper_params() -> Params {
    uosl::config::load_vehicle(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/vehicles/paper_quad.toml"
    )))
    .unwrap()
}

/// `sc`'s whole loop on `plant`, from the composition root.
fn run_of(sc: &Scenario, plant: PlantKind) -> uosl::sim::Run {
    // Stepped only, never sampled: nothing reads the input work (as in `uosl bench`).
    let o = RunOptions {
        plant,
        input_work: false,
        ..RunOptions::of(sc)
    };
    assemble::run(sc, &o).unwrap()
}

fn model_terms(c: &mut Criterion) {
    let p = paper_params();
    let s = sheet_state();
    let k = Kinematics::new(&p, &s);
    c.bench_function("model/kinematics", |b| {
        b.iter(|| Kinematics::new(black_box(&p), black_box(&s)))
    });
    c.bench_function("model/mass_matrix", |b| {
        b.iter(|| model::mass_matrix(black_box(&p), black_box(&k)))
    });
    c.bench_function("model/coriolis", |b| {
        b.iter(|| model::coriolis(black_box(&p), black_box(&k), black_box(&s)))
    });
    c.bench_function("model/gravity", |b| {
        b.iter(|| model::gravity(black_box(&p), black_box(&k)))
    });
    let w = Wrench {
        collective: -13.6,
        torque: nalgebra::Vector3::zeros(),
    };
    let q = model::generalized_force(&p, &k, &w, &Default::default());
    c.bench_function("model/forward_dynamics", |b| {
        b.iter(|| {
            model::forward_dynamics(black_box(&p), black_box(&k), black_box(&s), black_box(&q))
                .unwrap()
        })
    });
}

fn plant_steps(c: &mut Criterion) {
    let p = paper_params();
    // Trimmed hover with the offset load: an equilibrium, so the plant can step for ever.
    let (s0, input) = trimmed_hover(&p, 10.0);
    // Nothing reads the input work here; the second figure is the step that integrates it.
    let mut a = AnalyticPlant::new(p.clone(), s0).without_input_work();
    c.bench_function("plant/analytic_rk4_step", |b| {
        b.iter(|| a.step(black_box(&input), 1e-3).unwrap())
    });
    let mut w = AnalyticPlant::new(p.clone(), s0);
    c.bench_function("plant/analytic_rk4_step_with_input_work", |b| {
        b.iter(|| w.step(black_box(&input), 1e-3).unwrap())
    });
    let mut r = RapierPlant::new(p.clone(), s0, RapierOptions::default());
    c.bench_function("plant/rapier_step", |b| {
        b.iter(|| r.step(black_box(&input), 1e-3).unwrap())
    });
    // The rapier cable world alone, without our force application and state extraction.
    let mut bare = RapierPlant::new(p, s0, RapierOptions::default());
    c.bench_function("plant/rapier_world_step_only", |b| {
        b.iter(|| bare.engine_step_only())
    });
}

fn controller_updates(c: &mut Criterion) {
    let sc = scenario("hover_swing");
    let cl = sc.closed_loop().unwrap();
    let e = perfect_estimate(&sheet_state());
    let r = Reference {
        load_velocity: nalgebra::Vector3::new(0.07, -0.42, -0.03),
        yaw: 0.3,
        ..Default::default()
    };
    for kind in ControllerKind::all() {
        let mut ctl = assemble::controller(cl, &sc, kind).expect("builds");
        c.bench_function(&format!("controller/{}", kind.name()), |b| {
            b.iter(|| ctl.update(black_box(&e), black_box(&r), 1e-3))
        });
    }
}

fn closed_loop_steps(c: &mut Criterion) {
    // gust_step: controller + sensors + motors + wind, drag, downwash + plant, per step.
    let sc = scenario("gust_step");
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut stepper = run_of(&sc, kind);
        c.bench_function(&format!("closed_loop/{}_gust_step", kind.name()), |b| {
            b.iter(|| stepper.step().unwrap())
        });
    }
    let sc = scenario("flight_L012");
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut stepper = run_of(&sc, kind);
        c.bench_function(&format!("closed_loop/{}_flight", kind.name()), |b| {
            b.iter(|| stepper.step().unwrap())
        });
    }
}

fn episode_steps(c: &mut Criterion) {
    use uosl::assemble::EpisodeOptions;
    use uosl::drive::ActionKind;
    use uosl::episode::{EpisodeBatch, InitialSpread, RewardWeights, OBSERVATION_DIM};
    // hover_swing, long enough that no pass ends an episode; the attitude action (level, hover
    // collective) beside the scenario's closed loop on the same plant.
    let mut sc = scenario("hover_swing");
    sc.duration = 600.0;
    let hover = (sc.params.uav_mass + sc.params.load_mass) * sc.params.gravity;
    let action = [0.0, 0.0, 0.0, hover];
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut stepper = run_of(&sc, kind);
        c.bench_function(&format!("closed_loop/{}_hover_swing", kind.name()), |b| {
            b.iter(|| stepper.step().unwrap())
        });
        let o = EpisodeOptions {
            plant: kind,
            action: ActionKind::Attitude,
            spread: InitialSpread::default(),
            reward: RewardWeights::default(),
            engine_per_thread: false,
            input_work: true,
        };
        let mut ep = uosl::assemble::episode(&sc, &o).unwrap();
        let mut obs = [0.0; OBSERVATION_DIM];
        ep.reset(Some(0), &mut obs).unwrap();
        c.bench_function(&format!("episode/{}_attitude_step", kind.name()), |b| {
            b.iter(|| {
                let out = ep.step(black_box(&action), &mut obs, None).unwrap();
                if out.terminated || out.truncated {
                    ep.reset(None, &mut obs).unwrap();
                }
            })
        });
        // Batches as the vector environment builds them: rapier on one engine world per thread,
        // no input work (never recorded).
        let ob = EpisodeOptions {
            engine_per_thread: true,
            input_work: false,
            ..o
        };
        for n in [16, 256] {
            let mut batch = EpisodeBatch::new(
                (0..n)
                    .map(|_| uosl::assemble::episode(&sc, &ob).unwrap())
                    .collect(),
            );
            let mut obs = vec![0.0; n * OBSERVATION_DIM];
            batch.reset(Some(0), &mut obs).unwrap();
            let actions: Vec<f64> = (0..n).flat_map(|_| action).collect();
            c.bench_function(&format!("episode/{}_batch_{n}_step", kind.name()), |b| {
                b.iter(|| batch.step(black_box(&actions), &mut obs).unwrap())
            });
        }
    }
}

fn recording_per_sample(c: &mut Criterion) {
    use uosl::record::Recorder;
    use uosl::record::{
        csv::CsvRecorder,
        rrd::{RrdFile, RrdRecorder},
    };
    // One realistic closed-loop sample, recorded again and again.
    let sc = scenario("flight_L012");
    let dir = std::env::temp_dir().join(format!("uosl-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = uosl::experiment::run_to_dir(
        &sc,
        &RunOptions {
            sample: 0.5,
            ..RunOptions::of(&sc)
        },
        &dir,
        &mut |_, _| {},
    )
    .unwrap();
    let mut sample = out.trajectory.samples[20];
    let mut csv = CsvRecorder::create(&dir.join("bench.csv")).unwrap();
    c.bench_function("record/csv_row", |b| {
        b.iter(|| csv.record(black_box(&sample)).unwrap())
    });
    let file = RrdFile::create(&dir.join("bench.rrd"), "bench", &["bench".into()]).unwrap();
    let mut rrd = RrdRecorder::new(&file, "bench", &sc.params, Default::default());
    let mut t = 0.0;
    c.bench_function("record/rrd_sample_with_scene_frame", |b| {
        b.iter(|| {
            t += 1.0 / 60.0;
            sample.time = t;
            rrd.record(black_box(&sample)).unwrap()
        })
    });
    drop(rrd);
    drop(file);
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(2));
    targets = model_terms, plant_steps, controller_updates, closed_loop_steps, episode_steps, recording_per_sample
}
criterion_main!(benches);
