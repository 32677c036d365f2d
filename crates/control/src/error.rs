//! Typed errors of keel-control.

use keel_math::MathError;

/// Everything a keel-control constructor or analysis can refuse. Each variant
/// names the offending input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A parameter that must be finite and strictly positive is not
    /// (a natural frequency, damping ratio, time constant, sample time, limit …).
    #[error("{what} = {value} must be finite and positive")]
    NotPositive {
        /// Which parameter, e.g. `"omega[2]"`.
        what: String,
        /// The value that was passed.
        value: f64,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which input, e.g. `"J(2,4)"`.
        what: String,
        /// The offending value.
        value: f64,
    },
    /// Finite inputs so large in magnitude that a gain, a command or a
    /// controller state would overflow to ±∞ (or become NaN through ∞ − ∞).
    #[error("{what} overflows ({value}): the inputs are too large in magnitude")]
    Overflow {
        /// Which result, e.g. `"Kp"` or `"tau[1]"`.
        what: String,
        /// The non-finite result.
        value: f64,
    },
    /// A fixed-step discretisation whose sample time is too long for the
    /// dynamics it integrates: the step's amplification of the fastest mode is
    /// not below 1, so the sampled filter would diverge.
    #[error("h = {h} s is too long for {what}: the RK4 step amplifies its fastest mode by {radius:.3} (must be < 1)")]
    UnstableStep {
        /// Which filter, e.g. `"reference model DOF 2"`.
        what: String,
        /// The sample time (s).
        h: f64,
        /// Largest `|R(hλ)|` over the filter's poles `λ` (`R` the RK4 stability function).
        radius: f64,
    },
    /// A gain or damping matrix whose symmetric part must be positive
    /// (semi)definite is not.
    #[error("{what} is not positive {kind}definite: smallest eigenvalue of its symmetric part {min_eig:e}")]
    NotPositiveDefinite {
        /// Which matrix, e.g. `"D3 + Kd"`.
        what: String,
        /// `""` for definite, `"semi"` for semidefinite.
        kind: &'static str,
        /// Smallest eigenvalue of `(A + Aᵀ)/2`.
        min_eig: f64,
    },
    /// The general eigenvalue solver did not converge.
    #[error("eigenvalues of a {n}x{n} matrix did not converge")]
    NoConvergence {
        /// Matrix size.
        n: usize,
    },
    /// A matrix check of keel-math failed (non-finite, not symmetric, not
    /// positive definite mass matrix …).
    #[error(transparent)]
    Math(#[from] MathError),
}

/// `Ok(x)` if `x` is finite and `> 0`, else [`ControlError::NotPositive`].
pub(crate) fn positive(what: &str, x: f64) -> Result<f64, ControlError> {
    if x.is_finite() && x > 0.0 { Ok(x) } else { Err(ControlError::NotPositive { what: what.into(), value: x }) }
}

/// `Ok(x)` if `x > 0` (`+∞` allowed: no limit), else [`ControlError::NotPositive`].
pub(crate) fn limit(what: &str, x: f64) -> Result<f64, ControlError> {
    if x > 0.0 { Ok(x) } else { Err(ControlError::NotPositive { what: what.into(), value: x }) }
}

/// `Ok(x)` if `x` is finite, else [`ControlError::NonFinite`].
pub(crate) fn finite(what: &str, x: f64) -> Result<f64, ControlError> {
    if x.is_finite() { Ok(x) } else { Err(ControlError::NonFinite { what: what.into(), value: x }) }
}

/// `Ok(x)` if the computed `x` is finite, else [`ControlError::Overflow`].
pub(crate) fn no_overflow(what: &str, x: f64) -> Result<f64, ControlError> {
    if x.is_finite() { Ok(x) } else { Err(ControlError::Overflow { what: what.into(), value: x }) }
}

/// Checks that the symmetric part of `a` is positive definite (`semi = false`)
/// or semidefinite (`semi = true`), relative to its largest entry.
pub(crate) fn sym_part_definite(a: &nalgebra::Matrix3<f64>, what: &str, semi: bool) -> Result<(), ControlError> {
    keel_math::validate::ensure_finite(a, what)?;
    let min = keel_math::validate::symmetric_eigenvalues(a).first().copied().unwrap_or(0.0);
    let scale = a.amax();
    let ok = if semi { min >= -1e-9 * scale } else { min > 1e-12 * scale };
    if ok {
        Ok(())
    } else {
        Err(ControlError::NotPositiveDefinite { what: what.into(), kind: if semi { "semi" } else { "" }, min_eig: min })
    }
}
