//! DP station keeping of the drilling rig: PD/PID through thrust allocation on the 6-DOF model (being built).
