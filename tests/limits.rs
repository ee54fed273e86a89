//! Issue 16, "Panics and unbounded allocation" and "Messages": sizes from
//! the user are checked against the documented limits (src/config/limits.rs)
//! before anything of that size is allocated, with exit code 2 and a message
//! that names the flag or field, the value and the rule.

#[path = "common/cli.rs"]
mod cli;

use std::path::{Path, PathBuf};

use cli::{kresling, ok, s};

const SMALL: &str = "tests/data/sweep-small.toml";

/// `tests/data/sweep-small.toml` with the first `from` replaced by
/// `to`, written into `dir` (the robot path made absolute).
fn small_scene_with(dir: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(SMALL).unwrap();
    assert!(text.contains(from), "{from} not in {SMALL}");
    let robot = std::env::current_dir()
        .unwrap()
        .join("models/kresling-3.toml");
    let text = text.replacen(from, to, 1).replace(
        "robot = \"../../models/kresling-3.toml\"",
        &format!("robot = {:?}", robot.to_str().unwrap()),
    );
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn fk_samples(k: &str) -> (i32, String, String) {
    kresling(&[
        "fk",
        "--model",
        "models/kresling-3.toml",
        "--json",
        "--samples",
        k,
        "--tendons",
        "0.040,0.050,0.045",
        "--tendons",
        "0.045,0.045,0.045",
        "--tendons",
        "0.030,0.050,0.040",
    ])
}

/// A shipped scene's text with its robot path made absolute, so that a
/// variant written into a temp folder still finds the model.
fn shipped_scene_text(scene: &str) -> String {
    let robot = std::env::current_dir()
        .unwrap()
        .join("models/kresling-3.toml");
    std::fs::read_to_string(scene).unwrap().replace(
        "\"../models/kresling-3.toml\"",
        &format!("{:?}", robot.to_str().unwrap()),
    )
}

#[test]
fn fk_huge_samples_exit_2_against_the_backbone_point_limit() {
    // capacity overflow, a 72 GB allocation, and a 3k that wrapped to 2
    for k in ["18446744073709551615", "1000000000", "6148914691236517206"] {
        let (code, out, err) = fk_samples(k);
        assert_eq!(code, 2, "--samples {k}: {err}");
        assert!(out.is_empty(), "--samples {k}: nothing on stdout");
        assert!(
            err.contains(&format!("--samples {k}:")) && err.contains("over the limit of 100,000"),
            "--samples {k}: {err}"
        );
    }
    // the largest that fits, 33,333 per section for 3 sections
    let (code, out, err) = fk_samples("33333");
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["backbone"].as_array().unwrap().len(), 99_999);
    assert_eq!(fk_samples("33334").0, 2);
}

#[test]
fn huge_gait_repeat_is_refused_by_check_and_run_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = small_scene_with(tmp.path(), "repeat = 1", "repeat = 1000000000");
    let out = tmp.path().join("out");
    let started = std::time::Instant::now();
    for args in [
        vec!["check", s(&scene)],
        vec!["run", s(&scene), "--out", s(&out), "--quiet", "--no-render"],
    ] {
        let (code, _, err) = kresling(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("gait.repeat = 1000000000")
                && err.contains("80,000,000,001 samples")
                && err.contains("over the limit of 200,000 samples per run"),
            "{args:?}: {err}"
        );
    }
    // the repeat copies were never made (1e7 copies took 3.4 s to check)
    assert!(started.elapsed().as_secs() < 10, "{:?}", started.elapsed());
    assert!(!out.exists(), "nothing is written for bad input");
}

#[test]
fn huge_samples_per_cycle_is_refused_by_check_and_run_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = small_scene_with(
        tmp.path(),
        "samples_per_cycle = 20",
        "samples_per_cycle = 1000000000",
    );
    let out = tmp.path().join("out");
    for args in [
        vec!["check", s(&scene)],
        vec!["run", s(&scene), "--out", s(&out), "--quiet", "--no-render"],
    ] {
        let (code, _, err) = kresling(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("gait.samples_per_cycle = 1000000000")
                && err.contains("over the limit of 200,000 samples per run"),
            "{args:?}: {err}"
        );
    }
    // a cycle's own `samples` is named when it is the one that is too big
    let scene = small_scene_with(
        tmp.path(),
        "[[gait.cycles]]\ntendons",
        "[[gait.cycles]]\nsamples = 300000\ntendons",
    );
    let (code, _, err) = kresling(&["check", s(&scene)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("gait.cycles[0].samples = 300000"), "{err}");
}

#[test]
fn a_sweep_variant_over_the_sample_limit_is_a_failed_row() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("sweep");
    ok(&[
        "sweep",
        SMALL,
        "--seeds",
        "1",
        "--vary",
        "gait.samples_per_cycle=1000000000",
        "--out",
        s(&d),
        "--quiet",
        "--no-plots",
    ]);
    let csv = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 2, "{csv}");
    assert!(lines[1].contains(",failed,"), "{csv}");
    assert!(
        lines[1].contains("gait.samples_per_cycle = 1000000000"),
        "{csv}"
    );
    assert!(d.join("sweep.json").is_file());
}

#[test]
fn sweeps_over_the_run_limit_exit_2_without_overflow() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("x");
    // four times 65,536 values: 2^64 variants, which used to wrap to "0 of 0 runs"
    let vary = [
        "pipe.radius=0.02..0.03:65536",
        "truth.tendon_radius_scale=0.9..1.1:65536",
        "truth.length_scale=0.9..1.1:65536",
        "truth.actuator_noise=0..1e-5:65536",
    ];
    let mut args = vec!["sweep", SMALL, "--seeds", "1", "--out", s(&d)];
    for v in vary {
        args.extend(["--vary", v]);
    }
    let (code, _, err) = kresling(&args);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("18,446,744,073,709,551,616 runs")
            && err.contains("over the limit of 1,000,000 runs per sweep")
            && err.contains("pipe.radius (65536 values)"),
        "{err}"
    );
    // over the limit: 11 seeds × 100,000 values
    let (code, _, err) = kresling(&[
        "sweep",
        SMALL,
        "--seeds",
        "11",
        "--vary",
        "pipe.radius=0.02..0.03:100000",
        "--out",
        s(&d),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--seeds 11") && err.contains("1,100,000 runs"),
        "{err}"
    );
    assert!(!d.exists(), "nothing is written for bad input");
}

#[test]
fn sweep_merge_of_a_plan_with_an_empty_vary_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("one");
    ok(&[
        "sweep",
        SMALL,
        "--seeds",
        "1",
        "--vary",
        "pipe.radius=0.015",
        "--out",
        s(&d),
        "--quiet",
        "--no-plots",
    ]);
    let json = d.join("sweep.json");
    let mut j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let vary = j["plan"]["vary"][0]
        .as_object_mut()
        .expect("plan.vary[0] in sweep.json");
    assert!(vary.contains_key("values"));
    vary.insert("values".into(), serde_json::json!([]));
    std::fs::write(&json, serde_json::to_string(&j).unwrap()).unwrap();
    let merged = tmp.path().join("merged");
    let (code, _, err) = kresling(&["sweep-merge", s(&d), "--out", s(&merged), "--no-plots"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("sweep.json") && err.contains("--vary pipe.radius: has no values"),
        "{err}"
    );
}

#[test]
fn negative_numeric_flags_name_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    for (args, flag, value) in [
        (
            vec!["run", SMALL, "--seeds", "-1", "--out", s(&out)],
            "--seeds <SEEDS>",
            "-1",
        ),
        (
            vec!["run", SMALL, "--seed", "-5", "--out", s(&out)],
            "--seed <SEED>",
            "-5",
        ),
        (
            vec!["sweep", SMALL, "--seeds", "-1", "--out", s(&out)],
            "--seeds <SEEDS>",
            "-1",
        ),
        (
            vec![
                "sweep",
                SMALL,
                "--seeds",
                "1",
                "--jobs",
                "-2",
                "--out",
                s(&out),
            ],
            "--jobs <JOBS>",
            "-2",
        ),
        (
            vec![
                "sweep",
                SMALL,
                "--seeds",
                "1",
                "--first-seed",
                "-3",
                "--out",
                s(&out),
            ],
            "--first-seed <FIRST_SEED>",
            "-3",
        ),
    ] {
        let (code, _, err) = kresling(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(&format!("invalid value '{value}' for '{flag}'"))
                && err.contains("must be a whole number"),
            "{args:?}: {err}"
        );
    }
    let (code, _, err) = fk_samples("-3");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("invalid value '-3' for '--samples <K>'"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn os_errors_are_printed_once() {
    let (code, _, err) = kresling(&["check", "tests/data/no-such-scene.toml"]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.matches("(os error 2)").count(), 1, "{err}");
    assert!(
        err.contains("tests/data/no-such-scene.toml: cannot read"),
        "{err}"
    );
}

#[test]
fn numbers_in_messages_are_short_and_exact() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = small_scene_with(tmp.path(), "radius = 0.02625", "radius = 1e-300");
    let (code, _, err) = kresling(&["check", s(&scene)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("pipe.radius = 1e-300: ") && err.contains("inner radius 1e-300 m"),
        "{err}"
    );
    assert!(!err.contains("0000000000"), "300 digits: {err}");
}

#[test]
fn fk_reports_every_bad_tendons_group() {
    let (code, _, err) = kresling(&[
        "fk",
        "--model",
        "models/kresling-3.toml",
        "--tendons",
        "0.04,x,0.04",
        "--tendons",
        "0.04,0.04",
        "--tendons",
        "0.03,0.05,0.04",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("2 problems with the flags"), "{err}");
    assert!(err.contains("--tendons group 1 (\"0.04,x,0.04\")"), "{err}");
    assert!(err.contains("--tendons group 2 (\"0.04,0.04\")"), "{err}");
}

/// Issue 16, "Messages": a free-space run prints no `NaN` clearance, a
/// clearance that rounds to zero prints without a sign, and `check` names
/// the contact model as `run` does, with "1 section" in the singular.
#[test]
fn terminal_summaries_say_what_happened() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok(&[
        "run",
        "scenes/paper-seq-a-free.toml",
        "--quiet",
        "--no-render",
        "--out",
        s(&dir.path().join("free")),
    ]);
    assert!(!out.contains("NaN"), "{out}");
    assert!(out.contains("no wall (free space)"), "{out}");
    assert!(out.contains("contact none"), "{out}");
    let out = ok(&[
        "run",
        "scenes/climb-straight.toml",
        "--quiet",
        "--no-render",
        "--out",
        s(&dir.path().join("straight")),
    ]);
    assert!(!out.contains("-0.000000"), "{out}");
    assert!(out.contains("min clearance 0.000000 m"), "{out}");
    let out = ok(&["check", "scenes/paper-seq-a-free.toml"]);
    assert!(out.contains("(1 section)"), "{out}");
    assert!(out.contains("contact none"), "{out}");
}

/// Issue 16, "Validation gaps": a bad `--out` (an existing file, a path
/// under a file) is bad input, exit 2, before anything is simulated.
#[test]
fn bad_out_paths_exit_2_before_simulating() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let under = file.join("sub");
    for cmd in ["run", "compare"] {
        for out in [&file, &under] {
            let (code, _, err) = kresling(&[
                cmd,
                "scenes/climb-straight.toml",
                "--quiet",
                "--no-render",
                "--out",
                s(out),
            ]);
            assert_eq!(code, 2, "{cmd} --out {}: {err}", out.display());
            assert!(err.contains("--out"), "{err}");
            assert!(err.contains("a-file"), "{err}");
        }
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

/// Issue 16: the analytic model on a mesh pipe is bad input (exit 2), said
/// once, as `compare` says it.
#[test]
fn analytic_contact_on_a_mesh_pipe_is_bad_input_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = kresling(&[
        "run",
        "scenes/climb-mesh.toml",
        "--contact",
        "analytic",
        "--quiet",
        "--no-render",
        "--out",
        s(dir.path()),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--contact analytic"), "{err}");
    assert_eq!(err.matches("mesh pipe").count(), 1, "{err}");
}

/// Issue 16, "Validation gaps": a robot placed beyond the pipe's length is
/// refused by `check` and `run` (exit 2, naming `initial.position`).
#[test]
fn a_robot_outside_the_pipe_length_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let text = shipped_scene_text("scenes/climb-straight.toml").replacen(
        "position = [0.0, 0.0, 0.0]",
        "position = [0.0, 0.0, 5.0]",
        1,
    );
    assert!(
        text.contains("position = [0.0, 0.0, 5.0]"),
        "scene layout changed"
    );
    let p = dir.path().join("outside.toml");
    std::fs::write(&p, text).unwrap();
    for cmd in [
        &["check", s(&p)][..],
        &[
            "run",
            s(&p),
            "--quiet",
            "--no-render",
            "--out",
            s(&dir.path().join("o")),
        ][..],
    ] {
        let (code, _, err) = kresling(cmd);
        assert_eq!(code, 2, "{cmd:?}: {err}");
        assert!(err.contains("initial.position"), "{err}");
        assert!(err.contains("outside the pipe's length"), "{err}");
    }
}

/// Issue 16, "Validation gaps": `check` validates a mesh pipe's OBJ file
/// (exit 2 naming the scene's `pipe.file` and the file's own vertex number),
/// and a mesh narrower than the robot fails the initial fit check.
#[test]
fn check_validates_mesh_files_and_their_fit() {
    let dir = tempfile::tempdir().unwrap();
    let text = shipped_scene_text("scenes/climb-mesh.toml");
    let scene_with = |obj: &Path, name: &str| {
        let mut out = String::new();
        for line in text.lines() {
            let l = if line.starts_with("file") {
                format!("file = {:?}", obj.to_str().unwrap())
            } else {
                line.to_string()
            };
            out.push_str(&l);
            out.push('\n');
        }
        let p = dir.path().join(name);
        std::fs::write(&p, out).unwrap();
        p
    };
    let bad = dir.path().join("bad.obj");
    std::fs::write(
        &bad,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 nan\nf 5 4 3\n",
    )
    .unwrap();
    let sc = scene_with(&bad, "bad.toml");
    let (code, _, err) = kresling(&["check", s(&sc)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("pipe.file") && err.contains("vertex 5"),
        "{err}"
    );
    // A straight wall of half the robot's radius: the robot cannot fit.
    let narrow = dir.path().join("narrow.obj");
    let mesh = kresling::geometry::pipe::Pipe::straight(
        0.008,
        nalgebra::Point3::new(0.0, 0.0, 0.0),
        nalgebra::Vector3::new(0.0, 0.0, 1.0),
        1.5,
    )
    .unwrap()
    .wall_mesh(64, 0.01)
    .unwrap();
    mesh.write_obj(&narrow).unwrap();
    let sc = scene_with(&narrow, "narrow.toml");
    let (code, _, err) = kresling(&["check", s(&sc)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not fit"), "{err}");
}

/// Issue 16, "Messages": problems are blamed on what caused them.
#[test]
fn messages_blame_the_flag_or_field_that_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    // --estimators bogus is the flag's fault, not the scene file's
    let (code, _, err) = kresling(&[
        "sweep",
        "scenes/estimate-climb.toml",
        "--seeds",
        "1",
        "--estimators",
        "ekf,bogus",
        "--quiet",
        "--out",
        s(&dir.path().join("sw")),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--estimators") && err.contains("\"bogus\""),
        "{err}"
    );
    assert!(!err.contains("estimators.run"), "{err}");
    // a missing pipe.kind is the one problem of the [pipe] table
    let text =
        shipped_scene_text("scenes/climb-straight.toml").replacen("kind = \"straight\"", "", 1);
    let p = dir.path().join("nokind.toml");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = kresling(&["check", s(&p)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pipe.kind"), "{err}");
    assert!(!err.contains("pipe.length"), "{err}");
    // render of a missing folder says the folder is missing
    let missing = dir.path().join("no-such-run");
    let (code, _, err) = kresling(&["render", s(&missing)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no such folder"), "{err}");
    assert!(!err.contains("inputs/scene.toml"), "{err}");
}

/// Issue 16, "Messages": a bad bent-pipe geometry is reported under the
/// scene file's own keys (`bend_radius`, `toward`), not the geometry's.
#[test]
fn bent_pipe_problems_use_the_scene_keys() {
    let dir = tempfile::tempdir().unwrap();
    let text = shipped_scene_text("scenes/climb-elbow.toml");
    for (from, to, want, not) in [
        (
            "bend_radius = 0.3",
            "bend_radius = 0.01",
            "pipe.segments[1].bend_radius = 0.01",
            "].radius",
        ),
        (
            "toward = [1.0, 0.0, 0.0]",
            "toward = [0.0, 0.0, 1.0]",
            "pipe.toward",
            "normal",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
        let (code, _, err) = kresling(&["check", s(&p)]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(want), "{err}");
        assert!(!err.contains(not), "{err}");
    }
}

/// A model that sets the reserved `tendon_force_limit` is refused, naming
/// it, instead of being accepted and ignored.
#[test]
fn the_reserved_tendon_force_limit_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("models/kresling-3.toml").unwrap();
    let text = text.replacen("links = 10\n", "links = 10\ntendon_force_limit = 5.0\n", 1);
    assert!(text.contains("tendon_force_limit"), "model layout changed");
    let p = dir.path().join("limited.toml");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = kresling(&["check", s(&p)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("tendon_force_limit") && err.contains("not supported"),
        "{err}"
    );
}

/// Issue 16: `run --seeds N` averages estimator metrics; on a scene without
/// estimators it would run N seeds and report one, so it is bad input.
#[test]
fn run_seeds_without_estimators_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = kresling(&[
        "run",
        "scenes/climb-straight.toml",
        "--seeds",
        "3",
        "--quiet",
        "--no-render",
        "--out",
        s(dir.path()),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--seeds 3") && err.contains("no [imu] or [estimators]"),
        "{err}"
    );
}

/// `[outcome]` fields are validated like every other: exit 2, each bad
/// field named with its value and rule.
#[test]
fn bad_outcome_fields_exit_2_naming_them() {
    let tmp = tempfile::tempdir().unwrap();
    let p = small_scene_with(
        tmp.path(),
        "[contact]",
        "[outcome]\nsuccess_fraction = 1.5\nstall_samples = 0\nreference_progress = -0.1\nsucces = 1\n\n[contact]",
    );
    let (code, _, err) = kresling(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    for want in [
        "success_fraction = 1.5: must be in (0, 1]",
        "stall_samples = 0: must be at least 1",
        "reference_progress = -0.1: must be > 0 m",
        "succes",
    ] {
        assert!(err.contains(want), "wanted {want:?} in: {err}");
    }
}

/// `[truth.spread]` draws the truth per seed: `run --seed N` runs the robot
/// of seed N (the summary's drawn parameters are the library's draw for N,
/// and the moving robot's tendon radius is the nominal one scaled by it);
/// a spread that can draw an impossible robot is refused with exit 2.
#[test]
fn truth_spread_draws_a_robot_per_seed_and_refuses_impossible_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let p = small_scene_with(
        tmp.path(),
        "actuator_walk = 2e-5\n",
        "actuator_walk = 2e-5\n\n[truth.spread]\ntendon_radius_scale = 0.05\nlength_scale = [0.03, 0.0, 0.03]\nlink_offset = 0.001\n",
    );
    let mut drawn = Vec::new();
    for seed in ["3", "4"] {
        let out = tmp.path().join(format!("run{seed}"));
        ok(&[
            "run",
            p.to_str().unwrap(),
            "--seed",
            seed,
            "--quiet",
            "--no-render",
            "--out",
            out.to_str().unwrap(),
        ]);
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let mut scene = kresling::config::scene::Scene::load(&p).unwrap();
        scene.set_seed(seed.parse().unwrap());
        let t = scene.truth.as_ref().unwrap();
        for k in 0..3 {
            let s = &j["truth"][format!("s{}", k + 1)];
            // (serde_json's default float parser may miss the last bit)
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs().max(1e-3);
            let got = s["tendon_radius_scale"].as_f64().unwrap();
            assert!(close(got, t.drawn.tendon_radius_scale[k]), "{got}");
            let got = s["link_offset"].as_f64().unwrap();
            assert!(close(got, t.drawn.link_offset[k]), "{got}");
            let r = scene.truth_model().sections[k].tendon_radius;
            let r0 = scene.model.sections[k].tendon_radius;
            assert!((r - r0 * t.drawn.tendon_radius_scale[k]).abs() < 1e-15);
            assert!((t.drawn.tendon_radius_scale[k] - 1.03).abs() <= 0.05);
        }
        // a zero spread keeps the set value
        assert_eq!(t.drawn.length_scale[1], 0.98);
        drawn.push(j["truth"].clone());
    }
    assert_ne!(drawn[0], drawn[1], "seeds 3 and 4 drew the same robot");
    let bad = tmp.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    let p = small_scene_with(
        &bad,
        "actuator_walk = 2e-5\n",
        "actuator_walk = 2e-5\n\n[truth.spread]\nlink_offset = 0.02\nlength_scale = -0.1\n",
    );
    let (code, _, err) = kresling(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("length_scale = -0.1: a spread is a half-width"),
        "{err}"
    );
    assert!(
        err.contains("(the lowest value [truth.spread] can draw)"),
        "{err}"
    );
}

/// `[control]` is validated like every other section.
#[test]
fn bad_control_fields_exit_2_naming_them() {
    let tmp = tempfile::tempdir().unwrap();
    let p = small_scene_with(
        tmp.path(),
        "[contact]",
        "[control]\nlaw = \"pid\"\nretreat = 2.0\nsteer = \"truth\"\n\n[contact]",
    );
    let (code, _, err) = kresling(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    for want in [
        "control.law = \"pid\"",
        "control.retreat = 2.0: must be in [0, 1]",
        "control.steer = \"truth\"",
    ] {
        assert!(err.contains(want), "wanted {want:?} in: {err}");
    }
    let p = small_scene_with(
        tmp.path(),
        "[contact]",
        "[control]\nlaw = \"reach\"\nreach_step = 0.0\naim = 1.5\nmax_gain = 0.5\nlift = 0.05\n\n[contact]",
    );
    let (code, _, err) = kresling(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    for want in [
        "control.reach_step = 0.0: must be in (0, 1]",
        "control.aim = 1.5: must be in (0, 1]",
        "control.max_gain = 0.5: must be in [1, 10]",
        "control.lift = 0.05: must be in [0, 0.02] m",
    ] {
        assert!(err.contains(want), "wanted {want:?} in: {err}");
    }
}
