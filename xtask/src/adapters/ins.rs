//! `cargo xtask sim ins`: the INS/GNSS scenario of `keel_sim::ins`.

use super::{diff, rms};
use crate::config::ConfigFile;
use crate::error::Error;
use crate::plot::{Figure, MarkerShape};
use crate::progress::Progress;
use crate::scenario::{Scenario, ScenarioOutput};
use keel_sim::ins::{InsScenario, Outlier};

/// `cargo xtask sim ins`.
#[derive(Debug, Clone, Copy)]
pub struct Ins;

impl Ins {
    /// Without a config file: the exam's setting (100 Hz IMU and compass,
    /// 1 Hz GNSS) with a 60 s GNSS outage and a 30 m outlier to look at. A
    /// config file is a full `InsScenario`; keys it leaves out take the
    /// library's defaults (no outage, no outlier).
    pub fn preset() -> InsScenario {
        InsScenario {
            outage: Some([150.0, 210.0]),
            outlier: Some(Outlier { time: 90.0, offset: [30.0, -20.0, 0.0] }),
            ..InsScenario::default()
        }
    }
}

impl Scenario for Ins {
    fn name(&self) -> &'static str {
        "ins"
    }
    fn about(&self) -> &'static str {
        "INS aided by GNSS with a GNSS outage and an outlier; heading observer"
    }
    fn run(&self, config: Option<&ConfigFile>, _progress: &Progress) -> Result<ScenarioOutput, Error> {
        let sc: InsScenario = match config {
            Some(c) => c.parse()?,
            None => Self::preset(),
        };
        let run = sc.run().map_err(|e| Error::run("ins", e))?;
        let rec = &run.recorder;
        let t = run.signal("t").to_vec();
        let mut err_fig = Figure::time("position_error", "Position error with ±3σ", "time [s]", "position error [m]");
        for (axis, label) in [("n", "North"), ("e", "East")] {
            let err = diff(run.signal(&format!("phat_{axis}")), run.signal(&format!("p_{axis}")));
            let sd = run.signal(&format!("sd_p_{axis}"));
            let lower = sd.iter().map(|s| -3.0 * s).collect();
            let upper = sd.iter().map(|s| 3.0 * s).collect();
            err_fig = err_fig.band(&format!("±3σ {label}"), t.clone(), lower, upper);
            err_fig = err_fig.line(&format!("error {label}"), t.clone(), err);
        }
        let track = Figure::track("track", "Track: truth and estimate", "East [m]", "North [m]")
            .line_from(rec, "truth", "p_e", "p_n")?
            .line_from(rec, "estimate", "phat_e", "phat_n")?
            .mark("start", run.signal("p_e")[0], run.signal("p_n")[0], MarkerShape::Circle);
        let heading_err: Vec<f64> = run
            .signal("psi_hat")
            .iter()
            .zip(run.signal("psi"))
            .map(|(e, p)| keel_math::ssa(e - p).to_degrees())
            .collect();
        let heading = Figure::time(
            "heading_error",
            "Heading observer: estimate minus truth (wrapped)",
            "time [s]",
            "heading error [deg]",
        )
        .line("observer", t.clone(), heading_err);
        let mut bias = Figure::time_from(rec, "gyro_bias", "Gyro bias estimate", "t", &["bgyro_hat"], "gyro bias")?
            .limit("true bias", sc.gyro_bias);
        if let Some([a, b]) = sc.outage {
            err_fig = err_fig.shade("GNSS outage", a, b);
            bias = bias.shade("GNSS outage", a, b);
        }
        let pos_err = run.signal("pos_err");
        let in_window =
            |lo: f64, hi: f64| t.iter().zip(pos_err).filter(move |(t, _)| **t >= lo && **t < hi).map(|x| *x.1);
        let mut out = ScenarioOutput::new(run.recorder.clone())
            .figure(err_fig)
            .figure(track)
            .figure(heading)
            .figure(bias)
            .summary("position error RMS (whole run)", rms(pos_err.iter().copied()), "m");
        if let Some([a, b]) = sc.outage {
            let max_out = in_window(a, b).fold(0.0, f64::max);
            out = out
                .summary("position error RMS before the outage", rms(in_window(20.0, a)), "m")
                .summary("position error max during the outage", max_out, "m")
                .summary(
                    "position error at the end of the outage",
                    in_window(b - 1.0, b).next_back().unwrap_or(f64::NAN),
                    "m",
                )
                .summary("position error RMS from 30 s after the outage", rms(in_window(b + 30.0, f64::INFINITY)), "m");
        }
        let nis: Vec<f64> = run.epochs.iter().filter(|e| e.accepted).map(|e| e.nis).collect();
        let rejected = run.epochs.iter().filter(|e| !e.accepted).count();
        out = out
            .summary("mean NIS of accepted fixes (3 expected)", nis.iter().sum::<f64>() / nis.len().max(1) as f64, "-")
            .summary("GNSS fixes rejected by the gate", rejected as f64, "-");
        Ok(out)
    }
}
