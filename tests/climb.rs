//! The co-simulation: the paper's numbers, climbing after contact, analytic
//! vs physics, whole-body vs tip rule, penetration, determinism, bad scenes.

#[path = "common/cli.rs"]
mod cli;
#[path = "common/outputs.rs"]
mod outputs;

use std::path::Path;

use cli::kresling;
use kresling::config::scene::Scene;
use kresling::contact::ModelKind;
use kresling::locomotion::sim::EventKind;
use kresling::run;

fn scene(name: &str) -> Scene {
    Scene::load(Path::new(&format!("scenes/{name}.toml"))).unwrap_or_else(|e| panic!("{e}"))
}

fn heights(name: &str) -> Vec<f64> {
    let s = scene(name);
    let (_, sum) = run::simulate(&s, s.contact.model, |_, _| {}).unwrap();
    sum.cycle_base_heights
}

#[test]
fn paper_profile_free_space_heights() {
    // docs/seed-errata.md, recomputed independently there
    let a = heights("paper-seq-a-free");
    let want_a = [0.03085, 0.02014, 0.04628, 0.03168, 0.04886];
    for (g, w) in a.iter().zip(want_a) {
        assert!((g - w).abs() < 1e-5, "seq A {a:?}");
    }
    let b = heights("paper-seq-b-free");
    let want_b = [0.03592, 0.01306, 0.05878, 0.04572, 0.10776];
    for (g, w) in b.iter().zip(want_b) {
        assert!((g - w).abs() < 1.1e-5, "seq B {b:?}");
    }
}

#[test]
fn exact_profile_differs_from_paper_and_composes_rotations() {
    // the exact twin starts from the rest lengths and rebases with full
    // poses; its first cycle reaches the same pose (same targets from a
    // straight start), later ones differ
    let paper = heights("paper-seq-a-free");
    let exact = heights("paper-seq-a-free-exact");
    assert!((paper[0] - exact[0]).abs() < 1e-12);
    assert!((paper[2] - exact[2]).abs() > 1e-3);
}

#[test]
fn keeps_climbing_after_first_contact_in_the_paper_pipe() {
    let s = scene("paper-seq-b-pipe");
    let (r, _) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    let first_halt = r
        .cycles
        .iter()
        .position(|c| c.halted)
        .expect("the pipe is touched");
    // the seed code's first contact: cycle 3 anchors at 40.53 mm and then freezes
    assert_eq!(first_halt, 2);
    assert!((r.cycles[2].new_anchor.translation.z - 0.0405339).abs() < 1e-6);
    let bases: Vec<f64> = r
        .cycles
        .iter()
        .map(|c| c.new_anchor.translation.z)
        .collect();
    for w in bases[first_halt..].windows(2) {
        assert!(
            (w[1] - w[0]).abs() > 1e-4,
            "frozen after contact: {bases:?}"
        );
    }
    // and every cycle after the first contact records samples (moves)
    for c in &r.cycles[first_halt + 1..] {
        let prev = r.cycles[c.cycle - 2].last_sample;
        assert!(c.last_sample > prev + 1, "cycle {} did not move", c.cycle);
    }
}

#[test]
fn climb_straight_gains_height_every_stride() {
    let s = scene("climb-straight");
    let (r, sum) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    assert!(r.cycles.len() >= 10);
    // bases alternate top/bottom; each base is higher than the last base of the same disk
    for w in sum.cycle_base_heights.windows(3) {
        assert!(w[2] > w[0] + 0.02, "{:?}", sum.cycle_base_heights);
    }
    assert!(sum.climbed > 0.3);
    assert!(
        sum.max_penetration < 1e-6,
        "refined halts touch without penetrating"
    );
}

fn switches(r: &kresling::locomotion::sim::Run) -> Vec<usize> {
    r.events
        .iter()
        .filter(|e| e.kind == EventKind::Switch)
        .map(|e| e.sample)
        .collect()
}

#[test]
fn analytic_and_physics_agree_on_a_straight_pipe() {
    let s = scene("climb-straight");
    let (ra, _) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    let (rp, sp) = run::simulate(&s, ModelKind::Physics, |_, _| {}).unwrap();
    let (sa, sb) = (switches(&ra), switches(&rp));
    assert_eq!(sa.len(), sb.len());
    // the switch sample within each cycle agrees to ±1 (a sample is 1 % of a
    // cycle; the faceted wall lies up to r (1/cos(π/64) − 1) = 32 µm outside
    // the true circle, so rapier may touch a sample later)
    let within = |sw: &[usize]| -> Vec<usize> {
        let mut prev = 0;
        sw.iter()
            .map(|&x| {
                let d = x - prev;
                prev = x;
                d
            })
            .collect()
    };
    let (wa, wb) = (within(&sa), within(&sb));
    for (k, (a, b)) in wa.iter().zip(&wb).enumerate() {
        assert!(
            a.abs_diff(*b) <= 1,
            "cycle {}: switch after {a} vs {b} samples ({sa:?} vs {sb:?})",
            k + 1
        );
    }
    // the halting configurations agree: same interpolation parameter to a
    // fraction of a sample, and positions to the faceting error summed over
    // the cycles
    for (ca, cp) in ra.cycles.iter().zip(&rp.cycles) {
        assert!(
            (ca.param - cp.param).abs() < 0.01,
            "cycle {}: a = {} vs {}",
            ca.cycle,
            ca.param,
            cp.param
        );
        let d = (ca.new_anchor.translation.vector - cp.new_anchor.translation.vector).norm();
        assert!(
            d < 1e-4 * ca.cycle as f64,
            "cycle {}: anchors {d} m apart",
            ca.cycle
        );
    }
    assert!(sp.max_penetration <= 1e-4);
}

#[test]
fn whole_body_rule_sees_the_bulge_tip_rule_misses_it() {
    let w = scene("bulge-whole");
    let (rw, sw) = run::simulate(&w, ModelKind::Analytic, |_, _| {}).unwrap();
    let halt = rw.cycles[0].halt_link.expect("whole halts the first cycle");
    let id = &rw.layout.ids[halt];
    assert!(
        id.starts_with("s2"),
        "the middle section touches first, got {id}"
    );
    assert!(sw.max_penetration < 1e-6);
    let t = scene("bulge-tip");
    let (rt, st) = run::simulate(&t, ModelKind::Analytic, |_, _| {}).unwrap();
    assert!(
        !rt.cycles[0].halted,
        "the tip rule never checks the mid-body"
    );
    assert!(
        st.max_penetration > 2e-3,
        "so the mid-body goes through the wall"
    );
    // physics agrees
    let (rp, _) = run::simulate(&w, ModelKind::Physics, |_, _| {}).unwrap();
    assert!(rp.layout.ids[rp.cycles[0].halt_link.unwrap()].starts_with("s2"));
}

#[test]
fn compare_reports_the_missed_bulge() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = kresling(&[
        "compare",
        "scenes/bulge-tip.toml",
        "--quiet",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("tip rule does not check"), "{out}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("comparison.json")).unwrap())
            .unwrap();
    let missed = v["missed_by_rule"]["physics"].as_array().unwrap();
    assert!(
        missed
            .iter()
            .any(|m| m["link"].as_str().unwrap().starts_with("s2"))
    );
    assert!(v["switch_samples"].as_array().unwrap().len() == 2);
    assert!(v["max_position_difference"].as_f64().unwrap() < 1e-3);
}

#[test]
fn shipped_physics_scenes_do_not_penetrate() {
    for name in ["climb-straight", "climb-inclined"] {
        let s = scene(name);
        assert_eq!(s.contact.model, ModelKind::Physics);
        let (r, sum) = run::simulate(&s, ModelKind::Physics, |_, _| {}).unwrap();
        assert!(
            sum.max_penetration <= 1e-4,
            "{name}: {}",
            sum.max_penetration
        );
        for smp in &r.samples {
            assert!(smp.penetration <= 1e-4);
        }
        assert!(sum.climbed > 0.3, "{name} climbs");
    }
}

#[test]
fn runs_are_byte_identical() {
    let d1 = tempfile::tempdir().unwrap();
    let d2 = tempfile::tempdir().unwrap();
    for d in [&d1, &d2] {
        let (code, _, err) = kresling(&[
            "run",
            "scenes/climb-straight.toml",
            "--quiet",
            "--out",
            d.path().to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    for f in ["trajectory.csv", "events.csv", "clearance.csv"] {
        let a = std::fs::read(d1.path().join(f)).unwrap();
        let b = std::fs::read(d2.path().join(f)).unwrap();
        assert!(a == b && !a.is_empty(), "{f} differs");
    }
    outputs::same_summary(d1.path(), d2.path());
    // the CSV has the documented columns
    let traj = std::fs::read_to_string(d1.path().join("trajectory.csv")).unwrap();
    let header = traj.lines().next().unwrap();
    for col in [
        "sample",
        "time",
        "cycle",
        "mode",
        "anchored",
        "bottom_x",
        "top_qw",
        "s3_l3",
        "min_clearance",
        "contact",
        "touching_link",
    ] {
        assert!(header.split(',').any(|c| c == col), "missing column {col}");
    }
}

fn bad_scene(text: &str) -> (i32, String) {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    let model = std::fs::canonicalize("models/kresling-3.toml").unwrap();
    std::fs::write(&f, text.replace("MODEL", model.to_str().unwrap())).unwrap();
    let (code, _, err) = kresling(&[
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    (code, err)
}

const OK_GAIT: &str = "[gait]\nsamples_per_cycle = 10\nsample_period = 0.1\n[[gait.cycles]]\ntendons = [[0.045,0.045,0.045],[0.045,0.045,0.045],[0.045,0.045,0.045]]\n";

#[test]
fn bad_scenes_exit_2_with_clear_errors() {
    let (code, err) = bad_scene(&format!("robot = \"nowhere.toml\"\n{OK_GAIT}"));
    assert_eq!(code, 2);
    assert!(
        err.contains("robot") && err.contains("nowhere.toml"),
        "{err}"
    );

    let (code, err) = bad_scene(&format!(
        "robot = \"MODEL\"\n[pipe]\nkind = \"straight\"\nradius = 0.012\nstart = [0,0,0]\naxis = [0,0,1]\nlength = 1.0\n{OK_GAIT}"
    ));
    assert_eq!(code, 2);
    assert!(
        err.contains("pipe.radius") && err.contains("does not fit"),
        "{err}"
    );

    let (code, err) = bad_scene(&format!(
        "robot = \"MODEL\"\n[pipe]\nkind = \"straight\"\nradius = 0.02625\nstart = [0,0,0]\naxis = [0,0,1]\nlength = 1.0\n[initial]\nposition = [0.02, 0, 0]\n{OK_GAIT}"
    ));
    assert_eq!(code, 2);
    assert!(
        err.contains("does not fit the pipe at its initial pose"),
        "{err}"
    );

    let (code, err) = bad_scene(
        &OK_GAIT
            .replace("samples_per_cycle = 10", "samples_per_cycle = 0")
            .replace("[gait]", "robot = \"MODEL\"\n[gait]"),
    );
    assert_eq!(code, 2);
    assert!(err.contains("gait.samples_per_cycle = 0"), "{err}");

    let (code, err) = bad_scene(&format!(
        "robot = \"MODEL\"\ncolour = 3\n{OK_GAIT}[contact]\nmodel = \"analytic\"\nstiffness = 2\n"
    ));
    assert_eq!(code, 2);
    assert!(
        err.contains("colour")
            && err.contains("contact.stiffness")
            && err.contains("unknown field"),
        "{err}"
    );

    let (code, err) = bad_scene(&format!(
        "robot = \"MODEL\"\n{}",
        OK_GAIT.replace("[[0.045,0.045,0.045],[0.045", "[[0.045,0.09,0.045],[0.045")
    ));
    assert_eq!(code, 2);
    assert!(
        err.contains("gait.cycles[0].tendons[0][1]") && err.contains("outside"),
        "{err}"
    );

    let (code, err) = bad_scene("robot = \"MODEL\"\n");
    assert_eq!(code, 2);
    assert!(err.contains("[gait]"), "{err}");
}

#[test]
fn check_accepts_every_shipped_scene() {
    for entry in std::fs::read_dir("scenes").unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let (code, out, err) = kresling(&["check", p.to_str().unwrap()]);
            assert_eq!(code, 0, "{}: {err}", p.display());
            assert!(out.contains("ok: scene"));
        }
    }
}

#[test]
fn truth_differs_from_the_model_and_is_seeded() {
    let s = scene("estimate-climb");
    let truth = s.truth.as_ref().expect("estimate-climb has a [truth]");
    assert!(
        (truth.model.sections[0].tendon_radius - 1.03 * s.model.sections[0].tendon_radius).abs()
            < 1e-15
    );
    assert!(
        (truth.model.sections[2].link_length - (s.model.sections[2].link_length + 0.001)).abs()
            < 1e-15
    );
    let (r1, _) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    let (r2, _) = run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap();
    assert_eq!(r1.samples, r2.samples, "same seed, same truth");
    // true lengths differ from the commanded ones by the actuator error
    let diff: f64 = r1.samples[1..]
        .iter()
        .flat_map(|x| {
            x.tendons
                .iter()
                .zip(&x.commanded)
                .flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs()))
        })
        .fold(0.0, f64::max);
    assert!(diff > 1e-6 && diff < 2e-3, "actuator error {diff}");
    let mut other = s.clone();
    other.seed = 7;
    let (r3, _) = run::simulate(&other, ModelKind::Analytic, |_, _| {}).unwrap();
    assert_ne!(
        r1.samples[5].tendons, r3.samples[5].tendons,
        "another seed, another draw"
    );
    // and without [truth] the truth is the model, exactly
    let plain = scene("climb-straight");
    let (rp, _) = run::simulate(&plain, ModelKind::Analytic, |_, _| {}).unwrap();
    assert!(rp.samples.iter().all(|x| x.tendons == x.commanded));
}

#[test]
fn a_noisy_truth_still_climbs_without_penetrating() {
    let s = scene("estimate-climb");
    for seed in 1..=4 {
        let mut sc = s.clone();
        sc.seed = seed;
        let (_, sum) = run::simulate(&sc, ModelKind::Physics, |_, _| {}).unwrap();
        assert!(
            sum.max_penetration <= 1e-4,
            "seed {seed}: {}",
            sum.max_penetration
        );
        assert!(sum.climbed > 0.2, "seed {seed}: climbed {}", sum.climbed);
    }
}

#[test]
fn climbs_through_the_elbow_without_penetrating() {
    let s = scene("climb-elbow");
    assert_eq!(s.contact.model, ModelKind::Physics);
    let (r, sum) = run::simulate(&s, ModelKind::Physics, |_, _| {}).unwrap();
    // the bend ends at arc length 0.25 + 0.3·π/2 = 0.721 m: both disks pass it
    let end_of_bend = 0.25 + 0.3 * std::f64::consts::FRAC_PI_2;
    assert!(
        sum.final_bottom_axial.unwrap() > end_of_bend,
        "{:?}",
        sum.final_bottom_axial
    );
    assert!(sum.final_top_axial.unwrap() > end_of_bend);
    for smp in &r.samples {
        assert!(
            smp.min_clearance.0 >= -1e-4,
            "sample {}: clearance {}",
            smp.index,
            smp.min_clearance.0
        );
    }
    // and the exact distance from the true (curved) centreline agrees
    let geom = s.pipe.as_ref().unwrap().geometry.as_ref().unwrap();
    for smp in &r.samples {
        for p in [smp.bottom.translation.vector, smp.top.translation.vector] {
            let d = geom.distance_to_centreline(&nalgebra::Point3::from(p));
            assert!(
                d + 0.016 <= 0.02625 + 1e-4,
                "disk outside the wall by {}",
                d + 0.016 - 0.02625
            );
        }
    }
}

#[test]
fn steering_leaves_straight_pipes_alone() {
    let s = scene("climb-straight");
    let geom = s.pipe.as_ref().unwrap().geometry.as_ref().unwrap();
    let target = &s.gait.cycles[0].tendons;
    let steered = kresling::locomotion::sim::steer_target(
        &s.model,
        geom,
        kresling::locomotion::gait::End::Bottom,
        &s.initial,
        target,
    );
    assert_eq!(&steered, target);
    // but a bend adds its curvature
    let e = scene("climb-elbow");
    let bent = e.pipe.as_ref().unwrap().geometry.as_ref().unwrap();
    let up = nalgebra::Isometry3::translation(0.0, 0.0, 0.3);
    let st = kresling::locomotion::sim::steer_target(
        &e.model,
        bent,
        kresling::locomotion::gait::End::Bottom,
        &up,
        target,
    );
    assert!(
        st.iter()
            .zip(target)
            .any(|(a, b)| (a[0] - b[0]).abs() > 1e-4)
    );
}

#[test]
fn a_mesh_pipe_gives_the_same_run_as_the_generated_one() {
    // models/pipes/straight-2in.obj is the generated 64-facet wall with one
    // ring pair; the same wall generated in memory must give the same run
    let m = scene("climb-mesh");
    assert!(m.pipe.as_ref().unwrap().geometry.is_none());
    let (rm, sm) = run::simulate(&m, ModelKind::Physics, |_, _| {}).unwrap();
    let mut g = scene("climb-straight");
    g.contact.axial_step = 1.5;
    let (rg, sg) = run::simulate(&g, ModelKind::Physics, |_, _| {}).unwrap();
    assert_eq!(switches(&rm), switches(&rg));
    assert!((sm.final_top_height - sg.final_top_height).abs() < 1e-9);
    assert!(sm.max_penetration <= 1e-4);
    // a mesh pipe has no analytic model
    assert!(run::simulate(&m, ModelKind::Analytic, |_, _| {}).is_err());
}

/// Issue 17's honest climb metrics, checked against independent
/// computations from the output files: a very noisy truth in a snug elbow
/// (ten times estimate-climb's white actuator noise) stalls, and the
/// outcome says so.
#[test]
fn outcome_reports_stalls_progress_and_success_honestly() {
    use kresling::contact::ModelKind;
    use kresling::output::outcome::{CycleEnd, RunStatus};
    let (path, mut t) = noisy_snug_elbow_table(false);
    t["truth"]
        .as_table_mut()
        .unwrap()
        .insert("actuator_noise".into(), toml::Value::Float(5e-5));
    let path = path.as_path();
    let noisy = kresling::config::scene::Scene::from_table(path, &t).unwrap();
    let (run, sum) = kresling::run::simulate(&noisy, ModelKind::Physics, |_, _| {}).unwrap();
    let o = sum.outcome.clone().expect("outcome");
    let cycles = kresling::output::outcome::cycles(&noisy, &run);
    // progress: the bottom disk's centreline coordinate, end minus start,
    // recomputed here from the pipe geometry
    let g = noisy.pipe.as_ref().unwrap().geometry.as_ref().unwrap();
    let ax = |p: &nalgebra::Isometry3<f64>| {
        g.axial_coordinate(&nalgebra::Point3::from(p.translation.vector))
    };
    let want = ax(&run.samples.last().unwrap().bottom) - ax(&run.samples[0].bottom);
    assert!(
        (o.progress - want).abs() < 1e-12,
        "{} vs {want}",
        o.progress
    );
    // the cycles' progress adds up to the run's, and their samples to the run's
    let sum_p: f64 = cycles.iter().map(|c| c.progress).sum();
    assert!(
        (sum_p - o.progress).abs() < 1e-9,
        "{sum_p} vs {}",
        o.progress
    );
    let sum_n: usize = cycles.iter().map(|c| c.samples).sum();
    assert_eq!(sum_n + 1, run.samples.len());
    // a stalled cycle is one halted within 2 samples, from the cycle records
    let stalled = run
        .cycles
        .iter()
        .zip(&cycles)
        .filter(|(c, r)| c.halted && r.samples <= 2)
        .count();
    assert_eq!(o.stalled_cycles, stalled);
    assert!(cycles.iter().filter(|c| c.end == CycleEnd::Stalled).count() == stalled);
    // most cycles stall here: the run is stalled and no success, although
    // it "climbed" more than 0 m
    assert!(2 * stalled > cycles.len(), "{stalled} of {}", cycles.len());
    assert_eq!(o.status, RunStatus::Stalled);
    assert!(sum.climbed > 0.0);
    // the reference is the same scene without actuator noise, run here
    t.remove("truth");
    let clean = kresling::config::scene::Scene::from_table(path, &t).unwrap();
    let (r2, s2) = kresling::run::simulate(&clean, ModelKind::Physics, |_, _| {}).unwrap();
    let clean_p = ax(&r2.samples.last().unwrap().bottom) - ax(&r2.samples[0].bottom);
    assert!((o.reference_progress - clean_p).abs() < 1e-12);
    assert!(!o.success && o.progress < 0.5 * clean_p);
    // the noise-free run is its own reference, and succeeds
    let o2 = s2.outcome.unwrap();
    assert_eq!(o2.reference_progress, o2.progress);
    assert!(o2.success && o2.status == RunStatus::Climbed);
    // this snug elbow stalls some cycles without noise too, but far fewer
    assert!(
        3 * o2.stalled_cycles < stalled,
        "{} vs {stalled}",
        o2.stalled_cycles
    );
}

/// climb-elbow at radius 0.026 m with estimate-climb's actuator noise:
/// the scene as a table, seed 5, with the open-loop scripted steer or with
/// the reach controller (which steers from its own estimate).
fn noisy_snug_elbow(control: bool) -> Scene {
    let (path, t) = noisy_snug_elbow_table(control);
    Scene::from_table(&path, &t).unwrap()
}

/// [`noisy_snug_elbow`]'s scene file path and table.
fn noisy_snug_elbow_table(control: bool) -> (std::path::PathBuf, toml::Table) {
    let path = Path::new("scenes/climb-elbow.toml");
    let mut t: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    t["pipe"]
        .as_table_mut()
        .unwrap()
        .insert("radius".into(), toml::Value::Float(0.026));
    let mut truth = toml::Table::new();
    truth.insert("actuator_noise".into(), toml::Value::Float(5e-6));
    truth.insert("actuator_walk".into(), toml::Value::Float(2e-5));
    t.insert("truth".into(), toml::Value::Table(truth));
    t.insert("seed".into(), toml::Value::Integer(5));
    if control {
        t["gait"].as_table_mut().unwrap().remove("steer");
        let mut c = toml::Table::new();
        c.insert("law".into(), toml::Value::String("reach".into()));
        t.insert("control".into(), toml::Value::Table(c));
    }
    (path.to_path_buf(), t)
}

/// Issue 17's stall case: open loop, the noisy truth bends short of the
/// wall, anchors in mid-air and wedges, and the run fails (0.173 m against
/// 0.679 m noise-free); the reach controller (adaptive bend gains, lift-off
/// after a stall, steering from its own estimate) climbs more than twice as
/// far, with every command inside the tendon range and no more
/// penetration than the contact tolerance allows.
#[test]
fn reach_controller_climbs_the_noisy_snug_elbow() {
    let open = noisy_snug_elbow(false);
    let (_, so) = run::simulate(&open, ModelKind::Physics, |_, _| {}).unwrap();
    let oo = so.outcome.unwrap();
    assert!(!oo.success && oo.stalled_cycles >= 8, "open loop: {oo:?}");
    let closed = noisy_snug_elbow(true);
    let (run, sc) = run::simulate(&closed, ModelKind::Physics, |_, _| {}).unwrap();
    let oc = sc.outcome.unwrap();
    assert!(oc.stalled_cycles < oo.stalled_cycles, "closed loop: {oc:?}");
    assert!(
        oc.success && oc.status == kresling::output::outcome::RunStatus::Climbed,
        "{oc:?}"
    );
    assert!(
        oc.progress > 1.5 * oo.progress,
        "{} vs {}",
        oc.progress,
        oo.progress
    );
    // measured against the same open-loop, noise-free reference
    assert!((oc.reference_progress - oo.reference_progress).abs() < 1e-12);
    for s in &run.samples {
        for (u, sec) in s.commanded.iter().zip(&closed.model.sections) {
            let [lo, hi] = sec.tendon_range;
            assert!(u.iter().all(|l| (lo..=hi).contains(l)), "{u:?}");
        }
    }
    assert!(sc.max_penetration <= 1e-4, "{}", sc.max_penetration);
}

/// The controller's input holds no truth: two truth robots that give the
/// robot the same readings (no contact in free space, no IMU) get the same
/// commands, although they move differently.
#[test]
fn two_truths_with_the_same_readings_get_the_same_commands() {
    let path = Path::new("scenes/climb-straight.toml");
    let base: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    let run_with = |scale: f64| {
        let mut t = base.clone();
        t.remove("pipe");
        t["contact"].as_table_mut().unwrap().remove("facets");
        t["contact"].as_table_mut().unwrap().remove("axial_step");
        t["contact"]
            .as_table_mut()
            .unwrap()
            .insert("model".into(), toml::Value::String("analytic".into()));
        let mut truth = toml::Table::new();
        truth.insert("tendon_radius_scale".into(), toml::Value::Float(scale));
        t.insert("truth".into(), toml::Value::Table(truth));
        let mut c = toml::Table::new();
        c.insert("law".into(), toml::Value::String("reach".into()));
        c.insert("retreat".into(), toml::Value::Float(0.5));
        t.insert("control".into(), toml::Value::Table(c));
        let s = Scene::from_table(path, &t).unwrap_or_else(|e| panic!("{e}"));
        run::simulate(&s, ModelKind::Analytic, |_, _| {}).unwrap().0
    };
    let (a, b) = (run_with(0.95), run_with(1.05));
    assert_eq!(a.samples.len(), b.samples.len());
    let cmd = |r: &kresling::locomotion::sim::Run| -> Vec<Vec<[f64; 3]>> {
        r.samples
            .iter()
            .map(|s| s.commanded.iter().map(|u| [u[0], u[1], u[2]]).collect())
            .collect()
    };
    assert_eq!(cmd(&a), cmd(&b), "same readings, different commands");
    let top = |r: &kresling::locomotion::sim::Run| r.samples.last().unwrap().top.translation.vector;
    assert!(
        (top(&a) - top(&b)).norm() > 1e-3,
        "the truths did not differ"
    );
}

/// The reach law's lift-off ([`kresling::control::lift_body`]): after the
/// lift, the body moves off the wall by `lift` to first order, measured
/// here by moving the lengths a small step toward the new target and
/// projecting the body's displacement on the wall's inward normal; a target
/// that already lifts the body that far is left alone.
#[test]
fn lift_moves_the_stalled_body_off_the_wall_by_the_lift() {
    use kresling::control::{ControlInput, body_position, lift_body};
    use kresling::locomotion::gait::End;
    let s = scene("climb-elbow");
    let pipe = s.pipe.as_ref().unwrap().geometry.as_ref().unwrap();
    let planned = s.gait.cycles[0].tendons.clone();
    // a shape at the start of cycle A: lengths of cycle D's target
    let commanded = s.gait.cycles[3].tendons.clone();
    let layout = kresling::locomotion::body::BodyLayout::new(&s.model);
    let top = layout.top();
    for (anchored, b) in [(End::Bottom, top), (End::Bottom, top - 1), (End::Top, 0)] {
        let input = ControlInput {
            cycle: 5,
            planned: &planned,
            commanded: &commanded,
            anchored,
            estimate: s.initial,
            history: &[],
            model: &s.model,
            pipe: Some(pipe),
            preload: None,
        };
        // no change at all: the lift alone
        let mut target = commanded.clone();
        lift_body(&input, pipe, b, 2e-3, &mut target);
        let p0 = body_position(&input, &commanded, b).unwrap();
        let c = pipe.closest(&nalgebra::Point3::from(p0));
        let r = c.point.coords - p0;
        let n = (r - c.tangent * c.tangent.dot(&r)).normalize();
        let h = 1e-3;
        let step: Vec<[f64; 3]> = commanded
            .iter()
            .zip(&target)
            .map(|(u, t)| [0, 1, 2].map(|i| u[i] + h * (t[i] - u[i])))
            .collect();
        let p1 = body_position(&input, &step, b).unwrap();
        let lift = n.dot(&(p1 - p0)) / h;
        assert!((lift - 2e-3).abs() < 1e-4, "body {b}: lift {lift}");
        assert!(target != commanded);
        // a target that already lifts that much is left alone
        let mut again = target.clone();
        lift_body(&input, pipe, b, 1e-3, &mut again);
        assert_eq!(again, target);
    }
}

/// `control.csv` says what the controller knew: its anchor estimate is the
/// nominal dead reckoning (recomputed here from the commanded lengths at
/// each switch with the nominal forward kinematics), the `true_*` columns
/// are the simulated anchored disk at the cycle's first sample, and `error`
/// is their distance.
#[test]
fn control_csv_holds_the_dead_reckoned_estimate_and_its_error() {
    use kresling::locomotion::gait::End;
    let s = scene("climb-elbow-closed-loop");
    let (run, _) = run::simulate(&s, ModelKind::Physics, |_, _| {}).unwrap();
    let csv = kresling::output::tables::control_csv(&run);
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), s.gait.cycles.len());
    let mut est = s.initial;
    for (i, r) in rows.iter().enumerate() {
        let f = |n: &str| r[col(n)].parse::<f64>().unwrap();
        let first: usize = r[col("first_sample")].parse().unwrap();
        let anchored = if r[col("anchored")] == "bottom" {
            End::Bottom
        } else {
            End::Top
        };
        let e = nalgebra::Vector3::new(f("est_x"), f("est_y"), f("est_z"));
        assert!(
            (e - est.translation.vector).norm() < 1e-9,
            "cycle {}",
            i + 1
        );
        let x = &run.samples[first];
        let truth = match anchored {
            End::Bottom => x.bottom.translation.vector,
            End::Top => x.top.translation.vector,
        };
        let t = nalgebra::Vector3::new(f("true_x"), f("true_y"), f("true_z"));
        assert!((t - truth).norm() < 1e-12);
        assert!((f("error") - (e - t).norm()).abs() < 1e-12);
        // the next cycle starts from this one's last commanded lengths
        if let Some(next) = rows.get(i + 1) {
            let n: usize = next[col("first_sample")].parse().unwrap();
            let u = &run.samples[n].commanded;
            let tip = kresling::kinematics::tip(&s.model.sections, u).unwrap();
            est = match anchored {
                End::Bottom => est * tip,
                End::Top => est * tip.inverse(),
            };
        }
    }
    // the estimate drifts from the truth (a noisy, miscalibrated robot)
    let last = rows.last().unwrap();
    assert!(last[col("error")].parse::<f64>().unwrap() > 1e-4);
}
