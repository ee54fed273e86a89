//! Rows of a sweep: a run's record (flattened summary metrics, status,
//! error, wall-clock figures), the part file finished rows stream to, and
//! the merge of sorted row sources into `sweep.csv` / `sweep-timing.csv`.
//!
//! `sweep.csv` columns: `run, seed, <varied fields>, <metrics, sorted>,
//! status, error`. The metric columns are the union over all rows, so a
//! summary field that only some runs have still gets a column, and the
//! header depends only on the set of rows: the same rows give the same
//! bytes however they were split into shards or sessions.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::SweepError;
use super::csv;
use super::plan::Plan;
use crate::output::atomic::AtomicFile;

/// Run index column.
pub const RUN: &str = "run";
/// Seed column.
pub const SEED: &str = "seed";
/// `ok` or `failed`.
pub const STATUS: &str = "status";
/// The error of a failed run.
pub const ERROR: &str = "error";
/// Wall-clock time of a run as the sweep measured it (s), in the timing file.
pub const WALL: &str = "wall_time_s";
/// The summary's own `wall_time_s` (the simulation alone), in the timing file.
pub const SIM_WALL: &str = "sim_wall_time_s";

/// Columns of `sweep-timing.csv`.
pub const TIMING_COLUMNS: [&str; 5] = [RUN, SEED, STATUS, WALL, SIM_WALL];

/// One finished run: its `sweep.csv` cells (all but `run`) and its timing
/// cells. A missing cell is written empty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Run index.
    pub run: u64,
    /// `sweep.csv` cells by column.
    pub cells: BTreeMap<String, String>,
    /// `sweep-timing.csv` cells by column.
    pub timing: BTreeMap<String, String>,
}

impl Record {
    /// Whether the run failed.
    pub fn failed(&self) -> bool {
        self.cells.get(STATUS).is_some_and(|s| s != "ok")
    }
}

/// Whether a summary field is a wall-clock figure (kept out of `sweep.csv`
/// so that it is reproducible byte for byte).
pub fn is_wall_clock(key: &str) -> bool {
    let last = key.rsplit('.').next().unwrap_or(key);
    ["wall_time", "wall_clock", "elapsed", "runtime"]
        .iter()
        .any(|w| last.contains(w))
}

/// Format a number as the project's CSV files do (shortest round trip).
pub fn number(x: &serde_json::Number) -> String {
    if let Some(u) = x.as_u64() {
        u.to_string()
    } else if let Some(i) = x.as_i64() {
        i.to_string()
    } else {
        x.as_f64().map_or_else(String::new, |f| f.to_string())
    }
}

/// Named cells, in order.
pub type Cells = Vec<(String, String)>;

/// The text fields of a summary that become sweep columns (every other
/// string is left out): categories, whose values the statistics count
/// (`outcome.status = climbed`, …).
pub const TEXT_METRICS: [&str; 1] = ["outcome.status"];

/// Flatten a serialized summary into metric cells: numbers and booleans,
/// nested objects as dotted keys, `null` (a non-finite number) as an empty
/// cell; strings (but the [`TEXT_METRICS`]) and arrays are skipped (except arrays of objects with a
/// `name`, read as an object keyed by name), and so is the top-level `seed`
/// (a column of its own), and so are wall-clock fields ([`is_wall_clock`]:
/// none is in a summary today; the timing file has the run's times).
pub fn flatten(summary: &serde_json::Value) -> Cells {
    fn walk(prefix: &str, v: &serde_json::Value, metrics: &mut Cells) {
        let cell = match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    if key == SEED {
                        continue;
                    }
                    walk(&key, x, metrics);
                }
                return;
            }
            serde_json::Value::Number(n) => number(n),
            serde_json::Value::Bool(b) => b.to_string(),
            serde_json::Value::Null => String::new(),
            // a list of named objects (`[{"name": "ekf", ...}]`) reads as
            // an object keyed by name; other lists are left out
            serde_json::Value::Array(items) => {
                for x in items {
                    if let Some(name) = x.get("name").and_then(serde_json::Value::as_str) {
                        let key = if prefix.is_empty() {
                            name.to_string()
                        } else {
                            format!("{prefix}.{name}")
                        };
                        walk(&key, x, metrics);
                    }
                }
                return;
            }
            serde_json::Value::String(t) if TEXT_METRICS.contains(&prefix) => t.clone(),
            serde_json::Value::String(_) => return,
        };
        if !is_wall_clock(prefix) {
            metrics.push((prefix.to_string(), cell));
        }
    }
    let mut metrics = Vec::new();
    walk("", summary, &mut metrics);
    metrics
}

/// An error message on one line (line breaks of multi-line errors become
/// `; `), for a CSV cell.
pub fn one_line(msg: &str) -> String {
    let mut out = String::new();
    for line in msg.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if !out.is_empty() {
            out.push_str(if out.ends_with(':') { " " } else { "; " });
        }
        out.push_str(line);
    }
    out
}

/// The part file: finished records as JSON lines, in run-index order.
pub struct PartWriter {
    path: PathBuf,
    file: BufWriter<File>,
}

impl PartWriter {
    /// Create `path` (truncating it).
    pub fn create(path: &Path) -> Result<Self, SweepError> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d).map_err(|e| SweepError::io(d, e))?;
        }
        let file = File::create(path).map_err(|e| SweepError::io(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            file: BufWriter::new(file),
        })
    }

    /// Append a record and flush it.
    pub fn push(&mut self, r: &Record) -> Result<(), SweepError> {
        let line = serde_json::to_string(r).expect("a record serialises");
        writeln!(self.file, "{line}")
            .and_then(|()| self.file.flush())
            .map_err(|e| SweepError::io(&self.path, e))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Which cells of a part file a [`Source`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// `sweep.csv` cells.
    Cells,
    /// `sweep-timing.csv` cells.
    Timing,
}

/// A file of rows sorted by run index.
#[derive(Debug, Clone)]
pub enum Source {
    /// A CSV file with a `run` column (empty cells are missing cells).
    Csv(PathBuf),
    /// A part file.
    Part(PathBuf, Part),
}

/// A row: run index and cells.
pub type Row = (u64, BTreeMap<String, String>);

type Rows = Box<dyn Iterator<Item = Result<Row, SweepError>>>;

fn open(path: &Path) -> Result<BufReader<File>, SweepError> {
    File::open(path)
        .map(BufReader::new)
        .map_err(|e| SweepError::io(path, e))
}

fn corrupt(path: &Path, why: impl Into<String>) -> SweepError {
    SweepError::Corrupt {
        path: path.to_path_buf(),
        why: why.into(),
    }
}

impl Source {
    /// The file.
    pub fn path(&self) -> &Path {
        match self {
            Source::Csv(p) | Source::Part(p, _) => p,
        }
    }

    /// Every column the rows may have (a CSV's header; a part file's keys).
    pub fn columns(&self) -> Result<BTreeSet<String>, SweepError> {
        match self {
            Source::Csv(p) => {
                let mut r = csv::Reader::new(open(p)?);
                let header = r
                    .next_record()
                    .map_err(|e| corrupt(p, e.to_string()))?
                    .ok_or_else(|| corrupt(p, "empty file (no header)"))?;
                Ok(header.into_iter().filter(|c| c != RUN).collect())
            }
            Source::Part(..) => {
                let mut out = BTreeSet::new();
                for row in self.rows()? {
                    out.extend(row?.1.into_keys());
                }
                Ok(out)
            }
        }
    }

    /// The rows, checked to be in increasing run order.
    pub fn rows(&self) -> Result<Rows, SweepError> {
        let path = self.path().to_path_buf();
        let inner: Rows = match self {
            Source::Csv(p) => {
                let mut r = csv::Reader::new(open(p)?);
                let header = r
                    .next_record()
                    .map_err(|e| corrupt(p, e.to_string()))?
                    .ok_or_else(|| corrupt(p, "empty file (no header)"))?;
                let run_col = header
                    .iter()
                    .position(|c| c == RUN)
                    .ok_or_else(|| corrupt(p, "no `run` column"))?;
                let p = p.clone();
                Box::new(std::iter::from_fn(move || {
                    let rec = match r.next_record() {
                        Ok(Some(rec)) => rec,
                        Ok(None) => return None,
                        Err(e) => return Some(Err(corrupt(&p, e.to_string()))),
                    };
                    if rec.len() != header.len() {
                        return Some(Err(corrupt(
                            &p,
                            format!(
                                "line {}: {} fields, the header has {}",
                                r.line(),
                                rec.len(),
                                header.len()
                            ),
                        )));
                    }
                    let Ok(run) = rec[run_col].parse::<u64>() else {
                        return Some(Err(corrupt(
                            &p,
                            format!("line {}: run {:?} is not an index", r.line(), rec[run_col]),
                        )));
                    };
                    let cells = header
                        .iter()
                        .zip(rec)
                        .filter(|(h, v)| *h != RUN && !v.is_empty())
                        .map(|(h, v)| (h.clone(), v))
                        .collect();
                    Some(Ok((run, cells)))
                }))
            }
            Source::Part(p, which) => {
                let which = *which;
                let p = p.clone();
                let mut lines = open(&p)?.lines().enumerate();
                Box::new(std::iter::from_fn(move || {
                    let (n, line) = lines.next()?;
                    let line = match line {
                        Ok(l) => l,
                        Err(e) => return Some(Err(SweepError::io(&p, e))),
                    };
                    match serde_json::from_str::<Record>(&line) {
                        Ok(r) => Some(Ok((
                            r.run,
                            match which {
                                Part::Cells => r.cells,
                                Part::Timing => r.timing,
                            },
                        ))),
                        Err(e) => Some(Err(corrupt(&p, format!("line {}: {e}", n + 1)))),
                    }
                }))
            }
        };
        let mut last: Option<u64> = None;
        Ok(Box::new(inner.map(move |row| {
            let row = row?;
            if last.is_some_and(|l| row.0 <= l) {
                return Err(corrupt(
                    &path,
                    format!(
                        "run {} after run {}: rows out of order",
                        row.0,
                        last.unwrap_or(0)
                    ),
                ));
            }
            last = Some(row.0);
            Ok(row)
        })))
    }
}

/// A row check: `Err(why)` refuses the row (the merge fails naming the file).
pub type Check<'a> = &'a dyn Fn(&Row) -> Result<(), String>;

/// A source with an optional filter on run indices and an optional check
/// of every row, both applied as the rows stream through the merge.
pub struct Input<'a> {
    /// The rows.
    pub source: Source,
    /// Keep only the runs for which this is true.
    pub keep: Option<&'a dyn Fn(u64) -> bool>,
    /// Refuse a row for which this fails.
    pub check: Option<Check<'a>>,
}

impl From<Source> for Input<'_> {
    fn from(source: Source) -> Self {
        Input {
            source,
            keep: None,
            check: None,
        }
    }
}

/// The `sweep.csv` header for a plan and the union of the inputs' columns.
pub fn sweep_header(plan: &Plan, columns: &BTreeSet<String>) -> Vec<String> {
    let mut head = vec![RUN.to_string(), SEED.to_string()];
    head.extend(plan.vary.iter().map(|v| v.field.clone()));
    let fixed: BTreeSet<String> = head
        .iter()
        .cloned()
        .chain([STATUS.to_string(), ERROR.to_string()])
        .collect();
    head.extend(columns.iter().filter(|c| !fixed.contains(*c)).cloned());
    head.push(STATUS.into());
    head.push(ERROR.into());
    head
}

/// Union of the inputs' columns.
pub fn columns(inputs: &[Input<'_>]) -> Result<BTreeSet<String>, SweepError> {
    let mut out = BTreeSet::new();
    for i in inputs {
        out.extend(i.source.columns()?);
    }
    Ok(out)
}

/// Merge inputs (each sorted by run) into a CSV at `out` with `header`
/// (its first column `run`). A run in two inputs is an error. Returns the
/// number of rows. The file appears only when complete.
pub fn write_merged(
    out: &Path,
    header: &[String],
    inputs: &[Input<'_>],
) -> Result<u64, SweepError> {
    let mut iters = Vec::new();
    for i in inputs {
        let keep = i.keep;
        let rows = i.source.rows()?;
        let rows: Box<dyn Iterator<Item = Result<Row, SweepError>> + '_> = match keep {
            Some(_) => Box::new(rows.filter(move |r| match r {
                Ok((run, _)) => keep.is_some_and(|k| k(*run)),
                Err(_) => true,
            })),
            None => rows,
        };
        let rows: Box<dyn Iterator<Item = Result<Row, SweepError>> + '_> = match i.check {
            Some(check) => {
                let path = i.source.path().to_path_buf();
                Box::new(rows.map(move |r| {
                    let row = r?;
                    check(&row).map_err(|why| corrupt(&path, why))?;
                    Ok(row)
                }))
            }
            None => rows,
        };
        iters.push((i.source.path().to_path_buf(), rows.peekable()));
    }
    let mut file = AtomicFile::create(out).map_err(|e| SweepError::io(out, e))?;
    csv::write_record(&mut file, header).map_err(|e| SweepError::io(out, e))?;
    let mut n = 0;
    loop {
        // the input with the smallest next run
        let mut best: Option<(usize, u64)> = None;
        for (k, (_, it)) in iters.iter_mut().enumerate() {
            match it.peek() {
                None => {}
                Some(Err(_)) => {
                    let Some(Err(e)) = it.next() else {
                        unreachable!()
                    };
                    return Err(e);
                }
                Some(Ok((run, _))) => match best {
                    Some((b, r)) if *run == r => {
                        return Err(SweepError::Duplicate {
                            run: r,
                            a: iters[b].0.clone(),
                            b: iters[k].0.clone(),
                        });
                    }
                    Some((_, r)) if *run > r => {}
                    _ => best = Some((k, *run)),
                },
            }
        }
        let Some((k, _)) = best else { break };
        let Some(Ok((run, cells))) = iters[k].1.next() else {
            unreachable!("peeked")
        };
        let run_s = run.to_string();
        let rec: Vec<&str> = header
            .iter()
            .map(|h| {
                if h == RUN {
                    run_s.as_str()
                } else {
                    cells.get(h).map_or("", String::as_str)
                }
            })
            .collect();
        csv::write_record(&mut file, &rec).map_err(|e| SweepError::io(out, e))?;
        n += 1;
    }
    file.commit().map_err(|e| SweepError::io(out, e))?;
    Ok(n)
}

/// The run indices in a `sweep.csv`, as a membership vector over `0..runs`.
pub fn finished_runs(path: &Path, runs: u64) -> Result<Vec<bool>, SweepError> {
    let mut done = vec![false; runs as usize];
    for row in Source::Csv(path.to_path_buf()).rows()? {
        let (run, _) = row?;
        let slot = done.get_mut(run as usize).ok_or_else(|| {
            corrupt(
                path,
                format!("run {run} is beyond this sweep's {runs} runs"),
            )
        })?;
        *slot = true;
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flattens_numbers_booleans_and_nested_objects() {
        let v = serde_json::json!({
            "scene": "x", "seed": 3, "climbed": 0.5, "samples": 10,
            "min_clearance": null, "list": [1, 2], "ok": true,
            "wall_time_s": 1.5,
            "estimators": {"ekf": {"rmse_position": 0.001, "wall_time_s": 0.2}},
            "filters": [{"name": "a", "nees_in_bounds": 0.95}, {"x": 1}]
        });
        let m = flatten(&v);
        let m: BTreeMap<String, String> = m.into_iter().collect();
        let want: BTreeMap<String, String> = [
            ("climbed", "0.5"),
            ("samples", "10"),
            ("min_clearance", ""),
            ("ok", "true"),
            ("estimators.ekf.rmse_position", "0.001"),
            ("filters.a.nees_in_bounds", "0.95"),
        ]
        .into_iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        assert_eq!(m, want);
        assert_eq!(
            one_line("a: 1 problem(s):\n  b: c\n  d"),
            "a: 1 problem(s): b: c; d"
        );
    }
}
