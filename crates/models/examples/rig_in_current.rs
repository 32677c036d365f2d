//! Run the drilling rig in a current and write its motion as CSV to stdout.
//!
//! The free rig (no thrust) starts at rest at the origin heading north and is
//! carried by a constant ocean current: the 6-DOF model of
//! `keel_models::rig::Rig::state_derivative` (relative-velocity current, eq.
//! (38)–(40) of the exam guide) integrated with keel-math's RK4 at
//! `h = 0.5 s`. Relative to the water the rig is at rest, so its velocity over
//! ground approaches the current's while it is accelerated over its surge and
//! sway time constants (about 100 s).
//!
//! ```sh
//! cargo run -p keel-models --example rig_in_current                 # 0.5 m/s towards 30°, 600 s
//! cargo run -p keel-models --example rig_in_current -- 1.0 90 1200 > drift.csv
//! cargo run -p keel-models --example rig_in_current -- 0.5 30 600 my_rig.toml
//! ```
//!
//! Arguments: current speed (m/s), the direction it flows towards (degrees
//! clockwise from north), duration (s), and optionally a rig TOML file in the
//! layout of `crates/models/data/rig-full.toml` (default: the built-in
//! `rig-full`). Rows every 10 s: `t [s]`, `north [m]`, `east [m]`,
//! `psi [rad]`, `u [m/s]`, `v [m/s]`, `r [rad/s]`.

use keel_math::integrate::rk4_step;
use keel_models::current::Current;
use keel_models::rig::Rig;
use nalgebra::{SVector, Vector6};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, default: f64| args.get(i).map_or(Ok(default), |s| s.parse::<f64>());
    let (speed, towards_deg, duration) = (num(0, 0.5)?, num(1, 30.0)?, num(2, 600.0)?);
    let rig = match args.get(3) {
        Some(path) => Rig::from_toml_str(&std::fs::read_to_string(path)?)?,
        None => Rig::builtin("rig-full")?,
    };
    let current = Current::from_speed_direction(speed, towards_deg.to_radians())?;
    let vc = current.velocity_n();
    eprintln!("{}: current {:.2} m/s towards {towards_deg}° = [{:.3}, {:.3}] m/s NED", rig.name(), speed, vc[0], vc[1]);

    let h = 0.5;
    let steps = (duration / h).round() as usize;
    let tau = Vector6::zeros();
    let mut x = SVector::<f64, 12>::zeros();
    println!("t [s],north [m],east [m],psi [rad],u [m/s],v [m/s],r [rad/s]");
    for k in 0..=steps {
        let t = k as f64 * h;
        if k % 20 == 0 {
            println!("{t},{:.4},{:.4},{:.6},{:.5},{:.5},{:.3e}", x[0], x[1], x[5], x[6], x[7], x[11]);
        }
        // Check the derivative once per step (a typed error, e.g. gimbal lock),
        // then integrate; rk4_step's closure itself cannot fail.
        rig.state_derivative(&x, &tau, &vc)?;
        x = rk4_step(|_, s| rig.state_derivative(s, &tau, &vc).unwrap_or_else(|_| SVector::repeat(f64::NAN)), t, &x, h);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(format!("the state left the finite range at t = {t} s").into());
        }
    }
    Ok(())
}
