//! `wave_loads_step`: one 10 Hz step of the 6-DOF first-order plus slowly
//! varying (Newman) wave loads of 200 components on the WAMIT semi-submersible;
//! `wave_loads_step_scaling/N`: the same for N components (cost is linear in
//! N = frequencies × directions, since each component carries its own direction);
//! `horizontal_waves_step`: one 10 Hz sample of what the DP loop in weather
//! takes from the same 200 components (surge, sway and yaw motions and Newman
//! drift, and the elevation, from the shared rotating phasors);
//! `gust_step`: one 10 Hz sample of the 64-component NPD gust by its phasors.

#![allow(clippy::expect_used, reason = "benchmark set-up: embedded data that a test parses")]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use keel_environment::WaveComponents;
use keel_environment::wave_loads::{HorizontalWaves, WaveLoads};
use keel_environment::wind::NpdGust;
use std::hint::black_box;

fn field(n: usize) -> WaveComponents {
    let mut w = WaveComponents::default();
    for k in 0..n {
        let x = k as f64 / n as f64;
        w.omega.push(0.3 + 1.0 * x);
        w.amplitude.push(0.1 + 0.05 * (7.0 * x).sin().abs());
        w.phase.push(13.0 * x);
        w.direction.push(0.5 * (5.0 * x).sin());
    }
    w
}

fn bench(c: &mut Criterion) {
    let vessel = keel_models::wamit::semisub().expect("embedded data parse");
    let mut loads = WaveLoads::new(&vessel, &field(200), 0.1).expect("valid field");
    c.bench_function("wave_loads_step", |b| b.iter(|| black_box(loads.step())));
    let mut sea = HorizontalWaves::new(&vessel, &field(200), 0.1).expect("valid field");
    c.bench_function("horizontal_waves_step", |b| b.iter(|| black_box(sea.next_sample())));
    let mut gust = NpdGust::new(12.0, 10.0, 64, 1e-3, 0.5, 1).and_then(|g| g.stepper(0.0, 0.1)).expect("valid gust");
    c.bench_function("gust_step", |b| b.iter(|| black_box(gust.next_speed())));
    let mut group = c.benchmark_group("wave_loads_step_scaling");
    for n in [50, 100, 200, 400, 800] {
        let mut loads = WaveLoads::new(&vessel, &field(n), 0.1).expect("valid field");
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| b.iter(|| black_box(loads.step())));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
