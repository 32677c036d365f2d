//! Read an NMEA 0183 log and print what it holds.
//!
//! Walks a log with `keel_nmea::Reader` and prints how many sentences of
//! each type it parsed, the first and last position fix, the heading range,
//! and the reader's counted skips (bad checksums, malformed fields, unknown
//! talkers or types) with the first one.
//!
//! ```sh
//! cargo run -p keel-nmea --example log_stats                  # a short built-in log
//! cargo run -p keel-nmea --example log_stats -- nav.log
//! some_receiver | cargo run -p keel-nmea --example log_stats -- -
//! ```
//!
//! Argument: a log file, or `-` for standard input.

use std::collections::BTreeMap;
use std::io::Read;

use keel_nmea::{Reader, Sentence};

/// A few seconds of a gyro and a GNSS receiver, with one corrupted checksum
/// and one sentence type the reader does not know.
const BUILTIN: &str = "\
$GPZDA,120000.00,16,12,2026,00,00*67
$GPGGA,120000.00,6326.4000,N,01024.0000,E,1,09,0.8,12.1,M,40.2,M,,*58
$HEHDT,45.1,T*1F
$GPVTG,44.8,T,,M,3.9,N,7.2,K,A*3A
$GPGGA,120001.00,6326.4008,N,01024.0017,E,1,09,0.8,12.0,M,40.2,M,,*56
$HEHDT,45.3,T*1C
$GPGSV,3,1,09,01,40,083,46,02,17,308,41*74
$GPGGA,120002.00,6326.4016,N,01024.0034,E,1,09,0.8,12.2,M,40.2,M,,*59
$HEHDT,45.6,T*18
$GPRMC,120002.00,A,6326.4016,N,01024.0034,E,3.9,44.9,161226,,,A*6E
";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let log: Vec<u8> = match std::env::args().nth(1).as_deref() {
        Some("-") => {
            let mut buf = Vec::new();
            std::io::stdin().read_to_end(&mut buf)?;
            buf
        }
        Some(path) => std::fs::read(path)?,
        None => BUILTIN.as_bytes().to_vec(),
    };
    let mut reader = Reader::new();
    let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
    let (mut first_fix, mut last_fix) = (None, None);
    let (mut hdg_min, mut hdg_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for msg in reader.read(&log) {
        let name = match msg.sentence {
            Sentence::Gga(g) => {
                if let (true, Some(lat), Some(lon)) = (g.has_fix(), g.lat, g.lon) {
                    first_fix.get_or_insert((lat, lon));
                    last_fix = Some((lat, lon));
                }
                "GGA"
            }
            Sentence::Rmc(_) => "RMC",
            Sentence::Vtg(_) => "VTG",
            Sentence::Hdt(h) => {
                (hdg_min, hdg_max) = (hdg_min.min(h.heading), hdg_max.max(h.heading));
                "HDT"
            }
            Sentence::Ths(_) => "THS",
            Sentence::Zda(_) => "ZDA",
        };
        *counts.entry(name).or_default() += 1;
    }
    let s = reader.stats();
    println!("{} lines: {} parsed, {} blank, {} skipped", s.lines, s.parsed, s.blank, s.skipped());
    for (name, n) in &counts {
        println!("  {name}: {n}");
    }
    let deg = |(lat, lon): (f64, f64)| format!("{:.6}° N, {:.6}° E", lat.to_degrees(), lon.to_degrees());
    if let (Some(a), Some(b)) = (first_fix, last_fix) {
        println!("first fix {}; last fix {}", deg(a), deg(b));
    }
    if hdg_min <= hdg_max {
        println!("true heading between {:.1}° and {:.1}°", hdg_min.to_degrees(), hdg_max.to_degrees());
    }
    println!(
        "skips: {} bad checksum, {} malformed, {} unknown talker, {} unknown type",
        s.bad_checksum, s.malformed, s.unknown_talker, s.unknown_type
    );
    if let Some((line, reason)) = &s.first_skip {
        println!("first skip: line {line}: {reason}");
    }
    Ok(())
}
