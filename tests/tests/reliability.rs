//! Reliability (issue 10): bad input at the public entry points, faults with a
//! stated bound, and long-run numerical health.
//!
//! Every bad input must give a typed `Err` whose message names the problem —
//! never a panic, never `Ok` with NaN inside — and a filter, observer or
//! controller updated in place must keep its previous state after a refusal.
//! The slow covariance run is `#[ignore]`d: `cargo test --release -p keel-tests
//! --test reliability -- --ignored`.

// Helpers shared by the tests unwrap set-up values that are valid by construction.
#![allow(clippy::unwrap_used)]

use keel_allocation::PseudoInverse;
use keel_control::dp::{DpGains, DpPid};
use keel_control::heading::HeadingPd;
use keel_control::reference::ReferenceModel3;
use keel_control::speed::SurgeSpeed;
use keel_estimation::ins::{Mat9, Vec9};
use keel_estimation::{HeadingObserver, InsGnss, InsGnssConfig, KalmanFilter};
use keel_guidance::{ConstantBearing, GuidanceError, Los, OffsetAim, OffsetFrame, RangeBearing};
use keel_math::rotation::{GIMBAL_MARGIN, jzyx, tzyx};
use keel_math::validate::ensure_positive_definite;
use keel_math::{Definiteness, Entry, MathError, Reason, ssa};
use keel_models::ModelError;
use keel_models::rig::Rig;
use keel_models::ship::{Nomoto, Ship, Surge};
use keel_models::thruster::{Thruster, ThrusterError, ThrusterKind, ThrusterLayout, ThrusterLimits};
use keel_sim::ins::{InsScenario, Outlier};
use keel_sim::tracking::TrackingConfig;
use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2, Vector3, Vector6};
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

const RIG: &str = include_str!("../../crates/models/data/exam2018.toml");

/// A value that no entry point may accept as a number.
fn bad() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// Zero, negative, NaN or infinite: not a usable gain or time constant.
fn not_positive() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(-0.0), -1e300..-1e-300, Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// NaN, ±∞, and finite numbers at the edges of the f64 range: ±f64::MAX,
/// huge (1e150…1e308), tiny (1e-300, the smallest subnormal) and zero.
fn extreme() -> impl Strategy<Value = f64> {
    prop_oneof![
        bad(),
        Just(f64::MAX),
        Just(-f64::MAX),
        1e150f64..1e308,
        -1e308f64..-1e150,
        Just(1e-300),
        Just(-5e-324),
        Just(f64::MIN_POSITIVE),
        Just(0.0),
    ]
}

fn ins_filter() -> InsGnss {
    let mut p0 = Mat9::identity();
    for i in 6..9 {
        p0[(i, i)] = 1e-4;
    }
    InsGnss::new(InsGnssConfig::default(), Vec9::zeros(), p0).unwrap()
}

fn azimuth(x: f64, y: f64) -> Result<Thruster, ThrusterError> {
    Thruster::new(ThrusterKind::Azimuth, Vector3::new(x, y, 10.0), 2e5, ThrusterLimits::exam2018())
}

// ---------------------------------------------------------------- vessel files

/// Replaces the `n`-th numeric literal inside the matrix rows of the rig file.
fn replace_entry(n: usize, with: &str) -> String {
    let start = RIG.find("m_rb").unwrap();
    let mut count = 0;
    let mut out = String::with_capacity(RIG.len());
    let mut done = false;
    for tok in RIG[start..].split_inclusive([',', '[', ']']) {
        let trimmed = tok.trim_end_matches([',', ']', '[']).trim();
        let is_num = !trimmed.is_empty() && trimmed.parse::<f64>().is_ok() && !done;
        if is_num && count == n {
            out.push_str(&tok.replacen(trimmed, with, 1));
            done = true;
        } else {
            out.push_str(tok);
        }
        if is_num {
            count += 1;
        }
    }
    format!("{}{}", &RIG[..start], out)
}

#[test]
fn rig_file_is_accepted_as_shipped() {
    let rig = Rig::from_toml_str(RIG).unwrap();
    assert!(rig.mass() > 0.0);
    // The entry rewriter is the identity when it writes back the same value.
    assert_eq!(Rig::from_toml_str(&replace_entry(0, "0.0027e10")).unwrap().m_rb(), rig.m_rb());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any truncation before the last matrix row ends is refused with a parse error.
    #[test]
    fn truncated_rig_file_is_refused(frac in 0.0f64..1.0) {
        let end = RIG.rfind(']').unwrap();
        let mut cut = (frac * end as f64) as usize;
        while !RIG.is_char_boundary(cut) {
            cut -= 1;
        }
        let e = Rig::from_toml_str(&RIG[..cut]).unwrap_err();
        let short_matrix = matches!(e.invalid(), Some(i) if matches!(i.reason, Reason::WrongLength { expected: 6, .. }));
        prop_assert!(matches!(e, ModelError::Parse(_)) || short_matrix, "{e}");
    }

    /// A NaN or infinite matrix entry anywhere is refused and the message names the matrix.
    #[test]
    fn non_finite_rig_entry_is_named(n in 0usize..144, which in 0usize..3) {
        let lit = ["nan", "inf", "-inf"][which];
        let e = Rig::from_toml_str(&replace_entry(n, lit)).unwrap_err();
        let names = ["M_RB", "M_A", "D", "G"];
        let at = Entry::Element((n % 36) / 6 + 1, n % 6 + 1);
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.entry, i.reason)), Some((names[n / 36], at, Reason::NotFinite)), "{}", e);
    }

    /// Huge finite entries (1e300) never come back as Ok with an infinite or NaN inverse.
    #[test]
    fn huge_rig_entry_never_gives_non_finite_model(n in 0usize..144) {
        if let Ok(rig) = Rig::from_toml_str(&replace_entry(n, "1e300")) {
            prop_assert!(rig.mass_matrix_inverse().iter().all(|v| v.is_finite()));
            prop_assert!(rig.mass_matrix().iter().all(|v| v.is_finite()));
        }
    }

    /// Breaking the symmetry of M_A (entry (i,j), i ≠ j) is refused as NotSymmetric.
    #[test]
    fn asymmetric_added_mass_is_refused(i in 0usize..6, j in 0usize..6, v in 1e6f64..1e9) {
        prop_assume!(i != j);
        let rig = Rig::from_toml_str(RIG).unwrap();
        let mut m_a = *rig.m_a();
        m_a[(i, j)] += v;
        let e = Rig::new(rig.mass(), *rig.m_rb(), m_a, *rig.d(), *rig.g()).unwrap_err();
        let (r, c) = (i.min(j) + 1, i.max(j) + 1);
        prop_assert!(matches!(e.invalid(), Some(x) if x.input == "M_A" && x.entry == Entry::Element(r, c) && matches!(x.reason, Reason::NotSymmetric { .. })), "{e}");
    }

    /// A negative diagonal entry in D (indefinite damping) is refused.
    #[test]
    fn indefinite_damping_is_refused(k in 0usize..6, v in 1e3f64..1e12) {
        let rig = Rig::from_toml_str(RIG).unwrap();
        let mut d = *rig.d();
        d[(k, k)] = -v;
        let e = Rig::new(rig.mass(), *rig.m_rb(), *rig.m_a(), d, *rig.g()).unwrap_err();
        let semi = Reason::NotPositiveDefinite(Definiteness::Semidefinite);
        prop_assert!(matches!(e.invalid(), Some(x) if x.input == "D" && x.reason == semi), "{e}");
    }

    /// Mass must be finite and positive.
    #[test]
    fn bad_mass_is_refused(m in not_positive()) {
        let rig = Rig::from_toml_str(RIG).unwrap();
        let e = Rig::new(m, *rig.m_rb(), *rig.m_a(), *rig.d(), *rig.g()).unwrap_err();
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some(("mass", Reason::NotPositive)), "{}", e);
    }
}

#[test]
fn rig_file_unknown_key_and_wrong_type_are_named() {
    let e = Rig::from_toml_str(&format!("{RIG}\nballast = 3.0\n")).unwrap_err();
    assert!(e.to_string().contains("ballast"), "{e}");
    let e = Rig::from_toml_str(&RIG.replacen("mass = 27162500.0", "mass = \"heavy\"", 1)).unwrap_err();
    assert!(matches!(e, ModelError::Parse(_)) && e.to_string().contains("mass"), "{e}");
    let e = Rig::from_toml_str(&RIG.replacen("name = \"exam2018\"", "", 1)).unwrap_err();
    assert!(e.to_string().contains("name"), "{e}");
    // A 6×5 row.
    // (Blanking the first entry leaves `[ , …]`, which is not TOML: the
    // parser names the line.)
    let e = Rig::from_toml_str(&replace_entry(0, "")).unwrap_err();
    assert!(matches!(e, ModelError::Parse(_)) && e.to_string().contains("line 10"), "{e}");
}

// ---------------------------------------------------------------- scenario configs

#[test]
fn scenario_configs_refuse_unknown_keys_wrong_types_and_truncation() {
    let e = toml::from_str::<InsScenario>("duratoin = 10.0").unwrap_err();
    assert!(e.to_string().contains("duratoin"), "{e}");
    let e = toml::from_str::<InsScenario>("duration = \"long\"").unwrap_err();
    assert!(e.to_string().contains("duration") || e.to_string().contains("float"), "{e}");
    assert!(toml::from_str::<InsScenario>("outage = [100.0,").is_err());
    assert!(toml::from_str::<InsScenario>("[filter]\nh = 0.01\nt_bb = 3.0").unwrap_err().to_string().contains("t_bb"));
    assert!(toml::from_str::<InsScenario>("[outlier]\ntime = 3.0").is_err(), "outlier without offset");
    let ok = toml::from_str::<InsScenario>("duration = 10.0\noutage = [2.0, 4.0]").unwrap();
    assert_eq!(ok.outage, Some([2.0, 4.0]));

    let e = toml::from_str::<TrackingConfig>("h = 0.1\nspeed_of_light = 3e8").unwrap_err();
    assert!(e.to_string().contains("speed_of_light"), "{e}");
    assert!(toml::from_str::<TrackingConfig>("h = [0.1]").is_err());
    assert!(toml::from_str::<TrackingConfig>("[ship\n").is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Unusable scenario numbers are refused by `run`/`simulate`, not run into NaN.
    #[test]
    fn scenario_with_bad_numbers_is_refused(v in not_positive(), which in 0usize..5) {
        // A zero duration is a legitimate empty run.
        prop_assume!(!(which == 0 && v == 0.0));
        let mut s = InsScenario { duration: 1.0, ..InsScenario::default() };
        match which {
            0 => s.duration = v,
            1 => s.filter.h = v,
            2 => s.filter.t_b = v,
            3 => s.filter.gnss_sigma[1] = v,
            _ => s.observer_gains[0] = v,
        }
        prop_assert!(s.run().is_err());
        let mut t = TrackingConfig { duration: 1.0, ..TrackingConfig::default() };
        if which == 0 { t.duration = v } else { t.h = v }
        prop_assert!(keel_sim::tracking::simulate(&t).is_err());
    }
}

#[test]
fn scenario_gnss_every_zero_is_refused() {
    let s = InsScenario { gnss_every: 0, duration: 1.0, ..InsScenario::default() };
    assert!(s.run().unwrap_err().to_string().contains("gnss_every"));
}

// ---------------------------------------------------------------- estimation

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// P0 asymmetric, indefinite or non-finite is refused.
    #[test]
    fn kalman_refuses_bad_p0(a in 0.1f64..10.0, off in 0.5f64..5.0, v in bad()) {
        let x0 = SVector::<f64, 2>::zeros();
        let asym = Matrix2::new(a, off, -off, a);
        let e = KalmanFilter::<2, 1>::new(x0, asym).unwrap_err();
        prop_assert!(matches!(e.invalid(), Some(i) if i.input == "P0" && matches!(i.reason, Reason::NotSymmetric { .. })), "{e}");
        let indef = Matrix2::new(a, a + off, a + off, a);
        let e = KalmanFilter::<2, 1>::new(x0, indef).unwrap_err();
        let def = Reason::NotPositiveDefinite(Definiteness::Definite);
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.entry, i.reason)), Some(("P0", Entry::Element(2, 2), def)));
        let e = KalmanFilter::<2, 1>::new(SVector::<f64, 2>::new(v, 0.0), Matrix2::identity()).unwrap_err();
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.entry, i.reason)), Some(("x0", Entry::Index(1), Reason::NotFinite)));
    }

    /// A refused measurement update (non-finite y/C/R, indefinite or asymmetric R)
    /// leaves x̂ and P exactly as they were.
    #[test]
    fn kalman_update_refusal_keeps_state(v in bad(), r in 0.1f64..10.0, which in 0usize..5) {
        let mut kf = KalmanFilter::<2, 1>::new(SVector::<f64, 2>::new(1.0, -2.0), Matrix2::new(2.0, 0.3, 0.3, 1.0)).unwrap();
        let before = kf.clone();
        let mut y = SVector::<f64, 1>::new(0.5);
        let mut c = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
        let mut rr = SMatrix::<f64, 1, 1>::new(r);
        match which {
            0 => y[0] = v,
            1 => c[1] = v,
            2 => rr[0] = v,
            3 => rr[0] = -r,
            _ => rr[0] = 0.0,
        }
        let e = kf.update(&y, &c, &rr, None).unwrap_err();
        let def = Reason::NotPositiveDefinite(Definiteness::Definite);
        let expect = [("y", Entry::Index(1), Reason::NotFinite), ("C", Entry::Element(1, 2), Reason::NotFinite),
            ("R", Entry::Index(1), Reason::NotFinite), ("R", Entry::Element(1, 1), def), ("R", Entry::Element(1, 1), def)][which];
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.entry, i.reason)), Some(expect), "case {}: {}", which, e);
        prop_assert_eq!(&kf, &before);
    }

    /// INS/GNSS: non-finite IMU, heading or fix is refused and the filter is unchanged;
    /// a huge (1e300) fix is gated out, the filter again unchanged.
    #[test]
    fn ins_refusals_keep_state(v in bad(), axis in 0usize..3, huge in prop_oneof![Just(1e300), Just(-1e300), Just(1e150)]) {
        let mut f = ins_filter();
        f.predict(&Vector3::new(0.1, 0.0, -9.81), 0.3).unwrap();
        let before = f.clone();
        let mut a = Vector3::new(0.0, 0.0, -9.81);
        a[axis] = v;
        prop_assert!(f.predict(&a, 0.0).is_err());
        prop_assert_eq!(&f, &before);
        prop_assert!(f.predict(&Vector3::zeros(), v).is_err());
        prop_assert_eq!(&f, &before);
        let mut y = Vector3::zeros();
        y[axis] = v;
        prop_assert!(f.update_gnss(&y).is_err());
        prop_assert_eq!(&f, &before);
        y[axis] = huge;
        match f.update_gnss(&y) {
            Ok(inn) => prop_assert!(!inn.accepted, "a {huge} m fix was accepted"),
            Err(e) => prop_assert!(false, "a finite {huge} m fix must be gated, not refused: {e}"),
        }
        prop_assert_eq!(&f, &before);
    }

    /// Filter parameters: zero, negative or non-finite is refused, naming the parameter.
    #[test]
    fn ins_config_refuses_bad_parameters(v in not_positive(), which in 0usize..5) {
        let mut cfg = InsGnssConfig::default();
        let name = ["h", "T_b", "g", "gnss_sigma", "gate"][which];
        match which {
            0 => cfg.h = v,
            1 => cfg.t_b = v,
            2 => cfg.g = v,
            3 => cfg.gnss_sigma[2] = v,
            _ => cfg.gate_probability = Some(v),
        }
        let e = InsGnss::new(cfg, Vec9::zeros(), Mat9::identity()).unwrap_err();
        prop_assert!(which == 4 || e.to_string().contains(name), "{e} does not name {name}");
    }

    /// Observer: non-positive gains / sample time refused; a non-finite reading is
    /// refused with the state unchanged.
    #[test]
    fn observer_refusals(v in not_positive(), w in bad(), which in 0usize..3) {
        let (mut k1, mut k2, mut h) = (1.0, 0.16, 0.01);
        match which { 0 => k1 = v, 1 => k2 = v, _ => h = v }
        prop_assert!(HeadingObserver::new(k1, k2, h, 0.0, 0.0).is_err());
        let mut o = HeadingObserver::new(1.0, 0.16, 0.01, 3.0, 0.01).unwrap();
        o.step(0.01, 3.1).unwrap();
        let before = o.clone();
        prop_assert!(o.step(w, 3.0).is_err());
        prop_assert!(o.step(0.0, w).is_err());
        prop_assert_eq!(&o, &before);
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

/// Compass spike. The INS scenario has no compass-fault option, so the spike is
/// injected into the observer directly: one sample off by 1 rad moves ψ̂ by at
/// most K₁h·1 rad ≈ 0.01 rad (exactly Φ₁₁'s complement), and 20 s later the
/// estimate is back within 1e-3 rad of the spike-free run.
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

// ---------------------------------------------------------------- control

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Controllers refuse zero, negative or non-finite time constants, gains and sample times.
    #[test]
    fn controllers_refuse_bad_parameters(v in not_positive(), which in 0usize..5) {
        let mut p = [50.0, 0.1, 0.05, 0.8, 0.1];
        p[which] = v;
        let e = HeadingPd::new(p[0], p[1], p[2], p[3], p[4]).unwrap_err();
        let name = ["T", "K", "omega0", "zeta", "h"][which];
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some((name, Reason::NotPositive)), "{}", e);
        let mut q = [1e5, 1e3, 0.1, 0.1];
        q[which % 4] = v;
        // Zero quadratic drag d is allowed (documented); negative or non-finite is not.
        if !(which == 1 && v == 0.0) {
            prop_assert!(SurgeSpeed::new(q[0], q[1], q[2], q[3]).is_err());
        }
        let mut om = [0.1, 0.1, 0.1];
        om[which % 3] = v;
        prop_assert!(ReferenceModel3::new(om, [1.0; 3], 0.1, [0.0; 3]).is_err());
        prop_assert!(ReferenceModel3::new([0.1; 3], om, 0.1, [0.0; 3]).is_err());
        prop_assert!(ReferenceModel3::new([0.1; 3], [1.0; 3], v, [0.0; 3]).is_err());
        // +∞ is a legitimate "no limit" for rudder and force limits; everything else is refused.
        if v != f64::INFINITY {
            prop_assert!(HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap().with_rudder_limit(v).is_err());
        }
        let g = DpGains::from_matrices(Matrix3::identity(), Matrix3::identity(), Matrix3::zeros()).unwrap();
        prop_assert!(DpPid::new(g, [1.0, 1.0, 1.0], v).is_err());
        if v != f64::INFINITY {
            prop_assert!(DpPid::new(g, [1.0, v, 1.0], 0.1).is_err());
        }
    }

    /// DP gain matrices: indefinite Kp or non-finite entries are refused.
    #[test]
    fn dp_gains_refuse_indefinite(k in 0usize..3, v in 1e-3f64..1e6, w in bad()) {
        let mut kp = Matrix3::identity();
        kp[(k, k)] = -v;
        prop_assert!(DpGains::from_matrices(kp, Matrix3::identity(), Matrix3::zeros()).is_err());
        let mut kd = Matrix3::identity();
        kd[(k, (k + 1) % 3)] = w;
        prop_assert!(DpGains::from_matrices(Matrix3::identity(), kd, Matrix3::zeros()).is_err());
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

    /// Heading autopilot: a non-finite input is refused by `update` and the
    /// integrator is unchanged (it would otherwise be poisoned with NaN).
    #[test]
    fn heading_pd_refuses_non_finite(v in bad(), which in 0usize..4) {
        let mut a = HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap().with_integral(0.001).unwrap();
        a.update(0.2, 0.0, 0.0, 0.0).unwrap();
        let before = a;
        let mut x = [0.2, 0.0, 0.0, 0.0];
        x[which] = v;
        let e = a.update(x[0], x[1], x[2], x[3]).unwrap_err();
        let name = ["psi", "r", "psi_d", "r_d"][which];
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some((name, Reason::NotFinite)), "{}", e);
        prop_assert_eq!(a, before);
        prop_assert!(a.update(0.2, 0.0, 0.0, 0.0).unwrap().is_finite());
    }

    /// DP PID and surge-speed controllers: a non-finite input is refused by
    /// `update`, naming it, and the integrator is unchanged.
    #[test]
    fn dp_and_speed_refuse_non_finite(v in bad(), which in 0usize..12) {
        let g = DpGains::from_matrices(Matrix3::identity(), Matrix3::identity(), Matrix3::identity()).unwrap();
        let mut c = DpPid::new(g, [10.0; 3], 0.1).unwrap();
        let z = Vector3::new(1.0, -1.0, 0.2);
        c.update(&z, &Vector3::zeros(), &Vector3::zeros(), &Vector3::zeros()).unwrap();
        let before = c;
        let mut x = [z, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()];
        x[which / 3][which % 3] = v;
        let e = c.update(&x[0], &x[1], &x[2], &x[3]).unwrap_err();
        let names = ["eta", "nu", "eta_d", "eta_d_dot"];
        prop_assert!(e.to_string().contains(&format!("{}({})", names[which / 3], which % 3 + 1)), "{}", e);
        prop_assert_eq!(&c, &before);
        let mut s = SurgeSpeed::new(1e5, 1e3, 0.1, 0.1).unwrap();
        s.update(1.0, 2.0, 0.0).unwrap();
        let before = s;
        let mut y = [1.0, 2.0, 0.0];
        y[which % 3] = v;
        prop_assert!(s.update(y[0], y[1], y[2]).is_err());
        prop_assert_eq!(&s, &before);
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

// ---------------------------------------------------------------- allocation and layouts

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Thrusters with a non-finite position or a non-positive K are refused.
    #[test]
    fn thruster_refuses_bad_numbers(v in bad(), k in not_positive()) {
        prop_assert!(azimuth(v, 0.0).is_err());
        prop_assert!(Thruster::new(ThrusterKind::Tunnel, Vector3::zeros(), k, ThrusterLimits::exam2018()).is_err());
    }

    /// Duplicated azimuths (all at one point) cannot produce yaw moment
    /// independently of sway: the pseudo-inverse refuses the layout as rank deficient.
    #[test]
    fn duplicated_layout_is_refused(n in 2usize..5, x in -50.0f64..50.0, y in -30.0f64..30.0) {
        let layout = ThrusterLayout::new((0..n).map(|_| azimuth(x, y).unwrap()).collect()).unwrap();
        let e = PseudoInverse::unweighted(&layout).unwrap_err();
        prop_assert!(e.to_string().contains("rank"), "{e}");
    }

    /// Bad weights and non-finite demands are refused.
    #[test]
    fn allocation_refuses_bad_weights_and_demands(w in not_positive(), v in bad(), i in 0usize..4) {
        let layout = ThrusterLayout::exam2018();
        let mut wts = [1.0; 4];
        wts[i] = w;
        prop_assert!(PseudoInverse::new(&layout, &wts).is_err());
        prop_assert!(PseudoInverse::new(&layout, &wts[..3]).is_err());
        let p = PseudoInverse::unweighted(&layout).unwrap();
        let mut tau = Vector3::new(1e5, 0.0, 0.0);
        tau[i % 3] = v;
        prop_assert!(p.allocate(&tau).is_err());
    }
}

#[test]
fn empty_layout_is_refused() {
    let e = ThrusterLayout::new(vec![]).unwrap_err();
    assert!(e.to_string().contains("empty"), "{e}");
    let two = ThrusterLayout::new(vec![azimuth(0.0, 0.0).unwrap()]).unwrap();
    assert!(two.without(0).is_err());
}

// ---------------------------------------------------------------- guidance

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// LOS refuses fewer than two waypoints, duplicates, non-finite coordinates
    /// and non-positive distances; a non-finite position leaves the path state unchanged.
    #[test]
    fn los_refusals(v in bad(), d in not_positive(), x in -1e3f64..1e3, y in -1e3f64..1e3) {
        let p = Vector2::new(x, y);
        prop_assert!(Los::new(vec![], 10.0, 1.0).is_err());
        prop_assert!(Los::new(vec![p], 10.0, 1.0).is_err());
        prop_assert!(Los::new(vec![p, p], 10.0, 1.0).unwrap_err().to_string().contains("coincide"));
        prop_assert!(Los::new(vec![p, Vector2::new(v, 0.0)], 10.0, 1.0).is_err());
        let q = p + Vector2::new(100.0, 0.0);
        prop_assert!(Los::new(vec![p, q], d, 1.0).is_err());
        prop_assert!(Los::new(vec![p, q], 10.0, d).is_err());
        let mut los = Los::new(vec![p, q, q + Vector2::new(0.0, 100.0)], 10.0, 1.0).unwrap();
        los.update(&(p + Vector2::new(50.0, 3.0))).unwrap();
        let seg = los.segment();
        prop_assert!(los.update(&Vector2::new(v, 0.0)).is_err());
        prop_assert_eq!(los.segment(), seg);
        prop_assert!(ConstantBearing::new(d, 100.0).is_err());
        prop_assert!(ConstantBearing::new(3.0, d).is_err());
        let cb = ConstantBearing::new(3.0, 100.0).unwrap();
        prop_assert!(cb.command(&Vector2::new(v, 1.0), &Vector2::zeros()).is_err());
        prop_assert!(cb.command(&Vector2::new(1.0, 1.0), &Vector2::new(0.0, v)).is_err());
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
        prop_assert!(ssa(c1 - c2).abs() <= 2.0 * e / 20.0 * 1.01 + 1e-9, "χ_d jumps {c1} → {c2}");
    }
}

// ---------------------------------------------------------------- extreme magnitudes at update functions

/// The contract every checked update keeps, for any input: either `Ok` with
/// every output finite, or a typed `Err` with the object exactly as before.
/// A NaN or infinite input must always be an `Err`.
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
    #![proptest_config(ProptestConfig::with_cases(192))]

    /// Heading autopilot fed NaN, ±∞, huge and tiny numbers in any input:
    /// finite rudder and integrator, or a typed error (`NonFinite` naming the
    /// input, or `Overflow`) with the autopilot unchanged.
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
        // Saturated: with a rudder limit, huge errors give the limit, never more.
        let mut l = HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap().with_rudder_limit(0.6).unwrap();
        if let Ok(d) = l.update(x[0], x[1], x[2], x[3]) {
            prop_assert!(d.abs() <= 0.6);
        }
    }

    /// Huge yaw-rate errors overflow `Kd (r − r_d)`: a typed `Overflow`, not an infinite rudder.
    #[test]
    fn heading_pd_overflow_is_typed(r in 1e308f64..f64::MAX) {
        let mut a = HeadingPd::new(50.0, 0.1, 0.05, 0.8, 0.1).unwrap();
        let before = a;
        let e = a.update(0.0, r, 0.0, -r).unwrap_err();
        prop_assert_eq!(e.invalid().map(|i| (i.input, i.reason)), Some(("delta", Reason::Overflow)), "{}", e);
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
            let overflowed = matches!(s.update(y[0], y[1], y[2]), Err(e) if e.invalid().is_some_and(|i| i.reason == Reason::Overflow));
            prop_assert!(overflowed);
        }
    }

    /// Reference model: a non-finite set-point is refused naming `r[i]`, a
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
            match &res {
                Err(e) => prop_assert_eq!(e.invalid().map(|i| (i.input, i.entry)), Some(("r", Entry::Index(which + 1)))),
                other => prop_assert!(false, "{:?}", other),
            }
        }
        ok_finite_or_unchanged!(
            rm, before, res,
            |(p, q, a): (Vector3<f64>, Vector3<f64>, Vector3<f64>)| p.iter().chain(q.iter()).chain(a.iter()).copied().collect(),
            !v.is_finite()
        );
    }

    /// Constructors fed huge and tiny (but positive, finite) parameters: either
    /// refused with a typed error or every gain they derive is finite.
    #[test]
    fn controller_constructors_extreme_magnitudes(
        v in prop_oneof![Just(f64::MAX), 1e150f64..1e308, Just(1e-300), Just(5e-324)],
        which in 0usize..5,
    ) {
        let mut p = [50.0, 0.1, 0.05, 0.8, 0.1];
        p[which] = v;
        if let Ok(a) = HeadingPd::new(p[0], p[1], p[2], p[3], p[4]) {
            prop_assert!(a.kp().is_finite() && a.kd().is_finite(), "{} {}", a.kp(), a.kd());
        }
        let mut q = [1e5, 1e3, 0.1, 0.1];
        q[which % 4] = v;
        if let Ok(s) = SurgeSpeed::new(q[0], q[1], q[2], q[3]) {
            prop_assert!(s.kp().is_finite() && s.ki().is_finite());
        }
        let mut w = [0.05; 3];
        w[which % 3] = v;
        let m = Matrix3::from_diagonal(&Vector3::new(4.4e7, 6.9e7, 6.9e10));
        let d = Matrix3::from_diagonal(&Vector3::new(4e5, 3e5, 8.7e8));
        if let Ok(g) = DpGains::pole_placement(&m, &d, w, [1.0; 3]).and_then(|g| g.with_integral_rule(w)) {
            prop_assert!(g.kp().iter().chain(g.kd().iter()).chain(g.ki().iter()).all(|x| x.is_finite()));
        }
        // A reference model that is accepted never diverges on a unit step.
        if let Ok(mut rm) = ReferenceModel3::new(w, [1.0; 3], 0.5, [0.0; 3]) {
            let mut last = 0.0;
            for _ in 0..2000 {
                last = rm.update(&Vector3::new(1.0, 1.0, 1.0)).unwrap().0.norm();
            }
            prop_assert!(last.is_finite() && last < 10.0, "{last}");
        }
    }

    /// The simplified ship's checked derivative: finite or a typed error.
    #[test]
    fn ship_derivative_extreme_inputs(v in extreme(), which in 0usize..5) {
        let ship = Ship { nomoto: Nomoto::new(20.0, 0.05).unwrap(), surge: Surge::new(1e6, 2e3).unwrap() };
        let mut x = [0.1, 0.01, 2.0, 0.05, 1e4];
        x[which] = v;
        match ship.derivative(&Vector3::new(x[0], x[1], x[2]), x[3], x[4]) {
            Ok(dx) => {
                prop_assert!(v.is_finite());
                prop_assert!(dx.iter().all(|d| d.is_finite()));
            }
            Err(e) => {
                let expected = if v.is_finite() { Reason::Overflow } else { Reason::NotFinite };
                prop_assert_eq!(e.invalid().map(|i| i.reason), Some(expected), "{}", e);
            }
        }
        match ship.surge.steady_speed(v) {
            Ok(u) => prop_assert!(u.is_finite()),
            Err(e) => prop_assert!(!v.is_finite(), "{e}"),
        }
    }

    /// Constant bearing, range/bearing and offset aim fed extreme numbers:
    /// every `Ok` command has finite v_d, U_d, k (and 0 ≤ k ≤ U_a,max); every
    /// refusal is a typed error. Far away the law still commands the full
    /// approach speed (the naive ‖p̃‖/√(p̃ᵀp̃ + Δ²) gives ∞/∞ = NaN there).
    #[test]
    fn guidance_extreme_inputs(v in extreme(), which in 0usize..6) {
        let law = ConstantBearing::new(3.0, 100.0).unwrap();
        let mut x = [10.0, -20.0, 300.0, 400.0, 1.0, -0.5];
        x[which] = v;
        let (p, p_t, v_t) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]), Vector2::new(x[4], x[5]));
        let check = |c: Result<keel_guidance::Command, GuidanceError>, uses_v: bool| -> Result<(), TestCaseError> {
            match c {
                Ok(c) => {
                    prop_assert!(v.is_finite() || !uses_v);
                    prop_assert!(c.v_d.iter().all(|z| z.is_finite()) && c.u_d.is_finite(), "{c:?}");
                    prop_assert!((0.0..=3.0).contains(&c.k), "{c:?}");
                    if let Some(chi) = c.chi_d {
                        prop_assert!((-PI..PI).contains(&chi));
                    }
                }
                Err(e) => prop_assert!(
                    matches!(e.invalid().map(|i| i.reason), Some(Reason::NotFinite | Reason::Overflow | Reason::Negative)),
                    "{e}"
                ),
            }
            Ok(())
        };
        check(law.track(&p, &p_t, &v_t), true)?;
        check(law.command(&p, &v_t), which != 2 && which != 3)?;
        if v.is_finite() && v.abs() > 1e200 && which < 2 {
            let c = law.command(&p, &Vector2::zeros()).unwrap();
            prop_assert!((c.k - 3.0).abs() < 1e-12 && (c.u_d - 3.0).abs() < 1e-9, "{c:?}");
        }
        match RangeBearing::measure(&p, x[4], &p_t) {
            Ok(rb) => {
                prop_assert!(rb.range().is_finite() && rb.bearing().is_finite());
                check(law.track_range_bearing(&rb, x[5], &v_t), true)?;
                prop_assert!(rb.position_error(x[5]).is_ok() == x[5].is_finite());
            }
            Err(e) => prop_assert!(matches!(e.invalid().map(|i| i.reason), Some(Reason::NotFinite | Reason::Overflow | Reason::Negative)), "{e}"),
        }
        prop_assert!(law.approach_speed(v).is_ok() == (v.is_finite() && v >= 0.0));
        for frame in [OffsetFrame::ShipHeading, OffsetFrame::TargetCourse] {
            match OffsetAim::new(Vector2::new(x[0], x[1]), frame) {
                Ok(aim) => match aim.point(&p_t, &v_t, x[5]) {
                    Ok(a) => prop_assert!(a.iter().all(|z| z.is_finite())),
                    Err(e) => prop_assert!(
                        e == GuidanceError::TargetAtRest || matches!(e.invalid().map(|i| i.reason), Some(Reason::NotFinite | Reason::Overflow)),
                        "{e}"
                    ),
                },
                Err(e) => prop_assert!(!v.is_finite(), "{e}"),
            }
        }
    }

    /// LOS fed an extreme position: finite errors and course, or a typed
    /// error with the active segment and finished flag unchanged.
    #[test]
    fn los_extreme_positions(v in extreme(), which in 0usize..2) {
        let wps = vec![Vector2::zeros(), Vector2::new(100.0, 100.0), Vector2::new(200.0, 0.0)];
        let mut los = Los::new(wps, 20.0, 5.0).unwrap();
        los.update(&Vector2::new(99.0, 99.0)).unwrap();
        let before = los.clone();
        let mut p = Vector2::new(120.0, 90.0);
        p[which] = v;
        let res = los.update(&p);
        ok_finite_or_unchanged!(
            los, before, res,
            |c: keel_guidance::LosCommand| vec![c.chi_d, c.path_angle, c.cross_track, c.along_track],
            !v.is_finite()
        );
    }
}

// ---------------------------------------------------------------- rotations

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Tzyx and J(η) within the gimbal margin of θ = ±π/2 are refused.
    #[test]
    fn tzyx_refused_near_gimbal_lock(phi in -PI..PI, d in -0.999f64..0.999, sign in prop::bool::ANY) {
        let theta = if sign { FRAC_PI_2 } else { -FRAC_PI_2 } + d * GIMBAL_MARGIN;
        prop_assert!(matches!(tzyx(phi, theta), Err(MathError::GimbalLock { .. })), "theta {} accepted", theta);
        let eta = Vector6::new(0.0, 0.0, 0.0, phi, theta, 0.3);
        prop_assert!(jzyx(&eta).is_err());
    }

    /// Outside the margin it is finite and inverts the body rates consistently:
    /// the first row of T⁻¹ gives ṗ = φ̇ − ψ̇ sin θ.
    #[test]
    fn tzyx_is_finite_away_from_gimbal_lock(phi in -PI..PI, theta in -1.0f64..1.0, v in bad()) {
        let t = tzyx(phi, theta * (FRAC_PI_2 - 1.01 * GIMBAL_MARGIN)).unwrap();
        prop_assert!(t.iter().all(|x| x.is_finite()));
        prop_assert!(t.try_inverse().is_some());
        prop_assert!(tzyx(v, 0.1).is_err());
        prop_assert!(tzyx(0.1, v).is_err());
    }
}

// ---------------------------------------------------------------- faults in the INS scenario

fn pos_sd(run: &keel_sim::ins::InsRun, k: usize) -> f64 {
    let (a, b, c) = (run.signal("sd_p_n")[k], run.signal("sd_p_e")[k], run.signal("sd_p_d")[k]);
    (a * a + b * b + c * c).sqrt()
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
        let t = run.signal("t");
        let err = run.signal("pos_err");
        let idx = |time: f64| t.iter().position(|&x| x >= time).unwrap();
        let (k0, k1, k2) = (idx(100.0) - 1, idx(219.99), idx(230.0));
        let mut worst = 0.0f64;
        for (k, e) in err.iter().enumerate().take(k1).skip(k0) {
            worst = worst.max(e / pos_sd(&run, k));
        }
        let growth = pos_sd(&run, k1) / pos_sd(&run, k0);
        println!(
            "seed {seed}: worst err/σ {worst:.2}, σ growth {growth:.1}, err at end {:.2} m, σ {:.2} m, 10 s after {:.2} m",
            err[k1],
            pos_sd(&run, k1),
            err[k2]
        );
        assert!(worst <= 3.0, "seed {seed}: outage error reached {worst:.2} σ");
        assert!(growth > 5.0, "seed {seed}: covariance grew only {growth:.1}×");
        assert!(err[k2] < 5.0, "seed {seed}: error {:.2} m 10 s after GNSS returned", err[k2]);
        assert!(pos_sd(&run, k2) < 2.0 * pos_sd(&run, k0), "seed {seed}: covariance not recovered");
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
    let moved = |x: &keel_sim::ins::InsRun, y: &keel_sim::ins::InsRun| {
        let n = ["phat_n", "phat_e", "phat_d"];
        (0..x.signal("t").len())
            .map(|k| n.iter().map(|s| (x.signal(s)[k] - y.signal(s)[k]).powi(2)).sum::<f64>().sqrt())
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

// ---------------------------------------------------------------- long-run covariance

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

/// The issue's 10⁷ steps; slow in the opt-level-1 test profile. Run with
/// `cargo test --release -p keel-tests --test reliability -- --ignored`.
#[test]
#[ignore = "10^7 steps: run with --release -- --ignored"]
fn covariance_spd_over_ten_million_steps() {
    covariance_stays_spd(10_000_000);
}

// ---------------------------------------------------------------- allocation beyond capacity

/// A surge demand of 10 MN against 4 × 800 kN of thrust: the constrained
/// allocator stays within every limit, puts all four at their limit, and reports
/// the unmet part in `slack` (≥ 10 − 3.2 MN) rather than hiding it. One azimuth
/// failed: it gets exactly zero and a feasible demand is still met. A NaN or
/// 1e300 demand never comes back as a non-finite command.
#[test]
fn allocation_saturates_and_reports_the_shortfall() {
    use keel_allocation::Constrained;
    let layout = ThrusterLayout::exam2018();
    let mut c = Constrained::new(&layout, &[1.0; 4]).unwrap();
    let demand = Vector3::new(10e6, 0.0, 0.0);
    let s = c.solve(&demand).unwrap();
    for (i, f) in s.commands.forces().iter().enumerate() {
        assert!(f.norm() <= 800e3 * (1.0 + 1e-6), "thruster {i} at {} N", f.norm());
    }
    assert_eq!(s.active_limits(), vec![0, 1, 2, 3]);
    assert!((s.slack - (demand - s.tau_achieved)).norm() < 1e-6 * demand.norm());
    assert!(s.slack[0] >= 10e6 - 3.2e6 - 1e3, "slack {}", s.slack);
    assert!(s.tau_achieved[0] > 3.2e6 * 0.999, "achieved {}", s.tau_achieved);

    c.fail(2).unwrap();
    let ok = Vector3::new(5e5, -2e5, 1e6);
    let s = c.solve(&ok).unwrap();
    assert_eq!(s.commands.forces()[2].norm(), 0.0);
    assert!(s.slack.norm() < 1e-3 * ok.norm(), "feasible demand not met after a failure: {}", s.slack);

    assert!(c.solve(&Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    if let Ok(s) = c.solve(&Vector3::new(1e300, 0.0, 0.0)) {
        assert!(s.commands.forces().iter().all(|f| f.iter().all(|v| v.is_finite())));
        assert!(s.tau_achieved.iter().all(|v| v.is_finite()));
    }
}
