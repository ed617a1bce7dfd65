//! What the paper's model leaves out (docs/model_form.md), against closed forms: a rigid load
//! hanging from a point on its surface, a cable with mass, an elastic cable.

mod common;

use nalgebra::{Matrix2, Vector3};
use uosl::contact::LoadShape;
use uosl::model::{CableProperties, RigidLoad, State, Vector8};
use uosl::plant::{CableKind, Plant, PlantInput, RapierOptions, RapierPlant};

fn rope() -> RapierOptions {
    RapierOptions {
        cable: CableKind::Rope,
        ..Default::default()
    }
}

/// The paper's vehicle hovering 5 m up, the cable tilted by `swing` [rad] in the x-z plane.
fn hanging(swing: f64) -> State {
    let mut q = Vector8::zeros();
    q[2] = -5.0;
    q[7] = swing;
    State::new(q, Vector8::zeros())
}

/// Times of the upward zero crossings of `x(t)` about `mean`, linearly interpolated.
fn crossings(t: &[f64], x: &[f64], mean: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..x.len() {
        let (a, b) = (x[i - 1] - mean, x[i] - mean);
        if a < 0.0 && b >= 0.0 {
            out.push(t[i - 1] + (t[i] - t[i - 1]) * a / (a - b));
        }
    }
    out
}

/// The two small-oscillation frequencies [rad/s] of a body of mass `m`, inertia `i` about its
/// centre of mass, hung at distance `d` above it on a massless link of length `l` from a fixed
/// point: `M q̈ + K q = 0` in the link's and the body's angles, with
/// `M = m [[l², l d], [l d, d² + i/m]]`, `K = m g diag(l, d)`. Returns them slow first with
/// the slow mode's shape (body angle over link angle).
fn link_and_body(m: f64, i: f64, d: f64, l: f64, g: f64) -> ([f64; 2], f64) {
    let mm = Matrix2::new(l * l, l * d, l * d, d * d + i / m) * m;
    let k = Matrix2::new(l, 0.0, 0.0, d) * (m * g);
    // det(K − ω² M) = 0: a quadratic in ω².
    let a = mm.determinant();
    let b = -(k[(0, 0)] * mm[(1, 1)] + k[(1, 1)] * mm[(0, 0)]);
    let c = k.determinant();
    let disc = (b * b - 4.0 * a * c).sqrt();
    let (w2_slow, w2_fast) = ((-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a));
    let shape = (k[(0, 0)] - w2_slow * mm[(0, 0)]) / (w2_slow * mm[(0, 1)]);
    ([w2_slow.sqrt(), w2_fast.sqrt()], shape)
}

/// The transverse displacement at the top of a hanging uniform chain (length `l`, mass `mu`
/// per metre) with an end mass `m`, oscillating at `w` [rad/s] from a unit displacement of the
/// end mass: the continuous model `d/ds (T y') = −μ ω² y`, `T(s) = g (m + μ s)` (s up from
/// the end mass), with the end mass's law `y'(0) = −ω² y(0) / g`, integrated by RK4 in 20 000
/// steps. Its zeros in `w` are the frequencies of the chain hung from a fixed point.
fn chain_top(w: f64, m: f64, mu: f64, l: f64, g: f64) -> f64 {
    // State (y, p = T y').
    let f = |s: f64, y: f64, pp: f64| (pp / (g * (m + mu * s)), -mu * w * w * y);
    let n = 20_000;
    let h = l / n as f64;
    let (mut y, mut pp) = (1.0, -(g * m) * w * w / g);
    for i in 0..n {
        let s = i as f64 * h;
        let k1 = f(s, y, pp);
        let k2 = f(s + 0.5 * h, y + 0.5 * h * k1.0, pp + 0.5 * h * k1.1);
        let k3 = f(s + 0.5 * h, y + 0.5 * h * k2.0, pp + 0.5 * h * k2.1);
        let k4 = f(s + h, y + h * k3.0, pp + h * k3.1);
        y += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        pp += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    y
}

/// The first `count` frequencies [rad/s] of the hanging chain of [`chain_top`]: sign changes
/// on a fine grid from 0.1 rad/s, refined by bisection.
fn chain_frequencies(m: f64, mu: f64, l: f64, g: f64, count: usize) -> Vec<f64> {
    let mut out = Vec::new();
    let (mut w, dw) = (0.1, 0.01);
    let mut prev = chain_top(w, m, mu, l, g);
    while out.len() < count {
        let next = chain_top(w + dw, m, mu, l, g);
        if prev.signum() != next.signum() {
            let (mut lo, mut hi) = (w, w + dw);
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if chain_top(mid, m, mu, l, g).signum() == prev.signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            out.push(0.5 * (lo + hi));
        }
        prev = next;
        w += dw;
    }
    out
}

/// Frequency [rad/s] and damping ratio of a decaying oscillation `x(t)` about `end`: upward
/// crossings for the period, the ratio of successive peaks for the logarithmic decrement.
fn frequency_and_damping(t: &[f64], x: &[f64], end: f64) -> (f64, f64) {
    let c = crossings(t, x, end);
    let period = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
    // Peaks: the largest excursion between successive upward crossings.
    let peaks: Vec<f64> = c
        .windows(2)
        .map(|w| {
            t.iter()
                .zip(x)
                .filter(|(ti, _)| **ti >= w[0] && **ti < w[1])
                .map(|(_, xi)| (xi - end).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let n = peaks.len() - 1;
    let decrement = (peaks[0] / peaks[n]).ln() / n as f64;
    let zeta = decrement / (4.0 * std::f64::consts::PI.powi(2) + decrement * decrement).sqrt();
    (
        2.0 * std::f64::consts::PI / period / (1.0 - zeta * zeta).sqrt(),
        zeta,
    )
}

/// Steps `plant` `steps` times at 1 ms under `input`, recording `f(plant)` after each step.
fn record(
    plant: &mut dyn Plant,
    input: &PlantInput,
    steps: usize,
    mut f: impl FnMut(&dyn Plant) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    let dt = 1e-3;
    let (mut t, mut x) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    for k in 0..steps {
        plant.step(input, dt).expect("the plant steps");
        t.push((k + 1) as f64 * dt);
        x.push(f(plant));
    }
    (t, x)
}

/// The mean angular frequency [rad/s] of the upward crossings of `x` about `mean`.
fn crossing_frequency(t: &[f64], x: &[f64], mean: f64) -> f64 {
    let c = crossings(t, x, mean);
    assert!(c.len() >= 4, "too few oscillations to time");
    2.0 * std::f64::consts::PI * (c.len() - 1) as f64 / (c[c.len() - 1] - c[0])
}

/// The centre of mass's horizontal offset [m] at `t` [s] of the link-and-body pendulum of
/// [`link_and_body`] released at rest with the link and the body both at `tilt` [rad]: the
/// sum of its two modes, `x = l θ₁ + d θ₂` (linear in the angles).
fn link_and_body_response(m: f64, i: f64, d: f64, l: f64, g: f64, tilt: f64, t: f64) -> f64 {
    let ([w1, w2], r1) = link_and_body(m, i, d, l, g);
    // The fast mode's shape (body over link) from its own row of (K − ω² M) v = 0.
    let mm = Matrix2::new(l * l, l * d, l * d, d * d + i / m) * m;
    let r2 = (m * g * l - w2 * w2 * mm[(0, 0)]) / (w2 * w2 * mm[(0, 1)]);
    // [tilt, tilt] = c1 [1, r1] + c2 [1, r2].
    let c2 = (tilt - tilt * r1) / (r2 - r1);
    let c1 = tilt - c2;
    let (a, b) = (c1 * (w1 * t).cos(), c2 * (w2 * t).cos());
    l * (a + b) + d * (a * r1 + b * r2)
}

/// A 20 cm box of the paper's 66 g hung from the middle of its top on a massless rope of 1 mm,
/// 0.3 m and 1 m (and with three times the solid inertia at 0.3 m, a hollow case) from a UAV
/// held still, released with the rope and the box tilted by 0.02 rad. Against the closed form
/// of the link-and-body pendulum (`link_and_body`: both modes; at 1 mm the slow one is the
/// compound pendulum `ω² = m g d / (I + m d²)`):
/// - the slow mode's frequency, timed by the centre's crossings where the fast mode is small:
///   within 0.05 % (measured 0.002-0.006 %: rapier's first-order error at 1 ms and the 1e-4 of
///   the amplitude's nonlinearity);
/// - the centre's whole path over 12 s, both modes, within 1 % of its amplitude (measured
///   0.08-0.23 %: the phase those errors accumulate over about ten periods);
/// - the paper's model of the same load (a point at the centre of mass, `l + d` from the hook)
///   is 28 % off in frequency at 1 mm and 0.3 % at 1 m: the test tells the two apart.
#[test]
fn a_rigid_load_swings_as_a_link_and_body_pendulum() {
    let mut p = common::paper_params();
    let a = 0.2;
    p.shapes.load = LoadShape::Box { size: [a, a, a] };
    let (d, tilt) = (0.5 * a, 0.02);
    for (l, factor) in [(0.001, 1.0), (0.3, 1.0), (1.0, 1.0), (0.3, 3.0)] {
        let inertia = p.shapes.load.solid_inertia(p.load_mass) * factor;
        p.cable_length = l;
        p.form.rigid_load = Some(RigidLoad {
            inertia,
            attachment: Vector3::new(0.0, 0.0, -d),
        });
        let (m, g, i) = (p.load_mass, p.gravity, inertia.y);
        let ([slow, fast], _) = link_and_body(m, i, d, l, g);
        let paper = (g / p.paper_model().cable_length).sqrt();
        let mut plant = RapierPlant::new(p.clone(), hanging(tilt), rope()).with_uav_held();
        let hook = plant.state().uav_position() + p.suspension_point;
        let (t, x) = record(&mut plant, &PlantInput::default(), 12_000, |pl| {
            pl.load_position().x - hook.x
        });
        let amplitude = (l + d) * tilt;
        let path_error = t
            .iter()
            .zip(&x)
            .map(|(t, x)| (x - link_and_body_response(m, i, d, l, g, tilt, *t)).abs())
            .fold(0.0, f64::max)
            / amplitude;
        let paper_error = t
            .iter()
            .zip(&x)
            .map(|(t, x)| (x - amplitude * (paper * t).cos()).abs())
            .fold(0.0, f64::max)
            / amplitude;
        println!(
            "l = {l} m, I × {factor}: modes {slow:.6}, {fast:.4} rad/s; path within {path_error:.2e} of the amplitude (the paper's model: {paper_error:.2e})"
        );
        assert!(path_error < 1e-2, "l = {l}, I × {factor}: {path_error}");
        assert!(
            paper_error > 5.0 * path_error,
            "{paper_error} against {path_error}"
        );
        if factor == 1.0 {
            let w = crossing_frequency(&t, &x, 0.0);
            assert!(
                (w / slow - 1.0).abs() < 5e-4,
                "l = {l}: rapier {w} against {slow} rad/s"
            );
        }
        if l == 0.001 {
            let compound = (m * g * d / (i + m * d * d)).sqrt();
            // The 1 mm link lowers the compound pendulum's frequency by about l/(2d) = 0.5 %.
            assert!(
                (slow / compound - 1.0).abs() < 5e-3,
                "compound {compound}, {slow}"
            );
        }
    }
}

/// A cable as heavy as the load (66 g on 1 m) hung from a UAV held still, tilted by 0.02 rad, in
/// N = 1, 4, 16 and 32 segments: the load's first swing frequency approaches the hanging chain
/// with an end mass (`chain_frequencies`, the continuous model solved by shooting), 5.6 % above
/// the massless cable's √(g/l). Measured: 2.4 %, 0.17 %, 0.012 %, 0.029 % off (the beads at the
/// segments' middles converge as 1/N²; rapier's own error and the 0.7 mm its impulse solver
/// stretches 32 light links under the load stop it there). Tolerances: N = 1 more than 1 % off
/// (the test sees the discretisation), the error falling from 1 to 4 to 16, and 0.1 % at N ≥ 16.
#[test]
fn a_hanging_chain_approaches_the_continuous_model() {
    let mut p = common::paper_params();
    p.form.cable = CableProperties {
        mass_per_length: p.load_mass / p.cable_length,
        ..Default::default()
    };
    let mu = p.form.cable.mass_per_length;
    let exact = chain_frequencies(p.load_mass, mu, p.cable_length, p.gravity, 1)[0];
    let massless = (p.gravity / p.cable_length).sqrt();
    assert!(
        exact / massless > 1.05,
        "the chain's mass raises the frequency"
    );
    let mut errors = vec![];
    for n in [1, 4, 16, 32] {
        let options = RapierOptions {
            cable_segments: Some(n),
            ..rope()
        };
        let mut plant = RapierPlant::new(p.clone(), hanging(0.02), options).with_uav_held();
        let hook = plant.state().uav_position() + p.suspension_point;
        let (t, x) = record(&mut plant, &PlantInput::default(), 12_000, |pl| {
            pl.load_position().x - hook.x
        });
        let err = (crossing_frequency(&t, &x, 0.0) / exact - 1.0).abs();
        println!("N = {n}: {err:.2e} off the continuous chain's {exact:.6} rad/s");
        errors.push(err);
    }
    assert!(
        errors[0] > 1e-2,
        "one segment is a coarse chain: {errors:?}"
    );
    assert!(errors[1] < errors[0] && errors[2] < errors[1], "{errors:?}");
    assert!(errors[2] < 1e-3 && errors[3] < 1e-3, "{errors:?}");
}

/// A massless elastic cable (k = 400 N/m) bounces at √(k/m) with damping ratio c/(2√(k m)):
/// with the UAV held, m is the load's mass; with the UAV free (its thrust holding the whole
/// weight, the hook on the CoM's vertical so the bounce turns nothing), m is the reduced mass
/// `m_p m_q / (m_p + m_q)`. A 0.1 N step force on the load starts the bounce about its new
/// static stretch (`(m_p g + F m_q/M)/k`, exact), timed over its first second (12 periods).
/// - The hybrid analytic plant: frequency within 1e-5 and ζ within 1e-4 (RK4 at 40 sub-steps
///   a period; measured 3e-7 and 1e-5).
/// - rapier: frequency within 0.2 % (measured 0.06 %), and ζ within 0.002 of `ζ + ω h / 2`, with
///   `h` the substep: rapier's joint motor integrates the spring implicitly, which damps it by
///   `ω h / 2` (measured: 0.0097 at ζ = 0, h = 0.25 ms).
#[test]
fn an_elastic_cable_bounces_at_root_k_over_m() {
    use uosl::plant::HybridPlant;
    let mut p = common::paper_params();
    p.suspension_point = Vector3::new(0.0, 0.0, 0.05);
    let (k, force) = (400.0, 0.1);
    let h = 1e-3 / rope().substeps as f64;
    let reduced = p.load_mass * p.uav_mass / p.total_mass();
    for (held, zeta) in [(true, 0.0), (true, 0.05), (false, 0.0), (false, 0.05)] {
        let m = if held { p.load_mass } else { reduced };
        p.form.cable = CableProperties {
            mass_per_length: 0.0,
            stiffness: Some(k),
            damping: 2.0 * zeta * (k * m).sqrt(),
        };
        let omega = (k / m).sqrt();
        let input = PlantInput {
            rotor_thrusts: [p.total_mass() * p.gravity / 4.0; 4],
            external: uosl::model::ExternalWrench {
                load_force: Vector3::new(0.0, 0.0, force),
                ..Default::default()
            },
        };
        let end = if held {
            (p.load_mass * p.gravity + force) / k
        } else {
            (p.load_mass * p.gravity + force * p.uav_mass / p.total_mass()) / k
        };
        let rapier = RapierPlant::new(p.clone(), hanging(0.0), rope());
        let mut plants: Vec<Box<dyn Plant>> =
            vec![Box::new(if held { rapier.with_uav_held() } else { rapier })];
        if !held {
            plants.push(Box::new(HybridPlant::new(p.clone(), hanging(0.0))));
        }
        for plant in plants.iter_mut() {
            let l = p.cable_length;
            let (t, x) = record(plant.as_mut(), &input, 1000, |pl| {
                pl.cable().expect("a cable report").distance - l
            });
            let (w, z) = frequency_and_damping(&t, &x, end);
            println!(
                "{} (UAV held: {held}), ζ = {zeta}: ω {omega:.5} measured {w:.5}, ζ measured {z:.5}",
                plant.name()
            );
            if plant.name() == "analytic" {
                assert!((w / omega - 1.0).abs() < 1e-5, "{w} against {omega}");
                assert!((z - zeta).abs() < 1e-4, "ζ {z} against {zeta}");
            } else {
                assert!((w / omega - 1.0).abs() < 2e-3, "{w} against {omega}");
                let expected = zeta + 0.5 * omega * h;
                assert!((z - expected).abs() < 2e-3, "ζ {z} against {expected}");
            }
        }
    }
}

/// Momentum and energy of the richer bodies in free fall (no thrust), swinging and spinning: a
/// 10 × 6 × 8 cm box tied off-centre on its top, on a massless rope, on 8 segments with mass
/// (the cable 5 % of the load), and on elastic cables (k = 800 N/m) with and without mass.
/// - Linear momentum changes by exactly `M g t` (every joint pushes its two bodies equally
///   and oppositely): within 1e-10 kg·m/s over 1 s (measured 1.3e-12).
/// - Energy: inextensible, within 1e-5 of the kinetic energy (measured 1.5e-8 and 4.9e-6);
///   elastic, rapier's implicit spring loses what its `ω h / 2` damping takes, within 1e-3
///   (measured 2.2e-4 and 1.4e-4); the hybrid analytic plant's undamped elastic cable keeps it
///   within 1e-7 (measured 1.5e-9: RK4 with the rest-length crossings located).
#[test]
fn momentum_and_energy_balance_in_free_fall() {
    use uosl::plant::HybridPlant;
    let mut p = common::paper_params();
    p.shapes.load = LoadShape::Box {
        size: [0.1, 0.06, 0.08],
    };
    p.form.rigid_load = Some(RigidLoad {
        inertia: p.shapes.load.solid_inertia(p.load_mass),
        attachment: Vector3::new(0.02, 0.0, -0.04),
    });
    let mut s = hanging(0.5);
    s.qdot[0] = 1.0;
    s.qdot[3] = 0.5;
    s.qdot[7] = 1.0;
    let input = PlantInput::default();
    for (mu, k) in [
        (0.0, None),
        (0.05, None),
        (0.05, Some(800.0)),
        (0.0, Some(800.0)),
    ] {
        p.form.cable = CableProperties {
            mass_per_length: mu * p.load_mass / p.cable_length,
            stiffness: k,
            damping: 0.0,
        };
        let options = RapierOptions {
            cable_segments: (mu > 0.0).then_some(8),
            ..rope()
        };
        let mut plant = RapierPlant::new(p.clone(), s, options);
        let mass = p.total_mass() + p.form.cable.mass(p.cable_length);
        let p0 = plant.linear_momentum();
        let e0 = plant.energy_balance().energy;
        let mut worst: f64 = 0.0;
        for i in 0..1000 {
            plant.step(&input, 1e-3).unwrap();
            let t = (i + 1) as f64 * 1e-3;
            let drift = plant.linear_momentum() - p0 - Vector3::z() * (mass * p.gravity * t);
            worst = worst.max(drift.norm());
        }
        let e1 = plant.energy_balance().energy;
        let lost = (e1.kinetic + e1.potential - e0.kinetic - e0.potential) / e0.kinetic;
        println!("cable {mu} of the load, k {k:?}: momentum within {worst:.1e}, energy {lost:.1e}");
        assert!(worst < 1e-10, "momentum drifts by {worst}");
        let bound = if k.is_some() { 1e-3 } else { 1e-5 };
        assert!(
            lost.abs() < bound,
            "energy changes by {lost} of the kinetic"
        );
    }
    // The hybrid analytic plant's elastic cable (a point load), undamped.
    *p.form = Default::default();
    p.form.cable.stiffness = Some(800.0);
    let mut plant = HybridPlant::new(p.clone(), s);
    let e0 = plant.energy_balance().energy;
    for _ in 0..1000 {
        plant.step(&input, 1e-3).unwrap();
    }
    let e1 = plant.energy_balance().energy;
    let lost = (e1.kinetic + e1.potential - e0.kinetic - e0.potential) / e0.kinetic;
    println!("analytic elastic: energy {lost:.1e}");
    assert!(lost.abs() < 1e-7, "{lost}");
}

/// As the cable's mass goes to 0, rapier's cable of 4 segments flies like its massless rope:
/// the same open-loop second (the paper's vehicle at its hover trim, the cable swung 20°), the
/// load's largest distance from the massless run falls in proportion to the cable's mass
/// (measured 26.8, 14.0, 7.2 and 3.6 cm at 20, 10, 5 and 2.5 % of the load: a first-order
/// effect of the mass with no floor of its own). Tolerance: each halving of the mass halves the
/// distance within 10 %, and at 2.5 % it is below 5 cm.
#[test]
fn a_cable_with_less_and_less_mass_flies_like_the_massless_one() {
    let mut p = common::paper_params();
    let s = hanging(0.35);
    let (_, input) = uosl::plant::trimmed_hover(&p, 5.0);
    let mut dist = vec![];
    let massless = {
        let options = rope();
        let mut plant = RapierPlant::new(p.clone(), s, options);
        let mut path = vec![];
        for _ in 0..1000 {
            plant.step(&input, 1e-3).unwrap();
            path.push(plant.load_position());
        }
        path
    };
    for ratio in [0.2, 0.1, 0.05, 0.025] {
        p.form.cable.mass_per_length = ratio * p.load_mass / p.cable_length;
        let options = RapierOptions {
            cable_segments: Some(4),
            ..rope()
        };
        let mut plant = RapierPlant::new(p.clone(), s, options);
        let mut worst: f64 = 0.0;
        for at in &massless {
            plant.step(&input, 1e-3).unwrap();
            worst = worst.max((plant.load_position() - at).norm());
        }
        println!("cable {ratio} of the load: {worst:.4} m from the massless cable's path");
        dist.push(worst);
    }
    for w in dist.windows(2) {
        assert!((w[1] / w[0] - 0.5).abs() < 0.05, "{dist:?}");
    }
    assert!(dist[3] < 0.05, "{dist:?}");
}

/// Every bad model-form input is a named error: the file, the field and why, at load time
/// (the vehicle's and the scenario's fields) or when the plant is built (what one plant cannot
/// model). Never a panic, never a run.
#[test]
fn bad_model_form_input_is_a_named_error() {
    use uosl::config::Scenario;
    use uosl::plant::PlantKind;
    let file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/hover_swing.toml");
    let rope = ("plant.rapier.cable".to_string(), "rope".to_string());
    let load = |sets: &[(&str, &str)]| {
        let mut all = vec![rope.clone()];
        all.extend(sets.iter().map(|(k, v)| (k.to_string(), v.to_string())));
        Scenario::load_with(&file, &all)
    };
    let refused_at_load = [
        (
            vec![("plant.rapier.cable_segments", "0")],
            "plant.rapier.cable_segments",
            "at least 1",
        ),
        (
            vec![("plant.rapier.cable_segments", "-3")],
            "cable_segments",
            "",
        ),
        (
            vec![
                ("vehicle_overrides.cable.mass_per_length", "0.01"),
                ("plant.rapier.cable_segments", "33"),
            ],
            "plant.rapier.cable_segments",
            "more than 32",
        ),
        (
            vec![("plant.rapier.cable_segments", "4")],
            "plant.rapier.cable_segments",
            "massless",
        ),
        (
            vec![("vehicle_overrides.cable.mass_per_length", "0")],
            "vehicle_overrides.cable.mass_per_length",
            "> 0",
        ),
        (
            vec![("vehicle_overrides.cable.mass_per_length", "-0.1")],
            "vehicle_overrides.cable.mass_per_length",
            "> 0",
        ),
        (
            vec![("vehicle_overrides.cable.mass_per_length", "0.7")],
            "vehicle_overrides.cable.mass_per_length",
            "more than 10 times",
        ),
        (
            vec![("vehicle_overrides.cable.mass_per_length", "nan")],
            "vehicle_overrides.cable.mass_per_length",
            "finite",
        ),
        (
            vec![("vehicle_overrides.cable.stiffness", "0")],
            "vehicle_overrides.cable.stiffness",
            "> 0",
        ),
        (
            vec![("vehicle_overrides.cable.stiffness", "-5")],
            "vehicle_overrides.cable.stiffness",
            "> 0",
        ),
        (
            vec![("vehicle_overrides.cable.stiffness", "1e8")],
            "vehicle_overrides.cable.stiffness",
            "plausible range",
        ),
        (
            vec![("vehicle_overrides.cable.stiffness", "0.05")],
            "vehicle_overrides.cable.stiffness",
            "more than 10 times",
        ),
        (
            vec![
                ("vehicle_overrides.cable.stiffness", "100"),
                ("vehicle_overrides.cable.damping", "-1"),
            ],
            "vehicle_overrides.cable.damping",
            ">= 0",
        ),
        (
            vec![("vehicle_overrides.cable.damping", "1")],
            "vehicle_overrides.cable.damping",
            "no stiffness",
        ),
        (
            vec![(
                "vehicle_overrides.load_rigid_body.attachment",
                "[0.0, 0.0, -0.2]",
            )],
            "vehicle_overrides.load_rigid_body.attachment",
            "outside the load's surface",
        ),
        (
            vec![(
                "vehicle_overrides.load_rigid_body.attachment",
                "[0.0, 0.0, 0.0]",
            )],
            "vehicle_overrides.load_rigid_body.attachment",
            "inside",
        ),
        (
            vec![(
                "vehicle_overrides.load_rigid_body.inertia",
                "[1e-4, -1e-4, 1e-4]",
            )],
            "vehicle_overrides.load_rigid_body.inertia[1]",
            "> 0",
        ),
        (
            vec![(
                "vehicle_overrides.load_rigid_body.inertia",
                "[1e-4, 1e-4, 1e-3]",
            )],
            "vehicle_overrides.load_rigid_body.inertia",
            "triangle inequality",
        ),
        (
            vec![
                (
                    "vehicle_overrides.load_rigid_body.inertia",
                    "[1e-4, 1e-4, 1e-4]",
                ),
                ("vehicle_overrides.load_rigid_body.inertia_factor", "2"),
            ],
            "vehicle_overrides.load_rigid_body.inertia_factor",
            "not both",
        ),
        (
            vec![("vehicle_overrides.load_rigid_body.inertia_factor", "0")],
            "vehicle_overrides.load_rigid_body.inertia_factor",
            "> 0",
        ),
        (
            vec![(
                "vehicle_overrides.load_shape",
                "{ kind = \"box\", size = [0.1, -0.1, 0.1] }",
            )],
            "vehicle_overrides.load_shape.size[1]",
            "> 0",
        ),
    ];
    for (sets, field, why) in refused_at_load {
        let e = load(&sets).expect_err(&format!("{sets:?} is refused"));
        let text = e.to_string();
        println!("{sets:?}: {text}");
        assert!(text.contains("hover_swing.toml"), "names the file: {text}");
        assert!(text.contains(field), "names {field}: {text}");
        assert!(text.contains(why), "says {why}: {text}");
    }
    // What a plant cannot model: refused when it is built.
    let refused_by_plant = [
        (
            vec![
                ("vehicle_overrides.load_rigid_body.inertia_factor", "1"),
                ("plant.rapier.cable", "spherical"),
            ],
            PlantKind::Rapier,
            "plant.rapier.cable",
        ),
        (
            vec![
                ("vehicle_overrides.cable.mass_per_length", "0.0002"),
                ("plant.rapier.cable_segments", "32"),
            ],
            PlantKind::Rapier,
            "plant.rapier.cable_segments",
        ),
        (
            vec![
                ("vehicle_overrides.load_rigid_body.inertia_factor", "1"),
                ("ground.height", "0.0"),
            ],
            PlantKind::Rapier,
            "ground",
        ),
        (
            vec![
                ("vehicle_overrides.cable.stiffness", "100"),
                ("plant.analytic.cable", "hybrid"),
                ("ground.height", "0.0"),
            ],
            PlantKind::Analytic,
            "ground",
        ),
    ];
    for (sets, kind, field) in refused_by_plant {
        let sc = load(&sets).expect("loads");
        let e = uosl::assemble::plant(&sc, kind).err().expect("refused");
        let text = e.to_string();
        println!("{sets:?} on {}: {text}", kind.name());
        assert!(
            text.contains(field) && text.contains("hover_swing.toml"),
            "{text}"
        );
    }
}

/// The elastic cable's two implementations, rapier's one-sided joint motor and the hybrid
/// analytic plant's spring-damper with its rest-length crossings located, fly the same open-loop
/// second: the paper's vehicle with its offset hook at its hover trim, the load swung 20° on a
/// 200 N/m cable damped at 0.1 N·s/m, so that it swings, bounces and pulls the UAV about.
/// Tolerance 1 mm of load position and 0.05° of swing (measured 0.091 mm and 0.003°: rapier's
/// first-order error, with its ω h / 2 numerical damping of the bounce); at half the engine step
/// (`engine_steps = 2`) the difference falls by at least a third (measured: to 0.046 mm), as a
/// first-order scheme's does.
#[test]
fn the_elastic_cable_flies_alike_on_both_plants() {
    use uosl::plant::HybridPlant;
    let mut p = common::paper_params();
    p.form.cable = CableProperties {
        mass_per_length: 0.0,
        stiffness: Some(200.0),
        damping: 0.1,
    };
    let (_, input) = uosl::plant::trimmed_hover(&p.paper_model(), 5.0);
    let s = hanging(0.35);
    let fly = |plant: &mut dyn Plant| {
        let mut out = vec![];
        for _ in 0..1000 {
            plant.step(&input, 1e-3).unwrap();
            out.push((plant.load_position(), plant.state().swing_angles()));
        }
        out
    };
    let analytic = fly(&mut HybridPlant::new(p.clone(), s));
    let mut worst = vec![];
    for engine_steps in [1, 2] {
        let options = RapierOptions {
            engine_steps,
            ..rope()
        };
        let rapier = fly(&mut RapierPlant::new(p.clone(), s, options));
        let (mut dp, mut ds): (f64, f64) = (0.0, 0.0);
        for ((pa, sa), (pr, sr)) in analytic.iter().zip(&rapier) {
            dp = dp.max((pa - pr).norm());
            ds = ds.max((sa - sr).amax().to_degrees());
        }
        println!(
            "engine steps {engine_steps}: load position within {dp:.2e} m, swing within {ds:.3}°"
        );
        worst.push((dp, ds));
    }
    assert!(worst[0].0 < 1e-3 && worst[0].1 < 0.05, "{worst:?}");
    assert!(worst[1].0 < worst[0].0 * 0.67, "{worst:?}");
}

/// The same chain's second mode (the continuous model's second root, 12.78 rad/s): the peak of
/// the spectrum of a bead a quarter down the cable over 65.5 s (a Hann window over the whole
/// record, the peak refined by a parabola through the log density: a bin is 0.75 % of the
/// frequency), at N = 4, 16 and 32. Measured 2.4 %, 0.15 %, 0.07 % below: it converges as N
/// grows. Tolerances: the error falling with N, within 0.3 % at 32.
#[test]
fn the_chain_s_second_mode_converges_too() {
    let mut p = common::paper_params();
    p.form.cable = CableProperties {
        mass_per_length: p.load_mass / p.cable_length,
        ..Default::default()
    };
    let w = chain_frequencies(
        p.load_mass,
        p.form.cable.mass_per_length,
        p.cable_length,
        p.gravity,
        2,
    );
    let mut errors = vec![];
    for n in [4, 16, 32] {
        let options = RapierOptions {
            cable_segments: Some(n),
            ..rope()
        };
        let mut plant = RapierPlant::new(p.clone(), hanging(0.02), options).with_uav_held();
        let hook = plant.state().uav_position() + p.suspension_point;
        let len = 65536;
        let (_, x) = record(&mut plant, &PlantInput::default(), len, |pl| {
            pl.form().unwrap().segment(n / 4).unwrap().x - hook.x
        });
        let sp = uosl::metrics::spectrum::welch(&x, 1000.0, len).unwrap();
        // The peak within 30 % of the second mode, refined by a parabola through log power.
        let f2 = w[1] / (2.0 * std::f64::consts::PI);
        let (i, _) = sp
            .frequencies
            .iter()
            .zip(&sp.density)
            .enumerate()
            .filter(|(_, (f, _))| (**f / f2 - 1.0).abs() < 0.3)
            .map(|(i, (_, d))| (i, *d))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let (a0, a1, a2) = (
            sp.density[i - 1].ln(),
            sp.density[i].ln(),
            sp.density[i + 1].ln(),
        );
        let delta = 0.5 * (a0 - a2) / (a0 - 2.0 * a1 + a2);
        let df = sp.frequencies[1];
        let fpk = sp.frequencies[i] + delta * df;
        let err = (fpk / f2 - 1.0).abs();
        println!(
            "N = {n}: second mode {:.5} rad/s, {err:.2e} off",
            fpk * 2.0 * std::f64::consts::PI
        );
        errors.push(err);
    }
    assert!(errors[1] < errors[0] && errors[2] < errors[1], "{errors:?}");
    assert!(errors[2] < 3e-3, "{errors:?}");
}

/// `uosl validate` of a model-form scenario (`model_form.toml`, its first 6 s): the model-form
/// section is there and consistent. The paper's model on the two engines agrees with itself
/// (the engines differ by well under a millimetre on it), so its error against the richer run is
/// the same on both within that; the box tied 3 cm off its top's middle hangs tilted by at least
/// atan(3/6) = 26.6° less the swing; the cable stretches about its static 1.46 mm (between 1 and
/// 4 mm). There is no step-convergence reference (the plants fly different models), and it says
/// why.
#[test]
fn validate_reports_the_paper_s_model_against_the_richer_world() {
    let file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/model_form.toml");
    let sc = uosl::config::Scenario::load_with(&file, &[("duration".into(), "6.0".into())])
        .expect("loads");
    let report = uosl::validate::validate(&sc, &mut |_| {}).expect("validates");
    let m = report.model_form.as_ref().expect("a model-form section");
    println!("{m:?}");
    assert!(m.engines_paper_load_position_m < 1e-3, "{m:?}");
    assert!(
        (m.engine.load_position_m - m.analytic.load_position_m).abs()
            <= m.engines_paper_load_position_m + 1e-6,
        "{m:?}"
    );
    assert!(m.max_load_tilt_deg.expect("a rigid load") > 20.0, "{m:?}");
    let stretch = m.max_stretch_m.expect("an elastic cable");
    assert!((1e-3..4e-3).contains(&stretch), "{stretch}");
    assert!(report.reference.is_none() && report.no_reference_because.is_some());
    assert!((m.paper_load_mass_kg - 0.066 * 1.25).abs() < 1e-12);
    assert!(report
        .to_markdown()
        .contains("The paper's model against the richer world"));
}

/// A one-at-a-time sweep runs the scenario as written, then each field's values in turn with
/// every other field at the scenario's own (an empty value): 1 + 4 + 4 + 3 + 4 + 6 = 22 runs for
/// `assets/sweeps/model_form.toml`.
#[test]
fn a_one_at_a_time_sweep_varies_each_field_alone() {
    let file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sweeps/model_form.toml");
    let sweep = uosl::config::Sweep::load(&file).expect("loads");
    assert_eq!(uosl::sweep::points(&sweep).unwrap(), 22);
    let per_run = sweep.controllers.len() as u64;
    let values = |run: u64| uosl::sweep::job(&sweep, run * per_run).values;
    assert!(values(0).iter().all(|(_, v)| v.is_empty()));
    for run in 1..22 {
        let set: Vec<_> = values(run)
            .into_iter()
            .filter(|(_, v)| !v.is_empty())
            .collect();
        assert_eq!(set.len(), 1, "run {run}: {set:?}");
    }
    assert_eq!(values(1)[0].1, "[0.05, 0.05, 0.05]");
    assert_eq!(values(5)[1].1, "0.25");
    assert_eq!(values(21)[4].1, "20.0");
}
