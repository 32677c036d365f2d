//! One INS/GNSS filter step: a predict every call and a GNSS update every 100th
//! (100 Hz IMU, 1 Hz GNSS), cycling through precomputed sensor readings.
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_estimation::ins::{Mat9, Vec9};
use keel_estimation::{Discretization, InsGnss, InsGnssConfig};
use nalgebra::Vector3;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for (name, disc) in [("ins_gnss_step", Discretization::Euler), ("ins_gnss_step_exact", Discretization::Exact)] {
        let cfg = InsGnssConfig { discretization: disc, ..InsGnssConfig::default() };
        let mut ins = InsGnss::new(cfg, Vec9::zeros(), Mat9::identity()).unwrap();
        let n = 1000;
        let imu: Vec<(Vector3<f64>, f64)> = (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                (Vector3::new(0.1 * (0.3 * t).sin(), 0.05 * (0.2 * t).cos(), -9.81), 0.01 * t)
            })
            .collect();
        let mut k = 0usize;
        c.bench_function(name, |b| {
            b.iter(|| {
                let (a, psi) = &imu[k % n];
                if k.is_multiple_of(100) {
                    let _ = black_box(ins.update_gnss(&Vector3::new(0.1, 0.2, 0.0)));
                }
                ins.predict(black_box(a), black_box(*psi)).unwrap();
                k += 1;
            })
        });
        black_box(ins.state());
    }
}

criterion_group!(benches, bench);

fn parts(c: &mut Criterion) {
    let mut ins = InsGnss::new(InsGnssConfig::default(), Vec9::zeros(), Mat9::identity()).unwrap();
    let a = Vector3::new(0.1, 0.05, -9.81);
    c.bench_function("ins_predict_only", |b| b.iter(|| ins.predict(black_box(&a), black_box(0.3)).unwrap()));
    c.bench_function("ins_update_only", |b| {
        b.iter(|| {
            let mut f = ins.clone();
            black_box(f.update_gnss(black_box(&Vector3::new(0.1, 0.2, 0.0))).unwrap());
        })
    });
}
criterion_group!(parts_group, parts);
criterion_main!(benches, parts_group);
