//! # keel-math
//!
//! The mathematical floor of Keel: rotation matrices and the 6-DOF kinematic
//! transformation, skew-symmetric matrices, angle wrapping, fixed-step
//! integrators, the discretization of continuous linear models, the matrix
//! checks (finite, symmetric, positive definite) every other crate validates its
//! inputs with, `trig`: `sin_cos` and `atan2` for hot loops, within a few ulp
//! of libm, with lane-wise forms that give the same bits, and
//! `angle::Direction`, an angle with its unit vector, which the allocator
//! hands to the thruster model, and `geodesy`: WGS-84 latitude/longitude/height
//! ↔ ECEF ↔ local NED, and the flat-Earth approximation with its error stated.
//!
//! Conventions used throughout Keel:
//! - SI units: metres, seconds, radians, newtons, kilograms.
//! - Frames: `n` is North-East-Down (NED), `b` is body-fixed (x forward,
//!   y starboard, z down). `R` maps body to NED: `vⁿ = R vᵇ`.
//! - Angles are wrapped with [`ssa`] to `[-π, π)` wherever a difference of
//!   angles is formed.
//!
//! ```
//! use keel_math::{rotation::yaw3, skew::skew, ssa};
//! use nalgebra::Vector3;
//!
//! let r = yaw3(0.3);
//! assert!((r * r.transpose() - nalgebra::Matrix3::identity()).norm() < 1e-12);
//! let a = Vector3::new(1.0, 2.0, 3.0);
//! let b = Vector3::new(-1.0, 0.5, 2.0);
//! assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-12);
//! assert!((ssa(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
//! ```
//!
//! What it deliberately does not do: vessel models, estimation or control —
//! those live in the crates above it. It depends on `nalgebra` only.
//!
//! Cargo features: `std` (on by default) and `alloc` (implied by `std`).
//! Without `std` the crate is `#![no_std]`: the float functions come from
//! `libm` through [`float::FloatExt`] (with `std` they are `std`'s, bit for
//! bit) and the errors implement `core::error::Error`. Two functions are
//! left out: [`discretize::exact`] without `std` (nalgebra's matrix
//! exponential, which Van Loan's method applies to a dynamic block matrix,
//! is std-only) and [`validate::symmetric_eigenvalues`] without `alloc` (it
//! returns a `Vec`). Everything else works on fixed-size nalgebra types and
//! allocates nothing.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

#[cfg(all(feature = "alloc", not(feature = "std")))]
extern crate alloc;

pub mod angle;
pub mod discretize;
pub mod error;
pub mod float;
pub mod geodesy;
pub mod integrate;
pub mod invalid;
pub mod rotation;
pub mod skew;
pub mod special;
pub mod trig;
pub mod validate;

pub use angle::{sat, ssa};
pub use error::MathError;
pub use invalid::{Definiteness, Entry, InvalidInput, Reason, Short};

#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
