//! # keel-control
//!
//! Motion control for Keel (being built): the nonlinear DP PD/PID law of
//! eq. (44) with gains by pole placement (eq. (45)–(46)), a feedback-linearizing
//! surge-speed controller (Problem 3a), a Nomoto heading autopilot (3b), and
//! closed-loop eigenvalue analysis. It takes the model matrices it needs as
//! arguments.
//!
//! It depends on keel-math only among Keel's crates.
#![deny(missing_docs)]
