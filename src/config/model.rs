//! Robot model files (`models/*.toml`): an ordered list of sections.
//!
//! ```toml
//! name = "kresling-3"
//! description = "where the numbers come from"
//! [[sections]]
//! tendon_radius = 0.012        # r: tendons' distance from the section axis (m)
//! link_length   = 0.008        # L: rigid link after the arc, along its end tangent (m)
//! body_radius   = 0.016        # outer radius used for contact (m)
//! tendon_range  = [0.030, 0.060]  # allowed tendon lengths [min, max] (m)
//! rest_lengths  = [0.045, 0.045, 0.045]  # (m), inside the range
//! links         = 10           # link bodies for contact and drawing
//! length_scale  = 1.0          # optional: arc length / mean tendon length
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::input::{InputError, Problems, Table, read_toml};
use crate::kinematics::Tendons;

/// One tendon-driven section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionModel {
    /// Distance of the three tendons from the section axis, r (m).
    pub tendon_radius: f64,
    /// Rigid link after the arc, along the arc's end tangent, L (m).
    pub link_length: f64,
    /// Outer (body) radius used for contact (m).
    pub body_radius: f64,
    /// Allowed tendon lengths `[min, max]` (m).
    pub tendon_range: [f64; 2],
    /// Rest lengths of the three tendons (m).
    pub rest_lengths: Tendons,
    /// Number of link bodies the section is discretised into.
    pub links: usize,
    /// Arc length per mean tendon length (1 for an inextensible backbone;
    /// the truth model of a scene may scale it). Optional in files.
    #[serde(default = "one")]
    pub length_scale: f64,
}

fn one() -> f64 {
    1.0
}

impl SectionModel {
    /// True when every length lies in `tendon_range` (inclusive).
    pub fn in_range(&self, l: &Tendons) -> bool {
        l.iter()
            .all(|x| *x >= self.tendon_range[0] && *x <= self.tendon_range[1])
    }
}

/// A robot: sections from the bottom disk to the top disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotModel {
    /// Short name.
    pub name: String,
    /// Free text: where the numbers come from.
    #[serde(default)]
    pub description: String,
    /// Sections, bottom to top.
    pub sections: Vec<SectionModel>,
}

impl RobotModel {
    /// Load and validate a model file, reporting every problem at once.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let table = read_toml(path)?;
        Self::from_table(path, &table)
    }

    /// Validate a parsed model file.
    pub fn from_table(path: &Path, table: &toml::Table) -> Result<Self, InputError> {
        let probs = Problems::new();
        let model = read_model(&Table::root(&probs, table));
        probs
            .finish(path, model)
            .map(|m| m.expect("no problems implies a model"))
    }

    /// Parse and validate model text (for tests and embedded models).
    pub fn from_str(path: &Path, text: &str) -> Result<Self, InputError> {
        let table = crate::config::input::parse_toml(path, text.as_bytes())?;
        Self::from_table(path, &table)
    }

    /// Rest lengths of every section.
    pub fn rest(&self) -> Vec<Tendons> {
        self.sections.iter().map(|s| s.rest_lengths).collect()
    }

    /// Largest body radius of any section (m).
    pub fn max_body_radius(&self) -> f64 {
        self.sections
            .iter()
            .map(|s| s.body_radius)
            .fold(0.0, f64::max)
    }

    /// Length of the straight robot at rest: Σ (mean rest length + L) (m).
    pub fn rest_length(&self) -> f64 {
        self.sections
            .iter()
            .map(|s| s.rest_lengths.iter().sum::<f64>() / 3.0 + s.link_length)
            .sum()
    }

    /// Check tendon lengths against every section's range; the problems
    /// name the section and tendon (1-based, as in the docs).
    pub fn range_problems(&self, tendons: &[Tendons]) -> Vec<String> {
        let mut out = Vec::new();
        for (k, (sec, l)) in self.sections.iter().zip(tendons).enumerate() {
            for (i, x) in l.iter().enumerate() {
                if !x.is_finite() {
                    out.push(format!(
                        "section {} tendon {}: length {x} is not finite",
                        k + 1,
                        i + 1
                    ));
                } else if *x < sec.tendon_range[0] || *x > sec.tendon_range[1] {
                    out.push(format!(
                        "section {} tendon {}: length {x} m is outside the allowed range [{}, {}] m",
                        k + 1,
                        i + 1,
                        sec.tendon_range[0],
                        sec.tendon_range[1]
                    ));
                }
            }
        }
        out
    }
}

fn read_model(t: &Table<'_>) -> Option<RobotModel> {
    let name = t.str("name").map(str::to_string);
    let description = t.opt_str("description").unwrap_or("").to_string();
    let sections = t.tables("sections");
    let mut out = Vec::new();
    let mut ok = true;
    match &sections {
        Some(list) if list.is_empty() => {
            t.problem("sections", "[]", "a robot needs at least one section")
        }
        None => ok = false,
        _ => {}
    }
    for s in sections.unwrap_or_default() {
        match read_section(&s) {
            Some(sec) => out.push(sec),
            None => ok = false,
        }
        s.finish();
    }
    t.finish();
    if ok && !out.is_empty() {
        Some(RobotModel {
            name: name?,
            description,
            sections: out,
        })
    } else {
        None
    }
}

fn read_section(t: &Table<'_>) -> Option<SectionModel> {
    let tendon_radius = t.f64_min("tendon_radius", true);
    let link_length = t.f64_min("link_length", false);
    let body_radius = t.f64_min("body_radius", true);
    let links = t.usize_min("links", 1);
    let length_scale = if t.has("length_scale") {
        t.opt_f64_min("length_scale", true)
    } else {
        Some(1.0)
    };
    let range = t.f64_array::<2>("tendon_range");
    let range = range.and_then(|[lo, hi]| {
        let mut good = true;
        if lo < 0.0 {
            t.problem(
                "tendon_range",
                format!("[{lo}, {hi}]"),
                "min must not be negative (≥ 0)",
            );
            good = false;
        }
        if hi <= 0.0 {
            t.problem(
                "tendon_range",
                format!("[{lo}, {hi}]"),
                "max must be positive (> 0)",
            );
            good = false;
        }
        if lo > hi {
            t.problem(
                "tendon_range",
                format!("[{lo}, {hi}]"),
                "min must not exceed max",
            );
            good = false;
        }
        good.then_some([lo, hi])
    });
    let rest = t.f64_array::<3>("rest_lengths");
    if let (Some([lo, hi]), Some(r)) = (range, rest) {
        for (i, x) in r.iter().enumerate() {
            if *x < lo || *x > hi {
                t.problems().push(
                    format!("{}[{i}]", t.path("rest_lengths")),
                    x.to_string(),
                    format!("rest length must lie inside tendon_range [{lo}, {hi}]"),
                );
            }
        }
    }
    let rest =
        rest.filter(|r| range.is_some_and(|[lo, hi]| r.iter().all(|x| *x >= lo && *x <= hi)));
    Some(SectionModel {
        tendon_radius: tendon_radius?,
        link_length: link_length?,
        body_radius: body_radius?,
        tendon_range: range?,
        rest_lengths: rest?,
        links: links?,
        length_scale: length_scale?,
    })
}
