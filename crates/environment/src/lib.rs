//! # keel-environment
//!
//! The weather a marine craft meets: irregular sea states (wave spectra,
//! directional spreading, seeded realizations), the wave loads they exert on a
//! vessel described by WAMIT data (first-order, mean drift, slowly varying
//! drift), wind (profile, gust spectrum, load coefficients) and current loads.
//!
//! - [`spectrum`]: modified Pierson–Moskowitz, JONSWAP and Torsethaugen
//!   spectra normalised exactly to `H_s`, spectral moments (`H_m0`, `T₁`,
//!   `T_z`), cosⁿ and cos-2s spreading (DNV-RP-C205 §3.5);
//! - [`realization`]: a seeded sum of regular components with a random
//!   frequency in each bin (no repetition period), and `ElevationStepper`,
//!   the allocation-free elevation on a time grid;
//! - [`wind`]: mean-wind profiles, the NPD (Frøya) gust spectrum and a
//!   seeded gust series, Blendermann's coefficients, a MODU-rule estimate for
//!   semi-submersibles;
//! - [`coefficients`]: validated load-coefficient tables per relative angle
//!   (TOML), shared by wind and [`current`] drag loads;
//! - [`components`]: `WaveComponents`, the interface to the wave loads;
//! - [`phasor`]: the rotating phasors (one complex multiply per component
//!   per sample, re-seeded exactly) behind the fixed-grid steppers
//!   ([`wave_loads::HorizontalWaves`], [`wind::GustStepper`]).
//!
//! ```
//! use keel_environment::realization::{ElevationStepper, RealizationSpec, realize};
//! use keel_environment::spectrum::{Jonswap, Normalisation, Spectrum};
//!
//! let sea = Spectrum::Jonswap(Jonswap::new(4.0, 10.0, 3.3, Normalisation::Exact)?);
//! let waves = realize(&sea, &RealizationSpec::long_crested(&sea, 200, 0.0), 1)?;
//! // The realized variance is the spectrum's m0 over the band (≈ Hs²/16).
//! assert!((4.0 * waves.variance().sqrt() - 4.0).abs() < 0.02);
//! let mut zeta = ElevationStepper::new(&waves, 0.0, 0.1)?;
//! let first_minute: Vec<f64> = (0..600).map(|_| zeta.next_elevation()).collect();
//! assert!(first_minute.iter().all(|z| z.abs() < 4.0 * 4.0));
//! # Ok::<(), keel_environment::EnvironmentError>(())
//! ```
//!
//! Conventions: SI units, radians, NED; a wave or wind *direction* is the
//! direction it comes from, measured clockwise from North (or, relative to a
//! vessel, from the bow); a current's velocity is where it flows *to*, as in
//! keel-models. Frequencies ω are circular (rad/s), gust frequencies f in Hz.
//!
//! What it deliberately does not do: no vessel dynamics (keel-models), no
//! control; no file I/O (callers pass strings and numbers).
#![deny(missing_docs)]

pub mod coefficients;
pub mod components;
pub mod current;
pub mod error;
pub mod phasor;
mod quad;
pub mod realization;
pub mod spectrum;
pub mod wave_loads;
pub mod wind;

pub use components::WaveComponents;
pub use error::EnvironmentError;

#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
