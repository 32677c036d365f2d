//! Reliability of keel-guidance's public entry points: LOS, constant bearing,
//! range/bearing and the offset aim refuse bad input with a typed error
//! naming the input and entry, keep the path state after a refusal, never
//! command a non-finite velocity, and are continuous where angles wrap.

// Set-up values that are valid by construction are unwrapped.
#![allow(clippy::unwrap_used)]

use keel_guidance::{ConstantBearing, GuidanceError, Los, OffsetAim, OffsetFrame, RangeBearing};
use keel_math::{Entry, Reason};
use keel_tests::{Wrong, bad, extreme, names, not_positive};
use nalgebra::Vector2;
use proptest::prelude::*;
use std::f64::consts::PI;

/// Whether `e` is a typed refusal of a number (non-finite, overflowing, or negative).
fn refuses_a_number(e: &GuidanceError) -> bool {
    matches!(e.invalid().map(|i| i.reason), Some(Reason::NotFinite | Reason::Overflow | Reason::Negative))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// LOS refuses fewer than two waypoints, duplicates, non-finite
    /// coordinates and non-positive distances, each with its own variant or
    /// named input; a non-finite position leaves the path state unchanged.
    /// Constant bearing refuses non-positive parameters and non-finite inputs.
    #[test]
    fn los_and_constant_bearing_refusals(v in bad(), d in not_positive(), x in -1e3f64..1e3, y in -1e3f64..1e3) {
        let p = Vector2::new(x, y);
        let q = p + Vector2::new(100.0, 0.0);
        let mut wrong = Wrong::default();
        wrong.expect("no waypoints", Los::new(vec![], 10.0, 1.0) == Err(GuidanceError::TooFewWaypoints(0)), || "not TooFewWaypoints(0)".into());
        wrong.expect("one waypoint", Los::new(vec![p], 10.0, 1.0) == Err(GuidanceError::TooFewWaypoints(1)), || "not TooFewWaypoints(1)".into());
        wrong.expect(
            "duplicate",
            matches!(Los::new(vec![p, p], 10.0, 1.0), Err(GuidanceError::DuplicateWaypoint { first: 1, second: 2, .. })),
            || "not DuplicateWaypoint 1, 2".into(),
        );
        let named = |r: Result<Los, GuidanceError>, input, entry, reason: Reason| match r {
            Ok(_) => Err("accepted".to_string()),
            Err(e) => names(e.invalid(), input, entry, &reason),
        };
        wrong.check("non-finite waypoint", named(Los::new(vec![p, Vector2::new(v, 0.0)], 10.0, 1.0), "waypoints", Entry::Element(2, 1), Reason::NotFinite));
        wrong.check("lookahead", named(Los::new(vec![p, q], d, 1.0), "lookahead Δ", Entry::Whole, Reason::NotPositive));
        wrong.check("acceptance radius", named(Los::new(vec![p, q], 10.0, d), "acceptance radius R", Entry::Whole, Reason::NotPositive));
        let mut los = Los::new(vec![p, q, q + Vector2::new(0.0, 100.0)], 10.0, 1.0).unwrap();
        los.update(&(p + Vector2::new(50.0, 3.0))).unwrap();
        let before = los.clone();
        let e = los.update(&Vector2::new(v, 0.0)).unwrap_err();
        wrong.check("non-finite position", names(e.invalid(), "p", Entry::Index(1), &Reason::NotFinite));
        wrong.expect("non-finite position", los == before, || "path state changed".into());
        let cb_named = |r: Result<ConstantBearing, GuidanceError>, input| match r {
            Ok(_) => Err("accepted".to_string()),
            Err(e) => names(e.invalid(), input, Entry::Whole, &Reason::NotPositive),
        };
        wrong.check("U_a,max", cb_named(ConstantBearing::new(d, 100.0), "U_a,max"));
        wrong.check("Δ", cb_named(ConstantBearing::new(3.0, d), "Δ"));
        let cb = ConstantBearing::new(3.0, 100.0).unwrap();
        let e = cb.command(&Vector2::new(v, 1.0), &Vector2::zeros()).unwrap_err();
        wrong.check("command p̃", names(e.invalid(), "p̃", Entry::Index(1), &Reason::NotFinite));
        let e = cb.command(&Vector2::new(1.0, 1.0), &Vector2::new(0.0, v)).unwrap_err();
        wrong.check("command v_t", names(e.invalid(), "v_t", Entry::Index(2), &Reason::NotFinite));
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// LOS on a path heading due south-ish (path angle near ±π): the desired
    /// course does not jump when the vessel crosses the path (cross-track sign change).
    #[test]
    fn los_has_no_jump_at_pi(tilt in -1e-3f64..1e-3, e in 1e-6f64..0.5) {
        let a = Vector2::new(1000.0, 0.0);
        let b = Vector2::new(0.0, 1000.0 * tilt);
        let mut los = Los::new(vec![a, b], 20.0, 1.0).unwrap();
        let mid = (a + b) * 0.5;
        let c1 = los.update(&(mid + Vector2::new(0.0, e))).unwrap().chi_d;
        let c2 = los.update(&(mid - Vector2::new(0.0, e))).unwrap().chi_d;
        prop_assert!(keel_math::ssa(c1 - c2).abs() <= 2.0 * e / 20.0 * 1.01 + 1e-9, "χ_d jumps {c1} → {c2}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(192))]

    /// Constant bearing, range/bearing and offset aim fed extreme numbers in
    /// each input: every `Ok` command has finite v_d, U_d, k (and
    /// 0 ≤ k ≤ U_a,max); every refusal is a typed error. Far away the law
    /// still commands the full approach speed (the naive ‖p̃‖/√(p̃ᵀp̃ + Δ²)
    /// gives ∞/∞ = NaN there).
    #[test]
    fn guidance_extreme_inputs(v in extreme()) {
        const INPUTS: [&str; 6] = ["p(1)", "p(2)", "p_t(1)", "p_t(2)", "v_t(1) / ψ", "v_t(2) / ψ_t"];
        let law = ConstantBearing::new(3.0, 100.0).unwrap();
        let mut wrong = Wrong::default();
        for (which, input) in INPUTS.iter().enumerate() {
            let mut x = [10.0, -20.0, 300.0, 400.0, 1.0, -0.5];
            x[which] = v;
            let (p, p_t, v_t) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]), Vector2::new(x[4], x[5]));
            let check = |wrong: &mut Wrong, what: &str, c: Result<keel_guidance::Command, GuidanceError>, uses_v: bool| {
                let case = format!("{input} = {v}: {what}");
                match c {
                    Ok(c) => {
                        let chi_ok = c.chi_d.is_none_or(|chi| (-PI..PI).contains(&chi));
                        let ok = (v.is_finite() || !uses_v)
                            && c.v_d.iter().all(|z| z.is_finite())
                            && c.u_d.is_finite()
                            && (0.0..=3.0).contains(&c.k)
                            && chi_ok;
                        wrong.expect(&case, ok, || format!("{c:?}"));
                    }
                    Err(e) => wrong.expect(&case, uses_v && refuses_a_number(&e), || format!("{e}")),
                }
            };
            check(&mut wrong, "track", law.track(&p, &p_t, &v_t), true);
            check(&mut wrong, "command", law.command(&p, &v_t), which != 2 && which != 3);
            match RangeBearing::measure(&p, x[4], &p_t) {
                Ok(rb) => {
                    let finite = rb.range().is_finite() && rb.bearing().is_finite();
                    wrong.expect(&format!("{input}: measure"), finite, || format!("{rb:?}"));
                    check(&mut wrong, "track_range_bearing", law.track_range_bearing(&rb, x[5], &v_t), true);
                    let pe_ok = rb.position_error(x[5]).is_ok() == x[5].is_finite();
                    wrong.expect(&format!("{input}: position_error"), pe_ok, || "accepts exactly the finite ψ".into());
                }
                Err(e) => wrong.expect(&format!("{input}: measure"), refuses_a_number(&e), || format!("{e}")),
            }
            for frame in [OffsetFrame::ShipHeading, OffsetFrame::TargetCourse] {
                let case = format!("{input}: offset aim {frame:?}");
                match OffsetAim::new(Vector2::new(x[0], x[1]), frame) {
                    Ok(aim) => match aim.point(&p_t, &v_t, x[5]) {
                        Ok(a) => wrong.expect(&case, a.iter().all(|z| z.is_finite()), || format!("{a:?}")),
                        Err(e) => wrong.expect(&case, e == GuidanceError::TargetAtRest || refuses_a_number(&e), || format!("{e}")),
                    },
                    Err(e) => wrong.check(&case, names(e.invalid(), "offset", Entry::Index(which + 1), &Reason::NotFinite)),
                }
            }
        }
        if v.is_finite() && v.abs() > 1e200 {
            let c = law.command(&Vector2::new(v, 1.0), &Vector2::zeros()).unwrap();
            wrong.expect("far away", (c.k - 3.0).abs() < 1e-12 && (c.u_d - 3.0).abs() < 1e-9, || format!("{c:?}"));
        }
        let speed_ok = law.approach_speed(v).is_ok() == (v.is_finite() && v >= 0.0);
        wrong.expect("approach_speed", speed_ok, || "accepts exactly the finite non-negative distances".into());
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// LOS fed an extreme position: finite errors and course, or a typed
    /// error (NotFinite naming p, or Overflow) with the active segment and
    /// finished flag unchanged.
    #[test]
    fn los_extreme_positions(v in extreme(), which in 0usize..2) {
        let wps = vec![Vector2::zeros(), Vector2::new(100.0, 100.0), Vector2::new(200.0, 0.0)];
        let mut los = Los::new(wps, 20.0, 5.0).unwrap();
        los.update(&Vector2::new(99.0, 99.0)).unwrap();
        let before = los.clone();
        let mut p = Vector2::new(120.0, 90.0);
        p[which] = v;
        match los.update(&p) {
            Ok(c) => {
                prop_assert!(v.is_finite(), "a non-finite position was accepted");
                prop_assert!([c.chi_d, c.path_angle, c.cross_track, c.along_track].iter().all(|z| z.is_finite()), "{c:?}");
            }
            Err(e) => {
                let reason = if v.is_finite() { Reason::Overflow } else { Reason::NotFinite };
                let i = e.invalid();
                prop_assert!(i.is_some_and(|i| std::mem::discriminant(&i.reason) == std::mem::discriminant(&reason)), "{e}");
                if !v.is_finite() {
                    prop_assert_eq!(names(i, "p", Entry::Index(which + 1), &Reason::NotFinite), Ok(()));
                }
                prop_assert_eq!(&los, &before);
            }
        }
    }
}
