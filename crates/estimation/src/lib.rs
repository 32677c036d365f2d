//! # keel-estimation
//!
//! State estimation for Keel (being built): a discrete Kalman filter over
//! fixed-size matrices, the INS aided by GNSS of Problem 1 (eq. (1)–(12)), the
//! heading and gyro-bias observer of eq. (14)–(15), body-velocity
//! reconstruction (eq. (28)–(32)) and seeded sensor simulation.
//!
//! It depends on keel-math only among Keel's crates.
#![deny(missing_docs)]
