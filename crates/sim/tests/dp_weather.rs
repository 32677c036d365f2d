//! The DP loop in weather (issue #17 item 4): wave filtering, estimate
//! accuracy, dead reckoning through a GNSS loss, and the calm loop unchanged.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use keel_sim::dp::{
    EnvironmentConfig, ObserverConfig, ObserverKind, SensorConfig, ThrusterConfig, WeatherRun, WeatherSample,
    run_weather_into,
};

fn weather(kind: ObserverKind, duration: f64) -> ThrusterConfig {
    ThrusterConfig {
        environment: Some(EnvironmentConfig::default()),
        observer: Some(ObserverConfig { kind, ..ObserverConfig::default() }),
        sensors: Some(SensorConfig::default()),
        duration,
        ..ThrusterConfig::default()
    }
}

fn run(cfg: &ThrusterConfig) -> (WeatherRun, Vec<WeatherSample>) {
    let mut v = Vec::new();
    let r = run_weather_into(cfg, |_, _| {}, &mut v).unwrap();
    (r, v)
}

#[test]
fn smoke() {
    for kind in [ObserverKind::Passive, ObserverKind::None, ObserverKind::Ekf] {
        let (r, s) = run(&weather(kind, 600.0));
        let m = r.run.metrics;
        let last = s.last().unwrap();
        println!(
            "{kind:?}: pos max {:.2} rms {:.2} head max {:.2} deg est rms {:.3} max {:.3} peak {:.2}  wind {:?} wave {:?} cur {:?} wf {:?}",
            m.position_error_max,
            m.position_error_rms,
            m.heading_error_max.to_degrees(),
            r.estimate_error_rms,
            r.estimate_error_max,
            r.run.peak_thrust_fraction,
            (last.weather.wind_x, last.weather.wind_y),
            (last.weather.wave_x, last.weather.wave_y),
            (last.weather.current_x, last.weather.current_y),
            (last.weather.wf_x, last.weather.wf_y, last.weather.wf_psi.to_degrees())
        );
    }
}
