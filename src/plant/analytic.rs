//! The analytic plant: fixed-step classical RK4 on the Euler-Lagrange model (docs/model.md 2.6).

use nalgebra::Vector3;

use super::{EnergyBalance, Plant, PlantError, PlantInput};
use crate::model::{self, Kinematics, ModelAt, Params, State, Vector8};

/// The paper's model integrated by RK4, with the input work integrated alongside (unless
/// [`AnalyticPlant::without_input_work`]).
#[derive(Clone, Debug)]
pub struct AnalyticPlant {
    params: Params,
    state: State,
    input_work: f64,
    /// Whether the input work is integrated.
    tracks_input_work: bool,
    tension: Vector3<f64>,
    /// The model's input-independent terms at the current state: the load motion it reports
    /// and the first stage of the next step.
    here: ModelAt,
    time: f64,
    steps: u64,
}

/// Derivative of `(q, q̇, W)` at `s` with its terms `at`: returns `(q̈, Ẇ)` with `Ẇ = Q·q̇`
/// the input power (0 unless `work`), by the specialised evaluation of the model
/// (`model::ModelAt`: one pass over the state's trigonometry, a block solve of M), which
/// `tests/model.rs` checks against the dense one.
fn derivative_at(
    p: &Params,
    s: &State,
    at: &ModelAt,
    wrench: &uosl_controllers::Wrench,
    input: &PlantInput,
    work: bool,
) -> Result<(Vector8, f64), model::ModelError> {
    let qdd = at.accelerations(p, s, wrench, &input.external)?;
    let power = if work {
        at.input_power(p, wrench, &input.external)
    } else {
        0.0
    };
    Ok((qdd, power))
}

/// [`derivative_at`] at an intermediate RK4 stage.
fn derivative(
    p: &Params,
    s: &State,
    wrench: &uosl_controllers::Wrench,
    input: &PlantInput,
    work: bool,
) -> Result<(Vector8, f64), model::ModelError> {
    derivative_at(p, s, &ModelAt::stage(p, s), wrench, input, work)
}

/// One classical RK4 step of `h` of the 8-DOF model on `x = (q, q̇, W)` from `s0`, whose
/// input-independent terms are `here`: the new state, its terms, and the input work done (0
/// unless `work`).
pub(super) fn rk4(
    p: &Params,
    s0: &State,
    here: &ModelAt,
    input: &PlantInput,
    h: f64,
    work: bool,
) -> Result<(State, ModelAt, f64), model::ModelError> {
    let at = |s: &State, v: &Vector8, a: &Vector8, h: f64| State::new(s.q + v * h, s.qdot + a * h);
    // The rotor wrench is held over the step: mix it once.
    let wrench = p.mixer().wrench(&input.rotor_thrusts);
    let (a1, w1) = derivative_at(p, s0, here, &wrench, input, work)?;
    let v1 = s0.qdot;
    let s1 = at(s0, &v1, &a1, 0.5 * h);
    let (a2, w2) = derivative(p, &s1, &wrench, input, work)?;
    let v2 = s1.qdot;
    let s2 = at(s0, &v2, &a2, 0.5 * h);
    let (a3, w3) = derivative(p, &s2, &wrench, input, work)?;
    let v3 = s2.qdot;
    let s3 = at(s0, &v3, &a3, h);
    let (a4, w4) = derivative(p, &s3, &wrench, input, work)?;
    let v4 = s3.qdot;
    let h6 = h / 6.0;
    let next = State::new(
        s0.q + (v1 + (v2 + v3) * 2.0 + v4) * h6,
        s0.qdot + (a1 + (a2 + a3) * 2.0 + a4) * h6,
    );
    let there = ModelAt::new(p, &next);
    Ok((next, there, (w1 + 2.0 * (w2 + w3) + w4) * h6))
}

impl AnalyticPlant {
    /// A plant at `initial`.
    pub fn new(params: Params, initial: State) -> Self {
        let k = Kinematics::new(&params, &initial);
        let zero = PlantInput::default();
        let still = params.mixer().wrench(&zero.rotor_thrusts);
        let here = ModelAt::new(&params, &initial);
        let tension = match derivative(&params, &initial, &still, &zero, false) {
            Ok((qdd, _)) => model::tension(&params, &k, &qdd, &zero.external),
            Err(_) => Vector3::repeat(f64::NAN),
        };
        Self {
            params,
            state: initial,
            input_work: 0.0,
            tracks_input_work: true,
            tension,
            here,
            time: 0.0,
            steps: 0,
        }
    }

    /// The same plant without the input work: nothing is integrated for it, and the energy
    /// balance reports it as NaN. For runs that only step and never read it (a benchmark): the
    /// input power is ~4 % of a step's instructions (docs/model.md 2.10).
    pub fn without_input_work(mut self) -> Self {
        self.tracks_input_work = false;
        self
    }

    fn check(&self, previous: &State, dt: f64) -> Result<(), PlantError> {
        super::check_domain(
            "analytic",
            self.time,
            &self.state,
            previous,
            dt,
            &self.here.load_velocity(),
            self.input_work,
            Some(self.here.cos_pitch_and_swing()),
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
        let time = self.time;
        let (next, there, work) = rk4(p, &s0, &self.here, input, dt, self.tracks_input_work)
            .map_err(|_| PlantError::Diverged {
                plant: "analytic",
                time,
            })?;
        // Mean cable force over the step, by the load's momentum balance (same rule as rapier).
        self.tension = (there.load_velocity() - self.here.load_velocity()) * (p.load_mass / dt)
            - Vector3::z() * (p.load_mass * p.gravity)
            - input.external.load_force;
        self.here = there;
        self.input_work += work;
        self.state = next;
        self.steps += 1;
        self.time = self.steps as f64 * dt;
        self.check(&s0, dt)
    }

    fn cable_tension(&self) -> Vector3<f64> {
        self.tension
    }

    fn load_position(&self) -> Vector3<f64> {
        self.here.load_position()
    }

    fn load_velocity(&self) -> Vector3<f64> {
        self.here.load_velocity()
    }

    fn energy_balance(&self) -> EnergyBalance {
        let k = Kinematics::new(&self.params, &self.state);
        EnergyBalance {
            energy: model::energy(&self.params, &k, &self.state),
            input_work: if self.tracks_input_work {
                self.input_work
            } else {
                f64::NAN
            },
        }
    }
}
