//! `uosl validate`: run the analytic model and the rapier world on the same scenario, with the
//! same inputs or the same controller, references, disturbance models and seeds, both assembled
//! by `crate::assemble` exactly as `simulate` would run them, and report how closely they agree,
//! over the whole run and window by window, and how each converges with the step size.

use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::assemble::{self, RunOptions};
use crate::config::{Drive, Scenario};
use crate::metrics::contact::{ContactLog, ContactMetrics};
use crate::plant::{PlantKind, RapierOptions};
use crate::record::{shared, Recorder, Sample, Tee, Trajectory};

/// Max and RMS of a difference over the compared samples.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct ErrorStats {
    /// Largest difference.
    pub max: f64,
    /// Root mean square difference.
    pub rms: f64,
}

impl ErrorStats {
    fn from(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let max = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let rms = (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt();
        Self { max, rms }
    }
}

/// Differences between two trajectories, at the sample times they share.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Differences {
    /// Number of compared samples.
    pub samples: usize,
    /// UAV CoM position, Euclidean norm [m].
    pub uav_position_m: ErrorStats,
    /// Euler angles, largest component (ψ wrapped) [rad].
    pub attitude_rad: ErrorStats,
    /// Swing angles, largest component [rad].
    pub swing_rad: ErrorStats,
    /// Load position, Euclidean norm [m].
    pub load_position_m: ErrorStats,
    /// UAV velocity, Euclidean norm [m/s].
    pub uav_velocity_m_s: ErrorStats,
    /// Euler rates, largest component [rad/s].
    pub attitude_rates_rad_s: ErrorStats,
    /// Swing rates, largest component [rad/s].
    pub swing_rates_rad_s: ErrorStats,
    /// Scalar tension `n·F_t`, mean over the step before each sample [N].
    pub tension_n: ErrorStats,
    /// Load velocity, Euclidean norm [m/s].
    pub load_velocity_m_s: ErrorStats,
    /// Rotor thrusts applied from each sample on, largest rotor [N].
    pub rotor_thrusts_n: ErrorStats,
}

impl Differences {
    /// Largest angle difference (attitude or swing) [rad].
    pub fn max_angle(&self) -> f64 {
        self.attitude_rad.max.max(self.swing_rad.max)
    }
    /// Largest position difference (UAV or load) [m].
    pub fn max_position(&self) -> f64 {
        self.uav_position_m.max.max(self.load_position_m.max)
    }
}

/// The differences of two samples at the same time, one value per [`Differences`] field.
fn sample_differences(sa: &Sample, sb: &Sample) -> [f64; 10] {
    let dq = sa.state.q - sb.state.q;
    let dv = sa.state.qdot - sb.state.qdot;
    let maxabs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let df: Vec<f64> = (0..4)
        .map(|i| sa.rotor_thrusts[i] - sb.rotor_thrusts[i])
        .collect();
    [
        dq.fixed_rows::<3>(0).norm(),
        maxabs(&[
            dq[3],
            dq[4],
            uosl_controllers::kinematics::wrap_angle(dq[5]),
        ]),
        maxabs(&[dq[6], dq[7]]),
        (sa.load_position - sb.load_position).norm(),
        dv.fixed_rows::<3>(0).norm(),
        maxabs(&[dv[3], dv[4], dv[5]]),
        maxabs(&[dv[6], dv[7]]),
        sa.tension() - sb.tension(),
        (sa.load_velocity - sb.load_velocity).norm(),
        maxabs(&df),
    ]
}

fn differences(pairs: &[(&Sample, &Sample)]) -> Differences {
    let mut cols: [Vec<f64>; 10] = Default::default();
    for (sa, sb) in pairs {
        for (c, d) in cols.iter_mut().zip(sample_differences(sa, sb)) {
            c.push(d);
        }
    }
    Differences {
        samples: cols[0].len(),
        uav_position_m: ErrorStats::from(&cols[0]),
        attitude_rad: ErrorStats::from(&cols[1]),
        swing_rad: ErrorStats::from(&cols[2]),
        load_position_m: ErrorStats::from(&cols[3]),
        uav_velocity_m_s: ErrorStats::from(&cols[4]),
        attitude_rates_rad_s: ErrorStats::from(&cols[5]),
        swing_rates_rad_s: ErrorStats::from(&cols[6]),
        tension_n: ErrorStats::from(&cols[7]),
        load_velocity_m_s: ErrorStats::from(&cols[8]),
        rotor_thrusts_n: ErrorStats::from(&cols[9]),
    }
}

/// Compares `a` and `b` at every sample time they share (to 1e-9 s).
pub fn compare(a: &Trajectory, b: &Trajectory) -> Differences {
    differences(&shared(a, b))
}

/// The differences of `a` and `b` in one window of time.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct WindowDifferences {
    /// Window start [s].
    pub t_start: f64,
    /// Window end [s].
    pub t_end: f64,
    /// The differences over the window's samples.
    pub differences: Differences,
}

/// [`compare`] in `windows` equal windows of `duration` [s]: how the difference evolves.
pub fn compare_over_time(
    a: &Trajectory,
    b: &Trajectory,
    duration: f64,
    windows: usize,
) -> Vec<WindowDifferences> {
    let pairs = shared(a, b);
    let w = duration / windows.max(1) as f64;
    (0..windows.max(1))
        .map(|i| {
            let (t0, t1) = (i as f64 * w, (i + 1) as f64 * w);
            let last = i + 1 == windows.max(1);
            let inside: Vec<_> = pairs
                .iter()
                .filter(|(s, _)| s.time >= t0 - 1e-9 && (s.time < t1 - 1e-9 || last))
                .copied()
                .collect();
            WindowDifferences {
                t_start: t0,
                t_end: t1,
                differences: differences(&inside),
            }
        })
        .collect()
}

/// Energy bookkeeping of one run: residual `r(t) = E(t) − E(0) − W_inputs(t)`.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct EnergyDrift {
    /// Largest |r| over the run [J].
    pub max_abs_j: f64,
    /// r at the end [J].
    pub final_j: f64,
}

/// Energy residual of a trajectory.
pub fn energy_drift(t: &Trajectory) -> EnergyDrift {
    let Some(first) = t.samples.first() else {
        return EnergyDrift::default();
    };
    let e0 = first.energy.total();
    let r = |s: &Sample| s.energy.total() - e0 - s.input_work;
    EnergyDrift {
        max_abs_j: t.samples.iter().fold(0.0f64, |m, s| m.max(r(s).abs())),
        final_j: t.samples.last().map(r).unwrap_or(0.0),
    }
}

/// A finished run with its cost.
pub struct TimedRun {
    /// The samples.
    pub trajectory: Trajectory,
    /// Its contact metrics, for a run with contact (every step's contact, not only the grid's).
    pub contact: Option<ContactMetrics>,
    /// Wall time per step [µs].
    pub us_per_step: f64,
}

/// Runs `scenario` on one plant at step `dt`, sampling every `sample` s, assembled exactly as
/// `uosl simulate` would run it (its inputs or controller, sensors, disturbances, motors).
pub fn run_plant(scenario: &Scenario, kind: PlantKind, dt: f64, sample: f64) -> Result<TimedRun> {
    let o = RunOptions {
        plant: kind,
        controller: None,
        dt,
        sample,
        input_work: true,
    };
    let mut run = assemble::run(scenario, &o)?;
    let mut traj = Trajectory::default();
    let mut log = assemble::has_contact(scenario, kind).then(ContactLog::default);
    let start = Instant::now();
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut traj];
    if let Some(l) = log.as_mut() {
        recorders.push(l);
    }
    run.run(&mut Tee(recorders), &mut |_, _| {})
        .with_context(|| {
            format!(
                "{} on the {} plant at dt = {dt} s",
                scenario.file.display(),
                kind.name()
            )
        })?;
    let elapsed = start.elapsed().as_secs_f64();
    Ok(TimedRun {
        trajectory: traj,
        contact: log.map(|l| l.metrics()),
        us_per_step: elapsed * 1e6 / run.timing.steps.max(1) as f64,
    })
}

/// One row of the dt-convergence table: each plant against the converged reference.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ConvergenceRow {
    /// Step [s].
    pub dt: f64,
    /// Analytic plant vs reference.
    pub analytic: Differences,
    /// rapier plant vs reference.
    pub rapier: Differences,
    /// Analytic cost [µs/step].
    pub analytic_us_per_step: f64,
    /// rapier cost [µs/step].
    pub rapier_us_per_step: f64,
}

/// The converged reference of a deterministic scenario and how each plant approaches it.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceComparison {
    /// Step of the converged reference (analytic RK4) [s].
    pub reference_dt: f64,
    /// Analytic at `dt` vs the converged reference.
    pub analytic_vs_reference: Differences,
    /// rapier at `dt` vs the converged reference.
    pub rapier_vs_reference: Differences,
    /// Reference at `reference_dt` vs RK4 at twice that step: bounds the reference's own error.
    pub reference_self_check: Differences,
    /// The dt-convergence table.
    pub convergence: Vec<ConvergenceRow>,
}

/// A stretch of a run during which the cable is not taut.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SlackInterval {
    /// The first slack sample [s].
    pub start_s: f64,
    /// The first taut sample after it [s]; the run's last sample when it is still slack there.
    pub end_s: f64,
    /// Still slack at the end of the run (`end_s` is then the run's end, not a re-tension).
    pub open: bool,
}

impl SlackInterval {
    /// The re-tension time, if the cable came taut again.
    pub fn retension_s(&self) -> Option<f64> {
        (!self.open).then_some(self.end_s)
    }
}

/// Slack intervals of a run, from its samples: each stretch the cable is not taut.
pub fn slack_intervals(t: &Trajectory) -> Vec<SlackInterval> {
    let mut out: Vec<SlackInterval> = Vec::new();
    let mut slack = false;
    for s in &t.samples {
        let Some(c) = s.cable else { continue };
        if !c.taut && !slack {
            out.push(SlackInterval {
                start_s: s.time,
                end_s: s.time,
                open: true,
            });
            slack = true;
        } else if c.taut && slack {
            if let Some(last) = out.last_mut() {
                last.end_s = s.time;
                last.open = false;
            }
            slack = false;
        }
    }
    if let (Some(last), Some(end)) = (out.last_mut(), t.samples.last()) {
        if last.open {
            last.end_s = end.time;
        }
    }
    out
}

/// rapier minus analytic for one slack interval [ms].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IntervalDifference {
    /// Onset.
    pub onset_ms: f64,
    /// Re-tension; absent when either run is still slack at its end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub retension_ms: Option<f64>,
}

/// Time over which a re-tension is measured [s]: rapier's rope spreads its jerk over two or
/// three 1 ms steps (an overshoot its solver then corrects), the model's is instantaneous; both
/// are complete 5 ms after the last slack sample.
const JERK_WINDOW_S: f64 = 5e-3;

/// At each re-tension, over [`JERK_WINDOW_S`] from the last slack sample: the cable's impulse on
/// the load [N·s] (its momentum change less gravity and the external forces; the taut cable's
/// pull over the window, about 0.64 N × 5 ms, is included) and the energy the pair lost [J]
/// (`−(ΔE − ΔW)`, so the inputs' work over the window does not count).
fn jerks(t: &Trajectory, p: &crate::model::Params) -> Vec<[f64; 2]> {
    let s = &t.samples;
    let mut out = Vec::new();
    for i in 1..s.len() {
        let (Some(a), Some(b)) = (s[i - 1].cable, s[i].cable) else {
            continue;
        };
        if a.taut || !b.taut {
            continue;
        }
        let start = &s[i - 1];
        let Some(end) = s[i..]
            .iter()
            .find(|x| x.time >= start.time + JERK_WINDOW_S - 1e-9)
        else {
            continue;
        };
        let h = end.time - start.time;
        let dv = end.load_velocity - start.load_velocity;
        let free = nalgebra::Vector3::z() * p.gravity + start.external.load_force / p.load_mass;
        let impulse = ((dv - free * h) * p.load_mass).norm();
        let lost =
            -((end.energy.total() - start.energy.total()) - (end.input_work - start.input_work));
        out.push([impulse, lost]);
    }
    out
}

/// The largest load-position difference of two runs over `[t0, t1)` [m].
fn load_difference(a: &Trajectory, b: &Trajectory, t0: f64, t1: f64) -> f64 {
    shared(a, b)
        .iter()
        .filter(|(x, _)| x.time >= t0 - 1e-9 && x.time < t1 - 1e-9)
        .map(|(x, y)| (x.load_position - y.load_position).norm())
        .fold(0.0, f64::max)
}

/// The slack cable on both plants: the hybrid analytic model against rapier's rope, with the
/// rigid link beside them (docs/model.md 2.11).
#[derive(Clone, Debug, Serialize)]
pub struct SlackComparison {
    /// Slack intervals of the hybrid analytic plant.
    pub analytic_slack_s: Vec<SlackInterval>,
    /// Slack intervals of rapier's rope.
    pub rapier_slack_s: Vec<SlackInterval>,
    /// rapier minus analytic: onset and re-tension of each interval both have.
    pub interval_differences_ms: Vec<IntervalDifference>,
    /// At each re-tension of the hybrid plant, over 5 ms: the cable's impulse on the load
    /// [N·s] and the energy lost [J].
    pub analytic_jerks: Vec<[f64; 2]>,
    /// The same in rapier.
    pub rapier_jerks: Vec<[f64; 2]>,
    /// Largest load-position difference, rapier vs hybrid: before the first slack, from then to
    /// the first re-tension, after it, and over the whole run [m].
    pub load_position_m: [f64; 4],
    /// The same for the rigid-link analytic model against the hybrid one: what ignoring slack
    /// costs [m]. Absent for a scenario with surfaces, which a rigid link cannot fly (it has no
    /// contact, docs/contact.md 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rigid_load_position_m: Option<[f64; 4]>,
    /// Largest hook-load distance beyond the cable length in rapier [m] (the rope's stretch).
    pub rapier_max_stretch_m: f64,
}

fn slack_comparison(
    scenario: &Scenario,
    analytic: &TimedRun,
    rapier: &TimedRun,
    dt: f64,
    sample: f64,
) -> Result<SlackComparison> {
    let (a, r) = (&analytic.trajectory, &rapier.trajectory);
    let mut rigid_sc = scenario.clone();
    rigid_sc.plant.analytic.cable = crate::plant::AnalyticCable::Rigid;
    let rigid = if scenario.terrain.is_empty() && scenario.initial_load_position.is_none() {
        Some(run_plant(&rigid_sc, PlantKind::Analytic, dt, sample)?)
    } else {
        None
    };
    let (ia, ir) = (slack_intervals(a), slack_intervals(r));
    let first = ia.first().map(|i| i.start_s).unwrap_or(scenario.duration);
    let back = ia
        .first()
        .and_then(SlackInterval::retension_s)
        .unwrap_or(scenario.duration);
    let windows = |x: &Trajectory, y: &Trajectory| {
        [
            load_difference(x, y, 0.0, first),
            load_difference(x, y, first, back),
            load_difference(x, y, back, f64::INFINITY),
            load_difference(x, y, 0.0, f64::INFINITY),
        ]
    };
    let l = scenario.params.cable_length;
    Ok(SlackComparison {
        interval_differences_ms: ia
            .iter()
            .zip(&ir)
            .map(|(x, y)| IntervalDifference {
                onset_ms: (y.start_s - x.start_s) * 1e3,
                retension_ms: x
                    .retension_s()
                    .zip(y.retension_s())
                    .map(|(a, b)| (b - a) * 1e3),
            })
            .collect(),
        analytic_slack_s: ia,
        rapier_slack_s: ir,
        analytic_jerks: jerks(a, &scenario.params),
        rapier_jerks: jerks(r, &scenario.params),
        load_position_m: windows(r, a),
        rigid_load_position_m: rigid.map(|r| windows(&r.trajectory, a)),
        rapier_max_stretch_m: r
            .samples
            .iter()
            .filter_map(|s| s.cable)
            .map(|c| c.distance - l)
            .fold(0.0, f64::max),
    })
}

/// Contact on both plants (docs/contact.md 7): when the load lifted off and was set down on
/// each, and how far apart their loads were while carried.
#[derive(Clone, Debug, Serialize)]
pub struct ContactComparison {
    /// The hybrid analytic plant's contact metrics.
    pub analytic: ContactMetrics,
    /// rapier's.
    pub rapier: ContactMetrics,
    /// rapier minus analytic, lift-off [ms] (absent unless both lifted off).
    pub lift_off_ms: Option<f64>,
    /// rapier minus analytic, set-down [ms] (absent unless both set the load down).
    pub set_down_ms: Option<f64>,
    /// Largest load-position difference while carried, from the later lift-off to the earlier
    /// set-down (or the run's end) [m].
    pub carry_load_position_m: Option<f64>,
}

fn contact_comparison(a: &TimedRun, r: &TimedRun, duration: f64) -> Option<ContactComparison> {
    let (ca, cr) = (a.contact.clone()?, r.contact.clone()?);
    let diff = |x: Option<f64>, y: Option<f64>| x.zip(y).map(|(x, y)| (y - x) * 1e3);
    let carry = ca.lift_off_time_s.zip(cr.lift_off_time_s).map(|(x, y)| {
        let from = x.max(y);
        let to = match (ca.set_down_time_s, cr.set_down_time_s) {
            (Some(p), Some(q)) => p.min(q),
            (Some(p), None) | (None, Some(p)) => p,
            (None, None) => duration + 1.0,
        };
        load_difference(&a.trajectory, &r.trajectory, from, to)
    });
    Some(ContactComparison {
        lift_off_ms: diff(ca.lift_off_time_s, cr.lift_off_time_s),
        set_down_ms: diff(ca.set_down_time_s, cr.set_down_time_s),
        carry_load_position_m: carry,
        analytic: ca,
        rapier: cr,
    })
}

/// Everything `uosl validate` reports.
#[derive(Clone, Debug, Serialize)]
pub struct ValidationReport {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub file: String,
    /// Simulated time [s].
    pub duration: f64,
    /// Step used for the main comparison [s].
    pub dt: f64,
    /// rapier settings.
    pub rapier: RapierOptions,
    /// What drives both plants: `open_loop`, or the controller (with its switch).
    pub driver: String,
    /// rapier vs analytic at `dt`.
    pub rapier_vs_analytic: Differences,
    /// rapier vs analytic at `dt`, in ten equal windows of the run.
    pub over_time: Vec<WindowDifferences>,
    /// The converged reference and the convergence table; `None` when the scenario draws
    /// random numbers (turbulence, sensor noise), whose sequence is tied to the step. Its
    /// fields sit at the top level of `validation.json`.
    #[serde(flatten)]
    pub reference: Option<ReferenceComparison>,
    /// Why there is no reference, when there is none.
    pub no_reference_because: Option<String>,
    /// Energy residual of the analytic plant at `dt`.
    pub analytic_energy: EnergyDrift,
    /// Energy residual of the rapier plant at `dt`.
    pub rapier_energy: EnergyDrift,
    /// Analytic cost per step at `dt` [µs].
    pub analytic_us_per_step: f64,
    /// rapier cost per step at `dt` [µs].
    pub rapier_us_per_step: f64,
    /// The slack cable on both plants, when both can go slack (hybrid analytic, rapier rope).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slack: Option<SlackComparison>,
    /// Contact on both plants, when both have it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactComparison>,
    /// The paper's model against the richer world, for a vehicle with a rigid load or a cable
    /// with mass or stretch (docs/model_form.md 5).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_form: Option<ModelFormComparison>,
}

/// The paper's model against the richer world of the engine (docs/model_form.md 5): the
/// analytic plant flying the paper's model (what the main table compares), and rapier flying
/// the paper's model too, so that the engine's own difference from the analytic plant is told
/// apart from what the paper's model leaves out.
#[derive(Clone, Debug, Serialize)]
pub struct ModelFormComparison {
    /// What the vehicle has beyond the paper's model.
    pub richer: String,
    /// The paper's model of it: the suspended mass at the load's centre [kg]...
    pub paper_load_mass_kg: f64,
    /// ...on a cable of this length [m].
    pub paper_cable_length_m: f64,
    /// rapier with the richer bodies against rapier with the paper's model: what the paper's
    /// model leaves out, in one engine.
    pub engine: crate::model_form_study::ModelError,
    /// The analytic plant (the paper's model) against rapier with the richer bodies.
    pub analytic: crate::model_form_study::ModelError,
    /// rapier with the paper's model against the analytic plant: the engines' own difference.
    pub engines_paper_load_position_m: f64,
    /// The rigid load's largest tilt from upright in the richer run [deg].
    pub max_load_tilt_deg: Option<f64>,
    /// The cable's largest stretch in the richer run [m].
    pub max_stretch_m: Option<f64>,
}

/// Runs the whole validation of a scenario: both plants on the same inputs, or flying the same
/// controller, references, disturbance models and seeds (the sensors and random processes draw
/// the same sequence on both, since their draws depend on time only). An error, never a partial
/// run, when either plant cannot run the scenario as written (e.g. the analytic plant and the
/// roll bench).
pub fn validate(scenario: &Scenario, progress: &mut dyn FnMut(&str)) -> Result<ValidationReport> {
    let dt = scenario.dt();
    let sample = scenario.sample;
    progress("analytic and rapier at the scenario's dt");
    let analytic = run_plant(scenario, PlantKind::Analytic, dt, sample)?;
    let rapier = run_plant(scenario, PlantKind::Rapier, dt, sample)?;
    let slack = (assemble::slack_cable(scenario, PlantKind::Analytic)
        && assemble::slack_cable(scenario, PlantKind::Rapier))
    .then(|| {
        progress("slack cable: hybrid analytic vs rapier rope, and the rigid link");
        slack_comparison(scenario, &analytic, &rapier, dt, sample)
    })
    .transpose()?;
    let model_form = (!scenario.params.form.is_paper())
        .then(|| {
            progress("the paper's model on rapier");
            model_form_comparison(scenario, &analytic, &rapier, dt, sample)
        })
        .transpose()?;
    let (reference, no_reference_because) = if model_form.is_some() {
        (
            None,
            Some(
                "rapier flies the richer load and cable, the analytic plant the paper's model of \
                 them: their difference is the model's, not the step's (see the model-form \
                 section)"
                    .to_string(),
            ),
        )
    } else if scenario.is_deterministic() {
        (
            Some(reference_comparison(
                scenario, &analytic, &rapier, progress,
            )?),
            None,
        )
    } else {
        (
            None,
            Some(
                "the scenario draws random numbers (turbulence or sensor noise) step by step, so \
                 its solution does not converge as the step shrinks"
                    .to_string(),
            ),
        )
    };
    Ok(ValidationReport {
        scenario: scenario.name.clone(),
        file: scenario.file.display().to_string(),
        duration: scenario.duration,
        dt,
        rapier: scenario.plant.rapier,
        driver: assemble::label(scenario, None),
        rapier_vs_analytic: compare(&rapier.trajectory, &analytic.trajectory),
        over_time: compare_over_time(
            &rapier.trajectory,
            &analytic.trajectory,
            scenario.duration,
            10,
        ),
        reference,
        no_reference_because,
        analytic_energy: energy_drift(&analytic.trajectory),
        rapier_energy: energy_drift(&rapier.trajectory),
        analytic_us_per_step: analytic.us_per_step,
        rapier_us_per_step: rapier.us_per_step,
        contact: contact_comparison(&analytic, &rapier, scenario.duration),
        slack,
        model_form,
    })
}

/// The model-form section of `validate` (see [`ModelFormComparison`]).
fn model_form_comparison(
    scenario: &Scenario,
    analytic: &TimedRun,
    rapier: &TimedRun,
    dt: f64,
    sample: f64,
) -> Result<ModelFormComparison> {
    use crate::model_form_study::{describe, model_error, paper_twin};
    let twin = paper_twin(scenario);
    let paper_rapier = run_plant(&twin, PlantKind::Rapier, dt, sample)?;
    let samples = &rapier.trajectory.samples;
    let max_of = |f: &dyn Fn(&crate::plant::FormReport) -> Option<f64>| {
        samples
            .iter()
            .filter_map(|s| s.form.as_ref().and_then(f))
            .reduce(f64::max)
    };
    Ok(ModelFormComparison {
        richer: describe(scenario),
        paper_load_mass_kg: twin.params.load_mass,
        paper_cable_length_m: twin.params.cable_length,
        engine: model_error(&rapier.trajectory, &paper_rapier.trajectory),
        analytic: model_error(&rapier.trajectory, &analytic.trajectory),
        engines_paper_load_position_m: compare(&paper_rapier.trajectory, &analytic.trajectory)
            .load_position_m
            .max,
        max_load_tilt_deg: max_of(&|f| {
            f.load_attitude.map(|e| {
                let r = crate::model::kinematics::body_to_inertial(&e);
                r[(2, 2)].clamp(-1.0, 1.0).acos().to_degrees()
            })
        }),
        max_stretch_m: max_of(&|f| Some(f.cable_stretch)),
    })
}

/// The converged reference (analytic RK4 at dt/16) and the dt-convergence table at 4, 2, 1 and
/// 0.5 × dt, keeping the steps that divide the controller's period.
fn reference_comparison(
    scenario: &Scenario,
    analytic: &TimedRun,
    rapier: &TimedRun,
    progress: &mut dyn FnMut(&str),
) -> Result<ReferenceComparison> {
    let dt = scenario.dt();
    let ref_dt = dt / 16.0;
    // The reference is sampled on the finest grid of the table (dt/2), which contains every
    // other run's sample times.
    progress("reference (analytic RK4 at dt/16)");
    let reference = run_plant(scenario, PlantKind::Analytic, ref_dt, dt / 2.0)?;
    let reference_coarse = run_plant(scenario, PlantKind::Analytic, ref_dt * 2.0, dt / 2.0)?;
    let mut convergence = Vec::new();
    // Table samples on a grid that every step size divides.
    let conv_sample = 4.0 * dt * (scenario.sample / (4.0 * dt)).ceil();
    for factor in [4.0, 2.0, 1.0, 0.5] {
        let h = dt * factor;
        if let Drive::ClosedLoop(cl) = &scenario.drive {
            if crate::sim::sample_ratio(1.0 / cl.rate_hz, h).is_err() {
                continue;
            }
        }
        progress(&format!("convergence at dt = {:.3} ms", h * 1e3));
        let a = run_plant(scenario, PlantKind::Analytic, h, conv_sample)?;
        let r = run_plant(scenario, PlantKind::Rapier, h, conv_sample)?;
        convergence.push(ConvergenceRow {
            dt: h,
            analytic: compare(&a.trajectory, &reference.trajectory),
            rapier: compare(&r.trajectory, &reference.trajectory),
            analytic_us_per_step: a.us_per_step,
            rapier_us_per_step: r.us_per_step,
        });
    }
    Ok(ReferenceComparison {
        reference_dt: ref_dt,
        analytic_vs_reference: compare(&analytic.trajectory, &reference.trajectory),
        rapier_vs_reference: compare(&rapier.trajectory, &reference.trajectory),
        reference_self_check: compare(&reference_coarse.trajectory, &reference.trajectory),
        convergence,
    })
}

impl ValidationReport {
    /// The report as markdown.
    pub fn to_markdown(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(s, "# Validation: {} ({})\n", self.scenario, self.file);
        let reference = match &self.reference {
            Some(r) => format!(
                "reference: analytic RK4 at dt = {} ms (its own error ≤ {:.1e} m, {:.1e} rad)",
                r.reference_dt * 1e3,
                r.reference_self_check.max_position(),
                r.reference_self_check.max_angle(),
            ),
            None => format!(
                "no converged reference: {}",
                self.no_reference_because.as_deref().unwrap_or("")
            ),
        };
        let _ = writeln!(
            s,
            "{} s at dt = {} ms, driven by {} on both plants; rapier: {:?} cable, {} substeps, {} stabilization, {} PGS iterations, midpoint forces {}; {reference}.\n",
            self.duration,
            self.dt * 1e3,
            self.driver,
            self.rapier.cable,
            self.rapier.substeps,
            self.rapier.stabilization_iterations,
            self.rapier.pgs_iterations,
            self.rapier.midpoint_forces,
        );
        let _ = writeln!(s, "| quantity | rapier vs analytic max | RMS | analytic vs reference max | rapier vs reference max |");
        let _ = writeln!(s, "|---|---|---|---|---|");
        for (name, f, k) in ROWS {
            let a = f(&self.rapier_vs_analytic);
            let vs_ref = |d: fn(&ReferenceComparison) -> &Differences| {
                self.reference
                    .as_ref()
                    .map_or("–".to_string(), |r| format!("{:.3e}", f(d(r)).max * k))
            };
            let _ = writeln!(
                s,
                "| {name} | {:.3e} | {:.3e} | {} | {} |",
                a.max * k,
                a.rms * k,
                vs_ref(|r| &r.analytic_vs_reference),
                vs_ref(|r| &r.rapier_vs_reference),
            );
        }
        let _ = writeln!(s, "\nEnergy residual E(t) − E(0) − W_inputs(t): analytic max {:.3e} J (final {:.3e}); rapier max {:.3e} J (final {:.3e}).", self.analytic_energy.max_abs_j, self.analytic_energy.final_j, self.rapier_energy.max_abs_j, self.rapier_energy.final_j);
        let _ = writeln!(
            s,
            "Cost: analytic {:.2} µs/step, rapier {:.2} µs/step.\n",
            self.analytic_us_per_step, self.rapier_us_per_step
        );
        let _ = writeln!(
            s,
            "## rapier vs analytic over time (max difference in each window)\n"
        );
        let _ = writeln!(s, "| window [s] | load velocity [m/s] | swing [deg] | attitude [deg] | tension [N] | rotor thrust [N] |");
        let _ = writeln!(s, "|---|---|---|---|---|---|");
        for w in &self.over_time {
            let d = &w.differences;
            let _ = writeln!(
                s,
                "| {:.2}–{:.2} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |",
                w.t_start,
                w.t_end,
                d.load_velocity_m_s.max,
                d.swing_rad.max.to_degrees(),
                d.attitude_rad.max.to_degrees(),
                d.tension_n.max,
                d.rotor_thrusts_n.max,
            );
        }
        if let Some(c) = &self.slack {
            let _ = writeln!(
                s,
                "\n## Slack cable: hybrid analytic model vs rapier's rope\n"
            );
            let _ = writeln!(
                s,
                "| slack interval | analytic [s] | rapier [s] | rapier − analytic [ms] |"
            );
            let _ = writeln!(s, "|---|---|---|---|");
            let interval = |x: Option<&SlackInterval>| match x {
                Some(x) if x.open => {
                    format!("{:.4} – open until the end ({:.4})", x.start_s, x.end_s)
                }
                Some(x) => format!("{:.4} – {:.4}", x.start_s, x.end_s),
                None => "none".into(),
            };
            let intervals = c.analytic_slack_s.len().max(c.rapier_slack_s.len());
            for i in 0..intervals {
                let d = match c.interval_differences_ms.get(i) {
                    Some(d) => format!(
                        "{:+.1} / {}",
                        d.onset_ms,
                        d.retension_ms
                            .map(|x| format!("{x:+.1}"))
                            .unwrap_or_else(|| "—".into())
                    ),
                    None => "—".into(),
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {d} |",
                    i + 1,
                    interval(c.analytic_slack_s.get(i)),
                    interval(c.rapier_slack_s.get(i)),
                );
            }
            let fmt = |v: &[[f64; 2]]| {
                v.iter()
                    .map(|x| format!("{:.4} N·s, {:.4} J", x[0], x[1]))
                    .collect::<Vec<_>>()
                    .join("; ")
            };
            let _ = writeln!(s, "\nAt re-tension, over 5 ms (the cable's impulse on the load, the energy the pair lost): analytic {}; rapier {}. rapier's rope stretches at most {:.2e} m beyond l.\n", fmt(&c.analytic_jerks), fmt(&c.rapier_jerks), c.rapier_max_stretch_m);
            let _ = writeln!(
                s,
                "| load position, max difference [m] | before slack | slack | after | whole run |"
            );
            let _ = writeln!(s, "|---|---|---|---|---|");
            let row =
                |v: &[f64; 4]| format!("{:.2e} | {:.2e} | {:.2e} | {:.2e}", v[0], v[1], v[2], v[3]);
            let _ = writeln!(s, "| rapier rope vs hybrid | {} |", row(&c.load_position_m));
            if let Some(rigid) = &c.rigid_load_position_m {
                let _ = writeln!(s, "| rigid link vs hybrid | {} |", row(rigid));
            }
        }
        if let Some(c) = &self.contact {
            let _ = writeln!(
                s,
                "\n## Contact: the hybrid analytic plant's modes vs rapier's colliders\n"
            );
            let _ = writeln!(
                s,
                "| event | analytic | rapier | rapier − analytic |\n|---|---|---|---|"
            );
            let t = |x: Option<f64>| x.map_or("none".into(), |x| format!("{x:.3} s"));
            let ms = |x: Option<f64>| x.map_or("—".into(), |x| format!("{x:+.1} ms"));
            let _ = writeln!(
                s,
                "| lift-off | {} | {} | {} |",
                t(c.analytic.lift_off_time_s),
                t(c.rapier.lift_off_time_s),
                ms(c.lift_off_ms)
            );
            let _ = writeln!(
                s,
                "| set-down | {} | {} | {} |",
                t(c.analytic.set_down_time_s),
                t(c.rapier.set_down_time_s),
                ms(c.set_down_ms)
            );
            let v =
                |x: Option<f64>, unit: &str| x.map_or("—".into(), |x| format!("{x:.4} {unit}"));
            let _ = writeln!(
                s,
                "| peak pull around the lift | {} | {} | |",
                v(c.analytic.peak_lift_tension_n, "N"),
                v(c.rapier.peak_lift_tension_n, "N")
            );
            let _ = writeln!(
                s,
                "| touchdown speed | {} | {} | |",
                v(c.analytic.touchdown_speed_m_s, "m/s"),
                v(c.rapier.touchdown_speed_m_s, "m/s")
            );
            let _ = writeln!(
                s,
                "| deepest penetration | {:.2e} m | {:.2e} m | |",
                c.analytic.max_penetration_m, c.rapier.max_penetration_m
            );
            if let Some(d) = c.carry_load_position_m {
                let _ = writeln!(
                    s,
                    "\nLoad position while carried (lift-off to set-down), largest difference: {d:.2e} m."
                );
            }
        }
        if let Some(m) = &self.model_form {
            let _ = writeln!(
                s,
                "\n## The paper's model against the richer world\n\nrapier flies {}; the paper's model of it is a {:.4} kg point load on an inextensible massless cable of {:.4} m.\n",
                m.richer, m.paper_load_mass_kg, m.paper_cable_length_m
            );
            let _ = writeln!(s, "| against the richer rapier run | load position, max [m] | swing, max [deg] | passes 1 cm at | passes 1° at | swing RMS ratio |\n|---|---|---|---|---|---|");
            let at = |x: Option<f64>| x.map_or("never".into(), |t| format!("{t:.2} s"));
            for (name, e) in [
                ("the paper's model on rapier", &m.engine),
                ("the paper's model, analytic", &m.analytic),
            ] {
                let _ = writeln!(
                    s,
                    "| {name} | {:.3e} | {:.3} | {} | {} | {:.3} |",
                    e.load_position_m,
                    e.swing_deg,
                    at(e.first_1cm_s),
                    at(e.first_1deg_s),
                    e.swing_rms_ratio
                );
            }
            let _ = writeln!(
                s,
                "\nThe engines' own difference on the paper's model (rapier against analytic): {:.3e} m of load position.",
                m.engines_paper_load_position_m
            );
            if let Some(t) = m.max_load_tilt_deg {
                let _ = writeln!(s, "The rigid load tilts up to {t:.2}° from upright.");
            }
            if let Some(x) = m.max_stretch_m {
                let _ = writeln!(s, "The cable stretches up to {:.3} mm.", x * 1e3);
            }
        }
        let Some(r) = &self.reference else {
            return s;
        };
        let _ = writeln!(s, "\n## dt convergence (max error vs reference)\n");
        let _ = writeln!(s, "| dt [ms] | analytic pos [m] | analytic angle [deg] | rapier pos [m] | rapier angle [deg] | analytic µs/step | rapier µs/step |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for r in &r.convergence {
            let _ = writeln!(
                s,
                "| {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.2} | {:.2} |",
                r.dt * 1e3,
                r.analytic.max_position(),
                r.analytic.max_angle().to_degrees(),
                r.rapier.max_position(),
                r.rapier.max_angle().to_degrees(),
                r.analytic_us_per_step,
                r.rapier_us_per_step
            );
        }
        s
    }
}

const DEG: f64 = 180.0 / std::f64::consts::PI;
type Row = (&'static str, fn(&Differences) -> ErrorStats, f64);
/// The rows of the main table: name, field, unit factor.
const ROWS: [Row; 10] = [
    ("UAV position [m]", |d| d.uav_position_m, 1.0),
    ("Euler angles [deg]", |d| d.attitude_rad, DEG),
    ("swing angles [deg]", |d| d.swing_rad, DEG),
    ("load position [m]", |d| d.load_position_m, 1.0),
    ("load velocity [m/s]", |d| d.load_velocity_m_s, 1.0),
    ("UAV velocity [m/s]", |d| d.uav_velocity_m_s, 1.0),
    ("Euler rates [deg/s]", |d| d.attitude_rates_rad_s, DEG),
    ("swing rates [deg/s]", |d| d.swing_rates_rad_s, DEG),
    ("tension n·F_t [N]", |d| d.tension_n, 1.0),
    ("rotor thrusts [N]", |d| d.rotor_thrusts_n, 1.0),
];

/// rapier against analytic for one vehicle of a team (docs/team.md 7.2).
#[derive(Clone, Debug, Serialize)]
pub struct VehicleDifferences {
    /// The vehicle.
    pub vehicle: usize,
    /// Largest UAV position difference [m].
    pub position_max_m: f64,
    /// Largest attitude difference [deg] (each Euler angle, wrapped).
    pub attitude_max_deg: f64,
    /// Largest swing-angle difference [deg].
    pub swing_max_deg: f64,
    /// Largest difference of its cable's force on the load [N] (after t = 0).
    pub tension_max_n: f64,
}

/// rapier against analytic at one step.
#[derive(Clone, Debug, Serialize)]
pub struct TeamDifferences {
    /// Step [s].
    pub dt: f64,
    /// Largest load position difference [m].
    pub load_position_max_m: f64,
    /// Each vehicle's.
    pub vehicles: Vec<VehicleDifferences>,
}

/// `uosl validate` of a team (docs/team.md 7.2): the two plants on the same run, vehicle by
/// vehicle, at the scenario's step and at half of it (rapier's error is of first order in the
/// step, so the gap should halve).
#[derive(Clone, Debug, Serialize)]
pub struct TeamValidation {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub file: String,
    /// Simulated time [s].
    pub duration: f64,
    /// Number of vehicles.
    pub vehicles: usize,
    /// What drives the team.
    pub driver: String,
    /// At the scenario's step, then at half of it.
    pub rapier_vs_analytic: Vec<TeamDifferences>,
    /// The gaps' ratio of the load position (step over half step): about 2 at first order.
    pub load_gap_ratio: f64,
    /// Analytic cost per step at the scenario's step [µs].
    pub analytic_us_per_step: f64,
    /// rapier cost per step at the scenario's step [µs].
    pub rapier_us_per_step: f64,
}

/// A team's samples on `kind` at step `dt` (the scenario's sample grid), and its cost per step
/// [µs].
fn team_samples(
    sc: &Scenario,
    kind: PlantKind,
    dt: f64,
) -> Result<(Vec<crate::record::TeamSample>, String, f64)> {
    let o = crate::assemble::RunOptions {
        plant: kind,
        dt,
        ..crate::assemble::RunOptions::of(sc)
    };
    let mut run = assemble::team_run(sc, &o)?;
    let label = run.driver.label();
    let mut samples = Vec::new();
    let started = std::time::Instant::now();
    run.run(
        &mut |s| {
            samples.push(s);
            Ok(())
        },
        &mut |_, _| {},
    )
    .with_context(|| format!("{} on {} at dt = {dt}", sc.file.display(), kind.name()))?;
    let us = started.elapsed().as_secs_f64() * 1e6 / run.timing.steps.max(1) as f64;
    Ok((samples, label, us))
}

/// The two plants' samples compared.
fn team_differences(
    dt: f64,
    a: &[crate::record::TeamSample],
    r: &[crate::record::TeamSample],
) -> TeamDifferences {
    use uosl_controllers::kinematics::wrap_angle;
    let n = a.first().map_or(0, |s| s.states.len());
    let load_position_max_m = a
        .iter()
        .zip(r)
        .map(|(x, y)| (x.load_position - y.load_position).norm())
        .fold(0.0, f64::max);
    let vehicles = (0..n)
        .map(|i| {
            let mut d = VehicleDifferences {
                vehicle: i,
                position_max_m: 0.0,
                attitude_max_deg: 0.0,
                swing_max_deg: 0.0,
                tension_max_n: 0.0,
            };
            for (x, y) in a.iter().zip(r) {
                let (sa, sr) = (&x.states[i], &y.states[i]);
                d.position_max_m = d
                    .position_max_m
                    .max((sa.uav_position() - sr.uav_position()).norm());
                for k in 3..6 {
                    let e = wrap_angle(sa.q[k] - sr.q[k]).abs().to_degrees();
                    d.attitude_max_deg = d.attitude_max_deg.max(e);
                }
                for k in 6..8 {
                    let e = wrap_angle(sa.q[k] - sr.q[k]).abs().to_degrees();
                    d.swing_max_deg = d.swing_max_deg.max(e);
                }
                if x.step > 0 {
                    d.tension_max_n = d.tension_max_n.max((x.tensions[i] - y.tensions[i]).norm());
                }
            }
            d
        })
        .collect();
    TeamDifferences {
        dt,
        load_position_max_m,
        vehicles,
    }
}

/// Validates a team scenario (see [`TeamValidation`]).
pub fn validate_team(sc: &Scenario, progress: &mut dyn FnMut(&str)) -> Result<TeamValidation> {
    let dt = sc.dt();
    let mut rows = Vec::new();
    let (mut label, mut costs) = (String::new(), (0.0, 0.0));
    for (j, h) in [dt, dt / 2.0].into_iter().enumerate() {
        progress(&format!("analytic and rapier at dt = {h}"));
        let (a, l, ua) = team_samples(sc, PlantKind::Analytic, h)?;
        let (r, _, ur) = team_samples(sc, PlantKind::Rapier, h)?;
        if j == 0 {
            label = l;
            costs = (ua, ur);
        }
        rows.push(team_differences(h, &a, &r));
    }
    Ok(TeamValidation {
        scenario: sc.name.clone(),
        file: sc.file.display().to_string(),
        duration: sc.duration,
        vehicles: rows[0].vehicles.len(),
        driver: label,
        load_gap_ratio: rows[0].load_position_max_m / rows[1].load_position_max_m,
        rapier_vs_analytic: rows,
        analytic_us_per_step: costs.0,
        rapier_us_per_step: costs.1,
    })
}

impl TeamValidation {
    /// The report as markdown.
    pub fn to_markdown(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Validation of {} ({} vehicles, {}, {} s)\n",
            self.scenario, self.vehicles, self.driver, self.duration
        );
        let _ = writeln!(
            s,
            "rapier (N UAV bodies on N ropes) against the analytic team model (docs/team.md 2), \
             on the same run. Largest differences over the run:\n"
        );
        let _ = writeln!(
            s,
            "| dt [ms] | vehicle | UAV position [mm] | attitude [deg] | swing [deg] | cable force [N] |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|");
        for row in &self.rapier_vs_analytic {
            let _ = writeln!(
                s,
                "| {} | load | {:.4} | | | |",
                row.dt * 1e3,
                row.load_position_max_m * 1e3
            );
            for v in &row.vehicles {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.4} | {:.5} | {:.5} | {:.5} |",
                    row.dt * 1e3,
                    v.vehicle,
                    v.position_max_m * 1e3,
                    v.attitude_max_deg,
                    v.swing_max_deg,
                    v.tension_max_n
                );
            }
        }
        let _ = writeln!(
            s,
            "\nThe load's gap falls by {:.2}x when the step halves (rapier's error is of first \
             order in the step: about 2). Cost: analytic {:.2} µs/step, rapier {:.2} µs/step.",
            self.load_gap_ratio, self.analytic_us_per_step, self.rapier_us_per_step
        );
        s
    }
}
