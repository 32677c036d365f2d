//! The hot path: one 6-DOF rig derivative (with current) and one forward-Euler
//! step of it, as a DP closed loop would call them.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_models::rig::Rig;
use nalgebra::{SVector, Vector3, Vector6};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let rig = Rig::builtin("rig-full").unwrap();
    let eta = Vector6::new(1.0, -2.0, 0.1, 0.01, -0.02, 0.5);
    let nu = Vector6::new(0.3, -0.1, 0.0, 0.001, 0.002, 0.003);
    let tau = Vector6::new(1e5, -2e5, 0.0, 0.0, 0.0, 3e6);
    let current = Vector3::new(0.4, 0.3, 0.0);
    c.bench_function("rig_derivative", |b| {
        b.iter(|| rig.derivative(black_box(&eta), black_box(&nu), black_box(&tau), black_box(&current)).unwrap())
    });
    let mut x = SVector::<f64, 12>::zeros();
    x.fixed_rows_mut::<6>(0).copy_from(&eta);
    x.fixed_rows_mut::<6>(6).copy_from(&nu);
    c.bench_function("rig_euler_step", |b| {
        b.iter(|| {
            let xd = rig.state_derivative(black_box(&x), black_box(&tau), black_box(&current)).unwrap();
            x + xd * 0.1
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
