//! The allocation benchmarks' cases, defined once: `benches/allocation.rs`
//! times them and `examples/solve_count.rs` counts their instructions, so the
//! two measure the same problems. Included by path (`#[path]`), not a target
//! of its own.

use keel_allocation::{ForbiddenSector, PowerModel, RateAware};
use keel_models::thruster::ThrusterLayout;
use nalgebra::Vector3;

/// `alloc_constrained`'s demands (N, N, N·m), used alternately so no solve
/// repeats the last: one met inside the limits, one that saturates them.
pub const DEMANDS: [Vector3<f64>; 2] = [Vector3::new(-3.0e5, 1.2e5, 2.0e7), Vector3::new(2.5e6, 1.5e6, 6.0e7)];

/// `alloc_constrained_slack`'s demands: both met with every thruster inside
/// its limit, so the closed-form optimum is returned without iterating.
pub const SLACK: [Vector3<f64>; 2] = [Vector3::new(-3.0e5, 1.2e5, 2.0e7), Vector3::new(2.0e5, -1.0e5, -1.0e7)];

/// `alloc_rate_aware`'s allocator: the exam rig's four azimuths at 10 Hz,
/// equal weights, one forbidden sector per azimuth (30° to 60° past its
/// quarter of the circle) and 15 MW available, every thruster starting at 1 rev/s and 0 rad.
///
/// # Panics
/// Never for these constants (each setter's refusal would be a bug here).
#[allow(clippy::unwrap_used, reason = "constants that every setter accepts")]
pub fn rate_aware(layout: &ThrusterLayout) -> RateAware {
    let mut ra = RateAware::new(layout, &[1.0; 4], 0.1).unwrap();
    for i in 0..4 {
        let a = 90.0 * i as f64;
        let s = [ForbiddenSector::from_degrees(a + 30.0, a + 60.0).unwrap()];
        ra.set_forbidden_sectors(i, &s).unwrap();
    }
    ra.set_power_limit(&[PowerModel::exam2018(); 4], 15e6).unwrap();
    ra.set_state(&[(1.0, 0.0); 4]).unwrap();
    ra
}
