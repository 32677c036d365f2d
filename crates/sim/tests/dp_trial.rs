//! The DP loop in weather as a DNV-ST-0111 Level 3 trial (issue #18 item 3):
//! with gusts and waves off (the sea's mean drift kept as a constant load),
//! the time-domain limit found by keel-capability's bisection tends to the
//! quasi-static one on the same loads and thrusters; with them on it is not
//! above it beyond noise. Short runs, a few directions, 1 m/s tolerance.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use keel_capability::dynamic::{Criteria, DynamicAnalysis};
use keel_capability::vessel::exam_rig_loads;
use keel_capability::{Capability, EnvironmentCurve, FailureCase, Margins};
use keel_models::thruster::ThrusterLayout;
use keel_sim::dp::{EnvironmentConfig, ObserverConfig, SensorConfig, ThrusterConfig, WeatherTrial};
use nalgebra::Vector3;

const DIRECTIONS: [f64; 3] = [0.0, 45.0, 90.0];

fn trial(gusts: bool, waves: bool, duration: f64) -> WeatherTrial {
    let base = ThrusterConfig {
        environment: Some(EnvironmentConfig { gusts, waves, wave_components: 100, ..EnvironmentConfig::default() }),
        observer: Some(ObserverConfig::default()),
        sensors: Some(SensorConfig::default()),
        ..ThrusterConfig::default()
    };
    WeatherTrial::new(base, duration).unwrap()
}

fn static_limits() -> Vec<f64> {
    let loads = exam_rig_loads(Vector3::zeros()).unwrap();
    let cap = Capability::new(
        &ThrusterLayout::exam2018(),
        &[1.0; 4],
        &Margins::default(),
        loads,
        EnvironmentCurve::st0111_level1(),
    )
    .unwrap();
    let mut alloc = cap.allocator(&FailureCase::intact()).unwrap();
    DIRECTIONS.iter().map(|&d| cap.limit(&mut alloc, d).unwrap().wind_mps).collect()
}

fn dynamic_limits(t: &WeatherTrial, criteria: Criteria) -> Vec<f64> {
    let a = DynamicAnalysis::new(EnvironmentCurve::st0111_level1(), criteria, &[1], 1.0).unwrap();
    DIRECTIONS.iter().map(|&d| a.limit(t, &FailureCase::intact(), d, &|| {}).unwrap().limit.wind_mps).collect()
}

/// Gusts and waves off, 1500 s runs: the time-domain limit is within 2 m/s
/// (the bisection tolerance plus the slow approach to saturation) of the
/// quasi-static one and never above it by more than the tolerance. With a
/// wide footprint (50 m, 30°) only saturation stops the loop.
#[test]
fn steady_time_domain_limit_tends_to_the_quasi_static_one() {
    let stat = static_limits();
    let wide = Criteria { radius_m: 50.0, heading_deg: 30.0 };
    let dynamic = dynamic_limits(&trial(false, false, 1500.0), wide);
    for ((d, s), t) in DIRECTIONS.iter().zip(&stat).zip(&dynamic) {
        println!("direction {d:>4}°: quasi-static {s:.2} m/s, time-domain (steady) {t:.2} m/s, gap {:.2}", s - t);
        assert!(t - s <= 1.0, "{d}°: time-domain {t} above quasi-static {s}");
        assert!(s - t <= 2.0, "{d}°: time-domain {t} far below quasi-static {s}");
    }
}

/// Gusts and waves on (one seed, 900 s runs, default 5 m / 3° criteria):
/// the limit is not above the quasi-static one beyond the 1 m/s tolerance;
/// the gap per direction is printed.
#[test]
fn weather_limit_is_not_above_the_quasi_static_one() {
    let stat = static_limits();
    let dynamic = dynamic_limits(&trial(true, true, 900.0), Criteria::default());
    for ((d, s), t) in DIRECTIONS.iter().zip(&stat).zip(&dynamic) {
        println!("direction {d:>4}°: quasi-static {s:.2} m/s, time-domain (weather) {t:.2} m/s, gap {:.2}", s - t);
        assert!(t - s <= 1.0, "{d}°: time-domain {t} above quasi-static {s}");
    }
}
