//! A ship tracking an underwater vehicle by constant-bearing guidance (being built).
