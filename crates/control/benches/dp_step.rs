//! One DP closed-loop sample: the PID law (eq. (44), anti-windup) plus one
//! forward-Euler step of the 3-DOF rig model with a precomputed M3⁻¹ (the full
//! 6-DOF loop through the thrusters is `dp_closed_loop_step` in keel-sim).
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_control::dp::{DpGains, DpPid};
use keel_math::rotation::yaw3;
use nalgebra::{Matrix3, Vector3};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let m = Matrix3::new(0.0044, 0.0, 0.0, 0.0, 0.0069, -0.0014, 0.0, -0.0014, 6.9241) * 1e10;
    let d = Matrix3::new(0.0004, 0.0, 0.0, 0.0, 0.0003, -0.0002, 0.0, -0.0002, 0.8656) * 1e9;
    let w = [0.05; 3];
    let g = DpGains::pole_placement(&m, &d, w, [1.0; 3]).unwrap().with_integral_rule(w).unwrap();
    let m_inv = m.try_inverse().unwrap();
    let h = 0.1;
    c.bench_function("dp_gains_tau", |b| {
        let (eta, nu, eta_d) = (Vector3::new(1.0, -2.0, 0.3), Vector3::new(0.1, 0.0, 0.001), Vector3::zeros());
        b.iter(|| black_box(g.tau(black_box(&eta), black_box(&nu), black_box(&eta_d))))
    });
    c.bench_function("dp_pid_3dof_step", |b| {
        let mut pid = DpPid::new(g, [3e5, 3e5, 3e8], h).unwrap();
        let (mut eta, mut nu) = (Vector3::new(5.0, -5.0, 0.2), Vector3::zeros());
        let zero = Vector3::zeros();
        b.iter(|| {
            let tau = pid.update(&eta, &nu, &zero, &zero).unwrap();
            let nu_dot = m_inv * (tau - d * nu);
            eta += yaw3(eta[2]) * nu * h;
            nu += nu_dot * h;
            black_box(&eta);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
