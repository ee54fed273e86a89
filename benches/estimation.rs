//! Estimation speed: one EKF predict + update, one ESKF step (predict and
//! the updates of a sample) in its configurations. Targets: ≤ 1 µs each.
//! The inputs are in `benches/common/filter_inputs.rs`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kresling::sensors::imu::ImuKind;

#[path = "common/filter_inputs.rs"]
mod filter_inputs;
use filter_inputs::{eskf, eskf_config, eskf_step, inputs};

fn bench(c: &mut Criterion) {
    let inp = inputs();
    let mut ekf = filter_inputs::ekf(&inp);
    let mut k = 0;
    c.bench_function("ekf_predict_update", |b| {
        b.iter(|| {
            k = (k + 1) % inp.us.len();
            ekf.predict(black_box(&inp.us[k]));
            ekf.update_imu(
                black_box(&inp.qa),
                black_box(&inp.qf),
                black_box(&inp.sigma),
            );
        })
    });
    for (name, full, kind) in [
        ("eskf_step_pose_ahrs_18", false, ImuKind::Orientation),
        ("eskf_step_full_ahrs_36", true, ImuKind::Orientation),
        ("eskf_step_pose_gyro_18", false, ImuKind::Raw),
    ] {
        let mut f = eskf(&inp, &eskf_config(full), kind);
        let mut k = 0;
        c.bench_function(&format!("{name} (n = {})", f.layout.n), |b| {
            b.iter(|| {
                k += 1;
                eskf_step(&mut f, black_box(&inp), kind, black_box(k));
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
