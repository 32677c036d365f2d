//! # keel-guidance
//!
//! Guidance for Keel (being built): constant-bearing target tracking
//! (eq. (68)), the offset aim point of eq. (70), the range/bearing form of
//! Problem 3e, and LOS path following through waypoints.
//!
//! It depends on keel-math only among Keel's crates.
#![deny(missing_docs)]
