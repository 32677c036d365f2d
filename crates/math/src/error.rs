//! Typed errors of keel-math. `Display` and `Error` are written by hand so the
//! crate depends on nalgebra only.

use crate::invalid::{InvalidInput, Short};

/// Everything a keel-math function can refuse: a refused input in the shared
/// vocabulary ([`InvalidInput`]), or the one failure that is not about a
/// single bad value, the gimbal lock of `T(Θ)`.
#[derive(Debug, Clone, PartialEq)]
pub enum MathError {
    /// `Tzyx(φ, θ)` is singular at θ = ±90°; refused within the stated margin.
    GimbalLock {
        /// The pitch angle that was passed (rad).
        theta: f64,
        /// The refusal margin about ±π/2 (rad).
        margin: f64,
    },
    /// An input refused in the shared vocabulary: which input, which entry
    /// (1-based), its value and the [`crate::Reason`].
    Invalid(InvalidInput),
}

impl MathError {
    /// The refused input, if this error is one (so a caller can match on the
    /// reason without knowing the variant).
    pub fn invalid(&self) -> Option<&InvalidInput> {
        match self {
            Self::Invalid(e) => Some(e),
            Self::GimbalLock { .. } => None,
        }
    }
}

impl From<InvalidInput> for MathError {
    fn from(e: InvalidInput) -> Self {
        Self::Invalid(e)
    }
}

impl core::fmt::Display for MathError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::GimbalLock { theta, margin } => {
                write!(f, "Tzyx is singular: pitch θ = {} rad is within {} rad of ±π/2", Short(*theta), Short(*margin))
            }
            Self::Invalid(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for MathError {}
