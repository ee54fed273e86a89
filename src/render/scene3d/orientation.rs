//! Image 2: tip orientation along the run: the top-disk centre path with
//! the tip-axis (z) arrows of the model and of every estimator in
//! `estimates.csv`.

use nalgebra::{Point3, Vector3};
use plotters::prelude::RGBColor;

use super::layout::side_by_side;
use super::{C_EST, Entry, pt};
use crate::render::data::{EstimateRow, RunData};
use crate::render::draw3d::Drawing;
use crate::render::font::{Key, rgb};
use crate::render::{Pic, RenderError};

fn arrow_step(data: &RunData) -> usize {
    data.scene
        .render
        .arrow_step
        .unwrap_or_else(|| (data.traj.len() / 30).max(1))
}

/// Image 2: Tip orientation along the run: the top-disk centre path with the
/// tip-axis (z) arrows of the model and of every estimator in `estimates.csv`.
pub fn orientation(data: &RunData) -> Result<Pic, RenderError> {
    let step = arrow_step(data);
    let tops: Vec<Point3<f64>> = data.traj.iter().map(|r| pt(&r.top)).collect();
    let first = &data.traj[0];
    let body_len = (pt(&first.top) - pt(&first.bottom)).norm().max(1e-3);
    let alen = body_len * 0.3;
    let mut d = Drawing::default();
    let model_c = [0.12, 0.20, 0.45];
    d.polyline(&tops, [0.45, 0.45, 0.50], 2.0, None);
    for r in data.traj.iter().step_by(step) {
        let o = pt(&r.top);
        d.arrow(o, o + r.top.rotation * Vector3::z() * alen, model_c, 2.2);
    }
    let mut entries = vec![
        (
            Key::Line,
            RGBColor(115, 115, 128),
            "top-disk centre path (model)".into(),
        ),
        (
            Key::Arrow,
            rgb(model_c),
            format!("model tip axis, every {step} samples"),
        ),
    ];
    let mut sub = "no estimates.csv in this run: model only (IMU, EKF, smoother arrows appear when it is written)".to_string();
    if let Some(est) = &data.estimates {
        let names = add_estimates(&mut d, &mut entries, est, step, alen);
        sub = format!(
            "arrows every {step} samples; estimators from estimates.csv: {}",
            names.join(", ")
        );
    }
    let start = pt(&first.top);
    d.mark(start, [0.2, 0.75, 0.3], 5.0);
    entries.push((Key::Dot, RGBColor(51, 191, 77), "start".into()));
    side_by_side(
        data,
        &d,
        &d.points(),
        &format!("Tip orientation along the run: {}", data.scene.name),
        &sub,
        &entries,
    )
}

/// Each estimator's dashed path and its tip-axis arrows every `step`
/// samples, with a legend entry; returns the estimators' names.
fn add_estimates(
    d: &mut Drawing,
    entries: &mut Vec<Entry>,
    est: &[EstimateRow],
    step: usize,
    alen: f64,
) -> Vec<String> {
    let names = estimator_names(est);
    for (k, n) in names.iter().enumerate() {
        let c = C_EST[k % C_EST.len()];
        let rows: Vec<_> = est.iter().filter(|e| &e.estimator == n).collect();
        let path: Vec<Point3<f64>> = rows.iter().map(|e| pt(&e.pose)).collect();
        d.polyline(&path, c, 1.4, Some(5.0));
        for e in rows.iter().filter(|e| e.sample % step == 0) {
            let o = pt(&e.pose);
            d.arrow(o, o + e.pose.rotation * Vector3::z() * alen, c, 1.8);
        }
        entries.push((Key::Arrow, rgb(c), format!("{n} estimate (path dashed)")));
    }
    names
}

/// Estimator names in order of first appearance.
pub fn estimator_names(est: &[EstimateRow]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for e in est {
        if !names.contains(&e.estimator) {
            names.push(e.estimator.clone());
        }
    }
    names
}
