//! Render speed: every image type of a `climb-straight` run, timed one by
//! one (best of `REPS`), and all of them together the way `kresling run`
//! draws them (in parallel, GIF and report included).
//!
//! `cargo bench --bench render` (simulates the scene once first; set
//! `KRESLING_RENDER_DIR` to an existing `kresling run` output folder to skip
//! that).

use std::path::{Path, PathBuf};
use std::time::Instant;

use kresling::render::{self, ImageKind, RunData};

const REPS: usize = 3;

fn run_dir() -> PathBuf {
    if let Ok(d) = std::env::var("KRESLING_RENDER_DIR") {
        return PathBuf::from(d);
    }
    let dir = std::env::temp_dir().join(format!("kresling-bench-render-{}", std::process::id()));
    let scene = kresling::config::scene::Scene::load(Path::new("scenes/climb-straight.toml"))
        .expect("scene");
    let (r, s) = kresling::run::simulate(&scene, scene.contact.model, |_, _| {}).expect("simulate");
    kresling::run::write_outputs(&dir, &scene, &r, &s).expect("outputs");
    render::write_inputs(&dir, &scene).expect("inputs");
    dir
}

/// CPU time of this process (user + system, s), from /proc/self/stat.
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = rest
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // after the command name: state is skipped by the parse; utime, stime are fields 14, 15
    match (f.get(10), f.get(11)) {
        (Some(u), Some(k)) => (u + k) / 100.0,
        _ => f64::NAN,
    }
}

/// Best wall-clock time and the CPU time of that repetition.
fn best(mut f: impl FnMut()) -> (f64, f64) {
    (0..REPS)
        .map(|_| {
            let (t, c) = (Instant::now(), cpu());
            f();
            (t.elapsed().as_secs_f64(), cpu() - c)
        })
        .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
}

fn main() {
    // cargo passes --bench; nothing else is accepted
    let dir = run_dir();
    let t = Instant::now();
    let data = RunData::load(&dir).expect("load");
    let load = t.elapsed().as_secs_f64();
    println!(
        "climb-straight renders ({} samples, {} threads), best of {REPS}",
        data.traj.len(),
        rayon::current_num_threads()
    );
    println!("{:<18} {:>8} {:>8}", "", "wall s", "cpu s");
    println!("{:<18} {:>8.3}", "load folder", load);
    let (mut sum, mut csum) = (0.0, 0.0);
    for k in render::kinds(&data) {
        let (s, c) = best(|| {
            std::hint::black_box(render::render_kind(k, &data).expect("render"));
        });
        sum += s;
        csum += c;
        println!("{:<18} {:>8.3} {:>8.2}", k.file(), s, c);
    }
    let _ = ImageKind::ALL;
    println!("{:<18} {:>8.3} {:>8.2}", "sum (one by one)", sum, csum);
    let (all, call) = best(|| {
        std::hint::black_box(render::render_run(&dir).expect("render_run"));
    });
    println!("{:<18} {:>8.3} {:>8.2}", "render_run (all)", all, call);
    println!("(render_run: load, every image in parallel, report.html, files written)");
}
