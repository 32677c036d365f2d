//! The registry of exam checks, one per sub-question (1a–1f, 2a–2h, 3a–3e).
//!
//! A check is an experiment: it states the claim, computes the answer by an
//! independent route (algebra, linearization, simulation, Monte Carlo), shows
//! the numbers as evidence, and includes a control case that must fail — a
//! deliberately wrong model, formula or gain — so the check is known to be able
//! to say "no". Each area of the exam has its own module.

mod p1;
mod p2_alloc;
mod p2_control;
mod p2_models;
mod p3_control;
mod p3_guidance;

use rayon::prelude::*;
use serde_json::{Map, Value, json};
use std::fmt::Write as _;

/// The verdict of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Keel's independent result confirms the guide.
    Agrees,
    /// The guide is wrong; `keel` states the correct result and the evidence shows it.
    Erratum,
    /// Keel could not confirm its own result (a bug, or a library error).
    Fails,
    /// Not built yet.
    Pending,
}

impl Verdict {
    fn as_str(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Erratum => "erratum",
            Verdict::Fails => "fails",
            Verdict::Pending => "pending",
        }
    }
}

/// What a check found.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// What the guide claims.
    pub guide: String,
    /// What Keel computed (and, for an erratum, the correct result).
    pub keel: String,
    /// The verdict.
    pub verdict: Verdict,
    /// Named numbers, in the order they were added.
    pub evidence: Vec<(String, f64)>,
}

impl Outcome {
    /// A new outcome with no evidence yet.
    pub fn new(verdict: Verdict, guide: impl Into<String>, keel: impl Into<String>) -> Self {
        Self { guide: guide.into(), keel: keel.into(), verdict, evidence: Vec::new() }
    }

    /// Adds one named number to the evidence.
    pub fn with(mut self, name: &str, value: f64) -> Self {
        self.evidence.push((name.into(), value));
        self
    }
}

/// The result a check's function returns; an `Err` becomes a `fails` verdict
/// carrying the error's message.
pub type CheckResult = Result<Outcome, Box<dyn std::error::Error>>;

/// One registered check.
#[derive(Debug, Clone, Copy)]
pub struct Check {
    /// The exam sub-question, e.g. `"1f"`.
    pub id: &'static str,
    /// A short title.
    pub title: &'static str,
    /// Runs the experiment.
    pub run: fn() -> CheckResult,
}

/// A check's report: its identity plus what it found.
#[derive(Debug, Clone)]
pub struct Report {
    pub id: &'static str,
    pub title: &'static str,
    pub verdict: Verdict,
    pub guide: String,
    pub keel: String,
    pub evidence: Vec<(String, f64)>,
}

/// Every registered check, sorted by id.
pub fn registry() -> Vec<Check> {
    let mut all = Vec::new();
    all.extend(p1::checks());
    all.extend(p2_models::checks());
    all.extend(p2_control::checks());
    all.extend(p2_alloc::checks());
    all.extend(p3_control::checks());
    all.extend(p3_guidance::checks());
    all.sort_by_key(|c| c.id);
    all
}

/// Runs every check (or the one named by `only`).
pub fn run_all(only: Option<&str>) -> Result<Vec<Report>, String> {
    let checks: Vec<Check> = registry().into_iter().filter(|c| only.is_none_or(|id| c.id == id)).collect();
    if checks.is_empty() {
        let ids: Vec<&str> = registry().iter().map(|c| c.id).collect();
        return Err(format!("no check with id {:?}; known: {}", only.unwrap_or(""), ids.join(", ")));
    }
    // Checks are independent and deterministic (seeded): run them on every
    // core; `collect` keeps registry order.
    Ok(checks.par_iter().map(run_one).collect())
}

fn run_one(c: &Check) -> Report {
    let o = match (c.run)() {
        Ok(o) => o,
        Err(e) => Outcome::new(Verdict::Fails, "", format!("error: {e}")),
    };
    Report { id: c.id, title: c.title, verdict: o.verdict, guide: o.guide, keel: o.keel, evidence: o.evidence }
}

fn number(v: f64) -> Value {
    // JSON has no NaN or infinity: those are written as strings.
    serde_json::Number::from_f64(v).map_or_else(|| Value::String(v.to_string()), Value::Number)
}

/// The JSON document `{"checks": [...]}`.
pub fn to_json(reports: &[Report]) -> String {
    let checks: Vec<Value> = reports
        .iter()
        .map(|r| {
            let ev: Map<String, Value> = r.evidence.iter().map(|(k, v)| (k.clone(), number(*v))).collect();
            json!({"id": r.id, "title": r.title, "verdict": r.verdict.as_str(), "guide": r.guide, "keel": r.keel, "evidence": ev})
        })
        .collect();
    serde_json::to_string_pretty(&json!({ "checks": checks })).unwrap_or_default()
}

fn fmt_num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e5).contains(&v.abs()) { format!("{v:.4}") } else { format!("{v:.3e}") }
}

/// A readable table: one row per check, then its claims and evidence.
pub fn to_table(reports: &[Report]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{:<4} {:<8} TITLE", "ID", "VERDICT");
    for r in reports {
        let _ = writeln!(s, "{:<4} {:<8} {}", r.id, r.verdict.as_str(), r.title);
        if !r.guide.is_empty() {
            let _ = writeln!(s, "     guide: {}", r.guide);
        }
        let _ = writeln!(s, "     keel:  {}", r.keel);
        if !r.evidence.is_empty() {
            let ev: Vec<String> = r.evidence.iter().map(|(k, v)| format!("{k}={}", fmt_num(*v))).collect();
            let _ = writeln!(s, "     evidence: {}", ev.join(", "));
        }
    }
    let count = |v: Verdict| reports.iter().filter(|r| r.verdict == v).count();
    let _ = writeln!(
        s,
        "\n{} checks: {} agree, {} errata, {} fail, {} pending",
        reports.len(),
        count(Verdict::Agrees),
        count(Verdict::Erratum),
        count(Verdict::Fails),
        count(Verdict::Pending)
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nineteen_unique_checks() {
        let ids: Vec<&str> = registry().iter().map(|c| c.id).collect();
        let expected = [
            "1a", "1b", "1c", "1d", "1e", "1f", "2a", "2b", "2c", "2d", "2e", "2f", "2g", "2h", "3a", "3b", "3c", "3d",
            "3e",
        ];
        assert_eq!(ids, expected);
    }

    #[test]
    fn json_shape() {
        let reports = run_all(Some("1f")).unwrap();
        let v: Value = serde_json::from_str(&to_json(&reports)).unwrap();
        let c = &v["checks"][0];
        assert_eq!(c["id"], "1f");
        for key in ["title", "verdict", "guide", "keel", "evidence"] {
            assert!(!c[key].is_null(), "{key} missing");
        }
        assert!(run_all(Some("9z")).is_err());
    }
}
