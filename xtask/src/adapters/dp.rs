//! `cargo xtask sim dp`: DP station keeping through the thrusters, the
//! scenario of `keel_sim::dp::run_thrusters`.

use super::rms;
use crate::config::ConfigFile;
use crate::error::Error;
use crate::plot::{Figure, MarkerShape};
use crate::progress::Progress;
use crate::scenario::{Scenario, ScenarioOutput};
use keel_sim::dp::{DpError, Failure, SetpointChange, ThrusterConfig, run_thrusters};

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
            failure: Some(Failure { time: 1200.0, thruster: 1 }),
            duration: 1800.0,
            ..ThrusterConfig::default()
        }
    }
}

fn col<'a>(rec: &'a keel_sim::Recorder, name: &str) -> Result<&'a [f64], Error> {
    rec.column(name).ok_or_else(|| Error::run("dp", format!("recording has no signal `{name}`")))
}

/// Angles (rad) made continuous (no jumps at ±π) and converted to degrees.
fn unwrapped_deg(v: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    let mut acc = v.first().copied().unwrap_or(0.0);
    for (k, a) in v.iter().enumerate() {
        if k > 0 {
            acc += keel_math::ssa(a - v[k - 1]);
        }
        out.push(acc.to_degrees());
    }
    out
}

fn scaled(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

impl Scenario for Dp {
    fn name(&self) -> &'static str {
        "dp"
    }
    fn about(&self) -> &'static str {
        "DP station keeping of the rig in a current with four azimuth thrusters"
    }
    fn run(&self, config: Option<&ConfigFile>, progress: &Progress) -> Result<ScenarioOutput, Error> {
        let cfg: ThrusterConfig = match config {
            Some(c) => c.parse()?,
            None => Self::preset(),
        };
        let run = run_thrusters(&cfg, |k, n| {
            progress.set_length(n);
            progress.set_position(k);
        })
        .map_err(|e| match e {
            DpError::Config { key, problem } => {
                let file = config.cloned().unwrap_or_else(|| ConfigFile::from_text("defaults", ""));
                Error::Config(file.invalid(&key, problem))
            }
            e => Error::run("dp", e),
        })?;
        let rec = &run.recorder;
        let t = col(rec, "t")?.to_vec();
        let deg = 180.0 / std::f64::consts::PI;

        let mut track = Figure::track("track", "Rig track and set-points", "East y [m]", "North x [m]")
            .line("rig position", col(rec, "y")?.to_vec(), col(rec, "x")?.to_vec())
            .line("reference model η_d", col(rec, "y_d")?.to_vec(), col(rec, "x_d")?.to_vec())
            .mark("start", cfg.eta0[1], cfg.eta0[0], MarkerShape::Circle)
            .mark("set-point", cfg.setpoint[1], cfg.setpoint[0], MarkerShape::Cross);
        for sp in &cfg.setpoints {
            let name = format!("set-point from {:.0} s", sp.time);
            track = track.mark(&name, sp.setpoint[1], sp.setpoint[0], MarkerShape::Cross);
        }
        let end = t.last().copied().unwrap_or(0.0);
        let mut pos_err =
            Figure::time("position_error", "Position error η − η_d (NED)", "time [s]", "position error [m]")
                .line("north e_x", t.clone(), col(rec, "e_x")?.to_vec())
                .line("east e_y", t.clone(), col(rec, "e_y")?.to_vec());
        let mut head_err = Figure::time("heading_error", "Heading error ψ − ψ_d", "time [s]", "heading error [deg]")
            .line("heading error", t.clone(), scaled(col(rec, "e_psi")?, deg));
        let n = run.f_max.len();
        let mut thrust = Figure::time("thrust", "Thrust per azimuth K|n|n", "time [s]", "thrust [kN]");
        let mut azimuth = Figure::time("azimuth", "Azimuth angles α_i (unwrapped)", "time [s]", "azimuth angle [deg]");
        for i in 1..=n {
            thrust = thrust.line(&format!("thruster {i}"), t.clone(), scaled(col(rec, &format!("f{i}"))?, 1e-3));
            azimuth = azimuth.line(&format!("thruster {i}"), t.clone(), unwrapped_deg(col(rec, &format!("a{i}"))?));
        }
        let f_max = run.f_max.iter().copied().fold(0.0, f64::max);
        thrust = thrust.limit("limit F_max", f_max * 1e-3);
        if let Some(f) = cfg.failure {
            let label = format!("thruster {} failed", f.thruster);
            for fig in [&mut pos_err, &mut head_err, &mut thrust, &mut azimuth] {
                *fig = fig.clone().shade(&label, f.time, end.max(f.time));
            }
        }
        let ex = col(rec, "e_x")?;
        let ey = col(rec, "e_y")?;
        let pe = ex.iter().zip(ey).map(|(a, b)| a.hypot(*b));
        Ok(ScenarioOutput::new(run.recorder.clone())
            .figure(track)
            .figure(pos_err)
            .figure(head_err)
            .figure(thrust)
            .figure(azimuth)
            .summary("position error RMS", rms(pe), "m")
            .summary("position error max", run.position_error_max, "m")
            .summary("heading error RMS", run.heading_error_rms.to_degrees(), "deg")
            .summary("heading error max", run.heading_error_max.to_degrees(), "deg")
            .summary("peak thrust use (actual / F_max)", run.peak_thrust_fraction, "-")
            .summary("peak allocated thrust / F_max", run.peak_command_fraction, "-")
            .summary("roll max", run.roll_max.to_degrees(), "deg")
            .summary("pitch max", run.pitch_max.to_degrees(), "deg"))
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
        let short = ConfigFile::from_text("dp.toml", "duration = 50.0\nh = 0.5\n");
        let out = Dp.run(Some(&short), &Progress::hidden()).unwrap();
        assert_eq!(out.figures.len(), 5);
        assert!(out.summary.iter().any(|s| s.name == "position error RMS"));
    }
}
