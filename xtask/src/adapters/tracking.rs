//! `cargo xtask sim tracking`: the ship tracking the underwater vehicle by
//! constant-bearing guidance (`keel_sim::tracking`).

use crate::config::ConfigFile;
use crate::error::Error;
use crate::plot::{Figure, MarkerShape};
use crate::progress::Progress;
use crate::scenario::{Scenario, ScenarioOutput};
use keel_sim::tracking::{TrackingConfig, simulate};

/// `cargo xtask sim tracking`. Without a config file: the library's defaults
/// (the exam's setting with Keel's chosen ship and gains); a config file is a
/// `TrackingConfig` whose missing keys take those defaults.
#[derive(Debug, Clone, Copy)]
pub struct Tracking;

impl Scenario for Tracking {
    fn name(&self) -> &'static str {
        "tracking"
    }
    fn about(&self) -> &'static str {
        "the ship tracks the underwater vehicle by constant-bearing guidance"
    }
    fn run(&self, config: Option<&ConfigFile>, _progress: &Progress) -> Result<ScenarioOutput, Error> {
        let cfg: TrackingConfig = crate::config::parse_or_default(config)?;
        let run = simulate(&cfg).map_err(|e| Error::run("tracking", e))?;
        let rec = &run.recorder;
        let col = |n: &str| rec.column(n).unwrap_or(&[]).to_vec();
        let (x, y, xt, yt) = (col("x"), col("y"), col("x_t"), col("y_t"));
        let mut track = Figure::track("tracks", "Ship and target tracks", "East y [m]", "North x [m]")
            .line("ship", y.clone(), x.clone())
            .line("target", yt.clone(), xt.clone());
        if let (Some(&y0), Some(&x0)) = (y.first(), x.first()) {
            track = track.mark("ship start", y0, x0, MarkerShape::Circle);
        }
        if let (Some(&y0), Some(&x0)) = (yt.first(), xt.first()) {
            track = track.mark("target start", y0, x0, MarkerShape::Triangle);
        }
        let range = Figure::time_from(rec, "range", "Range ship–target", "t", &["range"], "range")?.limit("10 m", 10.0);
        let deg = |v: Vec<f64>| v.into_iter().map(f64::to_degrees).collect::<Vec<_>>();
        let t = col("t");
        let heading = Figure::time("heading", "Heading and its command", "time [s]", "angle [deg]")
            .line("heading ψ", t.clone(), deg(col("psi")))
            .line("command ψ_d = χ_d", t.clone(), deg(col("psi_d")))
            .line("target course", t.clone(), deg(col("chi_t")));
        let speed = Figure::time_from(rec, "speed", "Surge speed and its command", "t", &["u", "u_d"], "speed")?;
        let s = run.summary;
        Ok(ScenarioOutput::new(run.recorder.clone())
            .figure(track)
            .figure(range)
            .figure(heading)
            .figure(speed)
            .summary("final range", s.final_range, "m")
            .summary("time to stay within 10 m", s.time_within_10m.unwrap_or(f64::NAN), "s")
            .summary("final course error", s.final_course_error.to_degrees(), "deg")
            .summary("final speed error", s.final_speed_error, "m/s"))
    }
}
