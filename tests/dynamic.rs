//! The dynamic contact model against physics computed independently: beam
//! theory (Euler–Bernoulli and the large-deflection elastica) for the
//! pseudo-rigid-body chain, and Coulomb's law on an inclined plane.

use std::path::Path;

use kresling::RobotModel;
use kresling::contact::dynamic::{DynamicOptions, DynamicWorld, JointTarget, PrbChain};
use kresling::geometry::pipe::TriMesh;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

const G: f64 = 9.80665;

fn model(links: usize, zeta: f64) -> RobotModel {
    let mut m = RobotModel::load(Path::new("models/kresling-3.toml")).expect("model");
    for s in &mut m.sections {
        s.dynamics.links = links;
        s.dynamics.damping_ratio = zeta;
    }
    m
}

/// The robot horizontal along +x from the origin (its z axis along world
/// +x), root clamped, gravity `g` along −z, straight targets: the top disk's
/// centre after `t` seconds, and how far it moved in the last 0.2 s.
fn cantilever(m: &RobotModel, g: f64, t: f64, dt: f64) -> (Point3<f64>, f64) {
    let chain = PrbChain::new(m, 0.0);
    let mut targets = Vec::new();
    chain.targets(m, &m.rest(), &mut targets);
    let base = Isometry3::from_parts(
        Default::default(),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
    );
    let opts = DynamicOptions {
        dt,
        gravity: Vector3::new(0.0, 0.0, -g),
        ..DynamicOptions::default()
    };
    let mut w = DynamicWorld::new(chain, None, &base, &targets, &opts).expect("world");
    w.clamp_root();
    let steps = (t / dt).round() as usize;
    let tail = (0.2 / dt).round() as usize;
    let mut poses = Vec::new();
    let mut before = Point3::origin();
    let top = |w: &DynamicWorld, poses: &mut Vec<Isometry3<f64>>| {
        w.poses(poses);
        let l = m.sections.last().unwrap().link_length;
        poses[w.chain().top()] * Point3::new(0.0, 0.0, l)
    };
    for i in 0..steps {
        if i == steps - tail {
            before = top(&w, &mut poses);
        }
        w.step();
    }
    let p = top(&w, &mut poses);
    (p, (p - before).norm())
}

/// The loads and the stiff parts of the straight robot along its axis:
/// `(position of each point load along the axis (m), its weight (N))` with
/// each chamber split into `pieces` equal point loads at their middles and
/// each end disk at its middle, and the flexible intervals `[a, b]` (the
/// arcs). The clamp is at 0; the top disk centre at `length`.
struct Beam {
    loads: Vec<(f64, f64)>,
    flexible: Vec<(f64, f64)>,
    length: f64,
    ei: f64,
    ea: f64,
}

fn beam(m: &RobotModel, g: f64) -> Beam {
    let mut loads = Vec::new();
    let mut flexible = Vec::new();
    let mut s = 0.0;
    let pieces = 2000;
    for sec in &m.sections {
        let s0 = sec.rest_lengths.iter().sum::<f64>() / 3.0;
        let dm = sec.dynamics.mass / pieces as f64;
        for i in 0..pieces {
            loads.push((s + (i as f64 + 0.5) * s0 / pieces as f64, dm * g));
        }
        flexible.push((s, s + s0));
        s += s0;
        loads.push((s + sec.link_length / 2.0, sec.dynamics.disk_mass * g));
        s += sec.link_length;
    }
    let d = &m.sections[0].dynamics;
    Beam {
        loads,
        flexible,
        length: s,
        ei: d.bending_stiffness,
        ea: d.axial_stiffness,
    }
}

/// Euler–Bernoulli tip deflection (linear): ∫ M(s) (L − s)/EI ds over the
/// flexible parts, M(s) = Σ_{loads beyond s} F (s_F − s); midpoint rule.
fn euler_bernoulli_tip(b: &Beam) -> f64 {
    let mut total = 0.0;
    for &(a, e) in &b.flexible {
        let n = 4000;
        let h = (e - a) / n as f64;
        for i in 0..n {
            let s = a + (i as f64 + 0.5) * h;
            let m: f64 = b
                .loads
                .iter()
                .filter(|(sf, _)| *sf > s)
                .map(|(sf, f)| f * (sf - s))
                .sum();
            total += m * (b.length - s) / b.ei * h;
        }
    }
    total
}

/// Large-deflection (extensible) elastica of the same beam under vertical
/// loads, by fixed-point iteration on the shape: θ' = M/EI on the flexible
/// parts, M(s) = Σ_{beyond} F (x_F − x(s)) from the current shape, the
/// stretch 1 + N/EA with the axial force N = Σ_{beyond} −F sin θ (gravity
/// along −z, the beam along +x at the clamp). Returns the tip's (x, z).
fn elastica_tip(b: &Beam) -> (f64, f64) {
    // Material grid: fine steps through every part.
    let n = 6000;
    let h = b.length / n as f64;
    let flex = |s: f64| b.flexible.iter().any(|&(a, e)| s >= a && s < e);
    let mut theta = vec![0.0f64; n + 1]; // slope angle (rad, z up) at grid nodes
    let mut xz = vec![(0.0, 0.0); n + 1];
    for _ in 0..200 {
        // Positions from the slopes (midpoint slope, stretched).
        let mut load_pos = Vec::with_capacity(b.loads.len());
        for i in 0..n {
            let th = 0.5 * (theta[i] + theta[i + 1]);
            let s = (i as f64 + 0.5) * h;
            let axial: f64 = b
                .loads
                .iter()
                .filter(|(sf, _)| *sf > s)
                .map(|(_, f)| -f * th.sin())
                .sum();
            let stretch = if flex(s) { 1.0 + axial / b.ea } else { 1.0 };
            xz[i + 1] = (
                xz[i].0 + h * stretch * th.cos(),
                xz[i].1 + h * stretch * th.sin(),
            );
        }
        for &(sf, f) in &b.loads {
            let i = ((sf / h) as usize).min(n - 1);
            let frac = sf / h - i as f64;
            let x = xz[i].0 + frac * (xz[i + 1].0 - xz[i].0);
            load_pos.push((sf, x, f));
        }
        // Moments at the nodes, then slopes by integrating θ' = M/EI.
        let mut new = vec![0.0; n + 1];
        for i in 0..n {
            let s = (i as f64 + 0.5) * h;
            let x = 0.5 * (xz[i].0 + xz[i + 1].0);
            let m: f64 = load_pos
                .iter()
                .filter(|(sf, _, _)| *sf > s)
                .map(|(_, xf, f)| f * (xf - x))
                .sum();
            let k = if flex(s) { -m / b.ei } else { 0.0 };
            new[i + 1] = new[i] + k * h;
        }
        let change = new
            .iter()
            .zip(&theta)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        theta = new;
        if change < 1e-13 {
            break;
        }
    }
    xz[n]
}

#[test]
fn cantilever_matches_euler_bernoulli_in_the_linear_regime() {
    // Gravity scaled so the tip sags by < 1 % of the length.
    let scale = 0.01;
    let mut errors = Vec::new();
    for links in [2, 4, 8] {
        let m = model(links, 3.0);
        let b = beam(&m, G * scale);
        let want = euler_bernoulli_tip(&b);
        assert!(want < 0.01 * b.length, "linear regime: {want}");
        let (tip, moved) = cantilever(&m, G * scale, 3.0, 0.005);
        assert!(moved < 1e-4 * want, "settled: moved {moved} of {want}");
        let got = -tip.z;
        let err = (got - want).abs() / want;
        eprintln!(
            "links {links}: tip deflection {got:.6e} m, Euler–Bernoulli {want:.6e} m, error {:.3} %",
            err * 100.0
        );
        errors.push(err);
    }
    assert!(
        errors[1] < 0.03,
        "default link count within 3 %: {errors:?}"
    );
    assert!(
        errors[1] < errors[0] && errors[2] < errors[1],
        "converges: {errors:?}"
    );
}

#[test]
fn cantilever_matches_the_elastica_at_full_gravity() {
    let mut errors = Vec::new();
    for links in [2, 4, 8] {
        let m = model(links, 3.0);
        let b = beam(&m, G);
        let (x, z) = elastica_tip(&b);
        assert!(-z > 0.1 * b.length, "large deflection: {z}");
        let (tip, moved) = cantilever(&m, G, 3.0, 0.005);
        assert!(moved < 1e-4 * -z, "settled: moved {moved}");
        let err = ((tip.x - x).powi(2) + (tip.z - z).powi(2)).sqrt() / -z;
        eprintln!(
            "links {links}: tip ({:.5}, {:.5}) m, elastica ({x:.5}, {z:.5}) m, error {:.3} % of the deflection",
            tip.x,
            tip.z,
            err * 100.0
        );
        errors.push(err);
    }
    assert!(
        errors[1] < 0.03,
        "default link count within 3 %: {errors:?}"
    );
    assert!(errors[2] < errors[0], "converges: {errors:?}");
}

/// A plane through the origin with normal `n` (two big triangles).
fn plane(n: &Vector3<f64>) -> TriMesh {
    let n = n.normalize();
    let u = n.cross(&Vector3::y()).normalize();
    let v = n.cross(&u);
    let c = |a: f64, b: f64| Point3::from(u * a + v * b);
    let s = 2.0;
    let vertices = vec![c(-s, -s), c(s, -s), c(s, s), c(-s, s)];
    // Counter-clockwise seen from the normal's side.
    let (i0, i1, i2) = if (vertices[1] - vertices[0])
        .cross(&(vertices[2] - vertices[0]))
        .dot(&n)
        > 0.0
    {
        (0, 1, 2)
    } else {
        (0, 2, 1)
    };
    TriMesh {
        vertices,
        indices: vec![
            [i0, i1, i2],
            [0, if i1 == 1 { 2 } else { 3 }, if i1 == 1 { 3 } else { 2 }],
        ],
    }
}

/// The robot lying on a plane inclined at `alpha` (its axis along the
/// slope, so that it cannot roll), friction `mu`: how far it slides down in
/// 1 s after 0.5 s of settling, and the wall's total force on it at the end
/// (N, world).
fn slide(mu: f64, alpha: f64) -> (f64, Vector3<f64>) {
    let m = model(4, 0.3);
    let chain = PrbChain::new(&m, 0.0);
    let mut targets = Vec::new();
    chain.targets(&m, &m.rest(), &mut targets);
    // Plane normal tilted by alpha about world x; downhill is −y·cos α − z·sin α.
    let normal = Vector3::new(0.0, -alpha.sin(), alpha.cos());
    let r = m.sections[0].body_radius;
    // Robot axis along the downhill direction (in the plane), resting on it.
    let downhill = Vector3::new(0.0, -alpha.cos(), -alpha.sin());
    let base = Isometry3::from_parts(
        (normal * r).into(),
        UnitQuaternion::rotation_between(&Vector3::z(), &downhill).expect("not opposite"),
    );
    let opts = DynamicOptions {
        friction: mu,
        ..DynamicOptions::default()
    };
    let mesh = plane(&normal);
    let mut w = DynamicWorld::new(chain, Some(&mesh), &base, &targets, &opts).expect("world");
    let steps = |t: f64| (t / opts.dt).round() as usize;
    // Pure Coulomb: no contact point pushes harder sideways than μ F_n.
    let mut f = Vec::new();
    for _ in 0..steps(0.5) {
        w.step();
    }
    let p0 = w.center_of_mass();
    for _ in 0..steps(1.0) {
        w.step();
        w.forces(&mut f);
        for b in &f {
            assert!(b.coulomb_ratio <= 1.0 + 1e-3, "Coulomb: {b:?}");
            assert!(b.penetration <= 5e-4, "penetration: {b:?}");
        }
    }
    let total: Vector3<f64> = f.iter().map(|b| b.force).sum();
    ((w.center_of_mass() - p0).dot(&downhill), total)
}

#[test]
fn friction_ramp_sticks_below_tan_alpha_equals_mu_and_slides_above() {
    for mu in [0.2, 0.4, 0.6, 0.8] {
        let (stick, wall) = slide(mu, (0.97 * mu).atan());
        let (slip, _) = slide(mu, (1.03 * mu).atan());
        // At rest the wall carries the weight: normal and friction forces sum
        // to −m g (m = 26 g).
        let weight = Vector3::new(0.0, 0.0, -G * model(4, 0.3).total_mass());
        assert!(
            (wall + weight).norm() < 0.02 * weight.norm(),
            "mu {mu}: wall force {wall:?} against the weight {weight:?}"
        );
        // Sliding at 3 % over the limit: a = g cos α (tan α − μ) ≈ 0.03 μ g cos α.
        let a = G * (1.03f64 * mu).atan().cos() * 0.03 * mu;
        eprintln!(
            "mu {mu}: slid {stick:.2e} m at tan α = 0.97 μ, {slip:.2e} m at 1.03 μ (free sliding: {:.2e} m)",
            a / 2.0
        );
        assert!(
            stick.abs() < 1e-3,
            "mu {mu}: sticks at 0.97 μ, slid {stick}"
        );
        assert!(
            slip > 0.2 * a / 2.0,
            "mu {mu}: slides at 1.03 μ, slid {slip}"
        );
    }
}

#[test]
fn a_free_body_falls_at_g() {
    let m = model(4, 0.3);
    let chain = PrbChain::new(&m, 0.0);
    let mut t: Vec<JointTarget> = Vec::new();
    chain.targets(&m, &m.rest(), &mut t);
    let opts = DynamicOptions::default();
    let mut w = DynamicWorld::new(chain, None, &Isometry3::identity(), &t, &opts).expect("world");
    let c0 = w.center_of_mass();
    let n = 250;
    for _ in 0..n {
        w.step();
    }
    let tt = n as f64 * opts.dt;
    let fall = c0.z - w.center_of_mass().z;
    let want = G * tt * tt / 2.0;
    assert!(
        (fall - want).abs() < 5e-3 * want,
        "fell {fall} in {tt} s, want {want}"
    );
    // And keeps its shape: the joint springs carry no load in free fall.
    let mut c = Vec::new();
    w.joint_coordinates(&mut c);
    for (a, b) in c.iter().zip(&t) {
        assert!((a.rotation - b.rotation).norm() < 1e-9 && (a.axial - b.axial).abs() < 1e-9);
    }
}

/// The kinematic limit: with every stiffness ×1000 and no gravity, the free
/// body takes the PCC shape of the commanded lengths. Over `climb-straight`'s
/// gait (in free space: nothing to anchor against), the top disk's pose
/// relative to the bottom disk's stays within 0.5 mm and 0.5 mrad of the PCC
/// forward kinematics of the commanded lengths at every sample.
#[test]
fn stiff_body_without_gravity_takes_the_pcc_shape() {
    use kresling::config::scene::Scene;
    use kresling::contact::ModelKind;
    let mut s = Scene::load(Path::new("scenes/climb-straight.toml")).expect("scene");
    s.pipe = None;
    s.contact.model = ModelKind::Dynamic;
    s.world.gravity = Vector3::zeros();
    for sec in &mut s.model.sections {
        sec.dynamics.bending_stiffness *= 1000.0;
        sec.dynamics.axial_stiffness *= 1000.0;
        sec.dynamics.torsional_stiffness *= 1000.0;
    }
    // Fewer samples per cycle: the same shapes, a shorter test.
    for c in &mut s.gait.cycles {
        c.samples = 25;
    }
    s.gait.cycles.truncate(4);
    let (run, _) = kresling::run::simulate(&s, ModelKind::Dynamic, |_, _| {}).expect("run");
    assert!(run.samples.len() > 90);
    let (mut worst_p, mut worst_r) = (0.0f64, 0.0f64);
    for x in &run.samples {
        let rel = x.bottom.inverse() * x.top;
        let want = kresling::kinematics::tip(&s.model.sections, &x.commanded).expect("fk");
        worst_p = worst_p.max((rel.translation.vector - want.translation.vector).norm());
        worst_r = worst_r.max(rel.rotation.angle_to(&want.rotation));
    }
    eprintln!("kinematic limit: largest top-disk error {worst_p:.3e} m, {worst_r:.3e} rad");
    assert!(
        worst_p < 5e-4 && worst_r < 5e-4,
        "{worst_p} m, {worst_r} rad"
    );
}

/// Every shipped dynamic scene: Coulomb's law holds at every contact of
/// every sample (|F_t| ≤ μ F_n (1 + 1e-3)), no body sinks more than 0.5 mm
/// into the wall, and the outcome is the one the scene is for: the
/// low-friction scene falls, the others climb.
#[test]
fn shipped_dynamic_scenes_obey_coulomb_and_do_what_they_say() {
    use kresling::config::scene::Scene;
    use kresling::contact::ModelKind;
    use rayon::prelude::*;
    let mut paths: Vec<_> = std::fs::read_dir("scenes")
        .expect("scenes")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    let scenes: Vec<Scene> = paths
        .iter()
        .map(|p| Scene::load(p).unwrap_or_else(|e| panic!("{e}")))
        .filter(|s| s.contact.model == ModelKind::Dynamic)
        .collect();
    assert!(scenes.len() >= 5, "the dynamic scenes: {}", scenes.len());
    scenes.par_iter().for_each(|s| {
        let (run, sum) = kresling::run::simulate(s, ModelKind::Dynamic, |_, _| {}).expect("run");
        let d = run.dynamics.as_ref().expect("dynamic record");
        let dy = sum.dynamics.as_ref().expect("dynamic summary");
        for (i, forces) in d.forces.iter().enumerate() {
            for (f, id) in forces.iter().zip(&d.body_ids) {
                assert!(
                    f.coulomb_ratio <= 1.0 + 1e-3,
                    "{}: sample {i}, {id}: |F_t|/(μ F_n) = {}",
                    s.name,
                    f.coulomb_ratio
                );
            }
        }
        assert!(
            sum.max_penetration <= 5e-4,
            "{}: penetration {} m",
            s.name,
            sum.max_penetration
        );
        let should_fall = s.name.contains("low-friction");
        assert_eq!(dy.fell, should_fall, "{}: fell = {}", s.name, dy.fell);
        // the outcome: measured against the ideal inchworm, success is an
        // efficiency of at least the success fraction, and a fall is a fall
        let o = sum.outcome.as_ref().expect("outcome");
        assert_eq!(o.reference_progress, dy.kinematic_progress, "{}", s.name);
        assert_eq!(o.progress, dy.progress, "{}", s.name);
        let efficient = dy.progress >= o.success_fraction * dy.kinematic_progress;
        assert_eq!(
            o.success,
            !dy.fell && dy.kinematic_progress > 0.0 && efficient,
            "{}",
            s.name
        );
        assert_eq!(
            o.status == kresling::output::outcome::RunStatus::Fell,
            dy.fell,
            "{}",
            s.name
        );
        if !should_fall {
            assert!(dy.progress > 0.01, "{}: progress {} m", s.name, dy.progress);
        }
    });
}

/// climb-straight-dynamic at friction `mu`, `repeat` strides.
fn straight_dynamic(mu: f64, repeat: i64) -> kresling::config::scene::Scene {
    let path = Path::new("scenes/climb-straight-dynamic.toml");
    let text = std::fs::read_to_string(path).expect("scene");
    let mut t: toml::Table = text.parse().expect("toml");
    let c = t["contact"].as_table_mut().expect("[contact]");
    c.insert("friction".into(), toml::Value::Float(mu));
    let g = t["gait"].as_table_mut().expect("[gait]");
    g.insert("repeat".into(), toml::Value::Integer(repeat));
    kresling::config::scene::Scene::from_table(path, &t).unwrap_or_else(|e| panic!("{e}"))
}

/// The quasi-static friction a run needed: the wall's friction must carry
/// the weight along the axis, `μ ΣN ≥ m |g·a|` (ΣN over every body), not
/// at every instant but over any `window` consecutive samples (the impulse
/// balance over the window): `μ_qs = max over windows of m |g·a| / mean ΣN`.
/// `window = 1` is the worst single sample.
fn quasi_static_mu(
    scene: &kresling::config::scene::Scene,
    run: &kresling::locomotion::sim::Run,
    window: usize,
) -> f64 {
    let d = run.dynamics.as_ref().expect("dynamic record");
    let (_, axis) = scene.height_frame();
    let w = d.mass * scene.world.gravity.dot(&axis).abs();
    let n: Vec<f64> = d
        .forces
        .iter()
        .map(|f| f.iter().map(|b| b.normal).sum::<f64>())
        .collect();
    n.windows(window)
        .map(|s| w / (s.iter().sum::<f64>() / window as f64))
        .fold(0.0, f64::max)
}

/// Issue 15's threshold check: below a friction μ* climb-straight-dynamic
/// falls. μ* (bisected on one stride, to 0.002) must agree within 15 % with
/// the quasi-static estimate from the normal forces measured near it (a run
/// at 1.05 μ*), taken over windows of 3 samples (0.15 s): a run survives a
/// shorter dip in the normal force, because at the ~15 % shortfall of the
/// dips seen here, sliding `fall_distance` (20 mm) takes
/// √(2 · 0.02 / (0.15 g)) ≈ 0.165 s. The worst-sample estimate (window 1)
/// and the estimates from runs far above the threshold (1.5 μ*, μ = 0.5)
/// are printed, not checked: the forces depend on μ.
#[test]
fn friction_threshold_agrees_with_the_quasi_static_estimate() {
    use kresling::contact::ModelKind;
    let falls = |mu: f64| {
        let s = straight_dynamic(mu, 1);
        let (run, _) = kresling::run::simulate(&s, ModelKind::Dynamic, |_, _| {}).expect("run");
        run.dynamics.expect("dynamic").fell
    };
    let (mut lo, mut hi) = (0.02, 0.5);
    assert!(falls(lo), "falls at μ = {lo}");
    assert!(!falls(hi), "holds at μ = {hi}");
    while hi - lo > 0.002 {
        let mid = 0.5 * (lo + hi);
        if falls(mid) { lo = mid } else { hi = mid }
    }
    let mu_star = hi;
    for mu_ref in [1.05 * mu_star, 1.5 * mu_star, 0.5] {
        let s = straight_dynamic(mu_ref, 1);
        let (run, _) = kresling::run::simulate(&s, ModelKind::Dynamic, |_, _| {}).expect("run");
        let qs = quasi_static_mu(&s, &run, 3);
        let worst = quasi_static_mu(&s, &run, 1);
        eprintln!(
            "threshold: μ* = {mu_star:.4}; quasi-static from the forces at μ = {mu_ref:.3}: \
             {qs:.4} (0.15 s windows), {worst:.4} (worst sample)"
        );
        if mu_ref < 1.1 * mu_star {
            assert!(
                (qs - mu_star).abs() <= 0.15 * mu_star,
                "μ* = {mu_star}, quasi-static {qs} (forces at μ = {mu_ref})"
            );
        }
    }
}

/// Issue 17 in the dynamic model: the reach controller drives the joints to
/// the preload. With `anchor_force` raised to 4.5 N the open-loop gait's
/// anchoring bends never press that hard (no switch in 6 strides); the
/// controller raises the bend gain of each anchoring cycle that did not
/// anchor until the free end presses 4.5 N, and the ends switch. Every
/// command stays inside the tendon range.
#[test]
fn reach_controller_brings_the_dynamic_free_end_to_its_preload() {
    use kresling::contact::ModelKind;
    let path = Path::new("scenes/climb-straight-dynamic.toml");
    let mut t: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    t["contact"]
        .as_table_mut()
        .unwrap()
        .insert("anchor_force".into(), toml::Value::Float(4.5));
    let open = kresling::config::scene::Scene::from_table(path, &t).unwrap();
    let mut c = toml::Table::new();
    c.insert("law".into(), toml::Value::String("reach".into()));
    t.insert("control".into(), toml::Value::Table(c));
    let closed = kresling::config::scene::Scene::from_table(path, &t).unwrap();
    let (_, so) = kresling::run::simulate(&open, ModelKind::Dynamic, |_, _| {}).unwrap();
    let (rc, sc) = kresling::run::simulate(&closed, ModelKind::Dynamic, |_, _| {}).unwrap();
    assert_eq!(so.switches, 0, "open loop switched");
    assert!(sc.switches >= 4, "closed loop: {} switches", sc.switches);
    let d = rc.dynamics.as_ref().unwrap();
    assert!(!d.fell);
    // every halt is a free end pressing at least anchor_force (from the
    // event the loop writes at the halt)
    let halts: Vec<_> = rc
        .events
        .iter()
        .filter(|e| e.kind == kresling::locomotion::sim::EventKind::Halt)
        .collect();
    assert_eq!(halts.len(), sc.switches);
    for e in &halts {
        let f: f64 = e
            .detail
            .split_whitespace()
            .find_map(|w| w.parse().ok())
            .expect("force in the halt event");
        assert!(f >= 4.5, "{}", e.detail);
    }
    // the controller bent further than the plan, inside the range
    use kresling::control::bend;
    let planned = closed
        .gait
        .cycles
        .iter()
        .map(|c| bend(&c.tendons[2]))
        .fold(0.0, f64::max);
    let commanded = rc
        .samples
        .iter()
        .map(|s| bend(&s.commanded[2]))
        .fold(0.0, f64::max);
    assert!(commanded > 1.05 * planned, "{commanded} vs {planned}");
    for s in &rc.samples {
        for (u, sec) in s.commanded.iter().zip(&closed.model.sections) {
            let [lo, hi] = sec.tendon_range;
            assert!(u.iter().all(|l| (lo..=hi).contains(l)), "{u:?}");
        }
    }
}
