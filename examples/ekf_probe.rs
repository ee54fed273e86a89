//! Instruction-count probe of the filters: `N` steps of the EKF (predict + update) or, with
//! `ESKF=1`, of the ESKF (18 states: poses and AHRS biases; predict and both AHRS updates; with
//! `GYRO=1` poses and gyro biases: predict on the gyro, the model and zero-rate updates; with
//! `FULL=1` the walk and calibration states too), on the inputs of `benches/estimation.rs`
//! (`benches/common/filter_inputs.rs`). On a shared machine, where wall times wander,
//! `valgrind --tool=callgrind` of `N = 1` and `N = 2001` gives the instructions per step:
//! `cargo run --release --example ekf_probe -- N`. With `TIME=1` it also prints the least time
//! per step over 200 batches of `N / 200` steps (a batch minimum filters the other tenants'
//! bursts out of the wall time on a shared VM; criterion's estimate includes them).
use kresling::sensors::imu::ImuKind;

#[path = "../benches/common/filter_inputs.rs"]
mod filter_inputs;
use filter_inputs::{eskf, eskf_config, eskf_step, inputs};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .expect("usage: ekf_probe N");
    let inp = inputs();
    let on = |v: &str| std::env::var(v).is_ok();
    if on("ESKF") {
        let kind = if on("GYRO") {
            ImuKind::Raw
        } else {
            ImuKind::Orientation
        };
        let mut f = eskf(&inp, &eskf_config(on("FULL")), kind);
        let best = batches(n, |k| eskf_step(&mut f, &inp, kind, k));
        println!("n = {}: {} {best}", f.layout.n, f.p[(0, 0)]);
        return;
    }
    let mut ekf = filter_inputs::ekf(&inp);
    let best = batches(n, |k| {
        ekf.predict(&inp.us[k % inp.us.len()]);
        ekf.update_imu(&inp.qa, &inp.qf, &inp.sigma);
    });
    println!("{} {best}", ekf.p[(0, 0)]);
}

/// Runs `step(k)` for `k < n`; with `TIME=1`, in 200 timed batches, returning the least time
/// per step (µs) as text.
fn batches(n: usize, mut step: impl FnMut(usize)) -> String {
    if std::env::var("TIME").is_err() {
        (0..n).for_each(&mut step);
        return String::new();
    }
    let per = (n / 200).max(1);
    let mut best = f64::INFINITY;
    for b in 0..n.div_ceil(per) {
        let t = std::time::Instant::now();
        (b * per..((b + 1) * per).min(n)).for_each(&mut step);
        best = best.min(t.elapsed().as_secs_f64() / per as f64);
    }
    format!("best batch: {:.3} µs per step", best * 1e6)
}
