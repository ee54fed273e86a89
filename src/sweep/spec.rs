//! `--vary FIELD=A..B[:STEPS]`: parsing the flag and applying a value at a
//! dotted path of the scene's TOML table, before the scene is validated.
//!
//! A path is a dotted list of keys with optional array indices:
//! `pipe.radius`, `truth.tendon_radius_scale`, `truth.link_offset[1]`,
//! `gait.cycles[0].samples`. The path must exist in the scene (an error
//! naming it otherwise). The target must be a number or an array of
//! numbers; an array without an index has every element set (so a
//! per-section list stays per-section). An integer target only takes whole
//! numbers.
//!
//! Values: `A..B:STEPS` (STEPS evenly spaced values from A to B inclusive;
//! without `:STEPS`, every whole number for an integer field and 5 values
//! otherwise), or a list `V1,V2,...` (one value is a list of one).

use std::fmt;
use std::str::FromStr;

use super::SweepError;

/// Default number of values of a float range without `:STEPS`.
pub const DEFAULT_STEPS: usize = 5;

/// Most values one `--vary` may produce.
pub const MAX_VALUES: usize = 100_000;

/// The values of a `--vary` flag as written (not yet checked against a scene).
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// `A..B[:STEPS]`.
    Range {
        /// First value.
        a: f64,
        /// Last value.
        b: f64,
        /// How many values (`None`: the default for the field's type).
        steps: Option<usize>,
    },
    /// `V1,V2,...`.
    List(Vec<f64>),
}

/// One `--vary FIELD=...` flag, parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct VaryArg {
    /// Dotted path into the scene.
    pub field: String,
    /// The values as written.
    pub values: Values,
}

/// A flag that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--vary {text:?}: {why} (expected FIELD=A..B[:STEPS] or FIELD=V1,V2,...)")]
pub struct VaryParseError {
    text: String,
    why: String,
}

fn number(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|x| x.is_finite())
}

impl FromStr for VaryArg {
    type Err = VaryParseError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let err = |why: &str| VaryParseError {
            text: text.to_string(),
            why: why.to_string(),
        };
        let (field, rhs) = text.split_once('=').ok_or_else(|| err("no `=`"))?;
        let field = field.trim();
        path(field).map_err(|e| err(&e))?;
        let rhs = rhs.trim();
        let values = if let Some((a, rest)) = rhs.split_once("..") {
            let (b, steps) = match rest.rsplit_once(':') {
                Some((b, n)) => {
                    let n: usize = n
                        .trim()
                        .parse()
                        .map_err(|_| err("STEPS must be a whole number"))?;
                    (b, Some(n))
                }
                None => (rest, None),
            };
            let a = number(a).ok_or_else(|| err("A is not a finite number"))?;
            let b = number(b).ok_or_else(|| err("B is not a finite number"))?;
            match steps {
                Some(0) => return Err(err("STEPS must be at least 1")),
                Some(1) if a != b => {
                    return Err(err("one step cannot span A..B: give FIELD=A for one value"));
                }
                Some(n) if n > MAX_VALUES => return Err(err("too many steps")),
                _ => {}
            }
            Values::Range { a, b, steps }
        } else {
            let list: Option<Vec<f64>> = rhs.split(',').map(number).collect();
            Values::List(list.ok_or_else(|| err("every value must be a finite number"))?)
        };
        Ok(VaryArg {
            field: field.to_string(),
            values,
        })
    }
}

impl fmt::Display for VaryArg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.values {
            Values::Range { a, b, steps } => {
                write!(f, "{}={a}..{b}", self.field)?;
                if let Some(n) = steps {
                    write!(f, ":{n}")?;
                }
                Ok(())
            }
            Values::List(v) => {
                let s: Vec<String> = v.iter().map(f64::to_string).collect();
                write!(f, "{}={}", self.field, s.join(","))
            }
        }
    }
}

/// One step of a path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// `key`.
    Key(String),
    /// `[i]`.
    Index(usize),
}

/// Split a dotted path into steps (`a.b[1].c` → `a`, `b`, `[1]`, `c`).
pub fn path(field: &str) -> Result<Vec<Step>, String> {
    if field.is_empty() {
        return Err("empty FIELD".into());
    }
    let mut steps = Vec::new();
    for part in field.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => part.split_at(i),
            None => (part, ""),
        };
        let bare = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
        if key.is_empty() || !key.chars().all(bare) {
            return Err(format!("bad FIELD {field:?}: {part:?} is not a key"));
        }
        steps.push(Step::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("bad FIELD {field:?}: unbalanced [ ]"))?;
            let i: usize = rest[1..close]
                .parse()
                .map_err(|_| format!("bad FIELD {field:?}: index must be a whole number"))?;
            steps.push(Step::Index(i));
            rest = &rest[close + 1..];
        }
    }
    Ok(steps)
}

fn missing(field: &str, at: &str, here: &toml::Value) -> SweepError {
    let known = match here {
        toml::Value::Table(t) => {
            let keys: Vec<&str> = t.keys().map(String::as_str).collect();
            format!("{at} has: {}", keys.join(", "))
        }
        toml::Value::Array(a) => format!("{at} has {} element(s)", a.len()),
        _ => format!("{at} is not a table or an array"),
    };
    SweepError::UnknownField {
        field: field.to_string(),
        detail: known,
    }
}

/// The value at `field` (which must exist).
pub fn lookup<'a>(table: &'a toml::Table, field: &str) -> Result<&'a toml::Value, SweepError> {
    let steps = path(field).map_err(SweepError::BadVary)?;
    let (first, rest) = steps.split_first().expect("a path has at least one step");
    let Step::Key(k) = first else {
        unreachable!("a path starts with a key")
    };
    let Some(mut here) = table.get(k) else {
        let keys: Vec<&str> = table.keys().map(String::as_str).collect();
        return Err(SweepError::UnknownField {
            field: field.to_string(),
            detail: format!("the scene has: {}", keys.join(", ")),
        });
    };
    let mut at = k.clone();
    for step in rest {
        let next = match (here, step) {
            (toml::Value::Table(t), Step::Key(k)) => t.get(k),
            (toml::Value::Array(a), Step::Index(i)) => a.get(*i),
            _ => None,
        };
        let Some(v) = next else {
            return Err(missing(field, &at, here));
        };
        match step {
            Step::Key(k) => at = format!("{at}.{k}"),
            Step::Index(i) => at = format!("{at}[{i}]"),
        }
        here = v;
    }
    Ok(here)
}

fn lookup_mut<'a>(table: &'a mut toml::Table, field: &str) -> Option<&'a mut toml::Value> {
    let steps = path(field).ok()?;
    let (first, rest) = steps.split_first()?;
    let Step::Key(k) = first else { return None };
    let mut here = table.get_mut(k)?;
    for step in rest {
        here = match (here, step) {
            (toml::Value::Table(t), Step::Key(k)) => t.get_mut(k)?,
            (toml::Value::Array(a), Step::Index(i)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(here)
}

/// Whether a target holds integers (and so takes only whole numbers).
fn target_kind(field: &str, v: &toml::Value) -> Result<bool, SweepError> {
    let not_number = || {
        SweepError::BadVary(format!(
            "--vary {field}: the scene's value {} is not a number or an array of numbers",
            crate::config::input::show(v)
        ))
    };
    match v {
        toml::Value::Integer(_) => Ok(true),
        toml::Value::Float(_) => Ok(false),
        toml::Value::Array(a) if !a.is_empty() => {
            let mut all_int = true;
            for x in a {
                match x {
                    toml::Value::Integer(_) => {}
                    toml::Value::Float(_) => all_int = false,
                    _ => return Err(not_number()),
                }
            }
            Ok(all_int)
        }
        _ => Err(not_number()),
    }
}

/// Round to 12 significant digits, so that `0.02 + 3 · 0.001` prints as
/// `0.023` and not `0.023000000000000003`.
fn tidy(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// A `--vary` checked against the scene: the field and its values.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Vary {
    /// Dotted path into the scene.
    pub field: String,
    /// The values, in order.
    pub values: Vec<f64>,
    /// The target holds integers.
    pub integer: bool,
}

/// Check a `--vary` against the scene's table and expand its values.
pub fn resolve(arg: &VaryArg, table: &toml::Table) -> Result<Vary, SweepError> {
    if arg.field == "seed" {
        return Err(SweepError::BadVary(
            "--vary seed: the seeds are set with --seeds and --first-seed".into(),
        ));
    }
    let target = lookup(table, &arg.field)?;
    let integer = target_kind(&arg.field, target)?;
    let values: Vec<f64> = match &arg.values {
        Values::List(v) => v.clone(),
        Values::Range { a, b, steps } => {
            let n = match steps {
                Some(n) => *n,
                None if integer => {
                    let n = (b - a).abs().round() + 1.0;
                    if n > MAX_VALUES as f64 {
                        return Err(SweepError::BadVary(format!(
                            "--vary {arg}: too many whole numbers; give :STEPS"
                        )));
                    }
                    n as usize
                }
                None if a == b => 1,
                None => DEFAULT_STEPS,
            };
            if n == 1 {
                vec![*a]
            } else {
                (0..n)
                    .map(|i| match i {
                        0 => *a,
                        i if i == n - 1 => *b,
                        i => tidy(a + (b - a) * i as f64 / (n - 1) as f64),
                    })
                    .collect()
            }
        }
    };
    if integer {
        if let Some(bad) = values.iter().find(|x| x.fract() != 0.0) {
            return Err(SweepError::BadVary(format!(
                "--vary {arg}: {} holds whole numbers ({}), but {bad} is not one",
                arg.field,
                crate::config::input::show(target)
            )));
        }
        if let Some(bad) = values.iter().find(|x| x.abs() > 9.0e15) {
            return Err(SweepError::BadVary(format!(
                "--vary {arg}: {bad} is too large for an integer field"
            )));
        }
    }
    Ok(Vary {
        field: arg.field.clone(),
        values,
        integer,
    })
}

fn scalar(x: f64, integer: bool) -> toml::Value {
    if integer {
        toml::Value::Integer(x as i64)
    } else {
        toml::Value::Float(x)
    }
}

/// Set `field` to `x` in `table` (a checked [`Vary`]'s field).
pub fn apply(table: &mut toml::Table, vary: &Vary, x: f64) -> Result<(), SweepError> {
    let target = lookup_mut(table, &vary.field).ok_or_else(|| SweepError::UnknownField {
        field: vary.field.clone(),
        detail: "not in the scene".into(),
    })?;
    match target {
        toml::Value::Array(a) => {
            for e in a.iter_mut() {
                *e = scalar(x, vary.integer);
            }
        }
        other => *other = scalar(x, vary.integer),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> toml::Table {
        "seed = 1\nname = \"x\"\n[pipe]\nradius = 0.02\n[gait]\nsamples_per_cycle = 100\n[truth]\nscale = [1.0, 1.0]\n[[gait.cycles]]\nsamples = 5\n"
            .parse()
            .unwrap()
    }

    #[test]
    fn parses_ranges_and_lists() {
        let v: VaryArg = "pipe.radius=0.02..0.03:3".parse().unwrap();
        assert_eq!(
            v.values,
            Values::Range {
                a: 0.02,
                b: 0.03,
                steps: Some(3)
            }
        );
        let v: VaryArg = "x=-1..-2".parse().unwrap();
        assert_eq!(
            v.values,
            Values::Range {
                a: -1.0,
                b: -2.0,
                steps: None
            }
        );
        let v: VaryArg = "a.b[2]=1,2.5".parse().unwrap();
        assert_eq!(v.values, Values::List(vec![1.0, 2.5]));
        for bad in [
            "x", "x=", "x=1..", "x=a..b", "x=1..2:0", "x=1..2:1", ".x=1", "x[=1", "x[a]=1",
        ] {
            assert!(bad.parse::<VaryArg>().is_err(), "{bad}");
        }
    }

    #[test]
    fn resolves_and_applies() {
        let mut t = table();
        let v = resolve(&"pipe.radius=0.02..0.03:3".parse().unwrap(), &t).unwrap();
        assert_eq!(v.values, vec![0.02, 0.025, 0.03]);
        apply(&mut t, &v, 0.025).unwrap();
        assert_eq!(t["pipe"]["radius"].as_float(), Some(0.025));

        let v = resolve(&"gait.samples_per_cycle=50..52".parse().unwrap(), &t).unwrap();
        assert_eq!(v.values, vec![50.0, 51.0, 52.0]);
        apply(&mut t, &v, 51.0).unwrap();
        assert_eq!(t["gait"]["samples_per_cycle"].as_integer(), Some(51));
        assert!(resolve(&"gait.samples_per_cycle=50..51:3".parse().unwrap(), &t).is_err());

        let v = resolve(&"truth.scale=0.9..1.1".parse().unwrap(), &t).unwrap();
        assert_eq!(v.values.len(), DEFAULT_STEPS);
        apply(&mut t, &v, 0.95).unwrap();
        assert_eq!(t["truth"]["scale"].as_array().unwrap().len(), 2);
        assert_eq!(t["truth"]["scale"][1].as_float(), Some(0.95));
        let v = resolve(&"truth.scale[1]=2".parse().unwrap(), &t).unwrap();
        apply(&mut t, &v, 2.0).unwrap();
        assert_eq!(t["truth"]["scale"][0].as_float(), Some(0.95));
        assert_eq!(t["truth"]["scale"][1].as_float(), Some(2.0));
        let v = resolve(&"gait.cycles[0].samples=7".parse().unwrap(), &t).unwrap();
        apply(&mut t, &v, 7.0).unwrap();
        assert_eq!(t["gait"]["cycles"][0]["samples"].as_integer(), Some(7));
    }

    #[test]
    fn unknown_and_unfit_fields_are_named() {
        let t = table();
        for (f, want) in [
            ("pipe.radiu=1", "pipe.radiu"),
            ("nope.x=1", "nope.x"),
            ("truth.scale[2]=1", "truth.scale[2]"),
            ("pipe.radius.x=1", "pipe.radius.x"),
        ] {
            let e = resolve(&f.parse().unwrap(), &t).unwrap_err();
            assert!(matches!(e, SweepError::UnknownField { .. }), "{f}: {e}");
            assert!(e.to_string().contains(want), "{e}");
        }
        assert!(resolve(&"name=1".parse().unwrap(), &t).is_err());
        assert!(resolve(&"seed=1".parse().unwrap(), &t).is_err());
    }
}
