//! # keel-models
//!
//! Vessel models for Keel (being built): the 6-DOF semi-submersible drilling
//! rig of eq. (33)–(34) with its datasets, its decoupled and coupled modes and
//! its 3-DOF reduction (eq. (41)–(43)); the irrotational ocean current of
//! eq. (38)–(40); Problem 3's Nomoto ship and surge model (eq. (59)–(61)); and
//! thrusters with `F = K|n|n` and their forces and moments about CO (eq. (47)).
//!
//! It depends on keel-math only among Keel's crates.
#![deny(missing_docs)]
pub mod thruster;
