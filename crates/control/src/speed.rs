//! Surge speed control for `m u̇ + d|u|u = τ` (eq. (61)) by feedback
//! linearisation with a PI on the speed error and reference feed-forward.
//!
//! With `ũ = u − u_d` and `z = ∫ũ dt`:
//!
//! ```text
//! τ = m a + d|u|u,     a = u̇_d − Kp ũ − Ki z
//! ```
//!
//! Inserting into the plant gives `u̇ = a`, so `ũ̇ + Kp ũ + Ki z = 0`, i.e.
//! `z̈ + Kp ż + Ki z = 0`: a second-order error system. `Kp = 2λ`, `Ki = λ²`
//! places a double pole at `s = −λ` and `ũ(t) = ũ₀ (1 − λt) e^{−λt}` from
//! `z(0) = 0`: exponential convergence at rate λ. The mass multiplies the
//! commanded acceleration once, in `τ = m a` (not also inside `a`).

use crate::error::{ControlError, limit, no_overflow, positive};
use keel_math::{Entry, InvalidInput, Reason, sat};

/// The feedback-linearising PI surge-speed controller (m/s in, N out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurgeSpeed {
    m: f64,
    d: f64,
    kp: f64,
    ki: f64,
    h: f64,
    tau_max: f64,
    z: f64,
}

impl SurgeSpeed {
    /// A controller for mass (incl. added mass) `m` (kg), quadratic drag `d`
    /// (kg/m), closed-loop rate `lambda` (rad/s; double pole at −λ) and sample
    /// time `h` (s). `Kp = 2λ` (1/s), `Ki = λ²` (1/s²).
    ///
    /// # Errors
    /// [`ControlError::Invalid`]: [`keel_math::Reason::NotPositive`] if `m`, `lambda` or
    /// `h` is not finite and positive; [`keel_math::Reason::Negative`] if `d` is negative
    /// or not finite; [`keel_math::Reason::Overflow`] if `Ki = λ²` overflows;
    /// [`keel_math::Reason::StepTooLong`] naming `h` if `h ≥` [`Self::max_step`]`(λ)`.
    pub fn new(m: f64, d: f64, lambda: f64, h: f64) -> Result<Self, ControlError> {
        positive("m", Entry::Whole, m)?;
        InvalidInput::check_non_negative("d", Entry::Whole, d)?;
        positive("lambda", Entry::Whole, lambda)?;
        positive("h", Entry::Whole, h)?;
        let max = Self::max_step(lambda);
        if h >= max {
            return Err(InvalidInput::scalar("h", h, Reason::StepTooLong { max }).into());
        }
        let kp = no_overflow("Kp", Entry::Whole, 2.0 * lambda)?;
        let ki = no_overflow("Ki", Entry::Whole, lambda * lambda)?;
        Ok(Self { m, d, kp, ki, h, tau_max: f64::INFINITY, z: 0.0 })
    }

    /// The discrete stability bound of the sampled loop (s): `2/λ`.
    ///
    /// With the update order of [`Self::update`] and the thrust held over the
    /// step, the feedback-linearised error system `(ũ, z)` samples to
    /// `ũ_{k+1} = ũ_k − h (2λ ũ_k + λ² z_k)`, `z_{k+1} = z_k + h ũ_k`, whose
    /// characteristic polynomial is `(q − (1 − λh))²`: a double pole at
    /// `1 − λh`, inside the unit circle exactly when `0 < λh < 2`. At
    /// `λh ≥ 2` the speed error grows without bound (the loop of issue #21 with
    /// λ = 25 rad/s, h = 0.1 s reached u = −1e85 m/s).
    pub fn max_step(lambda: f64) -> f64 {
        2.0 / lambda
    }

    /// The same controller with the thrust limited to `|τ| ≤ tau_max` (N) and
    /// conditional-integration anti-windup.
    ///
    /// # Errors
    /// [`ControlError::Invalid`] (`NotPositive`) for a non-positive limit.
    pub fn with_limit(self, tau_max: f64) -> Result<Self, ControlError> {
        limit("tau_max", Entry::Whole, tau_max)?;
        Ok(Self { tau_max, ..self })
    }

    /// Proportional gain `Kp = 2λ` (1/s).
    pub fn kp(&self) -> f64 {
        self.kp
    }

    /// Integral gain `Ki = λ²` (1/s²).
    pub fn ki(&self) -> f64 {
        self.ki
    }

    /// The integrator `∫(u − u_d) dt` (m).
    pub fn integral(&self) -> f64 {
        self.z
    }

    /// One step: thrust `τ = sat(m (u̇_d − Kp ũ − Ki z) + d|u|u)` (N) for surge
    /// speed `u`, desired speed `u_d` (m/s) and its rate `u_d_dot` (m/s²),
    /// `ũ = u − u_d`. The output uses the integrator as it stood (`z_k`); then
    /// `z_{k+1} = z_k + h ũ_k`, unless that would push a saturated thrust
    /// further. With this ordering and Euler sampling the sampled error system
    /// has its double pole exactly at `1 − λh`.
    ///
    /// # Errors
    /// [`ControlError::Invalid`]: [`keel_math::Reason::NotFinite`] naming the input (`u`,
    /// `u_d`, `u_d_dot`) if one is NaN or infinite, so a bad sample cannot put
    /// NaN into the integrator; [`keel_math::Reason::Overflow`] if finite but huge inputs
    /// would make the thrust or the integrator non-finite. On error the
    /// controller is unchanged.
    pub fn update(&mut self, u: f64, u_d: f64, u_d_dot: f64) -> Result<f64, ControlError> {
        for (what, v) in [("u", u), ("u_d", u_d), ("u_d_dot", u_d_dot)] {
            InvalidInput::check_finite(what, Entry::Whole, v)?;
        }
        let e = u - u_d;
        let tau_of = |z: f64| self.m * (u_d_dot - self.kp * e - self.ki * z) + self.d * u.abs() * u;
        let old = no_overflow("tau", Entry::Whole, tau_of(self.z))?;
        let z_new = no_overflow("integral", Entry::Whole, self.z + self.h * e)?;
        let new = no_overflow("tau", Entry::Whole, tau_of(z_new))?;
        let over = |t: f64| (t.abs() - self.tau_max).max(0.0);
        if over(new) <= over(old) {
            self.z = z_new;
        }
        Ok(sat(old, self.tau_max))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Simulates the plant m u̇ + d|u|u = τ under the controller (RK4 plant, ZOH τ).
    fn run(ctrl: &mut SurgeSpeed, m: f64, d: f64, u0: f64, u_d: f64, t_end: f64, h: f64) -> Vec<(f64, f64)> {
        let mut u = u0;
        let mut out = Vec::new();
        for k in 0..(t_end / h) as usize {
            let tau = ctrl.update(u, u_d, 0.0).unwrap();
            let f = |x: f64| (tau - d * x.abs() * x) / m;
            let (k1, k2) = (f(u), f(u + 0.5 * h * f(u)));
            let k3 = f(u + 0.5 * h * k2);
            let k4 = f(u + h * k3);
            u += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            out.push(((k + 1) as f64 * h, u - u_d));
        }
        out
    }

    #[test]
    fn error_follows_the_double_pole_at_minus_lambda() {
        let (m, d, lambda, h) = (2.0e5, 4.0e3, 0.2, 1e-3);
        let mut c = SurgeSpeed::new(m, d, lambda, h).unwrap();
        let e0 = 3.0 - 5.0;
        let trace = run(&mut c, m, d, 3.0, 5.0, 30.0, h);
        // ũ(t) = ũ₀ (1 − λt) e^{−λt} for z(0) = 0 (continuous-time law; h = 1 ms).
        for &(t, e) in trace.iter().step_by(1000) {
            let exact = e0 * (1.0 - lambda * t) * (-lambda * t).exp();
            assert!((e - exact).abs() < 2e-3 * e0.abs(), "t {t}: {e} vs {exact}");
        }
    }

    #[test]
    fn anti_windup_bounds_the_integrator() {
        let (m, d) = (2.0e5, 4.0e3);
        let mut c = SurgeSpeed::new(m, d, 0.2, 0.01).unwrap().with_limit(5.0e4).unwrap();
        // 5e4 N holds at most sqrt(5e4/4e3) = 3.5 m/s: a 6 m/s command saturates for ever.
        run(&mut c, m, d, 0.0, 6.0, 100.0, 0.01);
        let z1 = c.integral();
        run(&mut c, m, d, 3.5, 6.0, 100.0, 0.01);
        assert!((c.integral() - z1).abs() < 1e-6 * z1.abs().max(1.0), "{z1} -> {}", c.integral());
        let mut free = SurgeSpeed::new(m, d, 0.2, 0.01).unwrap();
        let mut u = 0.0;
        for _ in 0..20000 {
            let tau = sat(free.update(u, 6.0, 0.0).unwrap(), 5.0e4);
            u += 0.01 * (tau - d * u.abs() * u) / m;
        }
        assert!(free.integral().abs() > 50.0 * z1.abs().max(1.0), "{}", free.integral());
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let np = Reason::NotPositive;
        assert_eq!(SurgeSpeed::new(0.0, 1.0, 0.1, 0.1).unwrap_err(), InvalidInput::scalar("m", 0.0, np).into());
        let named = |e: ControlError| e.invalid().map(|i| (i.input, i.reason));
        assert_eq!(named(SurgeSpeed::new(1.0, f64::NAN, 0.1, 0.1).unwrap_err()), Some(("d", Reason::Negative)));
        assert_eq!(named(SurgeSpeed::new(1.0, -1.0, 0.1, 0.1).unwrap_err()), Some(("d", Reason::Negative)));
        assert_eq!(named(SurgeSpeed::new(1.0, 1.0, -0.1, 0.1).unwrap_err()), Some(("lambda", np)));
        let c = SurgeSpeed::new(1.0, 1.0, 0.1, 0.1).unwrap();
        assert_eq!(named(c.with_limit(0.0).unwrap_err()), Some(("tau_max", np)));
        let mut c = SurgeSpeed::new(1.0, 1.0, 0.1, 0.1).unwrap();
        assert_eq!(named(c.update(1.0, f64::NAN, 0.0).unwrap_err()), Some(("u_d", Reason::NotFinite)));
    }
}
