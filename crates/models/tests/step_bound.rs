//! Issue #21 items 8 and 9 for the rig model: the fixed-step stability bound
//! of its integration, and the one policy for huge angles.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use keel_math::integrate::{Method, try_step};
use keel_math::{Entry, Reason};
use keel_models::rig::Rig;
use nalgebra::{SVector, Vector3, Vector6};

fn rig() -> Rig {
    Rig::builtin("exam2018").unwrap()
}

/// Free decay of a small heave/roll/pitch displacement over `duration` s
/// with a fixed step `h`: |state| at the end over |state| at the start
/// (infinite if the run leaves the model's domain).
fn growth(rig: &Rig, method: Method, h: f64, duration: f64) -> f64 {
    let mut x = SVector::<f64, 12>::zeros();
    x[2] = 1e-3; // heave (m)
    x[3] = 1e-5; // roll (rad)
    x[4] = 1e-5; // pitch (rad)
    let x0 = x.norm();
    let (tau, c) = (Vector6::zeros(), Vector3::zeros());
    let n = (duration / h).ceil() as usize;
    for _ in 0..n {
        match try_step(method, |_, s| rig.state_derivative(s, &tau, &c), 0.0, &x, h) {
            Ok(next) if next.norm() < 1e3 => x = next,
            _ => return f64::INFINITY,
        }
    }
    x.norm() / x0
}

/// The bound is where simulation changes character: a free-decay run just
/// below it does not grow, one just above does (both methods). The bound
/// comes from the eigenvalues of the linearization and the stability
/// function, independently of the simulation.
#[test]
fn the_step_bound_separates_decay_from_growth() {
    let rig = rig();
    for method in [Method::Rk4, Method::Euler] {
        let max = rig.max_step(method);
        assert!(max.is_finite() && max > 0.0, "{method:?}: {max}");
        let below = growth(&rig, method, 0.9 * max, 3000.0 * max);
        let above = growth(&rig, method, 1.1 * max, 3000.0 * max);
        assert!(below < 2.0, "{method:?} at 0.9 h_max = {}: grew by {below}", 0.9 * max);
        assert!(above > 10.0, "{method:?} at 1.1 h_max = {}: grew only by {above}", 1.1 * max);
    }
    assert!(rig.max_step(Method::Rk4) > rig.max_step(Method::Euler));
}

/// `check_step` refuses `h` at or beyond the bound naming `h` and carrying
/// the bound, and accepts a step below it (control).
#[test]
fn check_step_names_h_and_the_bound() {
    let rig = rig();
    let max = rig.max_step(Method::Rk4);
    assert_eq!(rig.check_step(Method::Rk4, 0.1).unwrap(), 0.1);
    let e = rig.check_step(Method::Rk4, 10.0 * max).unwrap_err();
    let i = e.invalid().unwrap();
    assert_eq!((i.input, i.value, i.reason), ("h", 10.0 * max, Reason::StepTooLong { max }));
    assert!(e.to_string().contains("discrete stability bound"), "{e}");
    assert_eq!(rig.check_step(Method::Rk4, -1.0).unwrap_err().invalid().unwrap().reason, Reason::NotPositive);
}

/// Issue #21 item 9: a yaw or roll beyond `MAX_ANGLE` is refused naming the
/// entry; at the bound the derivative equals the one at the wrapped angle
/// to the rounding of the angle itself (control: the policy accepts it).
#[test]
fn huge_angles_are_refused() {
    let rig = rig();
    let (nu, tau, c) = (Vector6::new(0.5, 0.1, 0.0, 0.0, 0.0, 0.01), Vector6::zeros(), Vector3::new(0.3, 0.2, 0.0));
    let eta = |psi: f64| Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, psi);
    let e = rig.derivative(&eta(1e20), &nu, &tau, &c).unwrap_err();
    let i = e.invalid().unwrap();
    assert_eq!((i.input, i.entry), ("eta", Entry::Index(6)));
    assert!(matches!(i.reason, Reason::OutOfRange { .. }));
    let mut roll = eta(0.0);
    roll[3] = -2e9;
    assert_eq!(rig.derivative(&roll, &nu, &tau, &c).unwrap_err().invalid().unwrap().entry, Entry::Index(4));
    let psi = 1e9;
    let a = rig.derivative(&eta(psi), &nu, &tau, &c).unwrap();
    let b = rig.derivative(&eta(keel_math::ssa(psi)), &nu, &tau, &c).unwrap();
    assert!((a.0 - b.0).norm() <= 1e-6 * b.0.norm().max(1.0), "{} vs {}", a.0, b.0);
    assert!((a.1 - b.1).norm() <= 1e-6 * b.1.norm().max(1.0), "{} vs {}", a.1, b.1);
}
