//! `cargo xtask report [--out DIR]`: runs every check and every scenario that
//! is built, and writes
//!
//! - `report.html` — one self-contained page (inline CSS, figures embedded as
//!   base64 PNG, no external reference: it opens offline), and
//! - `report.md` — the same content in Markdown, figures linked as files,
//! - `scenarios/<name>/` — each scenario's CSV files and PNG/SVG figures,
//!
//! in `DIR` (default `out/report/`). The page lists every check's verdict and
//! evidence, an "Errata" section with each guide claim Keel found wrong next
//! to Keel's correct result, and the scenarios' summaries and figures.

use crate::checks::{self, Report, Verdict};
use crate::error::Error;
use crate::progress::Progress;
use crate::scenario::{self, Scenario, Summary, fmt_value};
use base64::Engine as _;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A figure as the report shows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShownFigure {
    /// Caption.
    pub title: String,
    /// The PNG's path relative to the report directory (for the Markdown version).
    pub png: String,
    /// The PNG's bytes, base64-encoded (for the HTML version).
    pub png_base64: String,
}

/// What became of one scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Not wired in yet.
    NotBuilt,
    /// It ran but failed; the error as one line.
    Failed(String),
    /// It ran.
    Ran {
        /// Its summary numbers.
        summary: Vec<Summary>,
        /// Its figures.
        figures: Vec<ShownFigure>,
        /// Its CSV files, relative to the report directory.
        csv: Vec<String>,
    },
}

/// One scenario's section of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// `dp`, `ins`, `tracking`.
    pub name: String,
    /// What it simulates.
    pub about: String,
    /// What happened.
    pub outcome: Outcome,
}

/// Where the report went and whether anything failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// The HTML file.
    pub html: PathBuf,
    /// The Markdown file.
    pub markdown: PathBuf,
    /// Whether a check's verdict is `fails` or a built scenario failed.
    pub any_failure: bool,
}

/// Runs every check, one at a time behind a progress bar.
///
/// # Errors
/// [`Error::Checks`] if the registry cannot run a check.
pub fn run_checks() -> Result<Vec<Report>, Error> {
    let all = checks::registry();
    let progress = Progress::new("checks", all.len() as u64);
    let mut reports = Vec::with_capacity(all.len());
    for c in &all {
        progress.set_message(c.id);
        reports.extend(checks::run_all(Some(c.id)).map_err(Error::Checks)?);
        progress.inc(1);
    }
    progress.finish();
    Ok(reports)
}

/// Runs one scenario with its defaults and writes its files under `root/scenarios/<name>/`.
fn run_scenario(s: &dyn Scenario, root: &Path) -> Section {
    let section = |outcome| Section { name: s.name().into(), about: s.about().into(), outcome };
    if !s.available() {
        return section(Outcome::NotBuilt);
    }
    let progress = Progress::new(s.name(), 0);
    let result = s.run(None, &progress);
    progress.finish();
    let rel = PathBuf::from("scenarios").join(s.name());
    let shown = result.and_then(|out| {
        let w = scenario::write_outputs(&out, &root.join(&rel))?;
        let mut figures = Vec::new();
        for f in &w.figures {
            let bytes = std::fs::read(&f.png).map_err(|e| Error::io(&f.png, e))?;
            let file = f.png.file_name().map(PathBuf::from).unwrap_or_default();
            figures.push(ShownFigure {
                title: f.title.clone(),
                png: rel.join(file).display().to_string(),
                png_base64: base64::engine::general_purpose::STANDARD.encode(bytes),
            });
        }
        let csv = w
            .csv
            .iter()
            .map(|p| rel.join(p.file_name().map(PathBuf::from).unwrap_or_default()).display().to_string())
            .collect();
        Ok(Outcome::Ran { summary: out.summary, figures, csv })
    });
    section(shown.unwrap_or_else(|e| Outcome::Failed(e.to_string())))
}

/// `cargo xtask report`: checks, scenarios, then the HTML and Markdown files in `out`.
///
/// # Errors
/// [`Error::Checks`] if the checks cannot run, [`Error::Io`] if a file cannot be written.
pub fn report(out: Option<&Path>) -> Result<Written, Error> {
    let dir = out.map_or_else(|| Path::new("out").join("report"), Path::to_path_buf);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let reports = run_checks()?;
    let sections: Vec<Section> = scenario::registry().iter().map(|s| run_scenario(*s, &dir)).collect();
    let html = dir.join("report.html");
    let markdown = dir.join("report.md");
    std::fs::write(&html, to_html(&reports, &sections)).map_err(|e| Error::io(&html, e))?;
    std::fs::write(&markdown, to_markdown(&reports, &sections)).map_err(|e| Error::io(&markdown, e))?;

    println!("{}", counts_line(&reports));
    for s in &sections {
        match &s.outcome {
            Outcome::NotBuilt => println!("scenario {}: not built yet, left out", s.name),
            Outcome::Failed(e) => println!("scenario {}: FAILED: {e}", s.name),
            Outcome::Ran { figures, .. } => println!("scenario {}: {} figure(s)", s.name, figures.len()),
        }
    }
    println!("wrote {} and {}", html.display(), markdown.display());
    let any_failure = reports.iter().any(|r| r.verdict == Verdict::Fails)
        || sections.iter().any(|s| matches!(s.outcome, Outcome::Failed(_)));
    Ok(Written { html, markdown, any_failure })
}

/// The verdict as the report spells it.
pub fn verdict_name(v: Verdict) -> &'static str {
    match v {
        Verdict::Agrees => "agrees",
        Verdict::Erratum => "erratum",
        Verdict::Fails => "fails",
        Verdict::Pending => "pending",
    }
}

fn count(reports: &[Report], v: Verdict) -> usize {
    reports.iter().filter(|r| r.verdict == v).count()
}

fn counts_line(reports: &[Report]) -> String {
    format!(
        "{} checks: {} agree, {} errata, {} fail, {} pending",
        reports.len(),
        count(reports, Verdict::Agrees),
        count(reports, Verdict::Erratum),
        count(reports, Verdict::Fails),
        count(reports, Verdict::Pending)
    )
}

/// Escapes text for HTML element content and attribute values.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

const CSS: &str = "
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;color:#1d232a;max-width:1180px;margin:2em auto;padding:0 1.2em;line-height:1.45}
h1{margin-bottom:.2em}h2{border-bottom:2px solid #d0d7de;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;width:100%;font-size:.93em}th,td{border:1px solid #d0d7de;padding:.35em .55em;vertical-align:top;text-align:left}
th{background:#f3f5f7}tr:nth-child(even) td{background:#fafbfc}
.v{display:inline-block;padding:.05em .55em;border-radius:.8em;font-weight:600;font-size:.88em;white-space:nowrap}
.agrees{background:#dcf5e1;color:#155724}.erratum{background:#ffe6c2;color:#7a4100}.fails{background:#fbd5d5;color:#8a1010}.pending{background:#e6e8eb;color:#4a5058}
.ev{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:.9em;overflow-wrap:anywhere}
.counts span{margin-right:.6em}
.erratum-box{border-left:5px solid #e59a2f;background:#fff8ee;padding:.6em 1em;margin:1em 0}
.erratum-box dt{font-weight:600;margin-top:.4em}.erratum-box dd{margin-left:1.2em}
figure{margin:1.2em 0;text-align:center}figure img{max-width:100%;height:auto;border:1px solid #d0d7de}
figcaption{font-size:.92em;color:#4a5058;margin-top:.3em}
.note{color:#4a5058;font-style:italic}
";

fn evidence_html(r: &Report) -> String {
    r.evidence.iter().map(|(k, v)| format!("<div>{} = {}</div>", esc(k), esc(&fmt_value(*v)))).collect()
}

fn badge(v: Verdict) -> String {
    let n = verdict_name(v);
    format!("<span class=\"v {n}\">{n}</span>")
}

/// The self-contained HTML page.
pub fn to_html(reports: &[Report], sections: &[Section]) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>Keel verification report</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
    );
    let _ = writeln!(h, "<h1>Keel verification report</h1>");
    let _ = writeln!(
        h,
        "<p>Every answer of the exam solution guide, re-derived by an independent route \
         (linear algebra, linearization, simulation, Monte Carlo), and the closed-loop scenarios.</p>"
    );
    let _ = writeln!(h, "<p class=\"counts\"><b>{} checks:</b>", reports.len());
    for v in [Verdict::Agrees, Verdict::Erratum, Verdict::Fails, Verdict::Pending] {
        let _ = write!(h, "<span>{} {}</span>", badge(v), count(reports, v));
    }
    let _ = writeln!(h, "</p>");
    let _ = writeln!(
        h,
        "<p><a href=\"#checks\">Checks</a> · <a href=\"#errata\">Errata</a> · <a href=\"#scenarios\">Scenarios</a></p>"
    );

    let _ = writeln!(h, "<h2 id=\"checks\">Checks</h2>");
    let _ = writeln!(
        h,
        "<table>\n<tr><th>ID</th><th>Verdict</th><th>Question</th><th>The guide claims</th><th>Keel finds</th><th>Evidence</th></tr>"
    );
    for r in reports {
        let _ = writeln!(
            h,
            "<tr id=\"check-{id}\"><td><b>{id}</b></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"ev\">{}</td></tr>",
            badge(r.verdict),
            esc(r.title),
            esc(&r.guide),
            esc(&r.keel),
            evidence_html(r),
            id = esc(r.id),
        );
    }
    let _ = writeln!(h, "</table>");

    let _ = writeln!(h, "<h2 id=\"errata\">Errata</h2>");
    let errata: Vec<&Report> = reports.iter().filter(|r| r.verdict == Verdict::Erratum).collect();
    if errata.is_empty() {
        let _ = writeln!(h, "<p class=\"note\">No check has found an erratum (yet).</p>");
    } else {
        let _ = writeln!(h, "<p>Where the guide is wrong, and what the correct result is.</p>");
    }
    for r in errata {
        let _ = writeln!(
            h,
            "<div class=\"erratum-box\"><b>{} — {}</b><dl><dt>The guide claims</dt><dd>{}</dd>\
             <dt>Keel's correct result</dt><dd>{}</dd><dt>Evidence</dt><dd class=\"ev\">{}</dd></dl></div>",
            esc(r.id),
            esc(r.title),
            esc(&r.guide),
            esc(&r.keel),
            evidence_html(r)
        );
    }

    let _ = writeln!(h, "<h2 id=\"scenarios\">Scenarios</h2>");
    for s in sections {
        let _ = writeln!(h, "<h3 id=\"scenario-{n}\">{n}</h3>\n<p>{}</p>", esc(&s.about), n = esc(&s.name));
        match &s.outcome {
            Outcome::NotBuilt => {
                let _ = writeln!(h, "<p class=\"note\">Not built yet: no figures.</p>");
            }
            Outcome::Failed(e) => {
                let _ = writeln!(h, "<p>{} {}</p>", badge(Verdict::Fails), esc(e));
            }
            Outcome::Ran { summary, figures, csv } => {
                if !summary.is_empty() {
                    let _ =
                        writeln!(h, "<table style=\"width:auto\"><tr><th>Summary</th><th>Value</th><th>Unit</th></tr>");
                    for x in summary {
                        let _ = writeln!(
                            h,
                            "<tr><td>{}</td><td class=\"ev\">{}</td><td>{}</td></tr>",
                            esc(&x.name),
                            esc(&fmt_value(x.value)),
                            esc(&x.unit)
                        );
                    }
                    let _ = writeln!(h, "</table>");
                }
                for f in figures {
                    let _ = writeln!(
                        h,
                        "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{} (also as SVG)</figcaption></figure>",
                        esc(&f.title),
                        f.png_base64,
                        esc(&f.png)
                    );
                }
                if !csv.is_empty() {
                    let _ = writeln!(h, "<p class=\"note\">Signals: {}</p>", esc(&csv.join(", ")));
                }
            }
        }
    }
    let _ = writeln!(h, "</body>\n</html>");
    h
}

/// Makes text safe inside a Markdown table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn evidence_md(r: &Report) -> String {
    r.evidence.iter().map(|(k, v)| format!("`{k} = {}`", fmt_value(*v))).collect::<Vec<_>>().join("<br>")
}

/// The Markdown version; figures are linked as files next to it.
pub fn to_markdown(reports: &[Report], sections: &[Section]) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Keel verification report\n\n{}\n", counts_line(reports));
    let _ = writeln!(m, "## Checks\n\n| ID | Verdict | Question | The guide claims | Keel finds | Evidence |");
    let _ = writeln!(m, "|---|---|---|---|---|---|");
    for r in reports {
        let _ = writeln!(
            m,
            "| {} | **{}** | {} | {} | {} | {} |",
            r.id,
            verdict_name(r.verdict),
            cell(r.title),
            cell(&r.guide),
            cell(&r.keel),
            cell(&evidence_md(r))
        );
    }
    let _ = writeln!(m, "\n## Errata\n");
    let errata: Vec<&Report> = reports.iter().filter(|r| r.verdict == Verdict::Erratum).collect();
    if errata.is_empty() {
        let _ = writeln!(m, "No check has found an erratum (yet).");
    }
    for r in errata {
        let _ = writeln!(m, "### {} — {}\n", r.id, r.title);
        let _ = writeln!(m, "- **The guide claims:** {}", r.guide);
        let _ = writeln!(m, "- **Keel's correct result:** {}", r.keel);
        if !r.evidence.is_empty() {
            let _ = writeln!(m, "- **Evidence:** {}", evidence_md(r).replace("<br>", ", "));
        }
        let _ = writeln!(m);
    }
    let _ = writeln!(m, "\n## Scenarios\n");
    for s in sections {
        let _ = writeln!(m, "### {}\n\n{}\n", s.name, s.about);
        match &s.outcome {
            Outcome::NotBuilt => {
                let _ = writeln!(m, "_Not built yet: no figures._\n");
            }
            Outcome::Failed(e) => {
                let _ = writeln!(m, "**fails:** {e}\n");
            }
            Outcome::Ran { summary, figures, csv } => {
                if !summary.is_empty() {
                    let _ = writeln!(m, "| Summary | Value | Unit |\n|---|---|---|");
                    for x in summary {
                        let _ = writeln!(m, "| {} | {} | {} |", cell(&x.name), fmt_value(x.value), cell(&x.unit));
                    }
                    let _ = writeln!(m);
                }
                for f in figures {
                    let _ = writeln!(m, "![{}]({})\n", f.title, f.png);
                }
                if !csv.is_empty() {
                    let _ = writeln!(m, "Signals: {}\n", csv.join(", "));
                }
            }
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::tests::Toy;

    /// One report per registered check, with verdicts of every kind, without running the checks.
    fn fake_reports() -> Vec<Report> {
        let verdicts = [Verdict::Agrees, Verdict::Erratum, Verdict::Fails, Verdict::Pending];
        checks::registry()
            .iter()
            .enumerate()
            .map(|(i, c)| Report {
                id: c.id,
                title: c.title,
                verdict: verdicts[i % 4],
                guide: format!("guide claim <{i}> & more"),
                keel: format!("keel result {i}"),
                evidence: vec![("x_err".into(), i as f64 * 0.5), ("nan".into(), f64::NAN)],
            })
            .collect()
    }

    fn toy_sections(root: &Path) -> Vec<Section> {
        // The toy plus the scenarios not built yet (running the real ones is
        // the scenarios' own tests' job, and too slow here).
        let mut s = vec![run_scenario(&Toy, root)];
        s.extend(scenario::registry().iter().filter(|s| !s.available()).map(|s| run_scenario(*s, root)));
        s
    }

    #[test]
    fn html_lists_every_check_and_is_self_contained() {
        let dir = tempfile::tempdir().unwrap();
        let reports = fake_reports();
        let sections = toy_sections(dir.path());
        let html = to_html(&reports, &sections);
        for c in checks::registry() {
            assert!(html.contains(&format!("id=\"check-{}\"", c.id)), "check {} missing", c.id);
        }
        let lower = html.to_lowercase();
        assert!(!lower.contains("http://") && !lower.contains("https://"), "external reference in the page");
        assert!(!lower.contains("<script") && !lower.contains("<link"), "page must not load anything");
        // Text is escaped, the toy's two figures are embedded, the unbuilt scenarios are noted.
        assert!(html.contains("guide claim &lt;1&gt; &amp; more"));
        assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 2);
        assert_eq!(
            html.matches("Not built yet").count(),
            scenario::registry().iter().filter(|s| !s.available()).count()
        );
        // The errata section holds exactly the erratum checks.
        let errata = &html[html.find("id=\"errata\"").unwrap()..html.find("id=\"scenarios\"").unwrap()];
        let n = reports.iter().filter(|r| r.verdict == Verdict::Erratum).count();
        assert_eq!(errata.matches("class=\"erratum-box\"").count(), n);
        assert!(errata.contains("guide claim &lt;1&gt;") && !errata.contains("guide claim &lt;0&gt;"));
    }

    #[test]
    fn markdown_links_figures_that_exist() {
        let dir = tempfile::tempdir().unwrap();
        let reports = fake_reports();
        let md = to_markdown(&reports, &toy_sections(dir.path()));
        for c in checks::registry() {
            assert!(md.contains(&format!("| {} | **", c.id)), "check {} missing", c.id);
        }
        let links: Vec<&str> =
            md.lines().filter_map(|l| l.strip_prefix("![")).filter_map(|l| l.split("](").nth(1)).collect();
        assert_eq!(links.len(), 2);
        for l in links {
            assert!(dir.path().join(l.trim_end_matches(')')).is_file(), "{l} does not exist");
        }
        assert!(md.contains("## Errata") && md.contains("### 1b"));
    }

    /// Writes a sample report (fake checks, the toy scenario) to `target/preview/`:
    /// `cargo test -p xtask -- --ignored preview_report`.
    #[test]
    #[ignore = "writes files for a person to look at"]
    fn preview_report() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/preview/report");
        std::fs::create_dir_all(&dir).unwrap();
        let sections = toy_sections(&dir);
        std::fs::write(dir.join("report.html"), to_html(&fake_reports(), &sections)).unwrap();
        std::fs::write(dir.join("report.md"), to_markdown(&fake_reports(), &sections)).unwrap();
    }
}
