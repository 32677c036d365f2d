//! Filter your own GNSS/IMU log with the INS aided by GNSS.
//!
//! Reads a CSV with one row per IMU sample — `t [s], a_x, a_y, a_z [m/s², body
//! specific force], ψ [rad], gnss_n, gnss_e, gnss_d [m, NED]` with the three
//! GNSS fields empty in rows without a fix — runs `keel_estimation::InsGnss`
//! (eq. (7)–(12) of the exam guide) over it and prints the estimate every
//! 10 s, the GNSS innovations' normalised squared error (NIS) and the
//! estimated accelerometer bias. Lines starting with `#` and the header are
//! skipped; the sample time is taken from the first two rows and must stay
//! constant.
//!
//! ```sh
//! cargo run -p keel-estimation --example ins_gnss_csv                    # the shipped 60 s log
//! cargo run -p keel-estimation --example ins_gnss_csv -- my_log.csv
//! ```
//!
//! The shipped log (`examples/data/ins_gnss.csv`) is synthetic: a ship at
//! 2 m/s in a slow turn with an accelerometer bias of (0.05, −0.03, 0) m/s².
//! For NMEA text, parse it with keel-nmea and map latitude/longitude to NED
//! with `keel_math::geodesy` first.

use keel_estimation::ins::{Mat9, Vec9};
use keel_estimation::{InsGnss, InsGnssConfig};
use nalgebra::Vector3;

/// One row of the log.
struct Row {
    t: f64,
    a_imu: Vector3<f64>,
    psi: f64,
    gnss: Option<Vector3<f64>>,
}

fn parse_row(line_no: usize, line: &str) -> Result<Row, String> {
    let f: Vec<&str> = line.split(',').map(str::trim).collect();
    if f.len() != 8 {
        return Err(format!("line {line_no}: expected 8 fields, found {}", f.len()));
    }
    let num = |i: usize| f[i].parse::<f64>().map_err(|e| format!("line {line_no}, field {}: {e}", i + 1));
    let gnss = if f[5..8].iter().all(|s| s.is_empty()) { None } else { Some(Vector3::new(num(5)?, num(6)?, num(7)?)) };
    Ok(Row { t: num(0)?, a_imu: Vector3::new(num(1)?, num(2)?, num(3)?), psi: num(4)?, gnss })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let text = match std::env::args().nth(1) {
        Some(path) => std::fs::read_to_string(path)?,
        None => include_str!("data/ins_gnss.csv").to_string(),
    };
    let rows: Vec<Row> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#') && !l.starts_with("t_s"))
        .map(|(i, l)| parse_row(i + 1, l))
        .collect::<Result<_, _>>()?;
    let [first, second, ..] = &rows[..] else {
        return Err("the log needs at least two rows".into());
    };
    let h = second.t - first.t;
    let cfg = InsGnssConfig { h, ..InsGnssConfig::default() };
    // Unknown start: position within ~10 m, velocity within ~3 m/s, bias within 0.1 m/s².
    let p0 = Mat9::from_diagonal(&Vec9::from_column_slice(&[100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 0.01, 0.01, 0.01]));
    let mut ins = InsGnss::new(cfg, Vec9::zeros(), p0)?;

    println!("{:>6} {:>10} {:>10} {:>8} {:>8} {:>8}", "t (s)", "N (m)", "E (m)", "vN m/s", "vE m/s", "NIS");
    let (mut nis_sum, mut fixes, mut rejected) = (0.0, 0usize, 0usize);
    for (k, row) in rows.iter().enumerate() {
        if k > 0 && ((row.t - rows[k - 1].t) - h).abs() > 1e-6 * h {
            return Err(
                format!("t = {} s: the sample time changed (the filter runs at a fixed h = {h} s)", row.t).into()
            );
        }
        if k > 0 {
            ins.predict(&rows[k - 1].a_imu, rows[k - 1].psi)?;
        }
        let mut nis = None;
        if let Some(p) = row.gnss {
            let inn = ins.update_gnss(&p)?;
            fixes += 1;
            if inn.accepted {
                nis_sum += inn.nis;
            } else {
                rejected += 1;
            }
            nis = Some(inn.nis);
        }
        if (row.t / 10.0 - (row.t / 10.0).round()).abs() < 1e-9 {
            let (p, v) = (ins.position(), ins.velocity());
            let nis = nis.map_or("-".into(), |x| format!("{x:.2}"));
            println!("{:>6.1} {:>10.2} {:>10.2} {:>8.3} {:>8.3} {:>8}", row.t, p[0], p[1], v[0], v[1], nis);
        }
    }
    let b = ins.bias();
    let accepted = fixes - rejected;
    println!("{} IMU samples at h = {h} s, {fixes} GNSS fixes ({rejected} rejected by the gate)", rows.len());
    println!(
        "mean NIS of accepted fixes {:.2} (χ²(3) mean 3); bias estimate [{:.3}, {:.3}, {:.3}] m/s²",
        nis_sum / accepted.max(1) as f64,
        b[0],
        b[1],
        b[2]
    );
    Ok(())
}
