//! Prose rendered from evidence, so each number of a check is written once.
//!
//! A check computes its numbers, adds them to its [`Outcome`](super::Outcome)
//! as named evidence, and then writes its sentences as templates that name the
//! evidence: `"Kd = {guide_Kd:.1} < 0"`. [`render`] replaces each `{name:spec}`
//! by the value formatted exactly as Rust's `format!` would format an `f64`
//! with the same spec, so a template reads like the `format!` string it
//! replaces and renders to the same bytes.
//!
//! Specs: none (`{x}`, `Display`), `.N` (`{x:.3}`, N decimals), `+.N`
//! (`{x:+.1}`, N decimals with the sign always shown), `.Ne` and `e`
//! (`{x:.1e}`, `{x:e}`, scientific), and one that `format!` lacks: `.N%`
//! (`{x:.1%}`), the fraction `x` as a percentage, i.e. `format!("{:.1}", 100.0 * x)`
//! (the template writes the `%` sign itself). `{{` and `}}` are literal braces. A name
//! that is neither evidence nor one of the extra values handed in, or a spec
//! outside this list, is an error, so a typo fails the check instead of
//! printing a wrong sentence.

/// Why a template could not be rendered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProseError {
    /// `{name}` names no evidence and no extra value.
    #[error("prose template names `{name}`, which is not in the evidence")]
    UnknownName {
        /// The name in braces.
        name: String,
    },
    /// The spec after `:` is not one of `.N`, `+.N`, `.Ne`, `e`, `.N%`.
    #[error("prose template `{{{name}:{spec}}}`: unsupported format spec `{spec}`")]
    BadSpec {
        /// The name in braces.
        name: String,
        /// The spec after the colon.
        spec: String,
    },
    /// A `{` without its `}`, or a lone `}`.
    #[error("prose template has an unbalanced brace at byte {at}")]
    Unbalanced {
        /// Byte offset in the template.
        at: usize,
    },
}

/// How one value is formatted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Spec {
    Display,
    Fixed(usize),
    SignedFixed(usize),
    Percent(usize),
    Exp(Option<usize>),
}

fn parse_spec(name: &str, spec: Option<&str>) -> Result<Spec, ProseError> {
    let bad = || ProseError::BadSpec { name: name.into(), spec: spec.unwrap_or("").into() };
    let Some(spec) = spec else { return Ok(Spec::Display) };
    if spec == "e" {
        return Ok(Spec::Exp(None));
    }
    if let Some(digits) = spec.strip_prefix("+.") {
        return digits.parse().map(Spec::SignedFixed).map_err(|_| bad());
    }
    let digits = spec.strip_prefix('.').ok_or_else(bad)?;
    let (digits, kind): (&str, fn(usize) -> Spec) = if let Some(d) = digits.strip_suffix('e') {
        (d, |n| Spec::Exp(Some(n)))
    } else if let Some(d) = digits.strip_suffix('%') {
        (d, Spec::Percent)
    } else {
        (digits, Spec::Fixed)
    };
    let n: usize = digits.parse().map_err(|_| bad())?;
    Ok(kind(n))
}

/// Formats `v` as `format!` does for an `f64` with this spec.
fn format_value(v: f64, spec: Spec) -> String {
    match spec {
        Spec::Display => format!("{v}"),
        Spec::Fixed(n) => format!("{v:.n$}"),
        Spec::SignedFixed(n) => format!("{v:+.n$}"),
        Spec::Percent(n) => format!("{:.n$}", 100.0 * v),
        Spec::Exp(None) => format!("{v:e}"),
        Spec::Exp(Some(n)) => format!("{v:.n$e}"),
    }
}

/// Renders `template`, looking each `{name}` up in `evidence` first and then
/// in `extra` (values the prose shows that are not evidence, such as a
/// theoretical reference computed only for the sentence).
///
/// # Errors
/// [`ProseError`] for an unknown name, an unsupported spec or an unbalanced brace.
pub fn render(template: &str, evidence: &[(String, f64)], extra: &[(&str, f64)]) -> Result<String, ProseError> {
    render_with_text(template, evidence, extra, &[])
}

/// [`render`], with `text` as a last place to look up a name written without a
/// spec: words a sentence shows that are not numbers (a list of matrix entries,
/// a permutation), so the sentence can still be one template.
///
/// # Errors
/// [`ProseError`] for an unknown name, a spec on a text name, an unsupported
/// spec or an unbalanced brace.
pub fn render_with_text(
    template: &str,
    evidence: &[(String, f64)],
    extra: &[(&str, f64)],
    text: &[(&str, &str)],
) -> Result<String, ProseError> {
    let mut out = String::with_capacity(template.len() + 16);
    let mut rest = template;
    let mut offset = 0;
    while let Some(i) = rest.find(['{', '}']) {
        out.push_str(&rest[..i]);
        let brace = rest.as_bytes()[i];
        let after = &rest[i + 1..];
        if after.as_bytes().first() == Some(&brace) {
            out.push(char::from(brace));
            rest = &after[1..];
            offset += i + 2;
            continue;
        }
        if brace == b'}' {
            return Err(ProseError::Unbalanced { at: offset + i });
        }
        let end = after.find('}').ok_or(ProseError::Unbalanced { at: offset + i })?;
        let field = &after[..end];
        let (name, spec) = match field.split_once(':') {
            Some((n, s)) => (n, Some(s)),
            None => (field, None),
        };
        let value = evidence
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| *v)
            .or_else(|| extra.iter().find(|(k, _)| *k == name).map(|(_, v)| *v));
        match (value, text.iter().find(|(k, _)| *k == name)) {
            (Some(value), _) => out.push_str(&format_value(value, parse_spec(name, spec)?)),
            (None, Some((_, words))) => match spec {
                None => out.push_str(words),
                Some(spec) => return Err(ProseError::BadSpec { name: name.into(), spec: spec.into() }),
            },
            (None, None) => return Err(ProseError::UnknownName { name: name.into() }),
        }
        rest = &after[end + 1..];
        offset += i + 1 + end + 1;
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ev(pairs: &[(&str, f64)]) -> Vec<(String, f64)> {
        pairs.iter().map(|(k, v)| ((*k).to_string(), *v)).collect()
    }

    #[test]
    fn renders_like_format() {
        let e = ev(&[("kd", -9.2), ("err", 3.925e-16), ("t", 0.1), ("n", 96.0)]);
        let x = 1.518;
        let got = render("Kd = {kd:.1}, error {err:.1e}, t = {t} s, {n} runs, {os:.2} % {{literal}}", &e, &[("os", x)])
            .unwrap();
        let kd = -9.2_f64;
        let err = 3.925e-16_f64;
        let t = 0.1_f64;
        let n = 96.0_f64;
        assert_eq!(got, format!("Kd = {kd:.1}, error {err:.1e}, t = {t} s, {n} runs, {x:.2} % {{literal}}"));
        // Evidence wins over an extra value of the same name.
        assert_eq!(render("{t}", &e, &[("t", 5.0)]).unwrap(), "0.1");
    }

    #[test]
    fn mistakes_are_errors() {
        let e = ev(&[("a", 1.0)]);
        assert_eq!(render("{b}", &e, &[]), Err(ProseError::UnknownName { name: "b".into() }));
        assert_eq!(render("{a:>8}", &e, &[]), Err(ProseError::BadSpec { name: "a".into(), spec: ">8".into() }));
        assert_eq!(render("{a:.x}", &e, &[]), Err(ProseError::BadSpec { name: "a".into(), spec: ".x".into() }));
        assert_eq!(render("{a:+e}", &e, &[]), Err(ProseError::BadSpec { name: "a".into(), spec: "+e".into() }));
        assert_eq!(render("x {a", &e, &[]), Err(ProseError::Unbalanced { at: 2 }));
        assert_eq!(render("x } y", &e, &[]), Err(ProseError::Unbalanced { at: 2 }));
        // Control: the same template with the name present renders.
        assert_eq!(render("{a:.2}", &e, &[]).unwrap(), "1.00");
    }

    #[test]
    fn text_fills_names_without_a_spec() {
        let e = ev(&[("n", 2.0)]);
        let got = render_with_text("{n} entries {list}", &e, &[], &[("list", "(1,2) (3,4)")]).unwrap();
        assert_eq!(got, "2 entries (1,2) (3,4)");
        // Control: text takes no number format.
        assert_eq!(
            render_with_text("{list:.1}", &e, &[], &[("list", "x")]),
            Err(ProseError::BadSpec { name: "list".into(), spec: ".1".into() })
        );
    }

    proptest! {
        /// Every supported spec renders exactly as `format!` does, for any finite value.
        #[test]
        fn matches_format_for_any_value(v in proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO, n in 0usize..8) {
            let e = ev(&[("v", v)]);
            prop_assert_eq!(render("{v}", &e, &[]).unwrap(), format!("{v}"));
            prop_assert_eq!(render(&format!("{{v:.{n}}}"), &e, &[]).unwrap(), format!("{v:.n$}"));
            prop_assert_eq!(render(&format!("<{{v:.{n}e}}>"), &e, &[]).unwrap(), format!("<{v:.n$e}>"));
            prop_assert_eq!(render("{v:e}", &e, &[]).unwrap(), format!("{v:e}"));
            prop_assert_eq!(render(&format!("{{v:+.{n}}}"), &e, &[]).unwrap(), format!("{v:+.n$}"));
            prop_assert_eq!(render(&format!("{{v:.{n}%}} %"), &e, &[]).unwrap(), format!("{:.n$} %", 100.0 * v));
        }
    }
}
