//! The `f64` functions Keel calls (`sin`, `sqrt`, `atan2`, `exp`, …) for
//! builds with and without `std`.
//!
//! The elementary functions of `f64` are defined in `std`, not `core`. With
//! the `std` feature (the default) [`FloatExt`] forwards to them, so numbers
//! are bit-identical to calling `f64::sin` directly — and since inherent
//! methods win over trait methods, code that writes `x.sin()` keeps calling
//! the `std` method and never goes through this trait at all. Without `std`
//! the inherent methods do not exist and `x.sin()` resolves to [`FloatExt`],
//! implemented with the `libm` crate (a port of musl's libm: correctly
//! rounded or within 1 ulp for the functions used here; `powi` is
//! `libm::pow` with an integer exponent, which may differ from `std`'s
//! `powi` in the last bit).
//!
//! A `no_std` crate brings the methods into scope with
//! `#[cfg(not(feature = "std"))] use keel_math::float::FloatExt as _;`.
//!
//! ```
//! use keel_math::float::FloatExt;
//! // Through the trait explicitly: the same bits as the inherent method with std.
//! assert_eq!(FloatExt::sqrt(2.0_f64).to_bits(), 2.0_f64.sqrt().to_bits());
//! ```

/// The elementary functions of `f64` as a trait, so a `no_std` build has
/// them (from `libm`) under the same method names as `std`'s. Each method
/// has the meaning of the `f64` method of the same name.
pub trait FloatExt: Copy {
    /// Sine (argument in radians).
    fn sin(self) -> Self;
    /// Cosine (argument in radians).
    fn cos(self) -> Self;
    /// Tangent (argument in radians).
    fn tan(self) -> Self;
    /// `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// Arcsine in `[−π/2, π/2]` (rad).
    fn asin(self) -> Self;
    /// Arccosine in `[0, π]` (rad).
    fn acos(self) -> Self;
    /// Arctangent in `[−π/2, π/2]` (rad).
    fn atan(self) -> Self;
    /// Four-quadrant arctangent of `self / x` in `[−π, π]` (rad).
    fn atan2(self, x: Self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Cube root.
    fn cbrt(self) -> Self;
    /// `√(self² + y²)` without undue overflow.
    fn hypot(self, y: Self) -> Self;
    /// `eˣ`.
    fn exp(self) -> Self;
    /// `eˣ − 1`, accurate near 0.
    fn exp_m1(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// `ln(1 + x)`, accurate near 0.
    fn ln_1p(self) -> Self;
    /// Base-2 logarithm.
    fn log2(self) -> Self;
    /// Base-10 logarithm.
    fn log10(self) -> Self;
    /// `selfⁿ` for an integer `n`.
    fn powi(self, n: i32) -> Self;
    /// `selfʸ`.
    fn powf(self, y: Self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// `1` or `−1` with the sign of `self` (NaN for NaN).
    fn signum(self) -> Self;
    /// `self`'s magnitude with `sign`'s sign.
    fn copysign(self, sign: Self) -> Self;
    /// Largest integer not above `self`.
    fn floor(self) -> Self;
    /// Smallest integer not below `self`.
    fn ceil(self) -> Self;
    /// Nearest integer, halves away from zero.
    fn round(self) -> Self;
    /// Integer part (towards zero).
    fn trunc(self) -> Self;
    /// Least non-negative remainder of `self` modulo `rhs`.
    fn rem_euclid(self, rhs: Self) -> Self;
}

/// With `std`: each method is the `std` method of the same name.
#[cfg(feature = "std")]
impl FloatExt for f64 {
    #[inline]
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    #[inline]
    fn tan(self) -> f64 {
        f64::tan(self)
    }
    #[inline]
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
    #[inline]
    fn asin(self) -> f64 {
        f64::asin(self)
    }
    #[inline]
    fn acos(self) -> f64 {
        f64::acos(self)
    }
    #[inline]
    fn atan(self) -> f64 {
        f64::atan(self)
    }
    #[inline]
    fn atan2(self, x: f64) -> f64 {
        f64::atan2(self, x)
    }
    #[inline]
    fn tanh(self) -> f64 {
        f64::tanh(self)
    }
    #[inline]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline]
    fn cbrt(self) -> f64 {
        f64::cbrt(self)
    }
    #[inline]
    fn hypot(self, y: f64) -> f64 {
        f64::hypot(self, y)
    }
    #[inline]
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    #[inline]
    fn exp_m1(self) -> f64 {
        f64::exp_m1(self)
    }
    #[inline]
    fn ln(self) -> f64 {
        f64::ln(self)
    }
    #[inline]
    fn ln_1p(self) -> f64 {
        f64::ln_1p(self)
    }
    #[inline]
    fn log2(self) -> f64 {
        f64::log2(self)
    }
    #[inline]
    fn log10(self) -> f64 {
        f64::log10(self)
    }
    #[inline]
    fn powi(self, n: i32) -> f64 {
        f64::powi(self, n)
    }
    #[inline]
    fn powf(self, y: f64) -> f64 {
        f64::powf(self, y)
    }
    #[inline]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline]
    fn signum(self) -> f64 {
        f64::signum(self)
    }
    #[inline]
    fn copysign(self, sign: f64) -> f64 {
        f64::copysign(self, sign)
    }
    #[inline]
    fn floor(self) -> f64 {
        f64::floor(self)
    }
    #[inline]
    fn ceil(self) -> f64 {
        f64::ceil(self)
    }
    #[inline]
    fn round(self) -> f64 {
        f64::round(self)
    }
    #[inline]
    fn trunc(self) -> f64 {
        f64::trunc(self)
    }
    #[inline]
    fn rem_euclid(self, rhs: f64) -> f64 {
        f64::rem_euclid(self, rhs)
    }
}

/// Without `std`: each method from `libm`.
#[cfg(not(feature = "std"))]
impl FloatExt for f64 {
    #[inline]
    fn sin(self) -> f64 {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> f64 {
        libm::cos(self)
    }
    #[inline]
    fn tan(self) -> f64 {
        libm::tan(self)
    }
    #[inline]
    fn sin_cos(self) -> (f64, f64) {
        libm::sincos(self)
    }
    #[inline]
    fn asin(self) -> f64 {
        libm::asin(self)
    }
    #[inline]
    fn acos(self) -> f64 {
        libm::acos(self)
    }
    #[inline]
    fn atan(self) -> f64 {
        libm::atan(self)
    }
    #[inline]
    fn atan2(self, x: f64) -> f64 {
        libm::atan2(self, x)
    }
    #[inline]
    fn tanh(self) -> f64 {
        libm::tanh(self)
    }
    #[inline]
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    #[inline]
    fn cbrt(self) -> f64 {
        libm::cbrt(self)
    }
    #[inline]
    fn hypot(self, y: f64) -> f64 {
        libm::hypot(self, y)
    }
    #[inline]
    fn exp(self) -> f64 {
        libm::exp(self)
    }
    #[inline]
    fn exp_m1(self) -> f64 {
        libm::expm1(self)
    }
    #[inline]
    fn ln(self) -> f64 {
        libm::log(self)
    }
    #[inline]
    fn ln_1p(self) -> f64 {
        libm::log1p(self)
    }
    #[inline]
    fn log2(self) -> f64 {
        libm::log2(self)
    }
    #[inline]
    fn log10(self) -> f64 {
        libm::log10(self)
    }
    #[inline]
    fn powi(self, n: i32) -> f64 {
        libm::pow(self, f64::from(n))
    }
    #[inline]
    fn powf(self, y: f64) -> f64 {
        libm::pow(self, y)
    }
    #[inline]
    fn abs(self) -> f64 {
        libm::fabs(self)
    }
    #[inline]
    fn signum(self) -> f64 {
        if self.is_nan() { f64::NAN } else { libm::copysign(1.0, self) }
    }
    #[inline]
    fn copysign(self, sign: f64) -> f64 {
        libm::copysign(self, sign)
    }
    #[inline]
    fn floor(self) -> f64 {
        libm::floor(self)
    }
    #[inline]
    fn ceil(self) -> f64 {
        libm::ceil(self)
    }
    #[inline]
    fn round(self) -> f64 {
        libm::round(self)
    }
    #[inline]
    fn trunc(self) -> f64 {
        libm::trunc(self)
    }
    #[inline]
    fn rem_euclid(self, rhs: f64) -> f64 {
        let r = libm::fmod(self, rhs);
        if r < 0.0 { r + libm::fabs(rhs) } else { r }
    }
}

#[cfg(test)]
mod tests {
    use super::FloatExt;
    use proptest::prelude::*;

    /// Distance in units in the last place between two finite `f64`s.
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |x: f64| {
            let i = x.to_bits() as i64;
            if i < 0 { i64::MIN - i } else { i }
        };
        key(a).abs_diff(key(b))
    }

    proptest! {
        /// What a `no_std` build computes (`libm`) is within 1 ulp of `std`
        /// for the functions Keel's hot paths call, and `sqrt` is exact.
        #[test]
        fn libm_within_one_ulp_of_std(x in -50.0_f64..50.0, y in -50.0_f64..50.0) {
            prop_assert!(ulps(libm::sin(x), x.sin()) <= 1);
            prop_assert!(ulps(libm::cos(x), x.cos()) <= 1);
            prop_assert!(ulps(libm::atan2(y, x), y.atan2(x)) <= 1);
            prop_assert!(ulps(libm::exp(x), x.exp()) <= 1);
            prop_assert!(ulps(libm::hypot(x, y), x.hypot(y)) <= 1);
            prop_assert_eq!(libm::sqrt(x.abs()).to_bits(), x.abs().sqrt().to_bits());
            prop_assert!(ulps(libm::log(x.abs() + 1e-3), (x.abs() + 1e-3).ln()) <= 1);
        }
    }

    /// Control: the single-precision sine, a plausible wrong shim, is
    /// millions of ulp away, so the bound above can fail.
    #[test]
    fn single_precision_shim_fails_the_bound() {
        let x = 0.7_f64;
        assert!(ulps(f64::from(libm::sinf(x as f32)), x.sin()) > 1_000_000);
    }

    /// With std (how the tests run) the trait gives the inherent method's bits.
    #[test]
    fn trait_matches_inherent_bits() {
        for &x in &[0.3_f64, -1.7, 2.5e-8, 123.456, -0.0, 7.0] {
            assert_eq!(FloatExt::sin(x).to_bits(), x.sin().to_bits());
            assert_eq!(FloatExt::sqrt(x.abs()).to_bits(), x.abs().sqrt().to_bits());
            assert_eq!(FloatExt::atan2(x, 0.7).to_bits(), x.atan2(0.7).to_bits());
            assert_eq!(FloatExt::exp(x).to_bits(), x.exp().to_bits());
            assert_eq!(FloatExt::powi(x, 3).to_bits(), x.powi(3).to_bits());
            assert_eq!(FloatExt::rem_euclid(x, 2.0).to_bits(), x.rem_euclid(2.0).to_bits());
        }
    }
}
