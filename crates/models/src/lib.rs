//! # keel-models
//!
//! Vessel models for Keel:
//! - [`rig`]: the 6-DOF semi-submersible drilling rig of eq. (33)–(34), loaded
//!   from TOML (two built-in datasets, `exam2018` as printed and `rig-full` at
//!   full precision), validated, with an allocation-free state derivative that
//!   includes an ocean current (eq. (38)–(40)) and the 3-DOF reduction of
//!   eq. (41)–(43);
//! - [`modes`]: decoupled (eq. (35)–(37)) and coupled (12-state eigenvalue)
//!   mode analysis;
//! - [`current`]: the irrotational ocean current, constant in NED;
//! - [`ship`]: Problem 3's Nomoto steering and surge models (eq. (59)–(61));
//! - [`wamit`]: WAMIT output (`.1 .3 .4 .8/.9 .hst .frc .gdf`) parsed into
//!   dimensional A(ω), B(ω), C, force and motion RAOs and mean drift in Keel's
//!   body axes, the built-in semi-submersible, its low-frequency model (the
//!   `semisub-wamit` rig) and Froude scaling to the exam rig.
//!
//! ```
//! use keel_models::rig::Rig;
//! use keel_models::modes::DecoupledMode;
//!
//! let rig = Rig::builtin("rig-full")?;
//! // Surge: T = (M_RB + M_A)(1,1) / D(1,1) = 100 s.
//! match rig.decoupled_modes()[0] {
//!     DecoupledMode::FirstOrder { time_constant, .. } => assert!((time_constant - 100.0).abs() < 0.01),
//!     other => unreachable!("{other:?}"),
//! }
//! let dof3 = rig.reduce_3dof();
//! assert_eq!(dof3.m[(1, 2)], rig.mass_matrix()[(1, 5)]);
//! # Ok::<(), keel_models::ModelError>(())
//! ```
//!
//! What it deliberately does not do: no nonlinear Coriolis, wave or wind
//! loads, no hydrodynamic coefficient estimation, no controllers; it reads
//! vessel data only from strings it is handed (no file I/O). It depends on
//! keel-math only among Keel's crates.
//!
//! Cargo features: `std` (on by default) builds `rig`, `kinetics`, `modes`
//! and `wamit` (TOML and WAMIT text parsing, faer's eigensolvers). Without
//! it the crate is `#![no_std]` (it needs `alloc`: a `ThrusterLayout` holds
//! a `Vec`) and holds [`thruster`], [`current`], [`ship`] and [`error`], with
//! the float functions from `libm` (see `keel_math::float`); with `std` the
//! numbers are `std`'s, bit for bit.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

#[cfg(not(feature = "std"))]
extern crate alloc;

pub mod current;
pub mod error;
#[cfg(feature = "std")]
pub mod kinetics;
#[cfg(feature = "std")]
pub mod modes;
#[cfg(feature = "std")]
pub mod rig;
pub mod ship;
pub mod thruster;
#[cfg(feature = "std")]
pub mod wamit;

pub use error::ModelError;

#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
