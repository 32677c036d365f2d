//! Writing sentences: the inverse of [`crate::parse`] for `GGA`, `VTG`,
//! `HDT`, `THS` and `ZDA`, framed as `$<talker><type>,<fields>*hh` with the
//! XOR checksum of NMEA 0183 §5.3 (no trailing line break).
//!
//! Each writer takes the same struct the reader returns, so `parse(write(x))`
//! gives `x` back to the stated resolution (tested):
//! - time of day to 1 ms (`hhmmss.sss`), rounded, carrying into minutes and
//!   hours (a time that rounds to 24:00:00 is written 00:00:00);
//! - latitude and longitude to 1e-7 arc-minute (`ddmm.mmmmmmm`, about 0.2 mm),
//!   more than the standard's usual 4 decimals, as survey receivers send;
//! - heights, HDOP and speeds to 1e-3 (m, -, kn and km/h), courses and
//!   headings to 1e-3 degree, wrapped into `[0°, 360°)`.
//!
//! These sentences stay below [`crate::MAX_LEN`] but may exceed the
//! standard's 82 characters (a full-precision GGA is about 90).
//!
//! Bad input is refused with a [`WriteError`] naming the field: a non-finite
//! number, a latitude outside ±90° or a longitude outside ±180°, a fix quality
//! above 9, a negative HDOP or speed. An absent (`None`) field is written
//! empty.

use crate::parse::{Gga, Hdt, KNOT, Talker, Ths, ThsMode, UtcTime, Vtg, Zda, checksum};
use std::fmt::Write as _;

/// Why a sentence was not written.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum WriteError {
    /// A number is NaN or infinite.
    #[error("{field} is not finite ({value})")]
    NotFinite {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A number is outside the range the sentence can carry.
    #[error("{field} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// Its value (in the unit of the struct field: rad, m, m/s, -).
        value: f64,
        /// Smallest value accepted.
        min: f64,
        /// Largest value accepted.
        max: f64,
    },
}

fn finite(field: &'static str, value: f64) -> Result<f64, WriteError> {
    if value.is_finite() { Ok(value) } else { Err(WriteError::NotFinite { field, value }) }
}

fn within(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64, WriteError> {
    let v = finite(field, value)?;
    if (min..=max).contains(&v) { Ok(v) } else { Err(WriteError::OutOfRange { field, value: v, min, max }) }
}

/// `$body*hh`.
fn frame(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body.as_bytes()))
}

/// `hhmmss.sss`, or nothing for `None`.
fn time(out: &mut String, t: Option<&UtcTime>) -> Result<(), WriteError> {
    let Some(t) = t else { return Ok(()) };
    within("time.second", t.second, 0.0, 60.9994)?;
    if t.hour > 23 || t.minute > 59 {
        let value = f64::from(t.hour) * 100.0 + f64::from(t.minute);
        return Err(WriteError::OutOfRange { field: "time", value, min: 0.0, max: 2359.0 });
    }
    if t.second >= 60.0 {
        // A leap second: written as it is, no carry.
        let _ = write!(out, "{:02}{:02}{:06.3}", t.hour, t.minute, t.second);
        return Ok(());
    }
    let ms = (t.seconds_of_day() * 1000.0).round() as u64 % 86_400_000;
    let (h, m, s) = (ms / 3_600_000, ms / 60_000 % 60, ms % 60_000);
    let _ = write!(out, "{h:02}{m:02}{:02}.{:03}", s / 1000, s % 1000);
    Ok(())
}

/// `[d]ddmm.mmmmmmm,H` for an angle in radians, `width` degree digits.
fn angle(
    out: &mut String,
    field: &'static str,
    a: Option<f64>,
    max_deg: f64,
    hemi: [char; 2],
) -> Result<(), WriteError> {
    let Some(a) = a else {
        out.push(',');
        return Ok(());
    };
    let deg = within(field, a.to_degrees(), -max_deg, max_deg)?;
    let units = (deg.abs() * 60.0 * 1e7).round() as u64;
    let (d, rest) = (units / 600_000_000, units % 600_000_000);
    let width = if max_deg > 90.0 { 3 } else { 2 };
    let _ =
        write!(out, "{d:0width$}{:02}.{:07},{}", rest / 10_000_000, rest % 10_000_000, hemi[usize::from(deg < 0.0)]);
    Ok(())
}

fn opt3(out: &mut String, field: &'static str, v: Option<f64>) -> Result<(), WriteError> {
    if let Some(v) = v {
        let _ = write!(out, "{:.3}", finite(field, v)?);
    }
    Ok(())
}

fn non_negative3(out: &mut String, field: &'static str, v: Option<f64>) -> Result<(), WriteError> {
    if let Some(v) = v {
        let _ = write!(out, "{:.3}", within(field, v, 0.0, f64::MAX)?);
    }
    Ok(())
}

/// Degrees in `[0, 360)` to 1e-3, from radians (any finite angle, wrapped).
fn degrees(out: &mut String, field: &'static str, a: Option<f64>) -> Result<(), WriteError> {
    if let Some(a) = a {
        let milli = (finite(field, a)?.to_degrees().rem_euclid(360.0) * 1000.0).round() as u64 % 360_000;
        let _ = write!(out, "{}.{:03}", milli / 1000, milli % 1000);
    }
    Ok(())
}

/// `GGA` (GNSS fix data): time, latitude, longitude, quality, satellites,
/// HDOP, altitude (m, `M`), geoid separation (m, `M`); the differential age
/// and station fields are left empty.
///
/// ```
/// use keel_nmea::{Gga, Sentence, Talker, parse, write};
///
/// let fix = Gga { time: None, lat: Some(0.5), lon: Some(-0.2), quality: 1, satellites: Some(9),
///                 hdop: Some(0.8), altitude: Some(12.5), geoid_separation: Some(0.0) };
/// let text = write::gga(Talker::Gps, &fix).unwrap();
/// let Sentence::Gga(back) = parse(&text).unwrap().sentence else { unreachable!() };
/// assert!((back.lat.unwrap() - 0.5).abs() < 1e-10);
/// assert_eq!(back.altitude, Some(12.5));
/// ```
///
/// # Errors
/// [`WriteError`] naming the field (see the module doc).
pub fn gga(talker: Talker, g: &Gga) -> Result<String, WriteError> {
    let mut b = format!("{}GGA,", talker.code());
    time(&mut b, g.time.as_ref())?;
    b.push(',');
    angle(&mut b, "latitude", g.lat, 90.0, ['N', 'S'])?;
    b.push(',');
    angle(&mut b, "longitude", g.lon, 180.0, ['E', 'W'])?;
    let q = within("quality", f64::from(g.quality), 0.0, 9.0)?;
    let _ = write!(b, ",{q},");
    if let Some(n) = g.satellites {
        let _ = write!(b, "{n:02}");
    }
    b.push(',');
    non_negative3(&mut b, "hdop", g.hdop)?;
    b.push(',');
    opt3(&mut b, "altitude", g.altitude)?;
    b.push_str(",M,");
    opt3(&mut b, "geoid separation", g.geoid_separation)?;
    b.push_str(",M,,");
    Ok(frame(&b))
}

/// `VTG` (course and speed over ground): true and magnetic course (degrees),
/// speed in knots and in km/h (both from the one speed in m/s), mode.
///
/// # Errors
/// [`WriteError`] naming the field.
pub fn vtg(talker: Talker, v: &Vtg) -> Result<String, WriteError> {
    let mut b = format!("{}VTG,", talker.code());
    degrees(&mut b, "course (true)", v.course_true)?;
    b.push_str(",T,");
    degrees(&mut b, "course (magnetic)", v.course_magnetic)?;
    b.push_str(",M,");
    non_negative3(&mut b, "speed", v.speed.map(|s| s / KNOT))?;
    b.push_str(",N,");
    non_negative3(&mut b, "speed", v.speed.map(|s| s * 3.6))?;
    b.push_str(",K,");
    if let Some(m) = v.mode {
        b.push(char::from(m));
    }
    Ok(frame(&b))
}

/// `HDT` (true heading, degrees, `T`).
///
/// # Errors
/// [`WriteError::NotFinite`] for the heading.
pub fn hdt(talker: Talker, h: &Hdt) -> Result<String, WriteError> {
    let mut b = format!("{}HDT,", talker.code());
    degrees(&mut b, "heading", Some(h.heading))?;
    b.push_str(",T");
    Ok(frame(&b))
}

/// `THS` (true heading, degrees, and mode `A`/`E`/`M`/`S`/`V`).
///
/// # Errors
/// [`WriteError::NotFinite`] for the heading.
pub fn ths(talker: Talker, t: &Ths) -> Result<String, WriteError> {
    let mut b = format!("{}THS,", talker.code());
    degrees(&mut b, "heading", t.heading)?;
    b.push(',');
    b.push(match t.mode {
        ThsMode::Autonomous => 'A',
        ThsMode::Estimated => 'E',
        ThsMode::Manual => 'M',
        ThsMode::Simulator => 'S',
        ThsMode::Invalid => 'V',
    });
    Ok(frame(&b))
}

/// `ZDA` (time, day, month, four-digit year, local zone hours and minutes).
///
/// # Errors
/// [`WriteError`] for the time, a date outside 1–31 / 1–12 / 0–9999, or a
/// zone beyond ±13 h 59 min.
pub fn zda(talker: Talker, z: &Zda) -> Result<String, WriteError> {
    let mut b = format!("{}ZDA,", talker.code());
    time(&mut b, z.time.as_ref())?;
    b.push(',');
    if let Some(d) = z.date {
        within("date.day", f64::from(d.day), 1.0, 31.0)?;
        within("date.month", f64::from(d.month), 1.0, 12.0)?;
        within("date.year", f64::from(d.year), 0.0, 9999.0)?;
        let _ = write!(b, "{:02},{:02},{:04}", d.day, d.month, d.year);
    } else {
        b.push_str(",,");
    }
    b.push(',');
    if let Some(zm) = z.zone_minutes {
        within("zone_minutes", f64::from(zm), -839.0, 839.0)?;
        let sign = if zm < 0 { "-" } else { "" };
        let _ = write!(b, "{sign}{:02},{:02}", zm.unsigned_abs() / 60, zm.unsigned_abs() % 60);
    } else {
        b.push(',');
    }
    Ok(frame(&b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::{Date, Sentence, parse};

    fn back(text: &str) -> Sentence {
        match parse(text) {
            Ok(m) => m.sentence,
            Err(e) => panic!("{text}: {e}"),
        }
    }

    #[test]
    fn writes_what_the_reader_reads() {
        let t = UtcTime { hour: 23, minute: 59, second: 59.9996 };
        let g = Gga {
            time: Some(t),
            lat: Some((-63.0f64 - 0.5 / 60.0).to_radians()),
            lon: Some(179.999_999f64.to_radians()),
            quality: 4,
            satellites: Some(7),
            hdop: Some(0.61),
            altitude: Some(-3.25),
            geoid_separation: None,
        };
        let text = gga(Talker::Gnss, &g).unwrap();
        assert!(
            text.starts_with("$GNGGA,000000.000,6300.5000000,S,17959.9999400,E,4,07,0.610,-3.250,M,,M,,*"),
            "{text}"
        );
        let Sentence::Gga(r) = back(&text) else { panic!() };
        assert!((r.lat.unwrap() - g.lat.unwrap()).abs() < 1e-11);
        assert!((r.lon.unwrap() - g.lon.unwrap()).abs() < 1e-11);
        assert_eq!((r.quality, r.satellites, r.altitude, r.geoid_separation), (4, Some(7), Some(-3.25), None));
        // Rounding carries: 12:59:59.9996 → 13:00:00.000.
        let Sentence::Gga(r) = back(
            &gga(Talker::Gps, &Gga { time: Some(UtcTime { hour: 12, minute: 59, second: 59.9996 }), ..g }).unwrap(),
        ) else {
            panic!()
        };
        assert_eq!(r.time, Some(UtcTime { hour: 13, minute: 0, second: 0.0 }));

        let v = Vtg { course_true: Some(-1e-7), course_magnetic: None, speed: Some(3.0), mode: Some(b'A') };
        let text = vtg(Talker::Gps, &v).unwrap();
        let Sentence::Vtg(r) = back(&text) else { panic!() };
        // −1e-7 rad wraps to 359.99999°, which rounds to 360.000 and is written 0.000.
        assert_eq!(r.course_true, Some(0.0));
        assert!((r.speed.unwrap() - 3.0).abs() < 1e-3 * KNOT);
        let Sentence::Hdt(r) = back(&hdt(Talker::GyroNorthSeeking, &Hdt { heading: 4.0 }).unwrap()) else { panic!() };
        assert!((r.heading - 4.0).abs() < 1e-5);
        let th = Ths { heading: Some(1.0), mode: ThsMode::Estimated };
        let Sentence::Ths(r) = back(&ths(Talker::IntegratedNavigation, &th).unwrap()) else { panic!() };
        assert_eq!(r.mode, ThsMode::Estimated);
        let z = Zda { time: Some(t), date: Some(Date { year: 2026, month: 12, day: 16 }), zone_minutes: Some(-90) };
        let Sentence::Zda(r) = back(&zda(Talker::Gps, &z).unwrap()) else { panic!() };
        assert_eq!((r.date, r.zone_minutes), (z.date, Some(-90)));
    }

    #[test]
    fn refuses_what_it_cannot_write() {
        let g = Gga {
            time: None,
            lat: Some(2.0),
            lon: None,
            quality: 1,
            satellites: None,
            hdop: None,
            altitude: None,
            geoid_separation: None,
        };
        assert!(matches!(gga(Talker::Gps, &g), Err(WriteError::OutOfRange { field: "latitude", .. })));
        let g = Gga { lat: None, altitude: Some(f64::NAN), ..g };
        assert!(matches!(gga(Talker::Gps, &g), Err(WriteError::NotFinite { field: "altitude", .. })));
        let g = Gga { altitude: None, quality: 10, ..g };
        assert!(matches!(gga(Talker::Gps, &g), Err(WriteError::OutOfRange { field: "quality", .. })));
        // Control: the same fix with a valid quality writes.
        assert!(gga(Talker::Gps, &Gga { quality: 0, ..g }).is_ok());
        let v = Vtg { course_true: None, course_magnetic: None, speed: Some(-1.0), mode: None };
        assert!(vtg(Talker::Gps, &v).is_err());
        assert!(hdt(Talker::Gps, &Hdt { heading: f64::INFINITY }).is_err());
    }
}
