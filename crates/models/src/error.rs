//! The typed errors of keel-models.

#[cfg(not(feature = "std"))]
use alloc::string::String;
use keel_math::{InvalidInput, MathError};

/// Everything a keel-models constructor or function can refuse. A bad value is
/// an [`InvalidInput`] (the shared vocabulary: input name, 1-based entry as
/// the book prints it, value, reason), so "M_RB(2,4) = NaN is not finite"
/// reads and matches the same here as in every other Keel crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A vessel file is not valid TOML for the schema (syntax, a missing or
    /// unknown field, a wrong type); the parser's message with its line.
    #[error("vessel file: {0}")]
    Parse(String),
    /// No built-in dataset has this name.
    #[error("no built-in rig dataset named {name:?}; known: {known}")]
    UnknownDataset {
        /// The name asked for.
        name: String,
        /// The names that exist, comma separated.
        known: String,
    },
    /// An input refused in the shared vocabulary (non-finite, not positive,
    /// wrong shape, not symmetric, not positive definite, singular …).
    #[error(transparent)]
    Invalid(#[from] InvalidInput),
    /// `M_RB(k,k)`, `k` = 1..3, differs from the stated mass by more than the
    /// tolerance: the rigid-body mass matrix and the mass disagree.
    #[error(
        "M_RB({entry},{entry}) = {} kg differs from mass = {} kg by more than {} %",
        keel_math::Short(*value), keel_math::Short(*mass), 100.0 * rel_tol
    )]
    MassMismatch {
        /// Which diagonal entry (1-based, 1..=3).
        entry: usize,
        /// `M_RB(entry, entry)` (kg).
        value: f64,
        /// The stated mass (kg).
        mass: f64,
        /// The accepted relative difference.
        rel_tol: f64,
    },
    /// A kinematic failure from keel-math that is not a bad value: the gimbal
    /// lock of `T(Θ)` at θ = ±90°.
    #[error(transparent)]
    Math(MathError),
    /// The eigendecomposition of the linear system did not converge.
    #[error("eigendecomposition of the {0} did not converge")]
    Eigen(&'static str),
}

impl From<MathError> for ModelError {
    /// A refused input stays [`ModelError::Invalid`] with its payload intact,
    /// so callers match on it without knowing which crate found it; anything
    /// else is wrapped whole.
    fn from(e: MathError) -> Self {
        match e {
            MathError::Invalid(i) => Self::Invalid(i),
            other => Self::Math(other),
        }
    }
}

impl ModelError {
    /// The refused input, if this error is one.
    pub fn invalid(&self) -> Option<&InvalidInput> {
        match self {
            Self::Invalid(e) => Some(e),
            Self::Math(m) => m.invalid(),
            _ => None,
        }
    }
}
