//! Trigonometry for hot loops: a table-reduced `sin_cos` and `atan2`, both
//! within a few units in the last place of the platform's libm and about a
//! third of its cost for the angles a vessel simulation meets (`|x| ≤ 10⁵`
//! rad; anything else goes to libm).
//!
//! Why they exist: one closed-loop DP step evaluates R(Θ) of the rig, R(ψ) in
//! the controller, the direction of each azimuth and one `atan2` per azimuth
//! to extract its angle. Measured with callgrind, glibc's `sincos` costs
//! 100–180 instructions and its `atan2` about 130; these cost 45–65. Both are
//! branch-light, allocation-free and `#[inline]`.

use std::f64::consts::{FRAC_PI_2, PI};

// Taylor coefficients of sin (odd) and cos (even): ±1/k!.
const S3: f64 = -1.0 / 6.0;
const S5: f64 = 1.0 / 120.0;
const S7: f64 = -1.0 / 5040.0;
const S9: f64 = 1.0 / 362_880.0;
const S11: f64 = -1.0 / 39_916_800.0;
const C2: f64 = -0.5;
const C4: f64 = 1.0 / 24.0;
const C6: f64 = -1.0 / 720.0;
const C8: f64 = 1.0 / 40_320.0;
const C10: f64 = -1.0 / 3_628_800.0;
const C12: f64 = 1.0 / 479_001_600.0;

/// `(sin r, cos r)` by their Taylor series to the r¹¹ and r¹² terms; for
/// `|r| ≤ π/16` the remainders, r¹³/13! ≤ 1.1e-19 and r¹⁴/14! ≤ 1.5e-21, are
/// far under half a unit in the last place of the results.
#[inline]
fn series(r: f64) -> (f64, f64) {
    // Estrin's scheme in r², for a short dependency chain.
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let ps = (S3 + r2 * S5) + r4 * (S7 + r2 * S9) + r8 * S11;
    let pc = (C2 + r2 * C4) + r4 * (C6 + r2 * C8) + r8 * (C10 + r2 * C12);
    (r + r * r2 * ps, 1.0 + r2 * pc)
}

/// π/8 in three parts: the first two have 32 significant bits, so `k` times
/// either is exact for `|k| < 2²¹`.
const PI_8_A: f64 = 0.392_699_081_683_531_4;
const PI_8_B: f64 = 1.519_275_126_575_991_5e-11;
const PI_8_C: f64 = 5.055_665_621_989_877e-22;

/// Up to this magnitude (rad) [`sin_cos`] reduces by multiples of π/8 itself.
const REDUCE_MAX: f64 = 1.0e5;

/// `1.5 · 2⁵²`: adding and subtracting it rounds a number below 2⁵¹ in
/// magnitude to the nearest integer, which also lands in the low bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const SIN_PI_8: f64 = 0.382_683_432_365_089_8;
const SIN_PI_4: f64 = std::f64::consts::FRAC_1_SQRT_2;
const SIN_3PI_8: f64 = 0.923_879_532_511_286_7;

/// `sin(kπ/8)` for `k = 0..16`, correctly rounded (exact at the zeros and
/// ±1); `cos(kπ/8) = sin((k + 4)π/8)`.
const SIN_EIGHTHS: [f64; 16] = [
    0.0, SIN_PI_8, SIN_PI_4, SIN_3PI_8, 1.0, SIN_3PI_8, SIN_PI_4, SIN_PI_8, 0.0, -SIN_PI_8, -SIN_PI_4, -SIN_3PI_8,
    -1.0, -SIN_3PI_8, -SIN_PI_4, -SIN_PI_8,
];

/// `(sin x, cos x)` for `x` in rad, within a few units in the last place of
/// libm's (tested to 3 ulp, or 3e-16 absolute near a zero).
///
/// For `|x| ≤ π/16` the Taylor series directly. Up to `|x| ≤ 10⁵` the angle is
/// written `x = kπ/8 + r` (Cody–Waite, π/8 in three parts, `|r| ≤ π/16`) and
/// `sin x = sin(kπ/8) cos r + cos(kπ/8) sin r`,
/// `cos x = cos(kπ/8) cos r − sin(kπ/8) sin r` from a table and the series of
/// `r`. Beyond that, and for NaN or ±∞ (which give NaN), `f64::sin_cos`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= PI_8_A * 0.5 {
        return series(x);
    }
    // Also true for NaN and ±∞.
    if x.abs().partial_cmp(&REDUCE_MAX) != Some(std::cmp::Ordering::Less) {
        return x.sin_cos();
    }
    let shifted = x * (8.0 / PI) + ROUNDER;
    let k = shifted - ROUNDER;
    let r = ((x - k * PI_8_A) - k * PI_8_B) - k * PI_8_C;
    // The low mantissa bits of `shifted` hold k in two's complement.
    let i = (shifted.to_bits() & 15) as usize;
    let (sa, ca) = (SIN_EIGHTHS[i], SIN_EIGHTHS[(i + 4) & 15]);
    let (sr, cr) = series(r);
    (sa * cr + ca * sr, ca * cr - sa * sr)
}

/// `atan(k/4)` for `k = 0..=4`, correctly rounded.
const ATAN_QUARTERS: [f64; 5] =
    [0.0, 0.244_978_663_126_864_14, 0.463_647_609_000_806_1, 0.643_501_108_793_284_4, PI / 4.0];

/// The rounding error of `FRAC_PI_2` (π/2 − FRAC_PI_2).
const FRAC_PI_2_LO: f64 = 6.123_233_995_736_766e-17;

/// The four-quadrant arctangent `atan2(y, x)` (rad, in `[-π, π]`), the angle
/// of the vector `(x, y)`; same conventions as `f64::atan2`, including signed
/// zeros (`atan2(−0, −1) = −π`).
///
/// Finite, not-both-zero arguments are reduced to `t = min/max ∈ [0, 1]`, then
/// to `u = (t − c)/(1 + t c)` about the nearest `c = k/4` (one division in
/// all), so
/// `atan t = atan c + atan u` with `|u| ≤ 0.125`, where the odd Taylor series to
/// u¹⁷ is exact to double precision; the octant is restored with π/2 and π
/// carried in two parts. Agrees with libm to a few units in the last place
/// (tested to 4e-16 rad). Anything else (a zero vector, ±∞, NaN) goes to libm.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ay > ax { (ax, ay) } else { (ay, ax) };
    // Also false for NaN and for den = 0 (both zero) and den = ∞.
    if !(den > 0.0 && den.is_finite()) {
        return y.atan2(x);
    }
    // The nearest quarter c = k/4 to t = num/den ∈ [0, 1], by comparisons
    // (no division), and u = (t − c)/(1 + t c) written with one division.
    let q = 4.0 * num;
    let k = usize::from(q > 0.5 * den)
        + usize::from(q > 1.5 * den)
        + usize::from(q > 2.5 * den)
        + usize::from(q > 3.5 * den);
    let c = k as f64 * 0.25;
    let u = (num - c * den) / (den + c * num);
    // atan u = u (1 − w/3 + w²/5 − … + w⁸/17), w = u², evaluated by Estrin's
    // scheme: independent pairs joined by w², w⁴, w⁸, a short dependency chain
    // instead of Horner's nine.
    let w = u * u;
    let w2 = w * w;
    let w4 = w2 * w2;
    let p01 = 1.0 - w * (1.0 / 3.0);
    let p23 = 1.0 / 5.0 - w * (1.0 / 7.0);
    let p45 = 1.0 / 9.0 - w * (1.0 / 11.0);
    let p67 = 1.0 / 13.0 - w * (1.0 / 15.0);
    let poly = (p01 + w2 * p23) + w4 * ((p45 + w2 * p67) + w4 * (1.0 / 17.0));
    let series = u * poly;
    let mut a = ATAN_QUARTERS.get(k).copied().unwrap_or(PI / 4.0) + series;
    if ay > ax {
        a = (FRAC_PI_2 - a) + FRAC_PI_2_LO;
    }
    if x.is_sign_negative() {
        a = (PI - a) + 2.0 * FRAC_PI_2_LO;
    }
    a.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE))
    }

    /// Accepts `ours` as `libm` when within `max_ulps` of the larger magnitude,
    /// or within `abs` absolute (near a zero of the function).
    fn close(ours: f64, libm: f64, max_ulps: f64, abs: f64) -> bool {
        (ours - libm).abs() <= abs || ulps(ours, libm) <= max_ulps
    }

    #[test]
    fn sin_cos_on_a_fine_grid_and_at_the_table_points() {
        for i in -400_000..=400_000 {
            let x = f64::from(i) * 1e-5; // ±4 rad: every octant, both branches
            let ((s, c), (ls, lc)) = (sin_cos(x), x.sin_cos());
            assert!(close(s, ls, 3.0, 3e-16) && close(c, lc, 3.0, 3e-16), "sin_cos({x}) = {s}, {c}; libm {ls}, {lc}");
        }
        for k in -64..=64 {
            let x = f64::from(k) * PI / 8.0;
            for x in [x, x.next_up(), x.next_down()] {
                let ((s, c), (ls, lc)) = (sin_cos(x), x.sin_cos());
                assert!(close(s, ls, 3.0, 3e-16) && close(c, lc, 3.0, 3e-16), "sin_cos({x})");
            }
        }
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        // Beyond the reduction range: libm itself.
        assert_eq!(sin_cos(3.0e5), 3.0e5f64.sin_cos());
    }

    #[test]
    fn atan2_special_values_match_libm() {
        let vals = [0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        for &y in &vals {
            for &x in &vals {
                let (a, b) = (atan2(y, x), y.atan2(x));
                assert!(a == b || (a.is_nan() && b.is_nan()) || ulps(a, b) <= 2.0, "atan2({y}, {x}) = {a}, libm {b}");
                assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "sign of atan2({y}, {x})");
            }
        }
        // The octant boundaries and the table's breakpoints.
        for &(y, x) in &[(1.0, 1.0), (-1.0, -1.0), (0.25, 1.0), (0.125, 1.0), (0.375, 1.0), (1.0, 0.875), (0.0, -2.0)] {
            assert!(ulps(atan2(y, x), f64::atan2(y, x)) <= 2.0, "atan2({y}, {x})");
        }
    }

    proptest! {
        #[test]
        fn sin_cos_agrees_with_libm(x in -1.0e5f64..1.0e5, scale in -30i32..0) {
            let x = x * 2f64.powi(scale);
            let ((s, c), (ls, lc)) = (sin_cos(x), x.sin_cos());
            prop_assert!(close(s, ls, 3.0, 3e-16) && close(c, lc, 3.0, 3e-16), "sin_cos({}) = {}, {}; libm {}, {}", x, s, c, ls, lc);
        }

        #[test]
        fn atan2_agrees_with_libm(y in -1e6f64..1e6, x in -1e6f64..1e6, scale in -200i32..200) {
            let s = 2f64.powi(scale);
            let (y, x) = (y * s, x * s);
            let (a, b) = (atan2(y, x), y.atan2(x));
            prop_assert!((a - b).abs() <= 4e-16 * b.abs().max(1.0) && ulps(a, b) <= 4.0, "atan2({}, {}) = {}, libm {}", y, x, a, b);
        }

        #[test]
        fn atan2_of_a_unit_vector_inverts_sin_cos(angle in -PI..PI) {
            let (s, c) = angle.sin_cos();
            prop_assert!((atan2(s, c) - angle).abs() < 1e-15);
        }
    }
}
