//! `cargo xtask bench`: runs every criterion benchmark of the workspace in
//! release and prints one table of nanoseconds per operation (medians), or
//! `{"benches": [{"name", "ns_per_op"}]}` with `--json`.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;

/// One benchmark's median time per operation.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// The benchmark id as criterion names it (`group/function` or `function`).
    pub name: String,
    /// Median time per operation (ns).
    pub ns_per_op: f64,
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from)
}

/// Runs `cargo bench` over the workspace (criterion's output goes to stderr)
/// and collects the medians it wrote.
pub fn run(filter: Option<&str>) -> Result<Vec<BenchResult>, String> {
    let root = workspace_root();
    let crit = target_dir(&root).join("criterion");
    // Stale estimates from an earlier run must not pass for this run's.
    if crit.exists() {
        std::fs::remove_dir_all(&crit).map_err(|e| format!("cannot clear {}: {e}", crit.display()))?;
    }
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(&root).args(["bench", "--workspace", "--bench", "*", "--quiet", "--"]);
    if let Some(f) = filter {
        cmd.arg(f);
    }
    let status =
        cmd.stdout(std::process::Stdio::null()).status().map_err(|e| format!("cannot run cargo bench: {e}"))?;
    if !status.success() {
        return Err(format!("cargo bench failed ({status})"));
    }
    let mut out = Vec::new();
    collect(&crit, &mut out)?;
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn collect(dir: &Path, out: &mut Vec<BenchResult>) -> Result<(), String> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    for entry in entries.flatten() {
        let path = entry.path();
        if !path.is_dir() {
            continue;
        }
        let est = path.join("new").join("estimates.json");
        let meta = path.join("new").join("benchmark.json");
        if est.is_file() && meta.is_file() {
            let median = read_json(&est)?["median"]["point_estimate"]
                .as_f64()
                .ok_or_else(|| format!("{}: no median", est.display()))?;
            let name = read_json(&meta)?["full_id"].as_str().unwrap_or_default().to_string();
            out.push(BenchResult { name, ns_per_op: median });
        } else if path.file_name().is_some_and(|n| n != "report") {
            collect(&path, out)?;
        }
    }
    Ok(())
}

fn human(ns: f64) -> String {
    if ns < 1e3 {
        format!("{ns:.1} ns")
    } else if ns < 1e6 {
        format!("{:.2} µs", ns / 1e3)
    } else {
        format!("{:.2} ms", ns / 1e6)
    }
}

/// The results as a table.
pub fn to_table(results: &[BenchResult]) -> String {
    let width = results.iter().map(|r| r.name.len()).max().unwrap_or(4).max(4);
    let mut s = format!("{:<width$}  {:>14}  {:>12}\n", "BENCH", "ns/op (median)", "");
    for r in results {
        s += &format!("{:<width$}  {:>14.1}  {:>12}\n", r.name, r.ns_per_op, human(r.ns_per_op));
    }
    s
}

/// The results as `{"benches": [{"name", "ns_per_op"}]}`.
pub fn to_json(results: &[BenchResult]) -> String {
    let v: Vec<Value> = results.iter().map(|r| json!({"name": r.name, "ns_per_op": r.ns_per_op})).collect();
    serde_json::to_string_pretty(&json!({ "benches": v })).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collects_criterion_layout() {
        let dir = std::env::temp_dir().join(format!("keel-bench-test-{}", std::process::id()));
        let b = dir.join("group").join("alloc_x").join("new");
        std::fs::create_dir_all(&b).unwrap();
        std::fs::write(b.join("estimates.json"), r#"{"median":{"point_estimate":42.5}}"#).unwrap();
        std::fs::write(b.join("benchmark.json"), r#"{"full_id":"group/alloc_x"}"#).unwrap();
        let mut out = Vec::new();
        collect(&dir, &mut out).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(out, vec![BenchResult { name: "group/alloc_x".into(), ns_per_op: 42.5 }]);
        let j: Value = serde_json::from_str(&to_json(&out)).unwrap();
        assert_eq!(j["benches"][0]["ns_per_op"], 42.5);
        assert!(to_table(&out).contains("group/alloc_x"));
    }
}
