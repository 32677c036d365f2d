//! Allocation benchmarks: the pseudo-inverse (goal < 50 ns), the constrained
//! solve (`alloc_constrained`, goal ≤ 50 µs: a feasible and a saturating
//! demand alternately), the constrained solve of slack demands, which takes
//! the closed-form fast path (`alloc_constrained_slack`), and the rate-aware solve with
//! forbidden sectors and a power limit (`alloc_rate_aware`, goal ≤ 20 µs
//! median). The latest medians are in `docs/performance.md`.
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_allocation::{Constrained, PseudoInverse};
use keel_models::thruster::ThrusterLayout;
use nalgebra::Vector3;
use std::hint::black_box;

#[path = "../examples/shared/bench_cases.rs"]
mod bench_cases;
use bench_cases::{DEMANDS, SLACK};

fn benches(c: &mut Criterion) {
    let layout = ThrusterLayout::exam2018();
    let pinv = PseudoInverse::unweighted(&layout).unwrap();
    let tau = Vector3::new(-3.0e5, 1.2e5, 2.0e7);
    c.bench_function("alloc_pseudo_inverse", |b| b.iter(|| pinv.allocate(black_box(&tau)).unwrap()));

    let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
    // Alternate a feasible and a saturating demand so no solve is a repeat.
    let demands = DEMANDS;
    let mut k = 0;
    c.bench_function("alloc_constrained", |b| {
        b.iter(|| {
            k ^= 1;
            con.solve(black_box(&demands[k])).unwrap()
        })
    });

    // Two slack demands alternately: met with every thruster inside its
    // limit, so the closed-form optimum is returned without iterating.
    let slack = SLACK;
    let mut k = 0;
    c.bench_function("alloc_constrained_slack", |b| {
        b.iter(|| {
            k ^= 1;
            con.solve(black_box(&slack[k])).unwrap()
        })
    });

    // The rate-aware solve in a loop at 10 Hz: the state follows the
    // commands, the demand alternates as above; one forbidden sector per
    // azimuth and 15 MW available.
    let mut ra = bench_cases::rate_aware(&layout);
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
