//! A controller wrapped in the load position loop (docs/controller.md 9): what flies
//! `load_position` references and trajectories with any controller.

use uosl_controllers::position::LoadPositionLoop;
use uosl_controllers::{Command, Controller, Estimate, Reference, VehicleModel};

/// `inner` flying the velocity reference that the position loop makes of a position reference.
pub struct PositionTracking {
    /// The controller.
    pub inner: Box<dyn Controller>,
    /// The position loop.
    pub position: LoadPositionLoop,
    /// The vehicle as the controller believes it is (for its load-position estimate).
    pub model: VehicleModel,
}

impl Controller for PositionTracking {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn update(&mut self, e: &Estimate, r: &Reference, dt: f64) -> Command {
        let r = self.position.velocity_reference(&self.model, e, r);
        self.inner.update(e, &r, dt)
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn feedforward_mass(&self) -> Option<f64> {
        self.inner.feedforward_mass()
    }
}
