//! Reliability of keel-math's public entry points: the Euler-angle
//! transformations refuse gimbal lock and non-finite angles with a typed error
//! naming the angle, and are finite everywhere else.

// Set-up values that are valid by construction are unwrapped.
#![allow(clippy::unwrap_used)]

use keel_math::rotation::{GIMBAL_MARGIN, jzyx, tzyx};
use keel_math::{Entry, MathError, Reason};
use keel_tests::{Wrong, bad, names};
use nalgebra::Vector6;
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Tzyx and J(η) within the gimbal margin of θ = ±π/2 are refused as
    /// `GimbalLock`, carrying the θ that was passed.
    #[test]
    fn tzyx_refused_near_gimbal_lock(phi in -PI..PI, d in -0.999f64..0.999, sign in prop::bool::ANY) {
        let theta = if sign { FRAC_PI_2 } else { -FRAC_PI_2 } + d * GIMBAL_MARGIN;
        let locked = |r: Result<_, MathError>| matches!(r, Err(MathError::GimbalLock { theta: t, margin }) if t == theta && margin == GIMBAL_MARGIN);
        prop_assert!(locked(tzyx(phi, theta).map(|_| ())), "Tzyx: theta {} accepted", theta);
        let eta = Vector6::new(0.0, 0.0, 0.0, phi, theta, 0.3);
        prop_assert!(locked(jzyx(&eta).map(|_| ())), "J: theta {} accepted", theta);
    }

    /// Outside the margin Tzyx is finite and invertible; a non-finite angle is
    /// refused naming that angle, for Tzyx and for every angle of J(η).
    #[test]
    fn tzyx_is_finite_away_from_gimbal_lock(phi in -PI..PI, theta in -1.0f64..1.0, v in bad()) {
        let t = tzyx(phi, theta * (FRAC_PI_2 - 1.01 * GIMBAL_MARGIN)).unwrap();
        prop_assert!(t.iter().all(|x| x.is_finite()));
        prop_assert!(t.try_inverse().is_some());
        let mut wrong = Wrong::default();
        let cases: [(&str, Result<_, MathError>, &str); 5] = [
            ("Tzyx phi", tzyx(v, 0.1).map(|_| ()), "phi"),
            ("Tzyx theta", tzyx(0.1, v).map(|_| ()), "theta"),
            ("J phi", jzyx(&Vector6::new(0.0, 0.0, 0.0, v, 0.1, 0.2)).map(|_| ()), "phi"),
            ("J theta", jzyx(&Vector6::new(0.0, 0.0, 0.0, 0.1, v, 0.2)).map(|_| ()), "theta"),
            ("J psi", jzyx(&Vector6::new(0.0, 0.0, 0.0, 0.1, 0.2, v)).map(|_| ()), "psi"),
        ];
        for (case, res, input) in cases {
            match res {
                Ok(()) => wrong.expect(case, false, || format!("{v} accepted")),
                Err(e) => wrong.check(case, names(e.invalid(), input, Entry::Whole, &Reason::NotFinite)),
            }
        }
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }
}
