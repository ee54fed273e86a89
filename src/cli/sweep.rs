//! `kresling sweep SCENE --seeds N ...` and `kresling sweep-merge DIR...`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Args;
use kresling::contact::ModelKind;
use kresling::sweep::{self, Shard, SweepError, SweepStats, VaryArg};

use super::BadInput;
use super::run::ContactArg;

#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Number of seeds per variant.
    #[arg(long, allow_negative_numbers = true, value_parser = super::whole_u64)]
    seeds: u64,
    /// First seed (default: the scene's `seed`); the seeds are
    /// FIRST, FIRST+1, ..., FIRST+N-1.
    #[arg(long, allow_negative_numbers = true, value_parser = super::whole_u64)]
    first_seed: Option<u64>,
    /// Vary a scene field: FIELD=A..B[:STEPS] (STEPS values from A to B;
    /// default every whole number for an integer field, else 5) or
    /// FIELD=V1,V2,... FIELD is a dotted path into the scene, e.g.
    /// pipe.radius, truth.tendon_radius_scale, truth.link_offset[1].
    /// Repeat for a grid over several fields.
    #[arg(long, value_name = "FIELD=A..B[:STEPS]", allow_hyphen_values = true)]
    vary: Vec<VaryArg>,
    /// Worker threads (default: the number of cores).
    #[arg(long, short, allow_negative_numbers = true, value_parser = super::whole_usize)]
    jobs: Option<usize>,
    /// Run only the K-th of N slices (runs with index mod N = K-1).
    #[arg(long, value_name = "K/N", allow_hyphen_values = true)]
    shard: Option<Shard>,
    /// Output folder (default out/<scene name>-sweep/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the runs already in the output folder's sweep.csv.
    #[arg(long)]
    resume: bool,
    /// Override the scene's contact model.
    #[arg(long, value_enum)]
    contact: Option<ContactArg>,
    /// Run only these estimators (comma-separated: model_only, imu_only,
    /// ekf, eskf, smoother, fixed_lag), overriding `[estimators] run`.
    #[arg(long, value_delimiter = ',')]
    estimators: Option<Vec<String>>,
    /// Do not draw plots.
    #[arg(long)]
    no_plots: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Sweep folders to merge (e.g. one per shard).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder (default out/<scene name>-sweep/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Do not draw plots.
    #[arg(long)]
    no_plots: bool,
}

fn lift(e: SweepError) -> anyhow::Error {
    if e.is_bad_input() {
        BadInput(e.to_string()).into()
    } else {
        e.into()
    }
}

fn percent(st: &SweepStats, name: &str) -> Option<String> {
    st.rates
        .get(name)
        .filter(|r| r.rate.is_finite())
        .map(|r| format!("{name} {:.1} %", 100.0 * r.rate))
}

fn print_stats(st: &SweepStats) {
    let r = &st.runs;
    println!(
        "  {} of {} runs finished: {} ok, {} failed{}",
        r.finished,
        r.planned,
        r.ok,
        r.failed,
        if r.complete { "" } else { " (incomplete)" }
    );
    let rates: Vec<String> = st
        .rates
        .keys()
        .filter(|k| *k != "ok")
        .filter_map(|k| percent(st, k))
        .collect();
    if !rates.is_empty() {
        println!("  {}", rates.join(", "));
    }
    for name in [
        "climbed",
        "outcome.progress",
        "final_top_height",
        "max_penetration",
    ]
    .into_iter()
    .map(String::from)
    .chain(st.metrics.keys().filter(|k| k.contains("rmse")).cloned())
    {
        if let Some(m) = st.metrics.get(&name).filter(|m| m.n > 0) {
            println!(
                "  {name}: mean {:.6} ± {:.6}, median {:.6} [5 % {:.6}, 95 % {:.6}]",
                m.mean, m.std, m.p50, m.p5, m.p95
            );
        }
    }
}

pub fn run(a: SweepArgs) -> anyhow::Result<ExitCode> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        // SIGINT, SIGTERM (e.g. a Slurm time limit) and SIGHUP; a second
        // signal quits at once (the files of the last complete state stay:
        // they are only ever replaced whole)
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!(
                "\ninterrupted: finishing the runs in progress and writing the files (again to quit now)"
            );
        });
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err(BadInput("--jobs must be at least 1".into()).into());
    }
    if let Some(list) = &a.estimators {
        super::check_estimators(list)?;
    }
    let opts = sweep::SweepOptions {
        scene: a.scene,
        seeds: a.seeds,
        first_seed: a.first_seed,
        vary: a.vary,
        jobs,
        shard: a.shard,
        out: a.out,
        resume: a.resume,
        contact: a.contact.map(ModelKind::from),
        estimators: a.estimators,
        plots: !a.no_plots,
        progress: !a.quiet,
    };
    let rep = sweep::sweep(&opts, &stop).map_err(lift)?;
    let e = &rep.exec;
    println!(
        "sweep {}{}: ran {} run(s) ({} failed) in {:.2} s, {:.2} runs/s on {} job(s){}",
        rep.stats.plan.scene,
        opts.shard.map_or(String::new(), |s| format!(" shard {s}")),
        e.ran,
        e.failed,
        e.elapsed_s,
        if e.elapsed_s > 0.0 {
            e.ran as f64 / e.elapsed_s
        } else {
            0.0
        },
        jobs,
        if rep.skipped > 0 {
            format!(", skipped {} finished earlier", rep.skipped)
        } else {
            String::new()
        }
    );
    print_stats(&rep.stats);
    println!("  outputs in {}", rep.dir.display());
    if e.interrupted {
        println!("  interrupted: rerun with --resume to finish");
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

pub fn merge(a: MergeArgs) -> anyhow::Result<ExitCode> {
    let rep = sweep::merge::merge(&a.dirs, a.out.as_deref(), !a.no_plots).map_err(lift)?;
    println!(
        "merged {} folder(s) of sweep {}: {} rows",
        a.dirs.len(),
        rep.stats.plan.scene,
        rep.rows
    );
    print_stats(&rep.stats);
    println!("  outputs in {}", rep.dir.display());
    Ok(ExitCode::SUCCESS)
}
