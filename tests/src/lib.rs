//! Cross-crate integration tests for Keel live in `tests/tests/`; this crate has no library code.
