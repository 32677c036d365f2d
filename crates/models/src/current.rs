//! Irrotational ocean current, constant in NED (eq. (38)–(40)).
//!
//! The current has a constant NED velocity `v_cⁿ` (m/s) and no angular
//! velocity. Seen from the body it is `v_cᵇ = R_n^b v_cⁿ = R(Θ)ᵀ v_cⁿ`, which
//! changes as the vessel turns: since `v̇_cⁿ = 0`, differentiating
//! `v_cⁿ = R v_cᵇ` gives `v̇_cᵇ = −S(ω_{b/n}^b) v_cᵇ` (eq. (40)). Hydrodynamic
//! damping acts on the relative velocity `ν_r = ν − [v_cᵇ; 0]` (eq. (38)).

#[cfg(not(feature = "std"))]
use keel_math::float::FloatExt as _;

use crate::error::ModelError;
use keel_math::rotation::rzyx;
use nalgebra::{Vector3, Vector6};

/// The current seen in body axes, `v_cᵇ = R(φ, θ, ψ)ᵀ v_cⁿ` (m/s), for the
/// attitude in `eta = [x, y, z, φ, θ, ψ]` (m, rad). Part of eq. (39).
pub fn body_current(eta: &Vector6<f64>, current_n: &Vector3<f64>) -> Vector3<f64> {
    rzyx(eta[3], eta[4], eta[5]).tr_mul(current_n)
}

/// The body-frame rate of the current, `v̇_cᵇ = −S(ω) v_cᵇ = −ω × v_cᵇ`
/// (m/s²), with `ω = [p, q, r]` (rad/s) the body angular velocity: eq. (40).
/// Property: it equals `d/dt (R(Θ(t))ᵀ v_cⁿ)` along any rotation with body
/// rate ω. Evaluated as the cross product `v_cᵇ × ω` (six products), which
/// is `−S(ω) v_cᵇ` without forming `S(ω)`.
#[inline]
pub fn body_current_rate(omega: &Vector3<f64>, current_b: &Vector3<f64>) -> Vector3<f64> {
    current_b.cross(omega)
}

/// The relative velocity `ν_r = [vᵇ − v_cᵇ; ω]` of eq. (38): the current is
/// irrotational, so only the linear part changes. Units m/s and rad/s.
#[inline]
pub fn relative_velocity(nu: &Vector6<f64>, current_b: &Vector3<f64>) -> Vector6<f64> {
    let mut nu_r = *nu;
    nu_r[0] -= current_b[0];
    nu_r[1] -= current_b[1];
    nu_r[2] -= current_b[2];
    nu_r
}

/// An irrotational ocean current with constant NED velocity (m/s).
///
/// ```
/// use keel_models::current::Current;
/// use nalgebra::{Vector3, Vector6};
///
/// // 0.5 m/s towards east; the vessel heads east (ψ = 90°), so the current is
/// // straight from astern in body axes.
/// let c = Current::from_speed_direction(0.5, std::f64::consts::FRAC_PI_2)?;
/// let eta = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
/// assert!((c.body(&eta) - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-12);
/// # Ok::<(), keel_models::ModelError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Current {
    velocity_n: Vector3<f64>,
}

impl Current {
    /// A current with NED velocity `v_cⁿ` (m/s). A vertical component is
    /// allowed but unusual.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] ([`keel_math::Reason::NotFinite`]) naming `v_c^n(i)`.
    pub fn new(velocity_n: Vector3<f64>) -> Result<Self, ModelError> {
        keel_math::validate::ensure_finite_slice(velocity_n.as_slice(), "v_c^n")?;
        Ok(Self { velocity_n })
    }

    /// A horizontal current of `speed` (m/s) flowing *towards* the direction
    /// `beta` (rad, from north, clockwise positive): `v_cⁿ = V_c [cos β, sin β, 0]`.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming `V_c` for a negative or non-finite
    /// speed, or `beta_c` for a non-finite direction.
    pub fn from_speed_direction(speed: f64, beta: f64) -> Result<Self, ModelError> {
        keel_math::InvalidInput::check_non_negative("V_c", keel_math::Entry::Whole, speed)?;
        keel_math::InvalidInput::check_finite("beta_c", keel_math::Entry::Whole, beta)?;
        Ok(Self { velocity_n: Vector3::new(speed * beta.cos(), speed * beta.sin(), 0.0) })
    }

    /// Still water.
    pub fn none() -> Self {
        Self { velocity_n: Vector3::zeros() }
    }

    /// The constant NED velocity `v_cⁿ` (m/s).
    pub fn velocity_n(&self) -> Vector3<f64> {
        self.velocity_n
    }

    /// `v_cᵇ = R_n^b v_cⁿ` (m/s) at the attitude in `eta` (eq. (39)); see
    /// [`body_current`].
    pub fn body(&self, eta: &Vector6<f64>) -> Vector3<f64> {
        body_current(eta, &self.velocity_n)
    }

    /// `v̇_cᵇ = −S(ω) v_cᵇ` (m/s²) at the attitude in `eta` and body rate in
    /// `nu = [u, v, w, p, q, r]` (eq. (40)); see [`body_current_rate`].
    pub fn body_rate(&self, eta: &Vector6<f64>, nu: &Vector6<f64>) -> Vector3<f64> {
        body_current_rate(&nu.fixed_rows::<3>(3).into_owned(), &self.body(eta))
    }

    /// `ν_r = ν − [v_cᵇ; 0]` (eq. (38)); see [`relative_velocity`].
    pub fn relative_velocity(&self, eta: &Vector6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
        relative_velocity(nu, &self.body(eta))
    }
}

impl Default for Current {
    fn default() -> Self {
        Self::none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use keel_math::rotation::tzyx;
    use proptest::prelude::*;

    proptest! {
        /// eq. (40) against central differences of R(Θ(t))ᵀ v_cⁿ along a
        /// rotation with constant body rate ω (Θ̇ = T(Θ) ω).
        #[test]
        fn body_rate_is_the_derivative(phi in -0.6f64..0.6, theta in -0.6f64..0.6, psi in -4.0f64..4.0,
                                       p in -0.3f64..0.3, q in -0.3f64..0.3, r in -0.3f64..0.3,
                                       cn in -2.0f64..2.0, ce in -2.0f64..2.0, cd in -0.5f64..0.5) {
            let c = Current::new(Vector3::new(cn, ce, cd)).unwrap();
            let w = Vector3::new(p, q, r);
            let th = Vector3::new(phi, theta, psi);
            let rate = tzyx(phi, theta).unwrap() * w;
            let h = 1e-5;
            let at = |th: Vector3<f64>| c.body(&Vector6::new(0.0, 0.0, 0.0, th[0], th[1], th[2]));
            let fd = (at(th + rate * h) - at(th - rate * h)) / (2.0 * h);
            let eta = Vector6::new(0.0, 0.0, 0.0, phi, theta, psi);
            let nu = Vector6::new(0.0, 0.0, 0.0, p, q, r);
            assert_relative_eq!(c.body_rate(&eta, &nu), fd, epsilon = 1e-8);
            // The cross-product form is eq. (40)'s −S(ω) v_cᵇ.
            let vb = c.body(&eta);
            assert_relative_eq!(body_current_rate(&w, &vb), -keel_math::skew::skew(&w) * vb, epsilon = 1e-15);
            // The wrong sign is a different vector whenever ω × v_cᵇ is not tiny.
            if (w.cross(&c.body(&eta))).norm() > 1e-3 {
                prop_assert!((-c.body_rate(&eta, &nu) - fd).norm() > 1e-4);
            }
        }
    }

    #[test]
    fn relative_velocity_changes_linear_part_only() {
        let c = Current::from_speed_direction(1.0, 0.0).unwrap();
        let nu = Vector6::new(2.0, 0.5, 0.1, 0.01, 0.02, 0.03);
        let nu_r = c.relative_velocity(&Vector6::zeros(), &nu);
        assert_relative_eq!(nu_r, Vector6::new(1.0, 0.5, 0.1, 0.01, 0.02, 0.03), epsilon = 1e-15);
        // Heading north-east at 45°: the northward current splits into surge and port-side sway.
        let eta = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_4);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert_relative_eq!(c.body(&eta), Vector3::new(h, -h, 0.0), epsilon = 1e-15);
    }

    #[test]
    fn refuses_bad_input() {
        use keel_math::{Entry, Reason};
        let e = Current::new(Vector3::new(0.0, f64::NAN, 0.0)).unwrap_err();
        assert_eq!(
            e.invalid().map(|i| (i.input, i.entry, i.reason)),
            Some(("v_c^n", Entry::Index(2), Reason::NotFinite))
        );
        assert_eq!(e.to_string(), "v_c^n(2) = NaN is not finite");
        let e = Current::from_speed_direction(-1.0, 0.0).unwrap_err();
        assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some(("V_c", Reason::Negative)));
        let e = Current::from_speed_direction(1.0, f64::INFINITY).unwrap_err();
        assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some(("beta_c", Reason::NotFinite)));
    }
}
