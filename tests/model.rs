//! The analytic model against independent references:
//! * an independent derivation: T and V written from first principles (elementary rotations,
//!   the composition rule for body rates, no closed form of the sheet), differentiated exactly
//!   with dual numbers, so M = ∂²T/∂q̇², G = ∂V/∂q and C q̇ = Ṁ q̇ − ∂T/∂q to round-off;
//! * the docs/controller.md 7 vectors (tolerance 1e-6 absolute: the sheet rounds to 7 digits);
//! * structure: M symmetric positive definite, Ṁ − 2C skew-symmetric.

mod common;

use common::dual::*;

use nalgebra::{Matrix3, Vector3};
use num_dual::{Dual64, DualNum, HyperDual64};
use uosl::model::{self, dynamics::Matrix8, Kinematics, Params, State, Vector8};

/// Kinetic and potential energy from first principles.
fn energies<S: DualNum<Primitive = f64> + Copy>(p: &Params, q: &[S; 8], qd: &[S; 8]) -> (S, S) {
    let (phi, theta, psi, alpha, beta) = (q[3], q[4], q[5], q[6], q[7]);
    let r = mm(&rz(psi), &mm(&ry(theta), &rx(phi)));
    // Body rate by composition: ω = φ̇ e1 + Rx(φ)ᵀ θ̇ e2 + Rx(φ)ᵀ Ry(θ)ᵀ ψ̇ e3.
    let z = c::<S>(0.0);
    let w1 = [qd[3], z, z];
    let w2 = mv(&tr(&rx(phi)), &[z, qd[4], z]);
    let w3 = mv(&tr(&mm(&ry(theta), &rx(phi))), &[z, z, qd[5]]);
    let w = add(&add(&w1, &w2), &w3);
    let lv: V3<S> = [
        c(p.suspension_point.x),
        c(p.suspension_point.y),
        c(p.suspension_point.z),
    ];
    let e3 = [z, z, c(1.0)];
    let lc = c::<S>(p.cable_length);
    let n = mv(&mm(&ry(beta), &rx(alpha)), &e3);
    let dn_da = mv(&mm(&ry(beta), &drx(alpha)), &e3);
    let dn_db = mv(&mm(&dry(beta), &rx(alpha)), &e3);
    let xq = [q[0], q[1], q[2]];
    let vq = [qd[0], qd[1], qd[2]];
    let xp = add(&add(&xq, &mv(&r, &lv)), &scale(&n, lc));
    let n_dot = add(&scale(&dn_da, qd[6]), &scale(&dn_db, qd[7]));
    let vp = add(&add(&vq, &mv(&r, &cross(&w, &lv))), &scale(&n_dot, lc));
    let half = c::<S>(0.5);
    let i = p.uav_inertia;
    let t = half * c::<S>(p.uav_mass) * (vq[0] * vq[0] + vq[1] * vq[1] + vq[2] * vq[2])
        + half * (w[0] * w[0] * i.x + w[1] * w[1] * i.y + w[2] * w[2] * i.z)
        + half * c::<S>(p.load_mass) * (vp[0] * vp[0] + vp[1] * vp[1] + vp[2] * vp[2]);
    let v = -(c::<S>(p.uav_mass) * q[2] + c::<S>(p.load_mass) * xp[2]) * p.gravity;
    (t, v)
}

fn lift<S: DualNum<Primitive = f64> + Copy>(x: &Vector8) -> [S; 8] {
    std::array::from_fn(|i| S::from(x[i]))
}

/// M, G, C q̇ of the independent derivation.
fn reference(p: &Params, q: &Vector8, qd: &Vector8) -> (Matrix8, Vector8, Vector8) {
    let mut m = Matrix8::zeros();
    for j in 0..8 {
        for k in 0..8 {
            let mut qdh: [HyperDual64; 8] = lift(qd);
            qdh[j].eps1 = 1.0;
            qdh[k].eps2 += 1.0;
            let (t, _) = energies(p, &lift(q), &qdh);
            m[(j, k)] = t.eps1eps2;
        }
    }
    let mut g = Vector8::zeros();
    let mut dt_dq = Vector8::zeros();
    for j in 0..8 {
        let mut qq: [Dual64; 8] = lift(q);
        qq[j].eps = 1.0;
        let (t, v) = energies(p, &qq, &lift(qd));
        g[j] = v.eps;
        dt_dq[j] = t.eps;
    }
    let mut mdot_qd = Vector8::zeros();
    for j in 0..8 {
        // ∂²/∂s∂t T(q + s q̇, q̇ + t e_j) = Σ_i ∂²T/∂q_i∂q̇_j q̇_i = (Ṁ q̇)_j
        let mut qq: [HyperDual64; 8] = lift(q);
        for i in 0..8 {
            qq[i].eps1 = qd[i];
        }
        let mut qdh: [HyperDual64; 8] = lift(qd);
        qdh[j].eps2 = 1.0;
        let (t, _) = energies(p, &qq, &qdh);
        mdot_qd[j] = t.eps1eps2;
    }
    (m, g, mdot_qd - dt_dq)
}

/// A deterministic pseudo-random state within the model's domain (|angles| < 75°).
fn random_state(seed: u64) -> (Vector8, Vector8) {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let lim = 75f64.to_radians();
    let q = Vector8::from_fn(|i, _| {
        if i < 3 {
            5.0 * next()
        } else if i == 5 {
            3.0 * next()
        } else {
            lim * next()
        }
    });
    let qd = Vector8::from_fn(|_, _| 2.0 * next());
    (q, qd)
}

fn random_params(seed: u64) -> Params {
    let mut p = common::paper_params();
    let s = seed as f64;
    p.suspension_point = Vector3::new(
        -0.12 + 0.05 * (s * 0.7).sin(),
        0.08 * (s * 1.3).cos(),
        -0.05 + 0.03 * s.sin(),
    );
    p.cable_length = 0.6 + 0.5 * (s * 0.37).sin().abs();
    p.load_mass = 0.05 + 0.2 * (s * 0.11).cos().abs();
    p
}

fn rel_err(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}

#[test]
fn closed_form_matches_independent_derivation() {
    // Both sides are exact to round-off, so 1e-11 relative to each quantity's norm is the
    // right tolerance (all are sums of O(1) terms in double precision).
    for seed in 0..200 {
        let p = random_params(seed);
        let (q, qd) = random_state(seed);
        let s = State::new(q, qd);
        let k = Kinematics::new(&p, &s);
        let (m_ref, g_ref, c_ref) = reference(&p, &q, &qd);
        let m = model::mass_matrix(&p, &k);
        let g = model::gravity(&p, &k);
        let cq = model::coriolis(&p, &k, &s);
        let (ms, gs, cs) = (m_ref.norm(), g_ref.norm(), c_ref.norm());
        for i in 0..8 {
            for j in 0..8 {
                assert!(
                    rel_err(m[(i, j)], m_ref[(i, j)], ms) < 1e-12,
                    "M[{i}{j}] seed {seed}"
                );
            }
            assert!(rel_err(g[i], g_ref[i], gs) < 1e-12, "G[{i}] seed {seed}");
            assert!(
                rel_err(cq[i], c_ref[i], cs) < 1e-11,
                "Cq̇[{i}] seed {seed}: {} vs {}",
                cq[i],
                c_ref[i]
            );
        }
    }
}

#[test]
fn mass_matrix_symmetric_positive_definite() {
    for seed in 0..200 {
        let p = random_params(seed);
        let (q, qd) = random_state(seed);
        let m = model::mass_matrix(&p, &Kinematics::new(&p, &State::new(q, qd)));
        assert!((m - m.transpose()).norm() < 1e-14 * m.norm());
        let eig = m.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "seed {seed}: {eig}");
    }
}

/// ∂M/∂q_i of the closed form by central differences (h = 1e-5: truncation ~1e-10·|M'''|).
fn dm_dq(p: &Params, q: &Vector8, i: usize) -> Matrix8 {
    let h = 1e-5;
    let mut a = *q;
    let mut b = *q;
    a[i] += h;
    b[i] -= h;
    let z = Vector8::zeros();
    let ma = model::mass_matrix(p, &Kinematics::new(p, &State::new(a, z)));
    let mb = model::mass_matrix(p, &Kinematics::new(p, &State::new(b, z)));
    (ma - mb) / (2.0 * h)
}

#[test]
fn christoffel_c_matches_and_mdot_minus_2c_is_skew() {
    for seed in 0..40 {
        let p = random_params(seed);
        let (q, qd) = random_state(seed);
        let dm: Vec<Matrix8> = (0..8).map(|i| dm_dq(&p, &q, i)).collect();
        // c_kj = Σ_i (∂m_kj/∂q_i + ∂m_ki/∂q_j − ∂m_ij/∂q_k) q̇_i / 2 (paper's definition)
        let mut cmat = Matrix8::zeros();
        let mut mdot = Matrix8::zeros();
        for k in 0..8 {
            for j in 0..8 {
                let mut s = 0.0;
                for i in 0..8 {
                    s += (dm[i][(k, j)] + dm[j][(k, i)] - dm[k][(i, j)]) * qd[i] / 2.0;
                    mdot[(k, j)] += dm[i][(k, j)] * qd[i];
                }
                cmat[(k, j)] = s;
            }
        }
        let st = State::new(q, qd);
        let cq = model::coriolis(&p, &Kinematics::new(&p, &st), &st);
        // Finite-difference tolerance: 1e-7 relative (h² truncation and 1e-16/h round-off).
        assert!(
            (cmat * qd - cq).norm() < 1e-7 * cq.norm().max(1.0),
            "seed {seed}"
        );
        let n = mdot - cmat * 2.0;
        assert!(
            (n + n.transpose()).norm() < 1e-7 * n.norm().max(1.0),
            "seed {seed}"
        );
    }
}

fn sheet_state() -> (Params, State) {
    let p = common::paper_params();
    let q = Vector8::from_column_slice(&[0.0, 0.0, -5.0, 0.05, -0.08, 0.3, 0.1, -0.15]);
    let qd = Vector8::from_column_slice(&[0.2, -0.1, 0.05, 0.1, -0.2, 0.05, 0.3, -0.2]);
    (p, State::new(q, qd))
}

fn assert_close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() < tol, "{what}[{i}]: got {g}, want {w}");
    }
}

#[test]
fn equations_sheet_section7_vectors() {
    let (p, s) = sheet_state();
    let k = Kinematics::new(&p, &s);
    let m = model::mass_matrix(&p, &k);
    let row = |r: usize| (0..8).map(|j| m[(r, j)]).collect::<Vec<_>>();
    assert_close(
        &row(6),
        &[
            9.846487e-04,
            -6.567027e-02,
            -6.515018e-03,
            -3.160012e-03,
            3.429926e-04,
            7.333810e-03,
            0.066,
            0.0,
        ],
        1e-6,
        "M row 7",
    );
    assert_close(
        &row(7),
        &[
            6.493287e-02,
            0.0,
            9.813643e-03,
            -9.461924e-04,
            -2.548025e-03,
            2.063717e-03,
            0.0,
            6.534220e-02,
        ],
        1e-6,
        "M row 8",
    );
    let g = model::gravity(&p, &k);
    assert_close(
        g.as_slice(),
        &[
            0.0,
            0.0,
            -13.59666,
            -1.612801e-03,
            -7.486286e-02,
            0.0,
            6.391233e-02,
            -9.627184e-02,
        ],
        1e-6,
        "G",
    );
    let cq = model::coriolis(&p, &k, &s);
    assert_close(
        cq.as_slice(),
        &[
            2.304624e-03,
            7.491643e-04,
            -8.134059e-03,
            2.295956e-04,
            -9.470334e-04,
            6.142832e-05,
            9.189330e-05,
            1.057895e-03,
        ],
        1e-8,
        "Cq̇",
    );
    // Closed-form sigma rows (docs/model.md 2.3): m72 = −m_p l cα, m88 = m_p l² cα².
    let ca = s.q[6].cos();
    assert!((m[(6, 1)] + p.load_mass * ca).abs() < 1e-15);
    assert!((m[(7, 7)] - p.load_mass * ca * ca).abs() < 1e-15);
}

#[test]
fn kinematics_consistent_with_finite_differences() {
    // ξ̇_p = d/dt ξ_p(q + t q̇) and a_p = d²/dt² ξ_p(q + t q̇): central differences,
    // h = 1e-4, tolerance 1e-7 (h² truncation).
    for seed in 0..50 {
        let p = random_params(seed);
        let (q, qd) = random_state(seed);
        let s = State::new(q, qd);
        let k = Kinematics::new(&p, &s);
        let h = 1e-4;
        let at = |t: f64| Kinematics::new(&p, &State::new(q + qd * t, qd)).load_position;
        let v = (at(h) - at(-h)) / (2.0 * h);
        let a = (at(h) - at(0.0) * 2.0 + at(-h)) / (h * h);
        assert!((v - k.load_velocity).norm() < 1e-7, "seed {seed}");
        assert!(
            (a - k.load_accel_bias).norm() < 2e-5,
            "seed {seed}: {a} vs {}",
            k.load_accel_bias
        );
        // n·N_σ = 0 and the columns of N_σ have norms 1 and cos α.
        let n = k.cable_direction;
        let ns = k.swing_jacobian;
        assert!(n.dot(&ns.column(0)).abs() < 1e-15 && n.dot(&ns.column(1)).abs() < 1e-15);
        assert!((ns.column(1).norm() - q[6].cos().abs()).abs() < 1e-15);
        // R_b^i is a rotation.
        let r: Matrix3<f64> = k.rotation;
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
    }
}

#[test]
fn cable_torque_example_of_section_1_4() {
    // Hover, L = [−0.12, 0, −0.05], attitude 0: G_η = m_p g [−l_y, l_x, 0] = [0, −0.0777, 0]
    // (the trim torque that holds the offset load still).
    let p = common::paper_params();
    let s = State::new(Vector8::zeros(), Vector8::zeros());
    let g = model::gravity(&p, &Kinematics::new(&p, &s));
    assert!((g[4] - p.load_mass * p.gravity * -0.12).abs() < 1e-15);
    assert!((g[4] + 0.0777).abs() < 1e-4);
}

/// The specialised evaluation the analytic plant integrates (`model::accelerations`: shared
/// trigonometry, forces grouped by body, a Schur-complement block solve of M) against the dense
/// reference (M, C q̇, G and Q assembled separately, an 8×8 Cholesky), at random states,
/// vehicles, rotor wrenches and external forces. Both are exact to round-off; M's condition
/// number here is below 1e5, so 1e-10 relative to |q̈| is a round-off bound with margin. The
/// input power Q·q̇ is compared the same way.
#[test]
fn specialised_accelerations_match_the_dense_reference() {
    use uosl::model::ExternalWrench;
    use uosl_controllers::Wrench;
    for seed in 0..300u64 {
        let p = random_params(seed);
        let (q, qd) = random_state(seed + 1000);
        let s = State::new(q, qd);
        let f = |k: u64| ((seed * 31 + k) as f64 * 0.7).sin();
        let wrench = Wrench {
            collective: -13.6 * (1.0 + 0.3 * f(1)),
            torque: Vector3::new(0.2 * f(2), -0.15 * f(3), 0.05 * f(4)),
        };
        let ext = ExternalWrench {
            uav_force: Vector3::new(f(5), f(6), 0.5 * f(7)),
            uav_torque: Vector3::new(0.01 * f(8), 0.02 * f(9), -0.01 * f(10)),
            load_force: Vector3::new(0.3 * f(11), -0.2 * f(12), 0.1 * f(13)),
        };
        let k = Kinematics::new(&p, &s);
        let q_gen = model::generalized_force(&p, &k, &wrench, &ext);
        let dense = model::forward_dynamics(&p, &k, &s, &q_gen).unwrap();
        let (fast, power) = model::accelerations(&p, &s, &wrench, &ext).unwrap();
        let scale = dense.norm().max(1.0);
        assert!(
            (fast - dense).norm() < 1e-10 * scale,
            "seed {seed}: |Δq̈| = {:e} of {scale}",
            (fast - dense).norm()
        );
        let p_dense = q_gen.dot(&qd);
        assert!(
            (power - p_dense).abs() < 1e-12 * p_dense.abs().max(1.0),
            "seed {seed}: power {power} vs {p_dense}"
        );
        // And the load motion the plant reports between steps.
        let at = model::ModelAt::new(&p, &s);
        assert!((at.load_position() - k.load_position).norm() < 1e-13);
        assert!((at.load_velocity() - k.load_velocity).norm() < 1e-13);
    }
}
