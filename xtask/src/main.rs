//! `cargo xtask`: Keel's runner.
//!
//! - `verify` runs every exam check (1a–3e): each computes its result by an
//!   independent route and holds the solution guide against it.
//! - `sim <dp|ins|tracking|ins3d> [--config FILE] [--out DIR] [--csv-every N]`
//!   runs one closed-loop scenario, streaming its signals to CSV (every N-th
//!   step), and writes its figures (PNG, SVG).
//! - `replay --nmea FILE --imu FILE.csv [--out DIR]` runs the 3-D ESKF over
//!   recorded NMEA and IMU logs and writes the track CSV and figures (the IMU
//!   columns are documented in `replay.rs` and the README).
//! - `report [--out DIR]` runs the checks and the scenarios and writes one
//!   self-contained HTML page and a Markdown version.
//! - `bench [--json] [FILTER]` runs the criterion benchmarks in release and
//!   prints ns per operation (medians).
//!
//! Exam knowledge — which question, what the guide claims — lives here and in
//! `checks/`, never in the library crates.

mod adapters;
mod bench;
mod capability;
mod checks;
mod config;
mod error;
mod output;
mod plot;
mod progress;
mod replay;
mod report;
mod scenario;
mod term;

use checks::{Verdict, run_all};
use clap::builder::PossibleValuesParser;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(name = "xtask", about = "Keel's runner: verify the exam results numerically")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run every exam check and print its verdict against the guide.
    Verify {
        /// Print JSON only: {"checks": [{id, title, verdict, guide, keel, evidence}]}.
        #[arg(long)]
        json: bool,
        /// Run one check only (e.g. `1f`).
        #[arg(long, value_name = "ID")]
        only: Option<String>,
        /// Also exit non-zero when a check is still `pending`.
        #[arg(long)]
        strict: bool,
        /// Print every check's full text: the guide's claim, Keel's result and the evidence.
        #[arg(long, short)]
        verbose: bool,
        /// Print the full text of these checks only (repeatable or comma-separated, e.g. `--explain 3b,2f`).
        #[arg(long, value_name = "ID", value_delimiter = ',')]
        explain: Vec<String>,
        /// Colour the verdicts: `auto` (a terminal, and `NO_COLOR` unset), `always` or `never`.
        #[arg(long, value_enum, default_value_t = term::ColorChoice::Auto, value_name = "WHEN")]
        color: term::ColorChoice,
    },
    /// Run one closed-loop scenario; write its signals as CSV and its figures as PNG and SVG.
    Sim {
        /// Which scenario.
        #[arg(value_parser = PossibleValuesParser::new(scenario::names()))]
        scenario: String,
        /// A TOML file overriding the defaults (the exam's setting).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Output directory [default: out/sim/<scenario>/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write every N-th step to signals.csv (figures and summary still see every step).
        #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        csv_every: u64,
    },
    /// Run the 3-D ESKF over recorded logs; write track.csv and figures.
    ///
    /// The IMU CSV has 7 columns: time t (s, on the NMEA's UTC clock, seconds
    /// since midnight), specific force f_x, f_y, f_z (m/s², body FRD) and
    /// angular rate w_x, w_y, w_z (rad/s, body FRD), each over [t, t + h);
    /// `#` lines are comments, one header line is allowed.
    Replay {
        /// NMEA 0183 log (GGA, VTG/RMC, HDT/THS, ZDA), one sentence per line.
        #[arg(long, value_name = "FILE")]
        nmea: PathBuf,
        /// IMU log, CSV (columns above).
        #[arg(long, value_name = "FILE.csv")]
        imu: PathBuf,
        /// Output directory [default: out/replay/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Run the criterion benchmarks (release) and print ns per operation (medians).
    Bench {
        /// Print JSON only: {"benches": [{name, ns_per_op}]}.
        #[arg(long)]
        json: bool,
        /// Run only the benchmarks whose id contains this text.
        filter: Option<String>,
    },
    /// Run every check and scenario; write report.html (self-contained) and report.md.
    Report {
        /// Output directory [default: out/report/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// DP capability (DNV-ST-0111 manner): limiting wind per direction, intact and after failures.
    Capability {
        /// A TOML file (step_deg, margins, single_failures, [[group]], [[curve]], external, utilisation_wind).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// `static` (quasi-static, Levels 1-2) or `dynamic` (time domain, Level 3, on the DP loop in weather; `[dynamic]` table).
        #[arg(long, default_value = "static", value_parser = PossibleValuesParser::new(["static", "dynamic"]))]
        level: String,
        /// Direction step in degrees (1 to 90, dividing 360) [default: 10, or the config's].
        #[arg(long, value_name = "DEG")]
        step: Option<f64>,
        /// Output directory [default: out/capability/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the JSON object only.
        #[arg(long)]
        json: bool,
        /// Compute only part K of N (1-based) and write part-K-of-N.json.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Merge part files into the full outputs instead of computing.
        #[arg(long, value_name = "PART", num_args = 1..)]
        merge: Vec<PathBuf>,
    },
}

/// A usage error as one line, `error: …; tip: …`: clap's message without the
/// usage block and "For more information" trailer (`--help` prints those).
fn usage_error_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut line = String::new();
    for l in text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
    {
        if !line.is_empty() {
            line.push_str(if line.ends_with(':') { " " } else { "; " });
        }
        line.push_str(l);
    }
    line
}

/// Prints `error: …` and picks the exit status: 130 after SIGINT (the
/// shell's convention, 128 + 2), 1 otherwise.
fn failure(e: &error::Error) -> ExitCode {
    if output::interrupted() {
        eprintln!("error: {}", error::Error::Interrupted);
        return ExitCode::from(130);
    }
    eprintln!("error: {e}");
    ExitCode::FAILURE
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                // Help and version are not errors; clap prints them as usual.
                e.exit();
            }
            eprintln!("{}", usage_error_line(&e));
            return ExitCode::from(2);
        }
    };
    if matches!(cli.cmd, Cmd::Sim { .. } | Cmd::Report { .. }) {
        output::catch_sigint();
    }
    match cli.cmd {
        Cmd::Verify { json, only, strict, verbose, explain, color } => {
            let known: Vec<&str> = checks::registry().iter().map(|c| c.id).collect();
            if let Some(bad) = explain.iter().find(|id| !known.contains(&id.as_str())) {
                eprintln!("error: --explain: no check with id {bad:?}; known: {}", known.join(", "));
                return ExitCode::from(2);
            }
            let results = match run_all(only.as_deref()) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            if json {
                println!("{}", checks::to_json(&results));
            } else {
                let style = term::Style::detect(color);
                print!("{}", term::render(&results, style, |id| verbose || explain.iter().any(|e| e == id)));
            }
            let failed = results.iter().any(|r| r.verdict == Verdict::Fails);
            let pending = results.iter().any(|r| r.verdict == Verdict::Pending);
            if failed || (strict && pending) { ExitCode::FAILURE } else { ExitCode::SUCCESS }
        }
        Cmd::Sim { scenario, config, out, csv_every } => match scenario::sim(
            &scenario,
            config.as_deref(),
            out.as_deref(),
            scenario::Recording { every: usize::try_from(csv_every).unwrap_or(usize::MAX) },
        ) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => failure(&e),
        },
        Cmd::Replay { nmea, imu, out } => match replay::run(&nmea, &imu, out.as_deref()) {
            Ok(r) => {
                for line in &r.summary {
                    println!("  {line}");
                }
                println!("wrote track.csv and 4 figure(s) (PNG + SVG) to {}", r.dir.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::Bench { json, filter } => match bench::run(filter.as_deref()) {
            Ok(r) if r.is_empty() => {
                eprintln!("error: no benchmark results were written");
                ExitCode::FAILURE
            }
            Ok(r) => {
                print!("{}", if json { bench::to_json(&r) + "\n" } else { bench::to_table(&r) });
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::Report { out } => match report::report(out.as_deref()) {
            Ok(w) if w.any_failure => {
                eprintln!("error: a check or a scenario failed; see {}", w.html.display());
                ExitCode::FAILURE
            }
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => failure(&e),
        },
        Cmd::Capability { config, level, step, out, json, shard, merge } => {
            let req = capability::Request { config, level, step, out, json, shard, merge };
            match capability::run(&req) {
                Ok(text) => {
                    print!("{text}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("xtask").chain(args.iter().copied()))
    }

    #[test]
    fn command_line() {
        let cli = parse(&["sim", "dp", "--config", "a.toml", "--out", "o"]).unwrap();
        assert!(
            matches!(cli.cmd, Cmd::Sim { ref scenario, config: Some(_), out: Some(_), csv_every: 1 } if scenario == "dp")
        );
        assert!(matches!(parse(&["report"]).unwrap().cmd, Cmd::Report { out: None }));
        assert!(matches!(parse(&["verify", "--only", "1f"]).unwrap().cmd, Cmd::Verify { .. }));
        // Unknown subcommands and scenarios are usage errors that list what exists.
        let e = parse(&["frobnicate"]).unwrap_err();
        assert_eq!(e.kind(), clap::error::ErrorKind::InvalidSubcommand);
        let e = parse(&["sim", "submarine"]).unwrap_err();
        assert_eq!(e.kind(), clap::error::ErrorKind::InvalidValue);
        assert!(e.to_string().contains("dp, ins, tracking"), "{e}");
        assert!(parse(&["sim"]).is_err());
        assert!(matches!(parse(&["bench", "--json"]).unwrap().cmd, Cmd::Bench { json: true, filter: None }));
    }

    #[test]
    fn usage_errors_are_one_line_and_keep_the_possible_values() {
        let line = usage_error_line(&parse(&["sim", "submarine"]).unwrap_err());
        assert!(!line.contains('\n') && line.starts_with("error: invalid value 'submarine'"), "{line}");
        assert!(line.contains("dp, ins, tracking"), "{line}");
        let line = usage_error_line(&parse(&["bench", "--frobnicate"]).unwrap_err());
        assert!(!line.contains('\n') && !line.contains("Usage"), "{line}");
        assert!(line.contains("--frobnicate"), "{line}");
        let line = usage_error_line(&parse(&["sim"]).unwrap_err());
        assert_eq!(line, "error: the following required arguments were not provided: <SCENARIO>");
    }
}
