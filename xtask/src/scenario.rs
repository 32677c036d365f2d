//! `cargo xtask sim <dp|ins|tracking|ins3d>`: the interface a closed-loop scenario
//! implements to be run from the command line and included in the report, and
//! the plumbing that writes its CSV file and figures.
//!
//! The scenarios themselves live in `keel_sim` (shared with the checks and the
//! integration tests); here each gets a small adapter implementing
//! [`Scenario`]: parse its config, run it with a progress bar while its typed
//! samples stream to the CSV writer it is handed (a `keel_sim::CsvSink`), and
//! say which figures (from a bounded `keel_sim::Decimated` series) and summary
//! numbers (accumulated on the way) to show. Memory therefore does not grow
//! with the run's length.

use crate::config::ConfigFile;
use crate::error::Error;
use crate::plot::{Figure, Rendered};
use crate::progress::Progress;
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Most samples a figure series keeps (a `keel_sim::Decimated` capacity):
/// the default runs are drawn at full or half rate, a long run thinned evenly.
pub const FIGURE_SAMPLES: usize = 16_384;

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

/// What a scenario run produced besides the CSV it streamed.
#[derive(Debug, Clone, Default)]
pub struct ScenarioOutput {
    /// Recordings held in memory, each written as `<name>.csv` (or `<name>`
    /// when it has an extension, e.g. `sentences.nmea`) by
    /// [`write_outputs`] ([`Scenario::run`] puts the streamed `signals` here).
    pub recordings: Vec<(String, Vec<u8>)>,
    /// Figures to render (`<figure name>.png` and `.svg`).
    pub figures: Vec<Figure>,
    /// Numbers for the summary printed at the end and shown in the report.
    pub summary: Vec<Summary>,
}

impl ScenarioOutput {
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

/// How the signals are recorded: every `every`-th step goes to the CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Recording {
    /// CSV decimation (≥ 1; 1 writes every step).
    pub every: usize,
}

impl Default for Recording {
    fn default() -> Self {
        Self { every: 1 }
    }
}

/// A closed-loop scenario that `cargo xtask sim` and `cargo xtask report` can run.
pub trait Scenario: Sync {
    /// The command-line name: `dp`, `ins` or `tracking`.
    fn name(&self) -> &'static str;
    /// One line saying what it simulates.
    fn about(&self) -> &'static str;
    /// Runs with the given config (`None`: the defaults, i.e. the exam's
    /// setting), reporting progress in whatever unit suits (steps, runs), and
    /// streams the signals as CSV (header `name [unit]`, one row per
    /// `recording.every` steps) to `csv` while it runs.
    ///
    /// # Errors
    /// [`Error::Config`] for a bad config, [`Error::Run`] if the run fails
    /// (or writing `csv` fails), [`Error::Plot`] if a figure cannot be built.
    fn stream(
        &self,
        config: Option<&ConfigFile>,
        progress: &Progress,
        recording: Recording,
        csv: &mut dyn Write,
    ) -> Result<ScenarioOutput, Error>;

    /// [`stream`](Self::stream) into memory: the CSV becomes the output's
    /// `signals` recording (for the report and tests; the defaults are short).
    ///
    /// # Errors
    /// As [`stream`](Self::stream).
    fn run(&self, config: Option<&ConfigFile>, progress: &Progress) -> Result<ScenarioOutput, Error> {
        let mut csv = Vec::new();
        let out = self.stream(config, progress, Recording::default(), &mut csv)?;
        Ok(ScenarioOutput { recordings: vec![("signals".into(), csv)], ..out })
    }
}

/// Every scenario, in command-line order.
static SCENARIOS: [&dyn Scenario; 4] =
    [&crate::adapters::Dp, &crate::adapters::Ins, &crate::adapters::Tracking, &crate::adapters::Ins3d];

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

/// Writes every in-memory recording as CSV and renders every figure as PNG
/// and SVG into `dir`, creating it.
///
/// # Errors
/// [`Error::Io`] if a file cannot be written, [`Error::Plot`] for a figure.
pub fn write_outputs(out: &ScenarioOutput, dir: &Path) -> Result<Written, Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut csv = Vec::new();
    for (name, text) in &out.recordings {
        // `signals` → signals.csv; a name with its own extension is kept.
        let path = dir.join(if name.contains('.') { name.clone() } else { format!("{name}.csv") });
        std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
        csv.push(path);
    }
    let figures = out.figures.iter().map(|f| f.render(dir)).collect::<Result<_, _>>()?;
    Ok(Written { csv, figures })
}

/// The summary as aligned text lines.
pub fn summary_table(summary: &[Summary]) -> String {
    let w = summary.iter().map(|s| s.name.chars().count()).max().unwrap_or(0);
    let mut s = String::new();
    for row in summary {
        let _ = writeln!(s, "  {:<w$}  {:>12} {}", row.name, crate::term::fmt_num(row.value), row.unit);
    }
    s
}

/// `cargo xtask sim NAME [--config FILE] [--out DIR] [--csv-every N]`: runs
/// the scenario, streaming its signals to `out/signals.csv` (default
/// `out/sim/NAME/`), then renders the figures and prints the summary.
///
/// # Errors
/// Any [`Error`]; a name that is not registered is [`Error::UnknownScenario`].
pub fn sim(name: &str, config: Option<&Path>, out: Option<&Path>, recording: Recording) -> Result<Written, Error> {
    let scenario = find(name).ok_or_else(|| Error::UnknownScenario { name: name.into(), known: names().join(", ") })?;
    run_and_write(scenario, config, out, recording)
}

/// [`sim`] for a given scenario. The config is read and the output
/// directory and CSV file are created before the run starts, so neither a
/// bad file nor an unwritable directory costs a simulation.
///
/// # Errors
/// As [`sim`].
pub fn run_and_write(
    scenario: &dyn Scenario,
    config: Option<&Path>,
    out: Option<&Path>,
    recording: Recording,
) -> Result<Written, Error> {
    let name = scenario.name();
    if recording.every == 0 {
        return Err(Error::run(name, "--csv-every must be at least 1"));
    }
    let cfg = config.map(ConfigFile::read).transpose()?;
    let dir = out.map_or_else(|| Path::new("out").join("sim").join(name), Path::to_path_buf);
    // Everything is written into a temporary sibling of `dir` and renamed into
    // place only when the run and every file succeeded: a refused config or a
    // failed run leaves `dir` as it was (absent, or the previous run's).
    let stem = dir.file_name().map_or_else(|| name.to_string(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.with_file_name(format!(".{stem}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&dir, e))?;
    let result = (|| {
        let path = tmp.join("signals.csv");
        let file = std::fs::File::create(&path).map_err(|e| Error::io(&dir.join("signals.csv"), e))?;
        let mut csv = std::io::BufWriter::new(file);
        let progress = Progress::new(name, 0);
        let output = scenario.stream(cfg.as_ref(), &progress, recording, &mut csv);
        progress.finish();
        let output = output?;
        csv.flush().map_err(|e| Error::io(&path, e))?;
        drop(csv);
        let mut written = write_outputs(&output, &tmp)?;
        written.csv.insert(0, path);
        Ok::<_, Error>((output, written))
    })();
    let (output, mut written) = match result {
        Ok(r) => r,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e);
        }
    };
    let old = dir.with_file_name(format!(".{stem}.old-{}", std::process::id()));
    if dir.exists() {
        std::fs::rename(&dir, &old).map_err(|e| Error::io(&dir, e))?;
    }
    std::fs::rename(&tmp, &dir).map_err(|e| Error::io(&dir, e))?;
    let _ = std::fs::remove_dir_all(&old);
    let rebase = |p: &mut std::path::PathBuf| {
        if let Ok(rest) = p.strip_prefix(&tmp) {
            *p = dir.join(rest);
        }
    };
    written.csv.iter_mut().for_each(rebase);
    for f in &mut written.figures {
        rebase(&mut f.png);
        rebase(&mut f.svg);
    }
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
    use keel_sim::{CsvSink, Decimated, Sink};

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

    keel_sim::sample! {
        /// One step of the toy.
        struct ToySample {
            /// Time (s).
            t: "s",
            /// Position (m).
            x: "m",
            /// Velocity (m/s).
            v: "m/s",
        }
    }

    impl Scenario for Toy {
        fn name(&self) -> &'static str {
            "toy"
        }
        fn about(&self) -> &'static str {
            "a damped oscillator"
        }
        fn stream(
            &self,
            config: Option<&ConfigFile>,
            progress: &Progress,
            recording: Recording,
            csv: &mut dyn Write,
        ) -> Result<ScenarioOutput, Error> {
            let cfg: ToyConfig = crate::config::parse_or_default(config)?;
            if cfg.duration <= 0.0 {
                let file = config.map_or_else(|| ConfigFile::from_text("defaults", ""), Clone::clone);
                return Err(file.invalid("duration", format!("must be positive, got {} s", cfg.duration)).into());
            }
            let runner = keel_sim::Runner::new(0.01, cfg.duration).map_err(|e| Error::run("toy", e))?;
            progress.set_length(runner.steps() as u64);
            let csv = CsvSink::new::<ToySample>(csv, (), recording.every).map_err(|e| Error::run("toy", e))?;
            let mut sinks = (csv, Decimated::<ToySample>::new(FIGURE_SAMPLES));
            let mut peak = 0.0_f64;
            runner
                .try_run([1.0_f64, 0.0], |k, t, s| {
                    sinks.record(&ToySample { t, x: s[0], v: s[1] })?;
                    peak = peak.max(s[0].abs());
                    let a = -s[0] - 0.4 * s[1];
                    *s = [s[0] + 0.01 * s[1], s[1] + 0.01 * a];
                    progress.set_position(k as u64 + 1);
                    Ok::<_, keel_sim::SimError>(())
                })
                .map_err(|e| Error::run("toy", e))?;
            let series = sinks.1.samples();
            let col = |f: fn(&ToySample) -> f64| series.iter().map(f).collect::<Vec<_>>();
            let xt = Figure::time("states", "Oscillator", "time [s]", "position [m]")
                .line("x", col(|s| s.t), col(|s| s.x))
                .limit("limit", 1.0);
            let ph = Figure::track("phase", "Phase plane", "x [m]", "v [m/s]")
                .line("trajectory", col(|s| s.x), col(|s| s.v))
                .mark("origin", 0.0, 0.0, MarkerShape::Cross);
            Ok(ScenarioOutput::default().figure(xt).figure(ph).summary("peak |x|", peak, "m"))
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
    fn sim_reads_the_config_file_and_streams_to_out() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("toy.toml");
        std::fs::write(&cfg, "duration = 2.0\n").unwrap();
        let out = dir.path().join("o");
        let w = run_and_write(&Toy, Some(&cfg), Some(&out), Recording::default()).unwrap();
        assert_eq!(w.csv, vec![out.join("signals.csv")]);
        assert_eq!(std::fs::read_to_string(&w.csv[0]).unwrap().lines().count(), 201);
        assert!(out.join("states.png").is_file() && out.join("phase.svg").is_file());
        // Decimated CSV: every 10th of 200 steps, plus the header.
        run_and_write(&Toy, Some(&cfg), Some(&out), Recording { every: 10 }).unwrap();
        assert_eq!(std::fs::read_to_string(out.join("signals.csv")).unwrap().lines().count(), 21);
        assert!(run_and_write(&Toy, Some(&cfg), Some(&out), Recording { every: 0 }).is_err());
        std::fs::write(&cfg, "[duration]\n").unwrap();
        let e = run_and_write(&Toy, Some(&cfg), Some(&out), Recording::default()).unwrap_err().to_string();
        assert!(e.contains("toy.toml:1:1: key `duration`: invalid type"), "{e}");
        let missing = dir.path().join("missing.toml");
        assert!(matches!(run_and_write(&Toy, Some(&missing), Some(&out), Recording::default()), Err(Error::Config(_))));
    }

    #[test]
    fn the_registry_lists_the_scenarios() {
        assert_eq!(names(), ["dp", "ins", "tracking", "ins3d"]);
        assert_eq!(find("ins").map(|s| s.name()), Some("ins"));
        assert!(find("nope").is_none());
        let e = sim("nope", None, Some(Path::new("/nonexistent")), Recording::default()).unwrap_err();
        assert!(
            matches!(&e, Error::UnknownScenario { name, known } if name == "nope" && known == "dp, ins, tracking"),
            "{e}"
        );
    }
}
