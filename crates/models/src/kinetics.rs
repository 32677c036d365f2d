//! How an ocean current enters the rig's kinetics: three formulations in use,
//! which agree in a straight drift and differ when the vessel turns.
//!
//! With an irrotational current of constant NED velocity `v_cⁿ`, the body
//! sees `v_cᵇ = R(Θ)ᵀ v_cⁿ`, whose rate is `v̇_cᵇ = −ω × v_cᵇ` (eq. (40)), and
//! the relative velocity is `ν_r = ν − [v_cᵇ; 0]`, so
//! `ν̇_r = ν̇ − [v̇_cᵇ; 0]`. The three models (linear, as Keel's rig, with
//! `M = M_RB + M_A`):
//!
//! | | kinetics | `ν̇ =` |
//! |---|---|---|
//! | (a) [`CurrentCoupling::RelativeInertia`] | `M ν̇_r + D ν_r + G η = τ` (exam eq. (38)–(40), [`Rig::derivative`]) | `M⁻¹(τ − Dν_r − Gη) + [v̇_cᵇ; 0]` |
//! | (b) [`CurrentCoupling::AbsoluteInertia`] | `M ν̇ + D ν_r + G η = τ` (Python Vehicle Simulator) | `M⁻¹(τ − Dν_r − Gη)` |
//! | (c) [`CurrentCoupling::SplitInertia`] | `M_RB ν̇ + M_A ν̇_r + D ν_r + G η = τ` (Fossen's Handbook (2021) §10.3, eq. (10.129) without Coriolis) | `M⁻¹(τ − Dν_r − Gη + M_A [v̇_cᵇ; 0])` |
//!
//! Differences, derived from the table: (b) = (a) − `[v̇_cᵇ; 0]` and
//! (c) = (a) − `M⁻¹ M_RB [v̇_cᵇ; 0]`. So:
//! - **When the vessel does not rotate** (ω = 0, hence `v̇_cᵇ = 0`), all
//!   three are the same equation: a straight drift, or a DP hold at fixed
//!   heading, cannot tell them apart, and all reach the same steady state.
//! - **When it turns**, (a) keeps the motion relative to the water equal to
//!   the still-water motion (a free rig is carried exactly with the current),
//!   (b) treats the current's apparent rotation in body axes as a force the
//!   rig must overcome, so a turning rig lags the current, and (c) does so
//!   only for the rigid-body part: the water's inertia `M_A` moves with the
//!   water, the hull's `M_RB` does not. With Coriolis terms included, (c) is
//!   the physically derived model and (a) equals it (Fossen's Property 10.1:
//!   `M_RB ν̇ + C_RB(ν)ν = M_RB ν̇_r + C_RB(ν_r)ν_r` for an irrotational
//!   constant current); without them, as here, (a) is the one that keeps
//!   that property, (c) differs from it by `M_RB [v̇_cᵇ; 0]`, and (b) by
//!   `M [v̇_cᵇ; 0]`.
//!
//! ```
//! use keel_models::kinetics::{CurrentCoupling, CurrentKinetics};
//! use keel_models::rig::Rig;
//! use nalgebra::{Vector3, Vector6};
//!
//! let rig = Rig::builtin("rig-full")?;
//! let a = CurrentKinetics::new(rig.clone(), CurrentCoupling::RelativeInertia);
//! let b = CurrentKinetics::new(rig, CurrentCoupling::AbsoluteInertia);
//! let vc = Vector3::new(0.5, 0.0, 0.0);
//! let z = Vector6::zeros();
//! // Not turning: the same acceleration.
//! assert_eq!(a.derivative(&z, &z, &z, &vc)?, b.derivative(&z, &z, &z, &vc)?);
//! # Ok::<(), keel_models::ModelError>(())
//! ```

use crate::current::body_current_rate;
use crate::error::ModelError;
use crate::rig::Rig;
use keel_math::rotation::rzyx;
use nalgebra::{Matrix6, SVector, Vector3, Vector6};

/// Which formulation of the current's inertia the kinetics use; see the
/// [module docs](self) for the equations and their differences.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CurrentCoupling {
    /// (a) `M ν̇_r + D ν_r + G η = τ`: the exam's eq. (38)–(40) and
    /// [`Rig::derivative`].
    #[default]
    RelativeInertia,
    /// (b) `M ν̇ + D ν_r + G η = τ`: Python Vehicle Simulator's form.
    AbsoluteInertia,
    /// (c) `M_RB ν̇ + M_A ν̇_r + D ν_r + G η = τ`.
    SplitInertia,
}

/// A rig with a chosen [`CurrentCoupling`]: `(η̇, ν̇)` as
/// [`Rig::derivative`], corrected by the formulation's term in `v̇_cᵇ`
/// (precomputed `M⁻¹ M_RB` for (c)), allocation-free.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentKinetics {
    rig: Rig,
    coupling: CurrentCoupling,
    /// The matrix `K` with `ν̇ = ν̇_(a) − K [v̇_cᵇ; 0]`: 0, I or `M⁻¹ M_RB`.
    k: Matrix6<f64>,
}

impl CurrentKinetics {
    /// The rig's kinetics with the current entering as `coupling`.
    pub fn new(rig: Rig, coupling: CurrentCoupling) -> Self {
        let k = match coupling {
            CurrentCoupling::RelativeInertia => Matrix6::zeros(),
            CurrentCoupling::AbsoluteInertia => Matrix6::identity(),
            CurrentCoupling::SplitInertia => rig.mass_matrix_inverse() * rig.m_rb(),
        };
        Self { rig, coupling, k }
    }

    /// The rig.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The formulation in use.
    pub fn coupling(&self) -> CurrentCoupling {
        self.coupling
    }

    /// `(η̇, ν̇)` at pose `eta`, velocity `nu`, force `tau` and NED current
    /// `current_n` (units as [`Rig::derivative`]).
    ///
    /// # Errors
    /// As [`Rig::derivative`].
    pub fn derivative(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        current_n: &Vector3<f64>,
    ) -> Result<(Vector6<f64>, Vector6<f64>), ModelError> {
        let (eta_dot, mut nu_dot) = self.rig.derivative(eta, nu, tau, current_n)?;
        if self.coupling != CurrentCoupling::RelativeInertia {
            let vc_b = rzyx(eta[3], eta[4], eta[5]).tr_mul(current_n);
            let vc_dot = body_current_rate(&Vector3::new(nu[3], nu[4], nu[5]), &vc_b);
            nu_dot -= self.k.fixed_columns::<3>(0) * vc_dot;
        }
        Ok((eta_dot, nu_dot))
    }

    /// [`CurrentKinetics::derivative`] on the stacked `x = [η; ν]`.
    ///
    /// # Errors
    /// As [`Rig::derivative`].
    pub fn state_derivative(
        &self,
        x: &SVector<f64, 12>,
        tau: &Vector6<f64>,
        current_n: &Vector3<f64>,
    ) -> Result<SVector<f64, 12>, ModelError> {
        crate::rig::stacked(x, |eta, nu| self.derivative(eta, nu, tau, current_n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use keel_math::integrate::rk4_step;

    /// Drifts the free rig for `t_end` s in `current_n` under a constant yaw
    /// moment `n_yaw`, from rest; returns the final NED position (x, y).
    fn drift(k: &CurrentKinetics, current_n: Vector3<f64>, n_yaw: f64, t_end: f64) -> (f64, f64, f64) {
        drift_from(k, current_n, Vector3::zeros(), n_yaw, t_end)
    }

    /// As [`drift`], starting with body velocity `(u, v, w) = v0`.
    fn drift_from(
        k: &CurrentKinetics,
        current_n: Vector3<f64>,
        v0: Vector3<f64>,
        n_yaw: f64,
        t_end: f64,
    ) -> (f64, f64, f64) {
        let tau = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, n_yaw);
        let mut x = SVector::<f64, 12>::zeros();
        x.fixed_rows_mut::<3>(6).copy_from(&v0);
        let h = 0.5;
        for _ in 0..(t_end / h) as usize {
            x = rk4_step(
                |_, s: &SVector<f64, 12>| k.state_derivative(s, &tau, &current_n).unwrap_or_default(),
                0.0,
                &x,
                h,
            );
        }
        (x[0], x[1], x[5])
    }

    const ALL: [CurrentCoupling; 3] =
        [CurrentCoupling::RelativeInertia, CurrentCoupling::AbsoluteInertia, CurrentCoupling::SplitInertia];

    fn dist(a: (f64, f64, f64), b: (f64, f64, f64)) -> f64 {
        (a.0 - b.0).hypot(a.1 - b.1)
    }

    #[test]
    fn a_straight_drift_cannot_tell_the_formulations_apart() {
        // 0.5 m/s current, no moment: the rig never turns (ω ≡ 0, v̇_cᵇ = 0),
        // so the three equations are one; 600 s from rest it drifts ≈ 250 m.
        let rig = Rig::builtin("rig-full").unwrap();
        let vc = Vector3::new(0.5, 0.0, 0.0);
        let p: Vec<_> = ALL.iter().map(|c| drift(&CurrentKinetics::new(rig.clone(), *c), vc, 0.0, 600.0)).collect();
        assert!(p[0].0 > 200.0 && p[0].0 < 300.0, "{:?}", p[0]);
        assert!(dist(p[0], p[1]) < 1e-6 && dist(p[0], p[2]) < 1e-6, "{p:?}");
    }

    #[test]
    fn a_turning_drift_separates_them_by_tens_of_metres() {
        // The same drift under a constant 2 MN·m yaw moment (the rig turns
        // ≈ 1.2 rad in 600 s), from rest: (b) and (c) lag the current.
        let rig = Rig::builtin("rig-full").unwrap();
        let vc = Vector3::new(0.5, 0.0, 0.0);
        let (n, t) = (2e6, 600.0);
        let p: Vec<_> = ALL.iter().map(|c| drift(&CurrentKinetics::new(rig.clone(), *c), vc, n, t)).collect();
        assert!(p[0].2 > 0.5, "the rig turns: ψ = {}", p[0].2);
        // (a) is carried exactly with the water: started drifting with it,
        // its track is the still-water track from rest plus v_cⁿ t (an
        // independent run without current).
        let k = |c| CurrentKinetics::new(rig.clone(), c);
        let still = drift(&k(CurrentCoupling::RelativeInertia), Vector3::zeros(), n, t);
        let carried = (still.0 + vc[0] * t, still.1 + vc[1] * t, still.2);
        let a = drift_from(&k(CurrentCoupling::RelativeInertia), vc, vc, n, t);
        assert!(dist(a, carried) < 1e-6, "(a) {a:?} vs still water + v_c t {carried:?}");
        // Control: (b) is not carried with the water.
        let b = drift_from(&k(CurrentCoupling::AbsoluteInertia), vc, vc, n, t);
        assert!(dist(b, carried) > 10.0, "(b) {b:?}");
        let (ab, ac) = (dist(p[0], p[1]), dist(p[0], p[2]));
        assert!((10.0..200.0).contains(&ab), "(a)–(b) {ab} m");
        assert!((10.0..ab).contains(&ac), "(a)–(c) {ac} m lies between: only M_RB lags");
    }

    #[test]
    fn the_correction_terms_are_the_derived_ones() {
        // ν̇_(b) = ν̇_(a) − [v̇_c; 0] and ν̇_(c) = ν̇_(a) − M⁻¹ M_RB [v̇_c; 0].
        let rig = Rig::builtin("rig-full").unwrap();
        let eta = Vector6::new(1.0, 2.0, 0.1, 0.01, -0.02, 0.7);
        let nu = Vector6::new(0.2, -0.1, 0.0, 0.001, 0.002, 0.01);
        let tau = Vector6::new(1e5, -2e5, 0.0, 0.0, 0.0, 3e6);
        let vc = Vector3::new(0.4, -0.3, 0.0);
        let d = |c| CurrentKinetics::new(rig.clone(), c).derivative(&eta, &nu, &tau, &vc).unwrap().1;
        let vc_b = rzyx(eta[3], eta[4], eta[5]).transpose() * vc;
        let vc_dot = -Vector3::new(nu[3], nu[4], nu[5]).cross(&vc_b);
        let v6 = Vector6::new(vc_dot[0], vc_dot[1], vc_dot[2], 0.0, 0.0, 0.0);
        let a = d(CurrentCoupling::RelativeInertia);
        assert!((d(CurrentCoupling::AbsoluteInertia) - (a - v6)).norm() < 1e-12 * a.norm().max(1.0));
        let m = rig.m_rb() + rig.m_a();
        let c = m.lu().solve(&(rig.m_a() * v6)).unwrap();
        assert!((d(CurrentCoupling::SplitInertia) - (a - v6 + c)).norm() < 1e-12 * a.norm().max(1.0));
    }
}
