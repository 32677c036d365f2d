//! The 3-D ESKF: `eskf_predict` is one IMU sample (100 Hz) through the
//! strapdown mechanization and the block-sparse covariance propagation, from
//! a steady-state filter restarted every 1 000 samples;
//! `eskf_update` is one GNSS position fix (Joseph update, injection, reset),
//! timed on a fresh copy of a filter in steady state (the copy is not timed).
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use keel_estimation::eskf::{Mat15, Vec15};
use keel_estimation::{Eskf, EskfConfig, NominalState};
use nalgebra::Vector3;
use std::hint::black_box;

fn filter() -> Eskf {
    let d = Vec15::from_column_slice(&[
        1.0, 1.0, 1.0, 0.01, 0.01, 0.01, 3e-4, 3e-4, 3e-4, 1e-3, 1e-3, 1e-3, 5e-8, 5e-8, 5e-8,
    ]);
    let mut f = Eskf::new(
        EskfConfig { gate_probability: None, ..EskfConfig::default() },
        NominalState::at_rest(0.3),
        Mat15::from_diagonal(&d),
    )
    .unwrap();
    // Reach a correlated, steady-state P.
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        f.predict(&imu_f(t), &imu_w(t)).unwrap();
        if k % 100 == 99 {
            f.update_position(&Vector3::new(0.1, -0.2, 0.05)).unwrap();
            f.update_heading(0.3).unwrap();
        }
    }
    f
}

fn imu_f(t: f64) -> Vector3<f64> {
    Vector3::new(0.2 * (0.7 * t).sin(), 0.4 * (0.785 * t).sin(), -9.81 + 0.3 * (0.9 * t).cos())
}

fn imu_w(t: f64) -> Vector3<f64> {
    Vector3::new(0.07 * (0.785 * t).cos(), 0.04 * (1.05 * t).cos(), 0.035)
}

fn bench(c: &mut Criterion) {
    let n = 1000;
    let imu: Vec<_> = (0..n).map(|k| (imu_f(k as f64 * 0.01), imu_w(k as f64 * 0.01))).collect();
    // Every n samples (10 s) the filter restarts from the same steady-state
    // copy, so the timed work is the same however long criterion runs: left
    // to predict alone for millions of samples, P grows without bound and
    // the time per sample drifts with the run's length.
    let f0 = filter();
    let mut f = f0.clone();
    let mut k = 0usize;
    c.bench_function("eskf_predict", |b| {
        b.iter(|| {
            if k == n {
                k = 0;
                f.clone_from(&f0);
            }
            let (a, w) = &imu[k];
            k += 1;
            f.predict(black_box(a), black_box(w)).unwrap();
        })
    });
    let f = filter();
    let y = Vector3::new(0.3, -0.4, 0.1);
    c.bench_function("eskf_update", |b| {
        b.iter_batched_ref(
            || f.clone(),
            |g| black_box(g.update_position(black_box(&y)).unwrap()),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
