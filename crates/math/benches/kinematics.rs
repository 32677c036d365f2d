//! Kinematics hot paths: the 6-DOF transformation J(η) of eq. (33) and the
//! trigonometry every rotation is built from (keel-math's `sin_cos`/`atan2`
//! next to libm's, and the lane-wise versions for a rig's four azimuths next
//! to four scalar calls, so the gain is measured, not claimed).
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use keel_math::rotation::jzyx;
use keel_math::trig::{atan2, atan2_lanes, sin_cos, sin_cos_lanes};
use nalgebra::Vector6;
use std::hint::black_box;

/// The four azimuths' angles in one lane-wise call; out of line, so its
/// machine code can be read in the bench binary (`objdump -d`).
#[inline(never)]
fn atan2_x4_lanes(fy: &[f64; 4], fx: &[f64; 4]) -> [f64; 4] {
    atan2_lanes(fy, fx)
}

/// The same four angles by four scalar calls.
#[inline(never)]
fn atan2_x4_scalar(fy: &[f64; 4], fx: &[f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| atan2(fy[i], fx[i]))
}

/// Four azimuth angles' sines and cosines in one lane-wise call.
#[inline(never)]
fn sin_cos_x4_lanes(alpha: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
    sin_cos_lanes(alpha)
}

/// The same by four scalar calls.
#[inline(never)]
fn sin_cos_x4_scalar(alpha: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
    let sc: [(f64, f64); 4] = std::array::from_fn(|i| sin_cos(alpha[i]));
    (sc.map(|p| p.0), sc.map(|p| p.1))
}

fn benches(c: &mut Criterion) {
    // A rig attitude: small roll and pitch, a general heading.
    let eta = Vector6::new(10.0, -5.0, 0.5, 0.02, -0.01, 0.7);
    c.bench_function("jzyx", |b| b.iter(|| jzyx(black_box(&eta)).unwrap()));
    // Angles spread over every octant, so no branch is favoured.
    let xs: Vec<f64> = (0..64).map(|i| -3.1 + 0.1 * f64::from(i)).collect();
    c.bench_function("sin_cos_keel_x64", |b| {
        b.iter(|| xs.iter().map(|&x| sin_cos(black_box(x))).fold(0.0, |a, (s, c)| a + s + c))
    });
    c.bench_function("sin_cos_libm_x64", |b| {
        b.iter(|| xs.iter().map(|&x| black_box(x).sin_cos()).fold(0.0, |a, (s, c)| a + s + c))
    });
    let pts: Vec<(f64, f64)> = xs.iter().map(|&x| (3.0 * x.sin(), 3.0 * x.cos())).collect();
    c.bench_function("atan2_keel_x64", |b| b.iter(|| pts.iter().map(|&(y, x)| atan2(black_box(y), x)).sum::<f64>()));
    c.bench_function("atan2_libm_x64", |b| b.iter(|| pts.iter().map(|&(y, x)| black_box(y).atan2(x)).sum::<f64>()));
    // Four azimuth thrusters' forces (Fy, Fx) in N, one in each quadrant.
    let fy = [3.4e4, 5.5e4, -9.1e4, -7.7e4];
    let fx = [1.2e5, -8.0e4, -2.0e4, 6.3e4];
    c.bench_function("atan2_x4_lanes", |b| b.iter(|| atan2_x4_lanes(black_box(&fy), black_box(&fx))));
    c.bench_function("atan2_x4_scalar", |b| b.iter(|| atan2_x4_scalar(black_box(&fy), black_box(&fx))));
    // Four azimuth angles (rad), one in each quadrant.
    let alpha = [0.3, 2.4, -2.9, -1.1];
    c.bench_function("sin_cos_x4_lanes", |b| b.iter(|| sin_cos_x4_lanes(black_box(&alpha))));
    c.bench_function("sin_cos_x4_scalar", |b| b.iter(|| sin_cos_x4_scalar(black_box(&alpha))));
}

criterion_group!(kinematics, benches);
criterion_main!(kinematics);
