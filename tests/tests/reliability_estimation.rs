//! Reliability of keel-estimation's public entry points: the Kalman filter,
//! the INS/GNSS filter and the heading observer refuse bad input with a typed
//! error naming the input and entry, keep their state after a refusal, and
//! stay numerically healthy over long runs. The slow covariance run is
//! `#[ignore]`d: `cargo test --release -p keel-tests --test reliability_estimation -- --ignored`.

// Set-up values that are valid by construction are unwrapped.
#![allow(clippy::unwrap_used)]

use keel_estimation::ins::{Mat9, Vec9};
use keel_estimation::{HeadingObserver, InsGnss, InsGnssConfig, KalmanFilter};
use keel_math::validate::ensure_positive_definite;
use keel_math::{Definiteness, Entry, Reason, ssa};
use keel_tests::{Wrong, bad, names, not_positive};
use nalgebra::{Matrix2, SMatrix, SVector, Vector3};
use proptest::prelude::*;
use std::f64::consts::PI;

fn ins_filter() -> InsGnss {
    let mut p0 = Mat9::identity();
    for i in 6..9 {
        p0[(i, i)] = 1e-4;
    }
    InsGnss::new(InsGnssConfig::default(), Vec9::zeros(), p0).unwrap()
}

/// A case of a measurement update: its name, how it spoils (y, C, R) with the
/// bad value `v` (and the good variance `r`), and what the refusal must name.
type UpdateCase = (&'static str, fn(&mut [f64; 4], f64, f64), &'static str, Entry, Reason);

const NOT_PD: Reason = Reason::NotPositiveDefinite(Definiteness::Definite);

/// `[y, C(1,1), C(1,2), R]` spoiled one way each.
const UPDATE_CASES: &[UpdateCase] = &[
    ("non-finite y", |m, v, _| m[0] = v, "y", Entry::Index(1), Reason::NotFinite),
    ("non-finite C", |m, v, _| m[2] = v, "C", Entry::Element(1, 2), Reason::NotFinite),
    ("non-finite R", |m, v, _| m[3] = v, "R", Entry::Index(1), Reason::NotFinite),
    ("negative R", |m, _, r| m[3] = -r, "R", Entry::Element(1, 1), NOT_PD),
    ("zero R", |m, _, _| m[3] = 0.0, "R", Entry::Element(1, 1), NOT_PD),
];

/// A filter parameter spoiled with `v`, and the name the refusal must carry.
type ConfigCase = (&'static str, fn(&mut InsGnssConfig, f64), &'static str, Entry, Reason);

const CONFIG_CASES: &[ConfigCase] = &[
    ("h", |c, v| c.h = v, "h", Entry::Whole, Reason::NotPositive),
    ("T_b", |c, v| c.t_b = v, "T_b", Entry::Whole, Reason::NotPositive),
    ("g", |c, v| c.g = v, "g", Entry::Whole, Reason::NotPositive),
    ("gnss_sigma(3)", |c, v| c.gnss_sigma[2] = v, "gnss_sigma", Entry::Index(3), Reason::NotPositive),
    (
        "gate probability",
        |c, v| c.gate_probability = Some(v),
        "p",
        Entry::Whole,
        Reason::OutOfOpenRange { min: 0.0, max: 1.0 },
    ),
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// P0 asymmetric, indefinite or non-finite is refused, naming P0 or x0 and the entry.
    #[test]
    fn kalman_refuses_bad_p0(a in 0.1f64..10.0, off in 0.5f64..5.0, v in bad()) {
        let x0 = SVector::<f64, 2>::zeros();
        let mut wrong = Wrong::default();
        let e = KalmanFilter::<2, 1>::new(x0, Matrix2::new(a, off, -off, a)).unwrap_err();
        wrong.check("asymmetric", names(e.invalid(), "P0", Entry::Element(1, 2), &Reason::NotSymmetric { diff: 0.0 }));
        let e = KalmanFilter::<2, 1>::new(x0, Matrix2::new(a, a + off, a + off, a)).unwrap_err();
        wrong.check("indefinite", names(e.invalid(), "P0", Entry::Element(2, 2), &NOT_PD));
        let e = KalmanFilter::<2, 1>::new(SVector::<f64, 2>::new(v, 0.0), Matrix2::identity()).unwrap_err();
        wrong.check("non-finite x0", names(e.invalid(), "x0", Entry::Index(1), &Reason::NotFinite));
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// A refused measurement update leaves x̂ and P exactly as they were, and
    /// names the spoiled input and entry.
    #[test]
    fn kalman_update_refusal_keeps_state(v in bad(), r in 0.1f64..10.0) {
        let mut wrong = Wrong::default();
        for (case, spoil, input, entry, reason) in UPDATE_CASES {
            let mut kf = KalmanFilter::<2, 1>::new(SVector::<f64, 2>::new(1.0, -2.0), Matrix2::new(2.0, 0.3, 0.3, 1.0)).unwrap();
            let before = kf.clone();
            let mut m = [0.5, 1.0, 0.0, r];
            spoil(&mut m, v, r);
            let (y, c, rr) = (SVector::<f64, 1>::new(m[0]), SMatrix::<f64, 1, 2>::new(m[1], m[2]), SMatrix::<f64, 1, 1>::new(m[3]));
            match kf.update(&y, &c, &rr, None) {
                Ok(_) => wrong.expect(case, false, || "accepted".into()),
                Err(e) => wrong.check(case, names(e.invalid(), input, *entry, reason)),
            }
            wrong.expect(case, kf == before, || "state changed by a refused update".into());
        }
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// INS/GNSS: a non-finite IMU axis, heading or fix is refused naming it,
    /// and the filter is unchanged; a huge (1e300) fix is gated out, the
    /// filter again unchanged.
    #[test]
    fn ins_refusals_keep_state(v in bad(), huge in prop_oneof![Just(1e300), Just(-1e300), Just(1e150)]) {
        let mut f = ins_filter();
        f.predict(&Vector3::new(0.1, 0.0, -9.81), 0.3).unwrap();
        let before = f.clone();
        let mut wrong = Wrong::default();
        for axis in 0..3 {
            let mut a = Vector3::new(0.0, 0.0, -9.81);
            a[axis] = v;
            let case = format!("a_imu({})", axis + 1);
            wrong.check(&case, names(f.predict(&a, 0.0).unwrap_err().invalid(), "a_imu", Entry::Index(axis + 1), &Reason::NotFinite));
            wrong.expect(&case, f == before, || "state changed".into());
            let mut y = Vector3::zeros();
            y[axis] = v;
            let case = format!("fix y({})", axis + 1);
            wrong.check(&case, names(f.update_gnss(&y).unwrap_err().invalid(), "y", Entry::Index(axis + 1), &Reason::NotFinite));
            wrong.expect(&case, f == before, || "state changed".into());
            y[axis] = huge;
            let case = format!("huge fix y({})", axis + 1);
            match f.update_gnss(&y) {
                Ok(inn) => wrong.expect(&case, !inn.accepted, || format!("a {huge} m fix was accepted")),
                Err(e) => wrong.expect(&case, false, || format!("a finite {huge} m fix must be gated, not refused: {e}")),
            }
            wrong.expect(&case, f == before, || "state changed".into());
        }
        wrong.check("psi", names(f.predict(&Vector3::zeros(), v).unwrap_err().invalid(), "psi", Entry::Whole, &Reason::NotFinite));
        wrong.expect("psi", f == before, || "state changed".into());
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// Filter parameters: zero, negative or non-finite is refused, naming the parameter.
    #[test]
    fn ins_config_refuses_bad_parameters(v in not_positive()) {
        let mut wrong = Wrong::default();
        for (case, spoil, input, entry, reason) in CONFIG_CASES {
            let mut cfg = InsGnssConfig::default();
            spoil(&mut cfg, v);
            match InsGnss::new(cfg, Vec9::zeros(), Mat9::identity()) {
                Ok(_) => wrong.expect(case, false, || format!("{v} accepted")),
                Err(e) => wrong.check(case, names(e.invalid(), input, *entry, reason)),
            }
        }
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// Observer: non-positive gains or sample time are refused naming them; a
    /// non-finite reading is refused naming it, with the state unchanged.
    #[test]
    fn observer_refusals(v in not_positive(), w in bad()) {
        let mut wrong = Wrong::default();
        let cases: [(&str, [f64; 3]); 3] = [("K1", [v, 0.16, 0.01]), ("K2", [1.0, v, 0.01]), ("h", [1.0, 0.16, v])];
        for (input, [k1, k2, h]) in cases {
            match HeadingObserver::new(k1, k2, h, 0.0, 0.0) {
                Ok(_) => wrong.expect(input, false, || format!("{v} accepted")),
                Err(e) => wrong.check(input, names(e.invalid(), input, Entry::Whole, &Reason::NotPositive)),
            }
        }
        let mut o = HeadingObserver::new(1.0, 0.16, 0.01, 3.0, 0.01).unwrap();
        o.step(0.01, 3.1).unwrap();
        let before = o.clone();
        wrong.check("r_gyro", names(o.step(w, 3.0).unwrap_err().invalid(), "r_gyro", Entry::Whole, &Reason::NotFinite));
        wrong.check("psi_compass", names(o.step(0.0, w).unwrap_err().invalid(), "psi_compass", Entry::Whole, &Reason::NotFinite));
        wrong.expect("readings", o == before, || "state changed by a refused step".into());
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// Heading across ±π: a compass reading just past −π after one just below +π
    /// moves the observer estimate by a wrapped amount of order K₁h·|Δψ|, not 2π.
    #[test]
    fn observer_has_no_jump_at_pi(eps in 1e-6f64..0.05, side in prop::bool::ANY) {
        let psi0 = if side { PI - eps } else { -PI + eps };
        let mut o = HeadingObserver::new(1.0, 0.16, 0.01, psi0, 0.0).unwrap();
        let mut prev = o.heading();
        for k in 0..200 {
            // The true heading turns through ±π at 0.1 rad/s (0.001 rad per sample).
            let psi = ssa(psi0 + if side { 1.0 } else { -1.0 } * 0.001 * k as f64);
            o.step(if side { 0.1 } else { -0.1 }, psi).unwrap();
            let jump = ssa(o.heading() - prev).abs();
            prop_assert!(jump < 0.01, "observer jumped by {jump} rad at step {k}");
            prop_assert!((-PI..PI).contains(&o.heading()));
            prev = o.heading();
        }
    }
}

/// Compass spike. One sample off by 1 rad moves ψ̂ by at most K₁h·1 rad ≈
/// 0.01 rad (exactly Φ₁₁'s complement), and 20 s later the estimate is back
/// within 1e-3 rad of the spike-free run.
#[test]
fn compass_spike_is_bounded_and_forgotten() {
    let mk = || HeadingObserver::new(1.0, 0.16, 0.01, 0.5, 0.0).unwrap();
    let (mut a, mut b) = (mk(), mk());
    let mut worst = 0.0f64;
    for k in 0..3000 {
        let psi = ssa(0.5 + 0.05 * (k as f64 * 0.01));
        let spike = if k == 500 { 1.0 } else { 0.0 };
        a.step(0.05, psi).unwrap();
        b.step(0.05, ssa(psi + spike)).unwrap();
        let d = ssa(a.heading() - b.heading()).abs();
        worst = worst.max(d);
        if k > 2500 {
            assert!(d < 1e-3, "spike not forgotten at step {k}: {d}");
        }
    }
    assert!(worst <= 1.0 * 0.01 * 1.01 && worst > 0.005, "spike moved ψ̂ by {worst} rad");
}

fn covariance_stays_spd(steps: usize) {
    let mut f = ins_filter();
    let mut worst_asym = 0.0f64;
    for k in 0..steps {
        let psi = ssa(0.37 * k as f64 * 1e-3);
        let a = Vector3::new(0.1 * (k as f64 * 1e-2).sin(), 0.05, -9.81);
        f.predict(&a, psi).unwrap();
        if k % 100 == 99 {
            f.update_gnss(&f.position()).unwrap();
        }
        let p = f.covariance();
        worst_asym = worst_asym.max((p - p.transpose()).amax());
        if k % 10_000 == 0 || k + 1 == steps {
            ensure_positive_definite(p, "P").unwrap();
            assert!(p.iter().all(|v| v.is_finite()));
        }
    }
    assert_eq!(worst_asym, 0.0, "P lost exact symmetry");
    // Steady state: the position σ settled (not collapsed, not grown) after the run.
    let sd = f.covariance()[(0, 0)].sqrt();
    assert!((0.05..1.0).contains(&sd), "position σ {sd} m at the end");
}

/// 10⁶ filter steps (10⁴ GNSS updates): P symmetric positive definite throughout.
#[test]
fn covariance_spd_over_a_million_steps() {
    covariance_stays_spd(1_000_000);
}

/// The 10⁷ steps; slow in the opt-level-1 test profile. Run with
/// `cargo test --release -p keel-tests --test reliability_estimation -- --ignored`.
#[test]
#[ignore = "10^7 steps: run with --release -- --ignored"]
fn covariance_spd_over_ten_million_steps() {
    covariance_stays_spd(10_000_000);
}
