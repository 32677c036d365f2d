//! Design a heading autopilot for your own ship and check its poles.
//!
//! From the first-order Nomoto model `T ṙ + r = K δ` of your ship and the
//! closed loop you want (natural frequency `ω₀`, damping `ζ`), prints the PD
//! gains of `keel_control::heading::pd_gains`, the closed-loop poles found by
//! linearising the loop numerically (`keel_control::analysis`), the designed
//! poles, and a 30° course change simulated with `HeadingPd` and a rudder
//! limit.
//!
//! ```sh
//! cargo run -p keel-control --example heading_autopilot                   # T = 50 s, K = 0.1 1/s
//! cargo run -p keel-control --example heading_autopilot -- 30 0.05 0.08 0.9
//! ```
//!
//! Arguments: `T` (s), `K` (1/s), then optionally `ω₀` (rad/s, default 0.1)
//! and `ζ` (default 1).

use keel_control::{analysis, heading};
use keel_math::ssa;
use nalgebra::Vector2;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args().skip(1).map(|s| s.parse::<f64>()).collect::<Result<_, _>>()?;
    let get = |i: usize, default: f64| args.get(i).copied().unwrap_or(default);
    let (t, k, omega0, zeta) = (get(0, 50.0), get(1, 0.1), get(2, 0.1), get(3, 1.0));
    let (kp, kd) = heading::pd_gains(t, k, omega0, zeta)?;
    println!("Nomoto T = {t} s, K = {k} 1/s; asked for ω₀ = {omega0} rad/s, ζ = {zeta}");
    println!("gains: Kp = {kp:.4} rad/rad, Kd = {kd:.4} rad·s/rad");

    // Closed loop x = [ψ, r] about ψ_d = 0: ψ̇ = r, ṙ = (K δ − r)/T, δ = −Kp ψ − Kd r.
    let f = |x: &Vector2<f64>| {
        let delta = -kp * ssa(x[0]) - kd * x[1];
        Vector2::new(x[1], (k * delta - x[1]) / t)
    };
    let poles = analysis::closed_loop_poles(f, &Vector2::zeros(), &Vector2::new(0.1, 0.01))?;
    let designed = analysis::second_order_poles(omega0, zeta);
    for (p, d) in poles.iter().zip(&designed) {
        let (w, z) = analysis::omega_zeta(*p);
        println!("pole {:+.5} {:+.5}i rad/s (ωn {w:.4}, ζ {z:.3}); designed {:+.5} {:+.5}i", p.re, p.im, d.re, d.im);
    }
    println!("worst relative pole mismatch: {:.2e}", analysis::pole_mismatch(&designed, &poles));

    // A 30° course change, rudder limited to 35°, sampled at 0.1 s.
    let h = 0.1;
    let mut ap = heading::HeadingPd::new(t, k, omega0, zeta, h)?.with_rudder_limit(35f64.to_radians())?;
    let (psi_d, mut psi, mut r) = (30f64.to_radians(), 0.0_f64, 0.0_f64);
    let (mut peak, mut t90) = (0.0_f64, None);
    for step in 0..(600.0 / h) as usize {
        let delta = ap.update(psi, r, psi_d, 0.0)?;
        // Exact discretization of the first-order yaw-rate lag over one step.
        let a = (-h / t).exp();
        let r_next = a * r + (1.0 - a) * k * delta;
        psi += h * 0.5 * (r + r_next);
        r = r_next;
        peak = peak.max(psi);
        if t90.is_none() && psi >= 0.9 * psi_d {
            t90 = Some((step + 1) as f64 * h);
        }
    }
    println!(
        "30° step: 90 % reached at {} s, overshoot {:.2} %, final error {:.3}°",
        t90.map_or("never".into(), |v| format!("{v:.1}")),
        100.0 * (peak - psi_d).max(0.0) / psi_d,
        (psi - psi_d).to_degrees()
    );
    Ok(())
}
