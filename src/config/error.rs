//! Errors in vehicle and scenario files: every one names the file, the field and the reason.

use std::path::{Path, PathBuf};
use thiserror::Error;

/// A vehicle or scenario file that cannot be used.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read (or is not a regular file, or is too large).
    #[error("{}: cannot read the file: {reason}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// Why: what the OS said, or which limit it breaks. (Kept in the message rather than as
        /// an error source, so an error chain prints it once.)
        reason: String,
    },
    /// The file is not valid TOML for its schema (toml names the field and line).
    #[error("{}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message (which names the key) and where, quoting at most an
        /// [`excerpt`] of the file.
        message: String,
    },
    /// A line of a data file (a CSV time series) that cannot be used.
    #[error("{}:{line}: {reason}", file.display())]
    Line {
        /// The file.
        file: PathBuf,
        /// Its line (1-based).
        line: u64,
        /// Why.
        reason: String,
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

    /// Finite and within the closed interval [lo, hi] (a plausible physical range).
    pub fn within(
        &self,
        field: &str,
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<f64, ConfigError> {
        self.finite(field, v)?;
        if v < lo || v > hi {
            return Err(self.fail(
                field,
                format!("{v} {unit} is outside the plausible range [{lo:e}, {hi:e}] {unit}"),
            ));
        }
        Ok(v)
    }

    /// Every component finite and at most `max` in magnitude.
    pub fn bounded_all<const N: usize>(
        &self,
        field: &str,
        v: &[f64; N],
        max: f64,
        unit: &str,
    ) -> Result<(), ConfigError> {
        for (i, x) in v.iter().enumerate() {
            self.within(&format!("{field}[{i}]"), *x, -max, max, unit)?;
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

/// Largest input file read [bytes]: scenario, vehicle and sweep files are a few kB.
pub const MAX_FILE_BYTES: u64 = 1 << 20;
/// Deepest nesting of arrays and inline tables accepted in a file or a `--set` value.
pub const MAX_NESTING: usize = 64;
/// Largest magnitude of a number anywhere in a file (a scenario has none near it; beyond it,
/// sums and squares of the value overflow).
pub const MAX_MAGNITUDE: f64 = 1e15;

/// Reads a whole text file, refusing what is not a regular file (a FIFO or a device would be
/// read for ever) and what is larger than [`MAX_FILE_BYTES`].
pub(crate) fn read_text(file: &Path) -> Result<String, ConfigError> {
    read_text_limited(file, MAX_FILE_BYTES)
}

/// [`read_text`] with another size limit.
pub(crate) fn read_text_limited(file: &Path, limit: u64) -> Result<String, ConfigError> {
    use std::io::Read;
    let fail = |reason: String| ConfigError::Read {
        file: file.to_path_buf(),
        reason,
    };
    let meta = std::fs::metadata(file).map_err(|e| fail(e.to_string()))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    if meta.len() > limit {
        return Err(fail(format!(
            "{} bytes, larger than the {limit}-byte limit of this kind of file",
            meta.len()
        )));
    }
    let mut text = String::new();
    std::fs::File::open(file)
        .and_then(|f| f.take(limit + 1).read_to_string(&mut text))
        .map_err(|e| fail(e.to_string()))?;
    if text.len() as u64 > limit {
        return Err(fail(format!(
            "larger than the {limit}-byte limit of this kind of file"
        )));
    }
    Ok(text)
}

/// The deepest nesting of `[`/`{` in TOML text, outside strings and comments (a guard against
/// input that would exhaust the parser's stack).
pub(crate) fn nesting_depth(text: &str) -> usize {
    let (mut depth, mut max) = (0usize, 0usize);
    let mut in_string: Option<char> = None;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (in_string, c) {
            (Some('"'), '\\') => {
                chars.next();
            }
            (Some(q), c) if c == q => in_string = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => in_string = Some(c),
            (None, '#') => {
                for n in chars.by_ref() {
                    if n == '\n' {
                        break;
                    }
                }
            }
            (None, '[' | '{') => {
                depth += 1;
                max = max.max(depth);
            }
            (None, ']' | '}') => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    max
}

/// Every number of a TOML value finite and at most [`MAX_MAGNITUDE`] in size; the error names
/// the dotted path of the first that is not.
pub(crate) fn check_numbers(file: &Path, v: &toml::Value, path: &str) -> Result<(), ConfigError> {
    let fail = |reason: String| ConfigError::Invalid {
        file: file.to_path_buf(),
        field: path.to_string(),
        reason,
    };
    match v {
        toml::Value::Float(x) if !x.is_finite() => {
            Err(fail(format!("must be a finite number, got {x}")))
        }
        toml::Value::Float(x) if x.abs() > MAX_MAGNITUDE => Err(fail(format!(
            "{x} is beyond any physical value (|x| ≤ {MAX_MAGNITUDE:e})"
        ))),
        toml::Value::Table(t) => t.iter().try_for_each(|(k, v)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            check_numbers(file, v, &p)
        }),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| check_numbers(file, v, &format!("{path}[{i}]"))),
        _ => Ok(()),
    }
}

/// Most characters of a file's content an error quotes ([`excerpt`]).
pub const MAX_EXCERPT_CHARS: usize = 40;

/// What an error may quote of a file's content: at most [`MAX_EXCERPT_CHARS`] characters of
/// `text`, escaped (control characters and quotes as `\n`, `\u{0}`, ...), with `…` when cut.
/// An input file may be anything readable (a scenario can name any path), so an error never
/// prints a whole line of it: pointed at a password or environment file, it shows no more than
/// this.
pub fn excerpt(text: &str) -> String {
    let mut out: String = text
        .chars()
        .take(MAX_EXCERPT_CHARS)
        .flat_map(char::escape_debug)
        .collect();
    if text.chars().nth(MAX_EXCERPT_CHARS).is_some() {
        out.push('…');
    }
    out
}

/// A parser's message made safe to print: every piece it quotes (in backticks or double
/// quotes: a key, a value, a column of the file) cut to an [`excerpt`], control characters
/// escaped, the whole at most 1000 characters.
pub(crate) fn sanitized(message: &str) -> String {
    let mut out = String::new();
    let mut quote: Option<char> = None;
    let mut piece = String::new();
    for c in message.trim_end().chars() {
        match quote {
            Some(q) if c == q => {
                out.push_str(&excerpt(&piece));
                out.push(c);
                piece.clear();
                quote = None;
            }
            Some(_) => piece.push(c),
            None if c == '`' || c == '"' => {
                out.push(c);
                quote = Some(c);
            }
            None if c.is_control() && c != '\n' => out.extend(c.escape_debug()),
            None => out.push(c),
        }
    }
    // An unclosed quote: its rest is a quoted piece too.
    out.push_str(&excerpt(&piece));
    if out.chars().count() > 1000 {
        out = out.chars().take(1000).collect::<String>() + "…";
    }
    out
}

/// A TOML syntax or schema error as a message that quotes none of the file: where (line and
/// column, when the parser knows the place in `text`) and the parser's reason, [`sanitized`].
/// (toml's own `Display` prints the offending line, which may be any file's content.)
pub(crate) fn toml_message(e: &toml::de::Error, text: Option<&str>) -> String {
    let place = e.span().zip(text).and_then(|(span, text)| {
        let before = text.get(..span.start)?;
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
        Some(format!("line {line}, column {column}: "))
    });
    match place {
        // A syntax error: toml's Display would quote the line; say where instead.
        Some(place) => format!("{place}{}", sanitized(e.message())),
        // A schema error (no source text to quote): its Display names the key (`in `mass``).
        None => sanitized(&e.to_string()),
    }
}

/// Reads and parses a TOML file into `T`, naming the file in every error.
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(file: &Path) -> Result<T, ConfigError> {
    let text = read_text(file)?;
    if nesting_depth(&text) > MAX_NESTING {
        return Err(ConfigError::Parse {
            file: file.to_path_buf(),
            message: format!("arrays or tables nested deeper than {MAX_NESTING} levels"),
        });
    }
    let value: toml::Table = toml::from_str(&text).map_err(|e| ConfigError::Parse {
        file: file.to_path_buf(),
        message: toml_message(&e, Some(&text)),
    })?;
    let value = toml::Value::Table(value);
    check_numbers(file, &value, "")?;
    T::deserialize(value).map_err(|e| ConfigError::Parse {
        file: file.to_path_buf(),
        message: toml_message(&e, None),
    })
}
