//! `cargo xtask sim <dp|ins|tracking>`: the interface a closed-loop scenario
//! implements to be run from the command line and included in the report, and
//! the plumbing that writes its CSV files and figures.
//!
//! The scenarios themselves live in `keel_sim` (shared with the checks and the
//! integration tests); here each gets a small adapter implementing
//! [`Scenario`]: parse its config, run it with a progress bar, and say which
//! figures and summary numbers to show. Until a scenario is wired in, its name
//! is registered as [`NotBuilt`] and running it is a clear error.
//!
//! Wiring one in (here `dp`, assuming `keel_sim::dp` offers a serde `Config`
//! with `Default` and a `run` returning a `Recorder`) is an adapter plus one
//! line in [`SCENARIOS`] (`&Dp` in place of its `NotBuilt` entry):
//!
//! ```ignore
//! struct Dp;
//! impl Scenario for Dp {
//!     fn name(&self) -> &'static str { "dp" }
//!     fn about(&self) -> &'static str { "DP station keeping of the rig in a current" }
//!     fn run(&self, config: Option<&ConfigFile>, progress: &Progress) -> Result<ScenarioOutput, Error> {
//!         let cfg: keel_sim::dp::Config = crate::config::parse_or_default(config)?;
//!         let rec = keel_sim::dp::run(&cfg, |k, n| { progress.set_length(n); progress.set_position(k) })
//!             .map_err(|e| Error::run("dp", e))?;
//!         let xy = Figure::track_from(&rec, "xy", "Rig track", "y", "x", "rig")?
//!             .mark("set-point", 0.0, 0.0, MarkerShape::Cross);
//!         let thrust = Figure::time_from(&rec, "thrust", "Thrust", "t", &["f1", "f2", "f3", "f4"], "thrust")?
//!             .limit("limit", cfg.f_max);
//!         Ok(ScenarioOutput::new(rec).figure(xy).figure(thrust).summary("position error RMS", 0.4, "m"))
//!     }
//! }
//! ```

use crate::config::ConfigFile;
use crate::error::Error;
use crate::plot::{Figure, Rendered};
use crate::progress::Progress;
use keel_sim::Recorder;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One number of a scenario's summary, e.g. ("position error RMS", 0.42, "m").
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// What it is.
    pub name: String,
    /// Its value, in `unit`.
    pub value: f64,
    /// SI unit (or "-" for a ratio).
    pub unit: String,
}

/// What a scenario run produced.
#[derive(Debug, Clone, Default)]
pub struct ScenarioOutput {
    /// Named recordings, each written as `<name>.csv` (e.g. "signals" at the
    /// control rate, "gnss" at the measurement rate).
    pub recordings: Vec<(String, Recorder)>,
    /// Figures to render (`<figure name>.png` and `.svg`).
    pub figures: Vec<Figure>,
    /// Numbers for the summary printed at the end and shown in the report.
    pub summary: Vec<Summary>,
}

impl ScenarioOutput {
    /// An output whose one recording is `rec`, written as `signals.csv`.
    pub fn new(rec: Recorder) -> Self {
        Self { recordings: vec![("signals".into(), rec)], ..Self::default() }
    }

    /// Adds another recording, written as `<name>.csv`.
    pub fn recording(mut self, name: &str, rec: Recorder) -> Self {
        self.recordings.push((name.into(), rec));
        self
    }

    /// Adds a figure.
    pub fn figure(mut self, fig: Figure) -> Self {
        self.figures.push(fig);
        self
    }

    /// Adds a summary number.
    pub fn summary(mut self, name: &str, value: f64, unit: &str) -> Self {
        self.summary.push(Summary { name: name.into(), value, unit: unit.into() });
        self
    }
}

/// A closed-loop scenario that `cargo xtask sim` and `cargo xtask report` can run.
pub trait Scenario: Sync {
    /// The command-line name: `dp`, `ins` or `tracking`.
    fn name(&self) -> &'static str;
    /// One line saying what it simulates.
    fn about(&self) -> &'static str;
    /// Whether it is wired in (the report skips the ones that are not).
    fn available(&self) -> bool {
        true
    }
    /// Runs with the given config (`None`: the defaults, i.e. the exam's
    /// setting), reporting progress in whatever unit suits (steps, runs).
    ///
    /// # Errors
    /// [`Error::Config`] for a bad config, [`Error::Run`] if the run fails,
    /// [`Error::Plot`] if a figure cannot be built from the recording.
    fn run(&self, config: Option<&ConfigFile>, progress: &Progress) -> Result<ScenarioOutput, Error>;
}

/// A registered name whose scenario is not built yet.
#[derive(Debug, Clone, Copy)]
pub struct NotBuilt {
    name: &'static str,
    about: &'static str,
}

impl Scenario for NotBuilt {
    fn name(&self) -> &'static str {
        self.name
    }
    fn about(&self) -> &'static str {
        self.about
    }
    fn available(&self) -> bool {
        false
    }
    fn run(&self, _config: Option<&ConfigFile>, _progress: &Progress) -> Result<ScenarioOutput, Error> {
        Err(Error::NotBuilt(self.name.into()))
    }
}

/// Every scenario, in command-line order. Wire one in by replacing its
/// `NotBuilt` entry with the adapter (`&Dp`).
static SCENARIOS: [&dyn Scenario; 3] = [&crate::adapters::Dp, &crate::adapters::Ins, &crate::adapters::Tracking];

/// Every scenario.
pub fn registry() -> &'static [&'static dyn Scenario] {
    &SCENARIOS
}

/// The scenario called `name`.
pub fn find(name: &str) -> Option<&'static dyn Scenario> {
    registry().iter().copied().find(|s| s.name() == name)
}

/// The names, for the command line's list of possible values.
pub fn names() -> Vec<&'static str> {
    registry().iter().map(|s| s.name()).collect()
}

/// The files one run wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// One CSV file per recording.
    pub csv: Vec<PathBuf>,
    /// The rendered figures.
    pub figures: Vec<Rendered>,
}

/// Writes every recording as CSV (header `name [unit]`) and renders every
/// figure as PNG and SVG into `dir`, creating it.
///
/// # Errors
/// [`Error::Io`] if a file cannot be written, [`Error::Plot`] for a figure.
pub fn write_outputs(out: &ScenarioOutput, dir: &Path) -> Result<Written, Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut csv = Vec::new();
    for (name, rec) in &out.recordings {
        let path = dir.join(format!("{name}.csv"));
        let file = std::fs::File::create(&path).map_err(|e| Error::io(&path, e))?;
        rec.write_csv(std::io::BufWriter::new(file)).map_err(|e| Error::io(&path, e))?;
        csv.push(path);
    }
    let figures = out.figures.iter().map(|f| f.render(dir)).collect::<Result<_, _>>()?;
    Ok(Written { csv, figures })
}

/// A number for a person: four significant-ish digits, scientific when tiny or huge.
pub fn fmt_value(v: f64) -> String {
    if v == 0.0 || (1e-3..1e5).contains(&v.abs()) { format!("{v:.4}") } else { format!("{v:.3e}") }
}

/// The summary as aligned text lines.
pub fn summary_table(summary: &[Summary]) -> String {
    let w = summary.iter().map(|s| s.name.chars().count()).max().unwrap_or(0);
    let mut s = String::new();
    for row in summary {
        let _ = writeln!(s, "  {:<w$}  {:>12} {}", row.name, fmt_value(row.value), row.unit);
    }
    s
}

/// `cargo xtask sim NAME [--config FILE] [--out DIR]`: runs the scenario and
/// writes its files to `out` (default `out/sim/NAME/`), then prints the summary.
///
/// # Errors
/// Any [`Error`]; an unknown name is [`Error::NotBuilt`]-like (the command line
/// already restricts names to the registry).
pub fn sim(name: &str, config: Option<&Path>, out: Option<&Path>) -> Result<Written, Error> {
    let scenario = find(name).ok_or_else(|| Error::NotBuilt(name.into()))?;
    run_and_write(scenario, config, out)
}

/// [`sim`] for a given scenario.
///
/// # Errors
/// As [`sim`].
pub fn run_and_write(scenario: &dyn Scenario, config: Option<&Path>, out: Option<&Path>) -> Result<Written, Error> {
    let name = scenario.name();
    if !scenario.available() {
        return Err(Error::NotBuilt(name.into()));
    }
    let cfg = config.map(ConfigFile::read).transpose()?;
    let dir = out.map_or_else(|| Path::new("out").join("sim").join(name), Path::to_path_buf);
    let progress = Progress::new(name, 0);
    let output = scenario.run(cfg.as_ref(), &progress);
    progress.finish();
    let output = output?;
    let written = write_outputs(&output, &dir)?;
    println!("{name}: {}", scenario.about());
    print!("{}", summary_table(&output.summary));
    println!(
        "wrote {} CSV file(s) and {} figure(s) (PNG + SVG) to {}",
        written.csv.len(),
        written.figures.len(),
        dir.display()
    );
    Ok(written)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::plot::MarkerShape;

    /// A tiny scenario standing in for the real ones: a damped oscillator.
    pub(crate) struct Toy;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct ToyConfig {
        duration: f64,
    }

    impl Default for ToyConfig {
        fn default() -> Self {
            Self { duration: 10.0 }
        }
    }

    impl Scenario for Toy {
        fn name(&self) -> &'static str {
            "toy"
        }
        fn about(&self) -> &'static str {
            "a damped oscillator"
        }
        fn run(&self, config: Option<&ConfigFile>, progress: &Progress) -> Result<ScenarioOutput, Error> {
            let cfg: ToyConfig = crate::config::parse_or_default(config)?;
            if cfg.duration <= 0.0 {
                let file = config.map_or_else(|| ConfigFile::from_text("defaults", ""), Clone::clone);
                return Err(file.invalid("duration", format!("must be positive, got {} s", cfg.duration)).into());
            }
            let runner = keel_sim::Runner::new(0.01, cfg.duration).map_err(|e| Error::run("toy", e))?;
            progress.set_length(runner.steps() as u64);
            let mut rec = Recorder::new(&[("t", "s"), ("x", "m"), ("v", "m/s")]);
            let mut err = None;
            runner.run([1.0_f64, 0.0], |k, t, s| {
                err = err.take().or(rec.push(&[t, s[0], s[1]]).err());
                let a = -s[0] - 0.4 * s[1];
                *s = [s[0] + 0.01 * s[1], s[1] + 0.01 * a];
                progress.set_position(k as u64 + 1);
            });
            if let Some(e) = err {
                return Err(Error::run("toy", e));
            }
            let peak = rec.column("x").map_or(0.0, |x| x.iter().fold(0.0_f64, |m, v| m.max(v.abs())));
            let xt = Figure::time_from(&rec, "states", "Oscillator", "t", &["x"], "position")?.limit("limit", 1.0);
            let ph = Figure::track_from(&rec, "phase", "Phase plane", "x", "v", "trajectory")?.mark(
                "origin",
                0.0,
                0.0,
                MarkerShape::Cross,
            );
            Ok(ScenarioOutput::new(rec).figure(xt).figure(ph).summary("peak |x|", peak, "m"))
        }
    }

    #[test]
    fn toy_writes_csv_and_figures() {
        let dir = tempfile::tempdir().unwrap();
        let out = Toy.run(None, &Progress::hidden()).unwrap();
        let w = write_outputs(&out, dir.path()).unwrap();
        let csv = std::fs::read_to_string(&w.csv[0]).unwrap();
        assert!(csv.starts_with("t [s],x [m],v [m/s]\n"), "{}", &csv[..40]);
        assert_eq!(csv.lines().count(), 1001);
        assert_eq!(w.figures.len(), 2);
        assert!(std::fs::metadata(&w.figures[1].svg).unwrap().len() > 1000);
        assert!(summary_table(&out.summary).contains("peak |x|"));
    }

    #[test]
    fn toy_rejects_bad_config() {
        let bad = ConfigFile::from_text("toy.toml", "duration = -1.0\n");
        let e = Toy.run(Some(&bad), &Progress::hidden()).unwrap_err();
        assert_eq!(e.to_string(), "toy.toml: key `duration`: must be positive, got -1 s");
        let bad = ConfigFile::from_text("toy.toml", "duration = \"long\"\n");
        let e = Toy.run(Some(&bad), &Progress::hidden()).unwrap_err();
        assert!(e.to_string().starts_with("toy.toml:1:12: key `duration`: invalid type"), "{e}");
    }

    #[test]
    fn sim_reads_the_config_file_and_writes_to_out() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("toy.toml");
        std::fs::write(&cfg, "duration = 2.0\n").unwrap();
        let out = dir.path().join("o");
        let w = run_and_write(&Toy, Some(&cfg), Some(&out)).unwrap();
        assert_eq!(w.csv, vec![out.join("signals.csv")]);
        assert_eq!(std::fs::read_to_string(&w.csv[0]).unwrap().lines().count(), 201);
        assert!(out.join("states.png").is_file() && out.join("phase.svg").is_file());
        std::fs::write(&cfg, "[duration]\n").unwrap();
        let e = run_and_write(&Toy, Some(&cfg), Some(&out)).unwrap_err().to_string();
        assert!(e.contains("toy.toml:1:1: key `duration`: invalid type"), "{e}");
        let missing = dir.path().join("missing.toml");
        assert!(matches!(run_and_write(&Toy, Some(&missing), Some(&out)), Err(Error::Config(_))));
    }

    #[test]
    fn unbuilt_scenarios_say_so() {
        assert_eq!(names(), ["dp", "ins", "tracking"]);
        for s in registry().iter().filter(|s| !s.available()) {
            let e = sim(s.name(), None, Some(Path::new("/nonexistent"))).unwrap_err();
            assert!(matches!(e, Error::NotBuilt(_)));
            assert!(e.to_string().contains("not built yet"), "{e}");
        }
        assert!(find("nope").is_none());
    }
}
