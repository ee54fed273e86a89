//! Reading a graph back ([`from_json`]): the header, the variables'
//! initial values, the factors ([`super::read_factor`]), the marginal prior
//! and the optimised values, then every rule of [`FactorGraph::new`].

use nalgebra::{DMatrix, DVector, Isometry3, Vector3};

use super::convert::{pipe_from, pose_from};
use super::read_factor::{factor_from, parse_key};
use super::schema::{FORMAT, GraphJson, MarginalJson, VERSION, ValueJson, VariableJson};
use crate::estimation::smoother::error::SmootherError;
use crate::estimation::smoother::graph::{FactorGraph, MarginalPrior};
use crate::estimation::smoother::variables::{Key, Layout, MAX_WALK_SECTIONS, SampleState, Values};

/// A graph read back from JSON.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The rebuilt graph.
    pub graph: FactorGraph,
    /// The optimised values, when the document has them.
    pub optimized: Option<Values>,
}

/// Fill sample states from `(key, value)` pairs; every key of every sample
/// must appear exactly once.
fn values_from<'a>(
    layout: Layout,
    n: usize,
    items: impl Iterator<Item = (&'a str, &'a ValueJson)>,
    what: &str,
) -> Result<Values, SmootherError> {
    let id = Isometry3::identity();
    let mut samples = vec![SampleState::new(id, id); n];
    let per = layout.keys(0).len();
    let mut seen = vec![false; n * per];
    for (ks, v) in items {
        let k = parse_key(ks, what)?;
        let i = k.sample();
        let slot = layout
            .keys(0)
            .iter()
            .position(|k0| k0.symbol_char() == k.symbol_char());
        let slot = match (i < n, slot) {
            (true, Some(s)) => s,
            _ => {
                return Err(SmootherError::Json(format!(
                    "{what}: key {ks} does not fit {n} sample(s) (gyro_bias {})",
                    layout.bias
                )));
            }
        };
        if std::mem::replace(&mut seen[i * per + slot], true) {
            return Err(SmootherError::Json(format!("{what}: key {ks} given twice")));
        }
        match (k, v) {
            (Key::Pose(p), ValueJson::Pose(x)) => {
                let x = pose_from(x, ks)?;
                match p.disk {
                    crate::locomotion::gait::End::Bottom => samples[i].bottom = x,
                    crate::locomotion::gait::End::Top => samples[i].top = x,
                }
            }
            (Key::Bias(b), ValueJson::Vector(x)) => match b.disk {
                crate::locomotion::gait::End::Bottom => samples[i].bias_bottom = Vector3::from(*x),
                crate::locomotion::gait::End::Top => samples[i].bias_top = Vector3::from(*x),
            },
            (Key::Walk(w), ValueJson::Vector(x)) => samples[i].walk[w.section] = Vector3::from(*x),
            (Key::Calib(c), ValueJson::Vector(x)) => {
                samples[i].calib[c.section] = Vector3::from(*x)
            }
            _ => {
                return Err(SmootherError::Json(format!(
                    "{what}: key {ks} has a value of the wrong type"
                )));
            }
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        let k = layout.keys(missing / per)[missing % per];
        return Err(SmootherError::Json(format!("{what}: no value for key {k}")));
    }
    Ok(Values { layout, samples })
}

/// Rebuild a graph (and the optimised values, if present) from
/// [`super::to_json`]'s output. Every rule of [`FactorGraph::new`] is
/// checked.
pub fn from_json(text: &str) -> Result<Imported, SmootherError> {
    let doc: GraphJson =
        serde_json::from_str(text).map_err(|e| SmootherError::Json(e.to_string()))?;
    let layout = check_header(&doc)?;
    let n = doc.samples;
    let initial = values_from(
        layout,
        n,
        doc.variables.iter().map(|v| (v.key.as_str(), &v.initial)),
        "variables",
    )?;
    check_symbols(&doc.variables)?;
    let factors = doc
        .factors
        .iter()
        .enumerate()
        .map(|(i, f)| factor_from(f, i))
        .collect::<Result<Vec<_>, _>>()?;
    let marginal = match &doc.marginal_prior {
        None => None,
        Some(m) => Some(marginal_from(m, layout)?),
    };
    let pipe = doc.pipe.as_ref().map(pipe_from).transpose()?;
    let graph = FactorGraph::new(initial, factors, marginal, pipe, doc.dt)?;
    let optimized = doc
        .optimized
        .as_ref()
        .map(|o| {
            values_from(
                layout,
                n,
                o.values.iter().map(|kv| (kv.key.as_str(), &kv.value)),
                "optimized",
            )
        })
        .transpose()?;
    Ok(Imported { graph, optimized })
}

/// The format and version, and the variable layout the document declares.
fn check_header(doc: &GraphJson) -> Result<Layout, SmootherError> {
    if doc.format != FORMAT || doc.version != VERSION {
        return Err(SmootherError::Json(format!(
            "expected format {FORMAT:?} version {VERSION}, got {:?} version {}",
            doc.format, doc.version
        )));
    }
    for (name, v) in [
        ("walk_sections", doc.walk_sections),
        ("calib_sections", doc.calib_sections),
    ] {
        if v > MAX_WALK_SECTIONS {
            return Err(SmootherError::Json(format!(
                "{name} = {v}: at most {MAX_WALK_SECTIONS}"
            )));
        }
    }
    Ok(Layout {
        bias: doc.gyro_bias,
        walk: doc.walk_sections,
        calib: doc.calib_sections,
    })
}

/// Every variable's `"symbol"` and `"type"` match its key.
fn check_symbols(variables: &[VariableJson]) -> Result<(), SmootherError> {
    for v in variables {
        let k = parse_key(&v.key, "variables")?;
        let ty = if k.dim() == 6 { "Pose3" } else { "Vector3" };
        if v.symbol != k.symbol() || v.ty != ty {
            return Err(SmootherError::Json(format!(
                "variable {}: symbol {} / type {} do not match the key",
                v.key, v.symbol, v.ty
            )));
        }
    }
    Ok(())
}

/// The marginal prior: sample 0's keys in block order, a `d × d`
/// information matrix.
fn marginal_from(m: &MarginalJson, layout: Layout) -> Result<MarginalPrior, SmootherError> {
    let MarginalJson::MarginalPrior {
        keys,
        linearization_point,
        information,
        gradient,
    } = m;
    let d = layout.dim();
    let want: Vec<String> = layout.keys(0).iter().map(Key::to_string).collect();
    if *keys != want || information.len() != d || information.iter().any(|r| r.len() != d) {
        return Err(SmootherError::Json(format!(
            "marginal prior: keys must be {want:?} with a {d} x {d} information matrix"
        )));
    }
    let lin = values_from(
        layout,
        1,
        keys.iter()
            .map(String::as_str)
            .zip(linearization_point.iter()),
        "marginal prior",
    )?;
    let flat: Vec<f64> = information.iter().flatten().copied().collect();
    Ok(MarginalPrior {
        lin: lin.samples[0],
        h: DMatrix::from_row_slice(d, d, &flat),
        g: DVector::from_column_slice(gradient),
    })
}
