//! Statistics of a sweep, computed from its `sweep.csv` (not from the runs
//! in memory): mean, sample standard deviation (n − 1), min, max and the
//! 5/50/95 percentiles (linear between closest ranks) of every numeric
//! metric over the runs that finished, and success rates over all finished
//! runs (a failed run is no success):
//!
//! * `ok`: the run finished without error;
//! * `climbed`: `climbed > 0` m;
//! * `penetration_free`: `max_penetration ≤ 1e-4` m;
//! * `<estimator>.nees_ok`: for every `<estimator>.nees_in_bounds`, at
//!   least 90 % of the samples had their NEES inside the 95 % bounds;
//! * every boolean metric: the fraction of runs where it is true;
//! * `outcome.status = climbed` (`stalled`, `fell`): the fraction of runs
//!   with each status that occurs.
//!
//! With `--vary`, the same per variant. Statistics without values are
//! written as `null`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::SweepError;
use super::csv;
use super::plan::{Plan, Shard};
use super::rows::{ERROR, RUN, SEED, STATUS};

/// Penetration allowed for `penetration_free` (m).
pub const PENETRATION_FREE: f64 = 1e-4;
/// Fraction of samples with the NEES in bounds for `nees_ok`.
pub const NEES_OK: f64 = 0.9;

/// One metric column of `sweep.csv`, loaded.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Metric name (dotted).
    pub name: String,
    /// One value per row (NaN when empty or failed); booleans as 0 / 1.
    pub values: Vec<f64>,
    /// The metric is a boolean.
    pub boolean: bool,
}

/// The numbers of a `sweep.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    /// Run index of each row.
    pub runs: Vec<u64>,
    /// Whether each row is `ok`.
    pub ok: Vec<bool>,
    /// Varied values, one column per `--vary` (plan order).
    pub vary: Vec<Vec<f64>>,
    /// Metric columns, in header order.
    pub metrics: Vec<Column>,
    /// Category columns ([`super::rows::TEXT_METRICS`]): each row's value
    /// (`None` when empty or failed).
    pub categories: Vec<(String, Vec<Option<String>>)>,
}

impl Loaded {
    /// A metric column by name.
    pub fn metric(&self, name: &str) -> Option<&Column> {
        self.metrics.iter().find(|c| c.name == name)
    }
}

/// Load `sweep.csv`.
pub fn load(path: &Path, plan: &Plan) -> Result<Loaded, SweepError> {
    let corrupt = |why: String| SweepError::Corrupt {
        path: path.to_path_buf(),
        why,
    };
    let f = std::fs::File::open(path).map_err(|e| SweepError::io(path, e))?;
    let mut r = csv::Reader::new(std::io::BufReader::new(f));
    let header = r
        .next_record()
        .map_err(|e| corrupt(e.to_string()))?
        .ok_or_else(|| corrupt("empty file (no header)".into()))?;
    let col = |name: &str| {
        header
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| corrupt(format!("no `{name}` column")))
    };
    let run_col = col(RUN)?;
    let status_col = col(STATUS)?;
    let vary_cols = plan
        .vary
        .iter()
        .map(|v| col(&v.field))
        .collect::<Result<Vec<_>, _>>()?;
    let fixed: Vec<&str> = [RUN, SEED, STATUS, ERROR]
        .into_iter()
        .chain(plan.vary.iter().map(|v| v.field.as_str()))
        .collect();
    let metric_cols: Vec<usize> = (0..header.len())
        .filter(|i| !fixed.contains(&header[*i].as_str()))
        .collect();
    // parsed as read (no strings kept): values, and what kinds of cells
    // each column has
    struct Acc {
        values: Vec<f64>,
        filled: bool,
        bools: bool,
        numbers: bool,
    }
    let mut acc: Vec<Acc> = metric_cols
        .iter()
        .map(|_| Acc {
            values: Vec::new(),
            filled: false,
            bools: true,
            numbers: true,
        })
        .collect();
    let cat_cols: Vec<usize> = metric_cols
        .iter()
        .copied()
        .filter(|i| super::rows::TEXT_METRICS.contains(&header[*i].as_str()))
        .collect();
    let mut out = Loaded {
        runs: Vec::new(),
        ok: Vec::new(),
        vary: vec![Vec::new(); vary_cols.len()],
        metrics: Vec::new(),
        categories: cat_cols
            .iter()
            .map(|c| (header[*c].clone(), Vec::new()))
            .collect(),
    };
    while let Some(rec) = r.next_record().map_err(|e| corrupt(e.to_string()))? {
        if rec.len() != header.len() {
            return Err(corrupt(format!(
                "line {}: {} fields, the header has {}",
                r.line(),
                rec.len(),
                header.len()
            )));
        }
        let run = rec[run_col]
            .parse()
            .map_err(|_| corrupt(format!("line {}: bad run index", r.line())))?;
        out.runs.push(run);
        let ok = rec[status_col] == "ok";
        out.ok.push(ok);
        for (v, c) in out.vary.iter_mut().zip(&vary_cols) {
            v.push(rec[*c].parse().unwrap_or(f64::NAN));
        }
        for ((_, v), c) in out.categories.iter_mut().zip(&cat_cols) {
            v.push((ok && !rec[*c].is_empty()).then(|| rec[*c].to_string()));
        }
        for (a, c) in acc.iter_mut().zip(&metric_cols) {
            let cell = if ok { rec[*c].as_str() } else { "" };
            let x = match cell {
                "" => f64::NAN,
                "true" | "false" => {
                    a.filled = true;
                    a.numbers = false;
                    if cell == "true" { 1.0 } else { 0.0 }
                }
                s => {
                    a.filled = true;
                    a.bools = false;
                    s.parse().unwrap_or_else(|_| {
                        a.numbers = false;
                        f64::NAN
                    })
                }
            };
            a.values.push(x);
        }
    }
    for (a, c) in acc.into_iter().zip(metric_cols) {
        let boolean = a.filled && a.bools;
        if !boolean && !a.numbers {
            continue;
        }
        out.metrics.push(Column {
            name: header[c].clone(),
            values: a.values,
            boolean,
        });
    }
    Ok(out)
}

/// Statistics of one metric (NaN, written as null, when `n` is 0).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricStats {
    /// Finite values.
    pub n: u64,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 for one value).
    pub std: f64,
    /// Smallest.
    pub min: f64,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

/// Percentile `p` (0..1) of sorted values, linear between closest ranks.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * p;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// Statistics of the finite values among `values`.
pub fn describe(values: impl Iterator<Item = f64>) -> MetricStats {
    let mut x: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    let n = x.len();
    let mean = if n == 0 {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / n as f64
    };
    let std = match n {
        0 => f64::NAN,
        1 => 0.0,
        _ => (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt(),
    };
    x.sort_by(f64::total_cmp);
    MetricStats {
        n: n as u64,
        mean,
        std,
        min: x.first().copied().unwrap_or(f64::NAN),
        p5: percentile(&x, 0.05),
        p50: percentile(&x, 0.50),
        p95: percentile(&x, 0.95),
        max: x.last().copied().unwrap_or(f64::NAN),
    }
}

/// A success rate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rate {
    /// What counts as a success.
    pub rule: String,
    /// Runs that succeeded.
    pub successes: u64,
    /// Runs finished (failed ones included).
    pub runs: u64,
    /// successes / runs (null without runs).
    pub rate: f64,
}

/// Run counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Counts {
    /// Runs planned (in this shard, for a shard).
    pub planned: u64,
    /// Runs finished (rows of `sweep.csv`).
    pub finished: u64,
    /// Runs that finished without error.
    pub ok: u64,
    /// Runs that failed.
    pub failed: u64,
    /// Every planned run finished.
    pub complete: bool,
}

/// Statistics of one variant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantStats {
    /// Variant number (run index mod the number of variants).
    pub variant: u64,
    /// Its values by field.
    pub values: BTreeMap<String, f64>,
    /// Run counts.
    pub runs: Counts,
    /// Success rates.
    pub rates: BTreeMap<String, Rate>,
    /// Metric statistics.
    pub metrics: BTreeMap<String, MetricStats>,
}

/// `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepStats {
    /// The plan.
    pub plan: Plan,
    /// The shard, for a shard's output.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// Run counts.
    pub runs: Counts,
    /// Success rates over all finished runs.
    pub rates: BTreeMap<String, Rate>,
    /// Metric statistics over the runs that finished without error.
    pub metrics: BTreeMap<String, MetricStats>,
    /// Per variant (with `--vary`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub variants: Vec<VariantStats>,
}

type Rule = (String, String, Box<dyn Fn(f64) -> bool>);

/// The success rules that apply to a loaded sweep: (name, rule, metric, test).
fn rules(data: &Loaded) -> Vec<(String, Rule)> {
    let mut out: Vec<(String, Rule)> = Vec::new();
    if data.metric("climbed").is_some() {
        out.push((
            "climbed".into(),
            (
                "climbed > 0 m".into(),
                "climbed".into(),
                Box::new(|x| x > 0.0),
            ),
        ));
    }
    if data.metric("max_penetration").is_some() {
        out.push((
            "penetration_free".into(),
            (
                format!("max_penetration <= {PENETRATION_FREE} m"),
                "max_penetration".into(),
                Box::new(|x| x <= PENETRATION_FREE),
            ),
        ));
    }
    for c in &data.metrics {
        if let Some(prefix) = c.name.strip_suffix("nees_in_bounds")
            && !c.boolean
        {
            out.push((
                format!("{prefix}nees_ok"),
                (
                    format!("{} >= {NEES_OK}", c.name),
                    c.name.clone(),
                    Box::new(|x| x >= NEES_OK),
                ),
            ));
        }
        if c.boolean {
            out.push((
                c.name.clone(),
                (
                    format!("{} is true", c.name),
                    c.name.clone(),
                    Box::new(|x| x == 1.0),
                ),
            ));
        }
    }
    out
}

fn rates_of(data: &Loaded, rows: &[usize], rules: &[(String, Rule)]) -> BTreeMap<String, Rate> {
    let n = rows.len() as u64;
    let rate = |successes: u64, rule: String| Rate {
        rule,
        successes,
        runs: n,
        rate: if n == 0 {
            f64::NAN
        } else {
            successes as f64 / n as f64
        },
    };
    let mut out = BTreeMap::new();
    let ok = rows.iter().filter(|r| data.ok[**r]).count() as u64;
    out.insert("ok".into(), rate(ok, "status is ok".into()));
    for (name, (rule, metric, test)) in rules {
        let Some(col) = data.metric(metric) else {
            continue;
        };
        // A metric that none of these runs has (an estimator without NEES,
        // say) has no success rate: leave it out rather than report 0 %.
        if !rows.iter().any(|r| col.values[*r].is_finite()) {
            continue;
        }
        let s = rows.iter().filter(|r| test(col.values[**r])).count() as u64;
        out.insert(name.clone(), rate(s, rule.clone()));
    }
    // a category column: the share of runs with each value it takes
    for (name, values) in &data.categories {
        let seen: std::collections::BTreeSet<&str> =
            rows.iter().filter_map(|r| values[*r].as_deref()).collect();
        for v in seen {
            let s = rows
                .iter()
                .filter(|r| values[**r].as_deref() == Some(v))
                .count() as u64;
            out.insert(format!("{name} = {v}"), rate(s, format!("{name} is {v}")));
        }
    }
    out
}

fn metrics_of(data: &Loaded, rows: &[usize]) -> BTreeMap<String, MetricStats> {
    data.metrics
        .iter()
        .filter(|c| !c.boolean)
        .map(|c| (c.name.clone(), describe(rows.iter().map(|r| c.values[*r]))))
        .collect()
}

fn counts(data: &Loaded, rows: &[usize], planned: u64) -> Counts {
    let ok = rows.iter().filter(|r| data.ok[**r]).count() as u64;
    let finished = rows.len() as u64;
    Counts {
        planned,
        finished,
        ok,
        failed: finished - ok,
        complete: finished >= planned,
    }
}

/// The statistics of a loaded `sweep.csv`.
pub fn compute(plan: &Plan, shard: Option<Shard>, data: &Loaded) -> SweepStats {
    let rules = rules(data);
    let all: Vec<usize> = (0..data.runs.len()).collect();
    let mut variants = Vec::new();
    if !plan.vary.is_empty() {
        let nv = plan.variants();
        let mut by: Vec<Vec<usize>> = vec![Vec::new(); nv as usize];
        for (row, run) in data.runs.iter().enumerate() {
            by[(run % nv) as usize].push(row);
        }
        for (v, rows) in by.iter().enumerate() {
            let v = v as u64;
            let planned = match shard {
                None => plan.seeds.count,
                Some(s) => (0..plan.seeds.count)
                    .filter(|k| s.holds(k * nv + v))
                    .count() as u64,
            };
            variants.push(VariantStats {
                variant: v,
                values: plan
                    .vary
                    .iter()
                    .zip(plan.variant_values(v))
                    .map(|(f, x)| (f.field.clone(), x))
                    .collect(),
                runs: counts(data, rows, planned),
                rates: rates_of(data, rows, &rules),
                metrics: metrics_of(data, rows),
            });
        }
    }
    SweepStats {
        plan: plan.clone(),
        shard,
        runs: counts(data, &all, plan.shard_len(shard)),
        rates: rates_of(data, &all, &rules),
        metrics: metrics_of(data, &all),
        variants,
    }
}

/// The plan and shard of a sweep's `sweep.json` (the rest is ignored).
#[derive(Debug, Clone, Deserialize)]
pub struct Header {
    /// The plan.
    pub plan: Plan,
    /// The shard.
    #[serde(default)]
    pub shard: Option<Shard>,
}

/// Read the plan and shard of `DIR/sweep.json`.
pub fn read_header(path: &Path) -> Result<Header, SweepError> {
    let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| SweepError::Corrupt {
        path: path.to_path_buf(),
        why: format!("not a sweep.json: {e}"),
    })
}

/// A test plan: `seeds` seeds from 1 × `pipe.radius` ∈ {0.02, 0.03}.
#[cfg(test)]
pub(super) fn radius_plan(seeds: u64) -> Plan {
    Plan {
        scene: "s".into(),
        scene_file: "s.toml".into(),
        inputs_hash: String::new(),
        contact: "analytic".into(),
        seeds: crate::sweep::Seeds {
            first: 1,
            count: seeds,
        },
        vary: vec![crate::sweep::Vary {
            field: "pipe.radius".into(),
            values: vec![0.02, 0.03],
            integer: false,
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&x, 0.5), 3.0);
        assert!((percentile(&x, 0.05) - 1.2).abs() < 1e-12);
        assert!((percentile(&x, 0.95) - 4.8).abs() < 1e-12);
        let s = describe([2.0, f64::NAN, 4.0].into_iter());
        assert_eq!(s.n, 2);
        assert_eq!(s.mean, 3.0);
        assert!((s.std - 2f64.sqrt()).abs() < 1e-12);
        assert!(describe(std::iter::empty()).mean.is_nan());
    }

    /// `outcome.status` is counted by value, over every finished run (a
    /// failed run has none), per variant too, and is no numeric metric.
    #[test]
    fn status_values_become_rates() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sweep.csv");
        std::fs::write(
            &p,
            "run,seed,pipe.radius,outcome.status,status,error\n\
             0,1,0.02,climbed,ok,\n\
             1,1,0.03,stalled,ok,\n\
             2,2,0.02,,failed,boom\n\
             3,2,0.03,stalled,ok,\n",
        )
        .unwrap();
        let plan = radius_plan(2);
        let st = compute(&plan, None, &load(&p, &plan).unwrap());
        let r = |k: &str| (st.rates[k].successes, st.rates[k].runs);
        assert_eq!(r("outcome.status = climbed"), (1, 4));
        assert_eq!(r("outcome.status = stalled"), (2, 4));
        assert!(!st.rates.contains_key("outcome.status = fell"));
        assert!(!st.metrics.contains_key("outcome.status"));
        let v1 = &st.variants[1].rates;
        assert_eq!(v1["outcome.status = stalled"].successes, 2);
        assert!(!v1.contains_key("outcome.status = climbed"));
    }

    #[test]
    fn estimator_metrics_and_booleans_become_rates() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sweep.csv");
        std::fs::write(
            &p,
            "run,seed,pipe.radius,climbed,estimators.ekf.nees_in_bounds,estimators.ekf.rmse_position,stalled,status,error\n\
             0,1,0.02,0.1,0.95,0.001,false,ok,\n\
             1,1,0.03,0.2,0.5,0.003,true,ok,\n\
             2,2,0.02,,,,,failed,\"invalid scene: x, y\"\n\
             3,2,0.03,-0.1,0.92,0.002,false,ok,\n",
        )
        .unwrap();
        let plan = radius_plan(2);
        let data = load(&p, &plan).unwrap();
        assert_eq!(data.vary[0], vec![0.02, 0.03, 0.02, 0.03]);
        let st = compute(&plan, None, &data);
        assert_eq!(st.runs.finished, 4);
        assert_eq!(st.runs.failed, 1);
        assert_eq!(st.rates["climbed"].successes, 2);
        assert_eq!(st.rates["estimators.ekf.nees_ok"].successes, 2);
        assert_eq!(st.rates["stalled"].successes, 1);
        assert_eq!(st.rates["ok"].rate, 0.75);
        let m = &st.metrics["estimators.ekf.rmse_position"];
        assert_eq!((m.n, m.p50, m.max), (3, 0.002, 0.003));
        assert!(!st.metrics.contains_key("stalled"));
        assert_eq!(st.variants.len(), 2);
        assert_eq!(st.variants[0].runs.failed, 1);
        assert_eq!(st.variants[1].metrics["climbed"].n, 2);
    }

    #[test]
    fn a_metric_no_run_has_gets_no_success_rate() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sweep.csv");
        std::fs::write(
            &p,
            "run,seed,pipe.radius,climbed,estimators.model_only.nees_in_bounds,estimators.ekf.nees_in_bounds,status,error\n\
             0,1,0.02,0.1,,0.95,ok,\n\
             1,1,0.03,0.2,,0.5,ok,\n",
        )
        .unwrap();
        let plan = radius_plan(1);
        let data = load(&p, &plan).unwrap();
        let st = compute(&plan, None, &data);
        assert!(
            !st.rates.contains_key("estimators.model_only.nees_ok"),
            "{:?}",
            st.rates.keys().collect::<Vec<_>>()
        );
        assert_eq!(st.rates["estimators.ekf.nees_ok"].successes, 1);
        assert!(
            !st.variants[0]
                .rates
                .contains_key("estimators.model_only.nees_ok")
        );
    }
}
