//! Repeatable cost of one solve for callgrind: runs the two bench demands
//! alternately `N` times (first argument, default 1000) with the allocator
//! the second argument names: `constrained` (default, as `alloc_constrained`),
//! `slack` (the slack demand of `alloc_constrained_slack`) or `rate` (the
//! rate-aware loop of `alloc_rate_aware`). Per-solve instructions =
//! (Ir(N) − Ir(0)) / N:
//!
//! ```text
//! valgrind --tool=callgrind target/release/examples/solve_count 0 rate
//! valgrind --tool=callgrind target/release/examples/solve_count 1000 rate
//! ```
#![allow(clippy::unwrap_used, missing_docs)]

use keel_allocation::Constrained;
use keel_models::thruster::ThrusterLayout;
use std::hint::black_box;

#[path = "shared/bench_cases.rs"]
mod bench_cases;
use bench_cases::{DEMANDS, SLACK};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let which = std::env::args().nth(2).unwrap_or_else(|| "constrained".into());
    let layout = ThrusterLayout::exam2018();
    let demands = DEMANDS;
    let mut iters = [0u32; 2];
    match which.as_str() {
        "rate" => {
            let mut ra = bench_cases::rate_aware(&layout);
            let (mut stalled, mut total, mut most) = (0, 0, 0);
            for k in 0..n {
                let s = ra.solve(black_box(&demands[k % 2])).unwrap();
                iters[k % 2] = s.iterations;
                stalled += usize::from(!s.converged);
                total += s.iterations;
                most = most.max(s.iterations);
            }
            println!(
                "{n} rate-aware solves ({stalled} stalled); iterations mean {:.1}, most {most}, last {} and {}",
                f64::from(total) / n.max(1) as f64,
                iters[0],
                iters[1]
            );
        }
        "slack" => {
            let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
            let slack = SLACK;
            for k in 0..n {
                let s = con.solve(black_box(&slack[k % 2])).unwrap();
                iters[k % 2] = s.iterations;
            }
            println!("{n} slack constrained solves; iterations {} and {}", iters[0], iters[1]);
        }
        _ => {
            let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
            let mut conic = 0;
            for k in 0..n {
                let s = con.solve(black_box(&demands[k % 2])).unwrap();
                iters[k % 2] = s.iterations;
                conic += usize::from(s.method == keel_allocation::SolveMethod::Conic);
            }
            println!(
                "{n} solves ({conic} by the conic fallback); iterations feasible {} saturating {}",
                iters[0], iters[1]
            );
        }
    }
}
