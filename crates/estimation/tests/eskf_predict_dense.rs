//! `Eskf::predict` against a straightforward dense computation: the error-state
//! transition `F_d` written out as a 15 × 15 matrix from the module doc's
//! error dynamics, `P⁺ = F_d P F_dᵀ + Q_d` by nalgebra's dense products, over
//! random attitudes, biases, IMU readings and correlated covariances spanning
//! the scales a MEMS INS meets (1 m² down to 1e-10 (rad/s)²). The predict's
//! block-structured two-pass propagation must agree to rounding; a dense route
//! with the first-order attitude block `I − h[ω]×` (not the `Exp(−hω)` the doc
//! states) is the control that must disagree. The updates likewise: GNSS
//! position, velocity and true heading against the textbook Joseph form
//! `(I − KH) P (I − KH)ᵀ + K R Kᵀ` and the reset `G P Gᵀ`, formed densely;
//! the control drops the reset.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use keel_estimation::eskf::{Mat15, NE, Vec15};
use keel_estimation::{Eskf, EskfConfig, NominalState};
use keel_math::skew::skew;
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector1, Vector3};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// Standard deviation scale of each error block: δp (m), δv (m/s), δθ (rad),
/// δb_a (m/s²), δb_g (rad/s).
const SCALE: [f64; 5] = [1.0, 0.1, 1e-2, 1e-2, 1e-5];

fn vec3(rng: &mut StdRng, a: f64) -> Vector3<f64> {
    Vector3::new(rng.random_range(-a..a), rng.random_range(-a..a), rng.random_range(-a..a))
}

/// A random, correlated, symmetric positive definite `P = D (L Lᵀ + 0.05 I) D`
/// with `D` the block scales, made exactly symmetric.
fn covariance(rng: &mut StdRng) -> Mat15 {
    let l = Mat15::from_fn(|i, j| if i >= j { rng.random_range(-1.0..1.0) } else { 0.0 });
    let d = Mat15::from_diagonal(&Vec15::from_fn(|i, _| SCALE[i / 3]));
    let p = d * (l * l.transpose() / NE as f64 + Mat15::identity() * 0.05) * d;
    (p + p.transpose()) * 0.5
}

/// `F_d` dense, from the module doc: `I + hF` with the attitude block `theta`.
fn dense_fd(cfg: &EskfConfig, x: &NominalState, f: &Vector3<f64>, theta: &Matrix3<f64>) -> Mat15 {
    let h = cfg.h;
    let r = *x.q.to_rotation_matrix().matrix();
    let i3 = Matrix3::identity();
    let mut fd = Mat15::identity();
    fd.fixed_view_mut::<3, 3>(0, 3).copy_from(&(i3 * h));
    fd.fixed_view_mut::<3, 3>(3, 6).copy_from(&(-r * skew(f) * h));
    fd.fixed_view_mut::<3, 3>(3, 9).copy_from(&(-r * h));
    fd.fixed_view_mut::<3, 3>(6, 6).copy_from(theta);
    fd.fixed_view_mut::<3, 3>(6, 12).copy_from(&(-i3 * h));
    fd.fixed_view_mut::<3, 3>(9, 9).copy_from(&(i3 * (1.0 - h / cfg.accel_bias_time_constant)));
    fd.fixed_view_mut::<3, 3>(12, 12).copy_from(&(i3 * (1.0 - h / cfg.gyro_bias_time_constant)));
    fd
}

/// `Q_d = h G Q Gᵀ`, diagonal: `h q` per axis of δv, δθ, δb_a, δb_g.
fn dense_qd(cfg: &EskfConfig) -> Mat15 {
    let dens = [
        0.0,
        cfg.accel_noise_density,
        cfg.gyro_noise_density,
        cfg.accel_bias_noise_density,
        cfg.gyro_bias_noise_density,
    ];
    Mat15::from_diagonal(&Vec15::from_fn(|i, _| cfg.h * dens[i / 3].powi(2)))
}

/// The largest `|A_ij − B_ij| / √(B_ii B_jj)`: the disagreement in units of
/// the standard deviations involved (a correlation-scale error).
fn worst_scaled(a: &Mat15, b: &Mat15) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..NE {
        for j in 0..NE {
            worst = worst.max((a[(i, j)] - b[(i, j)]).abs() / (b[(i, i)] * b[(j, j)]).sqrt());
        }
    }
    worst
}

struct Case {
    cfg: EskfConfig,
    x: NominalState,
    p: Mat15,
    f_imu: Vector3<f64>,
    w_imu: Vector3<f64>,
}

fn case(seed: u64, h: f64) -> Case {
    let mut rng = StdRng::seed_from_u64(seed);
    let cfg = EskfConfig { h, ..EskfConfig::default() };
    let x = NominalState {
        p: vec3(&mut rng, 100.0),
        v: vec3(&mut rng, 5.0),
        q: UnitQuaternion::from_euler_angles(
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            rng.random_range(-3.1..3.1),
        ),
        b_a: vec3(&mut rng, 0.05),
        b_g: vec3(&mut rng, 1e-3),
    };
    let f_imu = Vector3::new(0.0, 0.0, -9.81) + vec3(&mut rng, 2.0);
    let w_imu = vec3(&mut rng, 1.0);
    Case { cfg, x, p: covariance(&mut rng), f_imu, w_imu }
}

/// Predict once; return the filter's `P⁺` and the dense one with attitude
/// block `theta(ω)`.
fn predicted(c: &Case, theta: impl Fn(&Vector3<f64>, f64) -> Matrix3<f64>) -> (Mat15, Mat15) {
    let mut k = Eskf::new(c.cfg.clone(), c.x, c.p).unwrap();
    k.predict(&c.f_imu, &c.w_imu).unwrap();
    let (f, w) = (c.f_imu - c.x.b_a, c.w_imu - c.x.b_g);
    let fd = dense_fd(&c.cfg, &c.x, &f, &theta(&w, c.cfg.h));
    (*k.covariance(), fd * c.p * fd.transpose() + dense_qd(&c.cfg))
}

fn exp_attitude(w: &Vector3<f64>, h: f64) -> Matrix3<f64> {
    UnitQuaternion::from_scaled_axis(-w * h).to_rotation_matrix().into_inner()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// The filter's `P⁺` equals the dense `F_d P F_dᵀ + Q_d` to rounding
    /// (1e-12 of the standard deviations involved), is exactly symmetric, and
    /// the control with a first-order attitude block is visibly different.
    #[test]
    fn predict_covariance_equals_the_dense_product(seed in any::<u64>(), h in 0.002f64..0.02) {
        let c = case(seed, h);
        let (got, want) = predicted(&c, exp_attitude);
        let err = worst_scaled(&got, &want);
        prop_assert!(err < 1e-12, "scaled disagreement {err:e}");
        prop_assert_eq!(got, got.transpose());
        // Control: I − h[ω]× for Exp(−hω) differs by O(h²|ω|²) ≫ rounding.
        let (_, first_order) = predicted(&c, |w, h| Matrix3::identity() - skew(w) * h);
        let gap = worst_scaled(&first_order, &want);
        prop_assert!(gap > 1e3 * err.max(1e-15) && gap > 1e-10, "control gap {gap:e} vs {err:e}");
    }
}

/// Over many steps the agreement holds as well (the dense route carried
/// alongside, each from its own previous `P`), and rounding does not grow.
#[test]
fn predict_agrees_with_the_dense_route_over_a_thousand_steps() {
    let c = case(7, 0.01);
    let mut k = Eskf::new(c.cfg.clone(), c.x, c.p).unwrap();
    let mut p = c.p;
    let mut worst: f64 = 0.0;
    for n in 0..1000 {
        let t = n as f64 * c.cfg.h;
        let f_imu = c.f_imu + Vector3::new((0.7 * t).sin(), (0.3 * t).cos(), 0.2 * (1.1 * t).sin());
        let w_imu = c.w_imu * (0.5 * t).cos();
        let x = *k.state();
        k.predict(&f_imu, &w_imu).unwrap();
        let (f, w) = (f_imu - x.b_a, w_imu - x.b_g);
        let fd = dense_fd(&c.cfg, &x, &f, &exp_attitude(&w, c.cfg.h));
        p = fd * p * fd.transpose() + dense_qd(&c.cfg);
        p = (p + p.transpose()) * 0.5;
        worst = worst.max(worst_scaled(k.covariance(), &p));
    }
    assert!(worst < 1e-11, "{worst:e}");
}

/// The Joseph update with injection and reset, dense: `K = P Hᵀ S⁻¹`,
/// `P_J = (I − KH) P (I − KH)ᵀ + K R Kᵀ`, `δx = K ν`, then
/// `P⁺ = G P_J Gᵀ` with `G = blkdiag(I, I, I − ½[δθ]×, I, I)`.
fn dense_update<const M: usize>(
    p: &Mat15,
    h: &SMatrix<f64, M, NE>,
    nu: &SVector<f64, M>,
    r: &SMatrix<f64, M, M>,
    reset: bool,
) -> (Mat15, Vec15) {
    let s = h * p * h.transpose() + r;
    let k = p * h.transpose() * s.try_inverse().unwrap();
    let ikh = Mat15::identity() - k * h;
    let pj = ikh * p * ikh.transpose() + k * r * k.transpose();
    let dx = k * nu;
    let mut g = Mat15::identity();
    if reset {
        let dth = Vector3::new(dx[6], dx[7], dx[8]);
        g.fixed_view_mut::<3, 3>(6, 6).copy_from(&(Matrix3::identity() - skew(&dth) * 0.5));
    }
    (g * pj * g.transpose(), dx)
}

/// `H = [0 … I … 0]` with the identity at block column `off`.
fn block_h(off: usize) -> SMatrix<f64, 3, NE> {
    let mut h = SMatrix::<f64, 3, NE>::zeros();
    h.fixed_view_mut::<3, 3>(0, off).copy_from(&Matrix3::identity());
    h
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// GNSS position and velocity updates equal the dense Joseph update with
    /// reset (covariance to 1e-12 of the σs, exactly symmetric; the injected
    /// state to 1e-12 relative); control: the dense route without the reset
    /// `G P Gᵀ` must disagree.
    #[test]
    fn update_equals_the_dense_joseph_form(seed in any::<u64>(), velocity in any::<bool>()) {
        let c = case(seed, 0.01);
        let cfg = EskfConfig { gate_probability: None, ..c.cfg.clone() };
        let mut k = Eskf::new(cfg.clone(), c.x, c.p).unwrap();
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
        let (off, sigma, truth) = if velocity {
            (3, cfg.gnss_velocity_sigma, c.x.v)
        } else {
            (0, cfg.gnss_position_sigma, c.x.p)
        };
        // An innovation of a few σ of S, so the injected δθ is not negligible.
        let y = truth + vec3(&mut rng, 3.0).component_mul(&Vector3::from(sigma));
        let inn = if velocity { k.update_velocity(&y) } else { k.update_position(&y) }.unwrap();
        prop_assert!(inn.accepted);
        let r = Matrix3::from_diagonal(&Vector3::from(sigma).map(|s| s * s));
        let (want, dx) = dense_update(&c.p, &block_h(off), &(y - truth), &r, true);
        let got = *k.covariance();
        let err = worst_scaled(&got, &want);
        prop_assert!(err < 1e-12, "scaled disagreement {err:e}");
        prop_assert_eq!(got, got.transpose());
        let x = k.state();
        let dp = (x.p - c.x.p - Vector3::new(dx[0], dx[1], dx[2])).amax();
        let dv = (x.v - c.x.v - Vector3::new(dx[3], dx[4], dx[5])).amax();
        prop_assert!(dp < 1e-12 * (1.0 + c.x.p.amax()) && dv < 1e-12 * (1.0 + c.x.v.amax()), "{dp:e} {dv:e}");
        let (no_reset, _) = dense_update(&c.p, &block_h(off), &(y - truth), &r, false);
        let gap = worst_scaled(&no_reset, &want);
        prop_assert!(gap > 1e3 * err.max(1e-16), "control gap {gap:e} vs {err:e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// The one-row update (true heading) through the same Joseph and reset
    /// code: equal to the dense route with the module doc's heading Jacobian
    /// `∂ψ/∂δθ = [0, R₂₁R₁₃ − R₁₁R₂₃, R₁₁R₂₂ − R₂₁R₁₂] / (R₁₁² + R₂₁²)`.
    #[test]
    fn heading_update_equals_the_dense_joseph_form(seed in any::<u64>(), k_sigma in -3.0f64..3.0) {
        let c = case(seed, 0.01);
        let cfg = EskfConfig { gate_probability: None, ..c.cfg.clone() };
        let mut k = Eskf::new(cfg.clone(), c.x, c.p).unwrap();
        let r = *c.x.q.to_rotation_matrix().matrix();
        let d = r[(0, 0)].powi(2) + r[(1, 0)].powi(2);
        let mut h = SMatrix::<f64, 1, NE>::zeros();
        h[(0, 7)] = (r[(1, 0)] * r[(0, 2)] - r[(0, 0)] * r[(1, 2)]) / d;
        h[(0, 8)] = (r[(0, 0)] * r[(1, 1)] - r[(1, 0)] * r[(0, 1)]) / d;
        let psi = r[(1, 0)].atan2(r[(0, 0)]);
        let nu = k_sigma * cfg.heading_sigma;
        let inn = k.update_heading(psi + nu).unwrap();
        prop_assert!(inn.accepted);
        let rr = SMatrix::<f64, 1, 1>::new(cfg.heading_sigma.powi(2));
        let (want, _) = dense_update(&c.p, &h, &Vector1::new(nu), &rr, true);
        let err = worst_scaled(k.covariance(), &want);
        prop_assert!(err < 1e-12, "scaled disagreement {err:e}");
        prop_assert_eq!(*k.covariance(), k.covariance().transpose());
    }
}
