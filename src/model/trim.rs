//! The hover trim: the collective and body torque that hold the vehicle still with its load
//! hanging straight down.

use nalgebra::Vector3;

use super::kinematics::body_to_inertial;
use super::{Params, State};

/// Hover trim at `state`'s attitude: collective thrust `(m_q+m_p) g` [N, up] and the body
/// torque `−L × R_i^b (m_p g e3)` that cancels the hanging load's torque. At level attitude this
/// is `G_η = m_p g [−l_y, l_x, 0]` (docs/model.md 2.5, docs/conventions.md 1.4).
pub fn hover_trim(p: &Params, state: &State) -> (f64, Vector3<f64>) {
    let r = body_to_inertial(&state.attitude());
    let pull_on_uav = r.transpose() * Vector3::z() * (p.load_mass * p.gravity);
    (
        p.total_mass() * p.gravity,
        -p.suspension_point.cross(&pull_on_uav),
    )
}
