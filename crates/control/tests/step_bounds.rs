//! Issue #21 items 8 and 9 for the autopilots: each sampled loop knows its
//! discrete stability bound and refuses a longer `h` naming `h` and the
//! bound; headings beyond `MAX_ANGLE` are refused.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use keel_control::dp::{DpGains, DpPid};
use keel_control::heading::{self, HeadingPd};
use keel_control::speed::SurgeSpeed;
use keel_math::angle::MAX_ANGLE;
use keel_math::{Entry, Reason};
use nalgebra::{Matrix3, Vector3};

/// The speed error after `n` samples of the loop on the plant `m u̇ = τ`
/// (no drag, so the feedback linearisation is exact and the plant step is
/// exact under the held thrust), with the law written out independently:
/// `τ = m (−2λ ũ − λ² z)`, then `z += h ũ`.
fn speed_error_by_hand(lambda: f64, h: f64, n: usize) -> f64 {
    let (mut u, mut z) = (1.0_f64, 0.0_f64);
    for _ in 0..n {
        let e = u;
        let a = -2.0 * lambda * e - lambda * lambda * z;
        z += h * e;
        u += h * a;
    }
    u.abs()
}

/// The case `SurgeSpeed::new(2e5, 2e3, 25, 0.1)` is refused with
/// the bound 2/λ = 0.08 s; the bound is tight: the loop written out by
/// hand decays at 0.95 of it and grows at 1.05 (control), and the library's
/// controller (accepted at 0.95) follows the hand-written loop.
#[test]
fn surge_speed_refuses_a_step_beyond_2_over_lambda() {
    let e = SurgeSpeed::new(2e5, 2e3, 25.0, 0.1).unwrap_err();
    let i = e.invalid().unwrap();
    assert_eq!((i.input, i.value, i.reason), ("h", 0.1, Reason::StepTooLong { max: 0.08 }));
    assert_eq!(
        e.to_string(),
        "h = 0.1 s is beyond the discrete stability bound of 0.08 s: the sampled loop would diverge"
    );
    let lambda = 25.0;
    let max = SurgeSpeed::max_step(lambda);
    assert!(speed_error_by_hand(lambda, 0.95 * max, 2000) < 1e-6);
    assert!(speed_error_by_hand(lambda, 1.05 * max, 2000) > 1e6);
    let h = 0.95 * max;
    let mut c = SurgeSpeed::new(1.0, 0.0, lambda, h).unwrap();
    let mut u = 1.0;
    for _ in 0..2000 {
        u += h * c.update(u, 0.0, 0.0).unwrap();
    }
    assert!(u.abs() < 1e-6, "{u}");
    assert!(SurgeSpeed::new(2e5, 2e3, 0.2, 0.1).is_ok());
}

/// The Nomoto heading loop under zero-order hold, simulated independently
/// (RK4 with 50 sub-steps per sample, rudder held): |ψ| + |r| after `n`
/// samples from ψ = 0.1 rad.
fn heading_by_simulation(t: f64, k: f64, kp: f64, kd: f64, h: f64, n: usize) -> f64 {
    let (mut psi, mut r) = (0.1_f64, 0.0_f64);
    let f = |r: f64, delta: f64| (r, (k * delta - r) / t);
    for _ in 0..n {
        let delta = -kp * psi - kd * r;
        let dt = h / 50.0;
        for _ in 0..50 {
            let (a1, b1) = f(r, delta);
            let (a2, b2) = f(r + 0.5 * dt * b1, delta);
            let (a3, b3) = f(r + 0.5 * dt * b2, delta);
            let (a4, b4) = f(r + dt * b3, delta);
            psi += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            r += dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        }
        if !(psi.abs() + r.abs()).is_finite() {
            return f64::INFINITY;
        }
    }
    psi.abs() + r.abs()
}

/// The heading loop's bound from the exact discretization agrees with a
/// simulation of the sampled loop: decay at 0.95 of it, growth at 1.05
/// (control); `HeadingPd::new` refuses beyond it naming `h` and the bound.
#[test]
fn heading_pd_refuses_a_step_beyond_its_bound() {
    for (t, k, w, z) in [(20.0, 0.1, 0.1, 0.9), (5.0, 0.5, 1.0, 0.7), (50.0, 0.02, 0.05, 1.2)] {
        let max = heading::max_step(t, k, w, z).unwrap();
        let (kp, kd) = heading::pd_gains(t, k, w, z).unwrap();
        assert!((heading::sampled_radius(t, k, kp, kd, max) - 1.0).abs() < 1e-9);
        let n = (400.0 * t.max(1.0 / w) / max) as usize + 200;
        assert!(heading_by_simulation(t, k, kp, kd, 0.95 * max, n) < 0.1, "T = {t}: decays below the bound");
        assert!(heading_by_simulation(t, k, kp, kd, 1.05 * max, n) > 1.0, "T = {t}: grows above the bound");
        assert!(HeadingPd::new(t, k, w, z, 0.95 * max).is_ok());
        let e = HeadingPd::new(t, k, w, z, 1.05 * max).unwrap_err();
        let i = e.invalid().unwrap();
        assert_eq!((i.input, i.reason), ("h", Reason::StepTooLong { max }));
    }
}

/// Issue #21 item 9 for the autopilots: a heading beyond `MAX_ANGLE` is
/// refused naming it, and the controller is unchanged; at the bound it is
/// accepted (control).
#[test]
fn huge_headings_are_refused() {
    let mut hd = HeadingPd::new(20.0, 0.1, 0.1, 0.9, 0.1).unwrap().with_integral(0.01).unwrap();
    let before = hd;
    let e = hd.update(1e20, 0.0, 0.0, 0.0).unwrap_err();
    assert_eq!(
        e.invalid().map(|i| (i.input, i.reason)),
        Some(("psi", Reason::OutOfRange { min: -MAX_ANGLE, max: MAX_ANGLE }))
    );
    assert_eq!(hd, before);
    assert!(hd.update(MAX_ANGLE, 0.0, 0.0, 0.0).is_ok());

    let m = Matrix3::from_diagonal(&Vector3::new(2e7, 3e7, 4e10));
    let gains = DpGains::pole_placement(&m, &Matrix3::zeros(), [0.05; 3], [1.0; 3])
        .unwrap()
        .with_integral_rule([0.05; 3])
        .unwrap();
    let mut pid = DpPid::new(gains, [f64::INFINITY; 3], 0.1).unwrap();
    let before = pid;
    let zero = Vector3::zeros();
    let e = pid.update(&Vector3::new(0.0, 0.0, 1e20), &zero, &zero, &zero).unwrap_err();
    assert_eq!(e.invalid().map(|i| (i.input, i.entry)), Some(("eta", Entry::Index(3))));
    assert_eq!(pid, before);
    let e = pid.update(&zero, &zero, &Vector3::new(0.0, 0.0, -1e10), &zero).unwrap_err();
    assert_eq!(e.invalid().map(|i| (i.input, i.entry)), Some(("eta_d", Entry::Index(3))));
    assert!(pid.update(&Vector3::new(0.0, 0.0, MAX_ANGLE), &zero, &zero, &zero).is_ok());
}
