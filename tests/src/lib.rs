//! Cross-crate integration tests for Keel live in `tests/tests/`. This library
//! holds only what the reliability suites (`tests/tests/reliability_*.rs`, one
//! per library crate) share: the proptest strategies for bad numbers and the
//! assertion that a refusal names the expected input, entry and reason.
#![deny(missing_docs)]

use keel_math::{Entry, InvalidInput, Reason};
use proptest::prelude::*;

/// NaN or ±∞: a value that no entry point may accept as a number.
pub fn bad() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// Zero, negative, NaN or infinite: not a usable gain or time constant.
pub fn not_positive() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(-0.0), -1e300..-1e-300, Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// NaN, ±∞, and finite numbers at the edges of the f64 range: ±f64::MAX,
/// huge (1e150…1e308), tiny (1e-300, the smallest subnormal) and zero.
pub fn extreme() -> impl Strategy<Value = f64> {
    prop_oneof![
        bad(),
        Just(f64::MAX),
        Just(-f64::MAX),
        1e150f64..1e308,
        -1e308f64..-1e150,
        Just(1e-300),
        Just(-5e-324),
        Just(f64::MIN_POSITIVE),
        Just(0.0),
    ]
}

/// `Ok(())` if `got` names `input` at `entry` for a reason of the same kind
/// as `reason` (the numbers inside a reason, such as an asymmetry, are not
/// compared); otherwise a one-line description of what was named instead.
///
/// # Errors
/// The mismatch, e.g. `expected h (whole) NotPositive, got T_b (whole) NotPositive`.
pub fn names(got: Option<&InvalidInput>, input: &str, entry: Entry, reason: &Reason) -> Result<(), String> {
    match got {
        Some(i)
            if i.input == input
                && i.entry == entry
                && std::mem::discriminant(&i.reason) == std::mem::discriminant(reason) =>
        {
            Ok(())
        }
        Some(i) => Err(format!("expected {input} {entry:?} {reason:?}, got {} {:?} {:?}", i.input, i.entry, i.reason)),
        None => Err(format!("expected {input} {entry:?} {reason:?}, got an error that is not an invalid input")),
    }
}

/// Collects the cases of a table that went wrong, so a failing test lists
/// every broken case by name instead of stopping at the first.
#[derive(Debug, Default)]
pub struct Wrong(Vec<String>);

impl Wrong {
    /// Records `case: what` if `check` is an error.
    pub fn check(&mut self, case: &str, check: Result<(), String>) {
        if let Err(what) = check {
            self.0.push(format!("{case}: {what}"));
        }
    }

    /// Records `case: what` unless `ok`.
    pub fn expect(&mut self, case: &str, ok: bool, what: impl FnOnce() -> String) {
        if !ok {
            self.0.push(format!("{case}: {}", what()));
        }
    }

    /// Whether every case passed.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The broken cases, one per line.
    pub fn report(&self) -> String {
        self.0.join("\n")
    }
}
