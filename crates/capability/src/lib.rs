//! # keel-capability
//!
//! DP capability analysis: in which directions, and up to what weather, a
//! vessel can hold position and heading, with all thrusters running and after
//! failures. The quasi-static method of DNV-ST-0111 (Assessment of station
//! keeping capability of dynamic positioning vessels, Dec 2021), Levels 1 and
//! 2: a static balance of the mean environmental loads (wind, wave drift,
//! current, an optional external force) against the thrust the constrained
//! allocator can produce within each thruster's derated limit.
//!
//! - [`EnvironmentCurve`]: the environment as one level (the wind speed) tied
//!   to Hs, Tz and current; [`EnvironmentCurve::st0111_level1`] is the
//!   standard's Beaufort table.
//! - [`LoadModel`]: mean load `[X, Y, N]` for a level from a direction;
//!   [`CoefficientLoads`] is the coefficient-table form.
//! - [`Capability`]: bisection per direction ([`Capability::limit`]), roses
//!   ([`Capability::rose`]), utilisation ([`Capability::utilisation`]);
//!   [`FailureCase`] for intact, single thrusters and named groups;
//!   [`envelope`] for the worst case.
//! - [`dynamic`]: the time-domain search of ST-0111 Level 3 over a
//!   closed-loop [`dynamic::Trial`] (keel-sim provides one), by bisection
//!   per direction with acceptance criteria over seeds.
//! - [`shard`]: disjoint parts of a job and their merge.
//! - [`vessel`]: the exam rig's wind, current and wave-drift loads, with the
//!   source of every coefficient.
//!
//! ```
//! use keel_capability::{Capability, CoefficientLoads, CoefficientTable, EnvironmentCurve, FailureCase, Margins};
//! use keel_models::thruster::ThrusterLayout;
//! use nalgebra::Vector3;
//!
//! // Wind pushes downwind with 2 kN/(m/s)², nothing else.
//! let wind = CoefficientTable::sampled(36, |b| Vector3::new(-b.cos(), -b.sin(), 0.0) * 2e3)?;
//! let zero = CoefficientTable::sampled(1, |_| Vector3::zeros())?;
//! let loads = CoefficientLoads { wind, current: zero.clone(), drift: zero, external: Vector3::zeros() };
//! let layout = ThrusterLayout::exam2018();
//! let cap = Capability::new(&layout, &[1.0; 4], &Margins::default(), loads, EnvironmentCurve::st0111_level1())?;
//! let mut alloc = cap.allocator(&FailureCase::intact())?;
//! let head_on = cap.limit(&mut alloc, 0.0)?;
//! // Four 800 kN azimuths: 3.2 MN = 2 kN · V², so V = 40 m/s: beyond the table.
//! assert!(head_on.held_to_end && head_on.beaufort == 11);
//! # Ok::<(), keel_capability::CapabilityError>(())
//! ```
//!
//! What it deliberately does not do: it computes no loads of its own beyond
//! composing keel-environment's and keel-models' data in [`vessel`], no dynamics
//! (time-domain capability, ST-0111 Level 3, runs the closed loop in
//! keel-sim), and no I/O.
#![deny(missing_docs)]

mod analysis;
mod curve;
pub mod dynamic;
mod error;
mod loads;
pub mod shard;
pub mod vessel;

pub use analysis::{Capability, CaseResult, DirectionLimit, FailureCase, Margins, WIND_TOLERANCE, envelope};
pub use curve::{CurveRow, EnvironmentCurve, EnvironmentLevel};
pub use error::CapabilityError;
pub use loads::{CoefficientLoads, CoefficientTable, LoadModel};

#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
