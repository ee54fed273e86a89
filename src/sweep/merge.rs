//! `kresling sweep-merge DIR...`: merge shard outputs (or any sweep
//! folders of the same plan) into one folder. The rows are merged by run
//! index and the statistics and plots recomputed, so merging every shard
//! gives files byte-identical to the unsharded sweep's.

use std::path::{Path, PathBuf};

use super::plan::Plan;
use super::stats::{self, SweepStats};
use super::{SweepError, files, rows};

/// What a merge did.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// Output folder.
    pub dir: PathBuf,
    /// Rows merged.
    pub rows: u64,
    /// The statistics written.
    pub stats: SweepStats,
}

/// Merge sweep folders into `out` (default `out/<scene>-sweep/`).
pub fn merge(dirs: &[PathBuf], out: Option<&Path>, plots: bool) -> Result<MergeReport, SweepError> {
    let Some(first) = dirs.first() else {
        return Err(SweepError::BadArgs(
            "sweep-merge needs at least one folder".into(),
        ));
    };
    let mut plan: Option<Plan> = None;
    for d in dirs {
        if !d.is_dir() {
            return Err(SweepError::BadArgs(format!(
                "{}: {}",
                d.display(),
                if d.exists() {
                    "not a folder (sweep-merge takes sweep output folders)"
                } else {
                    "no such folder"
                }
            )));
        }
        for f in [files::JSON, files::CSV] {
            if !d.join(f).is_file() {
                return Err(SweepError::BadArgs(format!(
                    "{}: not a sweep folder (no {f}; `kresling sweep` writes sweep.csv and sweep.json)",
                    d.display()
                )));
            }
        }
        let path = d.join(files::JSON);
        let h = stats::read_header(&path)?;
        if let Some(why) = h.plan.problem() {
            return Err(SweepError::Corrupt {
                path,
                why: format!("the plan is unusable: {why}"),
            });
        }
        match &plan {
            None => plan = Some(h.plan),
            Some(p) if !p.same_sweep(&h.plan) => {
                return Err(SweepError::BadArgs(format!(
                    "{} and {} hold different sweeps (scene, seeds, --vary, --contact or the input files differ)",
                    first.display(),
                    d.display()
                )));
            }
            Some(_) => {}
        }
    }
    let plan = plan.expect("at least one folder");
    let dir = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| super::default_out(&plan.scene));
    let check_csv = |row: &rows::Row| check_row(&plan, row, true);
    let inputs: Vec<rows::Input<'_>> = dirs
        .iter()
        .map(|d| rows::Input {
            check: Some(&check_csv),
            ..rows::Source::Csv(d.join(files::CSV)).into()
        })
        .collect();
    let header = rows::sweep_header(&plan, &rows::columns(&inputs)?);
    let n = rows::write_merged(&dir.join(files::CSV), &header, &inputs)?;
    let check_timing = |row: &rows::Row| check_row(&plan, row, false);
    let tinputs: Vec<rows::Input<'_>> = dirs
        .iter()
        .map(|d| d.join(files::TIMING))
        .filter(|p| p.is_file())
        .map(|p| rows::Input {
            check: Some(&check_timing),
            ..rows::Source::Csv(p).into()
        })
        .collect();
    let theader: Vec<String> = rows::TIMING_COLUMNS.iter().map(|s| s.to_string()).collect();
    rows::write_merged(&dir.join(files::TIMING), &theader, &tinputs)?;
    let stats = super::summarise(&dir, &plan, None, plots)?;
    Ok(MergeReport {
        dir,
        rows: n,
        stats,
    })
}

/// Check a row against the plan: its run index is one of the plan's runs,
/// its seed (and, for `sweep.csv`, `values`: its varied fields) are the
/// ones the plan gives that run, and its status is `ok` or `failed`. A
/// shard of another sweep, a hand-edited file or a renamed column would
/// otherwise merge into wrong statistics.
fn check_row(plan: &Plan, (run, cells): &rows::Row, values: bool) -> Result<(), String> {
    let (run, runs) = (*run, plan.runs());
    if run >= runs {
        return Err(format!(
            "run {run} is not in the plan, which has runs 0 to {} ({} seeds × {} variants)",
            runs.saturating_sub(1),
            plan.seeds.count,
            plan.variants()
        ));
    }
    let spec = plan.run(run);
    let cell = |name: &str| cells.get(name).map_or("", String::as_str);
    let seed = spec.seed.to_string();
    if cell(rows::SEED) != seed {
        return Err(format!(
            "run {run}: {} = {:?}, the plan gives seed {seed}",
            rows::SEED,
            cell(rows::SEED)
        ));
    }
    if values {
        for (v, x) in plan.vary.iter().zip(&spec.values) {
            let want = x.to_string();
            if cell(&v.field) != want {
                return Err(format!(
                    "run {run}: {} = {:?}, the plan gives {want}",
                    v.field,
                    cell(&v.field)
                ));
            }
        }
    }
    let status = cell(rows::STATUS);
    if status != "ok" && status != "failed" {
        return Err(format!(
            "run {run}: {} = {status:?} (must be ok or failed; a sweep file has a `{}` column)",
            rows::STATUS,
            rows::STATUS
        ));
    }
    Ok(())
}
