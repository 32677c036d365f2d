//! Reliability of keel-sim's scenarios: configuration files with unknown
//! keys, wrong types or truncation are refused naming the key; unusable
//! numbers are refused before a step is taken; and the INS/GNSS scenario
//! keeps stated bounds through a GNSS outage and a 100 m GNSS jump. Signals
//! are read from the typed sample fields.

// Set-up values that are valid by construction are unwrapped.
#![allow(clippy::unwrap_used)]

use keel_math::{Entry, Reason};
use keel_sim::SimError;
use keel_sim::ins::{InsRun, InsSample, InsScenario, InsScenarioError, Outlier};
use keel_sim::tracking::{TrackingConfig, TrackingError};
use keel_tests::{Wrong, names, not_positive};
use proptest::prelude::*;

#[test]
fn scenario_configs_refuse_unknown_keys_wrong_types_and_truncation() {
    const INS: &[(&str, &str, &str)] = &[
        ("misspelt key", "duratoin = 10.0", "duratoin"),
        ("wrong type", "duration = \"long\"", "duration"),
        ("truncated array", "outage = [100.0,", "outage"),
        ("misspelt nested key", "[filter]\nh = 0.01\nt_bb = 3.0", "t_bb"),
        ("outlier without offset", "[outlier]\ntime = 3.0", "offset"),
    ];
    for (case, text, named) in INS {
        let e = toml::from_str::<InsScenario>(text).unwrap_err().to_string();
        assert!(e.contains(named), "{case}: {e} does not name {named}");
    }
    let ok = toml::from_str::<InsScenario>("duration = 10.0\noutage = [2.0, 4.0]").unwrap();
    assert_eq!(ok.outage, Some([2.0, 4.0]));

    const TRACKING: &[(&str, &str, &str)] = &[
        ("unknown key", "h = 0.1\nspeed_of_light = 3e8", "speed_of_light"),
        ("wrong type", "h = [0.1]", "h"),
        ("unclosed table", "[ship\n", "ship"),
    ];
    for (case, text, named) in TRACKING {
        let e = toml::from_str::<TrackingConfig>(text).unwrap_err().to_string();
        assert!(e.contains(named), "{case}: {e} does not name {named}");
    }
}

/// A scenario number spoiled with `v`, and whether the refusal is the expected one.
type ScenarioCase = (&'static str, fn(&mut InsScenario, f64), fn(&InsScenarioError, f64) -> bool);

fn timing(e: &InsScenarioError, what: &str) -> bool {
    matches!(e, InsScenarioError::Sim(SimError::Timing(m)) if m.contains(what))
}

fn estimation(e: &InsScenarioError, input: &str, entry: Entry) -> bool {
    matches!(e, InsScenarioError::Estimation(e) if names(e.invalid(), input, entry, &Reason::NotPositive).is_ok())
}

const INS_CASES: &[ScenarioCase] = &[
    (
        "duration",
        |s, v| s.duration = v,
        |e, v| {
            if v == 0.0 {
                // Zero steps: refused by the scenario itself, naming the duration.
                matches!(e, InsScenarioError::Input(i) if i.input == "duration")
            } else {
                timing(e, "duration")
            }
        },
    ),
    ("filter h", |s, v| s.filter.h = v, |e, _| timing(e, "sample time h")),
    ("filter T_b", |s, v| s.filter.t_b = v, |e, _| estimation(e, "T_b", Entry::Whole)),
    // Refused by the scenario's own key check (issue #21 item 7), before the filter sees it.
    (
        "gnss_sigma(2)",
        |s, v| s.filter.gnss_sigma[1] = v,
        |e, _| matches!(e, InsScenarioError::Input(i) if names(Some(i), "filter.gnss_sigma", Entry::Index(2), &Reason::NotPositive).is_ok()),
    ),
    ("observer K1", |s, v| s.observer_gains[0] = v, |e, _| estimation(e, "K1", Entry::Whole)),
];

/// A tracking number spoiled with `v`, and what the timing error must mention.
type TrackingCase = (&'static str, fn(&mut TrackingConfig, f64), &'static str);

const TRACKING_CASES: &[TrackingCase] =
    &[("tracking duration", |t, v| t.duration = v, "duration"), ("tracking h", |t, v| t.h = v, "sample time h")];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Unusable scenario numbers are refused by `run`/`simulate` with the
    /// error that names them, not run into NaN.
    #[test]
    fn scenario_with_bad_numbers_is_refused(v in not_positive()) {
        let mut wrong = Wrong::default();
        for (case, spoil, expected) in INS_CASES {
            let mut s = InsScenario { duration: 1.0, ..InsScenario::default() };
            spoil(&mut s, v);
            match s.run() {
                Ok(_) => wrong.expect(case, false, || format!("{v} accepted")),
                Err(e) => wrong.expect(case, expected(&e, v), || format!("{v}: {e}")),
            }
        }
        for (case, spoil, what) in TRACKING_CASES {
            // A zero duration is a legitimate empty tracking run.
            if *case == "tracking duration" && v == 0.0 {
                continue;
            }
            let mut t = TrackingConfig { duration: 1.0, ..TrackingConfig::default() };
            spoil(&mut t, v);
            match keel_sim::tracking::simulate(&t) {
                Ok(_) => wrong.expect(case, false, || format!("{v} accepted")),
                Err(e) => wrong.expect(case, matches!(&e, TrackingError::Sim(SimError::Timing(m)) if m.contains(what)), || format!("{v}: {e}")),
            }
        }
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }
}

#[test]
fn scenario_gnss_every_zero_is_refused() {
    let s = InsScenario { gnss_every: 0, duration: 1.0, ..InsScenario::default() };
    let e = s.run().unwrap_err();
    assert!(matches!(&e, InsScenarioError::Invalid(m) if m.contains("gnss_every")), "{e}");
    // Control: the default (a fix every 100 steps) runs.
    assert!(InsScenario { duration: 1.0, ..InsScenario::default() }.run().is_ok());
}

/// Filter 1σ of the position, `√trace P_pos` (m).
fn pos_sd(s: &InsSample) -> f64 {
    (s.sd_p_n.powi(2) + s.sd_p_e.powi(2) + s.sd_p_d.powi(2)).sqrt()
}

/// A 120 s GNSS outage (t ∈ [100, 220) s). Bounds: during the outage the
/// position error never exceeds 3·√(trace P_pos) of the filter's own covariance,
/// and that covariance grows (√trace at the end > 5× before); 10 s after GNSS
/// returns the error is below 5 m and √trace is back below 2× its pre-outage value.
#[test]
fn gnss_outage_error_follows_covariance_and_recovers() {
    for seed in [11, 12, 13] {
        let s = InsScenario { seed, duration: 260.0, outage: Some([100.0, 220.0]), ..InsScenario::default() };
        let run = s.run().unwrap();
        let at = |time: f64| &run.samples[run.samples.iter().position(|s| s.t >= time).unwrap()];
        let before = &run.samples[run.samples.iter().position(|s| s.t >= 100.0).unwrap() - 1];
        let (end, after) = (at(219.99), at(230.0));
        let worst = run
            .samples
            .iter()
            .filter(|s| s.t >= before.t && s.t < end.t)
            .map(|s| s.pos_err / pos_sd(s))
            .fold(0.0, f64::max);
        let growth = pos_sd(end) / pos_sd(before);
        println!(
            "seed {seed}: worst err/σ {worst:.2}, σ growth {growth:.1}, err at end {:.2} m, σ {:.2} m, 10 s after {:.2} m",
            end.pos_err,
            pos_sd(end),
            after.pos_err
        );
        assert!(worst <= 3.0, "seed {seed}: outage error reached {worst:.2} σ");
        assert!(growth > 5.0, "seed {seed}: covariance grew only {growth:.1}×");
        assert!(after.pos_err < 5.0, "seed {seed}: error {:.2} m 10 s after GNSS returned", after.pos_err);
        assert!(pos_sd(after) < 2.0 * pos_sd(before), "seed {seed}: covariance not recovered");
        assert!(run.epochs.iter().filter(|e| e.t >= 220.0).all(|e| e.accepted), "returning fixes gated out");
    }
}

/// A 100 m GNSS jump at t = 150 s is gated and the estimate moves less than
/// 3 m from the jump-free run with the same seed (the only difference is the one
/// fix the gate refused). Control: without the gate the estimate moves > 20 m.
#[test]
fn gnss_jump_of_100_m_is_gated() {
    let base = InsScenario { seed: 21, duration: 200.0, ..InsScenario::default() };
    let jump = InsScenario { outlier: Some(Outlier { time: 150.0, offset: [100.0, 0.0, 0.0] }), ..base.clone() };
    let (a, b) = (base.run().unwrap(), jump.run().unwrap());
    let hit = b.epochs.iter().find(|e| e.t >= 150.0).unwrap();
    assert!(!hit.accepted, "the 100 m fix got through, NIS {}", hit.nis);
    let moved = |x: &InsRun, y: &InsRun| {
        assert_eq!(x.samples.len(), y.samples.len());
        x.samples
            .iter()
            .zip(&y.samples)
            .map(|(p, q)| {
                ((p.phat_n - q.phat_n).powi(2) + (p.phat_e - q.phat_e).powi(2) + (p.phat_d - q.phat_d).powi(2)).sqrt()
            })
            .fold(0.0, f64::max)
    };
    let d = moved(&a, &b);
    assert!(d < 3.0, "gated jump still moved the estimate {d:.2} m");
    let open = |s: &InsScenario| {
        let mut s = s.clone();
        s.filter.gate_probability = None;
        s.run().unwrap()
    };
    let d_open = moved(&open(&base), &open(&jump));
    assert!(d_open > 20.0, "control: ungated jump moved only {d_open:.2} m");
}
