//! Several vehicles sharing one load (docs/team.md) against independent references:
//! * the N-vehicle model against its Lagrangian written from first principles and
//!   differentiated exactly with dual numbers (M = ∂²T/∂q̇², G = ∂V/∂q, C q̇ = Ṁ q̇ − ∂T/∂q,
//!   Q = ∂(power)/∂q̇), at random states of 1 to 5 vehicles;
//! * at N = 1, the paper's model in its own coordinates.

mod common;

use common::dual::*;

use nalgebra::{DMatrix, DVector, Vector3};
use num_dual::{Dual64, DualNum, HyperDual64};
use uosl::model::team::{self, TeamForces, TeamParams, TeamState, PER_VEHICLE};
use uosl::model::{self, ExternalWrench, Kinematics, Params, State, Vector8};
use uosl_controllers::Wrench;

/// A deterministic pseudo-random stream in [−1, 1).
fn stream(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// `n` vehicles of different masses, inertias, cables and hooks, and a load.
fn random_team(n: usize, seed: u64) -> TeamParams {
    let mut r = stream(seed ^ 0x5eed);
    let base = common::paper_params();
    let vehicles = (0..n)
        .map(|_| {
            let mut p = base.clone();
            p.uav_mass *= 1.0 + 0.3 * r();
            p.uav_inertia = p.uav_inertia.map(|i| i * (1.0 + 0.4 * r()));
            p.cable_length = 0.8 + 0.4 * r();
            p.suspension_point = Vector3::new(0.12 * r(), 0.1 * r(), 0.05 + 0.03 * r());
            p
        })
        .collect();
    TeamParams {
        vehicles,
        load_mass: 0.3 + 0.2 * r(),
        gravity: base.gravity,
    }
}

/// A random team state within the coordinates' domain (|θ|, |α| < 75°).
fn random_state(n: usize, seed: u64) -> TeamState {
    let mut r = stream(seed);
    let lim = 75f64.to_radians();
    let len = 3 + PER_VEHICLE * n;
    let q = DVector::from_fn(len, |i, _| if i < 3 { 5.0 * r() } else { lim * r() });
    let qdot = DVector::from_fn(len, |_, _| 2.0 * r());
    TeamState { q, qdot }
}

/// What acts on the team in the reference: per vehicle a force and a body torque, and a force
/// on the load.
fn random_forces(n: usize, seed: u64) -> TeamForces {
    let mut r = stream(seed ^ 0xf0);
    let mut v = || Vector3::new(r(), r(), r());
    TeamForces {
        uav_force: (0..n).map(|_| v() * 20.0).collect(),
        uav_torque: (0..n).map(|_| v() * 0.5).collect(),
        load_force: v() * 3.0,
    }
}

/// The team's kinetic energy, potential energy and the power of `forces`, from first
/// principles: each UAV at `ξ_p − R L − l n` (elementary rotations), its body rate by the
/// composition rule, its velocity as the time derivative of that position (the chain rule on
/// `q̇`, done by the caller's duals), nothing of the closed form.
fn energies<S: DualNum<Primitive = f64> + Copy>(
    p: &TeamParams,
    f: &TeamForces,
    q: &[S],
    qd: &[S],
) -> (S, S, S) {
    let z = c::<S>(0.0);
    let half = c::<S>(0.5);
    let xp = [q[0], q[1], q[2]];
    let vp = [qd[0], qd[1], qd[2]];
    let dot = |a: &V3<S>, b: &V3<S>| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let mut t = half * c::<S>(p.load_mass) * dot(&vp, &vp);
    let mut v = -c::<S>(p.load_mass * p.gravity) * xp[2];
    let lift3 = |x: &Vector3<f64>| [c::<S>(x.x), c::<S>(x.y), c::<S>(x.z)];
    let mut power = dot(&lift3(&f.load_force), &vp);
    for (i, veh) in p.vehicles.iter().enumerate() {
        let o = 3 + PER_VEHICLE * i;
        let (phi, theta, psi, alpha, beta) = (q[o], q[o + 1], q[o + 2], q[o + 3], q[o + 4]);
        let r = mm(&rz(psi), &mm(&ry(theta), &rx(phi)));
        let w1 = [qd[o], z, z];
        let w2 = mv(&tr(&rx(phi)), &[z, qd[o + 1], z]);
        let w3 = mv(&tr(&mm(&ry(theta), &rx(phi))), &[z, z, qd[o + 2]]);
        let w = add(&add(&w1, &w2), &w3);
        let lv = lift3(&veh.suspension_point);
        let e3 = [z, z, c(1.0)];
        let n = mv(&mm(&ry(beta), &rx(alpha)), &e3);
        let dn_da = mv(&mm(&ry(beta), &drx(alpha)), &e3);
        let dn_db = mv(&mm(&dry(beta), &rx(alpha)), &e3);
        let lc = c::<S>(veh.cable_length);
        let minus = c::<S>(-1.0);
        // ξ_i = ξ_p − R L − l n, ξ̇_i = ξ̇_p − R (ω × L) − l ṅ.
        let xi = add(&xp, &scale(&add(&mv(&r, &lv), &scale(&n, lc)), minus));
        let n_dot = add(&scale(&dn_da, qd[o + 3]), &scale(&dn_db, qd[o + 4]));
        let vi = add(
            &vp,
            &scale(&add(&mv(&r, &cross(&w, &lv)), &scale(&n_dot, lc)), minus),
        );
        let m = c::<S>(veh.uav_mass);
        let ii = veh.uav_inertia;
        t += half * m * dot(&vi, &vi)
            + half * (w[0] * w[0] * ii.x + w[1] * w[1] * ii.y + w[2] * w[2] * ii.z);
        v -= m * c::<S>(veh.gravity) * xi[2];
        power += dot(&lift3(&f.uav_force[i]), &vi) + dot(&lift3(&f.uav_torque[i]), &w);
    }
    (t, v, power)
}

fn lift<S: DualNum<Primitive = f64> + Copy>(x: &DVector<f64>) -> Vec<S> {
    x.iter().map(|&v| S::from(v)).collect()
}

/// `M`, and `q̈ = M⁻¹ (Q − C q̇ − G)` of the reference derivation.
fn reference(p: &TeamParams, s: &TeamState, f: &TeamForces) -> (DMatrix<f64>, DVector<f64>) {
    let n = s.q.len();
    let mut m = DMatrix::zeros(n, n);
    for j in 0..n {
        for k in j..n {
            let mut qdh: Vec<HyperDual64> = lift(&s.qdot);
            qdh[j].eps1 = 1.0;
            qdh[k].eps2 += 1.0;
            let (t, _, _) = energies(p, f, &lift(&s.q), &qdh);
            m[(j, k)] = t.eps1eps2;
            m[(k, j)] = t.eps1eps2;
        }
    }
    let mut rhs = DVector::zeros(n);
    for j in 0..n {
        // −∂V/∂q_j + ∂T/∂q_j
        let mut qq: Vec<Dual64> = lift(&s.q);
        qq[j].eps = 1.0;
        let (t, v, _) = energies(p, f, &qq, &lift(&s.qdot));
        rhs[j] += t.eps - v.eps;
        // Q_j = ∂(power)/∂q̇_j (the power is linear in q̇)
        let mut qdd: Vec<Dual64> = lift(&s.qdot);
        qdd[j].eps = 1.0;
        let (_, _, power) = energies(p, f, &lift(&s.q), &qdd);
        rhs[j] += power.eps;
        // −(Ṁ q̇)_j = −∂²/∂s∂t T(q + s q̇, q̇ + t e_j)
        let mut qh: Vec<HyperDual64> = lift(&s.q);
        for (i, x) in qh.iter_mut().enumerate() {
            x.eps1 = s.qdot[i];
        }
        let mut qdh: Vec<HyperDual64> = lift(&s.qdot);
        qdh[j].eps2 = 1.0;
        let (t, _, _) = energies(p, f, &qh, &qdh);
        rhs[j] -= t.eps1eps2;
    }
    let qddot = m
        .clone()
        .cholesky()
        .expect("M is positive definite")
        .solve(&rhs);
    (m, qddot)
}

#[test]
fn the_team_model_matches_its_lagrangian_differentiated_exactly() {
    // Both sides are exact to round-off. M's entries are sums of O(1) products: 1e-12 of
    // its norm. q̈ goes through a solve with M, whose condition number here reaches ~1e3
    // (light cables' swing rows against heavy vehicles): 1e-11 of q̈'s norm (measured: M
    // 1.2e-16, q̈ 4.8e-14).
    let mut worst = (0.0f64, 0.0f64);
    for n in 1..=5 {
        for seed in 0..20 {
            let p = random_team(n, seed + 100 * n as u64);
            let s = random_state(n, seed);
            let f = random_forces(n, seed);
            let (m_ref, qdd_ref) = reference(&p, &s, &f);
            let members = team::members(&p, &s);
            let m = team::mass_matrix(&p, &members);
            let em = (&m - &m_ref).amax() / m_ref.norm();
            assert!(em < 1e-12, "M, N = {n}, seed {seed}: {em:e}");
            let got = team::accelerations(&p, &s, &f).expect("in the domain");
            let eq = (&got.qddot - &qdd_ref).amax() / qdd_ref.norm();
            assert!(eq < 1e-11, "q̈, N = {n}, seed {seed}: {eq:e}");
            worst = (worst.0.max(em), worst.1.max(eq));
        }
    }
    eprintln!(
        "worst relative errors: M {:.1e}, q̈ {:.1e}",
        worst.0, worst.1
    );
}

#[test]
fn each_cable_force_balances_its_uav_computed_independently() {
    // The cable forces from the UAVs' accelerations, taken here as the time derivative of the
    // first-principles velocity along (q̇, q̈) by duals: F_t,i = f_i + m_i g e3 − m_i ξ̈_i; and
    // their sum moves the load. Tolerance as for q̈ (the same solve), scaled by the weight.
    for n in 1..=4 {
        for seed in 0..10 {
            let p = random_team(n, seed + 7);
            let s = random_state(n, seed + 3);
            let f = random_forces(n, seed + 5);
            let a = team::accelerations(&p, &s, &f).expect("in the domain");
            let members = team::members(&p, &s);
            let weight = p.total_mass() * p.gravity;
            for (i, veh) in p.vehicles.iter().enumerate() {
                // ξ̈_i = d/dε ξ̇_i(q + ε q̇, q̇ + ε q̈) with ξ̇_i = ξ̇_p − (ξ̇_p − ξ̇_i).
                let qe: Vec<Dual64> = (0..s.q.len())
                    .map(|j| Dual64::new(s.q[j], s.qdot[j]))
                    .collect();
                let qde: Vec<Dual64> = (0..s.q.len())
                    .map(|j| Dual64::new(s.qdot[j], a.qddot[j]))
                    .collect();
                let accel: Vector3<f64> = Vector3::from_fn(|axis, _| {
                    // The UAV's velocity component `axis` is the power of a unit force on it.
                    let mut unit = TeamForces {
                        uav_force: vec![Vector3::zeros(); n],
                        uav_torque: vec![Vector3::zeros(); n],
                        load_force: Vector3::zeros(),
                    };
                    unit.uav_force[i][axis] = 1.0;
                    energies(&p, &unit, &qe, &qde).2.eps
                });
                let want = f.uav_force[i] + Vector3::z() * (veh.uav_mass * p.gravity)
                    - accel * veh.uav_mass;
                let err = (a.tensions[i] - want).amax() / weight;
                assert!(err < 1e-9, "cable {i}, N = {n}, seed {seed}: {err:e}");
                // The member's CoM state is the first-principles one.
                let mut unit_pos = Vec::new();
                for axis in 0..3 {
                    let mut zero = TeamForces {
                        uav_force: vec![Vector3::zeros(); n],
                        uav_torque: vec![Vector3::zeros(); n],
                        load_force: Vector3::zeros(),
                    };
                    zero.uav_force[i][axis] = 1.0;
                    unit_pos.push(energies(&p, &zero, &lift::<f64>(&s.q), &lift(&s.qdot)).2);
                }
                let v = Vector3::from_column_slice(&unit_pos);
                assert!((v - members[i].state.uav_velocity()).amax() < 1e-12);
            }
            let sum: Vector3<f64> = a.tensions.iter().sum();
            let load = a.qddot.fixed_rows::<3>(0) * p.load_mass
                - Vector3::z() * (p.load_mass * p.gravity)
                - f.load_force;
            assert!((sum - load).amax() / weight < 1e-12);
        }
    }
}

#[test]
fn a_team_of_one_is_the_paper_model() {
    // The same system in two sets of coordinates (UAV position against load position): η̈, σ̈,
    // the load's acceleration and the cable force agree to round-off, 1e-11 relative.
    for seed in 0..200 {
        let mut r = stream(seed);
        let mut p: Params = common::paper_params();
        p.suspension_point = Vector3::new(0.12 * r(), 0.1 * r(), 0.05 * r());
        p.cable_length = 1.0 + 0.5 * r();
        let lim = 75f64.to_radians();
        let q = Vector8::from_fn(|i, _| if i < 3 { 5.0 * r() } else { lim * r() });
        let qd = Vector8::from_fn(|_, _| 2.0 * r());
        let state = State::new(q, qd);
        let thrusts = [4.0 + r(), 4.0 + r(), 4.0 + r(), 4.0 + r()];
        let ext = ExternalWrench {
            uav_force: Vector3::new(r(), r(), r()),
            uav_torque: Vector3::new(r(), r(), r()) * 0.1,
            load_force: Vector3::new(r(), r(), r()),
        };
        let k = Kinematics::new(&p, &state);
        let wrench: Wrench = p.mixer().wrench(&thrusts);
        let qg = model::generalized_force(&p, &k, &wrench, &ext);
        let qdd = model::forward_dynamics(&p, &k, &state, &qg).unwrap();
        let tension = model::tension(&p, &k, &qdd, &ext);

        let tp = TeamParams {
            vehicles: vec![p.clone()],
            load_mass: p.load_mass,
            gravity: p.gravity,
        };
        let ts = TeamState::new(k.load_position, k.load_velocity, &[state]);
        let forces = TeamForces {
            uav_force: vec![k.rotation.column(2) * wrench.collective + ext.uav_force],
            uav_torque: vec![wrench.torque + ext.uav_torque],
            load_force: ext.load_force,
        };
        let a = team::accelerations(&tp, &ts, &forces).unwrap();
        let member = &team::members(&tp, &ts)[0];
        let scale = qdd.norm();
        for j in 0..5 {
            let e = (a.qddot[3 + j] - qdd[3 + j]).abs() / scale;
            assert!(e < 1e-11, "seed {seed}, coordinate {}: {e:e}", 3 + j);
        }
        let load_accel = {
            let mut jp = nalgebra::SMatrix::<f64, 3, 8>::zeros();
            jp.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
            jp.fixed_view_mut::<3, 3>(0, 3).copy_from(&k.hook_jacobian);
            jp.fixed_view_mut::<3, 2>(0, 6)
                .copy_from(&(k.swing_jacobian * p.cable_length));
            jp * qdd + k.load_accel_bias
        };
        let e = (a.qddot.fixed_rows::<3>(0) - load_accel).amax() / load_accel.norm().max(1.0);
        assert!(e < 1e-11, "seed {seed}, load acceleration: {e:e}");
        let e = (a.tensions[0] - tension).amax() / tension.norm().max(1.0);
        assert!(e < 1e-11, "seed {seed}, tension: {e:e}");
        let e = (member.state.q - state.q).amax() + (member.state.qdot - state.qdot).amax();
        assert!(e < 1e-12, "seed {seed}, state: {e:e}");
    }
}

use uosl::plant::{RapierOptions, RapierTeamPlant, TeamAnalyticPlant, TeamInput, TeamPlant};

/// `n` bundled vehicles around a load at 10 m, cables `tilt_deg` from the vertical at evenly
/// spaced azimuths, each hook offset differently: the team, its hover and its trim thrusts.
fn formation(n: usize, tilt_deg: f64) -> (TeamParams, TeamState, Vec<[f64; 4]>) {
    let base = common::paper_params();
    let vehicles = (0..n)
        .map(|i| {
            let mut v = base.clone();
            let a = i as f64 * 2.0 * std::f64::consts::PI / n as f64;
            v.suspension_point = Vector3::new(0.1 * a.cos(), 0.06 * a.sin(), 0.04);
            v
        })
        .collect();
    let p = TeamParams {
        vehicles,
        load_mass: 0.4 * n as f64,
        gravity: base.gravity,
    };
    let tilt = tilt_deg.to_radians();
    let dirs: Vec<Vector3<f64>> = (0..n)
        .map(|i| {
            let a = i as f64 * 2.0 * std::f64::consts::PI / n as f64;
            // Hook to load: inward and down.
            Vector3::new(-tilt.sin() * a.cos(), -tilt.sin() * a.sin(), tilt.cos())
        })
        .collect();
    let yaws = vec![0.0; n];
    let (s, thrusts) =
        team::hover(&p, Vector3::new(0.0, 0.0, -10.0), &dirs, &yaws).expect("an equilibrium");
    (p, s, thrusts)
}

fn fly(plant: &mut dyn TeamPlant, input: &TeamInput, dt: f64, t: f64) -> Vec<Vector3<f64>> {
    let steps = (t / dt).round() as usize;
    let mut path = vec![plant.load_position()];
    for _ in 0..steps {
        plant.step(input, dt).expect("in the domain");
        path.push(plant.load_position());
    }
    path
}

fn input_of(thrusts: &[[f64; 4]]) -> TeamInput {
    TeamInput {
        rotor_thrusts: thrusts.to_vec(),
        ..TeamInput::zero(thrusts.len())
    }
}

#[test]
fn the_team_hover_holds_on_both_plants() {
    // An equilibrium of the model: the analytic plant stays to round-off (1e-9 m). rapier's
    // ropes and bodies, built independently, move 7e-8 m in the first step (its constraint
    // solver's residual), and the tilted hover is unstable (it doubles every ~0.2 s), so over
    // 0.4 s: within 1e-6 m.
    for n in [2, 3, 4] {
        let (p, s, thrusts) = formation(n, 30.0);
        let input = input_of(&thrusts);
        let mut analytic = TeamAnalyticPlant::new(p.clone(), s.clone());
        let a = fly(&mut analytic, &input, 1e-3, 0.4);
        let mut rapier = RapierTeamPlant::new(p.clone(), &s, RapierOptions::default());
        let r = fly(&mut rapier, &input, 1e-3, 0.4);
        let da = (a.last().unwrap() - a[0]).norm();
        let dr = (r.last().unwrap() - r[0]).norm();
        eprintln!("N = {n}: analytic drift {da:.1e} m, rapier {dr:.1e} m");
        assert!(da < 1e-9, "N = {n}: analytic drift {da:e}");
        assert!(dr < 1e-6, "N = {n}: rapier drift {dr:e}");
        for (t, want) in rapier
            .cable_tensions()
            .iter()
            .zip(analytic.cable_tensions())
        {
            assert!((t - want).norm() < 1e-6 * p.total_mass() * p.gravity);
        }
    }
}

#[test]
fn rapier_and_the_analytic_team_converge_together() {
    // Out of trim (one vehicle 1 % stronger, another 0.5 % weaker), 1 s of open-loop flight:
    // the plants' load paths differ by rapier's first-order step error, which halves with the
    // step.
    for n in [2, 3] {
        let (p, s, mut thrusts) = formation(n, 25.0);
        thrusts[0] = thrusts[0].map(|f| f * 1.01);
        thrusts[1] = thrusts[1].map(|f| f * 0.995);
        let input = input_of(&thrusts);
        let mut gaps = Vec::new();
        for dt in [2e-3, 1e-3, 5e-4] {
            let mut analytic = TeamAnalyticPlant::new(p.clone(), s.clone());
            let a = fly(&mut analytic, &input, dt, 1.0);
            let mut rapier = RapierTeamPlant::new(p.clone(), &s, RapierOptions::default());
            let r = fly(&mut rapier, &input, dt, 1.0);
            let gap = a
                .iter()
                .zip(&r)
                .map(|(x, y)| (x - y).norm())
                .fold(0.0, f64::max);
            let moved = (a.last().unwrap() - a[0]).norm();
            eprintln!("N = {n}, dt = {dt}: largest gap {gap:.2e} m (the load moved {moved:.2} m)");
            gaps.push(gap);
        }
        assert!(gaps[2] < 2e-3, "N = {n}: {gaps:?}");
        for w in gaps.windows(2) {
            let ratio = w[0] / w[1];
            assert!((1.6..4.5).contains(&ratio), "N = {n}: gaps {gaps:?}");
        }
    }
}

#[test]
fn the_analytic_team_conserves_energy_less_the_inputs_work() {
    // E(t) − E(0) = W(t) for any input. Out of trim the team tumbles within 1.5 s (40° of
    // roll, a turn in yaw), so the balance's error is RK4's own: it falls as h⁴ (measured
    // 4.1e-4, 2.8e-5, 1.8e-6 J of 11.9 J at 2, 1, 0.5 ms), at least 12× a halving here.
    let (p, s, mut thrusts) = formation(3, 35.0);
    thrusts[2] = thrusts[2].map(|f| f * 1.01);
    let mut input = input_of(&thrusts);
    input.load_force = Vector3::new(0.3, -0.2, 0.0);
    input.uav_torque[1] = Vector3::new(0.001, 0.0, -0.002);
    let mut errors = Vec::new();
    for dt in [2e-3, 1e-3, 5e-4] {
        let mut plant = TeamAnalyticPlant::new(p.clone(), s.clone());
        let (e0, _) = plant.energy();
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for _ in 0..(1.5f64 / dt).round() as usize {
            plant.step(&input, dt).unwrap();
            let (e, w) = plant.energy();
            worst = worst.max((e.total() - e0.total() - w).abs());
            scale = scale.max(w.abs());
        }
        eprintln!("dt = {dt}: energy balance off by {worst:.2e} J of {scale:.2} J of work");
        errors.push(worst / scale);
    }
    assert!(errors[2] < 1e-6, "{errors:?}");
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 12.0, "{errors:?}");
    }
}

use uosl::assemble::{self, RunOptions};
use uosl::config::Scenario;
use uosl::plant::PlantKind;

fn bundled(name: &str) -> Scenario {
    Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(name)).expect("valid")
}

/// The load's path of a team run, sampled on its grid.
fn team_path(sc: &Scenario, plant: PlantKind) -> Vec<Vector3<f64>> {
    let o = RunOptions {
        plant,
        ..RunOptions::of(sc)
    };
    let mut run = assemble::team_run(sc, &o).expect("assembles");
    let mut path = Vec::new();
    run.run(
        &mut |s| {
            path.push(s.load_position);
            Ok(())
        },
        &mut |_, _| {},
    )
    .expect("flies");
    path
}

#[test]
fn the_plants_agree_on_a_cooperative_flight() {
    // Two vehicles, offset hooks, a 13 s path with a turn under the cooperative law: rapier's
    // bodies and ropes against the analytic team model in closed loop. The open-loop test
    // above bounds their gap by rapier's first-order step error (7e-5 m per second of flight at
    // 1 ms); under feedback it stays there: 1 mm over the run (measured 0.04 mm).
    let sc = bundled("assets/scenarios/team_line.toml");
    let r = team_path(&sc, PlantKind::Rapier);
    let a = team_path(&sc, PlantKind::Analytic);
    let gap = r
        .iter()
        .zip(&a)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    let travelled = (r.last().unwrap() - r[0]).norm();
    eprintln!("largest gap {gap:.2e} m over {travelled:.2} m of travel");
    assert!(travelled > 5.0, "the load flew its path: {travelled}");
    assert!(gap < 1e-3, "{gap:e}");
}

#[test]
fn bad_team_files_are_named_errors() {
    let base = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/team_line.toml"),
    )
    .unwrap();
    let scenarios = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let cases: Vec<(String, &str, &str)> = vec![
        (base.replace("[team]", "[teem]"), "teem", "unknown"),
        (
            base.replace("tilt_deg = 30.0\nsuspension_point = [0.1", "tilt_deg = 80.0\nsuspension_point = [0.1"),
            "vehicles[1].tilt_deg",
            "outside",
        ),
        (
            base.replace("bearing_deg = 180.0", "bearing_deg = 90.0"),
            "vehicles",
            "cannot hold the load still",
        ),
        (
            base.replace("load_mass = 0.5", "load_mass = -1.0"),
            "team.load_mass",
            "",
        ),
        (
            format!("{base}\n[initial]\nposition = [0.0, 0.0, -5.0]\n"),
            "initial",
            "hover",
        ),
        (
            format!("{base}\n[sensors]\nattitude_noise_deg = 1.0\n"),
            "sensors",
            "not modelled for a team",
        ),
        (
            base.replace("controller = \"cooperative\"", "controller = \"cooperative\"\n[team.gains]\nk_q = -1.0"),
            "team.gains.k_q",
            "",
        ),
        (
            base.replace("[[vehicles]]\nbearing_deg = 180.0", "[vehicles.rotor_fault]\nrotor = 5\nstart_s = 1.0\nefficiency = 0.5\n\n[[vehicles]]\nbearing_deg = 180.0"),
            "vehicles[0].rotor_fault.rotor",
            "not a rotor",
        ),
        (
            base.replace("controller = \"cooperative\"", "controller = \"decentralised\""),
            "",
            "",
        ),
    ];
    for (i, (text, field, reason)) in cases.iter().enumerate() {
        let file = scenarios.join(format!(".team-bad-{}-{i}.toml", std::process::id()));
        std::fs::write(&file, text).unwrap();
        let got = Scenario::load(&file);
        let _ = std::fs::remove_file(&file);
        if field.is_empty() {
            got.expect("a valid decentralised team");
            continue;
        }
        let e = got.expect_err(field).to_string();
        assert!(e.contains(field) && e.contains(reason), "case {i}: {e}");
    }
    // Too many vehicles, and a geometric member of a decentralised team.
    let extra = "[[vehicles]]\nbearing_deg = 90.0\ntilt_deg = 0.0\n\n".repeat(7);
    let nine = base.replace("[plant]", &format!("{extra}[plant]"));
    let file = scenarios.join(format!(".team-nine-{}.toml", std::process::id()));
    std::fs::write(&file, nine).unwrap();
    let e = Scenario::load(&file).expect_err("nine").to_string();
    let _ = std::fs::remove_file(&file);
    assert!(e.contains("vehicles") && e.contains("1 to 8"), "{e}");
    let geo = base
        .replace(
            "controller = \"cooperative\"",
            "controller = \"decentralised\"",
        )
        .replace("rate_hz = 500.0", "rate_hz = 500.0\nkind = \"geometric\"");
    let file = scenarios.join(format!(".team-geo-{}.toml", std::process::id()));
    std::fs::write(&file, geo).unwrap();
    let sc = Scenario::load(&file).expect("reads");
    let _ = std::fs::remove_file(&file);
    let e = assemble::team_run(&sc, &RunOptions::of(&sc))
        .err()
        .expect("geometric")
        .to_string();
    assert!(
        e.contains("vehicles[0].controller") && e.contains("cooperative"),
        "{e}"
    );
    // And the one-vehicle commands refuse a team rather than fly its first vehicle.
    let e = assemble::run(&sc, &RunOptions::of(&sc))
        .err()
        .expect("one vehicle")
        .to_string();
    assert!(e.contains("vehicles"), "{e}");
}

#[test]
fn a_team_of_one_flies_bit_for_bit_as_one_vehicle() {
    // The same vehicle, load, rope, hover and controller written both ways: a [[vehicles]]
    // entry of one, decentralised, and today's one-vehicle format. A team of one is today's
    // plant (docs/team.md 3.3), so every state of every sample is the same bits.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let p = common::paper_params();
    let l = p.suspension_point;
    let load = Vector3::new(0.0, 0.0, -10.0);
    let uav = load - (l + Vector3::z() * p.cable_length);
    let common_part = "vehicle = \"../vehicles/paper_quad.toml\"\nduration = 3.0\n\n[plant]\nkind = \"rapier\"\ndt = 0.001\n\n[plant.rapier]\ncable = \"rope\"\n\n[controller]\nkind = \"proposed\"\n\n[[reference]]\nt_start = 0.0\nload_velocity = [0.5, 0.0, 0.0]\n";
    let one = format!(
        "name = \"one\"\n{common_part}\n[initial]\nposition = [{}, {}, {}]\n",
        uav.x, uav.y, uav.z
    );
    let team = format!(
        "name = \"team_of_one\"\n{common_part}\n[team]\nload_mass = {}\nload_position = [0.0, 0.0, -10.0]\ncontroller = \"decentralised\"\n\n[[vehicles]]\n",
        p.load_mass
    );
    let pid = std::process::id();
    let (f1, f2) = (
        dir.join(format!(".one-{pid}.toml")),
        dir.join(format!(".team-of-one-{pid}.toml")),
    );
    std::fs::write(&f1, one).unwrap();
    std::fs::write(&f2, team).unwrap();
    let (s1, s2) = (Scenario::load(&f1), Scenario::load(&f2));
    let _ = (std::fs::remove_file(&f1), std::fs::remove_file(&f2));
    let (s1, s2) = (s1.expect("one vehicle"), s2.expect("a team of one"));
    for plant in [PlantKind::Rapier, PlantKind::Analytic] {
        let o = RunOptions {
            plant,
            ..RunOptions::of(&s1)
        };
        let mut run = assemble::run(&s1, &o).expect("assembles");
        let mut traj = uosl::record::Trajectory::default();
        run.run(&mut traj, &mut |_, _| {}).expect("flies");
        let o = RunOptions {
            plant,
            ..RunOptions::of(&s2)
        };
        let mut team_run = assemble::team_run(&s2, &o).expect("assembles");
        let mut states = Vec::new();
        team_run
            .run(
                &mut |s| {
                    states.push((s.states[0], s.load_position));
                    Ok(())
                },
                &mut |_, _| {},
            )
            .expect("flies");
        let grid: Vec<_> = traj.samples.iter().filter(|s| s.on_grid).collect();
        assert_eq!(grid.len(), states.len());
        for (a, (b, load)) in grid.iter().zip(&states) {
            assert_eq!(a.state, *b, "{} at t = {}", plant.name(), a.time);
            assert_eq!(a.load_position, *load);
        }
        let moved = (grid.last().unwrap().load_position - grid[0].load_position).norm();
        assert!(moved > 1.0, "it flew: {moved}");
    }
}

/// Two vehicles held still on vertical ropes of `l` from the ends of a 0.6 m bar (`mass` kg,
/// `inertia`), started moving at `velocity` and `spin`; its yaw and x position over `t` s.
fn bifilar(
    l: f64,
    mass: f64,
    inertia: Vector3<f64>,
    velocity: Vector3<f64>,
    spin: Vector3<f64>,
    t: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    use uosl::model::team::{hover_states, SharedRigidLoad};
    let base = common::paper_params();
    let vehicles: Vec<Params> = (0..2)
        .map(|_| {
            let mut v = base.clone();
            v.cable_length = l;
            v
        })
        .collect();
    let p = TeamParams {
        vehicles,
        load_mass: mass,
        gravity: base.gravity,
    };
    let rigid = SharedRigidLoad {
        inertia,
        attachments: vec![
            Vector3::new(0.3, 0.0, -0.03),
            Vector3::new(-0.3, 0.0, -0.03),
        ],
    };
    let load = Vector3::new(0.0, 0.0, -10.0);
    let down = vec![Vector3::z(); 2];
    let (states, _) =
        hover_states(&p, load, &down, Some(&rigid.attachments), &[0.0, 0.0]).expect("a hover");
    let mut plant =
        RapierTeamPlant::with_rigid_load(p, load, &rigid, &states, RapierOptions::default())
            .with_uavs_held()
            .with_load_motion(velocity, spin);
    let input = TeamInput::zero(2);
    let dt = 1e-3;
    let (mut times, mut yaw, mut x) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..(t / dt).round() as usize {
        plant.step(&input, dt).expect("in the domain");
        times.push((k + 1) as f64 * dt);
        yaw.push(plant.load_attitude().expect("a rigid load").z);
        x.push(plant.load_position().x);
    }
    (times, yaw, x)
}

/// The mean period of `x`'s oscillation about 0 from its upward zero crossings [s].
fn period(t: &[f64], x: &[f64]) -> f64 {
    let ups: Vec<f64> = (1..x.len())
        .filter(|&i| x[i - 1] < 0.0 && x[i] >= 0.0)
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * (-x[i - 1]) / (x[i] - x[i - 1]))
        .collect();
    (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64
}

#[test]
fn a_rigid_shared_load_swings_as_a_bifilar_pendulum() {
    // Two ropes of l from the ends of a bar (attachments 2a = 0.6 m apart), their tops held.
    // Closed forms: its twist about the vertical, Ω² = m g a² / (I_zz l) (each rope carries
    // m g / 2 and leans by a θ / l); its swing along the bar, where the ropes stay parallel and
    // the bar only translates, Ω² = g / l whatever its inertia. At these amplitudes (0.01 rad
    // of twist, 0.025 rad of swing) a pendulum's own amplitude correction, θ²/16, is 6e-6 and
    // 3.9e-5: measured 1.1e-5 and 6.8e-6 (twist, 1× and 3× the inertia) and 3.9e-5 (swing), so
    // 1e-4 is the tolerance, a tenth of what a 10 % error in the inertia would show.
    let g = common::paper_params().gravity;
    let (l, m, a) = (1.0, 0.5, 0.3);
    let bar = Vector3::new(
        0.06f64.powi(2) * 2.0,
        0.6f64.powi(2) + 0.06f64.powi(2),
        0.6f64.powi(2) + 0.06f64.powi(2),
    ) * (m / 12.0);
    for factor in [1.0, 3.0] {
        let inertia = bar * factor;
        let omega = (m * g * a * a / (inertia.z * l)).sqrt();
        let (t, yaw, _) = bifilar(
            l,
            m,
            inertia,
            Vector3::zeros(),
            Vector3::z() * 0.01 * omega,
            12.0,
        );
        let got = 2.0 * std::f64::consts::PI / period(&t, &yaw);
        let e = (got / omega - 1.0).abs();
        eprintln!(
            "twist, {factor}× the bar's inertia: {got:.5} rad/s against {omega:.5} ({e:.2e})"
        );
        assert!(e < 1e-4, "{e:e}");
    }
    let omega = (g / l).sqrt();
    let (t, _, x) = bifilar(
        l,
        m,
        bar * 2.0,
        Vector3::x() * 0.025 * omega,
        Vector3::zeros(),
        12.0,
    );
    let got = 2.0 * std::f64::consts::PI / period(&t, &x);
    let e = (got / omega - 1.0).abs();
    eprintln!("swing along the bar: {got:.5} rad/s against {omega:.5} ({e:.2e})");
    assert!(e < 1e-4, "{e:e}");
}

#[test]
fn a_rigid_shared_load_is_checked_field_by_field_and_flies_on_rapier() {
    let base = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/team_line.toml"),
    )
    .unwrap();
    // A 0.8 m bar, each cable tied at an end of its top; the cables lean 30° in along the bar.
    let bar = base
        .replace(
            "controller = \"cooperative\"",
            "controller = \"cooperative\"\nload_shape = { kind = \"box\", size = [0.8, 0.06, 0.06] }",
        )
        .replace(
            "suspension_point = [0.0, 0.0, 0.05]",
            "suspension_point = [0.0, 0.0, 0.05]\nattachment = [0.4, 0.0, -0.03]",
        )
        .replace(
            "suspension_point = [0.1, 0.0, 0.05]",
            "suspension_point = [0.1, 0.0, 0.05]\nattachment = [-0.4, 0.0, -0.03]",
        )
        .replace("duration = 16.0", "duration = 4.0");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let load = |text: &str, tag: &str| {
        let file = dir.join(format!(".team-rigid-{tag}-{}.toml", std::process::id()));
        std::fs::write(&file, text).unwrap();
        let r = Scenario::load(&file);
        let _ = std::fs::remove_file(&file);
        r
    };
    let sc = load(&bar, "ok").expect("a rigid shared load");
    let (shape, rigid) = sc.team.as_ref().unwrap().rigid_load.clone().expect("rigid");
    assert!(matches!(shape, uosl::contact::LoadShape::Box { .. }));
    assert!((rigid.inertia.z - 0.5 * (0.64 + 0.0036) / 12.0).abs() < 1e-12);
    // It flies its path on rapier, the bar staying level within a few degrees.
    let o = RunOptions::of(&sc);
    let mut run = assemble::team_run(&sc, &o).expect("assembles");
    let mut worst_tilt = 0.0f64;
    let mut last = Vector3::zeros();
    run.run(
        &mut |s| {
            let a = s.load_attitude.expect("a rigid load");
            worst_tilt = worst_tilt.max(a.x.abs().max(a.y.abs()));
            last = s.load_position;
            Ok(())
        },
        &mut |_, _| {},
    )
    .expect("flies");
    eprintln!(
        "the bar tilted at most {:.2}°, ended at {last:?}",
        worst_tilt.to_degrees()
    );
    assert!(
        worst_tilt.to_degrees() < 10.0 && last.y > 0.5,
        "{worst_tilt} {last:?}"
    );
    // The analytic team carries a point load: a named error, not a silent point.
    let o = RunOptions {
        plant: PlantKind::Analytic,
        ..RunOptions::of(&sc)
    };
    let e = assemble::team_run(&sc, &o)
        .err()
        .expect("analytic")
        .to_string();
    assert!(
        e.contains("team.load_shape") && e.contains("point load"),
        "{e}"
    );
    let cases = [
        (
            bar.replace(
                "attachment = [0.4, 0.0, -0.03]",
                "attachment = [0.4, 0.0, -0.2]",
            ),
            "vehicles[0].attachment",
            "outside the load's surface",
        ),
        (
            bar.replace("attachment = [-0.4, 0.0, -0.03]\n", ""),
            "vehicles[1].attachment",
            "needs each cable's attachment",
        ),
        (
            base.replace(
                "suspension_point = [0.0, 0.0, 0.05]",
                "suspension_point = [0.0, 0.0, 0.05]\nattachment = [0.4, 0.0, -0.03]",
            ),
            "vehicles[0].attachment",
            "load_shape",
        ),
        (
            bar.replace(
                "attachment = [0.4, 0.0, -0.03]",
                "attachment = [0.4, 0.03, 0.0]",
            ),
            "vehicles",
            "moments",
        ),
    ];
    for (i, (text, field, reason)) in cases.iter().enumerate() {
        let e = load(text, &i.to_string()).expect_err(field).to_string();
        assert!(e.contains(field) && e.contains(reason), "case {i}: {e}");
    }
}
