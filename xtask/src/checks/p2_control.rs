//! Problem 2, DP control: 2d (PD by pole placement), 2h (roll and pitch during station keeping).

use super::{Check, CheckResult, Outcome, Verdict};
use keel_control::analysis::{closed_loop_poles, omega_zeta, pole_mismatch, second_order_poles};
use keel_control::dp::{DpGains, error_ned};
use keel_math::rotation::yaw3;
use nalgebra::{Complex, Matrix3, Vector3, Vector6};
use std::f64::consts::PI;

pub fn checks() -> Vec<Check> {
    vec![
        Check { id: "2d", title: "Nonlinear PD by pole placement", run: check_2d },
        Check {
            id: "2h",
            title: "Roll and pitch during station keeping",
            run: || Ok(Outcome::pending("Yes: tau_3 through thrusters at z = 10 m produces roll and pitch moments")),
        },
    ]
}

/// M3 and D3 of eq. (42)–(43) from the printed Appendix A (keel-models'
/// `exam2018` rig reduced to surge, sway, yaw).
fn rig_3dof() -> Result<(Matrix3<f64>, Matrix3<f64>), Box<dyn std::error::Error>> {
    let dof3 = keel_models::rig::Rig::builtin("exam2018")?.reduce_3dof();
    Ok((dof3.m, dof3.d))
}

/// Eigenvalues of the 3-DOF closed loop `η̇ = R(ψ)ν, M3 ν̇ + D3 ν = τ(η, ν)`,
/// linearised numerically about `η = η_d = [0, 0, ψ0]`, `ν = 0`.
fn dp_poles(
    m3: &Matrix3<f64>,
    d3: &Matrix3<f64>,
    psi0: f64,
    law: impl Fn(&Vector3<f64>, &Vector3<f64>, &Vector3<f64>) -> Vector3<f64>,
) -> Result<Vec<Complex<f64>>, Box<dyn std::error::Error>> {
    let m_inv = m3.try_inverse().ok_or("M3 is singular")?;
    let eta_d = Vector3::new(0.0, 0.0, psi0);
    let f = |x: &Vector6<f64>| {
        let (eta, nu) = (Vector3::new(x[0], x[1], x[2]), Vector3::new(x[3], x[4], x[5]));
        let (a, b) = (yaw3(eta[2]) * nu, m_inv * (law(&eta, &nu, &eta_d) - d3 * nu));
        Vector6::new(a[0], a[1], a[2], b[0], b[1], b[2])
    };
    Ok(closed_loop_poles(f, &Vector6::new(0.0, 0.0, psi0, 0.0, 0.0, 0.0), &Vector6::repeat(1.0))?)
}

/// The pole of `actual` farthest from every pole of `designed`, as (ωₙ, ζ).
fn worst_pole(designed: &[Complex<f64>], actual: &[Complex<f64>]) -> (f64, f64) {
    let dist = |a: &Complex<f64>| designed.iter().map(|d| (a - d).norm()).fold(f64::INFINITY, f64::min);
    let worst = actual.iter().copied().max_by(|a, b| dist(a).total_cmp(&dist(b))).unwrap_or_default();
    omega_zeta(worst)
}

/// 2d: design by eq. (46) for natural periods in the book's 100–200 s range,
/// then hold the designed poles against the eigenvalues of the numerically
/// linearised nonlinear closed loop at ψ = 0 and ψ = 60°, for the law of
/// eq. (44) as printed (constant NED stiffness) and Keel's heading-independent
/// form. Control case: a deliberately wrong Kd (the −D3 forgotten) must be
/// rejected by the same comparison.
fn check_2d() -> CheckResult {
    let (m3, d3) = rig_3dof()?;
    let periods = [150.0, 180.0, 120.0]; // s, surge, sway, yaw — all inside 100–200 s
    let omega = periods.map(|t| 2.0 * PI / t);
    let zeta = [1.0; 3];
    let gains = DpGains::pole_placement(&m3, &d3, omega, zeta)?;
    let designed: Vec<Complex<f64>> = (0..3).flat_map(|i| second_order_poles(omega[i], zeta[i])).collect();
    let psi60 = 60f64.to_radians();
    let tol = 1e-3; // critically damped double poles split by ~sqrt(finite-difference error)

    let keel0 = pole_mismatch(&designed, &dp_poles(&m3, &d3, 0.0, |e, n, d| gains.tau(e, n, d))?);
    let keel60 = pole_mismatch(&designed, &dp_poles(&m3, &d3, psi60, |e, n, d| gains.tau(e, n, d))?);
    let guide0 = pole_mismatch(&designed, &dp_poles(&m3, &d3, 0.0, |e, n, d| gains.tau_eq44(e, n, d))?);
    let p_guide60 = dp_poles(&m3, &d3, psi60, |e, n, d| gains.tau_eq44(e, n, d))?;
    let guide60 = pole_mismatch(&designed, &p_guide60);
    let (w_bad, z_bad) = worst_pole(&designed, &p_guide60);
    let guide60_max_re = p_guide60.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    // Eq. (44) with both gains held constant in NED (Kd = Kd* as designed at ψ = 0).
    let (kp, kd) = (*gains.kp(), *gains.kd());
    let both_const = |eta: &Vector3<f64>, nu: &Vector3<f64>, eta_d: &Vector3<f64>| {
        let r = yaw3(eta[2]);
        -(r.transpose() * (kd * (r * nu) + kp * error_ned(eta, eta_d)))
    };
    let const60 = pole_mismatch(&designed, &dp_poles(&m3, &d3, psi60, both_const)?);
    // Control case: Kd* = M3 diag(2 zeta omega), without the −D3 of eq. (46).
    let c = Matrix3::from_diagonal(&Vector3::new(2.0 * omega[0], 2.0 * omega[1], 2.0 * omega[2]));
    let wrong = DpGains::from_matrices(kp, m3 * c, Matrix3::zeros())?;
    let wrong0 = pole_mismatch(&designed, &dp_poles(&m3, &d3, 0.0, |e, n, d| wrong.tau(e, n, d))?);

    let kp_asym = (kp - kp.transpose()).amax() / kp.amax();
    let (w100, w200) = (2.0 * PI / 100.0, 2.0 * PI / 200.0);
    let period_of_guide_upper = 2.0 * PI / 0.10;
    let bandwidth_ratio =
        (1.0 - 2.0 * zeta[0].powi(2) + (4.0 * zeta[0].powi(4) - 4.0 * zeta[0].powi(2) + 2.0).sqrt()).sqrt();

    let keel_ok = keel0 < tol && keel60 < tol && guide0 < tol && wrong0 > 10.0 * tol;
    let guide_wrong = guide60 > 0.05;
    let verdict = if keel_ok && guide_wrong { Verdict::Erratum } else { Verdict::Fails };
    Ok(Outcome::new(
        verdict,
        "tau = -R^T(psi)(Kd eta~' + Kp eta~) (44); Kp = M3 diag(w^2), Kd* = R^T Kd R = M3 diag(2 zeta w) - D3 (46); \
         natural periods 100-200 s, so w = 0.03-0.10 rad/s",
        format!(
            "(46) places the poles only where R^T(psi) Kp eta~ equals Kp R^T(psi) eta~: linearised about psi = 0 the \
             closed loop has the designed poles (error {guide0:.1e}; M3 non-diagonal is fine since M3^-1 Kp = diag(w^2)), \
             but at psi = 60 deg the stiffness becomes R^T Kp R and the poles move (error {guide60:.2}; worst pole \
             w = {w_bad:.4} rad/s, zeta = {z_bad:.3}; max Re {guide60_max_re:.2e}); with both gains constant in NED the \
             error at 60 deg is {const60:.2}. Correct (heading-independent) form: tau = -Kp R^T(psi) eta~ - Kd* nu, i.e. \
             Kp_NED(psi) = R Kp R^T: poles as designed at 0 deg ({keel0:.1e}) and 60 deg ({keel60:.1e}). \
             Periods 100-200 s mean w = 2 pi/T = {w200:.4}-{w100:.4} rad/s, not up to 0.10 (that is T = \
             {period_of_guide_upper:.0} s); these are closed-loop natural frequencies (zeta = 1: bandwidth = \
             {bandwidth_ratio:.3} w_n). Kp = M3 diag(w^2) is not symmetric when the w differ (asymmetry {kp_asym:.1e}). \
             Control: forgetting -D3 in Kd* is rejected (error {wrong0:.3})"
        ),
    )
    .with("omega_surge_T150s", omega[0])
    .with("omega_sway_T180s", omega[1])
    .with("omega_yaw_T120s", omega[2])
    .with("omega_at_T100s", w100)
    .with("omega_at_T200s", w200)
    .with("period_of_guide_upper_0p10_s", period_of_guide_upper)
    .with("bandwidth_over_omega_n_zeta1", bandwidth_ratio)
    .with("keel_pole_rel_error_psi0", keel0)
    .with("keel_pole_rel_error_psi60", keel60)
    .with("guide_eq44_pole_rel_error_psi0", guide0)
    .with("guide_eq44_pole_rel_error_psi60", guide60)
    .with("guide_eq44_worst_pole_omega_psi60", w_bad)
    .with("guide_eq44_worst_pole_zeta_psi60", z_bad)
    .with("guide_eq44_const_gains_pole_rel_error_psi60", const60)
    .with("kp_asymmetry", kp_asym)
    .with("control_no_minus_D3_pole_rel_error", wrong0))
}
