//! The analytic plant: fixed-step classical RK4 on the Euler-Lagrange model (docs/model.md 2.6).

use nalgebra::Vector3;

use super::{EnergyBalance, Plant, PlantError, PlantInput};
use crate::model::{self, Kinematics, Params, State, Vector8};

/// The paper's model integrated by RK4, with the input work integrated alongside.
#[derive(Clone, Debug)]
pub struct AnalyticPlant {
    params: Params,
    state: State,
    input_work: f64,
    tension: Vector3<f64>,
    /// Load velocity at the current state (for the momentum-balance tension).
    load_velocity: Vector3<f64>,
    time: f64,
    steps: u64,
}

/// Derivative of `(q, q̇, W)`: returns `(q̈, Ẇ)` with `Ẇ = Q·q̇` the input power.
fn derivative(
    p: &Params,
    s: &State,
    input: &PlantInput,
) -> Result<(Vector8, f64), model::ModelError> {
    let k = Kinematics::new(p, s);
    let wrench = p.mixer().wrench(&input.rotor_thrusts);
    let q_gen = model::generalized_force(p, &k, &wrench, &input.external);
    let qdd = model::forward_dynamics(p, &k, s, &q_gen)?;
    Ok((qdd, q_gen.dot(&s.qdot)))
}

impl AnalyticPlant {
    /// A plant at `initial`.
    pub fn new(params: Params, initial: State) -> Self {
        let k = Kinematics::new(&params, &initial);
        let zero = PlantInput::default();
        let tension = match derivative(&params, &initial, &zero) {
            Ok((qdd, _)) => model::tension(&params, &k, &qdd, &zero.external),
            Err(_) => Vector3::repeat(f64::NAN),
        };
        Self {
            params,
            state: initial,
            input_work: 0.0,
            tension,
            load_velocity: k.load_velocity,
            time: 0.0,
            steps: 0,
        }
    }

    fn check(&self, previous: &State, dt: f64) -> Result<(), PlantError> {
        super::check_domain(
            "analytic",
            self.time,
            &self.state,
            previous,
            dt,
            &self.load_velocity,
            self.input_work,
        )
    }
}

impl Plant for AnalyticPlant {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn state(&self) -> State {
        self.state
    }

    fn step(&mut self, input: &PlantInput, dt: f64) -> Result<(), PlantError> {
        if !input.is_finite() {
            return Err(PlantError::InputNotFinite {
                plant: "analytic",
                time: self.time,
            });
        }
        let p = &self.params;
        let s0 = self.state;
        let diverged = |_| PlantError::Diverged {
            plant: "analytic",
            time: self.time,
        };
        let at =
            |s: &State, v: &Vector8, a: &Vector8, h: f64| State::new(s.q + v * h, s.qdot + a * h);
        // Classical RK4 on x = (q, q̇, W).
        let (a1, w1) = derivative(p, &s0, input).map_err(diverged)?;
        let v1 = s0.qdot;
        let s1 = at(&s0, &v1, &a1, 0.5 * dt);
        let (a2, w2) = derivative(p, &s1, input).map_err(diverged)?;
        let v2 = s1.qdot;
        let s2 = at(&s0, &v2, &a2, 0.5 * dt);
        let (a3, w3) = derivative(p, &s2, input).map_err(diverged)?;
        let v3 = s2.qdot;
        let s3 = at(&s0, &v3, &a3, dt);
        let (a4, w4) = derivative(p, &s3, input).map_err(diverged)?;
        let v4 = s3.qdot;
        let h6 = dt / 6.0;
        let next = State::new(
            s0.q + (v1 + (v2 + v3) * 2.0 + v4) * h6,
            s0.qdot + (a1 + (a2 + a3) * 2.0 + a4) * h6,
        );
        let v_load_1 = Kinematics::new(p, &next).load_velocity;
        // Mean cable force over the step, by the load's momentum balance (same rule as rapier).
        self.tension = (v_load_1 - self.load_velocity) * (p.load_mass / dt)
            - Vector3::z() * (p.load_mass * p.gravity)
            - input.external.load_force;
        self.load_velocity = v_load_1;
        self.input_work += (w1 + 2.0 * (w2 + w3) + w4) * h6;
        self.state = next;
        self.steps += 1;
        self.time = self.steps as f64 * dt;
        self.check(&s0, dt)
    }

    fn cable_tension(&self) -> Vector3<f64> {
        self.tension
    }

    fn load_position(&self) -> Vector3<f64> {
        Kinematics::new(&self.params, &self.state).load_position
    }

    fn load_velocity(&self) -> Vector3<f64> {
        self.load_velocity
    }

    fn energy_balance(&self) -> EnergyBalance {
        let k = Kinematics::new(&self.params, &self.state);
        EnergyBalance {
            energy: model::energy(&self.params, &k, &self.state),
            input_work: self.input_work,
        }
    }
}
