//! Worst-case solve time over a random set (not a benchmark: one timing per
//! solve with `Instant`, so the maximum includes whatever the machine did
//! meanwhile; run it on a quiet machine). The constrained solve over 100 005
//! demands from 1e-3 to 1e3 × the rig's capability with every failure
//! pattern; the rate-aware solve over 10 000 samples of a random walk.
//!
//! ```text
//! cargo run --release -p keel-allocation --example worst_case
//! ```
#![allow(clippy::unwrap_used, missing_docs)]

use keel_allocation::{Constrained, PowerModel, RateAware, ThrusterLayout};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use std::time::Instant;

fn demand(rng: &mut StdRng) -> Vector3<f64> {
    let cap = Vector3::new(3.2e6, 3.2e6, 3.2e6 * 40f64.hypot(20.0));
    let dir = loop {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let n: f64 = v.norm();
        if n > 1e-3 && n <= 1.0 {
            break v / n;
        }
    };
    dir.component_mul(&cap) * 10f64.powf(rng.random_range(-3.0..3.0))
}

fn report(name: &str, mut t: Vec<f64>, worst: Vector3<f64>) {
    t.sort_by(f64::total_cmp);
    let q = |p: f64| t[((t.len() - 1) as f64 * p) as usize] * 1e6;
    println!(
        "{name}: {} solves, median {:.2} µs, 99.9 % {:.2} µs, max {:.2} µs (demand {worst:?})",
        t.len(),
        q(0.5),
        q(0.999),
        q(1.0)
    );
}

fn main() {
    let layout = ThrusterLayout::exam2018();
    let mut rng = StdRng::seed_from_u64(19);
    let mut times = Vec::new();
    let (mut worst, mut worst_t) = (Vector3::zeros(), 0.0);
    let mut max_iter = 0;
    let mut closed_form = 0;
    for pattern in 0u32..15 {
        let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
        for i in 0..4 {
            if pattern & (1 << i) != 0 {
                con.fail(i).unwrap();
            }
        }
        for _ in 0..6_667 {
            let tau = demand(&mut rng);
            let t0 = Instant::now();
            let s = con.solve(&tau).unwrap();
            let dt = t0.elapsed().as_secs_f64();
            max_iter = max_iter.max(s.iterations);
            closed_form += usize::from(s.iterations == 0);
            if dt > worst_t {
                (worst, worst_t) = (tau, dt);
            }
            times.push(dt);
        }
    }
    report("constrained", times, worst);
    println!("  most iterations {max_iter}; {closed_form} slack demands answered in closed form");

    let mut ra = RateAware::new(&layout, &[1.0; 4], 0.1).unwrap();
    ra.set_power_limit(&[PowerModel::exam2018(); 4], 15e6).unwrap();
    let mut times = Vec::new();
    let (mut worst, mut worst_t) = (Vector3::zeros(), 0.0);
    let mut tau = Vector3::zeros();
    let (mut max_iter, mut closed_form, mut stalled) = (0, 0, 0);
    for _ in 0..10_000 {
        // A random walk of the demand with occasional jumps.
        if rng.random_range(0.0..1.0) < 0.02 {
            tau = demand(&mut rng);
        } else {
            tau += Vector3::new(2e4, 2e4, 1e6).component_mul(&Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ));
        }
        let t0 = Instant::now();
        let s = ra.solve(&tau).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        max_iter = max_iter.max(s.iterations);
        closed_form += usize::from(s.iterations == 0 && s.converged);
        stalled += usize::from(!s.converged);
        if dt > worst_t {
            (worst, worst_t) = (tau, dt);
        }
        times.push(dt);
    }
    report("rate-aware", times, worst);
    println!("  most iterations {max_iter}; {closed_form} in closed form; {stalled} stalled");
}
