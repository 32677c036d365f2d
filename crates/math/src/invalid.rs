//! One vocabulary for bad input, shared by every Keel crate.
//!
//! An [`InvalidInput`] says which input was refused (a static name, so building
//! one never allocates and a hot path may return it), which entry of it (one
//! convention everywhere: 1-based, `(row, col)` for matrices), the offending
//! value, and why ([`Reason`]). Each crate's error enum embeds it in one
//! variant, so a message reads the same whether it came from models or
//! control, and a caller can match on the reason without parsing text.
//!
//! ```
//! use keel_math::{Entry, InvalidInput, Reason};
//!
//! let e = InvalidInput::new("omega", Entry::Index(2), -1.0, Reason::NotPositive);
//! assert_eq!(e.to_string(), "omega(2) = -1 must be finite and positive");
//! assert_eq!(e.reason, Reason::NotPositive);
//! ```

use core::fmt;

/// Which entry of an input was refused. Indices are 1-based, as in the
/// guide's equations and in MATLAB, so `nu(3)` is yaw rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Entry {
    /// The input as a whole (a scalar, or a matrix property such as symmetry).
    #[default]
    Whole,
    /// Entry `i` (1-based) of a vector or list.
    Index(usize),
    /// Entry `(row, col)` (1-based) of a matrix.
    Element(usize, usize),
}

impl Entry {
    /// The entry of a 0-based vector index, stated 1-based.
    pub fn from_zero_based(i: usize) -> Self {
        Self::Index(i + 1)
    }

    /// The entry of a 0-based matrix position, stated 1-based.
    pub fn from_zero_based_rc(row: usize, col: usize) -> Self {
        Self::Element(row + 1, col + 1)
    }
}

impl fmt::Display for Entry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Whole => Ok(()),
            Self::Index(i) => write!(f, "({i})"),
            Self::Element(r, c) => write!(f, "({r},{c})"),
        }
    }
}

/// Whether a matrix was required to be positive definite or semidefinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Definiteness {
    /// All eigenvalues `> 0` (a Cholesky factor exists).
    Definite,
    /// All eigenvalues `≥ 0`.
    Semidefinite,
}

impl fmt::Display for Definiteness {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Definite => "definite",
            Self::Semidefinite => "semidefinite",
        })
    }
}

/// Why an input was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reason {
    /// NaN or ±∞ where a finite number is required.
    NotFinite,
    /// Must be finite and `> 0`.
    NotPositive,
    /// Must be finite and `≥ 0`.
    Negative,
    /// Must be nonzero (a gain whose sign sets a direction, such as Nomoto `K`).
    Zero,
    /// Must lie in `[min, max]`.
    OutOfRange {
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// Must lie strictly between `min` and `max` (a probability in `(0, 1)`).
    OutOfOpenRange {
        /// The excluded lower end.
        min: f64,
        /// The excluded upper end.
        max: f64,
    },
    /// Finite, but so large that a result would overflow to ±∞ or lose all
    /// precision.
    Overflow,
    /// A matrix is not symmetric; `diff` is the largest `|A(i,j) − A(j,i)|`
    /// (its position is the [`Entry`]).
    NotSymmetric {
        /// The absolute asymmetry of the worst pair.
        diff: f64,
    },
    /// A matrix is not positive (semi)definite by the one test of
    /// [`crate::validate`] (Cholesky with a relative tolerance); the entry is
    /// the pivot `(k,k)` that failed and the value that pivot.
    NotPositiveDefinite(Definiteness),
    /// A matrix that must be invertible is numerically singular.
    Singular,
    /// A matrix that must be square is `rows × cols`.
    NotSquare {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// A list has the wrong number of entries.
    WrongLength {
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A list or matrix that must not be empty is.
    Empty,
    /// A sample time too long for the dynamics it integrates: the step's
    /// amplification of the fastest mode is `radius ≥ 1` (the value is `h`).
    UnstableStep {
        /// Largest amplification over the modes.
        radius: f64,
    },
    /// A sample time `h` (s, the value) beyond the sampled system's discrete
    /// stability bound `max` (s): every step at least this long lets the
    /// fastest mode grow, so the run would diverge.
    StepTooLong {
        /// The stability bound (s); a stable `h` is below it.
        max: f64,
    },
    /// An entry of a list that must be strictly increasing (a table's
    /// abscissae, such as angles) is not above the entry before it.
    NotIncreasing {
        /// The entry before it.
        previous: f64,
    },
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite => f.write_str("is not finite"),
            Self::NotPositive => f.write_str("must be finite and positive"),
            Self::Negative => f.write_str("must be finite and non-negative"),
            Self::Zero => f.write_str("must be nonzero"),
            Self::OutOfRange { min, max } => write!(f, "must lie in [{}, {}]", Short(*min), Short(*max)),
            Self::OutOfOpenRange { min, max } => write!(f, "must lie in ({}, {})", Short(*min), Short(*max)),
            Self::Overflow => f.write_str("is too large in magnitude: the result would overflow"),
            Self::NotSymmetric { diff } => write!(f, "is not symmetric (asymmetry {})", Short(*diff)),
            Self::NotPositiveDefinite(d) => write!(f, "is not positive {d}"),
            Self::Singular => f.write_str("is singular"),
            Self::NotSquare { rows, cols } => write!(f, "is {rows}x{cols}, not square"),
            Self::WrongLength { expected, got } => write!(f, "has {got} entries, {expected} are required"),
            Self::Empty => f.write_str("is empty"),
            Self::UnstableStep { radius } => {
                write!(f, "is too long: the step amplifies the fastest mode by {} (must be < 1)", Short(*radius))
            }
            Self::StepTooLong { max } => {
                write!(
                    f,
                    "s is beyond the discrete stability bound of {} s: the sampled loop would diverge",
                    Short(*max)
                )
            }
            Self::NotIncreasing { previous } => {
                write!(f, "must be greater than the entry before it ({})", Short(*previous))
            }
        }
    }
}

/// A refused input: which one, which entry, its value and why.
///
/// `Display` reads `"{input}{entry} = {value} {reason}"`, for example
/// `"M_RB(2,4) = NaN is not finite"`; matrix properties read
/// `"M is not positive definite: Cholesky pivot (2,2) = -3.1e4 is not above
/// 1e-12 × M(2,2)"`. Reasons that carry everything (`NotSquare`,
/// `WrongLength`, `Empty`, `Singular`) print no value; it is then NaN or the
/// count the reason names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvalidInput {
    /// The input's name as the caller knows it (`"h"`, `"M_RB"`, `"omega"`).
    pub input: &'static str,
    /// Which entry of it (1-based).
    pub entry: Entry,
    /// The offending value (the entry's value, or the quantity the reason
    /// names, such as the smallest eigenvalue).
    pub value: f64,
    /// Why it was refused.
    pub reason: Reason,
}

impl InvalidInput {
    /// A refused input.
    pub const fn new(input: &'static str, entry: Entry, value: f64, reason: Reason) -> Self {
        Self { input, entry, value, reason }
    }

    /// A refused scalar (no entry).
    pub const fn scalar(input: &'static str, value: f64, reason: Reason) -> Self {
        Self::new(input, Entry::Whole, value, reason)
    }

    /// `Ok(x)` if `x` is finite, else [`Reason::NotFinite`] for `input(entry)`.
    pub fn check_finite(input: &'static str, entry: Entry, x: f64) -> Result<f64, Self> {
        if x.is_finite() { Ok(x) } else { Err(Self::new(input, entry, x, Reason::NotFinite)) }
    }

    /// `Ok(x)` if `x` is finite and `> 0`, else [`Reason::NotPositive`].
    pub fn check_positive(input: &'static str, entry: Entry, x: f64) -> Result<f64, Self> {
        if x.is_finite() && x > 0.0 { Ok(x) } else { Err(Self::new(input, entry, x, Reason::NotPositive)) }
    }

    /// `Ok(x)` if `x` is finite and `≥ 0`, else [`Reason::Negative`].
    pub fn check_non_negative(input: &'static str, entry: Entry, x: f64) -> Result<f64, Self> {
        if x.is_finite() && x >= 0.0 { Ok(x) } else { Err(Self::new(input, entry, x, Reason::Negative)) }
    }

    /// `Ok(x)` if `min ≤ x ≤ max` (so NaN is refused), else [`Reason::OutOfRange`].
    pub fn check_range(input: &'static str, entry: Entry, x: f64, min: f64, max: f64) -> Result<f64, Self> {
        if x >= min && x <= max { Ok(x) } else { Err(Self::new(input, entry, x, Reason::OutOfRange { min, max })) }
    }
}

impl fmt::Display for InvalidInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (input, entry, value) = (self.input, self.entry, Short(self.value));
        match self.reason {
            Reason::NotPositiveDefinite(d) => match (entry, d) {
                (Entry::Whole, _) => write!(f, "{input} is not positive {d} (test value {value})"),
                (_, Definiteness::Definite) => write!(
                    f,
                    "{input} is not positive definite: Cholesky pivot {entry} = {value} is not above {:e} × {input}{entry}",
                    crate::validate::PD_REL_TOL
                ),
                (_, Definiteness::Semidefinite) => write!(
                    f,
                    "{input} is not positive semidefinite: Cholesky pivot {entry} of {input} + {:e}·max|{input}|·I \
                     = {value} is not positive",
                    crate::validate::PSD_REL_TOL
                ),
            },
            Reason::NotSymmetric { diff } => {
                write!(f, "{input} is not symmetric: entry {entry} differs from its transpose by {}", Short(diff))
            }
            Reason::Singular | Reason::NotSquare { .. } | Reason::WrongLength { .. } | Reason::Empty => {
                write!(f, "{input}{entry} {}", self.reason)
            }
            reason => write!(f, "{input}{entry} = {value} {reason}"),
        }
    }
}

impl core::error::Error for InvalidInput {}

/// A number printed short: the shortest round-trip form when it is short,
/// else scientific with four significant digits (`1e300`, not 301 digits;
/// `5e-324`, not 324 zeros).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Short(pub f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let a = x.abs();
        if !x.is_finite() || x == 0.0 || (1e-4..1e7).contains(&a) {
            // Shortest round-trip form; bounded length in this range.
            let mut buf = ShortBuf::default();
            if fmt::write(&mut buf, format_args!("{x}")).is_ok() && buf.len <= 12 {
                return f.write_str(buf.as_str());
            }
            return write!(f, "{x:.6}");
        }
        write!(f, "{x:.3e}")
    }
}

/// A small stack buffer for [`Short`]; longer writes are cut (and then not used).
#[derive(Default)]
struct ShortBuf {
    bytes: [u8; 32],
    len: usize,
}

impl ShortBuf {
    fn as_str(&self) -> &str {
        core::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }
}

impl fmt::Write for ShortBuf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        if end > self.bytes.len() {
            self.len = self.bytes.len() + 1; // marks "too long"
            return Err(fmt::Error);
        }
        self.bytes[self.len..end].copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_input_entry_value_and_reason() {
        let e = InvalidInput::new("M_RB", Entry::Element(2, 4), f64::NAN, Reason::NotFinite);
        assert_eq!(e.to_string(), "M_RB(2,4) = NaN is not finite");
        let e =
            InvalidInput::new("M", Entry::Element(2, 2), -3.1e4, Reason::NotPositiveDefinite(Definiteness::Definite));
        assert_eq!(
            e.to_string(),
            "M is not positive definite: Cholesky pivot (2,2) = -31000 is not above 1e-12 × M(2,2)"
        );
        let e = InvalidInput::scalar("h", 5e-324, Reason::NotPositive);
        assert_eq!(e.to_string(), "h = 4.941e-324 must be finite and positive");
        let e = InvalidInput::new("current_n", Entry::Whole, 4.0, Reason::WrongLength { expected: 3, got: 4 });
        assert_eq!(e.to_string(), "current_n has 4 entries, 3 are required");
        let e = InvalidInput::new("angle_deg", Entry::Index(3), 40.0, Reason::NotIncreasing { previous: 45.0 });
        assert_eq!(e.to_string(), "angle_deg(3) = 40 must be greater than the entry before it (45)");
        let e = InvalidInput::scalar("h", 10.0, Reason::StepTooLong { max: 2.0 });
        assert_eq!(
            e.to_string(),
            "h = 10 s is beyond the discrete stability bound of 2 s: the sampled loop would diverge"
        );
    }

    #[test]
    fn short_numbers_stay_short() {
        for (x, s) in [(0.1, "0.1"), (1e300, "1.000e300"), (-2.5, "-2.5"), (1e20, "1.000e20"), (f64::INFINITY, "inf")] {
            assert_eq!(Short(x).to_string(), s);
        }
        assert!(Short(0.1234567890123).to_string().len() <= 12);
    }

    #[test]
    fn checks_refuse_and_accept() {
        assert_eq!(InvalidInput::check_positive("h", Entry::Whole, 0.1), Ok(0.1));
        let e = InvalidInput::check_positive("h", Entry::Whole, 0.0).unwrap_err();
        assert_eq!(e.reason, Reason::NotPositive);
        let e = InvalidInput::check_range("gamma", Entry::Whole, f64::NAN, 1.0, 7.0).unwrap_err();
        assert_eq!(e.reason, Reason::OutOfRange { min: 1.0, max: 7.0 });
        assert!(InvalidInput::check_non_negative("x", Entry::Index(1), -0.0).is_ok());
        assert!(InvalidInput::check_finite("x", Entry::Index(1), f64::NEG_INFINITY).is_err());
    }
}
