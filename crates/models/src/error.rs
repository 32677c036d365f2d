//! The typed errors of keel-models.

use keel_math::MathError;

/// Everything a keel-models constructor or function can refuse. Each variant
/// names the offending input, with 1-based matrix indices as the book prints
/// them ("M_RB(2,4) is NaN").
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A vessel file is not valid TOML for the schema (syntax, a missing or
    /// unknown field, a wrong type).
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
    /// A matrix has the wrong number of rows or columns.
    #[error("{what} has the wrong shape: {detail}")]
    Shape {
        /// Which matrix.
        what: String,
        /// What was found and what was expected.
        detail: String,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what} is {}", describe_non_finite(*.value))]
    NonFinite {
        /// Which entry, e.g. `"M_RB(2,4)"` or `"nu(3)"`.
        what: String,
        /// The offending value.
        value: f64,
    },
    /// A matrix that must be symmetric is not.
    #[error("{what} is not symmetric: |{what}({row},{col}) − {what}({col},{row})| = {diff:e}")]
    NotSymmetric {
        /// Which matrix.
        what: String,
        /// Row of the worst pair (1-based).
        row: usize,
        /// Column of the worst pair (1-based).
        col: usize,
        /// The absolute asymmetry.
        diff: f64,
    },
    /// A matrix that must be positive (semi)definite is not.
    #[error("{what} is not positive {kind}definite: smallest eigenvalue {min_eig:e}")]
    NotPositiveDefinite {
        /// Which matrix.
        what: String,
        /// `""` for definite, `"semi"` for semidefinite.
        kind: &'static str,
        /// Its smallest eigenvalue.
        min_eig: f64,
    },
    /// A scalar parameter outside its admissible range.
    #[error("{what} = {value} {unit} is invalid: must be {requirement}")]
    Parameter {
        /// Which parameter, e.g. `"Nomoto T"`.
        what: &'static str,
        /// The value that was passed.
        value: f64,
        /// Its unit.
        unit: &'static str,
        /// The admissible range in words, e.g. `"> 0"`.
        requirement: &'static str,
    },
    /// Two inputs that must agree do not (e.g. the stated mass and `M_RB(1,1)`).
    #[error("inconsistent vessel data: {0}")]
    Inconsistent(String),
    /// A kinematic or numerical failure from keel-math (e.g. θ at ±90°).
    #[error(transparent)]
    Math(MathError),
    /// The eigendecomposition of the linear system did not converge.
    #[error("eigendecomposition of the {0} did not converge")]
    Eigen(&'static str),
}

fn describe_non_finite(v: f64) -> String {
    if v.is_nan() { "NaN".into() } else { format!("infinite ({v})") }
}

impl From<MathError> for ModelError {
    /// Keeps the named matrix-check failures as their own variants, so callers
    /// can match on them without knowing which crate found them.
    fn from(e: MathError) -> Self {
        match e {
            MathError::NonFinite { what, value } => Self::NonFinite { what, value },
            MathError::NotSymmetric { what, row, col, diff } => Self::NotSymmetric { what, row, col, diff },
            MathError::NotPositiveDefinite { what, kind, min_eig } => Self::NotPositiveDefinite { what, kind, min_eig },
            other => Self::Math(other),
        }
    }
}

/// Checks every entry of a vector; the error names `what(i)` (1-based).
pub(crate) fn ensure_finite_vector(v: &[f64], what: &str) -> Result<(), ModelError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(ModelError::NonFinite { what: format!("{what}({})", i + 1), value: v[i] }),
        None => Ok(()),
    }
}
