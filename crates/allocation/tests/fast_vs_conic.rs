//! The specialised interior-point path of `Constrained::solve` against the
//! clarabel reference (`solve_conic`, tolerances 1e-10) on random demands,
//! feasible and saturating.
//!
//! Tolerances: forces agree within 1e-4 F_max and slack within 1e-4 |τ|
//! (the reference's own accuracy in the saturated case: its gap tolerance is
//! relative to an objective dominated by the 1e4-weighted slack, and with
//! every thruster at its limit the L1 optimum is flat, so two near-optimal
//! slacks 1.2e-5 |τ| apart have been seen with costs equal to 1e-7), and the
//! specialised solution is never materially worse: its cost is at most the
//! reference's plus 1e-6 of it (in saturated cases the stop, followed by the
//! projection of a slightly-over-limit force back onto its circle, has been
//! seen to cost up to 1.7e-7 of the optimum; 1e-7 was too tight and flaky).

use keel_allocation::{Constrained, ConstrainedSolution, SolveMethod, ThrusterLayout};
use nalgebra::Vector3;
use proptest::prelude::*;

/// The allocation cost in the allocator's scaled units (F_ref = 800 kN,
/// L_ref = |(40, 20)|): ½ Σ w_i |F_i/F_ref|² + 1e4 Σ |slack_j / scale_j|.
fn cost(s: &ConstrainedSolution, w: &[f64]) -> f64 {
    let f_ref = 800e3;
    let scale = [f_ref, f_ref, f_ref * 40f64.hypot(20.0)];
    let forces: f64 = s.commands.forces().iter().zip(w).map(|(f, w)| 0.5 * w * (f / f_ref).norm_squared()).sum();
    forces + 1e4 * (0..3).map(|j| (s.slack[j] / scale[j]).abs()).sum::<f64>()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn specialised_path_matches_the_conic_reference(
        x in -6e6f64..6e6, y in -6e6f64..6e6, n in -2.5e8f64..2.5e8, w in proptest::collection::vec(0.2f64..5.0, 4),
    ) {
        let layout = ThrusterLayout::exam2018();
        let mut con = Constrained::new(&layout, &w).unwrap();
        let tau = Vector3::new(x, y, n);
        let fast = con.solve(&tau).unwrap();
        let reference = con.solve_conic(&tau).unwrap();
        prop_assert_eq!(reference.method, SolveMethod::Conic);
        for (i, (a, b)) in fast.commands.forces().iter().zip(reference.commands.forces()).enumerate() {
            prop_assert!(a.norm() <= 800e3 * (1.0 + 1e-12), "thruster {} at {} N", i, a.norm());
            prop_assert!((a - b).norm() <= 1e-4 * 800e3, "thruster {}: {} vs {}", i, a, b);
        }
        prop_assert!((fast.slack - reference.slack).norm() <= 1e-4 * (1.0 + tau.norm()));
        let (cf, cr) = (cost(&fast, &w), cost(&reference, &w));
        prop_assert!(cf <= cr + 1e-6 * cr.abs() + 1e-12, "cost {} vs reference {}", cf, cr);
    }
}

#[test]
fn bench_demands_take_the_specialised_path() {
    let layout = ThrusterLayout::exam2018();
    let mut con = Constrained::new(&layout, &[1.0; 4]).unwrap();
    for tau in [Vector3::new(-3.0e5, 1.2e5, 2.0e7), Vector3::new(2.5e6, 1.5e6, 6.0e7)] {
        let s = con.solve(&tau).unwrap();
        assert_eq!(s.method, SolveMethod::Specialized, "{tau}");
        assert!(s.iterations < 20, "{} iterations", s.iterations);
    }
    // After a failure the specialised path still serves, with a zero command for the failed thruster.
    con.fail(1).unwrap();
    let s = con.solve(&Vector3::new(5e5, -2e5, 1e6)).unwrap();
    assert_eq!(s.method, SolveMethod::Specialized);
    assert_eq!(s.commands.forces()[1].norm(), 0.0);
}
