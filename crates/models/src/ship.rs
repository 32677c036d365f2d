//! Problem 3's simplified ship: first-order Nomoto steering (eq. (59)–(60))
//! and nonlinear surge (eq. (61)), assuming `u ≫ 0` and `v = 0` so `U = u`.

use crate::error::ModelError;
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
    /// [`ModelError::Parameter`] unless `t > 0` and `k ≠ 0`, both finite.
    pub fn new(t: f64, k: f64) -> Result<Self, ModelError> {
        if !(t.is_finite() && t > 0.0) {
            return Err(ModelError::Parameter { what: "Nomoto T", value: t, unit: "s", requirement: "finite and > 0" });
        }
        if !(k.is_finite() && k != 0.0) {
            return Err(ModelError::Parameter {
                what: "Nomoto K",
                value: k,
                unit: "1/s",
                requirement: "finite and ≠ 0",
            });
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
    /// [`ModelError::Parameter`] unless `m > 0` and `d ≥ 0`, both finite.
    pub fn new(m: f64, d: f64) -> Result<Self, ModelError> {
        if !(m.is_finite() && m > 0.0) {
            return Err(ModelError::Parameter {
                what: "surge mass m",
                value: m,
                unit: "kg",
                requirement: "finite and > 0",
            });
        }
        if !(d.is_finite() && d >= 0.0) {
            return Err(ModelError::Parameter {
                what: "surge damping d",
                value: d,
                unit: "kg/m",
                requirement: "finite and ≥ 0",
            });
        }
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
    pub fn u_dot(&self, u: f64, tau: f64) -> f64 {
        (tau - self.d * u.abs() * u) / self.m
    }

    /// The steady speed `sign(τ) √(|τ| / d)` (m/s) under constant thrust `τ`
    /// (N); infinite for `d = 0` and `τ ≠ 0`.
    pub fn steady_speed(&self, tau: f64) -> f64 {
        if tau == 0.0 { 0.0 } else { tau.signum() * (tau.abs() / self.d).sqrt() }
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
    /// Shaped for keel-math's integrators.
    pub fn derivative(&self, x: &Vector3<f64>, delta: f64, tau: f64) -> Vector3<f64> {
        Vector3::new(x[1], self.nomoto.r_dot(x[1], delta), self.surge.u_dot(x[2], tau))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use keel_math::integrate::rk4_step;

    #[test]
    fn refuses_bad_parameters() {
        assert!(Nomoto::new(0.0, 0.1).is_err());
        assert!(Nomoto::new(-5.0, 0.1).is_err());
        assert!(Nomoto::new(5.0, 0.0).is_err());
        assert!(Nomoto::new(f64::NAN, 0.1).is_err());
        assert!(Nomoto::new(5.0, -0.1).is_ok());
        assert!(Surge::new(0.0, 1.0).is_err());
        assert!(Surge::new(1.0, -1.0).is_err());
        assert!(Surge::new(1.0, 0.0).is_ok());
        let e = Nomoto::new(-5.0, 0.1).unwrap_err();
        assert_eq!(e.to_string(), "Nomoto T = -5 s is invalid: must be finite and > 0");
    }

    /// Constant inputs: r(t) = Kδ(1 − e^{−t/T}) exactly, and u settles at √(τ/d).
    #[test]
    fn step_responses_match_closed_forms() {
        let ship = Ship { nomoto: Nomoto::new(20.0, 0.05).unwrap(), surge: Surge::new(1.0e6, 2.0e3).unwrap() };
        let (delta, tau) = (0.2, 1.0e5);
        let h = 0.1;
        let mut x = Vector3::new(0.0, 0.0, 1.0);
        for i in 0..600 {
            x = rk4_step(|_, s| ship.derivative(s, delta, tau), i as f64 * h, &x, h);
        }
        let t = 60.0;
        let r_exact = 0.05 * delta * (1.0 - (-t / 20.0_f64).exp());
        assert!((x[1] - r_exact).abs() < 1e-9, "r = {} vs {r_exact}", x[1]);
        // ψ(t) = Kδ (t − T(1 − e^{−t/T})).
        let psi_exact = 0.05 * delta * (t - 20.0 * (1.0 - (-t / 20.0_f64).exp()));
        assert!((x[0] - psi_exact).abs() < 1e-8);
        for i in 600..6000 {
            x = rk4_step(|_, s| ship.derivative(s, delta, tau), i as f64 * h, &x, h);
        }
        assert!((x[2] - ship.surge.steady_speed(tau)).abs() < 1e-6, "u = {}", x[2]);
        assert!((ship.surge.steady_speed(-tau) + (50.0_f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn quadratic_damping_opposes_motion_astern() {
        let s = Surge::new(100.0, 10.0).unwrap();
        assert!(s.u_dot(-2.0, 0.0) > 0.0);
        assert!((s.u_dot(-2.0, 0.0) - 0.4).abs() < 1e-15);
    }
}
