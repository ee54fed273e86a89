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
    let inputs: Vec<rows::Input<'_>> = dirs
        .iter()
        .map(|d| rows::Source::Csv(d.join(files::CSV)).into())
        .collect();
    let header = rows::sweep_header(&plan, &rows::columns(&inputs)?);
    let n = rows::write_merged(&dir.join(files::CSV), &header, &inputs)?;
    let tinputs: Vec<rows::Input<'_>> = dirs
        .iter()
        .map(|d| d.join(files::TIMING))
        .filter(|p| p.is_file())
        .map(|p| rows::Source::Csv(p).into())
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
