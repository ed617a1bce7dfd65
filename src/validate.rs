//! `uosl validate`: run the analytic model and the rapier world on the same input and report
//! how closely they agree, and how each converges with the step size.

use std::time::Instant;

use serde::Serialize;

use crate::model::Params;
use crate::plant::RapierOptions;
use crate::scenario::{PlantKind, Scenario};
use crate::sim::{run_open_loop, RunTiming, SimError, Trajectory};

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

/// Compares `a` and `b` at every sample time they share (to 1e-9 s).
pub fn compare(a: &Trajectory, b: &Trajectory) -> Differences {
    let mut cols: [Vec<f64>; 8] = Default::default();
    let (mut i, mut j) = (0, 0);
    while i < a.samples.len() && j < b.samples.len() {
        let (sa, sb) = (&a.samples[i], &b.samples[j]);
        if (sa.time - sb.time).abs() < 1e-9 {
            let dq = sa.state.q - sb.state.q;
            let dv = sa.state.qdot - sb.state.qdot;
            let maxabs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            cols[0].push(dq.fixed_rows::<3>(0).norm());
            cols[1].push(maxabs(&[
                dq[3],
                dq[4],
                uosl_controllers::kinematics::wrap_angle(dq[5]),
            ]));
            cols[2].push(maxabs(&[dq[6], dq[7]]));
            cols[3].push((sa.load_position - sb.load_position).norm());
            cols[4].push(dv.fixed_rows::<3>(0).norm());
            cols[5].push(maxabs(&[dv[3], dv[4], dv[5]]));
            cols[6].push(maxabs(&[dv[6], dv[7]]));
            cols[7].push(sa.tension() - sb.tension());
            i += 1;
            j += 1;
        } else if sa.time < sb.time {
            i += 1;
        } else {
            j += 1;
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
    }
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
    let r = |s: &crate::sim::Sample| s.energy.total() - e0 - s.input_work;
    EnergyDrift {
        max_abs_j: t.samples.iter().fold(0.0f64, |m, s| m.max(r(s).abs())),
        final_j: t.samples.last().map(r).unwrap_or(0.0),
    }
}

/// A finished run with its cost.
pub struct TimedRun {
    /// The samples.
    pub trajectory: Trajectory,
    /// Wall time per step [µs].
    pub us_per_step: f64,
}

/// Runs the scenario's open-loop inputs on one plant at `dt`, sampling every `sample` s.
pub fn run_plant(
    scenario: &Scenario,
    kind: PlantKind,
    params: &Params,
    rapier: &RapierOptions,
    dt: f64,
    sample: f64,
) -> Result<TimedRun, SimError> {
    let timing = RunTiming::new(scenario.spec.duration, dt, sample)
        .map_err(|e| SimError::Recorder(anyhow::anyhow!("{}: {e}", scenario.file.display())))?;
    let mut plant = crate::plant::build(kind, params, scenario.initial, rapier);
    let mut traj = Trajectory::default();
    let start = Instant::now();
    run_open_loop(
        plant.as_mut(),
        params,
        &scenario.inputs,
        &timing,
        &mut traj,
        &mut |_, _| {},
    )?;
    let elapsed = start.elapsed().as_secs_f64();
    Ok(TimedRun {
        trajectory: traj,
        us_per_step: elapsed * 1e6 / timing.steps.max(1) as f64,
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
    /// Step of the converged reference (analytic RK4) [s].
    pub reference_dt: f64,
    /// rapier vs analytic at `dt`.
    pub rapier_vs_analytic: Differences,
    /// Analytic at `dt` vs the converged reference.
    pub analytic_vs_reference: Differences,
    /// rapier at `dt` vs the converged reference.
    pub rapier_vs_reference: Differences,
    /// Reference at `reference_dt` vs RK4 at twice that step: bounds the reference's own error.
    pub reference_self_check: Differences,
    /// Energy residual of the analytic plant at `dt`.
    pub analytic_energy: EnergyDrift,
    /// Energy residual of the rapier plant at `dt`.
    pub rapier_energy: EnergyDrift,
    /// Analytic cost per step at `dt` [µs].
    pub analytic_us_per_step: f64,
    /// rapier cost per step at `dt` [µs].
    pub rapier_us_per_step: f64,
    /// The dt-convergence table.
    pub convergence: Vec<ConvergenceRow>,
}

/// Runs the whole validation of an open-loop scenario.
pub fn validate(
    scenario: &Scenario,
    progress: &mut dyn FnMut(&str),
) -> Result<ValidationReport, SimError> {
    let p = &scenario.params;
    let opts = scenario.spec.plant.rapier;
    let dt = scenario.dt();
    let sample = scenario.spec.output.sample;
    let ref_dt = dt / 16.0;
    // The reference is sampled on the finest grid of the table (dt/2), which contains every
    // other run's sample times.
    progress("reference (analytic RK4 at dt/16)");
    let reference = run_plant(scenario, PlantKind::Analytic, p, &opts, ref_dt, dt / 2.0)?;
    let reference_coarse = run_plant(
        scenario,
        PlantKind::Analytic,
        p,
        &opts,
        ref_dt * 2.0,
        dt / 2.0,
    )?;
    progress("analytic and rapier at the scenario's dt");
    let analytic = run_plant(scenario, PlantKind::Analytic, p, &opts, dt, sample)?;
    let rapier = run_plant(scenario, PlantKind::Rapier, p, &opts, dt, sample)?;
    let mut convergence = Vec::new();
    // Table samples on a grid that every step size divides.
    let conv_sample = 4.0 * dt * (sample / (4.0 * dt)).ceil();
    for factor in [4.0, 2.0, 1.0, 0.5] {
        let h = dt * factor;
        progress(&format!("convergence at dt = {:.3} ms", h * 1e3));
        let a = run_plant(scenario, PlantKind::Analytic, p, &opts, h, conv_sample)?;
        let r = run_plant(scenario, PlantKind::Rapier, p, &opts, h, conv_sample)?;
        convergence.push(ConvergenceRow {
            dt: h,
            analytic: compare(&a.trajectory, &reference.trajectory),
            rapier: compare(&r.trajectory, &reference.trajectory),
            analytic_us_per_step: a.us_per_step,
            rapier_us_per_step: r.us_per_step,
        });
    }
    Ok(ValidationReport {
        scenario: scenario.name().to_string(),
        file: scenario.file.display().to_string(),
        duration: scenario.spec.duration,
        dt,
        rapier: opts,
        reference_dt: ref_dt,
        rapier_vs_analytic: compare(&rapier.trajectory, &analytic.trajectory),
        analytic_vs_reference: compare(&analytic.trajectory, &reference.trajectory),
        rapier_vs_reference: compare(&rapier.trajectory, &reference.trajectory),
        reference_self_check: compare(&reference_coarse.trajectory, &reference.trajectory),
        analytic_energy: energy_drift(&analytic.trajectory),
        rapier_energy: energy_drift(&rapier.trajectory),
        analytic_us_per_step: analytic.us_per_step,
        rapier_us_per_step: rapier.us_per_step,
        convergence,
    })
}

impl ValidationReport {
    /// The report as markdown.
    pub fn to_markdown(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(s, "# Validation: {} ({})\n", self.scenario, self.file);
        let _ = writeln!(
            s,
            "{} s at dt = {} ms; rapier: {:?} cable, {} substeps, {} stabilization, {} PGS iterations, midpoint forces {}; reference: analytic RK4 at dt = {} ms (its own error ≤ {:.1e} m, {:.1e} rad).\n",
            self.duration,
            self.dt * 1e3,
            self.rapier.cable,
            self.rapier.substeps,
            self.rapier.stabilization_iterations,
            self.rapier.pgs_iterations,
            self.rapier.midpoint_forces,
            self.reference_dt * 1e3,
            self.reference_self_check.max_position(),
            self.reference_self_check.max_angle(),
        );
        let _ = writeln!(s, "| quantity | rapier vs analytic max | RMS | analytic vs reference max | rapier vs reference max |");
        let _ = writeln!(s, "|---|---|---|---|---|");
        const DEG: f64 = 180.0 / std::f64::consts::PI;
        type Row = (&'static str, fn(&Differences) -> ErrorStats, f64);
        let rows: [Row; 8] = [
            ("UAV position [m]", |d| d.uav_position_m, 1.0),
            ("Euler angles [deg]", |d| d.attitude_rad, DEG),
            ("swing angles [deg]", |d| d.swing_rad, DEG),
            ("load position [m]", |d| d.load_position_m, 1.0),
            ("UAV velocity [m/s]", |d| d.uav_velocity_m_s, 1.0),
            ("Euler rates [deg/s]", |d| d.attitude_rates_rad_s, DEG),
            ("swing rates [deg/s]", |d| d.swing_rates_rad_s, DEG),
            ("tension n·F_t [N]", |d| d.tension_n, 1.0),
        ];
        for (name, f, k) in rows {
            let a = f(&self.rapier_vs_analytic);
            let _ = writeln!(
                s,
                "| {name} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |",
                a.max * k,
                a.rms * k,
                f(&self.analytic_vs_reference).max * k,
                f(&self.rapier_vs_reference).max * k
            );
        }
        let _ = writeln!(s, "\nEnergy residual E(t) − E(0) − W_inputs(t): analytic max {:.3e} J (final {:.3e}); rapier max {:.3e} J (final {:.3e}).", self.analytic_energy.max_abs_j, self.analytic_energy.final_j, self.rapier_energy.max_abs_j, self.rapier_energy.final_j);
        let _ = writeln!(
            s,
            "Cost: analytic {:.2} µs/step, rapier {:.2} µs/step.\n",
            self.analytic_us_per_step, self.rapier_us_per_step
        );
        let _ = writeln!(s, "## dt convergence (max error vs reference)\n");
        let _ = writeln!(s, "| dt [ms] | analytic pos [m] | analytic angle [deg] | rapier pos [m] | rapier angle [deg] | analytic µs/step | rapier µs/step |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for r in &self.convergence {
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
