//! Repeatable cost of the constrained solve for callgrind: runs the two
//! `alloc_constrained` bench demands alternately `N` times (first argument,
//! default 1000). Per-solve instructions = (Ir(N) − Ir(0)) / N:
//!
//! ```text
//! valgrind --tool=callgrind target/release/examples/solve_count 0
//! valgrind --tool=callgrind target/release/examples/solve_count 1000
//! ```
#![allow(clippy::unwrap_used, missing_docs)]

use keel_allocation::Constrained;
use keel_models::thruster::ThrusterLayout;
use nalgebra::Vector3;
use std::hint::black_box;

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let layout = ThrusterLayout::exam2018();
    let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
    let demands = [Vector3::new(-3.0e5, 1.2e5, 2.0e7), Vector3::new(2.5e6, 1.5e6, 6.0e7)];
    let mut iters = [0u32; 2];
    let mut conic = 0;
    for k in 0..n {
        let s = con.solve(black_box(&demands[k % 2])).unwrap();
        iters[k % 2] = s.iterations;
        conic += usize::from(s.method == keel_allocation::SolveMethod::Conic);
    }
    println!("{n} solves ({conic} by the conic fallback); iterations feasible {} saturating {}", iters[0], iters[1]);
}
