//! The paper's cascade controller (docs/controller.md 3, steps 0-15), with the corrections F6, F12,
//! F16, F19, F22 applied. Outer loop: load velocity -> desired tension (outer.rs); middle loop:
//! swing angles (swing.rs); decoupler: hook acceleration -> thrust vector -> attitude
//! (decoupler.rs); tension estimate (tension.rs); inner loop: attitude (attitude.rs).

mod attitude;
mod decoupler;
/// The controller's pure inversions, for tests and users checking them.
pub mod inversions {
    pub use super::decoupler::{attitude_from_thrust, hook_acceleration, thrust_constraint};
    pub use super::outer::swing_from_tension;
}
mod outer;
mod swing;
pub(crate) mod tension;

#[allow(unused_imports)] // supplies sin_cos etc. when built without std
use nalgebra::ComplexField;
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

use crate::kinematics::{
    cable_direction_of, euler_rate_matrix_dot_of, euler_rate_matrix_of, hook_accel_bias,
    load_velocity, rotation_of, swing_jacobian_of, EulerTrig, SwingTrig,
};
use crate::mixer::MixerInverse;
use crate::{Command, Controller, Estimate, Reference, VehicleModel};

/// Gains of the three loops (docs/controller.md 5.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CascadeGains {
    /// `K_η` (diagonal).
    pub k_eta: Vector3<f64>,
    /// `K_pη` (diagonal).
    pub kp_eta: Vector3<f64>,
    /// `K_σ` (diagonal).
    pub k_sigma: Vector2<f64>,
    /// `K_pσ` (diagonal).
    pub kp_sigma: Vector2<f64>,
    /// `K_ξp` (diagonal), read as [`CascadeOptions::velocity_gain`] says.
    pub k_xi: Vector3<f64>,
}

impl Default for CascadeGains {
    /// The paper's gains (docs/controller.md 5.2).
    fn default() -> Self {
        Self {
            k_eta: Vector3::new(13.6, 13.6, 5.2),
            kp_eta: Vector3::new(13.6, 13.6, 5.2),
            k_sigma: Vector2::new(3.2, 3.2),
            kp_sigma: Vector2::new(3.2, 3.2),
            k_xi: Vector3::new(1.4, 1.4, 4.0),
        }
    }
}

crate::gains::tunable!(CascadeGains {
    "k_eta" => k_eta: 3, Positive, "1/s", "attitude error gain K_η (roll, pitch, yaw); poles −k ± j";
    "kp_eta" => kp_eta: 3, Positive, "1/s", "attitude rate-error gain K_pη (roll, pitch, yaw)";
    "k_sigma" => k_sigma: 2, Positive, "1/s", "swing error gain K_σ (α, β); poles −k ± j";
    "kp_sigma" => kp_sigma: 2, Positive, "1/s", "swing rate-error gain K_pσ (α, β)";
    "k_xi_p" => k_xi: 3, Positive, "1/s", "load velocity gain K_ξp (N, E, D): 1/s per unit load mass, or N·s/m when velocity_gain = \"literal\" (F27)";
});

/// How `K_ξp` is read (docs/controller.md F27).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VelocityGain {
    /// `F_td = K_ξp e` [N per m/s], as printed: outer pole −k/m_p (−21, −61 rad/s).
    Literal,
    /// `F_td = m_p K_ξp e` (acceleration gains): outer pole −k (default; stable in SIM).
    PerUnitMass,
}

/// Which κ the decoupler uses (docs/controller.md F14).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kappa {
    /// The paper's "steady state" κ, without the centripetal term.
    Paper,
    /// `κ + l(α̇² + cα² β̇²)`, exact (default).
    Exact,
}

/// Which tension estimate (docs/controller.md F23).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TensionEstimate {
    /// (xi_calculation) with σ̈ = σ̈_cmd.
    Paper,
    /// The exact closed form of step 11, needing only σ̇ (default).
    Exact,
}

/// Desired-rate signals the paper leaves unspecified (docs/controller.md F32). Only one of the two
/// may be differentiated: chaining both amplifies steps and diverged in SIM (P8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DesiredRates {
    /// `σ̇_d = η̇_d = 0` (default).
    Zero,
    /// `σ̇_d` by a dirty derivative of σ_d with time constant τ [s]; `η̇_d = 0`.
    FilteredSwing(f64),
    /// `η̇_d` by a dirty derivative of η_d with time constant τ [s]; `σ̇_d = 0`.
    FilteredAttitude(f64),
}

/// Which angles `F_l` is computed from in (solveFld1) (docs/controller.md F18).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ThrustFrom {
    /// `F_l = u_z/(cφ_d cθ_d) = −‖F^r‖` (default, the exact inverse).
    Desired,
    /// `F_l = u_z/(cφ cθ)` with the measured angles (tilt compensation, as printed).
    Actual,
}

/// Which rotation brings the inertial cable force into the body in (tauq) (docs/controller.md F6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CableTorque {
    /// `(R_b^i)ᵀ F_t` (default).
    #[default]
    Corrected,
    /// `R_b^i F_t` as printed: right only at zero attitude.
    Paper,
}

/// Which Coriolis term the swing loop (Fsigmad) cancels (docs/controller.md F12).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SwingLoopC {
    /// The swing block's own `C̃_σ q̃̇` (default).
    #[default]
    Corrected,
    /// The full row `C_σ q̇` as printed: adds `m_p l N_σᵀ (R̈_b^i L)_vel`, an attitude-rate
    /// coupling the proof does not have.
    Paper,
}

/// Whether (Ftd) keeps the `C_ξ q̇` term (docs/controller.md F19).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OuterCTerm {
    /// Dropped (default): (model_xi1) is Newton's law for the load and has no such term.
    #[default]
    Dropped,
    /// `+ C_ξ q̇ = m_p J̇_p q̇` as printed (feeds ω² into β_d).
    Paper,
}

/// Options for every place where docs/controller.md records a departure from the paper or an open question.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CascadeOptions {
    /// F27.
    pub velocity_gain: VelocityGain,
    /// F14.
    pub kappa: Kappa,
    /// F23.
    pub tension: TensionEstimate,
    /// F32.
    pub desired_rates: DesiredRates,
    /// F18.
    pub thrust_from: ThrustFrom,
    /// Outer and middle loops on; off runs the attitude loop alone on `Reference::attitude`
    /// and `Reference::collective` (the paper's E1).
    pub outer_loops: bool,
    /// Upper bound of the collective `F_up` [N] (docs/parameters.md 5.4: 25 N).
    pub max_collective: f64,
    /// Lower bound of the collective `F_min` [N] (0.5 N).
    pub min_collective: f64,
    /// Limit of |α_d|, |β_d| [rad] (25°).
    pub max_swing: f64,
    /// Limit of |φ_d|, |θ_d| [rad] (35°).
    pub max_tilt: f64,
    /// Run the outer and middle loops and the decoupler every this many ticks (the paper's
    /// inner loop may run faster than the outer ones, docs/parameters.md 5.4); 1 = every tick.
    pub outer_every: u32,
    /// F6.
    pub cable_torque: CableTorque,
    /// F12.
    pub swing_loop_c: SwingLoopC,
    /// F19.
    pub outer_c_term: OuterCTerm,
    /// F22.
    pub mixer: MixerInverse,
}

impl Default for CascadeOptions {
    fn default() -> Self {
        Self {
            velocity_gain: VelocityGain::PerUnitMass,
            kappa: Kappa::Exact,
            tension: TensionEstimate::Exact,
            desired_rates: DesiredRates::Zero,
            thrust_from: ThrustFrom::Desired,
            outer_loops: true,
            max_collective: 25.0,
            min_collective: 0.5,
            max_swing: 25f64.to_radians(),
            max_tilt: 35f64.to_radians(),
            outer_every: 1,
            cable_torque: CableTorque::Corrected,
            swing_loop_c: SwingLoopC::Corrected,
            outer_c_term: OuterCTerm::Dropped,
            mixer: MixerInverse::Exact,
        }
    }
}

/// A measured hook-load distance this far short of the cable length is a slack cable [m]
/// (docs/controller.md P10).
pub const SLACK_TOLERANCE_M: f64 = 1e-3;

/// The paper's controller.
#[derive(Clone, Debug)]
pub struct CascadeController {
    /// Vehicle as the controller knows it.
    pub vehicle: VehicleModel,
    /// Gains.
    pub gains: CascadeGains,
    /// Options.
    pub options: CascadeOptions,
    swing_rate: DirtyDerivative<2>,
    attitude_rate: DirtyDerivative<3>,
    /// The outer loops' last output and the ticks since it was computed.
    held: Option<(Outputs, u32)>,
}

/// A first-order filtered ("dirty") derivative `τ ẏ + y = ẋ`, started at rest.
#[derive(Clone, Copy, Debug, Default)]
struct DirtyDerivative<const N: usize> {
    state: Option<(SVector<f64, N>, SVector<f64, N>)>,
}

impl<const N: usize> DirtyDerivative<N> {
    fn update(&mut self, x: &SVector<f64, N>, dt: f64, tau: f64) -> SVector<f64, N> {
        let (prev, rate) = self.state.unwrap_or((*x, SVector::zeros()));
        let raw = if dt > 0.0 {
            (x - prev) / dt
        } else {
            SVector::zeros()
        };
        let a = if tau > 0.0 { dt / (tau + dt) } else { 1.0 };
        let rate = rate + (raw - rate) * a;
        self.state = Some((*x, rate));
        rate
    }
}

/// What the outer loops and the decoupler hand the inner loop.
#[derive(Clone, Copy, Debug, Default)]
struct Outputs {
    command: Command,
    attitude: Vector3<f64>,
    attitude_rates: Vector3<f64>,
    attitude_accel: Vector3<f64>,
    collective: f64,
}

/// Quantities of step 0 shared by every later step.
pub(crate) struct Frame {
    pub r: Matrix3<f64>,
    pub rv: Matrix3<f64>,
    pub rv_dot: Matrix3<f64>,
    pub w: Vector3<f64>,
    pub n: Vector3<f64>,
    pub ns: nalgebra::Matrix3x2<f64>,
    pub load_velocity: Vector3<f64>,
    /// `R_b^i ((Ṙ_v η̇) × L + ω × (ω × L))`, the velocity part of `R̈_b^i L`.
    pub hook_accel_vel: Vector3<f64>,
    /// Sines and cosines of the attitude.
    pub et: EulerTrig,
    /// Sines and cosines of the swing angles.
    pub sw: SwingTrig,
}

impl Frame {
    /// Step 0: kinematics (docs/controller.md 3 step 0, docs/model.md 2.1).
    pub fn new(v: &VehicleModel, e: &Estimate) -> Self {
        // The trigonometry of the estimate, once for every matrix of it.
        let et = EulerTrig::new(&e.attitude);
        let sw = SwingTrig::new(&e.swing_angles);
        let r = rotation_of(&et);
        let rv = euler_rate_matrix_of(&et);
        let rv_dot = euler_rate_matrix_dot_of(&et, &e.attitude_rates);
        let w = rv * e.attitude_rates;
        let n = cable_direction_of(&sw);
        let ns = swing_jacobian_of(&sw);
        let l = v.suspension_point;
        // A slack cable's load is nearer than l: its tangential velocity is d N_σ σ̇ (P10).
        let length = e
            .cable_distance
            .map_or(v.cable_length, |d| d.min(v.cable_length));
        let load_velocity = load_velocity(&e.uav_velocity, &r, &w, &l, &ns, &e.swing_rates, length);
        let hook_accel_vel = hook_accel_bias(&r, &rv_dot, &e.attitude_rates, &w, &l);
        Self {
            r,
            rv,
            rv_dot,
            w,
            n,
            ns,
            load_velocity,
            hook_accel_vel,
            et,
            sw,
        }
    }
}

impl CascadeController {
    /// A controller with the given gains and options.
    pub fn new(vehicle: VehicleModel, gains: CascadeGains, options: CascadeOptions) -> Self {
        Self {
            vehicle,
            gains,
            options,
            swing_rate: DirtyDerivative::default(),
            attitude_rate: DirtyDerivative::default(),
            held: None,
        }
    }

    /// Steps 1-9: outer loop, middle loop, decoupler (or the reference attitude when the outer
    /// loops are off). `dt` is the time since they last ran.
    fn outer(&mut self, e: &Estimate, f: &Frame, reference: &Reference, dt: f64) -> Outputs {
        let v = self.vehicle;
        let mut cmd = Command::default();
        if !self.options.outer_loops {
            // The attitude loop alone follows the (shaped) reference, with its feedforward.
            return Outputs {
                command: cmd,
                attitude: reference.attitude,
                attitude_rates: reference.attitude_rates,
                attitude_accel: reference.attitude_accel,
                collective: reference.collective,
            };
        }
        // Steps 1-2: outer loop and (Ftd:solve).
        let outer = outer::desired_tension(&v, &self.gains, &self.options, f, e, reference);
        cmd.saturated |= outer.guarded;
        cmd.tension_desired = outer.vector;
        cmd.swing_desired = outer.swing;
        // Step 3: σ̇_d (F32).
        let sigma_dot_d = match self.options.desired_rates {
            DesiredRates::FilteredSwing(tau) => self.swing_rate.update(&outer.swing, dt, tau),
            _ => Vector2::zeros(),
        };
        // Step 4: middle loop.
        // F12 as printed: the full row C_σ q̇ adds m_p l N_σᵀ (R̈_b^i L)_vel.
        let paper_c = (self.options.swing_loop_c == SwingLoopC::Paper)
            .then(|| f.ns.transpose() * f.hook_accel_vel);
        let sw = swing::virtual_input(
            &v,
            &self.gains,
            e,
            &f.sw,
            &outer.swing,
            &sigma_dot_d,
            paper_c.as_ref(),
        );
        cmd.swing_accel_cmd = sw.accel_cmd;
        cmd.swing_accel_virtual = sw.accel_virtual;
        cmd.saturated |= sw.guarded;
        // Steps 5-8: decoupler.
        let dec = decoupler::attitude_and_thrust(
            &v,
            &self.options,
            f,
            e,
            outer.scalar,
            &sw.accel_virtual,
            reference.yaw,
        );
        cmd.saturated |= dec.limited;
        cmd.hook_accel_desired = dec.hook_accel;
        cmd.thrust_vector = dec.thrust_vector;
        // Step 9: η_d, η̇_d (F32), η̈_d = 0.
        let attitude_rates = match self.options.desired_rates {
            DesiredRates::FilteredAttitude(tau) => {
                self.attitude_rate.update(&dec.attitude, dt, tau)
            }
            _ => Vector3::zeros(),
        };
        Outputs {
            command: cmd,
            attitude: dec.attitude,
            attitude_rates,
            attitude_accel: Vector3::zeros(),
            collective: dec.collective,
        }
    }
}

impl Controller for CascadeController {
    fn name(&self) -> &'static str {
        "proposed"
    }

    fn reset(&mut self) {
        self.swing_rate = DirtyDerivative::default();
        self.attitude_rate = DirtyDerivative::default();
        self.held = None;
    }

    fn update(&mut self, e: &Estimate, reference: &Reference, dt: f64) -> Command {
        let v = self.vehicle;
        let f = Frame::new(&v, e);
        let every = self.options.outer_every.max(1);
        let out = match self.held {
            Some((o, n)) if n < every => {
                self.held = Some((o, n + 1));
                o
            }
            _ => {
                let o = self.outer(e, &f, reference, dt * every as f64);
                self.held = Some((o, 1));
                o
            }
        };
        let mut cmd = out.command;
        let (eta_d, collective) = (out.attitude, out.collective);
        let (eta_dot_d, eta_dd_d) = (out.attitude_rates, out.attitude_accel);
        // Steps 9-10: inner loop.
        cmd.attitude_desired = eta_d;
        cmd.collective = collective;
        let eta_dd_tr = attitude::tracking_accel(&self.gains, e, &eta_d, &eta_dot_d);
        cmd.attitude_accel_tr = eta_dd_tr;
        // η̈_cmd = η̈_tr + η̈_d (step 10).
        let eta_dd_cmd = eta_dd_tr + eta_dd_d;
        // Step 11: tension estimate, with ω̇_cmd = R_v η̈_cmd + Ṙ_v η̇ (F24).
        let sigma_dd = cmd.swing_accel_cmd;
        let w_dot_cmd = f.rv * eta_dd_cmd + f.rv_dot * e.attitude_rates;
        let ft = match self.options.tension {
            TensionEstimate::Exact => tension::exact(&v, &f, e, collective, &w_dot_cmd),
            TensionEstimate::Paper => tension::paper(&v, &f, e, collective, &w_dot_cmd, &sigma_dd),
        };
        cmd.tension_estimate = Some(ft);
        // P10: a cable that does not pull (measured slack: the hook-load distance short of l;
        // or an estimate that says it pushes) exerts no torque on the UAV; cancelling a tension
        // it does not have would add a torque. The guard is reported.
        let slack = e
            .cable_distance
            .is_some_and(|d| d < v.cable_length - SLACK_TOLERANCE_M);
        let ft = if f.n.dot(&ft) < 0.0 && !slack {
            ft
        } else {
            cmd.saturated = true;
            Vector3::zeros()
        };
        // Steps 12-14: cable torque and attitude law.
        let (tau_ft, tau_b) =
            attitude::body_torque(&v, &f, e, &eta_dd_cmd, &ft, self.options.cable_torque);
        cmd.cable_torque = tau_ft;
        cmd.body_torque = tau_b;
        // Step 15: mixer and saturation (P6).
        let mixer = v.mixer().with_inverse(self.options.mixer);
        let (thrusts, clipped) =
            crate::mixer::saturate(&mixer, collective, &tau_b, v.max_rotor_thrust);
        cmd.saturated |= clipped;
        cmd.rotor_thrusts = thrusts;
        cmd
    }
}

/// The backstepping tracking law shared by the inner and middle loops (docs/controller.md 3 steps 4
/// and 10, Theorems 1-2): with `e_p = ẋ_d − ẋ + K e`, the acceleration
/// `(I − K²) e + (K + K_p) e_p` gives poles `−k ± j` per axis when `K = K_p`.
pub(crate) fn tracking_law<const N: usize>(
    k: &SVector<f64, N>,
    kp: &SVector<f64, N>,
    err: &SVector<f64, N>,
    rate_err: &SVector<f64, N>,
) -> SVector<f64, N> {
    let k_m = SMatrix::<f64, N, N>::from_diagonal(k);
    let kp_m = SMatrix::<f64, N, N>::from_diagonal(kp);
    let ep = rate_err + k_m * err;
    (SMatrix::<f64, N, N>::identity() - k_m * k_m) * err + (k_m + kp_m) * ep
}
