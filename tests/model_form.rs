//! What the paper's model leaves out (docs/model_form.md), against closed forms: a rigid load
//! hanging from a point on its surface, a cable with mass, an elastic cable.

mod common;

use nalgebra::{Matrix2, Vector3};
use uosl::contact::LoadShape;
use uosl::model::{CableProperties, Params, RigidLoad, State, Vector8};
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

#[test]
fn explore_compound_pendulum() {
    let mut p = common::paper_params();
    let a = 0.2;
    p.shapes.load = LoadShape::Box { size: [a, a, a] };
    let inertia = p.shapes.load.solid_inertia(p.load_mass);
    for l in [0.001, 0.3, 1.0] {
        p.cable_length = l;
        p.form.rigid_load = Some(RigidLoad {
            inertia,
            attachment: Vector3::new(0.0, 0.0, -0.5 * a),
        });
        let d = 0.5 * a;
        let ([slow, fast], shape) = link_and_body(p.load_mass, inertia.y, d, l, p.gravity);
        let compound = (p.load_mass * p.gravity * d / (inertia.y + p.load_mass * d * d)).sqrt();
        let eq = p.paper_model();
        let mut plant = RapierPlant::new(p.clone(), hanging(0.02), rope()).with_uav_held();
        let dt = 1e-3;
        let (mut t, mut x) = (vec![], vec![]);
        let hook = plant.state().uav_position() + p.suspension_point;
        for k in 0..20000 {
            plant.step(&PlantInput::default(), dt).unwrap();
            t.push((k + 1) as f64 * dt);
            x.push(plant.load_position().x - hook.x);
        }
        let c = crossings(&t, &x, 0.0);
        let period = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
        println!(
            "l {l}: slow {slow:.6} fast {fast:.4} shape {shape:.4} compound {compound:.6} simple {:.6}; rapier {:.6} ({} crossings)",
            (p.gravity / eq.cable_length).sqrt(),
            2.0 * std::f64::consts::PI / period,
            c.len()
        );
    }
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

#[test]
fn explore_chain() {
    let mut p = common::paper_params();
    let ratio = 1.0;
    p.form.cable = CableProperties {
        mass_per_length: ratio * p.load_mass / p.cable_length,
        ..Default::default()
    };
    let w = chain_frequencies(
        p.load_mass,
        p.form.cable.mass_per_length,
        p.cable_length,
        p.gravity,
        2,
    );
    println!(
        "continuous: {w:?}; massless {:.6}",
        (p.gravity / p.cable_length).sqrt()
    );
    for n in [1, 2, 4, 8, 16, 32] {
        let opts = RapierOptions {
            cable_segments: Some(n),
            ..rope()
        };
        let mut plant = RapierPlant::new(p.clone(), hanging(0.02), opts).with_uav_held();
        let dt = 1e-3;
        let (mut t, mut x) = (vec![], vec![]);
        let hook = plant.state().uav_position() + p.suspension_point;
        let start = std::time::Instant::now();
        for k in 0..20000 {
            plant.step(&PlantInput::default(), dt).unwrap();
            t.push((k + 1) as f64 * dt);
            x.push(plant.load_position().x - hook.x);
        }
        let el = start.elapsed().as_secs_f64() / 20000.0 * 1e6;
        let c = crossings(&t, &x, 0.0);
        let period = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
        let z = plant.load_position().z - hook.z;
        println!(
            "N {n}: rapier {:.6} ({} crossings) {el:.1} us/step; load depth {z:.6}",
            2.0 * std::f64::consts::PI / period,
            c.len()
        );
    }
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

#[test]
fn explore_bounce() {
    use uosl::plant::HybridPlant;
    let mut p = common::paper_params();
    p.suspension_point = Vector3::new(0.0, 0.0, 0.05);
    let k = 400.0;
    let mu_red = p.load_mass * p.uav_mass / (p.load_mass + p.uav_mass);
    for (held, zeta) in [(true, 0.0), (true, 0.05), (false, 0.0), (false, 0.05)] {
        let m = if held { p.load_mass } else { mu_red };
        let c = 2.0 * zeta * (k * m).sqrt();
        p.form.cable = CableProperties {
            mass_per_length: 0.0,
            stiffness: Some(k),
            damping: c,
        };
        let omega = (k / m).sqrt();
        let thrust = p.total_mass() * p.gravity / 4.0;
        let input = PlantInput {
            rotor_thrusts: [thrust; 4],
            external: uosl::model::ExternalWrench {
                load_force: Vector3::new(0.0, 0.0, 0.1),
                ..Default::default()
            },
        };
        let mut plants: Vec<Box<dyn Plant>> = vec![];
        let r = RapierPlant::new(p.clone(), hanging(0.0), rope());
        plants.push(Box::new(if held { r.with_uav_held() } else { r }));
        if !held {
            plants.push(Box::new(HybridPlant::new(p.clone(), hanging(0.0))));
        }
        for plant in plants.iter_mut() {
            let (mut t, mut x) = (vec![], vec![]);
            let dt = 1e-3;
            for i in 0..3000 {
                plant.step(&input, dt).unwrap();
                t.push((i + 1) as f64 * dt);
                x.push(plant.cable().unwrap().distance - p.cable_length);
            }
            let force = 0.1;
            let end = if held {
                (p.load_mass * p.gravity + force) / k
            } else {
                (p.load_mass * p.gravity + force * p.uav_mass / p.total_mass()) / k
            };
            let keep = 1000;
            let (t, x) = (&t[..keep], &x[..keep]);
            let (w, z) = frequency_and_damping(t, x, end);
            println!(
                "{} held {held} zeta {zeta}: omega {omega:.5} measured {w:.5} zeta {z:.5}",
                plant.name()
            );
        }
    }
}

#[test]
fn explore_balances() {
    let mut p = common::paper_params();
    p.shapes.load = LoadShape::Box {
        size: [0.1, 0.06, 0.08],
    };
    p.form.rigid_load = Some(RigidLoad {
        inertia: p.shapes.load.solid_inertia(p.load_mass),
        attachment: Vector3::new(0.02, 0.0, -0.04),
    });
    for (mu, k) in [
        (0.0, None),
        (0.05, None),
        (0.05, Some(800.0)),
        (0.0, Some(800.0)),
    ] {
        p.form.cable = CableProperties {
            mass_per_length: mu,
            stiffness: k,
            damping: 0.0,
        };
        let mut s = hanging(0.5);
        s.qdot[7] = 1.0;
        s.qdot[3] = 0.5;
        s.qdot[0] = 1.0;
        let opts = RapierOptions {
            cable_segments: if mu > 0.0 { Some(8) } else { None },
            ..rope()
        };
        let mut plant = RapierPlant::new(p.clone(), s, opts);
        let input = PlantInput::default();
        let p0 = plant.linear_momentum();
        let e0 = plant.energy_balance().energy;
        let mass = p.total_mass() + mu * p.cable_length;
        let dt = 1e-3;
        let mut worst: f64 = 0.0;
        for i in 0..1000 {
            plant.step(&input, dt).unwrap();
            let t = (i + 1) as f64 * dt;
            let dp = plant.linear_momentum() - p0 - Vector3::z() * (mass * p.gravity * t);
            worst = worst.max(dp.norm());
        }
        let e1 = plant.energy_balance().energy;
        println!(
            "mu {mu} k {k:?}: momentum error {worst:.3e}; energy {:.6} -> {:.6} ({:.3e})",
            e0.kinetic + e0.potential,
            e1.kinetic + e1.potential,
            (e1.kinetic + e1.potential - e0.kinetic - e0.potential) / e0.kinetic
        );
    }
}

#[test]
fn explore_convergence() {
    let mut p = common::paper_params();
    let s = hanging(0.35);
    let (_, input) = uosl::plant::trimmed_hover(&p, 5.0);
    let run = |p: &Params, n: Option<usize>| {
        let sub: usize = std::env::var("SUB")
            .map(|v| v.parse().unwrap())
            .unwrap_or(4);
        let pgs: usize = std::env::var("PGS")
            .map(|v| v.parse().unwrap())
            .unwrap_or(1);
        let mut plant = RapierPlant::new(
            p.clone(),
            s,
            RapierOptions {
                cable_segments: n,
                substeps: sub,
                pgs_iterations: pgs,
                ..rope()
            },
        );
        let mut out = vec![];
        for _ in 0..1000 {
            if plant.step(&input, 1e-3).is_err() {
                break;
            }
            out.push(plant.load_position());
        }
        out
    };
    let massless = run(&p, None);
    for ratio in [1e-1, 1e-2, 1e-3, 1e-4] {
        p.form.cable.mass_per_length = ratio * p.load_mass / p.cable_length;
        let m = run(&p, Some(8));
        let d = m
            .iter()
            .zip(&massless)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        println!("ratio {ratio:e}: max load position difference {d:.3e} m");
    }
}
