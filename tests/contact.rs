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
        let mut deepest: f64 = 0.0;
        for _ in 0..1500 {
            plant.step(&input, dt).unwrap();
            deepest = deepest.max(plant.contact().unwrap().penetration);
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
        println!(
            "{}: rise {rise:.5} m, e² h {:.5}; deepest in the impact {deepest:.2e} m",
            plant.name(),
            e * e * h
        );
        assert!(
            (rise - e * e * h).abs() < tol,
            "{}: rise {rise}",
            plant.name()
        );
        // The impact at 3.1 m/s stays bounded at the 1 ms step: under 1 mm deep.
        assert!(deepest < 1e-3, "{}: {deepest} m deep", plant.name());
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

/// rapier's UAV stands on its gear, takes off and lands again. On the ground with the motors off
/// its CoM rests at the gear's height above the ground, within 1 mm (the contacts' depth); a
/// thrust of 1.3 times its weight lifts it; with 0.9 times its weight it comes back down and
/// rests on its gear again, level (its feet are symmetric about the CoM: within 0.5°).
#[test]
fn the_uav_sits_on_its_gear_takes_off_and_lands() {
    // A 3 m cable: slack throughout (a taut one would pull the hook and pitch the UAV over).
    let p = params(3.0);
    let gear = p.shapes.gear.height;
    let (s, _) = uav_alone(&p, gear);
    let dt = 1e-3;
    // The load beside the UAV on the ground, the cable slack.
    let load = Vector3::new(0.5, 0.0, -0.04);
    let mut plant = RapierPlant::new(p.clone(), s, rope())
        .with_contact(&ground(0.5, 0.0))
        .with_load_at(load);
    let weight = p.uav_mass * p.gravity;
    let thrust = |k: f64| PlantInput {
        rotor_thrusts: [k * weight / 4.0; 4],
        ..Default::default()
    };
    let height = |pl: &RapierPlant| -pl.state().q[2];
    for _ in 0..500 {
        plant.step(&thrust(0.0), dt).unwrap();
    }
    let rest = height(&plant);
    println!("on its gear: CoM {rest:.5} m up (gear {gear} m)");
    assert!((rest - gear).abs() < 1e-3, "rests at {rest}");
    for _ in 0..500 {
        plant.step(&thrust(1.3), dt).unwrap();
    }
    let up = height(&plant);
    println!("after 0.5 s at 1.3 m g: {up:.4} m up");
    assert!(up > gear + 0.1, "did not take off: {up}");
    let mut landed_at = None;
    for k in 0..4000 {
        plant
            .step(&thrust(if k < 2000 { 0.9 } else { 0.0 }), dt)
            .unwrap();
        if landed_at.is_none() && height(&plant) < gear + 1e-3 {
            landed_at = Some(k);
        }
    }
    let s = plant.state();
    println!(
        "landed after {:?} steps; rests {:.5} m up, φ {:.3}°, θ {:.3}°",
        landed_at,
        height(&plant),
        s.q[3].to_degrees(),
        s.q[4].to_degrees()
    );
    assert!(landed_at.is_some());
    assert!((height(&plant) - gear).abs() < 1e-3);
    assert!(s.q[3].abs().max(s.q[4].abs()) < 0.5f64.to_radians());
    assert!(s.uav_velocity().norm() < 1e-3);
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad contact input is a named error (exit 1) that names the file and the field, and leaves no
/// output directory: a negative friction, a restitution outside [0, 1], a non-positive size, a
/// load or UAV starting inside the ground or an obstacle, a load beyond the cable's reach, a
/// cable too short for the load to hang clear of the gear, a rigid cable with obstacles, a
/// landing on the analytic plant.
#[test]
fn bad_contact_input_is_a_named_error() {
    let dir = common::tmpdir("contact-bad");
    let cases: &[(&str, &[&str], &str)] = &[
        ("pickup", &["ground.friction=-0.1"], "ground.friction"),
        ("pickup", &["ground.restitution=1.5"], "ground.restitution"),
        (
            "pickup",
            &["obstacles.0.restitution=-1"],
            "obstacles[0].restitution",
        ),
        (
            "pickup",
            &["obstacles.0.friction=nan"],
            "obstacles[0].friction",
        ),
        (
            "pickup",
            &["obstacles.0.size=[1.0, 0.0, 0.5]"],
            "obstacles[0].size[1]",
        ),
        (
            "pickup",
            &["initial.load_position=[-0.12, 0.0, -0.02]"],
            "into the ground",
        ),
        (
            "pickup",
            &["initial.load_position=[-2.0, 0.0]"],
            "farther than the cable",
        ),
        (
            "pickup",
            &["initial.load_position=[1.0]"],
            "initial.load_position",
        ),
        (
            "pickup",
            &["initial.position=[0.0, 0.0, -0.1]"],
            "the UAV's landing gear reaches",
        ),
        (
            "pickup",
            &[
                "initial.position=[3.9, 0.0, -1.2]",
                "initial.load_position=[3.88, 0.0, -0.3]",
            ],
            "the load starts inside this box",
        ),
        (
            "pickup",
            &[
                "initial.position=[3.88, 0.0, -0.55]",
                "initial.load_position=[3.5, 0.0]",
            ],
            "the UAV's landing gear starts inside this box",
        ),
        (
            "landing",
            &["vehicle_overrides.cable_length=0.2"],
            "too short for the load to hang free",
        ),
        (
            "pickup",
            &["plant.rapier.cable=spherical"],
            "plant.rapier.cable",
        ),
        (
            "pickup",
            &["ground_phase.climb_speed_m_s=0"],
            "ground_phase.climb_speed_m_s",
        ),
        (
            "pickup",
            &["ground_phase.handover_speed_m_s=1"],
            "faster than climb_speed_m_s",
        ),
        ("pickup", &["ground_phase.land_at=[1.0]"], "ground_phase"),
        ("landing", &["plant.kind=analytic"], "cannot land"),
    ];
    for (scenario, sets, words) in cases {
        let out = dir.join("out");
        let file = format!("assets/scenarios/{scenario}.toml");
        let mut args = vec![
            "-q",
            "simulate",
            file.as_str(),
            "--out",
            out.to_str().unwrap(),
        ];
        for s in sets.iter() {
            args.extend(["--set", s]);
        }
        let o = common::uosl(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{sets:?}: {e}");
        assert!(
            e.contains(&format!("{scenario}.toml")) && e.contains(words),
            "{sets:?}: {e}"
        );
        assert!(!out.exists(), "{sets:?}: an output directory was left");
    }
    // A non-positive size of the load's shape or the gear is the vehicle file's error.
    let vehicle = std::fs::read_to_string("assets/vehicles/paper_quad.toml").unwrap();
    for (from, to, field) in [
        ("radius = 0.04", "radius = 0.0", "load.shape.radius"),
        ("height = 0.12", "height = -0.12", "uav.landing_gear.height"),
        (
            "kind = \"sphere\"",
            "kind = \"cone\"",
            "unknown variant `cone`",
        ),
    ] {
        let v = dir.join("vehicle.toml");
        std::fs::write(&v, vehicle.replacen(from, to, 1)).unwrap();
        let sc = std::fs::read_to_string("assets/scenarios/pickup.toml")
            .unwrap()
            .replace("../vehicles/paper_quad.toml", v.to_str().unwrap());
        let f = dir.join("pickup.toml");
        std::fs::write(&f, sc).unwrap();
        let o = common::uosl(&[
            "-q",
            "simulate",
            f.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{field}: {e}");
        assert!(
            e.contains("vehicle.toml") && e.contains(field),
            "{field}: {e}"
        );
    }
}

/// `uosl validate` on the pick-up missions: the hybrid analytic plant's contact modes and
/// rapier's colliders lift the load off and set it down within 5 ms of each other (events are
/// logged every 1 ms step: a difference of a step or two is rapier's rope and contact solved
/// within a step, where the model locates each event exactly), and carry it within 1 cm. On
/// drag_start both plants slide the load before it lifts.
#[test]
fn validate_agrees_on_lift_off_set_down_and_the_carry() {
    for name in ["pickup", "drag_start"] {
        let sc = common::scenario(name);
        let report = uosl::validate::validate(&sc, &mut |_| {}).unwrap();
        let c = report.contact.expect("a contact comparison");
        println!(
            "{name}: lift-off {:?} / {:?} s ({:?} ms), set-down {:?} / {:?} s ({:?} ms), carry {:?} m",
            c.analytic.lift_off_time_s,
            c.rapier.lift_off_time_s,
            c.lift_off_ms,
            c.analytic.set_down_time_s,
            c.rapier.set_down_time_s,
            c.set_down_ms,
            c.carry_load_position_m
        );
        assert!(c.lift_off_ms.expect("both lift off").abs() <= 5.0, "{name}");
        if name == "pickup" {
            assert!(c.set_down_ms.expect("both set down").abs() <= 5.0);
        }
        assert!(c.carry_load_position_m.unwrap() < 0.01, "{name}");
        if name == "drag_start" {
            for m in [&c.analytic, &c.rapier] {
                let lift = m.lift_off_time_s.unwrap();
                let slid: f64 = m
                    .intervals
                    .iter()
                    .filter(|i| i.state == LoadContact::Sliding && i.end_s <= lift + 1e-9)
                    .map(|i| i.end_s - i.start_s)
                    .sum();
                assert!(slid > 0.3, "slid {slid} s before the lift");
            }
        }
    }
}

/// Every load shape rests with its bottom on the ground, and every gear stands the UAV at its
/// height: a box (8 cm tall) and a cylinder (10 cm tall) load dropped 5 cm come to rest with their
/// centres half their height up (rapier within 1 mm, the contacts' depth; the hybrid plant
/// exactly), and the UAV on skids rests at the skids' height as on feet.
#[test]
fn every_shape_rests_on_its_bottom_and_every_gear_stands() {
    use uosl::contact::{GearKind, LandingGear};
    for shape in [
        LoadShape::Box {
            size: [0.1, 0.06, 0.08],
        },
        LoadShape::Cylinder {
            radius: 0.05,
            height: 0.1,
        },
    ] {
        let mut p = params(3.0);
        p.shapes.load = shape;
        let half = shape.half_height();
        let (s, input) = uav_alone(&p, 2.0);
        for mut plant in plants(
            &p,
            s,
            &ground(0.5, 0.3),
            Vector3::new(0.0, 0.0, -half - 0.05),
        ) {
            for _ in 0..1000 {
                plant.step(&input, 1e-3).unwrap();
            }
            let z = -plant.load_position().z;
            let tol = if plant.name() == "rapier" {
                1e-3
            } else {
                1e-12
            };
            println!(
                "{shape:?} on {}: centre {z:.5} m up (half height {half})",
                plant.name()
            );
            assert!((z - half).abs() < tol, "{}: {z}", plant.name());
            assert_eq!(plant.contact().unwrap().state, LoadContact::Resting);
        }
    }
    let mut p = params(3.0);
    p.shapes.gear = LandingGear {
        kind: GearKind::Skids,
        ..LandingGear::default()
    };
    let gear = p.shapes.gear.height;
    let (s, _) = uav_alone(&p, gear + 0.02);
    let mut plant = RapierPlant::new(p.clone(), s, rope())
        .with_contact(&ground(0.5, 0.0))
        .with_load_at(Vector3::new(0.5, 0.0, -0.04));
    for _ in 0..1000 {
        plant.step(&PlantInput::default(), 1e-3).unwrap();
    }
    let st = plant.state();
    println!(
        "on skids: CoM {:.5} m up, tilt {:.4}°",
        -st.q[2],
        st.q[3].abs().max(st.q[4].abs()).to_degrees()
    );
    assert!((-st.q[2] - gear).abs() < 1e-3);
    assert!(st.q[3].abs().max(st.q[4].abs()) < 0.5f64.to_radians());
}

/// A load pushed along a platform's top (μ = 0.3, the ground's μ = 0.6) slides off its edge and
/// lands on the ground. From the speed v and the distance d to the edge after the push, it leaves
/// the edge at v_e = √(v² − 2 μ g d) (the platform's μ, not the ground's) and falls the platform's
/// 0.5 m in √(2 h / g), landing v_e √(2 h / g) beyond the edge (closed form). The hybrid plant
/// locates its edge and touchdown events within the step, and is read at the step's end: it has
/// slid at most v_e·dt (1.8 mm) on from where it landed (measured 0.66 mm). rapier within 1 cm
/// (its ball slides over the edge's corner; measured 0.5 mm).
#[test]
fn a_load_slides_off_a_platform_and_lands_where_the_closed_form_says() {
    let p = params(3.0);
    let (r, dt, mu) = (0.04, 1e-3, 0.3);
    let mut terrain = ground(0.6, 0.0);
    terrain.obstacles.push(uosl::contact::Obstacle {
        center: [1.0, 0.0, -0.25],
        size: [1.0, 1.0, 0.5],
        friction: mu,
        restitution: 0.0,
    });
    let (mut s, input) = uav_alone(&p, 2.5);
    s.q[0] = 1.12;
    let (edge, h, g) = (1.5, 0.5, p.gravity);
    for mut plant in plants(&p, s, &terrain, Vector3::new(1.0, 0.0, -0.5 - r)) {
        let name = plant.name();
        for k in 0..8 {
            let mut push = input;
            if k == 5 {
                push.external.load_force = Vector3::new(p.load_mass * (2.5 / dt), 0.0, 0.0);
            }
            plant.step(&push, dt).unwrap();
        }
        let (x0, v0) = (plant.load_position().x, plant.load_velocity().x);
        let v_edge = (v0 * v0 - 2.0 * mu * g * (edge - x0)).sqrt();
        let expected = edge + v_edge * (2.0 * h / g).sqrt();
        let mut landed = None;
        for _ in 0..2000 {
            plant.step(&input, dt).unwrap();
            let on_ground =
                plant.contact().unwrap().state.on_surface() && plant.load_position().z > -r - 0.01;
            if on_ground {
                landed = Some(plant.load_position().x);
                break;
            }
        }
        let x = landed.unwrap_or_else(|| panic!("{name}: never landed"));
        println!("{name}: leaves the edge at {v_edge:.4} m/s, lands at x = {x:.5} m (closed form {expected:.5})");
        let tol = if name == "rapier" { 0.01 } else { 1e-6 };
        // The hybrid plant's landing is located within the step; the sample is the step's end,
        // when the load has slid on (at most v·dt further, less friction).
        let slide_in_step = if name == "rapier" { 0.0 } else { v_edge * dt };
        assert!(
            (x - expected).abs() < tol + slide_in_step,
            "{name}: lands at {x}"
        );
    }
}
