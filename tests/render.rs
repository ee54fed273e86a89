//! Offscreen renders: every image exists with its stated size, is not
//! blank and has its title drawn; renders are byte-identical run to run;
//! `kresling render DIR` redraws exactly what the run drew; the
//! `[render]` section, `estimates.csv` and `forces.csv` are read; bad
//! folders are bad input, not panics.

#[path = "common/cli.rs"]
mod cli;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cli::{kresling, ok, s};
use image::AnimationDecoder as _;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("kresling-render-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every file of `dir/renders/`, by name.
fn renders(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir.join("renders")).expect("renders/") {
        let e = e.expect("entry");
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with('.') {
            m.insert(name, std::fs::read(e.path()).expect("read"));
        }
    }
    m
}

/// Size, not blank (luminance variance), title drawn (dark pixels in the
/// top 45 px).
fn check_png(bytes: &[u8], name: &str, w: u32, h: u32) {
    let img = image::load_from_memory(bytes)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .to_rgb8();
    assert_eq!((img.width(), img.height()), (w, h), "{name}: size");
    let lum: Vec<f64> = img
        .pixels()
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64;
    assert!(
        var > 100.0,
        "{name}: looks blank (luminance variance {var:.1})"
    );
    let dark = (0..45)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let p = img.get_pixel(x, y);
            (p[0] as u32 + p[1] as u32 + p[2] as u32) < 3 * 90
        })
        .count();
    assert!(
        dark > 80,
        "{name}: no title text in the title band ({dark} dark pixels)"
    );
}

fn check_gif(bytes: &[u8], w: u32, h: u32, frames: usize) {
    let dec = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes)).expect("gif");
    let fr = dec.into_frames().collect_frames().expect("frames");
    assert_eq!(fr.len(), frames, "GIF frame count");
    for (i, f) in fr.iter().enumerate().step_by(7) {
        let b = f.buffer();
        assert_eq!((b.width(), b.height()), (w, h), "frame {i} size");
        let first = b.get_pixel(0, 0);
        assert!(b.pixels().any(|p| p != first), "frame {i} is blank");
    }
}

#[test]
fn climb_straight_renders_every_image_and_render_dir_redraws_them() {
    let dir = tmp("climb");
    ok(&[
        "run",
        "scenes/climb-straight.toml",
        "--out",
        s(&dir),
        "--quiet",
    ]);
    let r = renders(&dir);
    let pngs = [
        "shape.png",
        "orientation.png",
        "trajectory.png",
        "pipe.png",
        "height.png",
        "tube.png",
        "clearance.png",
        "contacts.png",
    ];
    for p in pngs {
        let b = r
            .get(p)
            .unwrap_or_else(|| panic!("{p} missing: {:?}", r.keys()));
        check_png(b, p, 960, 720);
    }
    // one frame every 10 samples, plus the last
    let samples = std::fs::read_to_string(dir.join("trajectory.csv"))
        .expect("trajectory")
        .lines()
        .count()
        - 1;
    check_gif(
        &r["climb.gif"],
        400,
        560,
        (samples - 1) / 10 + 1 + usize::from(!(samples - 1).is_multiple_of(10)),
    );
    assert!(
        !r.contains_key("estimation.png"),
        "no estimates.csv, no estimation plot"
    );
    assert!(!dir.join("forces.csv").exists(), "a kinematic run");
    for p in ["forces.png", "forces3d.png"] {
        assert!(!r.contains_key(p), "{p} drawn without forces.csv");
    }
    let html = std::fs::read_to_string(dir.join("report.html")).expect("report");
    assert!(html.contains("data:image/png;base64,") && html.contains("data:image/gif;base64,"));
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http"),
        "external assets"
    );
    for p in pngs {
        assert!(html.contains(p), "{p} not in the report");
    }
    assert!(!html.contains("forces.png") && !html.contains("forces3d.png"));
    // the headline comes first, with units, then every field
    let head = html.find("class=headline").expect("headline table");
    let all = html.find("Every summary field").expect("full table");
    assert!(head < all);
    let headline = &html[head..all];
    assert!(
        headline.contains("climbed") && headline.contains(" mm"),
        "{headline}"
    );
    assert!(headline.contains("deepest penetration"), "{headline}");
    assert!(!headline.contains("-0.000"), "{headline}");
    // the climb's outcome leads it
    let outcome = headline.find("<td>outcome</td>").expect("outcome row");
    assert!(outcome < headline.find("climbed (").unwrap(), "{headline}");
    assert!(headline.contains("stalled cycles"), "{headline}");
    // the inputs copy loads on its own
    assert!(dir.join("inputs/scene.toml").is_file() && dir.join("inputs/robot.toml").is_file());
    // `render DIR` gives the same bytes
    ok(&["render", s(&dir)]);
    assert_eq!(
        renders(&dir),
        r,
        "render DIR differs from the run's renders"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn same_run_renders_byte_identical_files_twice() {
    let (a, b) = (tmp("twice-a"), tmp("twice-b"));
    for d in [&a, &b] {
        ok(&["run", "scenes/bulge-tip.toml", "--out", s(d), "--quiet"]);
    }
    let (ra, rb) = (renders(&a), renders(&b));
    assert!(ra.len() >= 9, "{:?}", ra.keys());
    for (k, v) in &ra {
        assert!(rb.get(k) == Some(v), "{k} differs between two runs");
    }
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn free_space_run_has_no_pipe_images() {
    let dir = tmp("free");
    ok(&[
        "run",
        "scenes/paper-seq-a-free.toml",
        "--out",
        s(&dir),
        "--quiet",
    ]);
    let r = renders(&dir);
    for p in [
        "shape.png",
        "orientation.png",
        "trajectory.png",
        "height.png",
        "tube.png",
    ] {
        check_png(&r[p], p, 960, 720);
    }
    for p in ["pipe.png", "clearance.png", "contacts.png"] {
        assert!(!r.contains_key(p), "{p} drawn without a pipe");
    }
    assert!(r.contains_key("climb.gif"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A synthetic estimates.csv: three estimators with made-up, deterministic
/// errors around the true top pose.
fn synthetic_estimates(dir: &Path) -> String {
    let path = dir.join("trajectory.csv");
    let text = std::fs::read_to_string(&path).expect("trajectory");
    let rows = kresling::render::data::parse_trajectory(&path, &text, 3).expect("parse");
    let mut out = String::from(
        "sample,time,estimator,x,y,z,qw,qx,qy,qz,err_pos,err_rot_deg,sx3,sy3,sz3,srx3,sry3,srz3,nees\n",
    );
    for (k, (name, scale)) in [("imu", 4.0f64), ("ekf", 1.5), ("smoother", 0.6)]
        .into_iter()
        .enumerate()
    {
        for r in &rows {
            let t = r.sample as f64;
            let e = nalgebra::Vector3::new((t * 0.05 + k as f64).sin(), (t * 0.031).cos(), 0.3)
                * 1e-3
                * scale;
            let p = r.top.translation.vector + e;
            let dq = nalgebra::UnitQuaternion::from_euler_angles(
                0.01 * scale * (t * 0.02).sin(),
                0.0,
                0.005 * scale,
            );
            let q = dq * r.top.rotation;
            let rot = dq.angle().to_degrees();
            let s3 = 3.0 * 1e-3 * scale;
            let _ = writeln!(
                out,
                "{},{},{name},{},{},{},{},{},{},{},{},{},{s3},{s3},{s3},{},{},{},{}",
                r.sample,
                r.time,
                p.x,
                p.y,
                p.z,
                q.w,
                q.i,
                q.j,
                q.k,
                e.norm(),
                rot,
                0.03 * scale,
                0.03 * scale,
                0.03 * scale,
                2.5
            );
        }
    }
    out
}

#[test]
fn estimates_csv_adds_estimation_plots_and_bad_folders_are_bad_input() {
    let dir = tmp("est");
    ok(&[
        "run",
        "scenes/bulge-tip.toml",
        "--out",
        s(&dir),
        "--quiet",
        "--no-render",
    ]);
    assert!(!dir.join("renders").exists(), "--no-render drew images");
    assert!(!dir.join("report.html").exists());
    std::fs::write(dir.join("estimates.csv"), synthetic_estimates(&dir)).expect("write");
    ok(&["render", s(&dir)]);
    let r = renders(&dir);
    for p in ["estimation.png", "rmse.png", "orientation.png"] {
        check_png(&r[p], p, 960, 720);
    }
    let html = std::fs::read_to_string(dir.join("report.html")).expect("report");
    assert!(html.contains("smoother") && html.contains("RMSE"));

    // a malformed estimates.csv is bad input (exit 2), not a panic
    std::fs::write(dir.join("estimates.csv"), "sample,time,estimator\n1,2\n").expect("write");
    let (code, _, err) = kresling(&["render", s(&dir)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("estimates.csv"));
    // a broken trajectory is bad input too
    std::fs::remove_file(dir.join("estimates.csv")).expect("rm");
    std::fs::write(dir.join("trajectory.csv"), "garbage\n\u{0}\u{1}").expect("write");
    let (code, _, err) = kresling(&["render", s(&dir)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("trajectory.csv"));
    // so is a folder that is not a run
    let empty = tmp("empty");
    std::fs::create_dir_all(&empty).expect("mkdir");
    let (code, _, err) = kresling(&["render", s(&empty)]);
    assert_eq!(code, 2);
    assert!(err.contains("scene.toml"));
    for d in [dir, empty] {
        let _ = std::fs::remove_dir_all(d);
    }
}

fn scene_with_render(dir: &Path, render: &str) -> PathBuf {
    let robot = std::fs::canonicalize("models/kresling-3.toml").expect("model");
    let text = std::fs::read_to_string("scenes/bulge-tip.toml")
        .expect("scene")
        .replace(
            "\"../models/kresling-3.toml\"",
            &format!("{:?}", robot.display().to_string()),
        );
    std::fs::create_dir_all(dir).expect("mkdir");
    let p = dir.join("scene.toml");
    std::fs::write(&p, format!("{text}\n[render]\n{render}\n")).expect("write");
    p
}

#[test]
fn render_section_sets_sizes_and_rejects_unknown_fields() {
    let dir = tmp("spec");
    let sc = scene_with_render(
        &dir,
        "width = 640\nheight = 480\ngif_width = 240\ngif_height = 320\ngif_step = 40\nazimuth = 0.5\nelevation = 0.6\nprojection = \"perspective\"\nsupersample = 1",
    );
    let out_dir = dir.join("out");
    ok(&["run", s(&sc), "--out", s(&out_dir), "--quiet"]);
    let r = renders(&out_dir);
    for p in ["shape.png", "pipe.png", "height.png", "contacts.png"] {
        check_png(&r[p], p, 640, 480);
    }
    let samples = std::fs::read_to_string(out_dir.join("trajectory.csv"))
        .expect("t")
        .lines()
        .count()
        - 1;
    check_gif(
        &r["climb.gif"],
        240,
        320,
        (samples - 1) / 40 + 1 + usize::from(!(samples - 1).is_multiple_of(40)),
    );

    let bad = scene_with_render(
        &dir,
        "width = 10\nbogus = 1\nelevation = 3.0\nprojection = \"fisheye\"",
    );
    let (code, out, err) = kresling(&["check", s(&bad)]);
    let err = err + &out;
    assert_eq!(code, 2, "{err}");
    for f in [
        "render.width",
        "render.bogus",
        "render.elevation",
        "render.projection",
    ] {
        assert!(err.contains(f), "{f} not reported: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_renders_both_models_and_the_overlay() {
    let dir = tmp("cmp");
    ok(&[
        "compare",
        "scenes/bulge-tip.toml",
        "--out",
        s(&dir),
        "--quiet",
    ]);
    let top = renders(&dir);
    check_png(&top["compare.png"], "compare.png", 960, 720);
    for m in ["analytic", "physics"] {
        let r = renders(&dir.join(m));
        check_png(&r["shape.png"], "shape.png", 960, 720);
        assert!(dir.join(m).join("report.html").is_file());
    }
    let html = std::fs::read_to_string(dir.join("report.html")).expect("report");
    assert!(html.contains("data:image/png;base64,") && html.contains("analytic/report.html"));
    // and `render DIR` on a compare folder redraws the same overlay
    ok(&["render", s(&dir)]);
    assert_eq!(renders(&dir)["compare.png"], top["compare.png"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The drawn body is the robot that moved: with a `[truth]` robot that
/// differs from the nominal one (longer links, shorter arcs), both end disks
/// drawn from each recorded sample's tendon lengths sit on the recorded end
/// poses, which the nominal model misses by most of a millimetre.
#[test]
fn renders_draw_the_truth_robot_not_the_nominal_one() {
    use kresling::render::geom::{BodyShape, body_of, body_shape};
    use nalgebra::Point3;
    let dir = tmp("truth-body");
    ok(&[
        "run",
        "scenes/estimate-climb.toml",
        "--quiet",
        "--out",
        s(&dir),
    ]);
    let data = kresling::render::RunData::load(&dir).expect("run folder loads");
    assert!(
        data.scene.truth.is_some(),
        "inputs/scene.toml keeps [truth]"
    );
    // the larger of the two end disks' distances from the recorded end poses
    let miss = |b: &BodyShape, row: &kresling::render::data::TrajRow| {
        let last = b.disks.len() - 1;
        let at = |i: usize| b.disks.iter().find(|d| d.index == i).unwrap().centre;
        let p = |x: &nalgebra::Isometry3<f64>| Point3::from(x.translation.vector);
        (at(0) - p(&row.bottom))
            .norm()
            .max((at(last) - p(&row.top)).norm())
    };
    let mut nominal_miss: f64 = 0.0;
    for row in data.traj.iter().step_by(25) {
        let truth = body_of(&data, row).expect("body");
        assert!(
            miss(&truth, row) < 1e-6,
            "sample {}: {} m",
            row.sample,
            miss(&truth, row)
        );
        let nominal = body_shape(&data.scene.model, data.scene.gait.profile, row).unwrap();
        nominal_miss = nominal_miss.max(miss(&nominal, row));
    }
    assert!(
        nominal_miss > 2e-4,
        "the nominal model should miss the recorded poses (max {nominal_miss} m)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A small dynamic run in `dir/out`: the two-end worm gait of the render
/// demo in the straight pipe, 10 samples per cycle, one repeat.
fn dynamic_run(dir: &Path) -> PathBuf {
    let robot = format!("{}/models/kresling-3.toml", env!("CARGO_MANIFEST_DIR"));
    let scene = format!(
        r#"name = "worm4"
description = "dynamic render test"
robot = {robot:?}
seed = 1

[pipe]
kind = "straight"
radius = 0.0175
start = [0.0, 0.0, -0.3]
axis = [0.0, 0.0, 1.0]
length = 2.0

[initial]
position = [0.0, 0.0, 0.0]
rpy = [0.0, 0.0, 0.0]
tendons = [[0.033, 0.051, 0.051], [0.045, 0.045, 0.045], [0.045, 0.045, 0.045]]

[gait]
profile = "exact"
samples_per_cycle = 10
sample_period = 0.05
repeat = 1

[[gait.cycles]]
tendons = [[0.033, 0.051, 0.051], [0.06, 0.06, 0.06], [0.045, 0.045, 0.045]]

[[gait.cycles]]
tendons = [[0.033, 0.051, 0.051], [0.06, 0.06, 0.06], [0.033, 0.051, 0.051]]

[[gait.cycles]]
tendons = [[0.045, 0.045, 0.045], [0.045, 0.045, 0.045], [0.033, 0.051, 0.051]]

[[gait.cycles]]
tendons = [[0.033, 0.051, 0.051], [0.045, 0.045, 0.045], [0.033, 0.051, 0.051]]

[contact]
model = "dynamic"
anchor_force = 1.0
release_force = 0.3
release_samples = 20
bodies = "whole"
facets = 64
axial_step = 0.01
"#
    );
    std::fs::create_dir_all(dir).expect("mkdir");
    let sc = dir.join("scene.toml");
    std::fs::write(&sc, scene).expect("write");
    let out = dir.join("out");
    ok(&["run", s(&sc), "--out", s(&out), "--quiet"]);
    out
}

/// Pixels of `img` in the box `x0..x1`, `y0..y1` within `tol` (per
/// channel) of `c`, per row.
fn colour_rows(
    img: &image::RgbImage,
    c: [f32; 3],
    tol: i32,
    (x0, x1): (u32, u32),
    (y0, y1): (u32, u32),
) -> Vec<usize> {
    let want = kresling::render::font::rgb(c);
    let want = [want.0, want.1, want.2];
    (y0..y1)
        .map(|y| {
            (x0..x1)
                .filter(|&x| {
                    let p = img.get_pixel(x, y);
                    (0..3).all(|k| (p[k] as i32 - want[k] as i32).abs() <= tol)
                })
                .count()
        })
        .collect()
}

#[test]
fn dynamic_run_renders_the_force_chart_and_the_3d_force_view() {
    let dir = tmp("dynamic");
    let out = dynamic_run(&dir);
    assert!(out.join("forces.csv").is_file());
    let r = renders(&out);
    for p in ["forces.png", "forces3d.png"] {
        let b = r
            .get(p)
            .unwrap_or_else(|| panic!("{p} missing: {:?}", r.keys()));
        check_png(b, p, 960, 720);
    }
    // the anchor_force line: a dashed horizontal line across the plot
    // area of the top panel (a), in its own colour
    let img = image::load_from_memory(&r["forces.png"])
        .expect("png")
        .to_rgb8();
    let rows = colour_rows(
        &img,
        kresling::render::charts::C_THRESHOLD,
        6,
        (100, 680),
        (0, 720),
    );
    let (y, n) = rows
        .iter()
        .enumerate()
        .max_by_key(|(_, n)| **n)
        .map(|(y, n)| (y, *n))
        .expect("rows");
    assert!(n > 250, "no threshold line ({n} px in the best row)");
    assert!(
        (60..280).contains(&y),
        "threshold line at y = {y}, not in panel (a)"
    );
    // the force arrows: in the 3D view (left 55 %), not only the legend's key
    let img = image::load_from_memory(&r["forces3d.png"])
        .expect("png")
        .to_rgb8();
    let arrows: usize = colour_rows(
        &img,
        kresling::render::scene3d::C_FORCE,
        12,
        (0, 528),
        (60, 720),
    )
    .iter()
    .sum();
    assert!(arrows > 150, "no force arrows in the 3D view ({arrows} px)");
    let html = std::fs::read_to_string(out.join("report.html")).expect("report");
    for (p, caption) in [
        ("forces.png", "slip speed of each end"),
        ("forces3d.png", "largest total normal force"),
    ] {
        assert!(
            html.contains(p) && html.contains(caption),
            "{p} not in the report"
        );
    }
    // `render DIR` draws the same bytes again
    ok(&["render", s(&out)]);
    let again = renders(&out);
    for p in ["forces.png", "forces3d.png"] {
        assert!(again[p] == r[p], "{p} differs on `render DIR`");
    }

    // a fall is marked in panel (c): a dashed vertical line at its sample
    let sp = out.join("summary.json");
    let mut sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&sp).expect("summary")).expect("json");
    if sum["fell"] != serde_json::Value::Bool(true) {
        sum["fell"] = true.into();
        sum["fall_sample"] = 30.into();
        std::fs::write(&sp, sum.to_string()).expect("write");
        ok(&["render", s(&out)]);
        let img = image::load_from_memory(&renders(&out)["forces.png"])
            .expect("png")
            .to_rgb8();
        let tall = (100..680)
            .filter(|&x| {
                colour_rows(
                    &img,
                    kresling::render::charts::C_FALL,
                    4,
                    (x, x + 1),
                    (500, 670),
                )
                .iter()
                .sum::<usize>()
                    > 60
            })
            .count();
        assert!(tall > 0, "no fall marker in panel (c)");
    }

    // a bad number in forces.csv is bad input naming the file, line and column
    let path = out.join("forces.csv");
    let text = std::fs::read_to_string(&path).expect("forces");
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let fy = header.iter().position(|h| *h == "fy").expect("fy column");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[4].split(',').map(String::from).collect();
    f[fy] = "0.1x".into();
    lines[4] = f.join(",");
    std::fs::write(&path, lines.join("\n") + "\n").expect("write");
    let (code, _, err) = kresling(&["render", s(&out)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("forces.csv:5:") && err.contains("`fy`") && err.contains("0.1x"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
