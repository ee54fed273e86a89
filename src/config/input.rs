//! Reading TOML input files with every problem reported at once.
//!
//! serde stops at the first error, but a user fixing a model or scene file
//! wants the whole list: each unknown field (with its location), each
//! missing or mistyped field and each value that breaks a rule. So input
//! files are parsed to a [`toml::Table`] and read through a [`Table`]
//! cursor that records problems and keeps going. This is the one place
//! where we read fields by hand instead of deriving `Deserialize`, and that
//! is why.

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};

/// One thing wrong in an input file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Dotted path of the field, e.g. `sections[1].tendon_radius`.
    pub field: String,
    /// The offending value as written (empty when the field is missing).
    pub value: String,
    /// The rule the value breaks.
    pub rule: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.value.is_empty() {
            write!(f, "{}: {}", self.field, self.rule)
        } else {
            write!(f, "{} = {}: {}", self.field, self.value, self.rule)
        }
    }
}

/// A bad input file: unreadable, not TOML, or breaking rules.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{path}: not valid TOML: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The file parsed but some fields break rules.
    #[error("{}", format_problems(path, problems))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Every problem found.
        problems: Vec<Problem>,
    },
}

fn format_problems(path: &Path, problems: &[Problem]) -> String {
    let mut s = format!("{}: {} problem(s):", path.display(), problems.len());
    for p in problems {
        s.push_str(&format!("\n  {}: {p}", path.display()));
    }
    s
}

impl InputError {
    /// The problems, if this is an [`InputError::Invalid`].
    pub fn problems(&self) -> &[Problem] {
        match self {
            InputError::Invalid { problems, .. } => problems,
            _ => &[],
        }
    }
}

/// Read and parse a TOML file into a table.
pub fn read_toml(path: &Path) -> Result<toml::Table, InputError> {
    let text = std::fs::read(path).map_err(|source| InputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_toml(path, &text)
}

/// Parse TOML bytes (any bytes: invalid UTF-8 is an error, not a panic).
pub fn parse_toml(path: &Path, bytes: &[u8]) -> Result<toml::Table, InputError> {
    let text = std::str::from_utf8(bytes).map_err(|e| InputError::Syntax {
        path: path.to_path_buf(),
        message: format!("not UTF-8: {e}"),
    })?;
    text.parse::<toml::Table>().map_err(|e| InputError::Syntax {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', "\n    "),
    })
}

/// Collects problems while a file is read.
#[derive(Debug, Default)]
pub struct Problems {
    list: RefCell<Vec<Problem>>,
}

impl Problems {
    /// A new, empty collector.
    pub fn new() -> Self {
        Self::default()
    }

    /// Record a problem.
    pub fn push(
        &self,
        field: impl Into<String>,
        value: impl Into<String>,
        rule: impl Into<String>,
    ) {
        self.list.borrow_mut().push(Problem {
            field: field.into(),
            value: value.into(),
            rule: rule.into(),
        });
    }

    /// Number of problems so far.
    pub fn len(&self) -> usize {
        self.list.borrow().len()
    }

    /// True when no problem was recorded.
    pub fn is_empty(&self) -> bool {
        self.list.borrow().is_empty()
    }

    /// `Ok(value)` when nothing was recorded, else every problem.
    pub fn finish<T>(self, path: &Path, value: T) -> Result<T, InputError> {
        let list = self.list.into_inner();
        if list.is_empty() {
            Ok(value)
        } else {
            Err(InputError::Invalid {
                path: path.to_path_buf(),
                problems: list,
            })
        }
    }
}

/// A number for messages, in its shortest exact form: the fewest digits
/// that read back as the same `f64`, in exponent form when very small or
/// large (`1e-300`, not 300 digits; `0.02625`; `5.0`).
/// Non-finite numbers are spelt as in TOML (`nan`, `inf`, `-inf`).
pub fn num(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
    }
}

/// A short rendering of a TOML value for messages (numbers as [`num`]).
pub fn show(v: &toml::Value) -> String {
    let s = short(v);
    if s.chars().count() > 60 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(57).map_or(s.len(), |c| c.0)]
        )
    } else {
        s
    }
}

/// [`show`] before the cut to 60 characters.
fn short(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("{s:?}"),
        toml::Value::Float(x) => num(*x),
        toml::Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(short).collect();
            format!("[{}]", parts.join(", "))
        }
        other => other.to_string(),
    }
}

/// A cursor over one TOML table that records problems and unknown keys.
pub struct Table<'a> {
    probs: &'a Problems,
    prefix: String,
    table: &'a toml::Table,
    used: RefCell<BTreeSet<&'static str>>,
}

impl<'a> Table<'a> {
    /// The root table of a file.
    pub fn root(probs: &'a Problems, table: &'a toml::Table) -> Self {
        Self::new(probs, String::new(), table)
    }

    fn new(probs: &'a Problems, prefix: String, table: &'a toml::Table) -> Self {
        Self {
            probs,
            prefix,
            table,
            used: RefCell::new(BTreeSet::new()),
        }
    }

    /// The problem collector.
    pub fn problems(&self) -> &'a Problems {
        self.probs
    }

    /// Dotted path of `key` in this table.
    pub fn path(&self, key: &str) -> String {
        if self.prefix.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.prefix)
        }
    }

    /// Record a problem with field `key` of this table.
    pub fn problem(&self, key: &str, value: impl Into<String>, rule: impl Into<String>) {
        self.probs.push(self.path(key), value, rule);
    }

    /// True if `key` is present (and marks it known).
    pub fn has(&self, key: &'static str) -> bool {
        self.used.borrow_mut().insert(key);
        self.table.contains_key(key)
    }

    /// The raw value of `key`, if present (marks it known).
    pub fn raw(&self, key: &'static str) -> Option<&'a toml::Value> {
        self.used.borrow_mut().insert(key);
        self.table.get(key)
    }

    fn missing(&self, key: &str, what: &str) {
        self.problem(key, "", format!("missing required field ({what})"));
    }

    /// A float (integers accepted) that must be finite.
    pub fn opt_f64(&self, key: &'static str) -> Option<f64> {
        let v = self.raw(key)?;
        let x = match v {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            other => {
                self.problem(key, show(other), "must be a number");
                return None;
            }
        };
        if !x.is_finite() {
            self.problem(key, show(v), "must be finite");
            return None;
        }
        Some(x)
    }

    /// A required finite float.
    pub fn f64(&self, key: &'static str) -> Option<f64> {
        if !self.table.contains_key(key) {
            self.used.borrow_mut().insert(key);
            self.missing(key, "a number");
            return None;
        }
        self.opt_f64(key)
    }

    /// A required float that must be `> 0` (`strict`) or `≥ 0`.
    pub fn f64_min(&self, key: &'static str, strict: bool) -> Option<f64> {
        let x = self.f64(key)?;
        self.check_min(key, x, strict)
    }

    /// An optional float that must be `> 0` (`strict`) or `≥ 0`.
    pub fn opt_f64_min(&self, key: &'static str, strict: bool) -> Option<f64> {
        let x = self.opt_f64(key)?;
        self.check_min(key, x, strict)
    }

    fn check_min(&self, key: &str, x: f64, strict: bool) -> Option<f64> {
        if strict && x <= 0.0 {
            self.problem(key, num(x), "must be positive (> 0)");
            None
        } else if !strict && x < 0.0 {
            self.problem(key, num(x), "must not be negative (≥ 0)");
            None
        } else {
            Some(x)
        }
    }

    /// An optional non-negative integer.
    pub fn opt_usize(&self, key: &'static str) -> Option<usize> {
        let v = self.raw(key)?;
        match v {
            toml::Value::Integer(i) if *i >= 0 => Some(*i as usize),
            toml::Value::Integer(i) => {
                self.problem(key, i.to_string(), "must not be negative");
                None
            }
            other => {
                self.problem(key, show(other), "must be an integer");
                None
            }
        }
    }

    /// A required integer `≥ min`.
    pub fn usize_min(&self, key: &'static str, min: usize) -> Option<usize> {
        if !self.table.contains_key(key) {
            self.used.borrow_mut().insert(key);
            self.missing(key, "an integer");
            return None;
        }
        let n = self.opt_usize(key)?;
        if n < min {
            self.problem(key, n.to_string(), format!("must be at least {min}"));
            return None;
        }
        Some(n)
    }

    /// An optional string.
    pub fn opt_str(&self, key: &'static str) -> Option<&'a str> {
        match self.raw(key)? {
            toml::Value::String(s) => Some(s.as_str()),
            other => {
                self.problem(key, show(other), "must be a string");
                None
            }
        }
    }

    /// A required string.
    pub fn str(&self, key: &'static str) -> Option<&'a str> {
        if !self.table.contains_key(key) {
            self.used.borrow_mut().insert(key);
            self.missing(key, "a string");
            return None;
        }
        self.opt_str(key)
    }

    /// An optional string that must be one of `choices`.
    pub fn opt_choice(&self, key: &'static str, choices: &[&'static str]) -> Option<&'static str> {
        let s = self.opt_str(key)?;
        match choices.iter().find(|c| **c == s) {
            Some(c) => Some(c),
            None => {
                self.problem(
                    key,
                    format!("{s:?}"),
                    format!("must be one of {}", choices.join(", ")),
                );
                None
            }
        }
    }

    /// An optional array of exactly `N` finite numbers.
    pub fn opt_f64_array<const N: usize>(&self, key: &'static str) -> Option<[f64; N]> {
        let v = self.raw(key)?;
        self.f64_array_value::<N>(&self.path(key), v)
    }

    /// A required array of exactly `N` finite numbers.
    pub fn f64_array<const N: usize>(&self, key: &'static str) -> Option<[f64; N]> {
        if !self.table.contains_key(key) {
            self.used.borrow_mut().insert(key);
            self.missing(key, &format!("an array of {N} numbers"));
            return None;
        }
        self.opt_f64_array::<N>(key)
    }

    /// Read `v` (at dotted path `path`) as exactly `N` finite numbers.
    pub fn f64_array_value<const N: usize>(&self, path: &str, v: &toml::Value) -> Option<[f64; N]> {
        let bad = |rule: &str| {
            self.probs.push(path, show(v), rule.to_string());
            None
        };
        let toml::Value::Array(items) = v else {
            return bad(&format!("must be an array of {N} numbers"));
        };
        if items.len() != N {
            return bad(&format!(
                "must have exactly {N} numbers, has {}",
                items.len()
            ));
        }
        let mut out = [0.0; N];
        for (slot, item) in out.iter_mut().zip(items) {
            *slot = match item {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                _ => return bad(&format!("must be an array of {N} numbers")),
            };
            if !slot.is_finite() {
                return bad("every number must be finite");
            }
        }
        Some(out)
    }

    /// An optional sub-table.
    pub fn opt_table(&self, key: &'static str) -> Option<Table<'a>> {
        match self.raw(key)? {
            toml::Value::Table(t) => Some(Table::new(self.probs, self.path(key), t)),
            other => {
                self.problem(key, show(other), "must be a table");
                None
            }
        }
    }

    /// An array of tables (`[[key]]`); `None` and a problem if absent or mistyped.
    pub fn tables(&self, key: &'static str) -> Option<Vec<Table<'a>>> {
        let Some(v) = self.raw(key) else {
            self.missing(key, "an array of tables");
            return None;
        };
        let toml::Value::Array(items) = v else {
            self.problem(key, show(v), "must be an array of tables");
            return None;
        };
        let mut out = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            match item {
                toml::Value::Table(t) => out.push(Table::new(
                    self.probs,
                    format!("{}[{i}]", self.path(key)),
                    t,
                )),
                other => self.probs.push(
                    format!("{}[{i}]", self.path(key)),
                    show(other),
                    "must be a table",
                ),
            }
        }
        Some(out)
    }

    /// Report every key of this table that was never asked for.
    pub fn finish(&self) {
        let used = self.used.borrow();
        let known: Vec<&str> = used.iter().copied().collect();
        for key in self.table.keys() {
            if !used.contains(key.as_str()) {
                self.problem(
                    key,
                    show(&self.table[key]),
                    format!("unknown field (known fields here: {})", known.join(", ")),
                );
            }
        }
    }
}
