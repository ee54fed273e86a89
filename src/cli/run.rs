//! `kresling run SCENE`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use kresling::config::scene::Scene;
use kresling::contact::ModelKind;
use kresling::output::outcome::RunStatus;
use kresling::output::summary::Summary;
use kresling::run;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ContactArg {
    Analytic,
    Physics,
    Dynamic,
}

impl From<ContactArg> for ModelKind {
    fn from(c: ContactArg) -> Self {
        match c {
            ContactArg::Analytic => ModelKind::Analytic,
            ContactArg::Physics => ModelKind::Physics,
            ContactArg::Dynamic => ModelKind::Dynamic,
        }
    }
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Output folder (default out/<scene name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the scene's contact model.
    #[arg(long, value_enum)]
    contact: Option<ContactArg>,
    /// Override the scene's seed.
    #[arg(long, allow_negative_numbers = true, value_parser = super::whole_u64)]
    seed: Option<u64>,
    /// Run this many seeds (seed, seed + 1, …) in parallel and report the
    /// mean ± std of every estimator metric; per-sample files are the first
    /// seed's.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = super::whole_usize)]
    seeds: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Skip the renders (images, GIF, report.html).
    #[arg(long)]
    no_render: bool,
    /// Run only these estimators (comma-separated: model_only, imu_only,
    /// ekf, eskf, smoother, fixed_lag), overriding `[estimators] run`.
    #[arg(long, value_delimiter = ',')]
    estimators: Option<Vec<String>>,
    /// Write the batch smoother's factor graph (variables with initial
    /// values, factors with measurements, noise and kernels, optimised
    /// values) to FILE as JSON (first seed; the README summarises the schema, the
    /// module docs of `estimation::smoother::export` give it in full).
    #[arg(long, value_name = "FILE")]
    export_graph: Option<PathBuf>,
}

/// A progress bar of `total` cycles, hidden when `quiet`.
pub(super) fn bar(quiet: bool, total: usize, label: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total as u64);
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} cycles {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}

/// A length in metres to the micrometre, without a sign on a value that
/// rounds to zero (`-0.000000` reads as a penetration that is not there).
fn micro(x: f64) -> String {
    let r = (x * 1e6).round() / 1e6;
    format!("{:.6}", if r == 0.0 { 0.0 } else { r })
}

fn print_summary(s: &Summary, dir: &Path) {
    println!(
        "scene {}  contact {} ({})  profile {}  seed {}",
        s.scene, s.contact_model, s.contact_bodies, s.gait_profile, s.seed
    );
    println!(
        "  {} samples, {} cycles, {} switches, {} halted by contact, {} wall contacts",
        s.samples, s.cycles, s.switches, s.halts, s.wall_contacts
    );
    println!(
        "  final height: bottom {:.4} m, top {:.4} m (climbed {:.4} m)",
        s.final_bottom_height, s.final_top_height, s.climbed
    );
    if let Some(o) = &s.outcome {
        let status = match o.status {
            RunStatus::Climbed => "climbed",
            RunStatus::Stalled => "stalled",
            RunStatus::Fell => "fell",
        };
        println!(
            "  outcome: {status}, progress {:.4} m along the pipe ({:.4} m per cycle), {} stalled cycle(s); {} (needs {} × {:.4} m)",
            o.progress,
            o.progress_per_cycle,
            o.stalled_cycles,
            if o.success { "success" } else { "no success" },
            o.success_fraction,
            o.reference_progress
        );
    }
    if s.min_clearance.is_finite() {
        println!(
            "  min clearance {} m, max penetration {} m, wall time {:.3} s",
            micro(s.min_clearance),
            micro(s.max_penetration),
            s.wall_time_s
        );
    } else {
        println!("  no wall (free space), wall time {:.3} s", s.wall_time_s);
    }
    if let Some(d) = &s.dynamics {
        println!(
            "  dynamic: {}; progress {:.4} m (kinematic {:.4} m, efficiency {}); max normal force {:.3} N; slip {:.4} m",
            match d.fall_sample {
                Some(i) if d.fell => format!("fell at sample {i}"),
                _ => "held".to_string(),
            },
            d.progress,
            d.kinematic_progress,
            d.efficiency.map_or("-".to_string(), |e| format!("{e:.3}")),
            d.max_normal_force,
            d.total_slip
        );
    }
    println!("  outputs in {}", dir.display());
}

/// The scene at `path`, its seed replaced by `seed` when given.
pub(super) fn load(path: &Path, seed: Option<u64>) -> anyhow::Result<Scene> {
    load_with(path, seed, None)
}

/// [`load`], with `[estimators] run` replaced by `estimators` when given.
fn load_with(
    path: &Path,
    seed: Option<u64>,
    estimators: Option<&[String]>,
) -> anyhow::Result<Scene> {
    let mut scene = match estimators {
        None => Scene::load(path)?,
        Some(list) => {
            super::check_estimators(list)?;
            let mut table = kresling::config::input::read_toml(path)?;
            Scene::override_estimators(&mut table, list);
            Scene::from_table(path, &table)?
        }
    };
    if let Some(s) = seed {
        scene.set_seed(s);
    }
    Ok(scene)
}

pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    let mut scene = load_with(&a.scene, a.seed, a.estimators.as_deref())?;
    if a.seeds == 0 {
        return Err(super::BadInput("--seeds must be at least 1".into()).into());
    }
    let kind = a
        .contact
        .map(ModelKind::from)
        .unwrap_or(scene.contact.model);
    if kind == ModelKind::Analytic && scene.pipe.as_ref().is_some_and(|p| p.geometry.is_none()) {
        return Err(super::BadInput(format!(
            "--contact analytic: {} has a mesh pipe, which has no analytic model (it needs a straight or bent pipe); use physics or dynamic",
            a.scene.display()
        ))
        .into());
    }
    scene.contact.model = kind;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    super::writable_out(&dir)?;
    if a.seeds > 1 && scene.imu.is_none() && scene.estimators.is_none() {
        return Err(super::BadInput(format!(
            "--seeds {}: {} has no [imu] or [estimators] section, so there are no estimator metrics to average over seeds (the summary would be the first seed's); use `kresling sweep --seeds N` for a Monte Carlo sweep",
            a.seeds,
            a.scene.display()
        ))
        .into());
    }
    if a.export_graph.is_some() && scene.imu.is_none() && scene.estimators.is_none() {
        return Err(super::BadInput(format!(
            "--export-graph: {} has no [imu] or [estimators] section, so no smoother runs",
            a.scene.display()
        ))
        .into());
    }
    let (outcome, summary) = if a.seeds == 1 {
        let pb = bar(a.quiet, scene.gait.cycles.len(), kind.name());
        let o = run::simulate_and_estimate(&scene, kind, |done, _| pb.set_position(done as u64))?;
        pb.finish_and_clear();
        let s = o.summary.clone();
        (o, s)
    } else {
        if !a.quiet {
            eprintln!(
                "running {} seeds from {} ({} contact)…",
                a.seeds,
                scene.seed,
                kind.name()
            );
        }
        let (mut list, s) = run::run_seeds(&scene, kind, a.seeds)?;
        (list.swap_remove(0), s)
    };
    run::write_outputs(&dir, &scene, &outcome.run, &summary)?;
    if let Some(e) = &outcome.eval {
        run::write_estimation(&dir, &scene, &outcome.run, e)?;
    }
    kresling::render::write_inputs(&dir, &scene)?;
    if let Some(path) = &a.export_graph {
        let default = kresling::estimation::config::EstimatorsSpec::default();
        let mut first = scene.clone();
        first.set_seed(outcome.summary.seed);
        let setup = kresling::estimation::runner::scene_setup(&first, &default)
            .ok_or_else(|| anyhow::anyhow!("--export-graph: no estimation setup"))?;
        let json = kresling::estimation::runner::graph_json(
            &setup,
            &outcome.run,
            outcome.eval.as_ref().and_then(|e| e.imu.as_ref()),
        )
        .map_err(|e| anyhow::anyhow!("--export-graph: the smoother failed: {e}"))?;
        kresling::output::atomic::write_atomic(path, json.as_bytes())
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
        println!("  factor graph in {}", path.display());
    }
    print_summary(&summary, &dir);
    print_estimators(&summary, a.seeds);
    if !a.no_render {
        let files = kresling::render::render_run(&dir).map_err(super::render::err)?;
        println!(
            "  {} render(s) and report.html in {}",
            files.len() - 1,
            dir.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn print_estimators(s: &Summary, seeds: usize) {
    let Some(est) = &s.estimators else {
        return;
    };
    if let Some(info) = &s.estimation {
        println!(
            "  estimation: IMU {} ({}), {} reading(s) lost{}",
            info.imu_model.as_deref().unwrap_or("none"),
            info.imu_kind.as_deref().unwrap_or("-"),
            info.imu_lost,
            if seeds > 1 {
                format!(", mean ± std over {seeds} seeds")
            } else {
                String::new()
            }
        );
        for [name, why] in &info.skipped {
            println!("  skipped {name}: {why}");
        }
    }
    println!(
        "  {:<11} {:>21} {:>15} {:>21} {:>12} {:>14} {:>14}",
        "estimator",
        "rmse pos [mm]",
        "[% length]",
        "rmse rot [deg]",
        "max rot",
        "NEES mean",
        "NEES in 95 %"
    );
    let f = |v: &serde_json::Value, k: &str, scale: f64, prec: usize| -> String {
        match v.get(k).and_then(|x| x.as_f64()) {
            Some(x) => match v.get(format!("{k}_std")).and_then(|x| x.as_f64()) {
                Some(sd) => format!("{:.p$} ± {:.p$}", x * scale, sd * scale, p = prec),
                None => format!("{:.p$}", x * scale, p = prec),
            },
            None => "-".into(),
        }
    };
    for (name, v) in est {
        println!(
            "  {:<11} {:>21} {:>15} {:>21} {:>12} {:>14} {:>14}",
            name,
            f(v, "rmse_position", 1e3, 3),
            f(v, "rmse_position_pct", 1.0, 2),
            f(v, "rmse_orientation_deg", 1.0, 3),
            f(v, "max_orientation_deg", 1.0, 2),
            f(v, "nees_mean", 1.0, 1),
            f(v, "nees_in_bounds", 1.0, 3),
        );
    }
}
