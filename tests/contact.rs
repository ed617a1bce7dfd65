//! Contact with the ground and obstacles (docs/contact.md), on both plants, against closed
//! forms: a load dropped on the ground rebounds to e² of its drop height; a load sliding on a
//! slack cable decelerates at μ g; in a slow climb the load lifts off when the cable's vertical
//! pull reaches its weight.

mod common;

use nalgebra::Vector3;
use uosl::contact::{LoadContact, LoadShape, Surface, Terrain};
use uosl::model::{Params, State, Vector8};
use uosl::plant::{CableKind, HybridPlant, Plant, PlantInput, RapierOptions, RapierPlant};

/// The paper's vehicle with a 4 cm ball for a load on a cable of `l` [m].
fn params(l: f64) -> Params {
    let mut p = common::paper_params();
    p.cable_length = l;
    p.shapes.load = LoadShape::Sphere { radius: 0.04 };
    p
}

fn ground(friction: f64, restitution: f64) -> Terrain {
    Terrain {
        ground: Some((
            0.0,
            Surface {
                friction,
                restitution,
            },
        )),
        obstacles: vec![],
    }
}

/// The UAV level at rest `height` [m] above the origin, its thrust holding its own weight only.
fn uav_alone(p: &Params, height: f64) -> (State, PlantInput) {
    let mut q = Vector8::zeros();
    q[2] = -height;
    let f = p.uav_mass * p.gravity / 4.0;
    (
        State::new(q, Vector8::zeros()),
        PlantInput {
            rotor_thrusts: [f; 4],
            ..Default::default()
        },
    )
}

fn rope() -> RapierOptions {
    RapierOptions {
        cable: CableKind::Rope,
        staggered_velocities: std::env::var("NOSTAGGER").is_err(),
        ..Default::default()
    }
}

fn plants(p: &Params, s: State, terrain: &Terrain, load: Vector3<f64>) -> Vec<Box<dyn Plant>> {
    vec![
        Box::new(
            RapierPlant::new(p.clone(), s, rope())
                .with_contact(terrain)
                .with_load_at(load),
        ),
        Box::new(
            HybridPlant::new(p.clone(), s)
                .with_contact(terrain.clone())
                .with_load_at(load),
        ),
    ]
}

/// A ball dropped from `h` = 0.5 m onto ground of restitution e = 0.5 on a slack cable rises to
/// e² h = 0.125 m. The hybrid plant locates the impact and applies Newton's law exactly: its
/// apex is e² h to the RK4's round-off (1e-9 m). rapier resolves the impact within its 1 ms
/// step, from the approach speed of the step that starts the contact: the apex is off by about
/// one step's fall, v·dt ≈ 3 mm; the tolerance is 2 % of h (1 cm).
#[test]
fn a_dropped_load_rebounds_to_e_squared_of_its_height() {
    let p = params(3.5);
    let (s, input) = uav_alone(&p, 3.2);
    let (h, e, r) = (0.5, 0.5, 0.04);
    let dt = 1e-3;
    for (i, mut plant) in plants(&p, s, &ground(0.5, e), Vector3::new(0.0, 0.0, -h - r))
        .into_iter()
        .enumerate()
    {
        let mut bounced = false;
        let mut apex = f64::INFINITY;
        for _ in 0..1500 {
            plant.step(&input, dt).unwrap();
            let z = plant.load_position().z + r;
            // Moving up: it has bounced.
            if plant.load_velocity().z < 0.0 {
                bounced = true;
            }
            if bounced {
                apex = apex.min(z);
            }
            if bounced && plant.load_velocity().z > 0.0 && z < -0.01 {
                break;
            }
        }
        let rise = -apex;
        let tol = if i == 0 { 0.02 * h } else { 1e-6 };
        println!("{}: rise {rise:.5} m, e² h {:.5}", plant.name(), e * e * h);
        assert!(
            (rise - e * e * h).abs() < tol,
            "{}: rise {rise}",
            plant.name()
        );
    }
}

/// A load pushed along flat ground (μ = 0.4) on a slack cable slides at a constant deceleration
/// μ g and stops after v²/(2 μ g), v its speed once the push is over. The hybrid plant's slide
/// and its stop (an event) follow the closed form to the RK4's round-off (1e-9 relative); rapier
/// solves Coulomb friction within each 1 ms step: its deceleration and stopping distance within
/// 1 %, its stop within two steps (it counts as sliding down to 1 mm/s).
#[test]
fn a_sliding_load_decelerates_at_mu_g() {
    let p = params(1.5);
    let (s, input) = uav_alone(&p, 1.3);
    let (mu, r, dt) = (0.4, 0.04, 1e-3);
    for mut plant in plants(&p, s, &ground(mu, 0.0), Vector3::new(0.3, 0.0, -r)) {
        let name = plant.name();
        // Resting for 5 steps, one step's push of about 1 m/s, two steps for it to pass.
        for k in 0..8 {
            let mut push = input;
            if k == 5 {
                push.external.load_force = Vector3::new(p.load_mass * (1.0 / dt), 0.0, 0.0);
            }
            plant.step(&push, dt).unwrap();
        }
        let (x0, v0) = (plant.load_position().x, plant.load_velocity().x);
        assert_eq!(
            plant.contact().unwrap().state,
            LoadContact::Sliding,
            "{name}"
        );
        let mut t = 0.0;
        let mut decel = Vec::new();
        while plant.contact().unwrap().state == LoadContact::Sliding {
            let before = plant.load_velocity().x;
            plant.step(&input, dt).unwrap();
            t += dt;
            if plant.contact().unwrap().state == LoadContact::Sliding {
                decel.push((before - plant.load_velocity().x) / dt);
            }
            assert!(t < 1.0, "{name} still sliding");
        }
        let g = p.gravity;
        let distance = plant.load_position().x - x0;
        let (t_stop, d_stop) = (v0 / (mu * g), v0 * v0 / (2.0 * mu * g));
        let mean = decel.iter().sum::<f64>() / decel.len() as f64;
        for _ in 0..20 {
            plant.step(&input, dt).unwrap();
        }
        let c = plant.contact().unwrap();
        let rapier = name == "rapier";
        println!(
            "{name}: v0 {v0:.4} m/s, deceleration {mean:.5} m/s² (μg {:.5}), stop after {t:.4} s \
             ({t_stop:.4}), {distance:.5} m ({d_stop:.5}); at rest N = {:.5} N (m g {:.5}), \
             depth {:.2e} m, cable force {:.2e} N",
            mu * g,
            c.normal_force,
            p.load_mass * g,
            c.penetration,
            plant.cable_tension().norm(),
        );
        assert!(
            (mean / (mu * g) - 1.0).abs() < if rapier { 1e-2 } else { 1e-9 },
            "{name}"
        );
        let steps = if rapier { 2.0 } else { 1.0 };
        assert!(
            (t - t_stop).abs() <= steps * dt + 1e-9,
            "{name}: stop at {t}"
        );
        assert!(
            (distance / d_stop - 1.0).abs() < if rapier { 1e-2 } else { 1e-6 },
            "{name}"
        );
        // At rest: the ground carries the weight, the slack cable nothing.
        assert!(
            (c.normal_force / (p.load_mass * g) - 1.0).abs() < 1e-3,
            "{name}"
        );
        assert!(
            plant.cable_tension().norm() < 1e-3 * p.load_mass * g,
            "{name}"
        );
        assert!(c.penetration < 1e-3, "{name}: {} m deep", c.penetration);
    }
}

/// The load rests on the ground under the hook with the cable just taut; the thrust rises by
/// k = m_p g / 0.5 s from the UAV's own weight. Tethered by a hook under its CoM, the UAV stays put and the cable's
/// pull is the excess thrust, so the ground's normal force m_p g − T_z reaches 0, and the load
/// lifts off, when the excess reaches the load's weight: at t = m_p g / k = 0.5 s (closed
/// form). With the thrust held over each 1 ms step the hybrid plant lifts at the first step
/// whose thrust reaches it (the event at the step's start), within one step of the closed form;
/// rapier within two (its rope and contact are solved together, with the rope's stretch of a
/// few µm). At lift-off the cable's vertical pull is the load's weight within 1 %.
#[test]
fn in_a_slow_climb_the_load_lifts_off_when_the_pull_reaches_its_weight() {
    // The hook under the CoM: a vertical pull then has no moment, and the tethered UAV stays
    // level (an offset hook pitches it, and the pull is no longer the excess thrust).
    let mut p = params(1.0);
    p.suspension_point = Vector3::new(0.0, 0.0, 0.05);
    let r = 0.04;
    let height = p.cable_length + r + p.suspension_point.z; // hook l + r above the ground
    let (s, input) = uav_alone(&p, height);
    let dt = 1e-3;
    let k = p.load_mass * p.gravity / 0.5;
    let under_hook = Vector3::new(p.suspension_point.x, p.suspension_point.y, -r);
    for mut plant in plants(&p, s, &ground(0.5, 0.0), under_hook) {
        let name = plant.name();
        assert_eq!(
            plant.contact().unwrap().state,
            LoadContact::Resting,
            "{name}"
        );
        assert!(plant.cable().unwrap().taut, "{name}");
        let mut lift = None;
        for n in 0..1000 {
            let t = n as f64 * dt;
            let mut ramp = input;
            ramp.rotor_thrusts = [(p.uav_mass * p.gravity + k * t) / 4.0; 4];
            plant.step(&ramp, dt).unwrap();
            if lift.is_none() && !plant.contact().unwrap().state.on_surface() {
                lift = Some((t, -plant.cable_tension().z));
            }
            if lift.is_some_and(|(t0, _)| t > t0 + 0.1) {
                break;
            }
        }
        let (t, pull) = lift.unwrap_or_else(|| panic!("{name}: no lift-off"));
        let weight = p.load_mass * p.gravity;
        println!(
            "{name}: lift-off at {t:.4} s (closed form 0.5 s), cable pull {pull:.5} N \
             (weight {weight:.5} N); 0.1 s later the load is {:.4} m up",
            -plant.load_position().z - r
        );
        let steps = if name == "rapier" { 2.0 } else { 1.0 };
        assert!(
            (t - 0.5).abs() <= steps * dt + 1e-9,
            "{name}: lift-off at {t}"
        );
        assert!((pull / weight - 1.0).abs() < 1e-2, "{name}: pull {pull}");
        assert!(
            -plant.load_position().z - r > 1e-4,
            "{name}: the load did not rise"
        );
    }
}
