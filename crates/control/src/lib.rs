//! # keel-control
//!
//! Motion control for marine craft:
//! - [`dp`]: the nonlinear DP PD law of eq. (44) with gains by pole placement
//!   (eq. (45)–(46)) in the form whose closed-loop poles do not depend on the
//!   heading, and a PID with anti-windup;
//! - [`mod@reference`]: a third-order set-point reference model;
//! - [`speed`]: feedback-linearising surge-speed PI with feed-forward (eq. (61));
//! - [`heading`]: Nomoto heading PD/PID with `ssa` on the error (eq. (59)–(60));
//! - [`analysis`]: numerical linearisation of a closed loop and its eigenvalues.
//!
//! Every controller takes the model parameters it needs as arguments and
//! validates them; sample times are fixed at construction and the `update`
//! methods allocate nothing. Units are SI, angles in radians, `η` in NED and
//! `ν`, `τ` in body axes.
//!
//! ```
//! use keel_control::{analysis, dp::DpGains};
//! use keel_math::rotation::yaw3;
//! use nalgebra::{Matrix3, Vector3, Vector6};
//!
//! let m3 = Matrix3::new(4.4e7, 0.0, 0.0, 0.0, 6.9e7, -1.4e7, 0.0, -1.4e7, 6.9e10);
//! let d3 = Matrix3::new(4.0e5, 0.0, 0.0, 0.0, 3.0e5, -2.0e5, 0.0, -2.0e5, 8.7e8);
//! let w = [0.05, 0.05, 0.04];
//! let gains = DpGains::pole_placement(&m3, &d3, w, [1.0; 3]).unwrap();
//!
//! // Closed loop x = [η, ν] about the set-point heading 60°: poles at −ωᵢ (double).
//! let eta_d = Vector3::new(0.0, 0.0, 60f64.to_radians());
//! let m_inv = m3.try_inverse().unwrap();
//! let f = |x: &Vector6<f64>| {
//!     let (eta, nu) = (x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(3).into_owned());
//!     let tau = gains.tau(&eta, &nu, &eta_d);
//!     let mut dx = Vector6::zeros();
//!     dx.fixed_rows_mut::<3>(0).copy_from(&(yaw3(eta[2]) * nu));
//!     dx.fixed_rows_mut::<3>(3).copy_from(&(m_inv * (tau - d3 * nu)));
//!     dx
//! };
//! let x0 = Vector6::new(0.0, 0.0, eta_d[2], 0.0, 0.0, 0.0);
//! let poles = analysis::closed_loop_poles(f, &x0, &Vector6::repeat(1.0)).unwrap();
//! let designed: Vec<_> = w.iter().flat_map(|&wi| analysis::second_order_poles(wi, 1.0)).collect();
//! assert!(analysis::pole_mismatch(&designed, &poles) < 1e-3);
//! ```
//!
//! What it deliberately does not do: no vessel models (the caller supplies
//! `M3`, `D3`, `T`, `K`, `m`, `d`; keel-models has them), no thrust allocation,
//! no guidance, no I/O. It depends on keel-math only among Keel's crates.
//!
//! Cargo features: `std` (on by default) builds the eigenvalue half of
//! [`analysis`] (`eigenvalues`, `closed_loop_poles`, `pole_mismatch`:
//! faer's eigensolver, results in `Vec`s). Without it the crate is
//! `#![no_std]` and allocation-free — `dp`, `reference`, `speed`, `heading`
//! and `analysis::{jacobian, second_order_poles, omega_zeta}` are all there,
//! with the float functions from `libm` (see `keel_math::float`); with `std`
//! the numbers are `std`'s, bit for bit.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

pub mod analysis;
pub mod dp;
mod error;
pub mod heading;
pub mod reference;
pub mod speed;

pub use error::ControlError;

#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
