//! Allocation benchmarks: the pseudo-inverse (goal < 50 ns), the constrained
//! solve (`alloc_constrained`, goal ≤ 50 µs: a feasible and a saturating
//! demand alternately), the constrained solve of slack demands, which takes
//! the closed-form fast path (`alloc_constrained_slack`), and the rate-aware solve with
//! forbidden sectors and a power limit (`alloc_rate_aware`, goal ≤ 20 µs
//! median). The latest medians are in `docs/performance.md`.
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_allocation::{Constrained, ForbiddenSector, PowerModel, PseudoInverse, RateAware};
use keel_models::thruster::ThrusterLayout;
use nalgebra::Vector3;
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let layout = ThrusterLayout::exam2018();
    let pinv = PseudoInverse::unweighted(&layout).unwrap();
    let tau = Vector3::new(-3.0e5, 1.2e5, 2.0e7);
    c.bench_function("alloc_pseudo_inverse", |b| b.iter(|| pinv.allocate(black_box(&tau)).unwrap()));

    let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
    // Alternate a feasible and a saturating demand so no solve is a repeat.
    let demands = [Vector3::new(-3.0e5, 1.2e5, 2.0e7), Vector3::new(2.5e6, 1.5e6, 6.0e7)];
    let mut k = 0;
    c.bench_function("alloc_constrained", |b| {
        b.iter(|| {
            k ^= 1;
            con.solve(black_box(&demands[k])).unwrap()
        })
    });

    // Two slack demands alternately: met with every thruster inside its
    // limit, so the closed-form optimum is returned without iterating.
    let slack = [Vector3::new(-3.0e5, 1.2e5, 2.0e7), Vector3::new(2.0e5, -1.0e5, -1.0e7)];
    let mut k = 0;
    c.bench_function("alloc_constrained_slack", |b| {
        b.iter(|| {
            k ^= 1;
            con.solve(black_box(&slack[k])).unwrap()
        })
    });

    // The rate-aware solve in a loop at 10 Hz: the state follows the
    // commands, the demand alternates as above; two forbidden sectors per
    // azimuth and 15 MW available.
    let mut ra = RateAware::new(&layout, &[1.0; 4], 0.1).unwrap();
    for i in 0..4 {
        let a = 90.0 * i as f64;
        let s = [ForbiddenSector::from_degrees(a + 30.0, a + 60.0).unwrap()];
        ra.set_forbidden_sectors(i, &s).unwrap();
    }
    ra.set_power_limit(&[PowerModel::exam2018(); 4], 15e6).unwrap();
    ra.set_state(&[(1.0, 0.0); 4]).unwrap();
    let mut k = 0;
    c.bench_function("alloc_rate_aware", |b| {
        b.iter(|| {
            k ^= 1;
            ra.solve(black_box(&demands[k])).unwrap()
        })
    });
}

criterion_group!(allocation, benches);
criterion_main!(allocation);
