//! Timing of a run: the step, the number of steps and the sample grid. Simulated time is always
//! `step_index · dt`, never a running sum.

/// Timing of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunTiming {
    /// Step [s].
    pub dt: f64,
    /// Number of steps.
    pub steps: u64,
    /// Record every this many steps.
    pub sample_every: u64,
}

impl RunTiming {
    /// Timing for `duration` seconds at `dt`, sampling every `sample` seconds.
    pub fn new(duration: f64, dt: f64, sample: f64) -> Result<Self, String> {
        let sample_every = sample_ratio(sample, dt)?;
        Ok(Self {
            dt,
            steps: (duration / dt).round() as u64,
            sample_every,
        })
    }
}

/// `period / dt` as a whole number of steps, or why not.
pub fn sample_ratio(period: f64, dt: f64) -> Result<u64, String> {
    let r = period / dt;
    let n = r.round();
    // Written so that NaN fails too (every comparison with NaN is false).
    if !(1.0..=1e15).contains(&n) || (r - n).abs() > 1e-6 * n {
        return Err(format!(
            "{period} s is not a whole multiple of the step dt = {dt} s"
        ));
    }
    Ok(n as u64)
}
