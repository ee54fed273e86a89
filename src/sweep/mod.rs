//! Monte Carlo sweeps: many seeded runs of one scene with some fields
//! varied, run in parallel, streamed to disk, summarised and plotted, and
//! splittable into shards that merge back byte for byte.
//!
//! * [`spec`]: `--vary FIELD=A..B[:STEPS]` and applying a value at a
//!   dotted path of the scene's TOML table before validation;
//! * [`plan`]: the run list (seeds × varied values, stable run indices)
//!   and `--shard K/N`;
//! * [`exec`]: the worker pool, progress bar and in-order streaming;
//! * [`rows`]: records, the part file and the merge of sorted rows into
//!   `sweep.csv` and `sweep-timing.csv`;
//! * [`stats`]: `sweep.json` from `sweep.csv`;
//! * [`merge`]: `kresling sweep-merge`;
//! * [`plots`]: histograms and metric-vs-parameter plots.
//!
//! Outputs in the sweep folder: `sweep.csv` (reproducible byte for byte:
//! no wall-clock figures), `sweep-timing.csv`, `sweep.json`, `plots/`.
//! While it runs, finished rows go to a hidden part file, flushed row by
//! row; `sweep.csv` is written (temp file + rename) when the sweep ends or
//! is interrupted, so it is always complete, and `--resume` continues from
//! it and from the part files of killed sweeps of the same plan.

pub mod csv;
pub mod exec;
pub mod merge;
pub mod plan;
pub mod plots;
pub mod rows;
pub mod spec;
pub mod stats;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::config::input::{InputError, read_toml};
use crate::config::scene::Scene;
use crate::contact::ModelKind;

pub use plan::{Plan, Seeds, Shard};
pub use spec::{Vary, VaryArg};
pub use stats::SweepStats;

/// Why a sweep cannot run or finish.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The scene file is bad.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A `--vary` that does not fit the scene.
    #[error("{0}")]
    BadVary(String),
    /// A `--vary` field that is not in the scene.
    #[error("--vary {field}: the scene has no field `{field}` ({detail})")]
    UnknownField {
        /// The dotted path.
        field: String,
        /// What is there instead.
        detail: String,
    },
    /// Bad flags or a mismatch with earlier outputs.
    #[error("{0}")]
    BadArgs(String),
    /// An earlier output file that cannot be read back.
    #[error("{path}: {why}")]
    Corrupt {
        /// File.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A run index found in two inputs of a merge.
    #[error("run {run} is in both {a} and {b}")]
    Duplicate {
        /// Run index.
        run: u64,
        /// One file.
        a: PathBuf,
        /// The other.
        b: PathBuf,
    },
    /// Reading or writing a file.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// Drawing a plot.
    #[error("plot {path}: {why}")]
    Plot {
        /// File.
        path: PathBuf,
        /// What failed.
        why: String,
    },
}

impl SweepError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        SweepError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// Whether this is bad input (exit code 2) rather than a failure.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, SweepError::Io { .. } | SweepError::Plot { .. })
    }
}

/// A sweep to run.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Scene file.
    pub scene: PathBuf,
    /// Number of seeds.
    pub seeds: u64,
    /// First seed (default: the scene's).
    pub first_seed: Option<u64>,
    /// Varied fields.
    pub vary: Vec<VaryArg>,
    /// Worker threads.
    pub jobs: usize,
    /// Only this shard.
    pub shard: Option<Shard>,
    /// Output folder (default `out/<scene>-sweep/`).
    pub out: Option<PathBuf>,
    /// Skip the runs already in the output folder's `sweep.csv`.
    pub resume: bool,
    /// Contact model override.
    pub contact: Option<ModelKind>,
    /// Estimators override (`[estimators] run`), e.g. `["ekf"]`.
    pub estimators: Option<Vec<String>>,
    /// Draw plots.
    pub plots: bool,
    /// Show a progress bar.
    pub progress: bool,
}

/// What a sweep did.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Output folder.
    pub dir: PathBuf,
    /// Runs skipped because an earlier session finished them.
    pub skipped: u64,
    /// What this session ran.
    pub exec: exec::ExecReport,
    /// The statistics written to `sweep.json`.
    pub stats: SweepStats,
}

/// The file names of a sweep folder.
pub mod files {
    /// One row per run.
    pub const CSV: &str = "sweep.csv";
    /// Wall-clock time per run.
    pub const TIMING: &str = "sweep-timing.csv";
    /// Statistics.
    pub const JSON: &str = "sweep.json";
}

/// Default output folder of a scene's sweep.
pub fn default_out(scene_name: &str) -> PathBuf {
    PathBuf::from("out").join(format!("{scene_name}-sweep"))
}

/// Apply a contact model override to a scene table.
fn set_contact(table: &mut toml::Table, kind: ModelKind) {
    let entry = table
        .entry("contact")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(t) = entry {
        t.insert("model".into(), toml::Value::String(kind.name().into()));
    }
}

/// Read a scene and work out its plan. Returns the plan and the table
/// every run starts from.
pub fn prepare(opts: &SweepOptions) -> Result<(Plan, toml::Table), SweepError> {
    if opts.seeds == 0 {
        return Err(SweepError::BadArgs("--seeds must be at least 1".into()));
    }
    let bytes = std::fs::read(&opts.scene).map_err(|source| InputError::Io {
        path: opts.scene.clone(),
        source,
    })?;
    let mut table = read_toml(&opts.scene)?;
    if let Some(k) = opts.contact {
        set_contact(&mut table, k);
    }
    if let Some(list) = &opts.estimators {
        Scene::override_estimators(&mut table, list);
    }
    let scene = Scene::from_table(&opts.scene, &table)?;
    let first = opts.first_seed.unwrap_or(scene.seed);
    if first
        .checked_add(opts.seeds - 1)
        .is_none_or(|last| last > i64::MAX as u64)
    {
        return Err(SweepError::BadArgs(format!(
            "seeds {first}.. + {}: a seed must fit in a TOML integer (≤ {})",
            opts.seeds,
            i64::MAX
        )));
    }
    let mut vary: Vec<Vary> = Vec::new();
    for a in &opts.vary {
        if vary.iter().any(|v| v.field == a.field) {
            return Err(SweepError::BadVary(format!(
                "--vary {}: the field is varied twice",
                a.field
            )));
        }
        vary.push(spec::resolve(a, &table)?);
    }
    let robot = std::fs::read(&scene.robot_path).unwrap_or_default();
    let plan = Plan {
        scene: scene.name.clone(),
        scene_file: opts.scene.display().to_string(),
        inputs_hash: plan::fnv1a64(&[
            &bytes,
            &robot,
            opts.estimators
                .as_ref()
                .map(|l| l.join(","))
                .unwrap_or_default()
                .as_bytes(),
        ]),
        contact: scene.contact.model.name().into(),
        seeds: Seeds {
            first,
            count: opts.seeds,
        },
        vary,
    };
    if let Some(why) = plan.problem() {
        return Err(SweepError::BadArgs(why));
    }
    Ok((plan, table))
}

/// Write `sweep.csv`, `sweep-timing.csv`, `sweep.json` and the plots of
/// a folder from its earlier files (when `resume`) and a part file.
///
/// `resume_from`: which runs `sweep.csv` already holds (resuming);
/// `recovered`: part files of killed sweeps of the same plan, whose rows
/// not in `sweep.csv` are kept.
fn finalize(
    dir: &Path,
    plan: &Plan,
    shard: Option<Shard>,
    resume_from: Option<&[bool]>,
    recovered: &[PathBuf],
    part: &Path,
    plots: bool,
) -> Result<SweepStats, SweepError> {
    let csv_path = dir.join(files::CSV);
    let timing_path = dir.join(files::TIMING);
    let keep_old = |run: u64| resume_from.is_some_and(|d| d.get(run as usize) == Some(&true));
    let keep_new = |run: u64| !keep_old(run);
    let mut inputs: Vec<rows::Input<'_>> = Vec::new();
    if resume_from.is_some() && csv_path.is_file() {
        inputs.push(rows::Source::Csv(csv_path.clone()).into());
    }
    for p in recovered {
        inputs.push(rows::Input {
            check: None,
            source: rows::Source::Part(p.clone(), rows::Part::Cells),
            keep: Some(&keep_new),
        });
    }
    inputs.push(rows::Source::Part(part.to_path_buf(), rows::Part::Cells).into());
    let header = rows::sweep_header(plan, &rows::columns(&inputs)?);
    rows::write_merged(&csv_path, &header, &inputs)?;

    // Timing rows: the old file's for runs in sweep.csv, a recovered part's
    // for runs the old file lacks (a kill can fall between the two files).
    let in_timing = match resume_from {
        Some(_) if timing_path.is_file() => rows::finished_runs(&timing_path, plan.runs())?,
        _ => Vec::new(),
    };
    let keep_recovered_timing = |run: u64| in_timing.get(run as usize) != Some(&true);
    let mut tinputs: Vec<rows::Input<'_>> = Vec::new();
    if resume_from.is_some() && timing_path.is_file() {
        tinputs.push(rows::Input {
            check: None,
            source: rows::Source::Csv(timing_path.clone()),
            keep: Some(&keep_old),
        });
    }
    for p in recovered {
        tinputs.push(rows::Input {
            check: None,
            source: rows::Source::Part(p.clone(), rows::Part::Timing),
            keep: Some(&keep_recovered_timing),
        });
    }
    tinputs.push(rows::Source::Part(part.to_path_buf(), rows::Part::Timing).into());
    let theader: Vec<String> = rows::TIMING_COLUMNS.iter().map(|s| s.to_string()).collect();
    rows::write_merged(&timing_path, &theader, &tinputs)?;

    summarise(dir, plan, shard, plots)
}

/// The plan on disk before the first run, so that `--resume` after a kill
/// at any later point can check it: `sweep.json` first, then a `sweep.csv`
/// and `sweep-timing.csv` with no rows. (Every later write replaces
/// `sweep.csv` before `sweep.json`, so a kill between the two leaves a
/// `sweep.json` of the same plan.)
fn write_initial(dir: &Path, plan: &Plan, shard: Option<Shard>) -> Result<(), SweepError> {
    std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, e))?;
    let tmp = dir.join(format!(".sweep-init.{}.tmp", std::process::id()));
    let header = rows::sweep_header(plan, &Default::default());
    rows::write_merged(&tmp, &header, &[])?;
    let st = stats::compute(plan, shard, &stats::load(&tmp, plan)?);
    let json = serde_json::to_string_pretty(&st).expect("statistics serialise");
    let path = dir.join(files::JSON);
    crate::output::atomic::write_atomic(&path, format!("{json}\n").as_bytes())
        .map_err(|e| SweepError::io(&path, e))?;
    let csv = dir.join(files::CSV);
    std::fs::rename(&tmp, &csv).map_err(|e| SweepError::io(&csv, e))?;
    let theader: Vec<String> = rows::TIMING_COLUMNS.iter().map(|s| s.to_string()).collect();
    rows::write_merged(&dir.join(files::TIMING), &theader, &[])?;
    Ok(())
}

/// Compute `sweep.json` from `dir/sweep.csv` and draw the plots.
pub fn summarise(
    dir: &Path,
    plan: &Plan,
    shard: Option<Shard>,
    plots: bool,
) -> Result<SweepStats, SweepError> {
    let data = stats::load(&dir.join(files::CSV), plan)?;
    let st = stats::compute(plan, shard, &data);
    let json = serde_json::to_string_pretty(&st).expect("statistics serialise");
    let path = dir.join(files::JSON);
    crate::output::atomic::write_atomic(&path, format!("{json}\n").as_bytes())
        .map_err(|e| SweepError::io(&path, e))?;
    if plots {
        plots::draw(dir, plan, &data)?;
    }
    Ok(st)
}

/// The sweep temp files in `dir` that dead processes left, sorted:
/// `.sweep-rows.<pid>.tmp`, `.sweep-init.<pid>.tmp` and the atomic writer's
/// `.<file>.<pid>.part.tmp` of those and of the sweep's files, whose `<pid>`
/// is gone (Linux only, where `/proc` tells; elsewhere none).
fn dead_temps(dir: &Path) -> Vec<PathBuf> {
    if !Path::new("/proc/self").exists() {
        return Vec::new();
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = entries
        .flatten()
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let ours = name.starts_with('.') && name.trim_start_matches('.').starts_with("sweep");
            let pid = name
                .split('.')
                .find(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_digit()));
            ours && name.ends_with(".tmp")
                && pid.is_some_and(|pid| !Path::new("/proc").join(pid).exists())
        })
        .map(|e| e.path())
        .collect();
    out.sort();
    out
}

/// Remove the temp files that killed sweeps left in `dir`, but `keep`.
fn clean_stale(dir: &Path, keep: &[PathBuf]) {
    for p in dead_temps(dir).iter().filter(|p| !keep.contains(p)) {
        let _ = std::fs::remove_file(p);
    }
}

/// The part files in `dir` that killed sweeps left (`.sweep-rows.<pid>.tmp`).
fn stale_parts(dir: &Path) -> Vec<PathBuf> {
    dead_temps(dir)
        .into_iter()
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(".sweep-rows."))
        })
        .collect()
}

/// The finished runs of a killed sweep's part file. A kill in the middle of
/// a write can leave a last line cut short: the complete lines are kept
/// (the file is rewritten without the rest) and that run is run again.
fn recover_part(path: &Path, runs: u64) -> Result<Vec<u64>, SweepError> {
    let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
    let mut kept = String::new();
    let mut found = Vec::new();
    for line in text.split_inclusive('\n') {
        let rec = line
            .strip_suffix('\n')
            .and_then(|l| serde_json::from_str::<rows::Record>(l).ok())
            .filter(|r| r.run < runs);
        let Some(rec) = rec else { break };
        found.push(rec.run);
        kept.push_str(line);
    }
    if kept.len() != text.len() {
        crate::output::atomic::write_atomic(path, kept.as_bytes())
            .map_err(|e| SweepError::io(path, e))?;
    }
    Ok(found)
}

/// Run a sweep. `stop` (set by Ctrl-C) stops scheduling new runs; the
/// files are then written over the runs that finished.
///
/// Durable against kills: `sweep.json` (with the plan) is written before the
/// first run, every finished row is flushed to the part file as it
/// completes, and `--resume` takes the rows of `sweep.csv` and of the part
/// files that killed sweeps of the same plan left in the folder.
pub fn sweep(opts: &SweepOptions, stop: &AtomicBool) -> Result<SweepReport, SweepError> {
    let (plan, table) = prepare(opts)?;
    let dir = opts.out.clone().unwrap_or_else(|| default_out(&plan.scene));
    let csv_path = dir.join(files::CSV);
    let json_path = dir.join(files::JSON);
    let runs = plan.runs();
    // `done`: runs finished earlier; `in_csv`: those of them in sweep.csv.
    let mut done: Option<Vec<bool>> = None;
    let mut in_csv: Option<Vec<bool>> = None;
    let mut recovered: Vec<PathBuf> = Vec::new();
    if opts.resume && (csv_path.is_file() || json_path.is_file()) {
        let h = stats::read_header(&json_path)?;
        if !h.plan.same_sweep(&plan) || h.shard != opts.shard {
            return Err(SweepError::BadArgs(format!(
                "--resume: {} holds a different sweep (scene, seeds, --vary, --contact, --estimators, --shard or the input files differ); use another --out or drop --resume",
                dir.display()
            )));
        }
        let csv_runs = if csv_path.is_file() {
            rows::finished_runs(&csv_path, runs)?
        } else {
            vec![false; runs as usize]
        };
        let mut all = csv_runs.clone();
        for part in stale_parts(&dir) {
            for run in recover_part(&part, runs)? {
                all[run as usize] = true;
            }
            recovered.push(part);
        }
        done = Some(all);
        in_csv = Some(csv_runs);
    }
    let todo: Vec<u64> = plan
        .shard_runs(opts.shard)
        .filter(|i| done.as_ref().is_none_or(|d| !d[*i as usize]))
        .collect();
    let skipped = plan.shard_len(opts.shard) - todo.len() as u64;
    clean_stale(&dir, &recovered);
    let part_path = dir.join(format!(".sweep-rows.{}.tmp", std::process::id()));
    let mut part = rows::PartWriter::create(&part_path)?;
    if done.is_none() {
        write_initial(&dir, &plan, opts.shard)?;
    }
    let ctx = exec::Context {
        plan: &plan,
        base: &table,
        scene_path: &opts.scene,
    };
    let exec_opts = exec::ExecOptions {
        jobs: opts.jobs,
        progress: opts.progress,
    };
    let result = exec::execute(&ctx, &todo, exec_opts, stop, &mut |r| part.push(r));
    let out = result.and_then(|report| {
        let st = finalize(
            &dir,
            &plan,
            opts.shard,
            in_csv.as_deref(),
            &recovered,
            part.path(),
            opts.plots,
        )?;
        for p in &recovered {
            let _ = std::fs::remove_file(p);
        }
        Ok(SweepReport {
            dir: dir.clone(),
            skipped,
            exec: report,
            stats: st,
        })
    });
    drop(part);
    let _ = std::fs::remove_file(&part_path);
    out
}
