//! Several vehicles sharing one point load on rigid cables, each hung from its own offset hook
//! (docs/team.md 2): the Euler-Lagrange model of the paper generalised to N vehicles.
//!
//! Generalized coordinates `q = [ξ_p; η_1; σ_1; …; η_N; σ_N]` (3 + 5N): the load's position
//! (NED), and each vehicle's ZYX Euler angles and the swing angles of its cable. Each UAV's
//! position follows from them, `ξ_i = ξ_p − R_i L_i − l_i n(σ_i)` (docs/team.md 2.1), so the
//! cables' meeting at the load is built into the coordinates and no constraint is left.
//!
//! The equations `M q̈ + C q̇ + G = Q` come in closed form from the bodies' Jacobians
//! (docs/team.md 2.2-2.4): the velocity of UAV i is `ξ̇_i = ξ̇_p − P_i ν_i` with
//! `ν_i = [η̇_i; σ̇_i]` and `P_i = [J_L,i | l_i N_σ,i]` (the paper's hook and swing Jacobians),
//! which makes `M` an arrow: a 3×3 load block coupled to one 5×5 block per vehicle. It is solved
//! through the load block's Schur complement, in time linear in N. `tests/team.rs` checks the
//! result against the Lagrangian differentiated exactly (dual numbers), and, at N = 1, against
//! the paper's model in its own coordinates.

use nalgebra::{DVector, Matrix3, SMatrix, SVector, Vector3};

use super::dynamics::{Energy, ModelError};
use super::{Kinematics, Params, State, Vector8};

/// Coordinates per vehicle in `q`: `η` (3) and `σ` (2).
pub const PER_VEHICLE: usize = 5;

type Vector5 = SVector<f64, 5>;
type Matrix5 = SMatrix<f64, 5, 5>;
type Matrix3x5 = SMatrix<f64, 3, 5>;

/// The team's physical parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamParams {
    /// Each vehicle: its mass, inertia, rotors, cable length and hook offset. Its `load_mass`
    /// is not the shared load's: it is the vehicle's share of it at the nominal hover, which is
    /// what its own single-vehicle controller models (docs/team.md 4.1).
    pub vehicles: Vec<Params>,
    /// Mass of the shared load `m_p` [kg].
    pub load_mass: f64,
    /// Gravity `g` [m/s²], along +z (NED).
    pub gravity: f64,
}

impl TeamParams {
    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    /// Whether there is no vehicle (never, for a validated team).
    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// Total mass of the vehicles and the load [kg].
    pub fn total_mass(&self) -> f64 {
        self.load_mass + self.vehicles.iter().map(|v| v.uav_mass).sum::<f64>()
    }
}

/// The team's generalized coordinates and velocities `(q, q̇)`, each of length 3 + 5N.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamState {
    /// `q = [ξ_p; η_1; σ_1; …]` [m, rad].
    pub q: DVector<f64>,
    /// `q̇` [m/s, rad/s].
    pub qdot: DVector<f64>,
}

impl TeamState {
    /// The team state of a load at `load_position` moving at `load_velocity` and vehicles whose
    /// attitudes and cables are those of `vehicles` (their positions are not read: they follow
    /// from the load's).
    pub fn new(
        load_position: Vector3<f64>,
        load_velocity: Vector3<f64>,
        vehicles: &[State],
    ) -> Self {
        let n = 3 + PER_VEHICLE * vehicles.len();
        let mut q = DVector::zeros(n);
        let mut qdot = DVector::zeros(n);
        q.fixed_rows_mut::<3>(0).copy_from(&load_position);
        qdot.fixed_rows_mut::<3>(0).copy_from(&load_velocity);
        for (i, s) in vehicles.iter().enumerate() {
            let o = 3 + PER_VEHICLE * i;
            q.fixed_rows_mut::<5>(o).copy_from(&s.q.fixed_rows::<5>(3));
            qdot.fixed_rows_mut::<5>(o)
                .copy_from(&s.qdot.fixed_rows::<5>(3));
        }
        Self { q, qdot }
    }

    /// Number of vehicles.
    pub fn vehicles(&self) -> usize {
        (self.q.len() - 3) / PER_VEHICLE
    }

    /// Load position `ξ_p` [m], NED.
    pub fn load_position(&self) -> Vector3<f64> {
        self.q.fixed_rows::<3>(0).into_owned()
    }

    /// Load velocity `ξ̇_p` [m/s], NED.
    pub fn load_velocity(&self) -> Vector3<f64> {
        self.qdot.fixed_rows::<3>(0).into_owned()
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qdot.iter()).all(|v| v.is_finite())
    }
}

/// One vehicle's kinematics within the team: its own [`Kinematics`] (the paper's, at its
/// state) and the Jacobian `P_i` of its CoM relative to the load.
#[derive(Clone, Debug)]
pub struct MemberKinematics {
    /// The vehicle's state in the paper's coordinates (its CoM from the load's position).
    pub state: State,
    /// Its kinematics, with the CoM at the origin: every rotation, rate, Jacobian and bias is
    /// the vehicle's (they depend on `η`, `σ` and their rates alone), its positions and
    /// velocities are relative to the CoM (those of `state` are absolute).
    pub kinematics: Kinematics,
    /// `P_i = [J_L,i | l_i N_σ,i]` (3×5): `ξ̇_p − ξ̇_i = P_i ν_i` (docs/team.md 2.1).
    pub jacobian: Matrix3x5,
}

/// Every vehicle's kinematics at `s`.
pub fn members(p: &TeamParams, s: &TeamState) -> Vec<MemberKinematics> {
    let (xp, vp) = (s.load_position(), s.load_velocity());
    p.vehicles
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let o = 3 + PER_VEHICLE * i;
            let mut q = Vector8::zeros();
            let mut qd = Vector8::zeros();
            q.fixed_rows_mut::<5>(3).copy_from(&s.q.fixed_rows::<5>(o));
            qd.fixed_rows_mut::<5>(3)
                .copy_from(&s.qdot.fixed_rows::<5>(o));
            // With the CoM at the origin, the paper's load position and velocity are the
            // load's relative to the CoM: R L + l n and P ν (docs/model.md 2.1).
            let kinematics = Kinematics::new(v, &State::new(q, qd));
            q.fixed_rows_mut::<3>(0)
                .copy_from(&(xp - kinematics.load_position));
            qd.fixed_rows_mut::<3>(0)
                .copy_from(&(vp - kinematics.load_velocity));
            let state = State::new(q, qd);
            let mut jacobian = Matrix3x5::zeros();
            jacobian
                .fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&kinematics.hook_jacobian);
            jacobian
                .fixed_view_mut::<3, 2>(0, 3)
                .copy_from(&(kinematics.swing_jacobian * v.cable_length));
            MemberKinematics {
                state,
                kinematics,
                jacobian,
            }
        })
        .collect()
}

/// What acts on the team besides gravity: per vehicle the total force on the UAV at its CoM
/// (rotor thrust and external, inertial) and the total torque about it (rotors and external,
/// body axes), and the external force on the load.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TeamForces {
    /// Force on each UAV [N], inertial (NED).
    pub uav_force: Vec<Vector3<f64>>,
    /// Torque on each UAV [N·m], body axes (FRD).
    pub uav_torque: Vec<Vector3<f64>>,
    /// External force on the load [N], inertial (NED).
    pub load_force: Vector3<f64>,
}

/// The model's answer at one state: `q̈` and each cable's force on the load.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamAccelerations {
    /// `q̈` (3 + 5N).
    pub qddot: DVector<f64>,
    /// Force of cable i on the load `F_t,i` [N], inertial; `−F_t,i` acts on UAV i.
    pub tensions: Vec<Vector3<f64>>,
}

/// The mass matrix `M(q)` (dense, (3+5N)², docs/team.md 2.2), for tests and inspection: the
/// dynamics never forms it.
pub fn mass_matrix(p: &TeamParams, m: &[MemberKinematics]) -> nalgebra::DMatrix<f64> {
    let n = 3 + PER_VEHICLE * m.len();
    let mut mm = nalgebra::DMatrix::zeros(n, n);
    let total = p.total_mass();
    mm.view_mut((0, 0), (3, 3))
        .copy_from(&(Matrix3::identity() * total));
    for (i, (v, k)) in p.vehicles.iter().zip(m).enumerate() {
        let o = 3 + PER_VEHICLE * i;
        let (b, d) = blocks(v, k);
        mm.view_mut((0, o), (3, 5)).copy_from(&b);
        mm.view_mut((o, 0), (5, 3)).copy_from(&b.transpose());
        mm.view_mut((o, o), (5, 5)).copy_from(&d);
    }
    mm
}

/// A vehicle's blocks of `M`: the coupling `M_pi = −m_i P_i` and its own block
/// `M_ii = m_i P_iᵀ P_i + diag(R_vᵀ I R_v, 0)` (docs/team.md 2.2).
fn blocks(v: &Params, k: &MemberKinematics) -> (Matrix3x5, Matrix5) {
    let b = -k.jacobian * v.uav_mass;
    let mut d = k.jacobian.transpose() * k.jacobian * v.uav_mass;
    let rv = &k.kinematics.euler_rate;
    let jq = rv.transpose() * Matrix3::from_diagonal(&v.uav_inertia) * rv;
    let mut top = d.fixed_view_mut::<3, 3>(0, 0);
    top += jq;
    (b, d)
}

/// The right-hand sides `Q − C q̇ − G` of the load's rows and of vehicle `v`'s
/// (docs/team.md 2.3-2.4): the load's gets `f_i + m_i a_i + m_i g e3` from each vehicle, where
/// `a_i` is the velocity-product part of the load's acceleration relative to UAV i.
fn vehicle_rhs(
    v: &Params,
    k: &MemberKinematics,
    force: &Vector3<f64>,
    torque: &Vector3<f64>,
) -> (Vector3<f64>, Vector5) {
    let kin = &k.kinematics;
    let pulled = force + kin.load_accel_bias * v.uav_mass + Vector3::z() * (v.uav_mass * v.gravity);
    let i_q = Matrix3::from_diagonal(&v.uav_inertia);
    let w = kin.body_rate;
    let eta_dot = k.state.attitude_rates();
    let spin = kin.euler_rate.transpose()
        * (torque - i_q * (kin.euler_rate_dot * eta_dot) - w.cross(&(i_q * w)));
    let mut r = -(k.jacobian.transpose() * pulled);
    let mut top = r.fixed_rows_mut::<3>(0);
    top += spin;
    (pulled, r)
}

/// Forward dynamics: `q̈` and the cable forces at `s` under `forces` (docs/team.md 2.5),
/// through the Schur complement of the load block: `(M_pp − Σ M_pi D_i⁻¹ M_piᵀ) ξ̈_p =
/// r_p − Σ M_pi D_i⁻¹ r_i`, then `ν̇_i = D_i⁻¹ (r_i − M_piᵀ ξ̈_p)`.
pub fn accelerations(
    p: &TeamParams,
    s: &TeamState,
    forces: &TeamForces,
) -> Result<TeamAccelerations, ModelError> {
    let m = members(p, s);
    accelerations_at(p, s, &m, forces)
}

/// [`accelerations`] with the members' kinematics computed already.
pub fn accelerations_at(
    p: &TeamParams,
    s: &TeamState,
    m: &[MemberKinematics],
    forces: &TeamForces,
) -> Result<TeamAccelerations, ModelError> {
    let singular = || {
        let mut q = [0.0; 8];
        if let Some(k) = m.first() {
            q.copy_from_slice(k.state.q.as_slice());
        }
        ModelError::Singular(q)
    };
    let mut schur = Matrix3::identity() * p.total_mass();
    let mut rhs = forces.load_force + Vector3::z() * (p.load_mass * p.gravity);
    let mut solved = Vec::with_capacity(m.len());
    for (i, (v, k)) in p.vehicles.iter().zip(m).enumerate() {
        let (b, d) = blocks(v, k);
        let (pulled, r) = vehicle_rhs(v, k, &forces.uav_force[i], &forces.uav_torque[i]);
        rhs += pulled;
        let ch = d.cholesky().ok_or_else(singular)?;
        let x = ch.solve(&b.transpose()); // D⁻¹ M_piᵀ (5×3)
        let y = ch.solve(&r); // D⁻¹ r_i
        schur -= b * x;
        rhs -= b * y;
        solved.push((x, y));
    }
    let load_accel = schur.cholesky().ok_or_else(singular)?.solve(&rhs);
    let mut qddot = DVector::zeros(s.q.len());
    qddot.fixed_rows_mut::<3>(0).copy_from(&load_accel);
    let mut tensions = Vec::with_capacity(m.len());
    for (i, ((v, k), (x, y))) in p.vehicles.iter().zip(m).zip(solved).enumerate() {
        let nu_dot = y - x * load_accel;
        qddot
            .fixed_rows_mut::<5>(3 + PER_VEHICLE * i)
            .copy_from(&nu_dot);
        // UAV i's acceleration, and the cable's force on the load from the UAV's balance:
        // m_i ξ̈_i = f_i + m_i g e3 − F_t,i (docs/team.md 2.6).
        let uav_accel = load_accel - k.jacobian * nu_dot - k.kinematics.load_accel_bias;
        tensions.push(
            forces.uav_force[i] + Vector3::z() * (v.uav_mass * v.gravity) - uav_accel * v.uav_mass,
        );
    }
    Ok(TeamAccelerations { qddot, tensions })
}

/// Kinetic and potential energy of the team at `s` (docs/team.md 2.2).
pub fn energy(p: &TeamParams, m: &[MemberKinematics], s: &TeamState) -> Energy {
    let vp = s.load_velocity();
    let mut kinetic = 0.5 * p.load_mass * vp.norm_squared();
    let mut potential = -p.gravity * p.load_mass * s.q[2];
    for (v, k) in p.vehicles.iter().zip(m) {
        let w = k.kinematics.body_rate;
        kinetic += 0.5 * v.uav_mass * k.state.uav_velocity().norm_squared()
            + 0.5 * w.dot(&v.uav_inertia.component_mul(&w));
        potential -= p.gravity * v.uav_mass * k.state.q[2];
    }
    Energy { kinetic, potential }
}

/// A shared load that is a rigid body (docs/team.md 3.5): its principal inertia [kg·m²] in its
/// own frame (the NED axes at the start) and where each cable is tied on it, from its centre
/// of mass in that frame [m]. The analytic team model has a point load; rapier flies this one.
#[derive(Clone, Debug, PartialEq)]
pub struct SharedRigidLoad {
    /// Principal inertia [kg·m²].
    pub inertia: Vector3<f64>,
    /// Each cable's attachment [m], load frame.
    pub attachments: Vec<Vector3<f64>>,
}

/// Largest force a hover may leave unbalanced, over the team's weight: least squares on exact
/// data leaves round-off (~1e-15), an inconsistent formation far more.
pub const HOVER_RESIDUAL: f64 = 1e-9;

/// The tensions `T_i ≥ 0` [N] that hold the load still under cables along `directions`
/// (unit, hook to load): the least-norm solution of `Σ T_i n_i = m_p g e3` and, for cables tied
/// at `attachments` of a rigid load, of `Σ ρ_i × T_i n_i = 0` too; and the residual [N] it
/// leaves (zero when the directions admit an equilibrium). `None` when the solution needs a
/// cable to push. (docs/team.md 3.1.)
pub fn hover_tensions(
    p: &TeamParams,
    directions: &[Vector3<f64>],
    attachments: Option<&[Vector3<f64>]>,
) -> Option<(Vec<f64>, f64)> {
    let n = directions.len();
    let rows = if attachments.is_some() { 6 } else { 3 };
    let a = nalgebra::DMatrix::from_fn(rows, n, |r, c| {
        let d = directions[c];
        match (r, attachments) {
            (0..=2, _) => d[r],
            (_, Some(at)) => at[c].cross(&d)[r - 3],
            _ => 0.0,
        }
    });
    let mut b = nalgebra::DVector::zeros(rows);
    b[2] = p.load_mass * p.gravity;
    let t = a.clone().svd(true, true).solve(&b, 1e-9).ok()?;
    if t.iter().any(|&x| x < 0.0) {
        return None;
    }
    let residual = (&a * &t - b).norm();
    Some((t.iter().copied().collect(), residual))
}

/// A team at rest in hover: the load at `load_position`, cable `i` along `directions[i]`
/// (unit, hook to load) to the load's centre or, for a rigid load, to its attachment, each UAV
/// turned so that its thrust alone balances its weight and its cable's pull (heading `yaws[i]`
/// [rad]); each vehicle's state, and the rotor thrusts [N] that hold it there, the hook's torque
/// cancelled (docs/team.md 3.1). An equilibrium: what the plants start from and the
/// controllers' nominal forces. `None` when the directions admit no equilibrium with pulling
/// cables.
pub fn hover_states(
    p: &TeamParams,
    load_position: Vector3<f64>,
    directions: &[Vector3<f64>],
    attachments: Option<&[Vector3<f64>]>,
    yaws: &[f64],
) -> Option<(Vec<State>, Vec<[f64; 4]>)> {
    use uosl_controllers::kinematics::{attitude_from_axis, euler_from_rotation};
    use uosl_controllers::Wrench;
    let (tensions, residual) = hover_tensions(p, directions, attachments)?;
    if residual > HOVER_RESIDUAL * p.total_mass() * p.gravity {
        return None;
    }
    let mut states = Vec::with_capacity(p.len());
    let mut thrusts = Vec::with_capacity(p.len());
    for (i, ((v, n), (&t, &yaw))) in p
        .vehicles
        .iter()
        .zip(directions)
        .zip(tensions.iter().zip(yaws))
        .enumerate()
    {
        let n = n.normalize();
        // The thrust balances the weight and the cable's pull on the UAV, t n.
        let thrust = -(Vector3::z() * (v.uav_mass * v.gravity) + n * t);
        let b3 = -thrust.normalize();
        let r = attitude_from_axis(&b3, yaw);
        let eta = euler_from_rotation(&r);
        let mut q = Vector8::zeros();
        q.fixed_rows_mut::<3>(3).copy_from(&eta);
        q.fixed_rows_mut::<2>(6)
            .copy_from(&super::kinematics::swing_from_direction(&n));
        // Its CoM from where its cable ends: ξ_i = end − (R L + l n).
        let relative = Kinematics::new(v, &State::new(q, Vector8::zeros()));
        let end = load_position + attachments.map_or(Vector3::zeros(), |a| a[i]);
        q.fixed_rows_mut::<3>(0)
            .copy_from(&(end - relative.load_position));
        states.push(State::new(q, Vector8::zeros()));
        let pull_on_uav = r.transpose() * n * t;
        thrusts.push(v.mixer().thrusts(&Wrench {
            collective: -thrust.norm(),
            torque: -v.suspension_point.cross(&pull_on_uav),
        }));
    }
    Some((states, thrusts))
}

/// [`hover_states`] of a point load, as the team model's state.
pub fn hover(
    p: &TeamParams,
    load_position: Vector3<f64>,
    directions: &[Vector3<f64>],
    yaws: &[f64],
) -> Option<(TeamState, Vec<[f64; 4]>)> {
    let (states, thrusts) = hover_states(p, load_position, directions, None, yaws)?;
    Some((
        TeamState::new(load_position, Vector3::zeros(), &states),
        thrusts,
    ))
}
