//! The built-in controllers, by name: the one place that maps a name in a scenario file or on
//! the command line to a constructor. Adding a controller is a new file in `controllers/`
//! plus one line in [`REGISTRY`].

use std::fmt;

use uosl_controllers::baselines::{Backstepping, CascadedPid, Geometric, ThrustLimits};
use uosl_controllers::{CascadeController, CascadeGains, CascadeOptions, Controller, VehicleModel};

/// Builds a controller for the vehicle it believes in, with a scenario's options and limits.
type Build = fn(VehicleModel, &CascadeOptions) -> Box<dyn Controller>;

/// One built-in controller.
struct Entry {
    /// Its name in files, on the command line and in reports.
    name: &'static str,
    build: Build,
}

/// Every built-in controller. The first is the default of a `[controller]` table.
const REGISTRY: &[Entry] = &[
    Entry {
        name: "proposed",
        build: proposed,
    },
    Entry {
        name: "backstepping",
        build: backstepping,
    },
    Entry {
        name: "geometric",
        build: geometric,
    },
    Entry {
        name: "pid",
        build: pid,
    },
];

/// The paper's cascade controller (docs/controller.md).
fn proposed(v: VehicleModel, o: &CascadeOptions) -> Box<dyn Controller> {
    Box::new(CascadeController::new(v, CascadeGains::default(), *o))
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
fn backstepping(v: VehicleModel, o: &CascadeOptions) -> Box<dyn Controller> {
    let mut c = Backstepping::new(v, Default::default());
    c.limits = limits(o);
    c.outer_loops = o.outer_loops;
    Box::new(c)
}

/// Zeng & Sreenath's geometric controller (docs/baselines.md 2).
fn geometric(v: VehicleModel, o: &CascadeOptions) -> Box<dyn Controller> {
    let mut c = Geometric::new(v, Default::default());
    c.outer_loops = o.outer_loops;
    c.max_collective = o.max_collective;
    Box::new(c)
}

/// Cascaded PID (docs/baselines.md 4).
fn pid(v: VehicleModel, o: &CascadeOptions) -> Box<dyn Controller> {
    let mut c = CascadedPid::new(v, Default::default());
    c.limits = limits(o);
    c.outer_loops = o.outer_loops;
    Box::new(c)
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

    /// A fresh controller for the vehicle model `v`, with `options` (the proposed
    /// controller's options; the baselines take its limits and loop switch).
    pub fn build(self, v: VehicleModel, options: &CascadeOptions) -> Box<dyn Controller> {
        (REGISTRY[self.0].build)(v, options)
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
