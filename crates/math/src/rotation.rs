//! Rotation matrices and the 6-DOF kinematic transformation (Euler angles, zyx
//! convention).
//!
//! All matrices map body-frame vectors to NED: `vⁿ = R vᵇ`. Angles in radians.
//! A NaN angle gives a NaN matrix (propagated, never hidden).

#[cfg(not(feature = "std"))]
use crate::float::FloatExt as _;

use crate::error::MathError;
use crate::trig::sin_cos;
use nalgebra::{Matrix2, Matrix3, Matrix6, Vector6};

/// Margin (rad) about θ = ±π/2 inside which [`tzyx`] and [`jzyx`] refuse to
/// compute: there `1/cos θ > 1000` and the Euler-angle rates lose meaning.
pub const GIMBAL_MARGIN: f64 = 1.0e-3;

/// Yaw-only rotation `R(ψ)` (3×3), body → NED, as in eq. (1):
///
/// ```text
/// R(ψ) = [cos ψ  −sin ψ  0]
///        [sin ψ   cos ψ  0]
///        [  0       0    1]
/// ```
///
/// Properties: orthonormal, det = +1, `R(ψ)ᵀ = R(−ψ)`, `Ṙ = R S(ω)` with
/// `ω = [0, 0, ψ̇]ᵀ` (eq. (26)).
#[doc(alias = "Rzyx")]
pub fn yaw3(psi: f64) -> Matrix3<f64> {
    let (s, c) = sin_cos(psi);
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Yaw-only rotation `R(ψ)` (2×2) of the horizontal plane, body → NED:
/// `[[cos ψ, −sin ψ], [sin ψ, cos ψ]]` (eq. (70), (72)).
pub fn yaw2(psi: f64) -> Matrix2<f64> {
    let (s, c) = sin_cos(psi);
    Matrix2::new(c, -s, s, c)
}

/// Rotation `R_b^n(φ, θ, ψ) = R_z(ψ) R_y(θ) R_x(φ)` (zyx Euler angles, rad),
/// body → NED; the upper-left block of `J(η)` in eq. (33).
///
/// Properties: orthonormal with det = +1; `rzyx(0, 0, ψ) = yaw3(ψ)`.
#[doc(alias = "Rzyx")]
pub fn rzyx(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    rzyx_of(sin_cos(phi), sin_cos(theta), sin_cos(psi))
}

/// [`rzyx`] from the `(sin, cos)` of φ, θ, ψ.
#[inline]
fn rzyx_of((sphi, cphi): (f64, f64), (sth, cth): (f64, f64), (spsi, cpsi): (f64, f64)) -> Matrix3<f64> {
    Matrix3::new(
        cpsi * cth,
        -spsi * cphi + cpsi * sth * sphi,
        spsi * sphi + cpsi * cphi * sth,
        spsi * cth,
        cpsi * cphi + sphi * sth * spsi,
        -cpsi * sphi + sth * spsi * cphi,
        -sth,
        cth * sphi,
        cth * cphi,
    )
}

/// Euler-angle attitude transformation `T(φ, θ)`: `Θ̇ = T ω_{b/n}^b`, the
/// lower-right block of `J(η)` in eq. (33).
///
/// ```text
/// T = [1  sin φ tan θ   cos φ tan θ]
///     [0  cos φ         −sin φ     ]
///     [0  sin φ / cos θ  cos φ / cos θ]
/// ```
///
/// # Errors
/// [`MathError::GimbalLock`] when `|θ| > π/2 − GIMBAL_MARGIN` (singular);
/// [`MathError::Invalid`] ([`crate::Reason::NotFinite`]) for a NaN or
/// infinite angle, named `phi`, `theta` or `psi`.
#[doc(alias = "Tzyx")]
pub fn tzyx(phi: f64, theta: f64) -> Result<Matrix3<f64>, MathError> {
    ensure_finite_angles(&[("phi", phi), ("theta", theta)])?;
    tzyx_of(sin_cos(phi), sin_cos(theta), theta)
}

/// The angles that must be finite, in order, or the first that is not.
#[inline]
fn ensure_finite_angles(angles: &[(&'static str, f64)]) -> Result<(), MathError> {
    for &(what, value) in angles {
        crate::InvalidInput::check_finite(what, crate::Entry::Whole, value)?;
    }
    Ok(())
}

/// [`tzyx`] from the `(sin, cos)` of φ and θ (`theta` for the error):
/// `tan θ = sin θ / cos θ`, after the gimbal-lock check on `cos θ`.
#[inline]
fn tzyx_of((sphi, cphi): (f64, f64), (sth, cth): (f64, f64), theta: f64) -> Result<Matrix3<f64>, MathError> {
    // cos(π/2 − margin) = sin(margin): this also catches θ = ±π/2 + 2kπ.
    if cth.abs() < GIMBAL_MARGIN.sin() {
        return Err(MathError::GimbalLock { theta, margin: GIMBAL_MARGIN });
    }
    let (tth, inv_cth) = (sth / cth, 1.0 / cth);
    Ok(Matrix3::new(1.0, sphi * tth, cphi * tth, 0.0, cphi, -sphi, 0.0, sphi * inv_cth, cphi * inv_cth))
}

/// The 6-DOF kinematic transformation `J(η) = diag(R_b^n(Θ), T(Θ))` of
/// eq. (33), `η̇ = J(η) ν`, with `η = [x, y, z, φ, θ, ψ]` (m, rad) in NED and
/// `ν = [u, v, w, p, q, r]` (m/s, rad/s) in body.
///
/// One `sin_cos` per angle serves both blocks (`tan θ = sin θ / cos θ`).
///
/// # Errors
/// As [`tzyx`]: near θ = ±90° or for a non-finite attitude (here ψ too).
#[doc(alias = "eulerang")]
pub fn jzyx(eta: &Vector6<f64>) -> Result<Matrix6<f64>, MathError> {
    ensure_finite_angles(&[("phi", eta[3]), ("theta", eta[4]), ("psi", eta[5])])?;
    // One sin/cos per angle serves both blocks.
    let (phi, theta, psi) = (sin_cos(eta[3]), sin_cos(eta[4]), sin_cos(eta[5]));
    let t = tzyx_of(phi, theta, eta[4])?;
    let r = rzyx_of(phi, theta, psi);
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&t);
    Ok(j)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skew::skew;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;
    use proptest::prelude::*;

    fn angle() -> impl Strategy<Value = f64> {
        -10.0f64..10.0
    }

    proptest! {
        #[test]
        fn tzyx_is_the_libm_formula(phi in angle(), theta in -1.5f64..1.5) {
            // T with tan θ and 1/cos θ from libm, entry by entry.
            let (s, c, t, ct) = (phi.sin(), phi.cos(), theta.tan(), theta.cos());
            let want = Matrix3::new(1.0, s * t, c * t, 0.0, c, -s, 0.0, s / ct, c / ct);
            let got = tzyx(phi, theta).unwrap();
            prop_assert!((got - want).amax() <= 1e-14 * want.amax(), "{got} vs {want}");
            let j = jzyx(&Vector6::new(1.0, 2.0, 3.0, phi, theta, 0.4)).unwrap();
            prop_assert_eq!(j.fixed_view::<3, 3>(3, 3).into_owned(), got);
            prop_assert_eq!(j.fixed_view::<3, 3>(0, 0).into_owned(), rzyx(phi, theta, 0.4));
        }

        #[test]
        fn rzyx_orthonormal_det_one(phi in angle(), theta in angle(), psi in angle()) {
            let r = rzyx(phi, theta, psi);
            assert_relative_eq!(r * r.transpose(), Matrix3::identity(), epsilon = 1e-12);
            assert_relative_eq!(r.determinant(), 1.0, epsilon = 1e-12);
        }

        #[test]
        fn yaw_transpose_is_inverse_rotation(psi in angle()) {
            assert_relative_eq!(yaw3(psi).transpose(), yaw3(-psi), epsilon = 1e-14);
            assert_relative_eq!(yaw2(psi).transpose(), yaw2(-psi), epsilon = 1e-14);
            assert_relative_eq!(yaw3(psi), rzyx(0.0, 0.0, psi), epsilon = 1e-14);
            assert_relative_eq!(yaw3(psi).fixed_view::<2, 2>(0, 0).into_owned(), yaw2(psi), epsilon = 1e-14);
        }

        /// Ṙ = R S(ω) along a body rotation with constant body rate ω, by central
        /// differences of the Euler-angle trajectory Θ̇ = T(Θ) ω.
        #[test]
        fn rdot_equals_r_skew_omega(phi in -1.0f64..1.0, theta in -1.0f64..1.0, psi in angle(),
                                    p in -0.5f64..0.5, q in -0.5f64..0.5, r in -0.5f64..0.5) {
            let w = Vector3::new(p, q, r);
            let h = 1e-6;
            let th0 = Vector3::new(phi, theta, psi);
            let rate = tzyx(phi, theta).unwrap() * w;
            let plus = th0 + rate * h;
            let minus = th0 - rate * h;
            let rdot = (rzyx(plus[0], plus[1], plus[2]) - rzyx(minus[0], minus[1], minus[2])) / (2.0 * h);
            assert_relative_eq!(rdot, rzyx(phi, theta, psi) * skew(&w), epsilon = 1e-6);
        }
    }

    #[test]
    fn tzyx_refuses_gimbal_lock() {
        use core::f64::consts::FRAC_PI_2;
        assert!(matches!(tzyx(0.1, FRAC_PI_2), Err(MathError::GimbalLock { .. })));
        assert!(matches!(tzyx(0.1, -FRAC_PI_2 + 1e-5), Err(MathError::GimbalLock { .. })));
        assert!(matches!(tzyx(0.1, FRAC_PI_2 + 2.0 * core::f64::consts::PI), Err(MathError::GimbalLock { .. })));
        assert!(tzyx(0.1, FRAC_PI_2 - 0.01).is_ok());
        let e = tzyx(f64::NAN, 0.0).unwrap_err();
        assert!(matches!(e.invalid(), Some(i) if i.input == "phi" && i.reason == crate::Reason::NotFinite), "{e:?}");
        // J also refuses a NaN heading, which would otherwise fill R with NaN.
        let e = jzyx(&Vector6::new(0.0, 0.0, 0.0, 0.1, 0.2, f64::NAN)).unwrap_err();
        assert!(matches!(e.invalid(), Some(i) if i.input == "psi" && i.reason == crate::Reason::NotFinite), "{e:?}");
        assert!(matches!(jzyx(&Vector6::new(0.0, 0.0, 0.0, 0.1, FRAC_PI_2, 0.0)), Err(MathError::GimbalLock { .. })));
    }

    #[test]
    fn j_is_block_diagonal() {
        let eta = Vector6::new(1.0, 2.0, 3.0, 0.1, -0.2, 0.3);
        let j = jzyx(&eta).unwrap();
        assert_relative_eq!(j.fixed_view::<3, 3>(0, 0).into_owned(), rzyx(0.1, -0.2, 0.3));
        assert_relative_eq!(j.fixed_view::<3, 3>(3, 3).into_owned(), tzyx(0.1, -0.2).unwrap());
        assert_eq!(j.fixed_view::<3, 3>(0, 3).norm(), 0.0);
        assert_eq!(j.fixed_view::<3, 3>(3, 0).norm(), 0.0);
    }
}
