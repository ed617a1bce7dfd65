//! Recorded disturbances (docs/disturbances.md 7): a force (and torque) time series on the load
//! or the UAV, and a wind time series at the UAV, read from CSV by the config and linearly
//! interpolated here. A force acts over each step as the mean of the interpolated series over
//! the step (the exact integral of the piecewise-linear series divided by the step), so the
//! impulse it delivers does not depend on the step, as for a push.

use nalgebra::{Matrix3, SVector, Vector3};

use super::PushTarget;
use crate::model::ExternalWrench;

/// A piecewise-linear time series of `N` channels. Times are non-decreasing; two equal times
/// make a jump. Zero before the first and after the last time for forces; held for wind.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeSeries<const N: usize> {
    /// Times [s].
    pub times: Vec<f64>,
    /// Values at those times.
    pub values: Vec<SVector<f64, N>>,
}

impl<const N: usize> TimeSeries<N> {
    /// The interpolated value at `t`; outside the table, the nearest end's value.
    pub fn at(&self, t: f64) -> SVector<f64, N> {
        let last = self.times.len() - 1;
        if t <= self.times[0] {
            return self.values[0];
        }
        if t >= self.times[last] {
            return self.values[last];
        }
        // The last knot at or before t: a jump (two equal times) takes its later value.
        let i = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let w = (t - t0) / (t1 - t0);
        self.values[i] + (self.values[i + 1] - self.values[i]) * w
    }

    /// `∫_a^b` of the series, zero outside `[t_first, t_last]`. The pieces that overlap
    /// `[a, b]` are found by bisection and only they are visited, so a step costs
    /// O(log rows + pieces in the step), not a walk over the whole table; the sum is the one a
    /// walk over every piece makes (the others add nothing), bit for bit.
    pub fn integral(&self, a: f64, b: f64) -> SVector<f64, N> {
        let mut sum = SVector::<f64, N>::zeros();
        // Pieces before `first` end at or before `a`.
        let first = self.times.partition_point(|&x| x <= a).saturating_sub(1);
        for i in first..self.times.len() - 1 {
            let (t0, t1) = (self.times[i], self.times[i + 1]);
            if t0 >= b {
                // This piece and every later one start at or after `b`.
                break;
            }
            let (lo, hi) = (a.max(t0), b.min(t1));
            if hi <= lo || t1 <= t0 {
                continue;
            }
            // Trapezoid of the linear piece over [lo, hi] (exact for a linear function).
            let at = |t: f64| {
                self.values[i] + (self.values[i + 1] - self.values[i]) * ((t - t0) / (t1 - t0))
            };
            sum += (at(lo) + at(hi)) * (0.5 * (hi - lo));
        }
        sum
    }
}

/// Axes a recorded force is given in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ForceFrame {
    /// Inertial NED.
    #[default]
    Ned,
    /// The UAV's body axes FRD (UAV forces only).
    Body,
}

/// A recorded force (channels fx, fy, fz [N]) and torque (tx, ty, tz [N·m], UAV only; zero
/// when the file has none) on one body.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedForce {
    /// The series: force then torque.
    pub series: TimeSeries<6>,
    /// The body it acts on.
    pub target: PushTarget,
    /// Its axes.
    pub frame: ForceFrame,
}

impl RecordedForce {
    /// Adds the mean force over the step `[t, t + dt)` to `w`; `r` is the UAV's `R_b^i` at the
    /// step's start (for body-axis forces and NED torques).
    pub fn add_to(&self, w: &mut ExternalWrench, t: f64, dt: f64, r: &Matrix3<f64>) {
        let (first, last) = (
            self.series.times[0],
            self.series.times[self.series.times.len() - 1],
        );
        if t + dt <= first || t >= last {
            return;
        }
        let mean = self.series.integral(t, t + dt) / dt;
        let force = Vector3::new(mean[0], mean[1], mean[2]);
        let torque = Vector3::new(mean[3], mean[4], mean[5]);
        match (self.target, self.frame) {
            (PushTarget::Load, _) => w.load_force += force,
            (PushTarget::Uav, ForceFrame::Ned) => {
                w.uav_force += force;
                // `ExternalWrench::uav_torque` is in body axes.
                w.uav_torque += r.transpose() * torque;
            }
            (PushTarget::Uav, ForceFrame::Body) => {
                w.uav_force += r * force;
                w.uav_torque += torque;
            }
        }
    }
}
