//! Running a sweep's runs: `--jobs J` worker threads in a local rayon
//! pool take runs in index order from a shared counter; the calling thread
//! puts the finished records back in index order (a small reorder map: a
//! run is at most about J runs ahead of the oldest unfinished one) and
//! hands them to a sink, which streams them to disk. A run's trajectory is
//! dropped as soon as it is summarised, so memory stays flat.
//!
//! A run that fails (the varied scene does not validate, the simulation
//! errs or panics) becomes a failed record. When `stop` is set (Ctrl-C),
//! no new run starts; the runs in progress finish and are handed over.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use super::SweepError;
use super::plan::Plan;
use super::rows::{self, Record};
use super::spec;
use crate::config::scene::Scene;
use crate::run;

/// What every run needs.
pub struct Context<'a> {
    /// The plan.
    pub plan: &'a Plan,
    /// The scene's table (with any contact override applied).
    pub base: &'a toml::Table,
    /// The scene file (relative paths in it resolve from its folder).
    pub scene_path: &'a Path,
}

/// Execution options.
#[derive(Debug, Clone, Copy)]
pub struct ExecOptions {
    /// Worker threads.
    pub jobs: usize,
    /// Show a progress bar (on stderr, when it is a terminal).
    pub progress: bool,
}

/// What an execution did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecReport {
    /// Runs finished (handed to the sink).
    pub ran: u64,
    /// Of which failed.
    pub failed: u64,
    /// Stopped early by `stop`.
    pub interrupted: bool,
    /// Wall-clock time (s).
    pub elapsed_s: f64,
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// Simulate one run and summarise it.
fn simulate(
    ctx: &Context<'_>,
    seed: u64,
    values: &[f64],
) -> Result<crate::output::summary::Summary, String> {
    let mut table = ctx.base.clone();
    table.insert("seed".into(), toml::Value::Integer(seed as i64));
    for (vary, x) in ctx.plan.vary.iter().zip(values) {
        spec::apply(&mut table, vary, *x).map_err(|e| e.to_string())?;
    }
    let scene = Scene::from_table(ctx.scene_path, &table).map_err(|e| {
        // the problems without the file name, so that the row does not
        // depend on how the scene path was spelled
        let msg = match e.problems() {
            [] => rows::one_line(&e.to_string()),
            list => list
                .iter()
                .map(|p| rows::one_line(&p.to_string()))
                .collect::<Vec<_>>()
                .join("; "),
        };
        format!("invalid scene: {msg}")
    })?;
    // with [imu] or [estimators], the estimators run and score too
    let outcome = run::simulate_and_estimate(&scene, scene.contact.model, |_, _| {})
        .map_err(|e| format!("run failed: {}", rows::one_line(&e.to_string())))?;
    Ok(outcome.summary)
}

/// Run `index` of the plan into a record (never fails: a failure is a
/// failed record).
pub fn run_one(ctx: &Context<'_>, index: u64) -> Record {
    let spec = ctx.plan.run(index);
    let t0 = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| simulate(ctx, spec.seed, &spec.values)))
        .unwrap_or_else(|p| Err(format!("panic: {}", rows::one_line(&panic_message(&*p)))));
    let wall = t0.elapsed().as_secs_f64();
    let mut cells = BTreeMap::new();
    let mut timing = BTreeMap::new();
    cells.insert(rows::SEED.to_string(), spec.seed.to_string());
    timing.insert(rows::SEED.to_string(), spec.seed.to_string());
    for (vary, x) in ctx.plan.vary.iter().zip(&spec.values) {
        cells.insert(vary.field.clone(), x.to_string());
    }
    let status = match result {
        Ok(summary) => {
            let json = serde_json::to_value(&summary).expect("a summary serialises");
            cells.extend(rows::flatten(&json));
            timing.insert(rows::SIM_WALL.to_string(), summary.wall_time_s.to_string());
            "ok"
        }
        Err(e) => {
            cells.insert(rows::ERROR.to_string(), e);
            "failed"
        }
    };
    cells.insert(rows::STATUS.to_string(), status.to_string());
    timing.insert(rows::STATUS.to_string(), status.to_string());
    timing.insert(rows::WALL.to_string(), wall.to_string());
    Record {
        run: index,
        cells,
        timing,
    }
}

fn progress_bar(show: bool, total: usize) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} runs  {per_sec}  eta {eta}  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb
}

/// Run `todo` (run indices, increasing) and hand each record to `sink` in
/// that order.
pub fn execute(
    ctx: &Context<'_>,
    todo: &[u64],
    opts: ExecOptions,
    stop: &AtomicBool,
    sink: &mut dyn FnMut(&Record) -> Result<(), SweepError>,
) -> Result<ExecReport, SweepError> {
    let t0 = Instant::now();
    let jobs = opts.jobs.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("sweep-{i}"))
        .build()
        .map_err(|e| SweepError::Io {
            path: "thread pool".into(),
            source: std::io::Error::other(e),
        })?;
    let pb = progress_bar(opts.progress, todo.len());
    let next = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let (tx, rx) = mpsc::sync_channel::<Record>(4 * jobs);
    let mut report = ExecReport {
        ran: 0,
        failed: 0,
        interrupted: false,
        elapsed_s: 0.0,
    };
    let mut result = Ok(());
    std::thread::scope(|ts| {
        let (pool, next, abort) = (&pool, &next, &abort);
        ts.spawn(move || {
            pool.scope(|s| {
                for _ in 0..jobs {
                    let tx = tx.clone();
                    s.spawn(move |_| {
                        loop {
                            if stop.load(Ordering::SeqCst) || abort.load(Ordering::SeqCst) {
                                break;
                            }
                            let i = next.fetch_add(1, Ordering::SeqCst);
                            let Some(&run) = todo.get(i) else { break };
                            if tx.send(run_one(ctx, run)).is_err() {
                                break;
                            }
                        }
                    });
                }
            });
            drop(tx);
        });
        // the records back in index order
        let mut pending: BTreeMap<u64, Record> = BTreeMap::new();
        let mut pos = 0;
        let mut emit = |r: &Record, report: &mut ExecReport| -> Result<(), SweepError> {
            sink(r)?;
            report.ran += 1;
            Ok(())
        };
        for rec in rx {
            if rec.failed() {
                report.failed += 1;
                pb.set_message(format!("{} failed", report.failed));
            }
            pb.inc(1);
            pending.insert(rec.run, rec);
            while let Some(r) = todo.get(pos).and_then(|run| pending.remove(run)) {
                if let Err(e) = emit(&r, &mut report) {
                    result = Err(e);
                    abort.store(true, Ordering::SeqCst);
                    break;
                }
                pos += 1;
            }
            if result.is_err() {
                break;
            }
        }
        // every claimed run finishes, so nothing should be left; keep any
        // leftovers anyway, in order
        if result.is_ok() {
            for r in std::mem::take(&mut pending).into_values() {
                if let Err(e) = emit(&r, &mut report) {
                    result = Err(e);
                    break;
                }
            }
        }
    });
    pb.finish_and_clear();
    result?;
    report.interrupted = report.ran < todo.len() as u64;
    report.elapsed_s = t0.elapsed().as_secs_f64();
    Ok(report)
}
