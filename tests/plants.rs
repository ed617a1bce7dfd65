//! Both plants against closed forms and against each other.

mod common;
use common::{paper_params, scenario};

use uosl::config::Scenario;
use uosl::model::{State, Vector8};
use uosl::plant::{AnalyticPlant, Plant, PlantInput, PlantKind, RapierOptions, RapierPlant};
use uosl::record::Trajectory;
use uosl::validate::{compare, energy_drift, run_plant};

/// `sc` on one plant at step `dt` with the rapier settings `opts`, through the assembly.
fn run(sc: &Scenario, kind: PlantKind, opts: &RapierOptions, dt: f64) -> Trajectory {
    let mut sc = sc.clone();
    sc.plant.rapier = *opts;
    run_plant(&sc, kind, dt, 0.01).expect("run").trajectory
}

fn max_excursion(t: &Trajectory) -> (f64, f64) {
    let s0 = &t.samples[0];
    let mut pos: f64 = 0.0;
    let mut ang: f64 = 0.0;
    for s in &t.samples {
        let d = s.state.q - s0.state.q;
        pos = pos
            .max(d.fixed_rows::<3>(0).norm())
            .max((s.load_position - s0.load_position).norm());
        ang = ang.max(d.fixed_rows::<5>(3).amax());
    }
    (pos, ang)
}

#[test]
fn hover_trim_holds_still_in_both_plants() {
    let sc = scenario("hover_trim");
    // Analytic: the trim is an exact equilibrium of the model, so only round-off moves it.
    let a = run(&sc, PlantKind::Analytic, &RapierOptions::default(), 1e-3);
    let (pos, ang) = max_excursion(&a);
    assert!(
        pos < 1e-9 && ang < 1e-9,
        "analytic moved {pos} m, {ang} rad"
    );
    // rapier: the joint solver's residual is the only disturbance; 3 s of hover must stay
    // within 1e-6 m and 1e-6 rad (observed ~1e-10).
    let r = run(&sc, PlantKind::Rapier, &RapierOptions::default(), 1e-3);
    let (pos, ang) = max_excursion(&r);
    assert!(pos < 1e-6 && ang < 1e-6, "rapier moved {pos} m, {ang} rad");
    // Tension in hover is m_p g (mean over a step; sign: cable pulls the load up, n·F_t < 0).
    let p = &sc.params;
    for t in [&a, &r] {
        let last = t.samples.last().unwrap();
        assert!(
            (last.tension() + p.load_mass * p.gravity).abs() < 1e-6,
            "{}",
            last.tension()
        );
    }
}

#[test]
fn zero_input_conserves_energy_in_both_plants() {
    let sc = scenario("free_fall");
    // RK4's energy error is O(dt⁴); 1e-9 J over 3 s is the acceptance bound (observed 5e-12).
    let a = run(&sc, PlantKind::Analytic, &RapierOptions::default(), 1e-3);
    let ea = energy_drift(&a);
    assert!(ea.max_abs_j < 1e-9, "analytic drift {ea:?}");
    // rapier is symplectic-like: bounded, not exact. With T ≈ 3 J of rotation and swing, a
    // drift below 1e-5 J (observed 7e-7) says the engine neither gains nor loses energy.
    let r = run(&sc, PlantKind::Rapier, &RapierOptions::default(), 1e-3);
    let er = energy_drift(&r);
    assert!(er.max_abs_j < 1e-5, "rapier drift {er:?}");
    assert!(a.samples.iter().all(|s| s.input_work == 0.0));
}

#[test]
fn energy_balance_holds_under_inputs() {
    // With inputs, E(t) − E(0) must equal the work done by the inputs (integrated alongside).
    let sc = scenario("open_loop_pulses");
    let a = run(&sc, PlantKind::Analytic, &RapierOptions::default(), 1e-3);
    let e = energy_drift(&a);
    let work = a.samples.last().unwrap().input_work.abs();
    assert!(work > 1.0, "the pulses do work: {work} J");
    assert!(e.max_abs_j < 1e-8, "analytic residual {e:?}");
}

#[test]
fn analytic_plant_converges_at_fourth_order() {
    let sc = scenario("open_loop_pulses");
    let o = RapierOptions::default();
    let reference = run_plant(&sc, PlantKind::Analytic, 1e-3 / 16.0, 0.01)
        .unwrap()
        .trajectory;
    let e1 = compare(&run(&sc, PlantKind::Analytic, &o, 1e-3), &reference);
    let e2 = compare(&run(&sc, PlantKind::Analytic, &o, 2e-3), &reference);
    // Acceptance: dt = 1 ms within 1e-6 m and 1e-6 rad of the converged solution.
    assert!(e1.max_position() < 1e-6 && e1.max_angle() < 1e-6, "{e1:?}");
    let order = (e2.max_position() / e1.max_position()).log2();
    assert!((3.7..4.3).contains(&order), "order {order}");
}

#[test]
fn rapier_agrees_with_the_analytic_model_on_pulses() {
    let sc = scenario("open_loop_pulses");
    let analytic = run(&sc, PlantKind::Analytic, &RapierOptions::default(), 1e-3);
    // The swing must really be tens of degrees, or the comparison shows little.
    let swing = analytic
        .samples
        .iter()
        .map(|s| s.state.q[6].abs().max(s.state.q[7].abs()))
        .fold(0.0, f64::max);
    assert!(
        swing.to_degrees() > 15.0,
        "max swing {}°",
        swing.to_degrees()
    );
    // Default settings (1 engine step per 1 ms): first order, measured 2.4 cm and 0.52°.
    let d1 = compare(
        &run(&sc, PlantKind::Rapier, &RapierOptions::default(), 1e-3),
        &analytic,
    );
    assert!(
        d1.max_position() < 0.04 && d1.max_angle().to_degrees() < 0.8,
        "{d1:?}"
    );
    // Eight engine steps per 1 ms step: measured 5.6 mm and 0.104°.
    let fine = RapierOptions {
        engine_steps: 8,
        substeps: 1,
        ..RapierOptions::default()
    };
    let d8 = compare(&run(&sc, PlantKind::Rapier, &fine, 1e-3), &analytic);
    assert!(
        d8.max_position() < 0.008 && d8.max_angle().to_degrees() < 0.15,
        "{d8:?}"
    );
    // Error is first order in the engine step (substeps barely matter): 8× finer engine
    // steps with 4× fewer substeps each gave 4.2× smaller error.
    assert!(d1.max_position() / d8.max_position() > 3.5);
}

#[test]
fn rope_cable_matches_the_rigid_link_while_taut() {
    let sc = scenario("open_loop_pulses");
    let sph = run(&sc, PlantKind::Rapier, &RapierOptions::default(), 1e-3);
    let rope = RapierOptions {
        cable: uosl::plant::CableKind::Rope,
        ..RapierOptions::default()
    };
    let r = run(&sc, PlantKind::Rapier, &rope, 1e-3);
    let d = compare(&r, &sph);
    // Both are taut throughout (tension < 0); their difference is solver error, which is
    // below the plant's own error against the model (2.4 cm).
    assert!(r.samples.iter().skip(1).all(|s| s.tension() < 0.0));
    assert!(d.max_position() < 0.03, "{d:?}");
}

#[test]
fn same_input_same_bits() {
    let sc = scenario("open_loop_pulses");
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let a = run(&sc, kind, &RapierOptions::default(), 1e-3);
        let b = run(&sc, kind, &RapierOptions::default(), 1e-3);
        assert_eq!(a.samples, b.samples, "{kind:?} is not deterministic");
    }
}

/// Both plants report the state in the same coordinates, singular at θ = ±90° and α = ±90°,
/// and both stop there with the same out-of-domain error (one shared check,
/// `plant::check_domain`) rather than report angles that no longer mean anything.
#[test]
fn both_plants_refuse_the_euler_singularity() {
    use uosl::plant::PlantError;
    // Pitch straight up at a fast rate: θ reaches 90°, where R_v is singular.
    let mut qd = Vector8::zeros();
    qd[4] = 10.0;
    let s = State::new(Vector8::zeros(), qd);
    let zero = PlantInput::default();
    let mut plants: Vec<Box<dyn Plant>> = vec![
        Box::new(AnalyticPlant::new(paper_params(), s)),
        Box::new(RapierPlant::new(
            paper_params(),
            s,
            RapierOptions::default(),
        )),
    ];
    let mut stops = Vec::new();
    for plant in plants.iter_mut() {
        let err = (0..1000)
            .try_for_each(|_| plant.step(&zero, 1e-3))
            .expect_err("must stop at the singularity");
        assert!(err.to_string().contains("domain"), "{err}");
        let PlantError::OutOfDomain { time, .. } = err else {
            panic!("{err}")
        };
        stops.push(time);
    }
    // θ = 90° at about 0.157 s (10 rad/s, slowed a little by the load); both see it within a
    // few steps of each other.
    assert!((stops[0] - stops[1]).abs() <= 5e-3, "{stops:?}");
    assert!((0.1..0.3).contains(&stops[0]), "{stops:?}");
    // Up to there the rigid link holds: the hook-to-anchor gap stays at solver residue.
    let mut r = RapierPlant::new(paper_params(), s, RapierOptions::default());
    let mut gap: f64 = 0.0;
    while r.step(&zero, 1e-3).is_ok() {
        gap = gap.max(r.joint_gap());
    }
    assert!(gap < 1e-5, "gap {gap}");
}

/// A NaN or infinite input is refused by both plants, and the state is left as it was.
/// rapier alone would quarantine a NaN force to zero and step on, a silent wrong answer.
#[test]
fn non_finite_inputs_are_refused() {
    use uosl::plant::PlantError;
    let (s0, trim) = uosl::plant::trimmed_hover(&paper_params(), 10.0);
    let mut bad_thrust = PlantInput::default();
    bad_thrust.rotor_thrusts[2] = f64::NAN;
    let mut bad_load = PlantInput::default();
    bad_load.external.load_force.x = f64::INFINITY;
    let mut bad_torque = PlantInput::default();
    bad_torque.external.uav_torque.z = f64::NAN;
    let mut plants: Vec<Box<dyn Plant>> = vec![
        Box::new(AnalyticPlant::new(paper_params(), s0)),
        Box::new(RapierPlant::new(
            paper_params(),
            s0,
            RapierOptions::default(),
        )),
    ];
    for plant in plants.iter_mut() {
        // A few good steps first, so the engine's force path is warm.
        for _ in 0..10 {
            plant.step(&trim, 1e-3).unwrap();
        }
        let before = plant.state();
        for input in [&bad_thrust, &bad_load, &bad_torque] {
            let err = plant
                .step(input, 1e-3)
                .expect_err("non-finite input must stop the run");
            assert!(matches!(err, PlantError::InputNotFinite { .. }), "{err}");
            assert!(err.to_string().contains("non-finite input"), "{err}");
            assert_eq!(
                plant.state(),
                before,
                "a refused step must not move the plant"
            );
        }
    }
}

/// The input work is bookkeeping: a run that skips it (`RunOptions::input_work = false`, what
/// `uosl bench` and the benchmarks assemble) flies bit-for-bit the same trajectory, and says
/// it has no input work (NaN) instead of reporting zero.
#[test]
fn skipping_the_input_work_changes_no_state_and_reports_nan() {
    use uosl::assemble::{self, RunOptions};
    // gust_step: rotors, wind, drag and downwash all do work.
    let sc = scenario("gust_step");
    let run = |input_work: bool| {
        let o = RunOptions {
            plant: PlantKind::Analytic,
            input_work,
            ..RunOptions::of(&sc)
        };
        let mut r = assemble::run(&sc, &o).unwrap();
        for _ in 0..3000 {
            r.step().unwrap();
        }
        r
    };
    let (with, without) = (run(true), run(false));
    let (a, b) = (with.plant.state(), without.plant.state());
    assert_eq!(a.q, b.q);
    assert_eq!(a.qdot, b.qdot);
    let w = with.plant.energy_balance().input_work;
    assert!(w.is_finite() && w.abs() > 1e-3, "tracked input work {w}");
    assert!(without.plant.energy_balance().input_work.is_nan());
}

/// Every number a rapier plant reports after a step, as bits.
fn reported_bits(p: &RapierPlant) -> Vec<u64> {
    let s = p.state();
    let e = p.energy_balance();
    let cable = p.cable().map(|c| (c.distance, c.taut));
    s.q.iter()
        .chain(s.qdot.iter())
        .chain(p.cable_tension().iter())
        .chain(p.load_position().iter())
        .chain(p.load_velocity().iter())
        .chain([e.energy.kinetic, e.energy.potential, e.input_work].iter())
        .map(|v| v.to_bits())
        .chain(
            cable
                .map(|(d, t)| [d.to_bits(), t as u64])
                .into_iter()
                .flatten(),
        )
        .collect()
}

/// Rotor thrusts swaying ±5 % about `hover` [N], each rotor of plant `i` in its own phase at
/// time `t` [s]: inputs that differ per plant for the stepped-together tests below.
fn swaying_thrusts(hover: f64, t: f64, i: usize) -> [f64; 4] {
    std::array::from_fn(|r| hover * (1.0 + 0.05 * (3.0 * t + (i + r) as f64).sin()))
}

/// Rapier plants stepped in turn through one engine world per thread
/// (`RapierPlant::with_engine_per_thread`, what a vector environment does) report bit for bit
/// what the same plants report on their own worlds: the shared world carries nothing of one
/// plant into the next. Eight plants on one thread, interleaved: rigid links of two structures
/// (the cable's anchor on the load follows the initial swing), two of each in different
/// motion, so the shared world is both reused and rebuilt, and ropes of one structure in
/// different motion, tossed slack and jerked taut again by pulses on the load, so the rope's
/// limit impulse matters; inputs differ per plant.
#[test]
fn plants_sharing_an_engine_world_step_as_on_their_own() {
    use uosl::plant::CableKind;
    let p = paper_params();
    let hover = (p.uav_mass + p.load_mass) * p.gravity / 4.0;
    let mut pairs: Vec<(RapierPlant, RapierPlant)> = (0..8)
        .map(|i| {
            let mut q = Vector8::zeros();
            q[2] = -10.0;
            q[6] = [0.17, -0.1][(i / 2) % 2];
            q[7] = [-0.17, 0.05][(i / 2) % 2];
            let mut qd = Vector8::zeros();
            qd[0] = 0.1 * i as f64;
            qd[6] = -0.2 * i as f64;
            let s = State::new(q, qd);
            let o = RapierOptions {
                cable: if i < 4 {
                    CableKind::Spherical
                } else {
                    CableKind::Rope
                },
                ..RapierOptions::default()
            };
            (
                RapierPlant::new(p.clone(), s, o),
                RapierPlant::new(p.clone(), s, o).with_engine_per_thread(),
            )
        })
        .collect();
    let dt = 1e-3;
    let mut slack_steps = 0;
    for k in 0..1500 {
        let t = k as f64 * dt;
        for (i, (own, shared)) in pairs.iter_mut().enumerate() {
            let mut input = PlantInput {
                rotor_thrusts: swaying_thrusts(hover, t, i),
                ..PlantInput::default()
            };
            if k % 500 < 60 {
                input.external.load_force.z = -25.0 - i as f64;
            }
            let a = own.step(&input, dt).map_err(|e| e.to_string());
            let b = shared.step(&input, dt).map_err(|e| e.to_string());
            assert_eq!(a, b, "plant {i}, step {k}");
            assert_eq!(
                reported_bits(own),
                reported_bits(shared),
                "plant {i}, step {k}"
            );
            if own.cable().is_some_and(|c| !c.taut) {
                slack_steps += 1;
            }
        }
    }
    assert!(
        slack_steps > 100,
        "the ropes went slack for {slack_steps} steps"
    );
}

/// A plant on one engine world per thread whose forces overflow (thrusts summed past f64's
/// range, so the untracked setter declines and rapier quarantines the bodies) falls back to
/// its own world and reports what a plant on its own world reports, step for step; the plants
/// stepped after it on the same thread are unaffected.
#[test]
fn a_shared_plant_that_overflows_falls_back_to_its_own_world() {
    let p = paper_params();
    let (s0, trim) = uosl::plant::trimmed_hover(&p, 10.0);
    let mut pairs: Vec<(RapierPlant, RapierPlant)> = (0..3)
        .map(|_| {
            let o = RapierOptions::default();
            (
                RapierPlant::new(p.clone(), s0, o),
                RapierPlant::new(p.clone(), s0, o).with_engine_per_thread(),
            )
        })
        .collect();
    let mut overflow = trim;
    overflow.rotor_thrusts = [f64::MAX; 4];
    let mut stopped = [false; 3];
    let mut outcomes = Vec::new();
    for k in 0..60 {
        for (i, (own, shared)) in pairs.iter_mut().enumerate() {
            if stopped[i] {
                continue;
            }
            let input = if i == 1 && k == 30 { &overflow } else { &trim };
            let a = own.step(input, 1e-3).map_err(|e| e.to_string());
            let b = shared.step(input, 1e-3).map_err(|e| e.to_string());
            assert_eq!(a, b, "plant {i}, step {k}");
            assert_eq!(
                reported_bits(own),
                reported_bits(shared),
                "plant {i}, step {k}"
            );
            if i == 1 && k == 30 {
                outcomes.push(a.clone());
            }
            stopped[i] = a.is_err();
        }
    }
    // The overflowing step did not pass unnoticed, and the others flew on.
    assert!(outcomes[0].is_err(), "{outcomes:?}");
    assert_eq!(stopped, [false, true, false]);
}

/// Plants stepped together (`uosl::plant::step_together`: the engine steps of those of one
/// structure and step length go through one world of the thread holding a vehicle for each)
/// report bit for bit what each reports stepped alone on its own world, step for step. The
/// plants differ in motion (position, velocities), some in structure (the initial swing sets
/// the cable's anchor on the load; five ropes, tossed slack, whose joint limits the solver
/// treats four to a SIMD group in one world) or engine step length (two engine steps per plant
/// step), one steps its own world, and one overflows mid-run: the group it is in falls back to
/// the own worlds for that step, and the others fly on unaffected.
#[test]
fn plants_stepped_together_step_as_on_their_own() {
    use uosl::plant::{step_together, CableKind};
    let p = paper_params();
    let hover = (p.uav_mass + p.load_mass) * p.gravity / 4.0;
    let n = 15;
    let make = |i: usize| {
        let mut q = Vector8::zeros();
        q[0] = 0.3 * i as f64;
        q[2] = -10.0 - i as f64;
        let (a, b) = if (6..8).contains(&i) {
            (0.2, -0.05)
        } else {
            (0.1, 0.15)
        };
        q[6] = a;
        q[7] = b;
        let mut qd = Vector8::zeros();
        qd[0] = 0.1 * i as f64;
        qd[5] = 0.05 * i as f64;
        qd[6] = -0.2 * (i % 3) as f64;
        let s = State::new(q, qd);
        let o = RapierOptions {
            cable: if i == 8 || i >= 11 {
                CableKind::Rope
            } else {
                CableKind::Spherical
            },
            engine_steps: if i == 4 || i == 10 { 2 } else { 1 },
            ..RapierOptions::default()
        };
        let together = RapierPlant::new(p.clone(), s, o);
        let together = if i == 9 {
            together
        } else {
            together.with_engine_per_thread()
        };
        (RapierPlant::new(p.clone(), s, o), together)
    };
    let (mut alone, mut together): (Vec<_>, Vec<_>) = (0..n).map(make).unzip();
    let dt = 1e-3;
    let mut stopped = vec![false; n];
    let mut slack_steps = 0;
    for k in 0..1200 {
        let t = k as f64 * dt;
        let inputs: Vec<PlantInput> = (0..n)
            .map(|i| {
                let mut input = PlantInput {
                    rotor_thrusts: swaying_thrusts(hover, t, i),
                    ..PlantInput::default()
                };
                if k % 400 < 50 {
                    input.external.load_force.x = 3.0 - i as f64;
                }
                if (i == 8 || i >= 11) && k % 500 < 60 {
                    // Tosses the ropes' loads up: the ropes go slack.
                    input.external.load_force.z = -25.0 - (i % 4) as f64;
                }
                if i == 2 && k == 600 {
                    input.rotor_thrusts = [f64::MAX; 4];
                }
                input
            })
            .collect();
        let live: Vec<usize> = (0..n).filter(|&i| !stopped[i]).collect();
        let mut group: Vec<&mut RapierPlant> = together
            .iter_mut()
            .enumerate()
            .filter(|(i, _)| !stopped[*i])
            .map(|(_, p)| p)
            .collect();
        let live_inputs: Vec<PlantInput> = live.iter().map(|&i| inputs[i]).collect();
        let results = step_together(&mut group, &live_inputs, dt);
        for (&i, r) in live.iter().zip(results) {
            let a = alone[i].step(&inputs[i], dt).map_err(|e| e.to_string());
            let b = r.map_err(|e| e.to_string());
            assert_eq!(a, b, "plant {i}, step {k}");
            assert_eq!(
                reported_bits(&alone[i]),
                reported_bits(&together[i]),
                "plant {i}, step {k}"
            );
            if alone[i].cable().is_some_and(|c| !c.taut) {
                slack_steps += 1;
            }
            stopped[i] = a.is_err();
        }
    }
    assert!(
        slack_steps > 400,
        "the ropes went slack for {slack_steps} steps"
    );
    // The overflow was caught, and only that plant stopped.
    let expected: Vec<bool> = (0..n).map(|i| i == 2).collect();
    assert_eq!(stopped, expected);
}

/// Every number an analytic plant reports after a step, as bits.
fn analytic_bits(p: &AnalyticPlant) -> Vec<u64> {
    let s = p.state();
    let e = p.energy_balance();
    s.q.iter()
        .chain(s.qdot.iter())
        .chain(p.cable_tension().iter())
        .chain(p.load_position().iter())
        .chain(p.load_velocity().iter())
        .chain([e.energy.kinetic, e.energy.potential, e.input_work].iter())
        .map(|v| v.to_bits())
        .collect()
}

/// Analytic plants stepped together (`plant::analytic::step_together`, what a batch does:
/// four RK4 steps side by side in the lanes of one SIMD group) report bit for bit what each
/// reports stepped alone, step after step, and fail where and as it does. Eleven plants in
/// different motion with different inputs: three with another load mass (they group apart),
/// two with another step length, one without the input work, one driven to overflow mid-run
/// (its group's others fly on unaffected), and two pitched into the Euler singularity.
#[test]
fn analytic_plants_stepped_together_step_as_on_their_own() {
    use uosl::plant::analytic::step_together;
    let p = paper_params();
    let mut heavy = p.clone();
    heavy.load_mass *= 1.5;
    let hover = (p.uav_mass + p.load_mass) * p.gravity / 4.0;
    let n = 11;
    let dt_of = |i: usize| if i == 4 || i == 9 { 2e-3 } else { 1e-3 };
    let make = |i: usize| {
        let mut q = Vector8::zeros();
        q[0] = 0.3 * i as f64;
        q[2] = -10.0 - i as f64;
        q[3] = 0.02 * i as f64;
        q[6] = 0.1 - 0.03 * i as f64;
        q[7] = 0.15 * (i % 4) as f64;
        let mut qd = Vector8::zeros();
        qd[0] = 0.1 * i as f64;
        qd[4] = if i == 7 { 30.0 } else { 0.0 };
        qd[5] = 0.05 * i as f64;
        qd[6] = -0.2 * (i % 3) as f64;
        let params = if i % 4 == 1 { heavy.clone() } else { p.clone() };
        let plant = AnalyticPlant::new(params, State::new(q, qd));
        let plant = if i == 5 {
            plant.without_input_work()
        } else {
            plant
        };
        (plant.clone(), plant)
    };
    let (mut alone, mut together): (Vec<_>, Vec<_>) = (0..n).map(make).unzip();
    let mut stopped = vec![false; n];
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let inputs: Vec<PlantInput> = (0..n)
            .map(|i| {
                let mut input = PlantInput {
                    rotor_thrusts: swaying_thrusts(hover, t, i),
                    ..PlantInput::default()
                };
                if k % 400 < 50 {
                    input.external.load_force.x = 3.0 - i as f64;
                    input.external.uav_torque.y = 0.01 * i as f64;
                }
                if i == 2 && k >= 700 {
                    input.rotor_thrusts = [1e305; 4];
                }
                input
            })
            .collect();
        let mut begun = Vec::new();
        for i in (0..n).filter(|&i| !stopped[i]) {
            let first = together[i].begin_step(&inputs[i], dt_of(i));
            assert!(first.is_ok(), "plant {i} step {k}: {first:?}");
            begun.push(i);
        }
        let mut refs: Vec<&mut AnalyticPlant> = together
            .iter_mut()
            .enumerate()
            .filter(|(i, _)| !stopped[*i])
            .map(|(_, p)| p)
            .collect();
        step_together(&mut refs);
        for i in begun {
            let a = alone[i].step(&inputs[i], dt_of(i));
            let b = together[i].finish_step();
            assert_eq!(a, b, "plant {i} step {k}");
            assert_eq!(
                analytic_bits(&alone[i]),
                analytic_bits(&together[i]),
                "plant {i} step {k}"
            );
            stopped[i] = a.is_err();
        }
    }
    // The overflowing plant (step 700, diverged) and the two pitched into the singularity
    // (7 by its initial rate at step 53, 8 by the torque at step 545) stopped; the rest flew.
    assert_eq!(
        (0..n).filter(|&i| stopped[i]).collect::<Vec<_>>(),
        vec![2, 7, 8],
        "stopped {stopped:?}"
    );
}
