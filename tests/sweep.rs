//! `kresling sweep` and `kresling sweep-merge`: sharding and merging,
//! determinism across job counts, failed variants, bad fields, resume and
//! Ctrl-C. Small scenes and few runs, to stay fast.

#[path = "common/cli.rs"]
mod cli;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cli::{kresling, ok, s};

const SMALL: &str = "tests/data/sweep-small.toml";

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn text(p: &Path) -> String {
    String::from_utf8(read(p)).unwrap()
}

fn same_file(a: &Path, b: &Path) {
    assert!(
        read(a) == read(b),
        "{} and {} differ:\n{}\n---\n{}",
        a.display(),
        b.display(),
        String::from_utf8_lossy(&read(a)),
        String::from_utf8_lossy(&read(b))
    );
}

fn pngs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("plots"))
        .map(|r| r.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&text(p)).unwrap()
}

#[test]
fn sharded_then_merged_equals_unsharded() {
    let tmp = tempfile::tempdir().unwrap();
    let all = tmp.path().join("all");
    let base = [
        "sweep",
        SMALL,
        "--seeds",
        "4",
        "--vary",
        "pipe.radius=0.0255..0.027:3",
        "--quiet",
    ];
    let mut a = base.to_vec();
    a.extend(["--jobs", "2", "--out", s(&all)]);
    ok(&a);
    let mut shards = Vec::new();
    for k in 1..=3 {
        let d = tmp.path().join(format!("shard-{k}"));
        let shard = format!("{k}/3");
        let mut a = base.to_vec();
        a.extend([
            "--jobs",
            "1",
            "--shard",
            &shard,
            "--out",
            s(&d),
            "--no-plots",
        ]);
        ok(&a);
        // each shard holds the runs with index mod 3 = k - 1
        let t = text(&d.join("sweep.csv"));
        let runs: Vec<u64> = t
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(runs.len(), 4, "{t}");
        assert!(runs.iter().all(|r| r % 3 == k - 1), "{runs:?}");
        assert_eq!(json(&d.join("sweep.json"))["shard"]["k"], k);
        shards.push(d);
    }
    let merged = tmp.path().join("merged");
    let mut a = vec!["sweep-merge"];
    // any order of folders
    a.extend([s(&shards[2]), s(&shards[0]), s(&shards[1])]);
    a.extend(["--out", s(&merged)]);
    ok(&a);
    for f in ["sweep.csv", "sweep.json"] {
        same_file(&all.join(f), &merged.join(f));
    }
    let (pa, pm) = (pngs(&all), pngs(&merged));
    assert!(pa.len() >= 4, "{pa:?}");
    assert_eq!(pa.len(), pm.len());
    for (x, y) in pa.iter().zip(&pm) {
        assert_eq!(x.file_name(), y.file_name());
        same_file(x, y);
    }
    assert_eq!(text(&merged.join("sweep-timing.csv")).lines().count(), 13);
    // merging a shard twice is an error
    let (code, _, _) = kresling(&[
        "sweep-merge",
        s(&shards[0]),
        s(&shards[0]),
        "--out",
        s(&merged),
    ]);
    assert_eq!(code, 2);
}

/// sweep-merge refuses, with exit 2 and the file and rule named, folders
/// that are not sweeps and shards whose rows do not fit their plan.
#[test]
fn sweep_merge_checks_folders_and_rows_against_the_plan() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good");
    ok(&[
        "sweep",
        SMALL,
        "--seeds",
        "2",
        "--vary",
        "pipe.radius=0.026,0.027",
        "--quiet",
        "--no-plots",
        "--out",
        s(&good),
    ]);
    let out = tmp.path().join("merged");
    ok(&["sweep-merge", s(&good), "--out", s(&out), "--no-plots"]);
    let refused = |dir: &Path, want: &str| {
        let (code, _, err) = kresling(&["sweep-merge", s(dir), "--out", s(&out), "--no-plots"]);
        assert_eq!(code, 2, "{}: {err}", dir.display());
        assert!(
            err.contains(want),
            "{}: wanted {want:?} in: {err}",
            dir.display()
        );
    };
    // not sweep folders
    refused(&tmp.path().join("missing"), "no such folder");
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    refused(&empty, "not a sweep folder (no sweep.json");
    refused(&good.join("sweep.csv"), "not a folder");
    // a copy of the good folder with one file edited
    let edited = |name: &str, file: &str, edit: &dyn Fn(String) -> String| {
        let d = tmp.path().join(name);
        std::fs::create_dir(&d).unwrap();
        for f in ["sweep.csv", "sweep.json", "sweep-timing.csv"] {
            std::fs::copy(good.join(f), d.join(f)).unwrap();
        }
        let t = text(&d.join(file));
        let t2 = edit(t.clone());
        assert_ne!(t, t2, "{name}: the edit changed nothing");
        std::fs::write(d.join(file), t2).unwrap();
        d
    };
    let last_row = |t: String, f: &dyn Fn(&str) -> String| {
        let mut lines: Vec<String> = t.lines().map(String::from).collect();
        let l = lines.pop().unwrap();
        lines.push(f(&l));
        lines.join("\n") + "\n"
    };
    // a run index beyond the plan (4 runs: 0..=3)
    let d = edited("beyond", "sweep.csv", &|t| {
        last_row(t, &|l| format!("9{}", &l[l.find(',').unwrap()..]))
    });
    refused(&d, "run 9 is not in the plan, which has runs 0 to 3");
    // the last row with cell `col` set to `value`
    let set_cell = |name: &str, col: usize, value: &str| {
        edited(name, "sweep.csv", &|t| {
            last_row(t, &|l| {
                let mut c: Vec<&str> = l.split(',').collect();
                c[col] = value;
                c.join(",")
            })
        })
    };
    // a seed the plan does not give that run
    refused(
        &set_cell("seed", 1, "77"),
        "seed = \"77\", the plan gives seed",
    );
    // a varied value the plan does not give that run
    refused(
        &set_cell("value", 2, "0.03"),
        "pipe.radius = \"0.03\", the plan gives",
    );
    // a renamed status column
    let d = edited("status", "sweep.csv", &|t| {
        t.replacen(",status,", ",state,", 1)
    });
    refused(&d, "status = \"\" (must be ok or failed");
    // seed counts the plan cannot have
    let count = |c: &str| {
        let c = c.to_string();
        move |t: String| t.replacen("\"count\": 2", &format!("\"count\": {c}"), 1)
    };
    refused(
        &edited("zero", "sweep.json", &count("0")),
        "--seeds 0: must be at least 1",
    );
    refused(
        &edited("huge", "sweep.json", &count("18446744073709551615")),
        "over the limit of 1,000,000 runs",
    );
    // a plan of fewer runs than the rows hold
    refused(
        &edited("fewer", "sweep.json", &count("1")),
        "is not in the plan",
    );
}

#[test]
fn one_and_two_jobs_give_identical_files() {
    let tmp = tempfile::tempdir().unwrap();
    let mut dirs = Vec::new();
    for jobs in ["1", "2"] {
        let d = tmp.path().join(format!("j{jobs}"));
        ok(&[
            "sweep",
            SMALL,
            "--seeds",
            "6",
            "--jobs",
            jobs,
            "--out",
            s(&d),
            "--quiet",
            "--no-plots",
        ]);
        dirs.push(d);
    }
    for f in ["sweep.csv", "sweep.json"] {
        same_file(&dirs[0].join(f), &dirs[1].join(f));
    }
    let csv = text(&dirs[0].join("sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 7);
    let head: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(&head[..2], &["run", "seed"]);
    assert_eq!(&head[head.len() - 2..], &["status", "error"]);
    for m in ["climbed", "final_top_height", "max_penetration", "samples"] {
        assert!(head.contains(&m), "{m} missing from {head:?}");
    }
    assert!(!head.iter().any(|h| h.contains("wall_time")), "{head:?}");
    // the seeds are 1..=6 and differ in their results (actuator noise)
    let col = head.iter().position(|h| *h == "climbed").unwrap();
    let climbed: std::collections::BTreeSet<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').nth(col).unwrap())
        .collect();
    assert_eq!(climbed.len(), 6, "{csv}");
    let seeds: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(seeds, ["1", "2", "3", "4", "5", "6"]);
    // statistics of every metric and the success rates
    let j = json(&dirs[0].join("sweep.json"));
    assert_eq!(j["runs"]["finished"], 6);
    assert_eq!(j["runs"]["complete"], true);
    for k in ["mean", "std", "p5", "p50", "p95"] {
        assert!(j["metrics"]["climbed"][k].is_number(), "{k}: {j}");
    }
    assert_eq!(j["rates"]["climbed"]["rate"], 1.0);
    assert_eq!(j["rates"]["penetration_free"]["runs"], 6);
    let timing = text(&dirs[0].join("sweep-timing.csv"));
    assert!(
        timing.starts_with("run,seed,status,wall_time_s"),
        "{timing}"
    );
    assert_eq!(timing.lines().count(), 7);
    // every finished run has both wall-clock times (s)
    for row in timing.lines().skip(1) {
        let c: Vec<&str> = row.split(',').collect();
        assert_eq!(c[2], "ok", "{row}");
        let (all, sim): (f64, f64) = (c[3].parse().unwrap(), c[4].parse().unwrap());
        assert!(0.0 < sim && sim <= all, "{row}");
    }
}

#[test]
fn a_failing_variant_is_recorded_not_fatal() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("fail");
    // 15 mm is less than the robot's 16 mm body radius: the scene does not validate
    ok(&[
        "sweep",
        SMALL,
        "--seeds",
        "2",
        "--vary",
        "pipe.radius=0.015,0.02625",
        "--out",
        s(&d),
        "--quiet",
        "--no-plots",
    ]);
    let csv = text(&d.join("sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5, "{csv}");
    let failed: Vec<&&str> = lines.iter().filter(|l| l.contains(",failed,")).collect();
    assert_eq!(failed.len(), 2, "{csv}");
    for l in &failed {
        assert!(l.contains(",0.015,"), "{l}");
        assert!(l.contains("does not fit"), "{l}");
        assert!(l.contains("invalid scene: pipe.radius = 0.015: "), "{l}");
    }
    let j = json(&d.join("sweep.json"));
    assert_eq!(j["runs"]["failed"], 2);
    assert_eq!(j["runs"]["ok"], 2);
    assert_eq!(j["rates"]["ok"]["rate"], 0.5);
    assert_eq!(j["rates"]["climbed"]["rate"], 0.5);
    assert_eq!(j["variants"][0]["runs"]["ok"], 0);
    assert_eq!(j["variants"][1]["runs"]["ok"], 2);
}

#[test]
fn an_unknown_vary_field_exits_2_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("x");
    for (flag, name) in [
        ("pipe.radiu=0.02..0.03:2", "pipe.radiu"),
        ("truth.nope=1", "truth.nope"),
        ("gait.cycles[9].samples=3", "gait.cycles[9]"),
    ] {
        let (code, _, err) = kresling(&[
            "sweep",
            SMALL,
            "--seeds",
            "1",
            "--vary",
            flag,
            "--out",
            s(&d),
        ]);
        assert_eq!(code, 2, "{flag}");
        assert!(err.contains(name), "{flag}: {err}");
    }
    // not a number; a bad flag; a whole-number field with fractions
    for flag in ["name=1", "pipe.radius", "gait.samples_per_cycle=10..11:3"] {
        let (code, _, _) = kresling(&[
            "sweep",
            SMALL,
            "--seeds",
            "1",
            "--vary",
            flag,
            "--out",
            s(&d),
        ]);
        assert_eq!(code, 2, "{flag}");
    }
    assert!(!d.exists(), "nothing is written for bad input");
}

#[test]
fn resume_skips_finished_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let full = tmp.path().join("full");
    let part = tmp.path().join("part");
    let args = |d: &Path| -> Vec<String> {
        [
            "sweep",
            SMALL,
            "--seeds",
            "3",
            "--vary",
            "truth.tendon_radius_scale=0.98,1.02",
            "--quiet",
            "--no-plots",
            "--out",
        ]
        .iter()
        .map(|x| x.to_string())
        .chain([s(d).to_string()])
        .collect()
    };
    let a: Vec<String> = args(&full);
    ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    // a sweep stopped after 2 of its 6 runs
    let a: Vec<String> = args(&part);
    ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let csv = text(&part.join("sweep.csv"));
    let cut: Vec<&str> = csv.lines().take(3).collect();
    std::fs::write(part.join("sweep.csv"), format!("{}\n", cut.join("\n"))).unwrap();
    let mut a = a.clone();
    a.push("--resume".into());
    let out = ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.contains("ran 4 run(s)"), "{out}");
    assert!(out.contains("skipped 2 finished earlier"), "{out}");
    for f in ["sweep.csv", "sweep.json"] {
        same_file(&full.join(f), &part.join(f));
    }
    assert_eq!(text(&part.join("sweep-timing.csv")).lines().count(), 7);
    // resuming a finished sweep runs nothing
    let out = ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.contains("ran 0 run(s)"), "{out}");
    same_file(&full.join("sweep.csv"), &part.join("sweep.csv"));
    // resuming with another plan is refused
    let mut b = a.clone();
    b[3] = "4".into();
    let (code, _, err) = kresling(&b.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 2);
    assert!(err.contains("different sweep"));
}

#[test]
fn ctrl_c_leaves_complete_files_for_the_finished_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("int");
    let mut child = cli::command()
        .args([
            "sweep",
            "scenes/estimate-climb.toml",
            "--contact",
            "analytic",
            "--estimators",
            "ekf",
            "--seeds",
            "2000",
            "--jobs",
            "1",
            "--quiet",
            "--no-plots",
            "--out",
            s(&d),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // wait for a few finished rows in the part file
    let t0 = Instant::now();
    loop {
        let rows = std::fs::read_dir(&d)
            .map(|r| {
                r.filter_map(|e| e.ok())
                    .filter(|e| e.file_name().to_string_lossy().starts_with(".sweep-rows"))
                    .map(|e| {
                        std::fs::read_to_string(e.path())
                            .unwrap_or_default()
                            .lines()
                            .count()
                    })
                    .sum::<usize>()
            })
            .unwrap_or(0);
        if rows >= 3 || t0.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "interrupted sweeps exit 130");
    let csv = text(&d.join("sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    let n = lines.len() - 1;
    assert!((3..2000).contains(&n), "{n} rows");
    for (i, l) in lines[1..].iter().enumerate() {
        assert!(l.starts_with(&format!("{i},")), "row {i}: {l}");
        assert!(l.ends_with(",ok,"), "{l}");
    }
    let j = json(&d.join("sweep.json"));
    assert_eq!(j["runs"]["finished"], n);
    assert_eq!(j["runs"]["planned"], 2000);
    assert_eq!(j["runs"]["complete"], false);
    assert_eq!(text(&d.join("sweep-timing.csv")).lines().count(), n + 1);
    // no temp files are left behind
    let left: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// A scene with IMUs sweeps its estimators too: every estimator metric is
/// a column of `sweep.csv` and a statistic of `sweep.json`, the RMSE gets
/// a histogram, `--estimators` picks which run, and a bad name is bad input.
#[test]
fn estimator_metrics_are_swept_and_estimators_can_be_chosen() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("sw");
    ok(&[
        "sweep",
        "scenes/estimate-climb.toml",
        "--seeds",
        "3",
        "--contact",
        "analytic",
        "--estimators",
        "ekf,eskf",
        "--quiet",
        "--out",
        s(&out),
    ]);
    let csv = text(&out.join("sweep.csv"));
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for want in [
        "estimators.ekf.rmse_position",
        "estimators.ekf.nees_in_bounds",
        "estimators.eskf.rmse_orientation_deg",
    ] {
        assert!(header.contains(&want), "{want} not in {header:?}");
    }
    assert!(!header.iter().any(|h| h.contains("smoother")), "{header:?}");
    let col = header
        .iter()
        .position(|h| *h == "estimators.ekf.rmse_position")
        .unwrap();
    for row in csv.lines().skip(1) {
        let v: f64 = row.split(',').nth(col).unwrap().parse().unwrap();
        assert!(v > 1e-4 && v < 0.02, "EKF RMSE {v} m");
    }
    let st = json(&out.join("sweep.json"));
    assert!(
        st["metrics"]["estimators.eskf.rmse_position"]["mean"].is_f64(),
        "{st}"
    );
    assert!(
        out.join("plots/hist-estimators.ekf.rmse_position.png")
            .is_file()
    );
    let (code, _, err) = kresling(&[
        "sweep",
        "scenes/estimate-climb.toml",
        "--seeds",
        "1",
        "--estimators",
        "kalman",
        "--quiet",
        "--out",
        s(&d.path().join("bad")),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("kalman"));
}

/// Issue 16: a sweep killed with SIGKILL at any point keeps its finished
/// rows, and `--resume` then completes it to files byte-identical to an
/// uninterrupted sweep's (kills from before the first run to the end).
#[test]
fn sigkill_at_any_point_then_resume_gives_the_uninterrupted_files() {
    let tmp = tempfile::tempdir().unwrap();
    let args = |d: &Path| -> Vec<String> {
        [
            "sweep",
            SMALL,
            "--seeds",
            "4",
            "--vary",
            "truth.tendon_radius_scale=0.98,1.02",
            "--jobs",
            "1",
            "--quiet",
            "--no-plots",
            "--out",
        ]
        .iter()
        .map(|x| x.to_string())
        .chain([s(d).to_string()])
        .collect()
    };
    let full = tmp.path().join("full");
    ok(&args(&full).iter().map(String::as_str).collect::<Vec<_>>());
    let t_full = {
        let t0 = Instant::now();
        ok(&args(&tmp.path().join("timed"))
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>());
        t0.elapsed()
    };
    let mut kept_rows = 0;
    // kills at eighths of the sweep's time, then (k = 8) one as soon as the
    // part file holds a finished row, so that one kill always falls
    // mid-sweep however loaded the machine is
    for k in 0..9u32 {
        let d = tmp.path().join(format!("k{k}"));
        let mut child = cli::command()
            .args(args(&d))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        if k < 8 {
            std::thread::sleep(t_full * k / 8);
        } else {
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(30) {
                let rows = std::fs::read_dir(&d)
                    .into_iter()
                    .flatten()
                    .flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with(".sweep-rows"))
                    .map(|e| {
                        std::fs::read_to_string(e.path())
                            .unwrap_or_default()
                            .matches('\n')
                            .count()
                    })
                    .sum::<usize>();
                if rows > 0 {
                    break;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        // the runs the killed sweep finished: sweep.csv's rows and the
        // complete lines of its part files (a cut last line is run again)
        let mut finished = std::collections::BTreeSet::new();
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            if !e.file_name().to_string_lossy().starts_with(".sweep-rows") {
                continue;
            }
            let t = std::fs::read_to_string(e.path()).unwrap_or_default();
            for l in t.split_inclusive('\n').filter(|l| l.ends_with('\n')) {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                finished.insert(v["run"].as_u64().unwrap());
            }
        }
        let in_parts = finished.len();
        if let Ok(t) = std::fs::read_to_string(d.join("sweep.csv")) {
            for l in t.lines().skip(1) {
                finished.insert(l.split(',').next().unwrap().parse::<u64>().unwrap());
            }
        }
        kept_rows += in_parts;
        let mut a = args(&d);
        a.push("--resume".into());
        let out = ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
        // every row the killed sweep finished is kept, not run again
        let skipped = finished.len();
        if skipped > 0 {
            assert!(
                out.contains(&format!("skipped {skipped} finished earlier")),
                "kill {k}: runs {finished:?} finished: {out}"
            );
        }
        for f in ["sweep.csv", "sweep.json"] {
            same_file(&full.join(f), &d.join(f));
        }
        assert_eq!(
            text(&d.join("sweep-timing.csv")).lines().count(),
            9,
            "kill {k}: {out}"
        );
        let left: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(left.is_empty(), "kill {k}: {left:?}");
    }
    // some kills fell mid-sweep, with finished rows only in a part file
    assert!(kept_rows > 0, "no kill left rows in a part file");
}

/// Issue 15: sweeps run the dynamic model, and `--vary contact.friction`
/// gives the outcome against friction: the robot falls below the threshold
/// (μ* ≈ 0.09) and holds above it.
#[test]
fn a_friction_sweep_with_the_dynamic_model_falls_below_the_threshold() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("mu");
    ok(&[
        "sweep",
        "tests/data/sweep-dynamic.toml",
        "--seeds",
        "1",
        "--vary",
        "contact.friction=0.04,0.5",
        "--jobs",
        "2",
        "--quiet",
        "--no-plots",
        "--out",
        s(&d),
    ]);
    let csv = text(&d.join("sweep.csv"));
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name} in {head:?}"))
    };
    let (mu, fell) = (col("contact.friction"), col("fell"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    for r in &rows {
        let m: f64 = r[mu].parse().unwrap();
        let want = if m < 0.09 { "true" } else { "false" };
        assert_eq!(r[fell], want, "μ = {m}: {csv}");
    }
}
