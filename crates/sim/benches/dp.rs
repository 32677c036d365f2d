//! Hot paths of the DP loop: one full closed-loop step through the thrusters
//! and one RK4 step of the 6-DOF rig.
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_math::integrate::rk4_step;
use keel_models::rig::Rig;
use keel_sim::dp::{AllocatorKind, Integrator, ThrusterConfig};
use nalgebra::{SVector, Vector3, Vector6};
use std::hint::black_box;

/// PD (keel-control) + pseudo-inverse allocation + extraction of n_i, α_i +
/// thruster actuators (lag, rate limits) + Σ [F; r × F] + 6-DOF rig forward
/// Euler at h = 0.02 s: `ThrusterDp::step` without the reference model.
fn dp_closed_loop_step(c: &mut Criterion) {
    let cfg = ThrusterConfig {
        allocator: AllocatorKind::PseudoInverse,
        integrator: Integrator::Euler,
        integral: false,
        reference: false,
        h: 0.02,
        // A heading well away from 0 so the heading's sin/cos take the general
        // (libm) path, as they do for most headings a DP vessel holds.
        setpoint: [0.0, 0.0, 0.7],
        eta0: [2.0, -1.0, 0.0, 0.0, 0.0, 0.75],
        duration: 1.0,
        ..ThrusterConfig::default()
    };
    let mut lp = cfg.build().unwrap();
    c.bench_function("dp_closed_loop_step", |b| b.iter(|| black_box(&mut lp).step().unwrap()));
}

fn rig_rk4_step(c: &mut Criterion) {
    let rig = Rig::builtin("exam2018").unwrap();
    let tau = Vector6::new(1e5, -2e5, 0.0, 2e6, 1e6, 3e6);
    let current = Vector3::new(0.4, 0.3, 0.0);
    let mut x = SVector::<f64, 12>::zeros();
    x[3] = 0.01;
    x[6] = 0.1;
    c.bench_function("rig_rk4_step", |b| {
        b.iter(|| {
            let r = black_box(&rig);
            rk4_step(
                |_, s| r.state_derivative(s, black_box(&tau), &current).unwrap_or_else(|_| SVector::zeros()),
                0.0,
                black_box(&x),
                0.1,
            )
        })
    });
}

criterion_group!(benches, dp_closed_loop_step, rig_rk4_step);
criterion_main!(benches);
