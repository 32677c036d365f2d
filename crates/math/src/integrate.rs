//! Fixed-step integrators for `ẋ = f(t, x)` over fixed-size nalgebra vectors.
//!
//! The derivative is a closure `f(t, &x) -> ẋ`; time in seconds. The step
//! functions allocate nothing and never fail: checking `h` is the caller's
//! (the runner in keel-sim does it once per run).

use core::convert::Infallible;
use nalgebra::SVector;

/// Which fixed-step method to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Forward Euler, `x⁺ = x + h f(t, x)`: first order, one evaluation.
    Euler,
    /// Classical Runge–Kutta, fourth order, four evaluations.
    #[default]
    Rk4,
}

/// One forward-Euler step: `x(t+h) ≈ x + h f(t, x)`. Local error O(h²),
/// global error O(h).
#[inline]
pub fn euler_step<const N: usize>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    infallible(try_euler_step(|t, s| Ok(f(t, s)), t, x, h))
}

/// One classical fourth-order Runge–Kutta step:
/// `x(t+h) ≈ x + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`. Local error O(h⁵), global O(h⁴).
#[inline]
pub fn rk4_step<const N: usize>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    infallible(try_rk4_step(|t, s| Ok(f(t, s)), t, x, h))
}

/// One step of the chosen [`Method`].
#[inline]
pub fn step<const N: usize>(
    method: Method,
    mut f: impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    infallible(try_step(method, |t, s| Ok(f(t, s)), t, x, h))
}

/// One step of the chosen [`Method`] for a fallible derivative
/// `f(t, &x) -> Result<ẋ, E>` (e.g. a model that refuses a non-finite state
/// or gimbal lock). The step stops at the first error of its evaluations,
/// which is returned; no new state is produced.
///
/// # Errors
/// The first error `f` returned during the step.
#[inline]
pub fn try_step<const N: usize, E>(
    method: Method,
    f: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> Result<SVector<f64, N>, E> {
    match method {
        Method::Euler => try_euler_step(f, t, x, h),
        Method::Rk4 => try_rk4_step(f, t, x, h),
    }
}

/// [`euler_step`] for a fallible derivative.
///
/// # Errors
/// The error of `f`.
#[inline]
pub fn try_euler_step<const N: usize, E>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> Result<SVector<f64, N>, E> {
    Ok(x + f(t, x)? * h)
}

/// [`rk4_step`] for a fallible derivative; the later stages are not
/// evaluated after an error.
///
/// # Errors
/// The first error of `f`.
#[inline]
pub fn try_rk4_step<const N: usize, E>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> Result<SVector<f64, N>, E> {
    let k1 = f(t, x)?;
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)))?;
    let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)))?;
    let k4 = f(t + h, &(x + k3 * h))?;
    Ok(x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0))
}

/// The value of a result that cannot be an error.
#[inline]
fn infallible<T>(r: Result<T, Infallible>) -> T {
    match r {
        Ok(v) => v,
        Err(never) => match never {},
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Harmonic oscillator ẍ = −x from (1, 0): x(t) = cos t.
    fn error_at_pi(method: Method, n: usize) -> f64 {
        let h = core::f64::consts::PI / n as f64;
        let mut x = Vector2::new(1.0, 0.0);
        for i in 0..n {
            x = step(method, |_, s| Vector2::new(s[1], -s[0]), i as f64 * h, &x, h);
        }
        (x - Vector2::new(-1.0, 0.0)).norm()
    }

    #[test]
    fn rk4_is_fourth_order() {
        let (e1, e2) = (error_at_pi(Method::Rk4, 50), error_at_pi(Method::Rk4, 100));
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.1, "observed order {order}");
    }

    #[test]
    fn euler_is_first_order() {
        let (e1, e2) = (error_at_pi(Method::Euler, 2000), error_at_pi(Method::Euler, 4000));
        let order = (e1 / e2).log2();
        assert!((order - 1.0).abs() < 0.1, "observed order {order}");
    }

    #[test]
    fn try_step_reports_the_first_error_and_stops() {
        let f = |_t: f64, s: &Vector2<f64>| Vector2::new(s[1], -s[0]);
        let x = Vector2::new(1.0, 0.5);
        // Euler by hand: x + h f(x).
        let ok: Result<_, ()> = try_step(Method::Euler, |t, s| Ok(f(t, s)), 0.0, &x, 0.1);
        assert!((ok.unwrap() - Vector2::new(1.05, 0.4)).amax() < 1e-15);
        // Fails on the third evaluation (k₃): that error comes back, not a state.
        let mut calls = 0;
        let bad = try_step(
            Method::Rk4,
            |t, s| {
                calls += 1;
                if calls >= 3 { Err(calls) } else { Ok(f(t, s)) }
            },
            0.0,
            &x,
            0.1,
        );
        assert_eq!(bad, Err(3));
        assert_eq!(calls, 3, "k4 must not be evaluated after k3 failed");
    }

    #[test]
    fn time_argument_is_used() {
        // ẋ = 3t² → x(1) = 1 exactly for RK4 (Simpson's rule is exact for cubics).
        let x = rk4_step(|t, _| nalgebra::Vector1::new(3.0 * t * t), 0.0, &nalgebra::Vector1::new(0.0), 1.0);
        assert!((x[0] - 1.0).abs() < 1e-14);
    }
}
