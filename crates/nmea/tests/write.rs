//! Writing then reading gives the values back to the writer's stated
//! resolution, for any valid input (proptest).
#![allow(clippy::unwrap_used, clippy::panic)]

use keel_nmea::{Gga, Hdt, Sentence, Talker, UtcTime, Vtg, parse, write};
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// GGA: latitude and longitude to 1e-7 arc-minute (≈ 3e-11 rad, half a
    /// step of rounding), altitude to 0.5 mm, time to 0.5 ms; the checksum
    /// is valid (the reader accepts the line).
    #[test]
    fn gga_round_trips(lat in -FRAC_PI_2..FRAC_PI_2, lon in -PI..PI, alt in -500.0..9000.0f64,
                       sod in 0.0..86_399.0f64, q in 0u8..10) {
        let second = sod % 60.0;
        let t = UtcTime { hour: (sod / 3600.0) as u8, minute: (sod / 60.0 % 60.0) as u8, second };
        let g = Gga { time: Some(t), lat: Some(lat), lon: Some(lon), quality: q, satellites: Some(12),
                      hdop: Some(0.9), altitude: Some(alt), geoid_separation: Some(40.0) };
        let text = write::gga(Talker::Gnss, &g).unwrap();
        prop_assert!(text.len() <= keel_nmea::MAX_LEN);
        let Sentence::Gga(r) = parse(&text).unwrap().sentence else { panic!() };
        let step = (1e-7 / 60.0f64).to_radians();
        prop_assert!((r.lat.unwrap() - lat).abs() <= 0.51 * step + 1e-15);
        prop_assert!((r.lon.unwrap() - lon).abs() <= 0.51 * step + 1e-15);
        prop_assert!((r.altitude.unwrap() - alt).abs() <= 5.1e-4);
        let dt = (r.time.unwrap().seconds_of_day() - t.seconds_of_day() + 43_200.0).rem_euclid(86_400.0) - 43_200.0;
        prop_assert!(dt.abs() <= 5.1e-4, "{dt}");
        prop_assert_eq!(r.quality, q);
    }

    /// VTG and HDT: course and heading to 5e-4° (wrapped), speed to 5e-4 kn.
    #[test]
    fn vtg_and_hdt_round_trip(course in -10.0..10.0f64, speed in 0.0..30.0f64, heading in -10.0..10.0f64) {
        let Sentence::Vtg(v) = parse(&write::vtg(Talker::Gps, &Vtg { course_true: Some(course), course_magnetic: None,
            speed: Some(speed), mode: Some(b'A') }).unwrap()).unwrap().sentence else { panic!() };
        let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
        prop_assert!(wrap(v.course_true.unwrap() - course).abs() <= 5.1e-4f64.to_radians());
        prop_assert!((v.speed.unwrap() - speed).abs() <= 5.1e-4 * 1852.0 / 3600.0);
        let Sentence::Hdt(h) = parse(&write::hdt(Talker::GyroNorthSeeking, &Hdt { heading }).unwrap()).unwrap().sentence
            else { panic!() };
        prop_assert!((0.0..2.0 * PI).contains(&h.heading));
        prop_assert!(wrap(h.heading - heading).abs() <= 5.1e-4f64.to_radians());
    }
}
