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
use crate::invalid::{Entry, InvalidInput, Reason};
use crate::validate::{ensure_finite, ensure_positive_semidefinite};
#[cfg(feature = "std")]
use nalgebra::DMatrix;
use nalgebra::SMatrix;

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
    InvalidInput::check_positive("h", Entry::Whole, h)?;
    ensure_finite(a, "A")?;
    ensure_finite(b, "B")?;
    ensure_finite(e, "E")?;
    Ok(ensure_positive_semidefinite(q, "Q")?)
}

/// Refuses a discrete model with a non-finite entry that finite inputs
/// produced. The input named, with [`Reason::Overflow`], is the one of largest
/// magnitude (`A`, `B` at its largest entry, or `Q` through `E Q Eᵀ` as a
/// whole): an overflow of `hA`, `hB`, `hEQEᵀ` or of the exponential of the
/// block matrix that holds them starts there.
fn check_outputs<const N: usize, const M: usize, const P: usize>(
    d: &Discrete<N, M>,
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    e: &SMatrix<f64, N, P>,
    q: &SMatrix<f64, P, P>,
) -> Result<(), InvalidInput> {
    if crate::validate::all_finite(d.ad.as_slice())
        && crate::validate::all_finite(d.bd.as_slice())
        && crate::validate::all_finite(d.qd.as_slice())
    {
        return Ok(());
    }
    let largest = |m: &[f64], ncols: usize, rows: usize| {
        let k = m.iter().enumerate().fold(0, |k, (i, x)| if x.abs() > m[k].abs() { i } else { k });
        let (i, j) = (k % rows.max(1), k / rows.max(1));
        let entry = if ncols == 1 { Entry::Index(i + 1) } else { Entry::Element(i + 1, j + 1) };
        (entry, m.get(k).copied().unwrap_or(0.0))
    };
    let (ea, va) = largest(a.as_slice(), N, N);
    let (eb, vb) = largest(b.as_slice(), M, N);
    let vq = q.amax() * e.amax() * e.amax();
    Err(if vq > va.abs().max(vb.abs()) {
        InvalidInput::new("Q", Entry::Whole, q.amax(), Reason::Overflow)
    } else if vb.abs() >= va.abs() {
        InvalidInput::new("B", eb, vb, Reason::Overflow)
    } else {
        InvalidInput::new("A", ea, va, Reason::Overflow)
    })
}

/// Forward-Euler discretization: `A_d = I + hA`, `B_d = hB`, `Q_d = h E Q Eᵀ`
/// (the guide's `Ad = eye(9) + h*A`, `Bd = h*B` in 1d).
///
/// # Errors
/// [`MathError::Invalid`] for non-finite entries, `h ≤ 0`, `Q` not symmetric
/// positive semidefinite, or finite inputs whose `A_d`, `B_d` or `Q_d`
/// overflows ([`Reason::Overflow`] naming `A`, `B` or `Q`).
pub fn euler<const N: usize, const M: usize, const P: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    e: &SMatrix<f64, N, P>,
    q: &SMatrix<f64, P, P>,
    h: f64,
) -> Result<Discrete<N, M>, MathError> {
    check_inputs(a, b, e, q, h)?;
    let d = euler_unchecked(a, b, e, q, h);
    check_outputs(&d, a, b, e, q)?;
    Ok(d)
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
/// As [`euler`]: bad inputs, or a result that overflows.
#[cfg(feature = "std")]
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
    let d = Discrete { ad, bd, qd };
    check_outputs(&d, a, b, e, q)?;
    Ok(d)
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
        let reason =
            |r: Result<Discrete<3, 1>, MathError>| r.unwrap_err().invalid().map(|i| (i.input, i.entry, i.reason));
        assert_eq!(reason(exact(&a, &b, &e, &q, 0.0)), Some(("h", Entry::Whole, Reason::NotPositive)));
        assert_eq!(reason(euler(&a, &b, &e, &q, f64::NAN)), Some(("h", Entry::Whole, Reason::NotPositive)));
        let mut bad = a;
        bad[(0, 1)] = f64::INFINITY;
        assert_eq!(reason(exact(&bad, &b, &e, &q, 0.1)), Some(("A", Entry::Element(1, 2), Reason::NotFinite)));
        let neg = SMatrix::<f64, 1, 1>::new(-1.0);
        let def = Reason::NotPositiveDefinite(crate::Definiteness::Semidefinite);
        assert_eq!(reason(euler(&a, &b, &e, &neg, 0.1)), Some(("Q", Entry::Element(1, 1), def)));
    }

    /// Issue #21 item 10: finite inputs whose discrete model overflows are
    /// refused naming the input, never returned as an infinite `B_d`.
    #[test]
    fn overflowing_discrete_model_is_refused() {
        let (a, b, e, q) = model();
        let huge_b = SMatrix::<f64, 3, 1>::new(0.0, 1e308, 0.0);
        for d in [euler(&a, &huge_b, &e, &q, 10.0), exact(&a, &huge_b, &e, &q, 10.0)] {
            let i = *d.unwrap_err().invalid().unwrap();
            assert_eq!((i.input, i.entry, i.reason, i.value), ("B", Entry::Index(2), Reason::Overflow, 1e308));
        }
        // Control: the same B at a step that does not overflow is accepted and finite.
        let d = euler(&a, &huge_b, &e, &q, 1.0).unwrap();
        assert!(d.bd.iter().all(|x| x.is_finite()));
        let huge_a = M3::new(0.0, 1e308, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, -0.1);
        let i = *euler(&huge_a, &b, &e, &q, 10.0).unwrap_err().invalid().unwrap();
        assert_eq!((i.input, i.entry, i.reason), ("A", Entry::Element(1, 2), Reason::Overflow));
    }
}
