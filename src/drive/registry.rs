//! The built-in controllers, by name: the one place that maps a name in a scenario file or on
//! the command line to a constructor. Adding a controller is a new file in `controllers/`
//! plus one line in [`REGISTRY`].

use std::fmt;

use uosl_controllers::baselines::{
    Backstepping, BacksteppingGains, CascadedPid, Geometric, GeometricGains, PidGains, ThrustLimits,
};
use uosl_controllers::gains::{GainInfo, Tunable};
use uosl_controllers::position::{LoadPositionLoop, PositionGains};
use uosl_controllers::{CascadeController, CascadeGains, CascadeOptions, Controller, VehicleModel};

use super::position::PositionTracking;

/// Gains set by name: `(name, components)` pairs, checked against a controller's table.
pub type NamedGains = Vec<(String, Vec<f64>)>;

/// What a controller is built from: the vehicle it believes in, the scenario's options and
/// limits, its gains by name (validated by the config against [`ControllerKind::gains`]) and
/// whether the reference is a load position (then a position loop wraps it).
#[derive(Clone, Copy, Debug)]
pub struct ControllerSetup<'a> {
    /// The vehicle as the controller believes it is (`[controller.model]`).
    pub model: VehicleModel,
    /// Options of the proposed controller; the baselines take its limits and loop switch.
    pub options: &'a CascadeOptions,
    /// Gains by name; the rest keep their defaults.
    pub gains: &'a [(String, Vec<f64>)],
    /// Wrap the controller in the load position loop (docs/controller.md 9).
    pub position_loop: bool,
}

/// Builds a controller from its setup; fails only on a gain its table does not accept.
type Build = fn(&ControllerSetup) -> Result<Box<dyn Controller>, String>;

/// One built-in controller.
struct Entry {
    /// Its name in files, on the command line and in reports.
    name: &'static str,
    /// Its gains by name, with units (the position loop's come on top).
    gains: &'static [GainInfo],
    build: Build,
}

/// Every built-in controller. The first is the default of a `[controller]` table.
const REGISTRY: &[Entry] = &[
    Entry {
        name: "proposed",
        gains: CascadeGains::GAINS,
        build: proposed,
    },
    Entry {
        name: "backstepping",
        gains: BacksteppingGains::GAINS,
        build: backstepping,
    },
    Entry {
        name: "geometric",
        gains: GeometricGains::GAINS,
        build: geometric,
    },
    Entry {
        name: "pid",
        gains: PidGains::GAINS,
        build: pid,
    },
];

/// `defaults` with the setup's gains set by name (the position loop's are skipped here).
fn tuned<T: Tunable>(mut gains: T, values: &[(String, Vec<f64>)]) -> Result<T, String> {
    for (name, v) in values {
        if PositionGains::GAINS.iter().any(|g| g.name == name) {
            continue;
        }
        gains
            .set_gain(name, v)
            .map_err(|e| format!("{name}: {e}"))?;
    }
    Ok(gains)
}

/// The paper's cascade controller (docs/controller.md).
fn proposed(s: &ControllerSetup) -> Result<Box<dyn Controller>, String> {
    let g = tuned(CascadeGains::default(), s.gains)?;
    Ok(Box::new(CascadeController::new(s.model, g, *s.options)))
}

/// The limits the point-mass baselines share with the proposed controller.
fn limits(o: &CascadeOptions) -> ThrustLimits {
    ThrustLimits {
        max_collective: o.max_collective,
        min_collective: o.min_collective,
        max_tilt: o.max_tilt,
    }
}

/// Offset-agnostic backstepping (docs/baselines.md 1).
fn backstepping(s: &ControllerSetup) -> Result<Box<dyn Controller>, String> {
    let mut c = Backstepping::new(s.model, tuned(BacksteppingGains::default(), s.gains)?);
    c.limits = limits(s.options);
    c.outer_loops = s.options.outer_loops;
    Ok(Box::new(c))
}

/// Zeng & Sreenath's geometric controller (docs/baselines.md 2).
fn geometric(s: &ControllerSetup) -> Result<Box<dyn Controller>, String> {
    let mut c = Geometric::new(s.model, tuned(GeometricGains::default(), s.gains)?);
    c.outer_loops = s.options.outer_loops;
    c.max_collective = s.options.max_collective;
    Ok(Box::new(c))
}

/// Cascaded PID (docs/baselines.md 4).
fn pid(s: &ControllerSetup) -> Result<Box<dyn Controller>, String> {
    let mut c = CascadedPid::new(s.model, tuned(PidGains::default(), s.gains)?);
    c.limits = limits(s.options);
    c.outer_loops = s.options.outer_loops;
    Ok(Box::new(c))
}

/// A built-in controller, by its place in the registry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ControllerKind(usize);

impl ControllerKind {
    /// The paper's controller.
    pub const PROPOSED: Self = Self(0);

    /// Every built-in controller, in registry order.
    pub fn all() -> impl Iterator<Item = Self> {
        (0..REGISTRY.len()).map(Self)
    }

    /// The controller called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        REGISTRY.iter().position(|e| e.name == name).map(Self)
    }

    /// Its name in files and reports.
    pub fn name(self) -> &'static str {
        REGISTRY[self.0].name
    }

    /// A fresh controller built from `setup`, wrapped in the position loop when asked.
    pub fn build(self, setup: &ControllerSetup) -> Result<Box<dyn Controller>, String> {
        let inner = (REGISTRY[self.0].build)(setup)?;
        if !setup.position_loop {
            return Ok(inner);
        }
        let mut position = LoadPositionLoop::default();
        for (name, v) in setup.gains {
            if PositionGains::GAINS.iter().any(|g| g.name == name) {
                position
                    .gains
                    .set_gain(name, v)
                    .map_err(|e| format!("{name}: {e}"))?;
            }
        }
        Ok(Box::new(PositionTracking {
            inner,
            position,
            model: setup.model,
        }))
    }

    /// Every gain this controller takes by name: its own, then the position loop's.
    pub fn gains(self) -> impl Iterator<Item = &'static GainInfo> {
        REGISTRY[self.0]
            .gains
            .iter()
            .chain(PositionGains::GAINS.iter())
    }

    /// Checks one named gain: known to this controller, of the right length and sign.
    pub fn check_gain(self, name: &str, value: &[f64]) -> Result<(), String> {
        let info = self.gains().find(|g| g.name == name).ok_or_else(|| {
            format!(
                "`{self}` has no gain `{name}`; its gains are {}",
                self.gains().map(|g| g.name).collect::<Vec<_>>().join(", ")
            )
        })?;
        uosl_controllers::gains::check(info, value).map_err(|e| format!("{e} [{}]", info.unit))
    }

    /// The names, for messages: `proposed, backstepping, ...`.
    pub fn names() -> String {
        REGISTRY
            .iter()
            .map(|e| e.name)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s).ok_or_else(|| {
            format!(
                "unknown controller `{s}`, expected one of {}",
                Self::names()
            )
        })
    }
}

impl<'de> serde::Deserialize<'de> for ControllerKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl serde::Serialize for ControllerKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}
