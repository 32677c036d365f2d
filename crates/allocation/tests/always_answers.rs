//! The specialised interior-point method answers every finite demand, with a
//! certified duality gap, on the exam rig with every thruster failure pattern.
//!
//! The certificate is recomputed here from the solution's forces, slack and
//! demand multipliers alone (weak duality for the cost stated in
//! `Constrained`'s documentation), so a wrong force or a wrong multiplier
//! shows up as a gap; the control case perturbs a force and must fail.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use keel_allocation::{AllocationError, Constrained, ConstrainedSolution, SolveMethod, ThrusterLayout};
use nalgebra::{Vector2, Vector3};
use rand::{RngExt, SeedableRng, rngs::StdRng};

/// Slack penalty of the cost (`ρ` in `Constrained`'s documentation).
const RHO: f64 = 1e4;

/// Primal cost and dual function of a solution, in the cost's units, from
/// first principles: `P = ½ Σ w |F_i/F_ref|² + ρ Σ |s_j|/τ_ref,j` and
/// `D = λᵀτ + Σ_i min_{|F|≤F_max} (½ w |F/F_ref|² − λᵀ T_i F)` with
/// `λ = dual_demand` (so `|λ_j| ≤ ρ/τ_ref,j` is required).
fn certificate(con: &Constrained, s: &ConstrainedSolution, tau: &Vector3<f64>, w: &[f64]) -> (f64, f64) {
    let scale = con.demand_scale();
    let f_ref = scale.x;
    let layout = con.layout();
    let mut p = 0.0;
    let lam = s.dual_demand;
    for j in 0..3 {
        assert!(lam[j].abs() <= RHO / scale[j] * (1.0 + 1e-12), "multiplier {j} = {} out of its box", lam[j]);
        p += RHO * s.slack[j].abs() / scale[j];
    }
    let mut d = lam.dot(tau);
    for (i, t) in layout.thrusters().iter().enumerate() {
        if con.failed()[i] {
            continue;
        }
        let f = s.commands.forces()[i];
        let q = w[i] / (f_ref * f_ref); // ½ q |F|²
        p += 0.5 * q * f.norm_squared();
        let r = t.position();
        // −λᵀ T_i F = gᵀF with g = −(λ_x − y λ_N, λ_y + x λ_N).
        let g = -Vector2::new(lam.x - r.y * lam.z, lam.y + r.x * lam.z);
        let fmax = t.max_thrust();
        let gn = g.norm();
        d += if gn <= q * fmax { -gn * gn / (2.0 * q) } else { 0.5 * q * fmax * fmax - gn * fmax };
    }
    (p, d)
}

fn check(con: &Constrained, s: &ConstrainedSolution, tau: &Vector3<f64>, w: &[f64]) {
    check_to(con, s, tau, w, 1e-8);
}

/// [`check`] with the certified gap allowed up to `rel · (1 + |P|)`.
fn check_to(con: &Constrained, s: &ConstrainedSolution, tau: &Vector3<f64>, w: &[f64], rel: f64) {
    assert_eq!(s.method, SolveMethod::Specialized);
    let (p, d) = certificate(con, s, tau, w);
    let tol = rel * (1.0 + p.abs());
    assert!(s.duality_gap <= tol, "demand {tau}: reported gap {}", s.duality_gap);
    assert!(p - d <= tol && p - d >= -tol, "demand {tau}: gap {} (P {p}, D {d})", p - d);
    assert!((s.cost - p).abs() <= 1e-9 * (1.0 + p.abs()), "cost {} vs {p}", s.cost);
    for (i, t) in con.layout().thrusters().iter().enumerate() {
        assert!(s.commands.forces()[i].norm() <= t.max_thrust() * (1.0 + 1e-12));
    }
    // The slack is what the forces do not produce.
    let g = con.layout().generalized_force(s.commands.as_slice());
    let produced = Vector3::new(g[0], g[1], g[5]);
    assert!((produced - s.tau_achieved).norm() <= 1e-6 * (1.0 + produced.norm()));
}

/// A demand of magnitude 10^u × the rig's capability (u uniform in [−3, 3])
/// in a uniformly random direction of the scaled demand space.
fn demand(rng: &mut StdRng) -> Vector3<f64> {
    let cap = Vector3::new(3.2e6, 3.2e6, 3.2e6 * 40f64.hypot(20.0));
    let dir = loop {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let n: f64 = v.norm();
        if n > 1e-3 && n <= 1.0 {
            break v / n;
        }
    };
    dir.component_mul(&cap) * 10f64.powf(rng.random_range(-3.0..3.0))
}

#[test]
fn every_demand_of_a_large_random_set_is_answered_with_a_certified_gap() {
    let layout = ThrusterLayout::exam2018();
    let mut rng = StdRng::seed_from_u64(19);
    let mut solved = 0;
    let mut fallbacks = 0;
    // 15 patterns (none to three of four thrusters failed) × 6 667 demands.
    for pattern in 0u32..15 {
        let w = [1.0; 4];
        let mut con = Constrained::new(&layout, &w).unwrap();
        for i in 0..4 {
            if pattern & (1 << i) != 0 {
                con.fail(i).unwrap();
            }
        }
        for _ in 0..6_667 {
            let tau = demand(&mut rng);
            let s = con.solve(&tau).unwrap_or_else(|e| panic!("pattern {pattern:04b}, demand {tau}: {e}"));
            fallbacks += usize::from(s.method != SolveMethod::Specialized);
            check(&con, &s, &tau, &w);
            solved += 1;
        }
    }
    assert_eq!(solved, 100_005);
    assert_eq!(fallbacks, 0);
}

#[test]
fn random_weights_and_demands_are_certified() {
    let layout = ThrusterLayout::exam2018();
    let mut rng = StdRng::seed_from_u64(21);
    for _ in 0..200 {
        let w: Vec<f64> = (0..4).map(|_| 10f64.powf(rng.random_range(-1.0..1.0))).collect();
        let mut con = Constrained::new(&layout, &w).unwrap();
        for _ in 0..20 {
            let tau = demand(&mut rng);
            let s = con.solve(&tau).unwrap();
            check(&con, &s, &tau, &w);
        }
    }
}

#[test]
fn control_a_perturbed_force_fails_the_certificate() {
    let layout = ThrusterLayout::exam2018();
    let w = [1.0; 4];
    let mut con = Constrained::new(&layout, &w).unwrap();
    let tau = Vector3::new(-3.0e5, 1.2e5, 2.0e7);
    let s = con.solve(&tau).unwrap();
    let (p, d) = certificate(&con, &s, &tau, &w);
    assert!(p - d <= 1e-8 * (1.0 + p));
    // 1 % more force on thruster 1, the slack taking up the difference: a
    // feasible but worse point, whose cost must exceed D by more than the
    // tolerance.
    let f0 = s.commands.forces()[0];
    let df = f0 * 0.01;
    let r = layout.thrusters()[0].position();
    let slack_bad = s.slack - Vector3::new(df.x, df.y, r.x * df.y - r.y * df.x);
    let scale = con.demand_scale();
    let q = 1.0 / (scale.x * scale.x);
    let p_bad = p
        + 0.5 * q * ((f0 + df).norm_squared() - f0.norm_squared())
        + RHO * (0..3).map(|j| (slack_bad[j].abs() - s.slack[j].abs()) / scale[j]).sum::<f64>();
    assert!(p_bad - d > 1e-8 * (1.0 + p_bad), "the certificate must reject a perturbed force: gap {}", p_bad - d);
}

/// Issue #19: with equal weights this demand took the conic fallback.
#[test]
fn issue_19_demand_that_fell_back_to_clarabel() {
    let layout = ThrusterLayout::exam2018();
    let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
    let tau = Vector3::new(3430972.855, -1737528.703, -142021611.065);
    let s = con.solve(&tau).unwrap();
    check(&con, &s, &tau, &[1.0; 4]);
    assert!(s.iterations < 20, "{} iterations", s.iterations);
}

/// Issue #19: 27 of 63 demands from 1e13 to 1e308 were refused; and `sim dp`
/// with `current_n = [1e6, 0, 0]` stopped on clarabel's `PrimalInfeasible`
/// once its integral action demanded more than the rig has. Any finite
/// demand is answered, and a demand along +X beyond reach gets the rig's full
/// surge force with no sway or yaw.
#[test]
fn huge_demands_get_the_best_allocation_with_the_unmet_part() {
    let layout = ThrusterLayout::exam2018();
    let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
    let mut rng = StdRng::seed_from_u64(63);
    for k in 0..=295 {
        let mag = 10f64.powi(13 + k);
        for _ in 0..3 {
            let dir =
                Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let tau = dir * (mag / dir.amax());
            let s = con.solve(&tau).unwrap_or_else(|e| panic!("{tau}: {e}"));
            check(&con, &s, &tau, &[1.0; 4]);
            assert!(s.slack.iter().all(|v| v.is_finite()));
        }
    }
    for x in [4e6, 1e7, 1e13, 1e100, f64::MAX] {
        let s = con.solve(&Vector3::new(x, 0.0, 0.0)).unwrap();
        approx::assert_relative_eq!(s.tau_achieved.x, 4.0 * 800e3, max_relative = 1e-6);
        assert!(s.tau_achieved.y.abs() < 1.0 && s.tau_achieved.z.abs() < 40.0, "{}", s.tau_achieved);
        assert_eq!(s.slack.x, x - s.tau_achieved.x);
    }
    assert!(matches!(
        con.solve(&Vector3::new(f64::INFINITY, 0.0, 0.0)),
        Err(AllocationError::Invalid(keel_math::InvalidInput { input: "tau", entry: keel_math::Entry::Index(1), .. }))
    ));
}

/// A capability bisection (keel-capability's `losing_thrusters_never_raises_capability`,
/// intact rig, 266.02°) stalled on this demand: it lies 2.5 N beyond what the
/// four thrusters reach in sway, so at the optimum all four run at their limit
/// and the sway multiplier sits on its bound. The forces then met the demand
/// by overshooting their discs by the unmet part (limit residual 3e-6), and
/// each full Newton step left `|Δf|²` of it behind: 60 iterations, gap 1e-2,
/// `NotConverged`. With the second-order term of the limit constraint in the
/// corrector (from the twelfth iteration) it converges, with every failure
/// pattern, in well under the 60-iteration cap and without the rescue.
#[test]
fn issue_19_boundary_demand_of_a_capability_bisection_converges() {
    let layout = ThrusterLayout::exam2018();
    let tau = Vector3::new(-601093.8741333979, -3142350.828673842, 1385270.3788166782);
    for pattern in 0u32..15 {
        let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
        for i in (0..4).filter(|i| pattern & (1 << i) != 0) {
            con.fail(i).unwrap();
        }
        let s = con.solve(&tau).unwrap_or_else(|e| panic!("pattern {pattern:04b}: {e}"));
        check(&con, &s, &tau, &[1.0; 4]);
        assert!(s.iterations < 40, "pattern {pattern:04b}: {} iterations", s.iterations);
        if pattern == 0 {
            // Beyond reach in sway only, by a few newtons: every thruster at
            // its limit, X and N met.
            assert_eq!(s.active_limits(), vec![0, 1, 2, 3]);
            assert!(s.slack.y < -1.0 && s.slack.y > -5.0, "{}", s.slack);
            assert!(s.slack.x.abs() < 1e-3 && s.slack.z.abs() < 1e-2, "{}", s.slack);
        }
    }
}

/// Demands driven onto the boundary of what the thrusters reach, the way a
/// capability search drives them: per failure pattern and direction (uniform
/// in the scaled demand space), bisect the magnitude until the unmet part
/// changes from zero to more than 1 mN, then solve just inside and just
/// outside. Every one is answered by the interior-point method with its gap
/// certified independently (here) within the acceptance bound of a stalled
/// solve, `1e-6 (1 + |C|)`, and most within `1e-8`.
#[test]
fn boundary_demands_after_every_failure_pattern_are_answered_and_certified() {
    let layout = ThrusterLayout::exam2018();
    let mut rng = StdRng::seed_from_u64(266);
    let scale = Vector3::new(3.2e6, 3.2e6, 3.2e6 * 40f64.hypot(20.0));
    let (mut total, mut tight) = (0, 0);
    for pattern in 0u32..15 {
        let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
        for i in (0..4).filter(|i| pattern & (1 << i) != 0) {
            con.fail(i).unwrap();
        }
        for _ in 0..12 {
            let dir = demand(&mut rng).component_div(&scale).normalize().component_mul(&scale);
            let mut unmet = |con: &mut Constrained, t: f64| {
                let tau = dir * t;
                let s = con.solve(&tau).unwrap_or_else(|e| panic!("pattern {pattern:04b}, {:?}: {e}", tau.as_slice()));
                check_to(con, &s, &tau, &[1.0; 4], 1e-6);
                total += 1;
                tight += usize::from(s.duality_gap <= 1e-8 * (1.0 + s.cost));
                s.slack.amax() > 1e-3
            };
            let (mut lo, mut hi) = (0.0, 2.0);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if unmet(&mut con, mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            for t in [lo * (1.0 - 1e-9), lo, hi, hi * (1.0 + 1e-9)] {
                unmet(&mut con, t);
            }
        }
    }
    assert_eq!(total, 15 * 12 * 44);
    assert!(tight as f64 >= 0.98 * total as f64, "{tight} of {total} within 1e-8");
}
