//! Run the target-tracking scenario with your own settings and stream it as CSV.
//!
//! A ship with Nomoto steering and a surge model, heading and speed
//! autopilots, and constant-bearing guidance towards a moving target
//! (`keel_sim::tracking`, the exam guide's Problem 3): the scenario is read
//! from an optional TOML file with the fields of
//! `keel_sim::tracking::TrackingConfig` (keys left out keep their defaults;
//! a wrong key is refused with its name), every N-th step goes to stdout as
//! a CSV row (header `name [unit]`), and the summary goes to stderr.
//!
//! ```sh
//! cargo run -p keel-sim --example tracking_csv > tracking.csv       # defaults, every 5 s
//! cargo run -p keel-sim --example tracking_csv -- my.toml 10 > tracking.csv
//! ```
//!
//! Arguments: a TOML file (or `-` for the defaults) and the row interval N
//! in steps (default 50, i.e. 5 s at h = 0.1 s). A file could hold, e.g.,
//! `duration = 600.0` and `current = [0.2, -0.1]`.

use std::io::Write;

use keel_sim::CsvSink;
use keel_sim::tracking::{TrackingConfig, TrackingSample, configured_law, simulate_into};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg: TrackingConfig = match args.first().map(String::as_str) {
        None | Some("-") => TrackingConfig::default(),
        Some(path) => toml::from_str(&std::fs::read_to_string(path)?)?,
    };
    let every = args.get(1).map_or(Ok(50), |s| s.parse::<usize>())?;
    let mut csv = CsvSink::new::<TrackingSample>(std::io::stdout().lock(), (), every)?;
    let s = simulate_into(&cfg, configured_law(&cfg.guidance)?, &mut csv)?;
    csv.finish()?.flush()?;
    eprintln!("tracking for {} s at h = {} s:", cfg.duration, cfg.h);
    eprintln!(
        "  final range {:.2} m, within 10 m after {}",
        s.final_range,
        s.time_within_10m.map_or("never".into(), |t| format!("{t:.1} s"))
    );
    eprintln!(
        "  final errors: course {:.3}°, heading {:.3}°, speed {:.4} m/s; tail spread {:.3} m",
        s.final_course_error.to_degrees(),
        s.final_heading_error.to_degrees(),
        s.final_speed_error,
        s.tail_spread
    );
    Ok(())
}
