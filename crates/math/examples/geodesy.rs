//! Where is a GNSS fix in my local NED frame, and how wrong is flat Earth?
//!
//! Converts geodetic points (degrees, metres) to North-East-Down coordinates
//! about the first point, by the exact route through ECEF
//! (`keel_math::geodesy::LocalNed`) and by the flat-Earth approximation
//! (`keel_math::geodesy::FlatEarth`), and prints both with their difference.
//!
//! ```sh
//! cargo run -p keel-math --example geodesy                       # built-in points
//! cargo run -p keel-math --example geodesy -- 63.44,10.40,0 63.45,10.42,5
//! ```
//!
//! Each argument is `lat,lon,height` (degrees north, degrees east, metres
//! above the ellipsoid); the first is the origin.

use keel_math::geodesy::{FlatEarth, Llh, LocalNed};

fn parse(arg: &str) -> Result<Llh, String> {
    let v: Vec<f64> = arg
        .split(',')
        .map(|s| s.trim().parse::<f64>().map_err(|e| format!("`{arg}`: {e}")))
        .collect::<Result<_, _>>()?;
    let [lat, lon, h] = v[..] else {
        return Err(format!("`{arg}`: expected lat,lon,height"));
    };
    Llh::from_degrees(lat, lon, h).map_err(|e| format!("`{arg}`: {e}"))
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // Trondheimsfjorden: an origin and points 100 m, 2 km and 20 km away.
    let default = ["63.4400,10.4000,0", "63.4409,10.4000,0", "63.4500,10.4300,10", "63.6000,10.6000,0"];
    let points: Vec<Llh> = if args.is_empty() {
        default.iter().map(|s| parse(s)).collect::<Result<_, _>>()?
    } else {
        args.iter().map(|s| parse(s)).collect::<Result<_, _>>()?
    };
    let Some((origin, rest)) = points.split_first() else {
        return Err("give at least one point".into());
    };
    let exact = LocalNed::new(*origin);
    let flat = FlatEarth::new(*origin).map_err(|e| e.to_string())?;
    println!("origin {:.6}° N {:.6}° E {:.1} m", origin.lat().to_degrees(), origin.lon().to_degrees(), origin.height());
    println!(
        "{:>12} {:>12} {:>10} | {:>12} {:>12} {:>10} | {:>10}",
        "N (m)", "E (m)", "D (m)", "flat N", "flat E", "flat D", "|diff| (m)"
    );
    for p in rest {
        let a = exact.llh_to_ned(p);
        let b = flat.llh_to_ned(p);
        println!(
            "{:>12.3} {:>12.3} {:>10.3} | {:>12.3} {:>12.3} {:>10.3} | {:>10.4}",
            a[0],
            a[1],
            a[2],
            b[0],
            b[1],
            b[2],
            (a - b).norm()
        );
    }
    Ok(())
}
