//! Reliability of keel-control's public entry points: the heading autopilot,
//! the DP PID, the surge-speed controller and the reference model refuse bad
//! parameters and inputs with a typed error naming the input and entry, keep
//! their state after a refusal, never return a non-finite command, and are
//! continuous as ψ crosses ±π.

// Set-up values that are valid by construction are unwrapped.
#![allow(clippy::unwrap_used)]

use keel_control::ControlError;
use keel_control::dp::{DpGains, DpPid};
use keel_control::heading::HeadingPd;
use keel_control::reference::ReferenceModel3;
use keel_control::speed::SurgeSpeed;
use keel_math::{Definiteness, Entry, Reason};
use keel_tests::{Wrong, bad, extreme, names, not_positive};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use std::f64::consts::PI;

/// A constructor fed one bad parameter: the case's name, the call, and what
/// the refusal must name.
type ParamCase = (&'static str, fn(f64) -> Result<(), ControlError>, &'static str, Entry, Reason);

fn unit_gains() -> DpGains {
    DpGains::from_matrices(Matrix3::identity(), Matrix3::identity(), Matrix3::zeros()).unwrap()
}

const NP: Reason = Reason::NotPositive;

/// Every parameter that must be finite and positive, one case each.
const PARAM_CASES: &[ParamCase] = &[
    ("HeadingPd T", |v| HeadingPd::new(v, 0.1, 0.05, 0.8, 0.1).map(drop), "T", Entry::Whole, NP),
    ("HeadingPd K", |v| HeadingPd::new(50.0, v, 0.05, 0.8, 0.1).map(drop), "K", Entry::Whole, NP),
    ("HeadingPd omega0", |v| HeadingPd::new(50.0, 0.1, v, 0.8, 0.1).map(drop), "omega0", Entry::Whole, NP),
    ("HeadingPd zeta", |v| HeadingPd::new(50.0, 0.1, 0.05, v, 0.1).map(drop), "zeta", Entry::Whole, NP),
    ("HeadingPd h", |v| HeadingPd::new(50.0, 0.1, 0.05, 0.8, v).map(drop), "h", Entry::Whole, NP),
    ("SurgeSpeed m", |v| SurgeSpeed::new(v, 1e3, 0.1, 0.1).map(drop), "m", Entry::Whole, NP),
    ("SurgeSpeed lambda", |v| SurgeSpeed::new(1e5, 1e3, v, 0.1).map(drop), "lambda", Entry::Whole, NP),
    ("SurgeSpeed h", |v| SurgeSpeed::new(1e5, 1e3, 0.1, v).map(drop), "h", Entry::Whole, NP),
    (
        "ReferenceModel3 omega(2)",
        |v| ReferenceModel3::new([0.1, v, 0.1], [1.0; 3], 0.1, [0.0; 3]).map(drop),
        "omega",
        Entry::Index(2),
        NP,
    ),
    (
        "ReferenceModel3 zeta(3)",
        |v| ReferenceModel3::new([0.1; 3], [1.0, 1.0, v], 0.1, [0.0; 3]).map(drop),
        "zeta",
        Entry::Index(3),
        NP,
    ),
    ("ReferenceModel3 h", |v| ReferenceModel3::new([0.1; 3], [1.0; 3], v, [0.0; 3]).map(drop), "h", Entry::Whole, NP),
    ("DpPid h", |v| DpPid::new(unit_gains(), [1.0; 3], v).map(drop), "h", Entry::Whole, NP),
];

/// Limits, where +∞ is a legitimate "no limit" and everything else not positive is refused.
const LIMIT_CASES: &[ParamCase] = &[
    (
        "rudder limit",
        |v| HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1)?.with_rudder_limit(v).map(drop),
        "delta_max",
        Entry::Whole,
        NP,
    ),
    ("DP force limit", |v| DpPid::new(unit_gains(), [1.0, v, 1.0], 0.1).map(drop), "tau_max", Entry::Index(2), NP),
];

fn check_cases(wrong: &mut Wrong, cases: &[ParamCase], v: f64) {
    for (case, call, input, entry, reason) in cases {
        match call(v) {
            Ok(()) => wrong.expect(case, false, || format!("{v} accepted")),
            Err(e) => wrong.check(case, names(e.invalid(), input, *entry, reason)),
        }
    }
}

/// The contract every checked update keeps, for any input: either `Ok` with
/// every output finite, or a typed `Err` (`NotFinite` for a non-finite input,
/// `Overflow` for a huge one) with the object exactly as before. A NaN or
/// infinite input must always be an `Err`.
macro_rules! ok_finite_or_unchanged {
    ($obj:ident, $before:expr, $res:expr, $outputs:expr, $input_bad:expr) => {{
        match $res {
            Ok(out) => {
                prop_assert!(!$input_bad, "a non-finite input was accepted");
                let outs: Vec<f64> = $outputs(out);
                prop_assert!(outs.iter().all(|v| v.is_finite()), "Ok with a non-finite output: {:?}", outs);
            }
            Err(e) => {
                let reason = e.invalid().map(|i| i.reason);
                // A finite but huge heading is refused as beyond keel_math::angle::MAX_ANGLE (issue #21 item 9).
                let beyond =
                    Some(Reason::OutOfRange { min: -keel_math::angle::MAX_ANGLE, max: keel_math::angle::MAX_ANGLE });
                let expected = if $input_bad { Some(Reason::NotFinite) } else { Some(Reason::Overflow) };
                prop_assert!(reason == expected || (!$input_bad && reason == beyond), "{}", e);
                prop_assert_eq!(&$obj, &$before, "state changed by a refused update ({})", e);
            }
        }
    }};
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Controllers refuse zero, negative or non-finite time constants, gains,
    /// sample times and limits, naming the parameter.
    #[test]
    fn controllers_refuse_bad_parameters(v in not_positive()) {
        let mut wrong = Wrong::default();
        check_cases(&mut wrong, PARAM_CASES, v);
        if v != f64::INFINITY {
            check_cases(&mut wrong, LIMIT_CASES, v);
        }
        // Zero quadratic drag d is allowed (documented); negative or non-finite is not.
        match SurgeSpeed::new(1e5, v, 0.1, 0.1) {
            Ok(_) => wrong.expect("SurgeSpeed d", v == 0.0, || format!("{v} accepted")),
            Err(e) => wrong.check("SurgeSpeed d", names(e.invalid(), "d", Entry::Whole, &Reason::Negative)),
        }
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// Control: +∞ is accepted as "no limit" by both limits.
    #[test]
    fn infinite_limits_are_accepted(_x in 0u8..1) {
        for (case, call, ..) in LIMIT_CASES {
            prop_assert!(call(f64::INFINITY).is_ok(), "{case}");
        }
    }

    /// DP gain matrices: an indefinite Kp or a non-finite Kd entry is refused, naming the matrix and entry.
    #[test]
    fn dp_gains_refuse_indefinite(k in 0usize..3, v in 1e-3f64..1e6, w in bad()) {
        let mut wrong = Wrong::default();
        let mut kp = Matrix3::identity();
        kp[(k, k)] = -v;
        let e = DpGains::from_matrices(kp, Matrix3::identity(), Matrix3::zeros()).unwrap_err();
        wrong.check("indefinite Kp", names(e.invalid(), "Kp", Entry::Element(k + 1, k + 1), &Reason::NotPositiveDefinite(Definiteness::Definite)));
        let mut kd = Matrix3::identity();
        kd[(k, (k + 1) % 3)] = w;
        let e = DpGains::from_matrices(Matrix3::identity(), kd, Matrix3::zeros()).unwrap_err();
        wrong.check("non-finite Kd", names(e.invalid(), "Kd", Entry::Element(k + 1, (k + 1) % 3 + 1), &Reason::NotFinite));
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// Heading autopilot: the rudder command is continuous as ψ crosses ±π
    /// (ψ̃ is wrapped), and so is the integrator.
    #[test]
    fn heading_pd_has_no_jump_at_pi(eps in 1e-9f64..1e-3, psi_d in -PI..PI) {
        // ψ̃ = ssa(ψ − ψ_d) itself jumps by 2π where ψ − ψ_d crosses ±π, i.e. for ψ_d ≈ 0 here.
        prop_assume!(psi_d.abs() > 2.0 * eps);
        let mk = || HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap().with_integral(0.001).unwrap();
        let (mut a, mut b) = (mk(), mk());
        let d1 = a.update(PI - eps, 0.0, psi_d, 0.0).unwrap();
        let d2 = b.update(-PI + eps, 0.0, psi_d, 0.0).unwrap();
        let scale = a.kp() * 2.0 * eps + 1e-9;
        prop_assert!((d1 - d2).abs() <= scale * 1.01, "δ jumps {d1} → {d2}");
        prop_assert!((a.integral() - b.integral()).abs() <= 0.1 * 2.0 * eps * 1.01 + 1e-12);
        // The same across a wrapped set point.
        let (mut c, mut d) = (mk(), mk());
        let e1 = c.update(0.3, 0.0, PI - eps, 0.0).unwrap();
        let e2 = d.update(0.3, 0.0, -PI + eps, 0.0).unwrap();
        prop_assert!((e1 - e2).abs() <= scale * 1.01);
    }

    /// Heading autopilot: a non-finite input is refused by `update`, naming
    /// it, and the integrator is unchanged (it would otherwise be poisoned with NaN).
    #[test]
    fn heading_pd_refuses_non_finite(v in bad()) {
        let mut wrong = Wrong::default();
        for (which, input) in ["psi", "r", "psi_d", "r_d"].into_iter().enumerate() {
            let mut a = HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap().with_integral(0.001).unwrap();
            a.update(0.2, 0.0, 0.0, 0.0).unwrap();
            let before = a;
            let mut x = [0.2, 0.0, 0.0, 0.0];
            x[which] = v;
            let e = a.update(x[0], x[1], x[2], x[3]).unwrap_err();
            wrong.check(input, names(e.invalid(), input, Entry::Whole, &Reason::NotFinite));
            wrong.expect(input, a == before, || "integrator changed".into());
            wrong.expect(input, a.update(0.2, 0.0, 0.0, 0.0).is_ok_and(f64::is_finite), || "unusable after the refusal".into());
        }
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// DP PID and surge-speed controllers: a non-finite input is refused by
    /// `update`, naming the input and its 1-based entry, and the integrator is unchanged.
    #[test]
    fn dp_and_speed_refuse_non_finite(v in bad()) {
        let g = DpGains::from_matrices(Matrix3::identity(), Matrix3::identity(), Matrix3::identity()).unwrap();
        let mut wrong = Wrong::default();
        let z = Vector3::new(1.0, -1.0, 0.2);
        for (i, input) in ["eta", "nu", "eta_d", "eta_d_dot"].into_iter().enumerate() {
            for j in 0..3 {
                let mut c = DpPid::new(g, [10.0; 3], 0.1).unwrap();
                c.update(&z, &Vector3::zeros(), &Vector3::zeros(), &Vector3::zeros()).unwrap();
                let before = c;
                let mut x = [z, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()];
                x[i][j] = v;
                let case = format!("{input}({})", j + 1);
                let e = c.update(&x[0], &x[1], &x[2], &x[3]).unwrap_err();
                wrong.check(&case, names(e.invalid(), input, Entry::Index(j + 1), &Reason::NotFinite));
                wrong.expect(&case, c == before, || "integrator changed".into());
            }
        }
        for (which, input) in ["u", "u_d", "u_d_dot"].into_iter().enumerate() {
            let mut s = SurgeSpeed::new(1e5, 1e3, 0.1, 0.1).unwrap();
            s.update(1.0, 2.0, 0.0).unwrap();
            let before = s;
            let mut y = [1.0, 2.0, 0.0];
            y[which] = v;
            let e = s.update(y[0], y[1], y[2]).unwrap_err();
            wrong.check(input, names(e.invalid(), input, Entry::Whole, &Reason::NotFinite));
            wrong.expect(input, s == before, || "integrator changed".into());
        }
        prop_assert!(wrong.is_empty(), "{}", wrong.report());
    }

    /// DP controller: ψ crossing ±π gives a continuous command.
    #[test]
    fn dp_has_no_jump_at_pi(eps in 1e-9f64..1e-3, x in -10.0f64..10.0, y in -10.0f64..10.0) {
        let g = DpGains::from_matrices(Matrix3::identity() * 1e4, Matrix3::identity() * 1e5, Matrix3::zeros()).unwrap();
        let mut a = DpPid::new(g, [1e9; 3], 0.1).unwrap();
        let mut b = DpPid::new(g, [1e9; 3], 0.1).unwrap();
        let eta_d = Vector3::new(0.0, 0.0, PI - 1e-3);
        let t1 = a.update(&Vector3::new(x, y, PI - eps), &Vector3::zeros(), &eta_d, &Vector3::zeros()).unwrap();
        let t2 = b.update(&Vector3::new(x, y, -PI + eps), &Vector3::zeros(), &eta_d, &Vector3::zeros()).unwrap();
        let tol = 1e4 * (x.hypot(y) + 1.0) * 4.0 * eps + 1e-6;
        prop_assert!((t1 - t2).norm() <= tol, "τ jumps {t1} → {t2}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(192))]

    /// Heading autopilot fed NaN, ±∞, huge and tiny numbers in any input:
    /// finite rudder and integrator, or a typed error (`NotFinite` naming the
    /// input, or `Overflow`) with the autopilot unchanged. With a rudder limit
    /// an accepted command never exceeds it.
    #[test]
    fn heading_pd_extreme_inputs(v in extreme(), which in 0usize..4) {
        let mut a = HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap().with_integral(0.001).unwrap();
        a.update(0.2, 0.01, 0.0, 0.0).unwrap();
        let before = a;
        let mut x = [0.2, 0.01, 0.0, 0.0];
        x[which] = v;
        let res = a.update(x[0], x[1], x[2], x[3]);
        if !v.is_finite() {
            let e = res.as_ref().unwrap_err();
            prop_assert_eq!(e.invalid().map(|i| i.input), Some(["psi", "r", "psi_d", "r_d"][which]));
        }
        ok_finite_or_unchanged!(a, before, res, |d: f64| vec![d, a.integral()], !v.is_finite());
        let mut l = HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap().with_rudder_limit(0.6).unwrap();
        let before = l;
        let res = l.update(x[0], x[1], x[2], x[3]);
        if let Ok(d) = res {
            prop_assert!(d.abs() <= 0.6, "limited rudder {d}");
        }
        ok_finite_or_unchanged!(l, before, res, |d: f64| vec![d], !v.is_finite());
    }

    /// Huge yaw-rate errors overflow `Kd (r − r_d)`: a typed `Overflow`, not an infinite rudder.
    #[test]
    fn heading_pd_overflow_is_typed(r in 1e308f64..f64::MAX) {
        let mut a = HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap();
        let before = a;
        let e = a.update(0.0, r, 0.0, -r).unwrap_err();
        prop_assert_eq!(names(e.invalid(), "delta", Entry::Whole, &Reason::Overflow), Ok(()));
        prop_assert_eq!(a, before);
    }

    /// DP PID fed extreme numbers in any entry: finite τ and integrator, or a
    /// typed error with the controller unchanged.
    #[test]
    fn dp_pid_extreme_inputs(v in extreme(), which in 0usize..12, limited in prop::bool::ANY) {
        let g = DpGains::from_matrices(Matrix3::identity() * 1e4, Matrix3::identity() * 1e5, Matrix3::identity())
            .unwrap();
        let lim = if limited { [1e6; 3] } else { [f64::INFINITY; 3] };
        let mut c = DpPid::new(g, lim, 0.1).unwrap();
        let z = Vector3::new(1.0, -1.0, 0.2);
        c.update(&z, &Vector3::zeros(), &Vector3::zeros(), &Vector3::zeros()).unwrap();
        let before = c;
        let mut x = [z, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()];
        x[which / 3][which % 3] = v;
        let res = c.update(&x[0], &x[1], &x[2], &x[3]);
        let integral = *c.integral();
        ok_finite_or_unchanged!(
            c, before, res,
            |t: Vector3<f64>| t.iter().chain(integral.iter()).copied().collect(),
            !v.is_finite()
        );
    }

    /// Surge-speed controller fed extreme numbers: finite thrust or a typed
    /// error with the controller unchanged; `d|u|u` with u ≈ 1e200 overflows
    /// and must be refused, not returned as ±∞.
    #[test]
    fn surge_speed_extreme_inputs(v in extreme(), which in 0usize..3) {
        let mut s = SurgeSpeed::new(1e5, 1e3, 0.1, 0.1).unwrap();
        s.update(1.0, 2.0, 0.0).unwrap();
        let before = s;
        let mut y = [1.0, 2.0, 0.0];
        y[which] = v;
        let res = s.update(y[0], y[1], y[2]);
        ok_finite_or_unchanged!(s, before, res, |t: f64| vec![t, s.integral()], !v.is_finite());
        if which == 0 && v.is_finite() && v.abs() > 1e160 {
            let e = s.update(y[0], y[1], y[2]).unwrap_err();
            prop_assert_eq!(names(e.invalid(), "tau", Entry::Whole, &Reason::Overflow), Ok(()));
        }
    }

    /// Reference model: a non-finite set-point is refused naming `r(i)`, a
    /// huge one either moves the filter to finite values or is refused, and a
    /// refusal leaves `(η_d, η̇_d, η̈_d)` exactly as they were.
    #[test]
    fn reference_model_extreme_setpoints(v in extreme(), which in 0usize..3, steps in 1usize..20) {
        let mut rm = ReferenceModel3::new([0.05, 0.05, 0.04], [0.9; 3], 0.5, [1.0, -2.0, 0.3]).unwrap();
        for _ in 0..steps {
            rm.update(&Vector3::new(10.0, 5.0, -0.5)).unwrap();
        }
        let before = rm;
        let mut r = Vector3::new(10.0, 5.0, -0.5);
        r[which] = v;
        let res = rm.update(&r);
        if !v.is_finite() {
            let e = res.as_ref().unwrap_err();
            prop_assert_eq!(names(e.invalid(), "r", Entry::Index(which + 1), &Reason::NotFinite), Ok(()));
        }
        ok_finite_or_unchanged!(
            rm, before, res,
            |(p, q, a): (Vector3<f64>, Vector3<f64>, Vector3<f64>)| p.iter().chain(q.iter()).chain(a.iter()).copied().collect(),
            !v.is_finite()
        );
    }

    /// Constructors fed huge and tiny (but positive, finite) parameters:
    /// either every gain they derive is finite, or a typed refusal (a derived
    /// gain that overflows, or a step that is unstable) naming what overflowed.
    #[test]
    fn controller_constructors_extreme_magnitudes(
        v in prop_oneof![Just(f64::MAX), 1e150f64..1e308, Just(1e-300), Just(5e-324)],
        which in 0usize..5,
    ) {
        let typed = |e: &ControlError| {
            e.invalid().is_some_and(|i| matches!(i.reason, Reason::Overflow | Reason::UnstableStep { .. } | Reason::StepTooLong { .. } | Reason::NotPositive))
        };
        let mut p = [50.0, 0.1, 0.05, 0.8, 0.1];
        p[which] = v;
        match HeadingPd::new(p[0], p[1], p[2], p[3], p[4]) {
            Ok(a) => prop_assert!(a.kp().is_finite() && a.kd().is_finite(), "{} {}", a.kp(), a.kd()),
            Err(e) => prop_assert!(typed(&e), "HeadingPd: {e}"),
        }
        let mut q = [1e5, 1e3, 0.1, 0.1];
        q[which % 4] = v;
        match SurgeSpeed::new(q[0], q[1], q[2], q[3]) {
            Ok(s) => prop_assert!(s.kp().is_finite() && s.ki().is_finite()),
            Err(e) => prop_assert!(typed(&e), "SurgeSpeed: {e}"),
        }
        let mut w = [0.05; 3];
        w[which % 3] = v;
        let m = Matrix3::from_diagonal(&Vector3::new(4.4e7, 6.9e7, 6.9e10));
        let d = Matrix3::from_diagonal(&Vector3::new(4e5, 3e5, 8.7e8));
        match DpGains::pole_placement(&m, &d, w, [1.0; 3]).and_then(|g| g.with_integral_rule(w)) {
            Ok(g) => prop_assert!(g.kp().iter().chain(g.kd().iter()).chain(g.ki().iter()).all(|x| x.is_finite())),
            Err(e) => prop_assert!(e.invalid().is_some(), "DpGains: {e}"),
        }
        // A reference model that is accepted never diverges on a unit step.
        match ReferenceModel3::new(w, [1.0; 3], 0.5, [0.0; 3]) {
            Ok(mut rm) => {
                let mut last = 0.0;
                for _ in 0..2000 {
                    last = rm.update(&Vector3::new(1.0, 1.0, 1.0)).unwrap().0.norm();
                }
                prop_assert!(last.is_finite() && last < 10.0, "{last}");
            }
            Err(e) => prop_assert!(typed(&e), "ReferenceModel3: {e}"),
        }
    }
}

/// Control for the magnitude test: at ordinary magnitudes every constructor
/// accepts, so the `Ok` branches above are reachable.
#[test]
fn ordinary_magnitudes_are_accepted() {
    assert!(HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).is_ok());
    assert!(SurgeSpeed::new(1e5, 1e3, 0.1, 0.1).is_ok());
    assert!(ReferenceModel3::new([0.05; 3], [1.0; 3], 0.5, [0.0; 3]).is_ok());
}
