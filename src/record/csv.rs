//! `trajectory.csv`: one row per sample, columns named as in EQUATIONS.md (DESIGN.md 5).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::AtomicFile;
use crate::sim::{Recorder, Sample};

/// The leading columns, fixed by the CLI contract (SI units, radians).
pub const STATE_COLUMNS: [&str; 20] = [
    "t",
    "x_q",
    "y_q",
    "z_q",
    "phi",
    "theta",
    "psi",
    "alpha",
    "beta",
    "x_q_dot",
    "y_q_dot",
    "z_q_dot",
    "phi_dot",
    "theta_dot",
    "psi_dot",
    "alpha_dot",
    "beta_dot",
    "xp_x",
    "xp_y",
    "xp_z",
];

/// Further columns: cable force on the load (inertial) and its scalar `n·F_t`, energies, input
/// work and rotor thrusts.
pub const EXTRA_COLUMNS: [&str; 12] = [
    "tension_x",
    "tension_y",
    "tension_z",
    "tension",
    "energy_kinetic",
    "energy_potential",
    "energy_total",
    "input_work",
    "f1",
    "f2",
    "f3",
    "f4",
];

/// Controller internals (closed loop; empty in open loop): desired attitude and swing [rad],
/// collective `F_l` [N], body torque [N·m], tension estimate (on the load, NED) [N], thrust
/// vector after the constraint [N], and 1 when a guard or a limit engaged.
pub const COMMAND_COLUMNS: [&str; 17] = [
    "phi_d",
    "theta_d",
    "psi_d",
    "alpha_d",
    "beta_d",
    "collective",
    "tau_x",
    "tau_y",
    "tau_z",
    "tension_est_x",
    "tension_est_y",
    "tension_est_z",
    "thrust_x",
    "thrust_y",
    "thrust_z",
    "tension_est",
    "saturated",
];

/// Streams samples to `trajectory.csv`, renamed into place by [`CsvRecorder::finish`].
pub struct CsvRecorder {
    file: AtomicFile,
    path: PathBuf,
}

impl CsvRecorder {
    /// Starts `path` and writes the header.
    pub fn create(path: &Path) -> anyhow::Result<Self> {
        let mut file = AtomicFile::create(path)?;
        let header: Vec<&str> = STATE_COLUMNS
            .iter()
            .chain(EXTRA_COLUMNS.iter())
            .chain(COMMAND_COLUMNS.iter())
            .copied()
            .collect();
        writeln!(file.writer(), "{}", header.join(","))
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self {
            file,
            path: path.to_path_buf(),
        })
    }

    /// Completes the file.
    pub fn finish(self) -> anyhow::Result<PathBuf> {
        self.file.finish()
    }
}

impl Recorder for CsvRecorder {
    fn record(&mut self, s: &Sample) -> anyhow::Result<()> {
        let w = self.file.writer();
        let mut row = String::with_capacity(640);
        use std::fmt::Write as _;
        let _ = write!(row, "{}", s.time);
        for v in s.state.q.iter().chain(s.state.qdot.iter()) {
            let _ = write!(row, ",{v}");
        }
        for v in s.load_position.iter().chain(s.cable_force.iter()) {
            let _ = write!(row, ",{v}");
        }
        let _ = write!(
            row,
            ",{},{},{},{},{}",
            s.tension(),
            s.energy.kinetic,
            s.energy.potential,
            s.energy.total(),
            s.input_work
        );
        for f in &s.rotor_thrusts {
            let _ = write!(row, ",{f}");
        }
        match &s.command {
            Some(c) => {
                let est = c.tension_estimate;
                let e = est.unwrap_or_default();
                let vals = [
                    c.attitude_desired.x,
                    c.attitude_desired.y,
                    c.attitude_desired.z,
                    c.swing_desired.x,
                    c.swing_desired.y,
                    c.collective,
                    c.body_torque.x,
                    c.body_torque.y,
                    c.body_torque.z,
                    e.x,
                    e.y,
                    e.z,
                    c.thrust_vector.x,
                    c.thrust_vector.y,
                    c.thrust_vector.z,
                ];
                for v in vals {
                    let _ = write!(row, ",{v}");
                }
                match c.tension_scalar(&s.state.swing_angles()) {
                    Some(t) => {
                        let _ = write!(row, ",{t}");
                    }
                    None => row.push(','),
                }
                let _ = write!(row, ",{}", u8::from(c.saturated));
            }
            None => row.push_str(&",".repeat(COMMAND_COLUMNS.len())),
        }
        row.push('\n');
        w.write_all(row.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}
