//! `cargo xtask sim dp`: DP station keeping through the thrusters, the
//! scenario of `keel_sim::dp::run_thrusters_into`.

use super::series;
use crate::config::ConfigFile;
use crate::error::Error;
use crate::plot::{Figure, MarkerShape};
use crate::progress::Progress;
use crate::scenario::{FIGURE_SAMPLES, Recording, Scenario, ScenarioOutput};
use keel_sim::dp::{DpError, Failures, SetpointChange, ThrusterConfig, ThrusterSample, run_thrusters_into};
use keel_sim::{CsvSink, Decimated, SimError, Sink};
use std::io::Write;

/// `cargo xtask sim dp`.
#[derive(Debug, Clone, Copy)]
pub struct Dp;

impl Dp {
    /// Without a config file: the exam's setting (exam2018 rig, four
    /// azimuths, 0.5 m/s current, constrained allocation) for 1800 s with a
    /// set-point change at 600 s (10 m north, 5 m west, 15° to starboard) and
    /// thruster 1 failing at 1200 s. A config file is a full
    /// `ThrusterConfig`; keys it leaves out take the library's defaults (plain
    /// station keeping, no set-point change, no failure).
    pub fn preset() -> ThrusterConfig {
        ThrusterConfig {
            setpoints: vec![SetpointChange { time: 600.0, setpoint: [10.0, -5.0, 15f64.to_radians()] }],
            failure: Failures::one(1200.0, 1),
            duration: 1800.0,
            ..ThrusterConfig::default()
        }
    }
}

/// The figure series: every sample's azimuths made continuous (no jumps at
/// ±π) at the full rate, then thinned to a bounded series.
struct FigureSeries {
    kept: Decimated<ThrusterSample>,
    last: Option<ThrusterSample>,
    unwrapped: [f64; keel_allocation::MAX_THRUSTERS],
}

impl Sink<ThrusterSample> for FigureSeries {
    fn record(&mut self, s: &ThrusterSample) -> Result<(), SimError> {
        for i in 0..s.thrusters {
            self.unwrapped[i] = match &self.last {
                Some(prev) => self.unwrapped[i] + keel_math::ssa(s.azimuth[i] - prev.azimuth[i]),
                None => s.azimuth[i],
            };
        }
        self.last = Some(*s);
        let mut u = *s;
        u.azimuth = self.unwrapped;
        self.kept.record(&u)
    }
}

impl Scenario for Dp {
    fn name(&self) -> &'static str {
        "dp"
    }
    fn about(&self) -> &'static str {
        "DP station keeping of the rig in a current with four azimuth thrusters"
    }
    fn stream(
        &self,
        config: Option<&ConfigFile>,
        progress: &Progress,
        recording: Recording,
        csv: &mut dyn Write,
    ) -> Result<ScenarioOutput, Error> {
        let cfg: ThrusterConfig = match config {
            Some(c) => c.parse()?,
            None => Self::preset(),
        };
        let csv = CsvSink::new::<ThrusterSample>(csv, cfg.layout().len(), recording.every)
            .map_err(|e| Error::run("dp", e))?;
        let figure = FigureSeries {
            kept: Decimated::new(FIGURE_SAMPLES),
            last: None,
            unwrapped: [0.0; keel_allocation::MAX_THRUSTERS],
        };
        let mut sinks = (csv, figure);
        let run = run_thrusters_into(
            &cfg,
            |k, n| {
                progress.set_length(n);
                progress.set_position(k);
            },
            &mut sinks,
        )
        .map_err(|e| match e {
            DpError::Config { key, problem } => {
                let file = config.cloned().unwrap_or_else(|| ConfigFile::from_text("defaults", ""));
                Error::Config(file.invalid(&key, problem))
            }
            e => Error::run("dp", e),
        })?;
        let s = sinks.1.kept.samples();
        let t = series(s, |s| s.rig.t);

        let mut track = Figure::track("track", "Rig track and set-points", "East y [m]", "North x [m]")
            .line("rig position", series(s, |s| s.rig.y), series(s, |s| s.rig.x))
            .line("reference model η_d", series(s, |s| s.rig.y_d), series(s, |s| s.rig.x_d))
            .mark("start", cfg.eta0[1], cfg.eta0[0], MarkerShape::Circle)
            .mark("set-point", cfg.setpoint[1], cfg.setpoint[0], MarkerShape::Cross);
        for sp in &cfg.setpoints {
            let name = format!("set-point from {:.0} s", sp.time);
            track = track.mark(&name, sp.setpoint[1], sp.setpoint[0], MarkerShape::Cross);
        }
        let end = t.last().copied().unwrap_or(0.0);
        let mut pos_err =
            Figure::time("position_error", "Position error η − η_d (NED)", "time [s]", "position error [m]")
                .line("north e_x", t.clone(), series(s, |s| s.rig.e_x))
                .line("east e_y", t.clone(), series(s, |s| s.rig.e_y));
        let mut head_err = Figure::time("heading_error", "Heading error ψ − ψ_d", "time [s]", "heading error [deg]")
            .line("heading error", t.clone(), series(s, |s| s.rig.e_psi.to_degrees()));
        let mut thrust = Figure::time("thrust", "Thrust per azimuth K|n|n", "time [s]", "thrust [kN]");
        let mut azimuth = Figure::time("azimuth", "Azimuth angles α_i (unwrapped)", "time [s]", "azimuth angle [deg]");
        for i in 0..run.f_max.len() {
            let name = format!("thruster {}", i + 1);
            thrust = thrust.line(&name, t.clone(), series(s, |s| s.thrust[i] * 1e-3));
            azimuth = azimuth.line(&name, t.clone(), series(s, |s| s.azimuth[i].to_degrees()));
        }
        let f_max = run.f_max.iter().copied().fold(0.0, f64::max);
        thrust = thrust.limit("limit F_max", f_max * 1e-3);
        for f in &cfg.failure.0 {
            let label = format!("thruster {} failed", f.thruster);
            for fig in [&mut pos_err, &mut head_err, &mut thrust, &mut azimuth] {
                *fig = fig.clone().shade(&label, f.time, end.max(f.time));
            }
        }
        let m = run.metrics;
        Ok(ScenarioOutput::default()
            .figure(track)
            .figure(pos_err)
            .figure(head_err)
            .figure(thrust)
            .figure(azimuth)
            .summary("position error RMS", m.position_error_rms, "m")
            .summary("position error max", m.position_error_max, "m")
            .summary("heading error RMS", m.heading_error_rms.to_degrees(), "deg")
            .summary("heading error max", m.heading_error_max.to_degrees(), "deg")
            .summary("peak thrust use (actual / F_max)", run.peak_thrust_fraction, "-")
            .summary("peak allocated thrust / F_max", run.peak_command_fraction, "-")
            .summary("roll max", m.roll_max.to_degrees(), "deg")
            .summary("pitch max", m.pitch_max.to_degrees(), "deg"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_config_names_the_key() {
        let bad = ConfigFile::from_text("dp.toml", "[failure]\ntime = 10.0\nthruster = 7\n");
        let e = Dp.run(Some(&bad), &Progress::hidden()).unwrap_err().to_string();
        assert!(e.starts_with("dp.toml: key `failure.thruster`: must be 1 to 4"), "{e}");
        let bad = ConfigFile::from_text("dp.toml", "allocator = \"magic\"\n");
        let e = Dp.run(Some(&bad), &Progress::hidden()).unwrap_err().to_string();
        assert!(e.starts_with("dp.toml:1:13: key `allocator`"), "{e}");
        let bad = ConfigFile::from_text("dp.toml", "duration = 0.0\n");
        let e = Dp.run(Some(&bad), &Progress::hidden()).unwrap_err().to_string();
        assert!(e.starts_with("dp.toml: key `duration`"), "{e}");
        let short = ConfigFile::from_text("dp.toml", "duration = 50.0\nh = 0.5\n");
        let out = Dp.run(Some(&short), &Progress::hidden()).unwrap();
        assert_eq!(out.figures.len(), 5);
        assert!(out.summary.iter().any(|s| s.name == "position error RMS"));
        let csv = String::from_utf8(out.recordings[0].1.clone()).unwrap();
        assert_eq!(csv.lines().count(), 101);
        assert!(csv.lines().next().unwrap().ends_with("a4 [rad],f_max [N]"));
    }

    /// Unwrapping before thinning: an azimuth turning steadily through ±π
    /// draws as a straight ramp, without a 360° jump.
    #[test]
    fn azimuths_are_unwrapped_at_the_full_rate() {
        let mut f =
            FigureSeries { kept: Decimated::new(8), last: None, unwrapped: [0.0; keel_allocation::MAX_THRUSTERS] };
        let cfg = ThrusterConfig { duration: 1.0, ..ThrusterConfig::default() };
        let (_, samples) = keel_sim::dp::run_thrusters(&cfg, |_, _| {}).unwrap();
        let mut s = samples[0];
        for k in 0..100 {
            s.azimuth[0] = keel_math::ssa(3.0 + 0.1 * f64::from(k));
            f.record(&s).unwrap();
        }
        let kept = f.kept.samples();
        for w in kept.windows(2) {
            let step = (w[1].azimuth[0] - w[0].azimuth[0]) / f.kept.stride() as f64;
            assert!((step - 0.1).abs() < 1e-9, "{step}");
        }
    }
}
