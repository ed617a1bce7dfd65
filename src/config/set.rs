//! `--set KEY=VALUE`: edits of a scenario's TOML table before it is parsed and validated.

use std::path::Path;

use super::error::{nesting_depth, ConfigError, MAX_NESTING};

/// Most dotted segments a `--set` key may have (the deepest scenario field has 4).
pub const MAX_KEY_SEGMENTS: usize = 16;
/// Longest `--set` value [bytes].
pub const MAX_VALUE_BYTES: usize = 1 << 16;

/// Sets `path` (dotted, e.g. `controller.velocity_gain` or `vehicle_overrides.load_mass`) in
/// `table` to `value`, parsed as a TOML value (`0.1`, `[1, 2, 3]`, `true`) or else taken as a
/// string (`literal`). Array elements are addressed as `inputs.0.t_end`.
pub fn set_path(
    file: &Path,
    table: &mut toml::Table,
    path: &str,
    value: &str,
) -> Result<(), ConfigError> {
    // An absurd key is named by its start only.
    let shown: String = if path.chars().count() > 80 {
        path.chars().take(80).chain("…".chars()).collect()
    } else {
        path.to_string()
    };
    let bad = |reason: String| ConfigError::Invalid {
        file: file.to_path_buf(),
        field: shown.clone(),
        reason,
    };
    if path.split('.').count() > MAX_KEY_SEGMENTS {
        return Err(bad(format!(
            "more than {MAX_KEY_SEGMENTS} dotted segments: no scenario field is that deep"
        )));
    }
    if value.len() > MAX_VALUE_BYTES || nesting_depth(value) > MAX_NESTING {
        return Err(bad(format!(
            "the value is longer than {MAX_VALUE_BYTES} bytes or nested deeper than {MAX_NESTING} levels"
        )));
    }
    let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let keys: Vec<&str> = path.split('.').collect();
    let (last, parents) = keys
        .split_last()
        .ok_or_else(|| bad("empty field path".into()))?;
    let mut node = toml::Value::Table(std::mem::take(table));
    {
        let mut cur = &mut node;
        for k in parents {
            cur = match cur {
                toml::Value::Table(t) => t
                    .entry(k.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new())),
                toml::Value::Array(a) => {
                    let i: usize = k
                        .parse()
                        .map_err(|_| bad(format!("`{k}` is not an array index")))?;
                    let n = a.len();
                    a.get_mut(i)
                        .ok_or_else(|| bad(format!("index {i} is past the array's {n} elements")))?
                }
                _ => return Err(bad(format!("`{k}` is inside a value that is not a table"))),
            };
        }
        match cur {
            toml::Value::Table(t) => {
                t.insert(last.to_string(), parsed);
            }
            toml::Value::Array(a) => {
                let i: usize = last
                    .parse()
                    .map_err(|_| bad(format!("`{last}` is not an array index")))?;
                let n = a.len();
                *a.get_mut(i)
                    .ok_or_else(|| bad(format!("index {i} is past the array's {n} elements")))? =
                    parsed;
            }
            _ => return Err(bad("the parent is not a table".into())),
        }
    }
    if let toml::Value::Table(t) = node {
        *table = t;
    }
    Ok(())
}
