//! `kresling compare SCENE`: the scene with all three contact models
//! (analytic, physics, dynamic), their differences in `comparison.json`, and
//! a table on stdout. The switch-by-switch comparison is between the two
//! kinematic models; the dynamic run is compared with the physics run by
//! its disk trajectories and reported with its forces and outcome.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use kresling::config::scene::Scene;
use kresling::contact::ModelKind;
use kresling::locomotion::gait::{Bodies, End};
use kresling::locomotion::sim::{EventKind, Run};
use kresling::output::summary::Summary;
use kresling::run;
use serde_json::{Value, json};

use super::run::{bar, load};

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
    super::writable_out(&dir)?;
    let results = run_all(&scene, &dir, a.quiet)?;
    let c = Comparison::of(&scene, &results[0], &results[1]);
    let (rd, sd) = &results[2];
    let n_d = rd.samples.len().min(results[1].0.samples.len());
    let d_diff = max_position_difference(&results[1].0, rd, n_d);
    let mut json = c.json();
    json["dynamic"] = serde_json::to_value(sd)?;
    json["dynamic_vs_physics"] =
        json!({"compared_samples": n_d, "max_position_difference": d_diff});
    run::write(
        &dir.join("comparison.json"),
        format!("{}\n", serde_json::to_string_pretty(&json)?).as_bytes(),
    )?;
    c.print(&dir);
    print_dynamic(sd, n_d, d_diff);
    if !a.no_render {
        let files = kresling::render::render_compare(&dir).map_err(super::render::err)?;
        println!("{} render(s) and reports in {}", files.len(), dir.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn simulate(scene: &Scene, kind: ModelKind, quiet: bool) -> anyhow::Result<(Run, Summary)> {
    let pb = bar(quiet, scene.gait.cycles.len(), kind.name());
    let r = run::simulate(scene, kind, |done, _| pb.set_position(done as u64))?;
    pb.finish_and_clear();
    Ok(r)
}

/// The dynamic run's line of the table.
fn print_dynamic(sd: &Summary, n: usize, diff: f64) {
    let Some(d) = &sd.dynamics else {
        return;
    };
    println!(
        "dynamic: {} after {} samples, progress {:.4} m (efficiency {}), max normal force {:.3} N, slip {:.4} m; max position difference from physics {diff:.6} m over {n} samples",
        if d.fell { "fell" } else { "held" },
        sd.samples,
        d.progress,
        d.efficiency.map_or("-".to_string(), |e| format!("{e:.3}")),
        d.max_normal_force,
        d.total_slip
    );
}

/// The scene with the analytic, the physics and the dynamic contact model,
/// each run's files (and a copy of its inputs) in `dir/<model>/`.
fn run_all(scene: &Scene, dir: &Path, quiet: bool) -> anyhow::Result<Vec<(Run, Summary)>> {
    let mut results = Vec::new();
    for kind in [ModelKind::Analytic, ModelKind::Physics, ModelKind::Dynamic] {
        let mut sc = scene.clone();
        sc.contact.model = kind;
        let (r, s) = simulate(&sc, kind, quiet)?;
        run::write_outputs(&dir.join(kind.name()), &sc, &r, &s)?;
        kresling::render::write_inputs(&dir.join(kind.name()), &sc)?;
        results.push((r, s));
    }
    Ok(results)
}

/// What differs between the analytic (`a`) and the physics (`p`) run.
struct Comparison<'a> {
    scene: &'a Scene,
    sa: &'a Summary,
    sp: &'a Summary,
    ra: &'a Run,
    rp: &'a Run,
    /// Samples in both runs.
    n: usize,
    /// Largest end-disk position difference over those samples (m).
    max_diff: f64,
    /// Per cycle: the switch sample of each run.
    pairs: Vec<Value>,
    /// Bodies that touched the wall in one run only.
    only_a: Vec<String>,
    only_p: Vec<String>,
    /// Contacts the scene's rule let through, per run.
    missed_a: Vec<Value>,
    missed_p: Vec<Value>,
}

impl<'a> Comparison<'a> {
    fn of(scene: &'a Scene, (ra, sa): &'a (Run, Summary), (rp, sp): &'a (Run, Summary)) -> Self {
        let n = ra.samples.len().min(rp.samples.len());
        let sw_a = switch_samples(ra);
        let sw_p = switch_samples(rp);
        let ta = touched(ra);
        let tp = touched(rp);
        let pairs: Vec<Value> = (0..sw_a.len().max(sw_p.len()))
            .map(|i| json!({"cycle": i + 1, "analytic": sw_a.get(i), "physics": sw_p.get(i)}))
            .collect();
        Comparison {
            scene,
            sa,
            sp,
            ra,
            rp,
            n,
            max_diff: max_position_difference(ra, rp, n),
            pairs,
            only_a: ta.difference(&tp).cloned().collect(),
            only_p: tp.difference(&ta).cloned().collect(),
            missed_a: missed(scene, ra),
            missed_p: missed(scene, rp),
        }
    }

    /// `comparison.json`.
    fn json(&self) -> Value {
        json!({
            "scene": self.scene.name,
            "analytic": self.sa,
            "physics": self.sp,
            "switch_samples": self.pairs,
            "halts": {"analytic": halts(self.ra), "physics": halts(self.rp)},
            "compared_samples": self.n,
            "max_position_difference": self.max_diff,
            "contacts_only_analytic": self.only_a,
            "contacts_only_physics": self.only_p,
            "missed_by_rule": {"rule": self.scene.contact.rule.bodies.name(), "analytic": self.missed_a, "physics": self.missed_p},
        })
    }

    /// The table of switch samples per cycle and the differences.
    fn print(&self, dir: &Path) {
        let (scene, sa, sp) = (self.scene, self.sa, self.sp);
        println!(
            "compare {}  ({} bodies: {})",
            scene.name,
            scene.contact.rule.bodies.name(),
            dir.display()
        );
        println!("{:>6} {:>10} {:>10}", "cycle", "analytic", "physics");
        for (i, p) in self.pairs.iter().enumerate() {
            let f = |v: &Value| v.as_u64().map_or("-".to_string(), |x| x.to_string());
            println!(
                "{:>6} {:>10} {:>10}",
                i + 1,
                f(&p["analytic"]),
                f(&p["physics"])
            );
        }
        println!(
            "final top height: analytic {:.4} m, physics {:.4} m; max position difference {:.6} m",
            sa.final_top_height, sp.final_top_height, self.max_diff
        );
        println!(
            "max penetration: analytic {:.6} m, physics {:.6} m; wall time {:.3} s vs {:.3} s",
            sa.max_penetration, sp.max_penetration, sa.wall_time_s, sp.wall_time_s
        );
        for (name, m) in [("analytic", &self.missed_a), ("physics", &self.missed_p)] {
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
        let (only_a, only_p) = (&self.only_a, &self.only_p);
        if !only_a.is_empty() || !only_p.is_empty() {
            println!("contacts seen by one model only: analytic {only_a:?}, physics {only_p:?}");
        }
    }
}

/// Largest distance between the two runs' bottom or top disks over the
/// first `n` samples (m).
fn max_position_difference(ra: &Run, rp: &Run, n: usize) -> f64 {
    let mut max_diff: f64 = 0.0;
    for i in 0..n {
        for (x, y) in [
            (&ra.samples[i].bottom, &rp.samples[i].bottom),
            (&ra.samples[i].top, &rp.samples[i].top),
        ] {
            max_diff = max_diff.max((x.translation.vector - y.translation.vector).norm());
        }
    }
    max_diff
}

fn switch_samples(r: &Run) -> Vec<usize> {
    r.events
        .iter()
        .filter(|e| e.kind == EventKind::Switch)
        .map(|e| e.sample)
        .collect()
}

/// Bodies that ever touched the wall, by id.
fn touched(r: &Run) -> BTreeSet<String> {
    r.events
        .iter()
        .filter(|e| e.kind == EventKind::ContactStart)
        .filter_map(|e| e.link.map(|l| r.layout.ids[l].clone()))
        .collect()
}

/// Per cycle: whether a contact halted it, by which body, at which sample.
fn halts(r: &Run) -> Vec<Value> {
    r.cycles
        .iter()
        .map(|c| json!({"cycle": c.cycle, "halted": c.halted, "link": c.halt_link.map(|l| r.layout.ids[l].clone()), "sample": c.last_sample}))
        .collect()
}

/// Contacts the scene's rule let through: bodies that touched the wall
/// but may not halt a cycle (for the tip rule: everything but the free
/// end), with the deepest penetration per cycle and body.
fn missed(scene: &Scene, r: &Run) -> Vec<Value> {
    let mut out = Vec::new();
    for c in &r.cycles {
        let first = r
            .cycles
            .iter()
            .take_while(|x| x.cycle < c.cycle)
            .last()
            .map_or(1, |x| x.last_sample + 1);
        let free = match c.anchored {
            End::Bottom => r.layout.top(),
            End::Top => 0,
        };
        let mut worst: BTreeMap<usize, f64> = BTreeMap::new();
        for smp in &r.samples[first.min(r.samples.len())..=c.last_sample.min(r.samples.len() - 1)] {
            for (b, cl) in smp.clearances.iter().enumerate() {
                let may_halt = scene.contact.rule.bodies == Bodies::Whole || b == free;
                if !may_halt && *cl <= 0.0 {
                    let e = worst.entry(b).or_insert(0.0);
                    *e = e.max(-cl);
                }
            }
        }
        for (b, depth) in worst {
            out.push(json!({"cycle": c.cycle, "link": r.layout.ids[b], "max_penetration": depth}));
        }
    }
    out
}
