//! Baselines: `model_only` (nominal PCC dead reckoning with the rebases)
//! and `imu_only` (the IMUs' orientation with the model's position).

use nalgebra::{Isometry3, UnitQuaternion};

use super::model::relative;
use super::track::{Estimate, Inputs, Track};
use crate::config::model::SectionModel;
use crate::sensors::imu::{ImuData, ImuSpec};

fn est(pose: Isometry3<f64>) -> Estimate {
    Estimate { pose, cov: None }
}

/// Dead reckoning: the anchored disk at `A`, the free one at `A · g(u_cmd)`;
/// at a switch the free disk's estimate becomes the new `A`.
pub fn model_only(sections: &[SectionModel], inputs: &Inputs) -> Track {
    let mut track = Track::new("model_only", inputs.steps.len());
    let mut anchor = inputs.initial;
    let Some(first) = inputs.steps.first() else {
        return track;
    };
    let mut mode = first.anchored;
    let mut last = Isometry3::identity();
    for step in &inputs.steps {
        if step.anchored != mode {
            anchor *= last;
            mode = step.anchored;
        }
        last = relative(sections, step.anchored, &step.commanded);
        track.push(step.anchored, est(anchor), est(anchor * last));
    }
    track
}

/// Disk orientation from an IMU orientation: `R_disk = R_imu · M_Rᵀ`.
pub fn disk_orientation(imu: &UnitQuaternion<f64>, mount: &Isometry3<f64>) -> UnitQuaternion<f64> {
    imu * mount.rotation.inverse()
}

/// Each disk's orientation from its IMU (the last valid one when a sample is
/// lost; the model's before the first), with `model_only`'s positions.
pub fn imu_only(model: &Track, spec: &ImuSpec, data: &ImuData) -> Track {
    let n = model.top.len();
    let mut track = Track::new("imu_only", n);
    let mut held: [Option<UnitQuaternion<f64>>; 2] = [None, None];
    for k in 0..n {
        let mut out = [model.bottom[k], model.top[k]];
        for (d, e) in out.iter_mut().enumerate() {
            match data.disk(d).get(k).and_then(|r| r.orientation()) {
                Some(q) => held[d] = Some(disk_orientation(&q, spec.mount(d))),
                None => track.skipped += 1,
            }
            if let Some(q) = held[d] {
                e.pose.rotation = q;
            }
            e.cov = None;
        }
        track.bottom.push(out[0]);
        track.top.push(out[1]);
    }
    track
}
