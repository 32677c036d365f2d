//! Follow a waypoint path with lookahead LOS guidance and print the numbers.
//!
//! A ship at constant speed `U` whose course follows the LOS command with a
//! first-order lag `T_χ` (a stand-in for a course autopilot) sails through
//! the waypoints; `keel_guidance::Los` gives the desired course, the
//! cross-track error and the active segment. Printed every 20 s, then the
//! largest cross-track error after each waypoint switch has settled.
//!
//! ```sh
//! cargo run -p keel-guidance --example los_path                     # a 1 km box, Δ = 100 m
//! cargo run -p keel-guidance --example los_path -- 150 0,0 800,200 800,900
//! ```
//!
//! Arguments: the lookahead distance Δ (m), then waypoints `north,east` (m).
//! Fixed: U = 3 m/s, T_χ = 10 s, circle of acceptance 2Δ/3, h = 0.5 s.

use keel_guidance::Los;
use keel_math::ssa;
use nalgebra::Vector2;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lookahead = args.first().map_or(Ok(100.0), |s| s.parse::<f64>())?;
    let mut waypoints = Vec::new();
    for a in args.iter().skip(1) {
        let (n, e) = a.split_once(',').ok_or_else(|| format!("`{a}`: expected north,east"))?;
        waypoints.push(Vector2::new(n.trim().parse::<f64>()?, e.trim().parse::<f64>()?));
    }
    if waypoints.is_empty() {
        waypoints = vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(1000.0, 0.0),
            Vector2::new(1000.0, 1000.0),
            Vector2::new(0.0, 1000.0),
        ];
    }
    let mut los = Los::new(waypoints, lookahead, 2.0 * lookahead / 3.0)?;
    let (u, t_chi, h) = (3.0, 10.0, 0.5);
    // Start 50 m to port of the first leg, heading along it.
    let first_leg = los.waypoints()[1] - los.waypoints()[0];
    let mut chi = first_leg.y.atan2(first_leg.x);
    let mut p = los.waypoints()[0] + 50.0 * Vector2::new(chi.sin(), -chi.cos());

    println!(
        "{:>6} {:>9} {:>9} {:>8} {:>8} {:>9} {:>4}",
        "t (s)", "N (m)", "E (m)", "χ (°)", "χ_d (°)", "e (m)", "leg"
    );
    let (mut worst_settled, mut since_switch, mut leg) = (0.0_f64, 0.0, 0usize);
    let max_steps = (4.0 * 3600.0 / h) as usize;
    for k in 0..max_steps {
        let t = k as f64 * h;
        let cmd = los.update(&p)?;
        if cmd.segment != leg {
            (leg, since_switch) = (cmd.segment, 0.0);
        }
        if since_switch > 6.0 * lookahead / u {
            worst_settled = worst_settled.max(cmd.cross_track.abs());
        }
        if k % 40 == 0 || cmd.finished {
            println!(
                "{t:>6.0} {:>9.1} {:>9.1} {:>8.1} {:>8.1} {:>9.2} {:>4}",
                p.x,
                p.y,
                chi.to_degrees(),
                cmd.chi_d.to_degrees(),
                cmd.cross_track,
                cmd.segment
            );
        }
        if cmd.finished {
            println!("last waypoint reached at t = {t:.0} s");
            break;
        }
        chi = ssa(chi + h / t_chi * ssa(cmd.chi_d - chi));
        p += h * u * Vector2::new(chi.cos(), chi.sin());
        since_switch += h;
    }
    println!("largest |cross-track error| once settled on a leg (after 6Δ/U): {worst_settled:.3} m");
    Ok(())
}
