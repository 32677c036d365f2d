//! One run of the `capability_static_rose` benchmark's job, for instruction
//! counts: a quasi-static rose at 1° steps for the intact exam rig and each
//! single-thruster failure (5 cases × 360 directions), on the benchmark's
//! loads (kept equal to `benches/capability.rs`).
//!
//! ```sh
//! cargo build --release -p keel-capability --example static_rose
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/static_rose
//! ```
//!
//! Prints the lowest limit of each case and a digest of every result, so a
//! change that alters any limit shows.

use keel_capability::shard::{Shard, compute, merge};
use keel_capability::{Capability, CoefficientLoads, CoefficientTable, EnvironmentCurve, FailureCase, Margins};
use keel_models::thruster::ThrusterLayout;
use nalgebra::Vector3;
use std::hash::{DefaultHasher, Hash, Hasher};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let shape = |scale: f64, arm: f64| {
        CoefficientTable::sampled(72, move |b: f64| {
            Vector3::new(-b.cos(), -1.4 * b.sin(), -arm * (2.0 * b).sin()) * scale
        })
    };
    let loads = CoefficientLoads {
        wind: shape(2.5e3, 5.0)?,
        current: shape(6.0e5, 3.0)?,
        drift: shape(1.2e4, 4.0)?,
        external: Vector3::zeros(),
    };
    let layout = ThrusterLayout::exam2018();
    let cap = Capability::new(&layout, &[1.0; 4], &Margins::default(), loads, EnvironmentCurve::st0111_level1())?;
    let mut cases = vec![FailureCase::intact()];
    cases.extend((0..layout.len()).map(FailureCase::single));
    let dirs: Vec<f64> = (0..360).map(f64::from).collect();
    let results = merge(&[compute(&cap, &cases, &dirs, Shard::WHOLE)?])?;
    let mut digest = DefaultHasher::new();
    for r in &results {
        let low = r.directions.iter().map(|d| d.wind_mps).fold(f64::INFINITY, f64::min);
        println!("{:<12} lowest limit {low:.6} m/s", r.case);
        for d in &r.directions {
            (d.wind_mps.to_bits(), d.beaufort, &d.limiting, d.held_to_end).hash(&mut digest);
        }
    }
    println!("digest of every limit, Beaufort number and limiting set: {:016x}", digest.finish());
    Ok(())
}
