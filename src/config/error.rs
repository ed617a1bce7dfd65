//! Errors in vehicle and scenario files: every one names the file, the field and the reason.

use std::path::{Path, PathBuf};
use thiserror::Error;

/// A vehicle or scenario file that cannot be used.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not valid TOML for its schema (toml names the field and line).
    #[error("{}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message, which names the key and shows the line.
        message: String,
    },
    /// A field has a value outside its range.
    #[error("{}: field `{field}`: {reason}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Dotted path of the field, e.g. `load.mass` or `inputs[2].t_end`.
        field: String,
        /// Why the value cannot be used.
        reason: String,
    },
}

/// Collects field checks for one file.
pub(crate) struct Checker<'a> {
    pub file: &'a Path,
}

impl Checker<'_> {
    pub fn fail(&self, field: impl Into<String>, reason: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            file: self.file.to_path_buf(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// Finite and strictly positive.
    pub fn positive(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        self.finite(field, v)?;
        if v <= 0.0 {
            return Err(self.fail(field, format!("must be > 0, got {v}")));
        }
        Ok(v)
    }

    /// Finite.
    pub fn finite(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        if !v.is_finite() {
            return Err(self.fail(field, format!("must be a finite number, got {v}")));
        }
        Ok(v)
    }

    /// Every component finite.
    pub fn finite_all<const N: usize>(&self, field: &str, v: &[f64; N]) -> Result<(), ConfigError> {
        for (i, x) in v.iter().enumerate() {
            self.finite(&format!("{field}[{i}]"), *x)?;
        }
        Ok(())
    }

    /// Segment times in a schedule must increase: `t` after `prev`.
    pub fn after(&self, field: &str, t: f64, prev: f64, what: &str) -> Result<(), ConfigError> {
        if t <= prev {
            return Err(self.fail(
                field,
                format!("{t} s does not come after the previous segment's {what} {prev} s"),
            ));
        }
        Ok(())
    }

    /// Finite and within the open interval (lo, hi).
    pub fn open_range(
        &self,
        field: &str,
        v: f64,
        lo: f64,
        hi: f64,
        why: &str,
    ) -> Result<f64, ConfigError> {
        self.finite(field, v)?;
        if v <= lo || v >= hi {
            return Err(self.fail(field, format!("{v} is outside ({lo}, {hi}): {why}")));
        }
        Ok(v)
    }
}

/// Reads a TOML file as a generic table (to be edited by `--set` before it is parsed).
pub(crate) fn read_table(file: &Path) -> Result<toml::Table, ConfigError> {
    read_toml(file)
}

/// Reads and parses a TOML file into `T`, naming the file in every error.
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(file: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|source| ConfigError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| ConfigError::Parse {
        file: file.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })
}
