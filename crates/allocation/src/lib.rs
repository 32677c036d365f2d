//! # keel-allocation
//!
//! Thrust allocation for Keel (being built): the extended thrust configuration
//! matrix of a thruster layout (eq. (51)–(53)), unconstrained weighted
//! pseudo-inverse allocation with azimuth extraction (eq. (55)–(57)), and
//! constrained allocation with thrust limits as second-order cones.
//!
//! It depends on keel-math and keel-models (for the thruster layout).
#![deny(missing_docs)]
