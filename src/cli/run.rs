//! `kresling run SCENE` and `kresling compare SCENE`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use kresling::config::scene::Scene;
use kresling::contact::ModelKind;
use kresling::locomotion::sim::{EventKind, Run};
use kresling::output::summary::Summary;
use kresling::run;
use serde_json::json;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ContactArg {
    Analytic,
    Physics,
}

impl From<ContactArg> for ModelKind {
    fn from(c: ContactArg) -> Self {
        match c {
            ContactArg::Analytic => ModelKind::Analytic,
            ContactArg::Physics => ModelKind::Physics,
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
    #[arg(long)]
    seed: Option<u64>,
    /// Run this many seeds (seed, seed + 1, …) in parallel and report the
    /// mean ± std of every estimator metric; per-sample files are the first
    /// seed's.
    #[arg(long, default_value_t = 1)]
    seeds: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Skip the renders (images, GIF, report.html).
    #[arg(long)]
    no_render: bool,
    /// Write the batch smoother's factor graph (variables with initial
    /// values, factors with measurements, noise and kernels, optimised
    /// values) to FILE as JSON (first seed; schema in the README).
    #[arg(long, value_name = "FILE")]
    export_graph: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Output folder (default out/<scene name>-compare/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Skip the renders (images, GIF, report.html).
    #[arg(long)]
    no_render: bool,
}

fn bar(quiet: bool, total: usize, label: &str) -> ProgressBar {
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

fn simulate(scene: &Scene, kind: ModelKind, quiet: bool) -> anyhow::Result<(Run, Summary)> {
    let pb = bar(quiet, scene.gait.cycles.len(), kind.name());
    let r = run::simulate(scene, kind, |done, _| pb.set_position(done as u64))?;
    pb.finish_and_clear();
    Ok(r)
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
    println!(
        "  min clearance {:.6} m, max penetration {:.6} m, wall time {:.3} s",
        if s.min_clearance.is_finite() {
            s.min_clearance
        } else {
            f64::NAN
        },
        s.max_penetration,
        s.wall_time_s
    );
    println!("  outputs in {}", dir.display());
}

fn load(path: &Path, seed: Option<u64>) -> anyhow::Result<Scene> {
    let mut scene = Scene::load(path)?;
    if let Some(s) = seed {
        scene.seed = s;
    }
    Ok(scene)
}

pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    let mut scene = load(&a.scene, a.seed)?;
    if a.seeds == 0 {
        return Err(super::BadInput("--seeds must be at least 1".into()).into());
    }
    let kind = a
        .contact
        .map(ModelKind::from)
        .unwrap_or(scene.contact.model);
    scene.contact.model = kind;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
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
        first.seed = outcome.summary.seed;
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

fn switch_samples(r: &Run) -> Vec<usize> {
    r.events
        .iter()
        .filter(|e| e.kind == EventKind::Switch)
        .map(|e| e.sample)
        .collect()
}

/// Bodies that ever touched the wall, by id.
fn touched(r: &Run) -> std::collections::BTreeSet<String> {
    r.events
        .iter()
        .filter(|e| e.kind == EventKind::ContactStart)
        .filter_map(|e| e.link.map(|l| r.layout.ids[l].clone()))
        .collect()
}

pub fn compare(a: CompareArgs) -> anyhow::Result<ExitCode> {
    let scene = load(&a.scene, None)?;
    if scene.pipe.as_ref().is_some_and(|p| p.geometry.is_none()) {
        return Err(super::BadInput(format!(
            "{}: compare needs a straight or bent pipe (a mesh pipe has no analytic model)",
            a.scene.display()
        ))
        .into());
    }
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-compare", scene.name)));
    let mut results = Vec::new();
    for kind in [ModelKind::Analytic, ModelKind::Physics] {
        let mut sc = scene.clone();
        sc.contact.model = kind;
        let (r, s) = simulate(&sc, kind, a.quiet)?;
        run::write_outputs(&dir.join(kind.name()), &sc, &r, &s)?;
        kresling::render::write_inputs(&dir.join(kind.name()), &sc)?;
        results.push((r, s));
    }
    let (ra, sa) = &results[0];
    let (rp, sp) = &results[1];
    let n = ra.samples.len().min(rp.samples.len());
    let mut max_diff: f64 = 0.0;
    for i in 0..n {
        for (x, y) in [
            (&ra.samples[i].bottom, &rp.samples[i].bottom),
            (&ra.samples[i].top, &rp.samples[i].top),
        ] {
            max_diff = max_diff.max((x.translation.vector - y.translation.vector).norm());
        }
    }
    let sw_a = switch_samples(ra);
    let sw_p = switch_samples(rp);
    let ta = touched(ra);
    let tp = touched(rp);
    let only_a: Vec<&String> = ta.difference(&tp).collect();
    let only_p: Vec<&String> = tp.difference(&ta).collect();
    let pairs: Vec<serde_json::Value> = (0..sw_a.len().max(sw_p.len()))
        .map(|i| json!({"cycle": i + 1, "analytic": sw_a.get(i), "physics": sw_p.get(i)}))
        .collect();
    let halts = |r: &Run| -> Vec<serde_json::Value> {
        r.cycles
            .iter()
            .map(|c| json!({"cycle": c.cycle, "halted": c.halted, "link": c.halt_link.map(|l| r.layout.ids[l].clone()), "sample": c.last_sample}))
            .collect()
    };
    // contacts the scene's rule let through: bodies that touched the wall
    // but may not halt a cycle (for the tip rule: everything but the free end)
    let missed = |r: &Run| -> Vec<serde_json::Value> {
        let mut out = Vec::new();
        for c in &r.cycles {
            let first = r
                .cycles
                .iter()
                .take_while(|x| x.cycle < c.cycle)
                .last()
                .map_or(1, |x| x.last_sample + 1);
            let free = match c.anchored {
                kresling::locomotion::gait::End::Bottom => r.layout.top(),
                kresling::locomotion::gait::End::Top => 0,
            };
            let mut worst: std::collections::BTreeMap<usize, f64> =
                std::collections::BTreeMap::new();
            for smp in
                &r.samples[first.min(r.samples.len())..=c.last_sample.min(r.samples.len() - 1)]
            {
                for (b, cl) in smp.clearances.iter().enumerate() {
                    let may_halt = scene.contact.rule.bodies
                        == kresling::locomotion::gait::Bodies::Whole
                        || b == free;
                    if !may_halt && *cl <= 0.0 {
                        let e = worst.entry(b).or_insert(0.0);
                        *e = e.max(-cl);
                    }
                }
            }
            for (b, depth) in worst {
                out.push(
                    json!({"cycle": c.cycle, "link": r.layout.ids[b], "max_penetration": depth}),
                );
            }
        }
        out
    };
    let missed_a = missed(ra);
    let missed_p = missed(rp);
    let out = json!({
        "scene": scene.name,
        "analytic": sa,
        "physics": sp,
        "switch_samples": pairs,
        "halts": {"analytic": halts(ra), "physics": halts(rp)},
        "compared_samples": n,
        "max_position_difference": max_diff,
        "contacts_only_analytic": only_a,
        "contacts_only_physics": only_p,
        "missed_by_rule": {"rule": scene.contact.rule.bodies.name(), "analytic": missed_a, "physics": missed_p},
    });
    run::write(
        &dir.join("comparison.json"),
        format!("{}\n", serde_json::to_string_pretty(&out)?).as_bytes(),
    )?;
    println!(
        "compare {}  ({} bodies: {})",
        scene.name,
        scene.contact.rule.bodies.name(),
        dir.display()
    );
    println!("{:>6} {:>10} {:>10}", "cycle", "analytic", "physics");
    for (i, p) in pairs.iter().enumerate() {
        let f = |v: &serde_json::Value| v.as_u64().map_or("-".to_string(), |x| x.to_string());
        println!(
            "{:>6} {:>10} {:>10}",
            i + 1,
            f(&p["analytic"]),
            f(&p["physics"])
        );
    }
    println!(
        "final top height: analytic {:.4} m, physics {:.4} m; max position difference {:.6} m",
        sa.final_top_height, sp.final_top_height, max_diff
    );
    println!(
        "max penetration: analytic {:.6} m, physics {:.6} m; wall time {:.3} s vs {:.3} s",
        sa.max_penetration, sp.max_penetration, sa.wall_time_s, sp.wall_time_s
    );
    for (name, m) in [("analytic", &missed_a), ("physics", &missed_p)] {
        if !m.is_empty() {
            println!(
                "{name}: {} wall contact(s) that the {} rule does not check, e.g. {} in cycle {} ({:.6} m deep)",
                m.len(),
                scene.contact.rule.bodies.name(),
                m[0]["link"].as_str().unwrap_or(""),
                m[0]["cycle"],
                m[0]["max_penetration"].as_f64().unwrap_or(0.0)
            );
        }
    }
    if !only_a.is_empty() || !only_p.is_empty() {
        println!("contacts seen by one model only: analytic {only_a:?}, physics {only_p:?}");
    }
    if !a.no_render {
        let files = kresling::render::render_compare(&dir).map_err(super::render::err)?;
        println!("{} render(s) and reports in {}", files.len(), dir.display());
    }
    Ok(ExitCode::SUCCESS)
}
