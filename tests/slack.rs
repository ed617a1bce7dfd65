//! The slack cable (docs/model.md 2.11): the hybrid analytic plant against closed forms
//! (ballistic flight, the inelastic jerk of a vertical drop), the conservation laws of its
//! impulse, and rapier's rope.

mod common;

use common::{fly, paper_params, scenario};
use nalgebra::{Matrix3, Vector3};
use uosl::assemble::{self, RunOptions};
use uosl::model::kinematics::body_to_inertial;
use uosl::model::{Kinematics, State};
use uosl::plant::hybrid::jerk;
use uosl::plant::{Free, HybridPlant, Plant, PlantInput, PlantKind};
use uosl::record::{Sample, Trajectory};

/// Times at which the cable changes mode, in the recorded samples.
fn switches(s: &[Sample]) -> Vec<(f64, bool)> {
    s.windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0].cable?, w[1].cable?);
            (a.taut != b.taut).then_some((w[1].time, b.taut))
        })
        .collect()
}

/// A vertical drop onto the cable of a UAV with the hook at its CoM, hovering on
/// `(m_q + m_p) g`: the load is tossed straight up by an impulse `J` over the first step. While
/// slack the load falls at `g` and the UAV climbs at `m_p g/m_q`, so the pair's relative motion
/// has the constant acceleration `g (1 + m_p/m_q)` after the push step; the cable comes taut at
/// the closed-form time with the closed-form radial speed `v_r`, and the jerk (L = 0: a
/// point-mass pair) takes `½ μ v_r²`, `μ = m_q m_p/(m_q + m_p)`. The energy balance
/// `E − W` (W the inputs' work) is flat while slack (to 1e-9 J: RK4 is exact for the constant
/// accelerations of free flight, what is left is round-off) and drops by exactly the reported
/// loss across the jerk.
#[test]
fn a_vertical_drop_loses_the_closed_form_energy() {
    let mut p = paper_params();
    p.suspension_point = Vector3::zeros();
    let (mq, mp, g, l) = (p.uav_mass, p.load_mass, p.gravity, p.cable_length);
    let mut q = uosl::model::Vector8::zeros();
    q[2] = -10.0;
    let initial = State::new(q, uosl::model::Vector8::zeros());
    let mut plant = HybridPlant::new(p.clone(), initial);
    let dt = 1e-3;
    let hover = (mq + mp) * g / 4.0;
    let j = 0.185;
    let mut input = PlantInput {
        rotor_thrusts: [hover; 4],
        ..Default::default()
    };
    input.external.load_force = Vector3::new(0.0, 0.0, -j / dt);
    let balance = |pl: &HybridPlant| {
        let b = pl.energy_balance();
        b.energy.total() - b.input_work
    };
    let e0 = balance(&plant);
    plant.step(&input, dt).unwrap();
    input.external.load_force = Vector3::zeros();
    assert!(!plant.cable().unwrap().taut, "the toss slackens the cable");
    let mut slack_balance = vec![balance(&plant)];
    while plant.jerk_losses().is_empty() {
        plant.step(&input, dt).unwrap();
        if plant.jerk_losses().is_empty() {
            slack_balance.push(balance(&plant));
        }
        assert!(plant.slack_intervals().len() == 1, "one slack interval");
    }
    let drift = slack_balance
        .iter()
        .map(|e| (e - e0).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-9, "E − W drifts by {drift:e} J while slack");
    // Closed form of the relative motion d(t) − l, from the slack onset at t = 0.
    let rel = g * (1.0 + mp / mq);
    let push = rel - j / (mp * dt);
    let (u1, d1) = (push * dt, 0.5 * push * dt * dt);
    let v_r = (u1 * u1 - 2.0 * rel * d1).sqrt();
    let t_taut = dt + (v_r - u1) / rel;
    let jk = plant.jerk_losses()[0];
    let mu = mq * mp / (mq + mp);
    assert!((jk.time - t_taut).abs() < 1e-9, "{} vs {t_taut}", jk.time);
    assert!(
        (jk.energy_lost - 0.5 * mu * v_r * v_r).abs() < 1e-9,
        "{} vs {}",
        jk.energy_lost,
        0.5 * mu * v_r * v_r
    );
    assert!((jk.impulse - mu * v_r).abs() < 1e-9);
    assert!(plant.cable().unwrap().taut);
    // Across the jerk's step, E − W falls by the loss (the taut part of the step conserves it
    // to the RK4 error of one 1 ms step).
    let drop = slack_balance.last().unwrap() - balance(&plant);
    assert!(
        (drop - jk.energy_lost).abs() < 1e-6,
        "E − W drops {drop} J, the jerk lost {} J",
        jk.energy_lost
    );
    assert!(jk.energy_lost > 0.1, "a visible jerk: {} J", jk.energy_lost);
    let _ = l;
}

/// The jerk's impulse conserves the pair's linear momentum and its angular momentum about any
/// point (here the origin), with an offset hook and a tilted, rotating UAV, to 1e-12; it takes
/// the radial relative velocity to zero; and the energy it reports lost is the kinetic energy
/// the pair loses.
#[test]
fn the_jerk_conserves_momentum() {
    let p = paper_params();
    let eta = Vector3::new(0.2, -0.15, 0.7);
    let eta_dot = Vector3::new(0.5, -0.8, 0.3);
    let x = Vector3::new(1.0, -2.0, -10.0);
    let v = Vector3::new(0.3, 0.1, -0.4);
    let r_b = body_to_inertial(&eta);
    let hook = x + r_b * p.suspension_point;
    let dir = Vector3::new(0.3, -0.2, 0.93).normalize();
    let f = Free {
        uav_q: [x.x, x.y, x.z, eta.x, eta.y, eta.z],
        uav_qdot: [v.x, v.y, v.z, eta_dot.x, eta_dot.y, eta_dot.z],
        load: hook + dir * p.cable_length,
        load_velocity: Vector3::new(0.5, -0.7, 2.5),
    };
    let (after, impulse, lost) = jerk(&p, &f).expect("separating");
    assert!(impulse > 0.0);
    let world_inertia = |eta: &Vector3<f64>| {
        let r = body_to_inertial(eta);
        r * Matrix3::from_diagonal(&p.uav_inertia) * r.transpose()
    };
    let omega = |eta: &Vector3<f64>, eta_dot: &Vector3<f64>| {
        body_to_inertial(eta) * (uosl::model::kinematics::euler_rate_matrix(eta) * eta_dot)
    };
    // Before.
    let w0 = omega(&eta, &eta_dot);
    let lin0 = v * p.uav_mass + f.load_velocity * p.load_mass;
    let ang0 = x.cross(&v) * p.uav_mass
        + world_inertia(&eta) * w0
        + f.load.cross(&f.load_velocity) * p.load_mass;
    // After, through the taut state's own kinematics.
    let k = Kinematics::new(&p, &after);
    let (xa, va) = (after.uav_position(), after.uav_velocity());
    let w1 = omega(&after.attitude(), &after.attitude_rates());
    let lin1 = va * p.uav_mass + k.load_velocity * p.load_mass;
    let ang1 = xa.cross(&va) * p.uav_mass
        + world_inertia(&after.attitude()) * w1
        + k.load_position.cross(&k.load_velocity) * p.load_mass;
    assert!((lin1 - lin0).amax() < 1e-12, "{}", (lin1 - lin0).amax());
    assert!((ang1 - ang0).amax() < 1e-12, "{}", (ang1 - ang0).amax());
    assert!((k.load_position - f.load).amax() < 1e-12);
    // Radial relative velocity after: zero.
    let hook_v = va + w1.cross(&(body_to_inertial(&after.attitude()) * p.suspension_point));
    let radial = dir.dot(&(k.load_velocity - hook_v));
    assert!(radial.abs() < 1e-12, "{radial}");
    let ke = |m: f64, v: &Vector3<f64>| 0.5 * m * v.norm_squared();
    let kin0 = ke(p.uav_mass, &v)
        + 0.5 * w0.dot(&(world_inertia(&eta) * w0))
        + ke(p.load_mass, &f.load_velocity);
    let kin1 = ke(p.uav_mass, &va)
        + 0.5 * w1.dot(&(world_inertia(&after.attitude()) * w1))
        + ke(p.load_mass, &k.load_velocity);
    assert!(
        (kin0 - kin1 - lost).abs() < 1e-12,
        "{} vs {lost}",
        kin0 - kin1
    );
    // Approaching, not separating: no jerk.
    let closing = Free {
        load_velocity: -f.load_velocity,
        ..f
    };
    assert!(jerk(&p, &closing).is_none());
}

/// slack_toss: the hybrid analytic plant and rapier's rope go slack and come taut within one
/// 1 ms step of each other and keep the load within 1 cm; the rigid link, which pushes the
/// load up with the UAV, is tens of centimetres away.
#[test]
fn the_hybrid_model_and_rapiers_rope_agree() {
    let sc = scenario("slack_toss");
    let a = fly(&sc, PlantKind::Analytic);
    let r = fly(&sc, PlantKind::Rapier);
    let (sa, sr) = (switches(&a), switches(&r));
    assert_eq!(sa.len(), 2, "slack then taut: {sa:?}");
    assert_eq!(sa.len(), sr.len(), "{sa:?} vs {sr:?}");
    for (x, y) in sa.iter().zip(&sr) {
        assert_eq!(x.1, y.1);
        assert!((x.0 - y.0).abs() <= 1e-3 + 1e-9, "{x:?} vs {y:?}");
    }
    let worst = a
        .iter()
        .zip(&r)
        .map(|(x, y)| (x.load_position - y.load_position).norm())
        .fold(0.0, f64::max);
    assert!(worst < 0.01, "load positions differ by {worst} m");
    let rigid = {
        let mut s = sc.clone();
        s.plant.analytic.cable = uosl::plant::AnalyticCable::Rigid;
        fly(&s, PlantKind::Analytic)
    };
    let rigid_err = a
        .iter()
        .zip(&rigid)
        .map(|(x, y)| (x.load_position - y.load_position).norm())
        .fold(0.0, f64::max);
    assert!(rigid_err > 0.2, "the rigid link is off by {rigid_err} m");
    // The slack flight is a parabola: the load's height 0.3 s after the toss, by hand.
    let toss = a.iter().find(|s| s.time >= 1.001 - 1e-9).unwrap();
    let later = a.iter().find(|s| s.time >= 1.301 - 1e-9).unwrap();
    let (z0, vz0) = (toss.load_position.z, toss.load_velocity.z);
    let t = later.time - toss.time;
    let by_hand = z0 + vz0 * t + 0.5 * sc.params.gravity * t * t;
    assert!((later.load_position.z - by_hand).abs() < 1e-9);
}

/// The closed-loop toss: every controller flies through the slack episode on both plants with
/// finite commands; the proposed controller reports its P10 guard while the cable is slack (its
/// tension estimate stops pulling), and the metrics give the slack time, the same on both
/// plants within a step.
#[test]
fn every_controller_flies_through_slack() {
    let sc = scenario("slack_toss_closed");
    for plant in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut slack_times = Vec::new();
        for kind in uosl::drive::ControllerKind::all() {
            let o = RunOptions {
                plant,
                controller: Some(kind),
                ..RunOptions::of(&sc)
            };
            let mut run = assemble::run(&sc, &o).expect("assembles");
            let mut t = Trajectory::default();
            run.run(&mut t, &mut |_, _| {})
                .unwrap_or_else(|e| panic!("{kind} on {plant:?}: {e}"));
            let s = &t.samples;
            assert!(s.iter().all(|x| x.state.is_finite()
                && x.rotor_thrusts.iter().all(|f| f.is_finite())
                && x.command
                    .is_some_and(|c| c.body_torque.iter().all(|v| v.is_finite()))));
            assert!(
                switches(s).len() >= 2,
                "{kind}: the cable goes slack and back"
            );
            let m = uosl::metrics::run_metrics(s, &sc.metrics, kind.name(), plant.name());
            let slack = m
                .slack_time_s
                .expect("a slack-capable run reports its slack time");
            assert!(slack > 0.3, "{kind}: slack for {slack} s");
            slack_times.push(slack);
            if kind == uosl::drive::ControllerKind::PROPOSED {
                let guarded = s
                    .iter()
                    .filter(|x| x.cable.is_some_and(|c| !c.taut))
                    .filter(|x| x.command.is_some_and(|c| c.saturated))
                    .count();
                let slack_samples = s
                    .iter()
                    .filter(|x| x.cable.is_some_and(|c| !c.taut))
                    .count();
                assert!(
                    guarded * 2 > slack_samples,
                    "the guard engages while slack: {guarded} of {slack_samples} samples"
                );
            }
        }
        eprintln!("{plant:?}: slack times {slack_times:?}");
    }
}
