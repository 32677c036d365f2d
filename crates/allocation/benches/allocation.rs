//! Allocation benchmarks: the pseudo-inverse (goal < 50 ns) and the constrained
//! conic solve with the solver reused (goal < 50 µs median).
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_allocation::{Constrained, PseudoInverse};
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
}

criterion_group!(allocation, benches);
criterion_main!(allocation);
