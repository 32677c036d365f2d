//! `cargo xtask`: Keel's runner.
//!
//! - `verify` runs every exam check (1a–3e): each computes its result by an
//!   independent route and holds the solution guide against it.
//!
//! Exam knowledge — which question, what the guide claims — lives here and in
//! `checks/`, never in the library crates.

mod checks;

use checks::{Verdict, run_all};
use clap::{Parser, Subcommand};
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
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Verify { json, only, strict } => {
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
                print!("{}", checks::to_table(&results));
            }
            let failed = results.iter().any(|r| r.verdict == Verdict::Fails);
            let pending = results.iter().any(|r| r.verdict == Verdict::Pending);
            if failed || (strict && pending) { ExitCode::FAILURE } else { ExitCode::SUCCESS }
        }
    }
}
