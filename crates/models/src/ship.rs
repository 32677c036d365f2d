//! Problem 3's simplified ship: first-order Nomoto steering (eq. (59)–(60))
//! and nonlinear surge (eq. (61)), assuming `u ≫ 0` and `v = 0` so `U = u`.

#[cfg(not(feature = "std"))]
use keel_math::float::FloatExt as _;

use crate::error::ModelError;
use keel_math::validate::ensure_finite_slice;
use keel_math::{Entry, InvalidInput, Reason};
use nalgebra::Vector3;

/// First-order Nomoto model `T ṙ + r = K δ` (eq. (60)) with `ψ̇ = r` (eq. (59)):
/// yaw rate `r` (rad/s) responds to rudder angle `δ` (rad) with time constant
/// `T` (s) and gain `K` (1/s). Property: constant `δ` drives `r → K δ`
/// exponentially with time constant `T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nomoto {
    t: f64,
    k: f64,
}

impl Nomoto {
    /// A Nomoto model with time constant `t` (s) and gain `k` (1/s).
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming `T` ([`Reason::NotPositive`]) unless
    /// `t > 0` finite, or `K` ([`Reason::NotFinite`], [`Reason::Zero`]) unless
    /// `k ≠ 0` finite.
    pub fn new(t: f64, k: f64) -> Result<Self, ModelError> {
        InvalidInput::check_positive("T", Entry::Whole, t)?;
        InvalidInput::check_finite("K", Entry::Whole, k)?;
        if k == 0.0 {
            return Err(InvalidInput::scalar("K", k, Reason::Zero).into());
        }
        Ok(Self { t, k })
    }

    /// The time constant `T` (s).
    pub fn t(&self) -> f64 {
        self.t
    }

    /// The gain `K` (1/s).
    pub fn k(&self) -> f64 {
        self.k
    }

    /// `ṙ = (K δ − r) / T` (rad/s²) for yaw rate `r` (rad/s) and rudder `δ`
    /// (rad): eq. (60).
    ///
    /// A pure one-line primitive for integrator closures: a NaN or infinite
    /// input propagates into the result. [`Ship::derivative`] is the checked
    /// form.
    pub fn r_dot(&self, r: f64, delta: f64) -> f64 {
        (self.k * delta - r) / self.t
    }
}

/// Nonlinear surge model `m u̇ + d |u| u = τ` (eq. (61)): surge speed `u` (m/s)
/// under thrust `τ` (N), with mass `m` (kg, including added mass) and quadratic
/// damping `d` (kg/m). Property: constant `τ` settles at
/// `u = sign(τ) √(|τ| / d)` when `d > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surge {
    m: f64,
    d: f64,
}

impl Surge {
    /// A surge model with mass `m` (kg) and quadratic damping `d` (kg/m).
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming `m` ([`Reason::NotPositive`]) or `d`
    /// ([`Reason::Negative`]) unless `m > 0` and `d ≥ 0`, both finite.
    pub fn new(m: f64, d: f64) -> Result<Self, ModelError> {
        InvalidInput::check_positive("m", Entry::Whole, m)?;
        InvalidInput::check_non_negative("d", Entry::Whole, d)?;
        Ok(Self { m, d })
    }

    /// The mass `m` (kg).
    pub fn m(&self) -> f64 {
        self.m
    }

    /// The quadratic damping coefficient `d` (kg/m).
    pub fn d(&self) -> f64 {
        self.d
    }

    /// `u̇ = (τ − d |u| u) / m` (m/s²) for speed `u` (m/s) and thrust `τ` (N):
    /// eq. (61).
    ///
    /// A pure one-line primitive for integrator closures: a NaN or infinite
    /// input propagates into the result. [`Ship::derivative`] is the checked
    /// form.
    pub fn u_dot(&self, u: f64, tau: f64) -> f64 {
        (tau - self.d * u.abs() * u) / self.m
    }

    /// The steady speed `sign(τ) √(|τ| / d)` (m/s) under constant thrust `τ`
    /// (N), from `d |u| u = τ` (eq. (61) with `u̇ = 0`).
    ///
    /// # Errors
    /// [`ModelError::Invalid`]: `tau` not finite ([`Reason::NotFinite`]);
    /// `d` = 0 with `τ ≠ 0` ([`Reason::NotPositive`]: no steady speed exists,
    /// the speed grows without bound); `tau` so large for this `d` that the
    /// speed overflows ([`Reason::Overflow`]).
    pub fn steady_speed(&self, tau: f64) -> Result<f64, ModelError> {
        InvalidInput::check_finite("tau", Entry::Whole, tau)?;
        if tau == 0.0 {
            return Ok(0.0);
        }
        InvalidInput::check_positive("d", Entry::Whole, self.d)?;
        // √|τ| / √d rather than √(|τ|/d): no overflow for a tiny d.
        let u = tau.signum() * tau.abs().sqrt() / self.d.sqrt();
        if !u.is_finite() {
            return Err(InvalidInput::scalar("tau", tau, Reason::Overflow).into());
        }
        Ok(u)
    }
}

/// Problem 3's ship as one system: state `x = [ψ, r, u]` (rad, rad/s, m/s),
/// inputs rudder `δ` (rad) and thrust `τ` (N). Eq. (59)–(61).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ship {
    /// Steering dynamics, eq. (60).
    pub nomoto: Nomoto,
    /// Speed dynamics, eq. (61).
    pub surge: Surge,
}

impl Ship {
    /// `ẋ = [r, (Kδ − r)/T, (τ − d|u|u)/m]` for `x = [ψ, r, u]`: eq. (59)–(61).
    /// Shaped for keel-math's fallible integrator `try_step`.
    ///
    /// # Errors
    /// [`ModelError::Invalid`]: [`Reason::NotFinite`] naming the input
    /// (`x(2)`, `delta`, `tau`) if one is NaN or infinite, or
    /// [`Reason::Overflow`] naming the result (`x_dot(3)`) if finite but huge
    /// inputs make it overflow.
    pub fn derivative(&self, x: &Vector3<f64>, delta: f64, tau: f64) -> Result<Vector3<f64>, ModelError> {
        ensure_finite_slice(x.as_slice(), "x")?;
        InvalidInput::check_finite("delta", Entry::Whole, delta)?;
        InvalidInput::check_finite("tau", Entry::Whole, tau)?;
        let dx = Vector3::new(x[1], self.nomoto.r_dot(x[1], delta), self.surge.u_dot(x[2], tau));
        if let Some(i) = dx.iter().position(|v| !v.is_finite()) {
            return Err(InvalidInput::new("x_dot", Entry::Index(i + 1), dx[i], Reason::Overflow).into());
        }
        Ok(dx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use keel_math::integrate::rk4_step;

    #[test]
    fn refuses_bad_parameters() {
        // Refusals are named in `constructors_name_the_parameter`; here the
        // edges that must be accepted, and the message.
        assert!(Nomoto::new(5.0, -0.1).is_ok());
        assert!(Surge::new(1.0, 0.0).is_ok());
        let e = Nomoto::new(-5.0, 0.1).unwrap_err();
        assert_eq!(e.to_string(), "T = -5 must be finite and positive");
        assert_eq!(Nomoto::new(f64::NAN, 0.1).unwrap_err().invalid().map(|i| i.input), Some("T"));
    }

    /// Constant inputs: r(t) = Kδ(1 − e^{−t/T}) exactly, and u settles at √(τ/d).
    #[test]
    fn step_responses_match_closed_forms() {
        let ship = Ship { nomoto: Nomoto::new(20.0, 0.05).unwrap(), surge: Surge::new(1.0e6, 2.0e3).unwrap() };
        let (delta, tau) = (0.2, 1.0e5);
        let h = 0.1;
        let mut x = Vector3::new(0.0, 0.0, 1.0);
        for i in 0..600 {
            x = rk4_step(|_, s| ship.derivative(s, delta, tau).unwrap(), i as f64 * h, &x, h);
        }
        let t = 60.0;
        let r_exact = 0.05 * delta * (1.0 - (-t / 20.0_f64).exp());
        assert!((x[1] - r_exact).abs() < 1e-9, "r = {} vs {r_exact}", x[1]);
        // ψ(t) = Kδ (t − T(1 − e^{−t/T})).
        let psi_exact = 0.05 * delta * (t - 20.0 * (1.0 - (-t / 20.0_f64).exp()));
        assert!((x[0] - psi_exact).abs() < 1e-8);
        for i in 600..6000 {
            x = rk4_step(|_, s| ship.derivative(s, delta, tau).unwrap(), i as f64 * h, &x, h);
        }
        assert!((x[2] - ship.surge.steady_speed(tau).unwrap()).abs() < 1e-6, "u = {}", x[2]);
        assert!((ship.surge.steady_speed(-tau).unwrap() + (50.0_f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn checked_forms_refuse_non_finite_and_overflow() {
        let ship = Ship { nomoto: Nomoto::new(20.0, 0.05).unwrap(), surge: Surge::new(1.0e6, 2.0e3).unwrap() };
        let x = Vector3::new(0.1, 0.0, 2.0);
        let name = |r: Result<Vector3<f64>, ModelError>| match r {
            Err(ModelError::Invalid(i)) => (i.input, i.entry, i.reason),
            other => panic!("{other:?}"),
        };
        let nf = Reason::NotFinite;
        assert_eq!(name(ship.derivative(&Vector3::new(0.1, f64::NAN, 2.0), 0.0, 0.0)), ("x", Entry::Index(2), nf));
        assert_eq!(name(ship.derivative(&x, f64::INFINITY, 0.0)), ("delta", Entry::Whole, nf));
        assert_eq!(name(ship.derivative(&x, 0.0, f64::NEG_INFINITY)), ("tau", Entry::Whole, nf));
        // u = 1e300: d u² overflows although every input is finite.
        let huge = ship.derivative(&Vector3::new(0.0, 0.0, 1e300), 0.0, 0.0);
        assert_eq!(name(huge), ("x_dot", Entry::Index(3), Reason::Overflow));
        assert!(ship.derivative(&x, 0.1, 1e5).unwrap().iter().all(|v| v.is_finite()));
        let e = ship.surge.steady_speed(f64::NAN).unwrap_err();
        assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some(("tau", nf)));
        let frictionless = Surge::new(1.0, 0.0).unwrap();
        assert_eq!(frictionless.steady_speed(0.0), Ok(0.0));
        let e = frictionless.steady_speed(1.0).unwrap_err();
        assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some(("d", Reason::NotPositive)));
        // Tiny d, huge τ: √|τ|/√d stays finite where √(|τ|/d) would overflow.
        assert!(Surge::new(1.0, 1e-300).unwrap().steady_speed(1e300).unwrap().is_finite());
    }

    /// Issue #21 item 10: `Surge::new(1e308, 5e-324)?.steady_speed(1e308)`
    /// returned `Ok(inf)`; it is refused naming `tau` as an overflow.
    #[test]
    fn steady_speed_that_overflows_is_refused() {
        let e = Surge::new(1e308, 5e-324).unwrap().steady_speed(1e308).unwrap_err();
        assert_eq!(e.invalid().map(|i| (i.input, i.value, i.reason)), Some(("tau", 1e308, Reason::Overflow)));
        // Control: the same d with a thrust whose speed is representable.
        let u = Surge::new(1e308, 5e-324).unwrap().steady_speed(1e-10).unwrap();
        assert!(u.is_finite() && u > 0.0);
    }

    #[test]
    fn constructors_name_the_parameter() {
        let of = |r: Result<Nomoto, ModelError>| r.unwrap_err().invalid().map(|i| (i.input, i.reason));
        assert_eq!(of(Nomoto::new(0.0, 0.1)), Some(("T", Reason::NotPositive)));
        assert_eq!(of(Nomoto::new(20.0, 0.0)), Some(("K", Reason::Zero)));
        assert_eq!(of(Nomoto::new(20.0, f64::NAN)), Some(("K", Reason::NotFinite)));
        let of = |r: Result<Surge, ModelError>| r.unwrap_err().invalid().map(|i| (i.input, i.reason));
        assert_eq!(of(Surge::new(-1.0, 1.0)), Some(("m", Reason::NotPositive)));
        assert_eq!(of(Surge::new(1.0, -1.0)), Some(("d", Reason::Negative)));
    }

    #[test]
    fn quadratic_damping_opposes_motion_astern() {
        let s = Surge::new(100.0, 10.0).unwrap();
        assert!(s.u_dot(-2.0, 0.0) > 0.0);
        assert!((s.u_dot(-2.0, 0.0) - 0.4).abs() < 1e-15);
    }
}
