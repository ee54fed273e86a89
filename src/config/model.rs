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
//! # optional, for the dynamic contact model (defaults in [`SectionDynamics`]):
//! mass              = 0.002    # the chamber (kg), spread along the arc
//! disk_mass         = 0.005    # the section's end disk = its rigid link (kg)
//! bending_stiffness = 2.0e-3   # EI (N·m²)
//! axial_stiffness   = 15.0     # EA (N)
//! torsional_stiffness = 1.54e-3  # GJ (N·m²), default EI/(1 + ν), ν = 0.3
//! damping_ratio     = 0.3      # of the first bending mode
//! # tendon_force_limit          # reserved: refused until the dynamic model caps its springs
//! dynamic_links     = 4        # rapier link bodies of the arc in the dynamic model
//! ```
//!
//! A model may also give `base_mass` (kg, the bottom disk; default: the first
//! section's `disk_mass`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::input::{InputError, Problems, Table, num, read_toml};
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
    /// Mass, stiffness and damping for the dynamic contact model (optional
    /// in files; [`SectionDynamics::default`]).
    #[serde(default)]
    pub dynamics: SectionDynamics,
}

/// The physical parameters of one section that only the dynamic contact
/// model uses (a pseudo-rigid-body chain in rapier: `contact::dynamic`).
///
/// The defaults are a design estimate for a ~50 mm Kresling chamber of
/// 0.25 mm polyester sheet, circumscribed radius 16 mm (the chamber of
/// `models/kresling-3.toml`), not a measurement:
/// * `mass` 2 g: folded sheet area ≈ 1.3 × the lateral area
///   2π · 16 mm · 45 mm = 4.5·10⁻³ m², times 0.25 mm, times PET's density
///   1390 kg/m³ ≈ 2.0 g;
/// * `disk_mass` 5 g: a printed PLA disk ∅32 × 8 mm at ≈ 50 % infill
///   (≈ 4 g) plus an IMU board (≈ 1 g);
/// * `axial_stiffness` EA = 15 N: a chamber spring rate EA/s ≈ 0.33 N/mm at
///   s = 45 mm;
/// * `bending_stiffness` EI = 2·10⁻³ N·m²: the thin-walled-tube relation
///   EI = EA·r²/2 with r = 16 mm gives 1.9·10⁻³;
/// * `torsional_stiffness` GJ = EI/(1 + ν), ν = 0.3 (thin isotropic tube:
///   J = 2I, G = E/(2(1 + ν)));
/// * `damping_ratio` 0.3, of the robot's first bending mode (stiffness-
///   proportional damping, `contact::dynamic::chain`; a viscoelastic polymer
///   sheet; an assumption);
/// * `links` 4 rapier bodies per arc: the cantilever tip deflection of the
///   discrete chain is within 0.25 % of Euler–Bernoulli at 4 links
///   (`tests/dynamic.rs`), and the cost of rapier's multibody grows with the
///   square of its degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionDynamics {
    /// Chamber mass (kg), spread uniformly along the arc.
    pub mass: f64,
    /// Mass of the section's end disk, its rigid link (kg).
    pub disk_mass: f64,
    /// Bending stiffness EI (N·m²).
    pub bending_stiffness: f64,
    /// Axial stiffness EA (N).
    pub axial_stiffness: f64,
    /// Torsional stiffness GJ (N·m²).
    pub torsional_stiffness: f64,
    /// Damping ratio of the first bending mode (dimensionless; stiffness-
    /// proportional damping of every joint).
    pub damping_ratio: f64,
    /// Largest tendon force (N). Reserved: a model file that sets it is
    /// refused until the dynamic model caps its joint springs; always `None`.
    pub tendon_force_limit: Option<f64>,
    /// Rapier link bodies of the arc in the dynamic model.
    pub links: usize,
}

/// Poisson's ratio behind the default torsional stiffness.
pub const DEFAULT_POISSON: f64 = 0.3;

impl Default for SectionDynamics {
    fn default() -> Self {
        let ei = 2.0e-3;
        Self {
            mass: 0.002,
            disk_mass: 0.005,
            bending_stiffness: ei,
            axial_stiffness: 15.0,
            torsional_stiffness: ei / (1.0 + DEFAULT_POISSON),
            damping_ratio: 0.3,
            tendon_force_limit: None,
            links: 4,
        }
    }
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
    /// Mass of the bottom disk (kg; dynamic model). `None`: the first
    /// section's `disk_mass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_mass: Option<f64>,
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

    /// Mass of the bottom disk (kg): `base_mass`, else the first section's
    /// `disk_mass`.
    pub fn base_disk_mass(&self) -> f64 {
        self.base_mass
            .unwrap_or_else(|| self.sections.first().map_or(0.0, |s| s.dynamics.disk_mass))
    }

    /// Total mass of the robot (kg): the bottom disk, every chamber and
    /// every end disk.
    pub fn total_mass(&self) -> f64 {
        self.base_disk_mass()
            + self
                .sections
                .iter()
                .map(|s| s.dynamics.mass + s.dynamics.disk_mass)
                .sum::<f64>()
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
                        "section {} tendon {}: length {} is not finite",
                        k + 1,
                        i + 1,
                        num(*x)
                    ));
                } else if *x < sec.tendon_range[0] || *x > sec.tendon_range[1] {
                    out.push(format!(
                        "section {} tendon {}: length {} m is outside the allowed range [{}, {}] m",
                        k + 1,
                        i + 1,
                        num(*x),
                        num(sec.tendon_range[0]),
                        num(sec.tendon_range[1])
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
    let base_mass = if t.has("base_mass") {
        t.opt_f64_min("base_mass", false).map(Some)
    } else {
        Some(None)
    };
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
            base_mass: base_mass?,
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
                format!("[{}, {}]", num(lo), num(hi)),
                "min must not be negative (≥ 0)",
            );
            good = false;
        }
        if hi <= 0.0 {
            t.problem(
                "tendon_range",
                format!("[{}, {}]", num(lo), num(hi)),
                "max must be positive (> 0)",
            );
            good = false;
        }
        if lo > hi {
            t.problem(
                "tendon_range",
                format!("[{}, {}]", num(lo), num(hi)),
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
                    num(*x),
                    format!(
                        "rest length must lie inside tendon_range [{}, {}]",
                        num(lo),
                        num(hi)
                    ),
                );
            }
        }
    }
    let rest =
        rest.filter(|r| range.is_some_and(|[lo, hi]| r.iter().all(|x| *x >= lo && *x <= hi)));
    let dynamics = read_dynamics(t);
    Some(SectionModel {
        tendon_radius: tendon_radius?,
        link_length: link_length?,
        body_radius: body_radius?,
        tendon_range: range?,
        rest_lengths: rest?,
        links: links?,
        length_scale: length_scale?,
        dynamics: dynamics?,
    })
}

/// An optional float with a default, `> 0` (`strict`) or `≥ 0`.
fn or_default(t: &Table<'_>, key: &'static str, default: f64, strict: bool) -> Option<f64> {
    if t.has(key) {
        t.opt_f64_min(key, strict)
    } else {
        Some(default)
    }
}

/// The dynamic model's fields of a section (all optional).
fn read_dynamics(t: &Table<'_>) -> Option<SectionDynamics> {
    let d = SectionDynamics::default();
    let mass = or_default(t, "mass", d.mass, true);
    let disk_mass = or_default(t, "disk_mass", d.disk_mass, true);
    let ei = or_default(t, "bending_stiffness", d.bending_stiffness, true);
    let ea = or_default(t, "axial_stiffness", d.axial_stiffness, true);
    let gj = match ei {
        Some(ei) => or_default(t, "torsional_stiffness", ei / (1.0 + DEFAULT_POISSON), true),
        None => t.opt_f64_min("torsional_stiffness", true),
    };
    let zeta = or_default(t, "damping_ratio", d.damping_ratio, false);
    if let Some(z) = zeta
        && z > 10.0
    {
        t.problem(
            "damping_ratio",
            num(z),
            "must be at most 10 (the first bending mode damped ten times critically)",
        );
    }
    // Reserved: refused rather than silently ignored, until the dynamic
    // model caps its joint springs (rapier's passive springs have no cap).
    let limit = if t.has("tendon_force_limit") {
        let v = t.opt_f64_min("tendon_force_limit", true);
        t.problem(
            "tendon_force_limit",
            v.map(num).unwrap_or_default(),
            "not supported yet: the dynamic model's joint springs are not capped by a tendon force (leave the field out)",
        );
        None
    } else {
        Some(None)
    };
    let links = if t.has("dynamic_links") {
        match t.opt_usize("dynamic_links") {
            Some(n) if (1..=MAX_DYNAMIC_LINKS).contains(&n) => Some(n),
            Some(n) => {
                t.problem(
                    "dynamic_links",
                    n.to_string(),
                    format!("must be 1 to {MAX_DYNAMIC_LINKS}"),
                );
                None
            }
            None => None,
        }
    } else {
        Some(d.links)
    };
    Some(SectionDynamics {
        mass: mass?,
        disk_mass: disk_mass?,
        bending_stiffness: ei?,
        axial_stiffness: ea?,
        torsional_stiffness: gj?,
        damping_ratio: zeta.filter(|z| *z <= 10.0)?,
        tendon_force_limit: limit?,
        links: links?,
    })
}

/// Largest `dynamic_links` of a section: rapier's multibody solves a dense
/// system in the chain's degrees of freedom (4 per link), so its cost grows
/// with their square per body.
pub const MAX_DYNAMIC_LINKS: usize = 40;
