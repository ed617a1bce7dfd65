//! Gains by name: every controller's gains can be set one at a time by the names users write in
//! a scenario's `[controller.gains]` (docs/controller.md 5.2), checked for length and sign here,
//! once, for every controller.

use core::fmt;

use nalgebra::{Vector2, Vector3};

/// What values a gain may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainBound {
    /// Strictly positive (a loop gain: zero or negative removes or inverts the feedback).
    Positive,
    /// Zero or positive (an integral gain: zero switches the integrator off).
    NonNegative,
}

/// One named gain of a controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainInfo {
    /// Its name in `[controller.gains]`.
    pub name: &'static str,
    /// Number of components (1 for a scalar, 2 per swing axis, 3 per axis).
    pub len: usize,
    /// Unit, for documentation and messages.
    pub unit: &'static str,
    /// What it multiplies.
    pub doc: &'static str,
    /// Allowed values.
    pub bound: GainBound,
}

/// Why a gain could not be set.
#[derive(Clone, Debug, PartialEq)]
pub enum GainError {
    /// The controller has no gain of that name.
    Unknown,
    /// The value has the wrong number of components.
    Length {
        /// Components expected.
        expected: usize,
        /// Components given.
        given: usize,
    },
    /// A component is not finite or violates the gain's bound.
    Bound {
        /// Index of the offending component.
        index: usize,
        /// Its value.
        value: f64,
        /// The bound.
        bound: GainBound,
    },
}

impl fmt::Display for GainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GainError::Unknown => f.write_str("unknown gain"),
            GainError::Length { expected, given } => {
                write!(f, "expected {expected} component(s), got {given}")
            }
            GainError::Bound {
                index,
                value,
                bound,
            } => {
                let want = match bound {
                    GainBound::Positive => "> 0",
                    GainBound::NonNegative => ">= 0",
                };
                write!(f, "component {index} is {value}, must be finite and {want}")
            }
        }
    }
}

/// A gain's storage: a scalar or a per-axis vector.
pub trait GainValue {
    /// Number of components.
    const LEN: usize;
    /// Sets it from exactly `LEN` numbers.
    fn assign(&mut self, v: &[f64]);
}

impl GainValue for f64 {
    const LEN: usize = 1;
    fn assign(&mut self, v: &[f64]) {
        *self = v[0];
    }
}

impl GainValue for Vector2<f64> {
    const LEN: usize = 2;
    fn assign(&mut self, v: &[f64]) {
        *self = Vector2::new(v[0], v[1]);
    }
}

impl GainValue for Vector3<f64> {
    const LEN: usize = 3;
    fn assign(&mut self, v: &[f64]) {
        *self = Vector3::new(v[0], v[1], v[2]);
    }
}

/// Checks `value` against `info` (length, then every component's bound).
pub fn check(info: &GainInfo, value: &[f64]) -> Result<(), GainError> {
    if value.len() != info.len {
        return Err(GainError::Length {
            expected: info.len,
            given: value.len(),
        });
    }
    for (index, &x) in value.iter().enumerate() {
        let ok = x.is_finite()
            && match info.bound {
                GainBound::Positive => x > 0.0,
                GainBound::NonNegative => x >= 0.0,
            };
        if !ok {
            return Err(GainError::Bound {
                index,
                value: x,
                bound: info.bound,
            });
        }
    }
    Ok(())
}

/// A controller's gains, settable by name.
pub trait Tunable {
    /// Every gain, in documentation order.
    const GAINS: &'static [GainInfo];
    /// Sets the gain `name` after checking it against its [`GainInfo`].
    fn set_gain(&mut self, name: &str, value: &[f64]) -> Result<(), GainError>;
}

/// Implements [`Tunable`] for a gains struct from a table of `"name" => field: len, bound,
/// "unit", "doc";` rows (the tests set every gain at its declared length, so a wrong `len`
/// fails them).
macro_rules! tunable {
    ($ty:ty { $( $name:literal => $field:ident : $len:literal, $bound:ident, $unit:literal, $doc:literal; )* }) => {
        impl $crate::gains::Tunable for $ty {
            const GAINS: &'static [$crate::gains::GainInfo] = &[
                $( $crate::gains::GainInfo {
                    name: $name,
                    len: $len,
                    unit: $unit,
                    doc: $doc,
                    bound: $crate::gains::GainBound::$bound,
                }, )*
            ];
            fn set_gain(&mut self, name: &str, value: &[f64]) -> Result<(), $crate::gains::GainError> {
                let info = Self::GAINS
                    .iter()
                    .find(|g| g.name == name)
                    .ok_or($crate::gains::GainError::Unknown)?;
                $crate::gains::check(info, value)?;
                match name {
                    $( $name => {
                        debug_assert_eq!($len, $crate::gains::len_of(&self.$field));
                        $crate::gains::GainValue::assign(&mut self.$field, value)
                    } )*
                    _ => unreachable!("every name of GAINS has an arm"),
                }
                Ok(())
            }
        }
    };
}
pub(crate) use tunable;

/// Components of a gain's storage (checks the tables of [`tunable!`]).
pub fn len_of<T: GainValue>(_: &T) -> usize {
    T::LEN
}
