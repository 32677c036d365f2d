//! Angle wrapping and saturation.

use std::f64::consts::PI;

/// Smallest signed angle: maps any angle `x` (rad) to the equivalent angle in
/// `[-π, π)`.
///
/// `ssa(x) = ((x + π) mod 2π) − π`, with the modulo taken as the Euclidean
/// remainder. Properties: `ssa(ssa(x)) = ssa(x)`, and `x − ssa(x)` is a whole
/// multiple of 2π. Use it on every angle difference (heading errors, course
/// commands) so a crossing of ±π never causes a jump of 2π.
///
/// A non-finite input is returned unchanged (NaN stays NaN).
#[doc(alias = "smallest_signed_angle")]
#[inline]
pub fn ssa(x: f64) -> f64 {
    // Fast path: most arguments (differences of two wrapped angles, small
    // increments) are already in range, and a comparison is far cheaper than
    // the remainder below.
    if (-PI..PI).contains(&x) {
        return x;
    }
    if !x.is_finite() {
        return x;
    }
    let y = (x + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return exactly 2π through rounding; keep the half-open range.
    if y >= PI { y - 2.0 * PI } else { y }
}

/// Saturation: clamps `x` to `[-limit, limit]`. A negative `limit` is taken by
/// its magnitude; NaN stays NaN.
#[inline]
pub fn sat(x: f64, limit: f64) -> f64 {
    let l = limit.abs();
    if x > l {
        l
    } else if x < -l {
        -l
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn ssa_range_and_idempotence(x in -1.0e4f64..1.0e4) {
            let y = ssa(x);
            prop_assert!((-PI..PI).contains(&y));
            prop_assert!((ssa(y) - y).abs() < 1e-12);
            let turns = (x - y) / (2.0 * PI);
            prop_assert!((turns - turns.round()).abs() < 1e-9);
        }

        #[test]
        fn ssa_is_the_identity_in_range_and_continuous_across_pi(x in -PI..PI, k in -50i32..50) {
            prop_assert_eq!(ssa(x), x);
            // The same angle shifted by whole turns comes back to within rounding.
            let shifted = x + f64::from(k) * 2.0 * PI;
            let back = ssa(shifted);
            let d = (back - x).abs();
            prop_assert!(d < 1e-12 || (2.0 * PI - d) < 1e-12, "{x} + {k} turns -> {back}");
        }

        #[test]
        fn sat_bounds(x in -1.0e6f64..1.0e6, l in 0.0f64..1.0e3) {
            let y = sat(x, l);
            prop_assert!(y.abs() <= l);
            if x.abs() <= l { prop_assert_eq!(y, x); }
        }
    }

    #[test]
    fn ssa_edges() {
        assert_eq!(ssa(PI), -PI);
        assert!((ssa(-PI) + PI).abs() < 1e-15);
        assert!((ssa(0.1 + 2.0 * PI) - 0.1).abs() < 1e-12);
        assert!(ssa(f64::NAN).is_nan());
    }
}
