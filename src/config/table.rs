//! Time series in CSV files (recorded forces and wind, load trajectories): a header row naming
//! the columns, then one row of numbers per time. Read with the `csv` crate; every error names
//! the file and the line.

use std::path::Path;

use super::error::{excerpt, read_text_limited, ConfigError};

/// Largest time-series file read [bytes] (about a million rows).
pub const MAX_SERIES_BYTES: u64 = 64 << 20;
/// Most rows of one time series that `[limits] max_series_rows` may allow.
pub const MAX_SERIES_ROWS: u64 = 10_000_000;
/// Largest magnitude of a value in a time series (forces [N], positions [m], wind [m/s]).
pub const MAX_SERIES_VALUE: f64 = 1e6;

/// The columns a kind of series has: the time `t` first, then the required ones, then the
/// optional groups (each given whole or not at all).
pub(crate) struct SeriesColumns<'a> {
    pub required: &'a [&'a str],
    pub optional: &'a [&'a [&'a str]],
}

/// One row: its line in the file, `t`, the required values, then each optional group's values
/// (empty for a group the file lacks).
pub(crate) struct SeriesRow {
    pub t: f64,
    pub values: Vec<f64>,
    pub groups: Vec<Vec<f64>>,
}

fn line_error(file: &Path, line: u64, reason: impl Into<String>) -> ConfigError {
    ConfigError::Line {
        file: file.to_path_buf(),
        line,
        reason: reason.into(),
    }
}

/// Reads a series: `t` non-decreasing (two equal times make a jump, three are an error), at
/// least two and at most `max_rows` rows, every value a finite number of at most
/// [`MAX_SERIES_VALUE`], no column the kind does not have. `#` starts a comment line.
pub(crate) fn read_series(
    file: &Path,
    columns: &SeriesColumns,
    allow_jumps: bool,
    max_rows: u64,
) -> Result<Vec<SeriesRow>, ConfigError> {
    let text = read_text_limited(file, MAX_SERIES_BYTES)?;
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let head = reader.headers().map_err(|e| {
        line_error(
            file,
            1,
            format!(
                "cannot read the header: {}",
                super::error::sanitized(&e.to_string())
            ),
        )
    })?;
    let header_line = head.position().map(|p| p.line()).unwrap_or(1);
    let header: Vec<String> = head.iter().map(str::to_string).collect();
    let col = |name: &str| header.iter().position(|h| h == name);
    let known: Vec<&str> = std::iter::once("t")
        .chain(columns.required.iter().copied())
        .chain(columns.optional.iter().flat_map(|g| g.iter().copied()))
        .collect();
    for h in &header {
        if !known.contains(&h.as_str()) {
            return Err(line_error(
                file,
                header_line,
                format!(
                    "unknown column `{}`; the columns are {}",
                    excerpt(h),
                    known.join(", ")
                ),
            ));
        }
    }
    let t_col = col("t")
        .ok_or_else(|| line_error(file, header_line, "no `t` column (time [s]) in the header"))?;
    let mut required = Vec::with_capacity(columns.required.len());
    for name in columns.required {
        required.push(col(name).ok_or_else(|| {
            line_error(
                file,
                header_line,
                format!(
                    "missing column `{name}`; required: t, {}",
                    columns.required.join(", ")
                ),
            )
        })?);
    }
    let mut groups = Vec::with_capacity(columns.optional.len());
    for g in columns.optional {
        let found: Vec<Option<usize>> = g.iter().map(|n| col(n)).collect();
        match (
            found.iter().all(Option::is_some),
            found.iter().any(Option::is_some),
        ) {
            (true, _) => groups.push(found.into_iter().flatten().collect::<Vec<_>>()),
            (false, false) => groups.push(Vec::new()),
            (false, true) => {
                return Err(line_error(
                    file,
                    header_line,
                    format!("give all of the columns {} or none", g.join(", ")),
                ))
            }
        }
    }
    let mut rows: Vec<SeriesRow> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map(|p| p.line()).unwrap_or(0);
            line_error(
                file,
                line,
                format!(
                    "not a valid CSV row: {}",
                    super::error::sanitized(&e.to_string())
                ),
            )
        })?;
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        if rows.len() as u64 >= max_rows {
            return Err(line_error(
                file,
                line,
                format!(
                    "more than {max_rows} rows, the scenario's limits.max_series_rows (raise it, up to {MAX_SERIES_ROWS}, if you mean it)"
                ),
            ));
        }
        let number = |i: usize| -> Result<f64, ConfigError> {
            let field = record.get(i).unwrap_or("");
            let name = &header[i];
            let v: f64 = field.parse().map_err(|_| {
                line_error(
                    file,
                    line,
                    format!("`{name}` = `{}` is not a number", excerpt(field)),
                )
            })?;
            if !v.is_finite() {
                return Err(line_error(
                    file,
                    line,
                    format!("`{name}` is {v}, not a finite number"),
                ));
            }
            if v.abs() > MAX_SERIES_VALUE {
                return Err(line_error(
                    file,
                    line,
                    format!("`{name}` = {v} is beyond ±{MAX_SERIES_VALUE:e}"),
                ));
            }
            Ok(v)
        };
        let t = number(t_col)?;
        if t < 0.0 {
            return Err(line_error(file, line, format!("t = {t} s is negative")));
        }
        if let Some(prev) = rows.last() {
            if t < prev.t {
                return Err(line_error(
                    file,
                    line,
                    format!(
                        "t = {t} s is before the previous row's {} s: times must not decrease",
                        prev.t
                    ),
                ));
            }
            let jump = t == prev.t;
            if jump && !allow_jumps {
                return Err(line_error(
                    file,
                    line,
                    format!("t = {t} s repeats the previous row's time: times must increase"),
                ));
            }
            if jump && rows.len() >= 2 && rows[rows.len() - 2].t == t {
                return Err(line_error(
                    file,
                    line,
                    format!("t = {t} s appears three times: two equal times make a jump, three are ambiguous"),
                ));
            }
        }
        let values = required
            .iter()
            .map(|&i| number(i))
            .collect::<Result<_, _>>()?;
        let group_values = groups
            .iter()
            .map(|g| g.iter().map(|&i| number(i)).collect::<Result<Vec<_>, _>>())
            .collect::<Result<_, _>>()?;
        rows.push(SeriesRow {
            t,
            values,
            groups: group_values,
        });
    }
    if rows.len() < 2 {
        return Err(ConfigError::Read {
            file: file.to_path_buf(),
            reason: format!(
                "{} data row(s): a time series needs at least two",
                rows.len()
            ),
        });
    }
    Ok(rows)
}
