//! Discretization of the continuous linear model `ẋ = A x + B u + E w`
//! (eq. (7)), with white process noise `w` of spectral density `Q`, for a
//! sample time `h` (s) and a zero-order hold on `u`:
//! `x[k+1] = A_d x[k] + B_d u[k] + w_d[k]`, `cov(w_d) = Q_d`.
//!
//! Two routes:
//! - [`euler`]: `A_d = I + hA`, `B_d = hB`, `Q_d = h E Q Eᵀ` — first order in
//!   `h`; it assumes `‖A‖ h ≪ 1` (the guide's choice in 1d).
//! - [`exact`]: `A_d = e^{Ah}`, `B_d = ∫₀ʰ e^{Aτ} dτ B`, and
//!   `Q_d = ∫₀ʰ e^{Aτ} E Q Eᵀ e^{Aᵀτ} dτ` by Van Loan's block exponential. It
//!   assumes only that `A`, `B`, `E` are constant over the step and `u` is held.

use crate::error::MathError;
use crate::validate::{ensure_finite, ensure_positive_semidefinite};
use nalgebra::{DMatrix, SMatrix};

/// A discrete-time model `(A_d, B_d, Q_d)` for one sample time.
#[derive(Debug, Clone, PartialEq)]
pub struct Discrete<const N: usize, const M: usize> {
    /// State transition `A_d` (N×N).
    pub ad: SMatrix<f64, N, N>,
    /// Input matrix `B_d` (N×M).
    pub bd: SMatrix<f64, N, M>,
    /// Process-noise covariance `Q_d` (N×N), symmetric positive semidefinite.
    pub qd: SMatrix<f64, N, N>,
}

fn check_inputs<const N: usize, const M: usize, const P: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    e: &SMatrix<f64, N, P>,
    q: &SMatrix<f64, P, P>,
    h: f64,
) -> Result<(), MathError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(MathError::InvalidStep(format!("sample time h = {h} s must be finite and positive")));
    }
    ensure_finite(a, "A")?;
    ensure_finite(b, "B")?;
    ensure_finite(e, "E")?;
    ensure_positive_semidefinite(q, "Q")
}

/// Forward-Euler discretization: `A_d = I + hA`, `B_d = hB`, `Q_d = h E Q Eᵀ`
/// (the guide's `Ad = eye(9) + h*A`, `Bd = h*B` in 1d).
///
/// # Errors
/// Non-finite entries, `h ≤ 0`, or `Q` not symmetric positive semidefinite.
pub fn euler<const N: usize, const M: usize, const P: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    e: &SMatrix<f64, N, P>,
    q: &SMatrix<f64, P, P>,
    h: f64,
) -> Result<Discrete<N, M>, MathError> {
    check_inputs(a, b, e, q, h)?;
    Ok(euler_unchecked(a, b, e, q, h))
}

/// [`euler`] without the input checks, for a hot loop whose matrices were
/// validated once (it allocates nothing).
pub fn euler_unchecked<const N: usize, const M: usize, const P: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    e: &SMatrix<f64, N, P>,
    q: &SMatrix<f64, P, P>,
    h: f64,
) -> Discrete<N, M> {
    let mut qd = e * q * e.transpose() * h;
    qd = (qd + qd.transpose()) * 0.5;
    Discrete { ad: SMatrix::identity() + a * h, bd: b * h, qd }
}

/// Exact (zero-order-hold) discretization with Van Loan's method.
///
/// `exp([[A, B], [0, 0]] h) = [[A_d, B_d], [0, I]]` gives `A_d, B_d`;
/// `exp([[−A, EQEᵀ], [0, Aᵀ]] h) = [[·, F₁₂], [0, F₂₂]]` gives
/// `A_d = F₂₂ᵀ` and `Q_d = F₂₂ᵀ F₁₂`.
///
/// # Errors
/// Non-finite entries, `h ≤ 0`, or `Q` not symmetric positive semidefinite.
pub fn exact<const N: usize, const M: usize, const P: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    e: &SMatrix<f64, N, P>,
    q: &SMatrix<f64, P, P>,
    h: f64,
) -> Result<Discrete<N, M>, MathError> {
    check_inputs(a, b, e, q, h)?;
    // [[A, B], [0, 0]] h
    let mut ab = DMatrix::<f64>::zeros(N + M, N + M);
    ab.view_mut((0, 0), (N, N)).copy_from(&(a * h));
    ab.view_mut((0, N), (N, M)).copy_from(&(b * h));
    let fab = ab.exp();
    let ad = SMatrix::<f64, N, N>::from_fn(|i, j| fab[(i, j)]);
    let bd = SMatrix::<f64, N, M>::from_fn(|i, j| fab[(i, N + j)]);
    // Van Loan for Q_d.
    let eqe = e * q * e.transpose();
    let mut vl = DMatrix::<f64>::zeros(2 * N, 2 * N);
    vl.view_mut((0, 0), (N, N)).copy_from(&(-a * h));
    vl.view_mut((0, N), (N, N)).copy_from(&(eqe * h));
    vl.view_mut((N, N), (N, N)).copy_from(&(a.transpose() * h));
    let f = vl.exp();
    let f12 = SMatrix::<f64, N, N>::from_fn(|i, j| f[(i, N + j)]);
    let f22t = SMatrix::<f64, N, N>::from_fn(|i, j| f[(N + j, N + i)]);
    let mut qd = f22t * f12;
    qd = (qd + qd.transpose()) * 0.5;
    ensure_finite(&qd, "Q_d")?;
    ensure_finite(&ad, "A_d")?;
    Ok(Discrete { ad, bd, qd })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::rk4_step;
    use nalgebra::{SMatrix, SVector};

    type M3 = SMatrix<f64, 3, 3>;

    fn model() -> (M3, SMatrix<f64, 3, 1>, SMatrix<f64, 3, 1>, SMatrix<f64, 1, 1>) {
        // A double integrator with a first-order bias: rich enough to exercise
        // every block, as in eq. (11).
        let a = M3::new(0.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, -0.1);
        let b = SMatrix::<f64, 3, 1>::new(0.0, 1.0, 0.0);
        let e = SMatrix::<f64, 3, 1>::new(0.0, 0.0, 1.0);
        (a, b, e, SMatrix::<f64, 1, 1>::new(0.3))
    }

    #[test]
    fn exact_matches_fine_rk4() {
        let (a, b, e, q) = model();
        let h = 0.7;
        let d = exact(&a, &b, &e, &q, h).unwrap();
        // Integrate Φ̇ = AΦ and Γ̇ = AΓ + B from Φ(0)=I, Γ(0)=0, and
        // Ṗ = AP + PAᵀ + EQEᵀ from P(0)=0 (so P(h) = Q_d), with fine RK4.
        let n = 2000;
        let dt = h / n as f64;
        let mut s = SVector::<f64, 21>::zeros();
        s[0] = 1.0;
        s[4] = 1.0;
        s[8] = 1.0;
        let eqe = e * q * e.transpose();
        let f = |_t: f64, s: &SVector<f64, 21>| {
            let phi = M3::from_column_slice(&s.as_slice()[0..9]);
            let gam = SVector::<f64, 3>::from_column_slice(&s.as_slice()[9..12]);
            let p = M3::from_column_slice(&s.as_slice()[12..21]);
            let dphi = a * phi;
            let dgam = a * gam + b;
            let dp = a * p + p * a.transpose() + eqe;
            let mut out = SVector::<f64, 21>::zeros();
            out.as_mut_slice()[0..9].copy_from_slice(dphi.as_slice());
            out.as_mut_slice()[9..12].copy_from_slice(dgam.as_slice());
            out.as_mut_slice()[12..21].copy_from_slice(dp.as_slice());
            out
        };
        for i in 0..n {
            s = rk4_step(f, i as f64 * dt, &s, dt);
        }
        let phi = M3::from_column_slice(&s.as_slice()[0..9]);
        let gam = SVector::<f64, 3>::from_column_slice(&s.as_slice()[9..12]);
        let p = M3::from_column_slice(&s.as_slice()[12..21]);
        assert!((d.ad - phi).norm() < 1e-10, "A_d");
        assert!((d.bd - gam).norm() < 1e-10, "B_d");
        assert!((d.qd - p).norm() < 1e-10, "Q_d");
    }

    #[test]
    fn euler_agrees_to_first_order() {
        let (a, b, e, q) = model();
        // The mismatch must shrink like h² (Euler is exact to first order).
        let err = |h: f64| {
            let x = exact(&a, &b, &e, &q, h).unwrap();
            let y = euler(&a, &b, &e, &q, h).unwrap();
            (x.ad - y.ad).norm() + (x.bd - y.bd).norm() + (x.qd - y.qd).norm()
        };
        let (e1, e2) = (err(1e-2), err(5e-3));
        let ratio = e1 / e2;
        assert!((ratio - 4.0).abs() < 0.2, "error ratio {ratio}, expected 4 for O(h²)");
    }

    #[test]
    fn rejects_bad_input() {
        let (a, b, e, q) = model();
        assert!(matches!(exact(&a, &b, &e, &q, 0.0), Err(MathError::InvalidStep(_))));
        assert!(matches!(euler(&a, &b, &e, &q, f64::NAN), Err(MathError::InvalidStep(_))));
        let mut bad = a;
        bad[(0, 0)] = f64::INFINITY;
        assert!(matches!(exact(&bad, &b, &e, &q, 0.1), Err(MathError::NonFinite { .. })));
        let neg = SMatrix::<f64, 1, 1>::new(-1.0);
        assert!(matches!(euler(&a, &b, &e, &neg, 0.1), Err(MathError::NotPositiveDefinite { .. })));
    }
}
