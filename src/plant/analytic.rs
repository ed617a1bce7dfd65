//! The analytic plant: fixed-step classical RK4 on the Euler-Lagrange model (docs/model.md 2.6).

use arrayvec::ArrayVec;
use nalgebra::{SVector, Vector3};

use super::{EnergyBalance, Plant, PlantError, PlantInput};
use crate::model::lanes::{Group, ModelReal, LANES};
use crate::model::{self, pack, Forces, Kinematics, LoadMotion, ModelAt, Params, State};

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
    /// The model's input-independent terms at the current state (the first stage of the next
    /// step), if the last step built them; otherwise they are built when needed, to the same
    /// numbers.
    here: Option<ModelAt>,
    /// The load's motion at the current state (what the plant reports) and `(cos θ, cos α)`.
    load: LoadMotion<f64>,
    time: f64,
    steps: u64,
    /// A step begun by [`AnalyticPlant::begin_step`]: its input and length.
    pending: Option<(PlantInput, f64)>,
    /// That step's result, once [`step_together`] has taken it (`None` inside: singular).
    stepped: Option<Option<Stepped>>,
}

/// `(q, q̇)` of one state per lane.
type Lanes8<T> = SVector<T, 8>;

/// One classical RK4 step of `h` of the 8-DOF model on `x = (q, q̇, W)` from `(q0, q̇0)`,
/// whose input-independent terms are `here`, under `forces` held over the step, lane by lane
/// (docs/model.md 2.6): the new `(q, q̇)`, the input work done (0 unless `work`), and the
/// lanes (bit `i` for lane `i`) whose four stages were all regular; the others' results are
/// meaningless. Each stage evaluates the model by [`ModelAt`] (one pass over the
/// state's trigonometry, a block solve of M), which `tests/model.rs` checks against the dense
/// one.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rk4_lanes<T: ModelReal>(
    p: &Params,
    q0: &Lanes8<T>,
    qd0: &Lanes8<T>,
    here: &ModelAt<T>,
    forces: &Forces<T>,
    h: f64,
    work: bool,
) -> (Lanes8<T>, Lanes8<T>, T, u64) {
    let (a1, w1, ok1) = derivative(p, here, forces, work);
    let v1 = *qd0;
    let (v2, at2) = stage(p, q0, qd0, &v1, &a1, 0.5 * h);
    let (a2, w2, ok2) = derivative(p, &at2, forces, work);
    let (v3, at3) = stage(p, q0, qd0, &v2, &a2, 0.5 * h);
    let (a3, w3, ok3) = derivative(p, &at3, forces, work);
    let (v4, at4) = stage(p, q0, qd0, &v3, &a3, h);
    let (a4, w4, ok4) = derivative(p, &at4, forces, work);
    let (two, h6) = (T::splat(2.0), T::splat(h / 6.0));
    let q = q0 + (v1 + (v2 + v3) * two + v4) * h6;
    let qd = qd0 + (a1 + (a2 + a3) * two + a4) * h6;
    let w = (w1 + two * (w2 + w3) + w4) * h6;
    (q, qd, w, ok1 & ok2 & ok3 & ok4)
}

/// `q̈`, the input power `Q·q̇` (0 unless `work`) and the regular lanes at the terms `at`.
#[inline(always)]
fn derivative<T: ModelReal>(
    p: &Params,
    at: &ModelAt<T>,
    forces: &Forces<T>,
    work: bool,
) -> (Lanes8<T>, T, u64) {
    let power = if work {
        at.input_power_of(p, forces)
    } else {
        T::zero()
    };
    (at.accelerations_of(p, forces), power, at.regular_lanes())
}

/// An RK4 stage `(q0 + v h, q̇0 + a h)`: its `q̇` and its terms.
#[inline(always)]
fn stage<T: ModelReal>(
    p: &Params,
    q0: &Lanes8<T>,
    qd0: &Lanes8<T>,
    v: &Lanes8<T>,
    a: &Lanes8<T>,
    h: f64,
) -> (Lanes8<T>, ModelAt<T>) {
    let (q, qd) = (q0 + v * T::splat(h), qd0 + a * T::splat(h));
    let at = ModelAt::build(p, &q, &qd, false);
    (qd, at)
}

/// One classical RK4 step of `h` of the 8-DOF model from `s0`, whose input-independent terms
/// are `here` ([`rk4_lanes`] on one lane): the new state, its terms, and the input work done
/// (0 unless `work`); a singular stage is an error (carrying `s0`).
pub(super) fn rk4(
    p: &Params,
    s0: &State,
    here: &ModelAt,
    input: &PlantInput,
    h: f64,
    work: bool,
) -> Result<(State, ModelAt, f64), model::ModelError> {
    // The rotor wrench is held over the step: mix it once.
    let forces = Forces::of(&p.mixer().wrench(&input.rotor_thrusts), &input.external);
    let (q, qd, w, regular) = rk4_lanes(p, &s0.q, &s0.qdot, here, &forces, h, work);
    if regular == 0 {
        let mut q0 = [0.0; 8];
        q0.copy_from_slice(s0.q.as_slice());
        return Err(model::ModelError::Singular(q0));
    }
    let there = ModelAt::build(p, &q, &qd, true);
    Ok((State::new(q, qd), there, w))
}

/// Takes the pending steps (see [`AnalyticPlant::begin_step`]) of `plants`, four at a time
/// where four have the same model, step length and input-work setting: their RK4 steps run
/// side by side in the lanes of [`Group`] (docs/model.md 2.10). Each plant gets bit for bit
/// the step it takes alone: every lane does the same operations in the same order, and the
/// sines are those of one plant. Their [`AnalyticPlant::finish_step`] comes next.
pub fn step_together(plants: &mut [&mut AnalyticPlant]) {
    let mut taken = vec![false; plants.len()];
    let todo: Vec<usize> = (0..plants.len())
        .filter(|&i| plants[i].pending.is_some())
        .collect();
    for (n, &lead) in todo.iter().enumerate() {
        if taken[lead] {
            continue;
        }
        let mut group = ArrayVec::<usize, LANES>::new();
        group.push(lead);
        taken[lead] = true;
        for &other in &todo[n + 1..] {
            if group.is_full() {
                break;
            }
            if !taken[other] && plants[other].steps_with(plants[lead]) {
                group.push(other);
                taken[other] = true;
            }
        }
        if group.len() == 1 {
            plants[lead].step_pending_alone();
            continue;
        }
        step_group(plants, &group);
    }
}

/// One RK4 step of the plants `group` of `plants` (2 to 4 of them, of one model, step length
/// and input-work setting), side by side; the lanes left over repeat the first plant. The
/// model's terms at the start are built afresh in the lanes (the same numbers as the plants'
/// own), and at the end only the load's motion is: the plants' terms are rebuilt when a step
/// of one alone needs them.
fn step_group(plants: &mut [&mut AnalyticPlant], group: &[usize]) {
    #[cfg(target_arch = "x86_64")]
    if avx_available() {
        // SAFETY: the processor has AVX (checked at run time).
        return unsafe { step_group_avx(plants, group) };
    }
    step_group_lanes(plants, group);
}

/// Whether the processor has AVX (checked once).
#[cfg(target_arch = "x86_64")]
fn avx_available() -> bool {
    static AVX: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX.get_or_init(|| std::arch::is_x86_feature_detected!("avx"))
}

/// [`step_group_lanes`] compiled for AVX, where one instruction takes the four lanes and its
/// three-operand form saves SSE2's register copies (docs/model.md 2.10 has the measurements).
/// The lanes' numbers are the same: AVX's arithmetic is IEEE's like SSE2's, and FMA is not
/// enabled (nothing is fused).
///
/// # Safety
/// The processor must have AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn step_group_avx(plants: &mut [&mut AnalyticPlant], group: &[usize]) {
    step_group_lanes(plants, group);
}

/// [`step_group`]'s work, inlined into each way it is compiled.
#[inline(always)]
fn step_group_lanes(plants: &mut [&mut AnalyticPlant], group: &[usize]) {
    let lane = |k: usize| &*plants[group[k.min(group.len() - 1)]];
    let lead = lane(0);
    let (p, dt, work) = (&lead.params, lead.pending_dt(), lead.tracks_input_work);
    let lanes: [&AnalyticPlant; LANES] = core::array::from_fn(lane);
    let forces: [Forces<f64>; LANES] = core::array::from_fn(|k| {
        let input = lanes[k].pending_input();
        Forces::of(&p.mixer().wrench(&input.rotor_thrusts), &input.external)
    });
    let q0: Lanes8<Group> = pack(&lanes.map(|pl| &pl.state.q));
    let qd0: Lanes8<Group> = pack(&lanes.map(|pl| &pl.state.qdot));
    let here = ModelAt::build(p, &q0, &qd0, false);
    let (q, qd, w, regular) = rk4_lanes(
        p,
        &q0,
        &qd0,
        &here,
        &Forces::from_lanes(&forces.each_ref()),
        dt,
        work,
    );
    let load = LoadMotion::at(p, &q, &qd);
    for (k, &i) in group.iter().enumerate() {
        let x = |v: Group| v.0[k];
        let stepped = ((regular >> k) & 1 == 1).then(|| Stepped {
            state: State::new(q.map(x), qd.map(x)),
            there: None,
            load: LoadMotion {
                position: load.position.map(x),
                velocity: load.velocity.map(x),
                cos_pitch_and_swing: (x(load.cos_pitch_and_swing.0), x(load.cos_pitch_and_swing.1)),
            },
            work: x(w),
        });
        plants[i].stepped = Some(stepped);
    }
}

/// A step's result, before [`AnalyticPlant::finish_step`] takes it in.
#[derive(Clone, Debug)]
struct Stepped {
    state: State,
    /// The model's terms at `state`, if the step built them.
    there: Option<ModelAt>,
    load: LoadMotion<f64>,
    work: f64,
}

impl AnalyticPlant {
    /// A plant at `initial`.
    pub fn new(params: Params, initial: State) -> Self {
        let k = Kinematics::new(&params, &initial);
        let zero = PlantInput::default();
        let still = params.mixer().wrench(&zero.rotor_thrusts);
        let here = ModelAt::new(&params, &initial);
        let tension = match here.accelerations(&params, &initial, &still, &zero.external) {
            Ok(qdd) => model::tension(&params, &k, &qdd, &zero.external),
            Err(_) => Vector3::repeat(f64::NAN),
        };
        Self {
            params,
            state: initial,
            input_work: 0.0,
            tracks_input_work: true,
            tension,
            load: *here.load_motion(),
            here: Some(here),
            time: 0.0,
            steps: 0,
            pending: None,
            stepped: None,
        }
    }

    /// The same plant without the input work: nothing is integrated for it, and the energy
    /// balance reports it as NaN. For runs that only step and never read it (a benchmark): the
    /// input power is ~4 % of a step's instructions (docs/model.md 2.10).
    pub fn without_input_work(mut self) -> Self {
        self.tracks_input_work = false;
        self
    }

    /// [`Plant::step`] in parts, for a batch that steps many analytic plants together
    /// (`crate::episode`): checks the input and keeps it; [`step_together`] takes the RK4
    /// step, [`AnalyticPlant::finish_step`] the rest.
    pub fn begin_step(&mut self, input: &PlantInput, dt: f64) -> Result<(), PlantError> {
        if !input.is_finite() {
            return Err(PlantError::InputNotFinite {
                plant: "analytic",
                time: self.time,
            });
        }
        self.pending = Some((*input, dt));
        Ok(())
    }

    /// The rest of a step begun by [`AnalyticPlant::begin_step`] after [`step_together`]:
    /// the tension, the input work, the new state and its domain check.
    pub fn finish_step(&mut self) -> Result<(), PlantError> {
        let (input, dt) = self
            .pending
            .take()
            .expect("AnalyticPlant::finish_step follows AnalyticPlant::begin_step");
        let stepped = self
            .stepped
            .take()
            .expect("step_together steps every pending analytic plant");
        let Some(Stepped {
            state: next,
            there,
            load,
            work,
        }) = stepped
        else {
            return Err(PlantError::Diverged {
                plant: "analytic",
                time: self.time,
            });
        };
        let p = &self.params;
        let s0 = self.state;
        // Mean cable force over the step, by the load's momentum balance (same rule as rapier).
        self.tension = (load.velocity - self.load.velocity) * (p.load_mass / dt)
            - Vector3::z() * (p.load_mass * p.gravity)
            - input.external.load_force;
        self.here = there;
        self.load = load;
        self.input_work += work;
        self.state = next;
        self.steps += 1;
        self.time = self.steps as f64 * dt;
        self.check(&s0, dt)
    }

    /// The pending step's RK4 on its own (one lane).
    fn step_pending_alone(&mut self) {
        let (input, dt) = self.pending.as_ref().expect("a pending analytic step");
        let p = &self.params;
        let here = match self.here.take() {
            Some(here) => here,
            None => ModelAt::stage(p, &self.state),
        };
        let stepped = rk4(p, &self.state, &here, input, *dt, self.tracks_input_work);
        self.stepped = Some(stepped.ok().map(|(state, there, work)| Stepped {
            state,
            load: *there.load_motion(),
            there: Some(there),
            work,
        }));
    }

    /// Whether this plant's pending step can go in one [`Group`] with `lead`'s.
    fn steps_with(&self, lead: &AnalyticPlant) -> bool {
        self.tracks_input_work == lead.tracks_input_work
            && self.pending_dt() == lead.pending_dt()
            && self.params == lead.params
    }

    fn pending_input(&self) -> &PlantInput {
        &self.pending.as_ref().expect("a pending analytic step").0
    }

    fn pending_dt(&self) -> f64 {
        self.pending.as_ref().expect("a pending analytic step").1
    }

    fn check(&self, previous: &State, dt: f64) -> Result<(), PlantError> {
        super::check_domain(
            "analytic",
            self.time,
            &self.state,
            previous,
            dt,
            &self.load.velocity,
            self.input_work,
            Some(self.load.cos_pitch_and_swing),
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
        self.begin_step(input, dt)?;
        self.step_pending_alone();
        self.finish_step()
    }

    fn cable_tension(&self) -> Vector3<f64> {
        self.tension
    }

    fn load_position(&self) -> Vector3<f64> {
        self.load.position
    }

    fn load_velocity(&self) -> Vector3<f64> {
        self.load.velocity
    }

    fn analytic_mut(&mut self) -> Option<&mut AnalyticPlant> {
        Some(self)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Vector8;

    /// The group step as compiled for any processor (SSE2, which a processor without AVX
    /// runs; `tests/plants.rs` covers the one this processor runs) gives each of four plants
    /// in different motion under different inputs the bits of its step alone, over 300 steps.
    #[test]
    fn the_portable_group_step_is_each_plant_s_own() {
        // The paper's vehicle (assets/vehicles/paper_quad.toml), written out: the plant does not
        // read files.
        let p = Params {
            gravity: 9.81,
            uav_mass: 1.32,
            uav_inertia: Vector3::new(12.71e-3, 12.71e-3, 2.37e-3),
            arm_length: 0.225,
            torque_ratio: 0.016,
            max_rotor_thrust: 8.0,
            load_mass: 0.066,
            load_inertia: 1e-9,
            cable_length: 1.0,
            suspension_point: Vector3::new(-0.12, 0.0, -0.05),
            aero: crate::model::Aero::default(),
            shapes: Default::default(),
            form: Default::default(),
        };
        let hover = (p.uav_mass + p.load_mass) * p.gravity / 4.0;
        let mut alone: Vec<AnalyticPlant> = (0..3)
            .map(|i| {
                let mut q = Vector8::zeros();
                q[3] = 0.05 * i as f64;
                q[6] = 0.2 - 0.1 * i as f64;
                let mut qd = Vector8::zeros();
                qd[5] = 0.3 * i as f64;
                qd[7] = 0.4 - 0.2 * i as f64;
                AnalyticPlant::new(p.clone(), State::new(q, qd))
            })
            .collect();
        let mut together = alone.clone();
        for k in 0..300 {
            let inputs: Vec<PlantInput> = (0..3)
                .map(|i| {
                    let mut input = PlantInput {
                        rotor_thrusts: [hover * (1.0 + 0.01 * (k + i) as f64 % 0.07); 4],
                        ..PlantInput::default()
                    };
                    input.rotor_thrusts[i] *= 1.02;
                    input.external.load_force.y = 0.5 * i as f64;
                    input
                })
                .collect();
            for (plant, input) in together.iter_mut().zip(&inputs) {
                plant.begin_step(input, 1e-3).unwrap();
            }
            // Three plants: the fourth lane repeats the first.
            let mut refs: Vec<&mut AnalyticPlant> = together.iter_mut().collect();
            step_group_lanes(&mut refs, &[0, 1, 2]);
            for (i, input) in inputs.iter().enumerate() {
                alone[i].step(input, 1e-3).unwrap();
                together[i].finish_step().unwrap();
                let (a, b) = (alone[i].state(), together[i].state());
                assert_eq!(a.q.map(f64::to_bits), b.q.map(f64::to_bits), "{i} at {k}");
                assert_eq!(a.qdot.map(f64::to_bits), b.qdot.map(f64::to_bits));
                assert_eq!(
                    alone[i].tension.map(f64::to_bits),
                    together[i].tension.map(f64::to_bits)
                );
                assert_eq!(alone[i].load, together[i].load);
                assert_eq!(
                    alone[i].input_work.to_bits(),
                    together[i].input_work.to_bits()
                );
            }
        }
    }
}
