//! Typed errors of keel-guidance.

/// Everything a keel-guidance constructor or law can refuse. Each variant names
/// the offending input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuidanceError {
    /// An input that must be finite is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which input, e.g. `"p_t(1)"`.
        what: String,
        /// The offending value.
        value: f64,
    },
    /// Finite inputs so large in magnitude that a result would overflow to ±∞
    /// (e.g. `p − p_t` with both near `f64::MAX` of opposite sign).
    #[error("{what} overflows ({value}): the inputs are too large in magnitude")]
    Overflow {
        /// Which result, e.g. `"v_d(1)"` or `"p − p_t"`.
        what: String,
        /// The non-finite result.
        value: f64,
    },
    /// A tuning parameter that must be strictly positive is not.
    #[error("{what} = {value} must be positive")]
    NotPositive {
        /// Which parameter, e.g. `"U_a,max"`.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A measured range is negative.
    #[error("range r = {0} m is negative")]
    NegativeRange(f64),
    /// A path needs at least two waypoints.
    #[error("a path needs at least 2 waypoints, got {0}")]
    TooFewWaypoints(usize),
    /// Two consecutive waypoints coincide, so the segment between them has no
    /// direction.
    #[error("waypoints {first} and {second} coincide at ({x}, {y}) m: the segment has zero length")]
    DuplicateWaypoint {
        /// Index of the first of the two waypoints (0-based).
        first: usize,
        /// Index of the second (0-based).
        second: usize,
        /// North coordinate of the repeated point (m).
        x: f64,
        /// East coordinate of the repeated point (m).
        y: f64,
    },
    /// An aim point defined along the target's course was asked for while the
    /// target is at rest, so its course is undefined.
    #[error("the target's course is undefined: its velocity is zero")]
    TargetAtRest,
}

/// Checks that every component of a 2-vector is finite, naming it `what(i)`
/// (1-based, as the guide indexes vectors).
pub(crate) fn finite2(v: &nalgebra::Vector2<f64>, what: &str) -> Result<(), GuidanceError> {
    for i in 0..2 {
        if !v[i].is_finite() {
            return Err(GuidanceError::NonFinite { what: format!("{what}({})", i + 1), value: v[i] });
        }
    }
    Ok(())
}

/// Checks that every component of a computed 2-vector is finite, reporting
/// [`GuidanceError::Overflow`] for `what(i)` otherwise.
pub(crate) fn no_overflow2(v: &nalgebra::Vector2<f64>, what: &str) -> Result<(), GuidanceError> {
    for i in 0..2 {
        if !v[i].is_finite() {
            return Err(GuidanceError::Overflow { what: format!("{what}({})", i + 1), value: v[i] });
        }
    }
    Ok(())
}

/// Checks that a scalar is finite.
pub(crate) fn finite(x: f64, what: &str) -> Result<(), GuidanceError> {
    if x.is_finite() { Ok(()) } else { Err(GuidanceError::NonFinite { what: what.to_string(), value: x }) }
}

/// Checks that a scalar is finite and strictly positive.
pub(crate) fn positive(x: f64, what: &'static str) -> Result<(), GuidanceError> {
    finite(x, what)?;
    if x > 0.0 { Ok(()) } else { Err(GuidanceError::NotPositive { what, value: x }) }
}
