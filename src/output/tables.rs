//! The CSV tables of a run: `trajectory.csv`, `clearance.csv` and
//! `events.csv` (columns in the README, "Outputs of `run`").

use std::fmt::Write as _;

use nalgebra::Isometry3;

use crate::config::scene::Scene;
use crate::locomotion::gait::End;
use crate::locomotion::sim::Run;

fn pose_cols(out: &mut String, p: &Isometry3<f64>) {
    let q = p.rotation.quaternion();
    let t = p.translation.vector;
    let _ = write!(
        out,
        ",{},{},{},{},{},{},{}",
        t.x, t.y, t.z, q.w, q.i, q.j, q.k
    );
}

/// `trajectory.csv`: one row per sample.
pub fn trajectory_csv(scene: &Scene, run: &Run) -> String {
    let mut s = String::from("sample,time,cycle,param,mode,anchored");
    for d in ["bottom", "top"] {
        for c in ["x", "y", "z", "qw", "qx", "qy", "qz"] {
            let _ = write!(s, ",{d}_{c}");
        }
    }
    for k in 1..=scene.model.sections.len() {
        for i in 1..=3 {
            let _ = write!(s, ",s{k}_l{i}");
        }
    }
    for k in 1..=scene.model.sections.len() {
        for i in 1..=3 {
            let _ = write!(s, ",s{k}_c{i}");
        }
    }
    s.push_str(",min_clearance,min_clearance_link,penetration,contact,touching_link,halted\n");
    for x in &run.samples {
        let mode = match x.anchored {
            End::Bottom => "lower_fixed",
            End::Top => "upper_fixed",
        };
        let _ = write!(
            s,
            "{},{},{},{},{},{}",
            x.index,
            x.time,
            x.cycle,
            x.param,
            mode,
            x.anchored.name()
        );
        pose_cols(&mut s, &x.bottom);
        pose_cols(&mut s, &x.top);
        for l in x.tendons.iter().chain(&x.commanded) {
            let _ = write!(s, ",{},{},{}", l[0], l[1], l[2]);
        }
        let touching = if x.contact {
            run.layout.ids[x.min_clearance.1].as_str()
        } else {
            ""
        };
        let _ = writeln!(
            s,
            ",{},{},{},{},{},{}",
            fmt_f(x.min_clearance.0),
            run.layout.ids[x.min_clearance.1],
            x.penetration,
            u8::from(x.contact),
            touching,
            u8::from(x.halted)
        );
    }
    s
}

fn fmt_f(x: f64) -> String {
    if x.is_finite() {
        x.to_string()
    } else {
        String::new()
    }
}

/// `clearance.csv`: every body's clearance at every sample.
pub fn clearance_csv(run: &Run) -> String {
    let mut s = String::from("sample");
    for id in &run.layout.ids {
        let _ = write!(s, ",{id}");
    }
    s.push('\n');
    for x in &run.samples {
        let _ = write!(s, "{}", x.index);
        for c in &x.clearances {
            let _ = write!(s, ",{}", fmt_f(*c));
        }
        s.push('\n');
    }
    s
}

/// `events.csv`.
pub fn events_csv(run: &Run) -> String {
    let mut s = String::from("sample,cycle,event,link,detail\n");
    for e in &run.events {
        let link = e.link.map_or("", |l| run.layout.ids[l].as_str());
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            e.sample,
            e.cycle,
            e.kind.name(),
            link,
            e.detail
        );
    }
    s
}

/// `forces.csv` (dynamic model): one row per sample and rapier body:
/// `sample, time (s), body, normal (N), friction (N), slip_speed (m/s),
/// contact (0/1), penetration (m), px, py, pz (force-weighted contact
/// point, m), fx, fy, fz (the wall's total force on the body, N)`.
pub fn forces_csv(run: &Run, d: &crate::locomotion::record::DynamicRecord) -> String {
    let mut s = String::from(
        "sample,time,body,normal,friction,slip_speed,contact,penetration,px,py,pz,fx,fy,fz\n",
    );
    for (x, forces) in run.samples.iter().zip(&d.forces) {
        for (f, id) in forces.iter().zip(&d.body_ids) {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                x.index,
                x.time,
                id,
                f.normal,
                f.friction,
                f.slip_speed,
                u8::from(f.contact),
                f.penetration,
                f.point.x,
                f.point.y,
                f.point.z,
                f.force.x,
                f.force.y,
                f.force.z
            );
        }
    }
    s
}

/// `bodies.csv` (dynamic model): the pose of every rapier body at every
/// sample: `sample, time (s), body, length (m), radius (m), x, y, z, qw, qx,
/// qy, qz` (the body frame's origin is its joint with its parent, its z axis
/// runs along its core segment of `length`; quaternion `[w, x, y, z]`).
pub fn bodies_csv(run: &Run, d: &crate::locomotion::record::DynamicRecord) -> String {
    let mut s = String::from("sample,time,body,length,radius,x,y,z,qw,qx,qy,qz\n");
    for (x, poses) in run.samples.iter().zip(&d.poses) {
        for ((p, id), (l, r)) in poses
            .iter()
            .zip(&d.body_ids)
            .zip(d.lengths.iter().zip(&d.radii))
        {
            let _ = write!(s, "{},{},{},{},{}", x.index, x.time, id, l, r);
            pose_cols(&mut s, p);
            s.push('\n');
        }
    }
    s
}

/// `control.csv` (closed loop): one row per cycle: `cycle, first_sample,
/// anchored, est_x, est_y, est_z` (the controller's estimate of the
/// anchored disk's position, m), `true_x, true_y, true_z` (the simulated
/// anchored disk at the cycle's first sample, m), `error` (their distance,
/// m), then per section k `planned_bend_s{k}` and `target_bend_s{k}` (the
/// spread max − min of the open-loop and the chosen tendon lengths, m).
pub fn control_csv(run: &Run) -> String {
    let k = run.control.first().map_or(0, |c| c.planned.len());
    let mut s =
        String::from("cycle,first_sample,anchored,est_x,est_y,est_z,true_x,true_y,true_z,error");
    for i in 1..=k {
        let _ = write!(s, ",planned_bend_s{i}");
    }
    for i in 1..=k {
        let _ = write!(s, ",target_bend_s{i}");
    }
    s.push('\n');
    for c in &run.control {
        let Some(x) = run.samples.get(c.first_sample) else {
            continue;
        };
        let truth = match c.anchored {
            End::Bottom => x.bottom.translation.vector,
            End::Top => x.top.translation.vector,
        };
        let e = c.estimate.translation.vector;
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{}",
            c.cycle,
            c.first_sample,
            c.anchored.name(),
            fmt_f(e.x),
            fmt_f(e.y),
            fmt_f(e.z),
            fmt_f(truth.x),
            fmt_f(truth.y),
            fmt_f(truth.z),
            fmt_f((e - truth).norm())
        );
        for t in c.planned.iter().chain(&c.target) {
            let _ = write!(s, ",{}", fmt_f(crate::control::bend(t)));
        }
        s.push('\n');
    }
    s
}

/// `cycles.csv`: `cycle,first_sample,last_sample,samples,progress,end`.
pub fn cycles_csv(cycles: &[crate::output::outcome::CycleReport]) -> String {
    let mut out = String::from("cycle,first_sample,last_sample,samples,progress,end\n");
    for c in cycles {
        out.push_str(&format!(
            "{},{},{},{},{},{}\n",
            c.cycle,
            c.first_sample,
            c.last_sample,
            c.samples,
            fmt_f(c.progress),
            c.end.name()
        ));
    }
    out
}
