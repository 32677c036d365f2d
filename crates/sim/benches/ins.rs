//! Monte Carlo throughput of the `ins` scenario: one whole seeded run (60 s at
//! 100 Hz IMU, 1 Hz GNSS: truth, sensors, INS/GNSS filter, heading observer,
//! recording) per iteration; runs per second = 10⁹ / (ns per run).
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_sim::ins::InsScenario;
use std::hint::black_box;

fn ins_monte_carlo_run(c: &mut Criterion) {
    let base = InsScenario { duration: 60.0, ..InsScenario::default() };
    let mut seed = 0;
    let mut g = c.benchmark_group("ins_monte_carlo");
    g.sample_size(10);
    g.bench_function("run_60s", |b| {
        b.iter(|| {
            seed += 1;
            black_box(InsScenario { seed, ..base.clone() }.run().unwrap().epochs.len())
        })
    });
    g.finish();
}

criterion_group!(benches, ins_monte_carlo_run);
criterion_main!(benches);
