//! Input checks shared by every Keel crate: finite entries, symmetry, positive
//! (semi)definiteness. Each names the offending matrix and entry in its error.

use crate::error::MathError;
use nalgebra::{DMatrix, Dim, Matrix, RawStorage, SymmetricEigen};

/// Checks that every entry of `m` is finite; the error names `what(i,j)` (1-based,
/// as the book prints matrices).
///
/// # Errors
/// [`MathError::NonFinite`] at the first NaN or infinite entry.
pub fn ensure_finite<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &str,
) -> Result<(), MathError> {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(MathError::NonFinite { what: format!("{what}({},{})", i + 1, j + 1), value: v });
            }
        }
    }
    Ok(())
}

/// Whether every entry of `v` is finite (no NaN, no ±∞), for a hot path's
/// check of a state or covariance, e.g. the 90 entries of a 9-state filter
/// step. Branch-free: it sums `vᵢ · 0` in four independent accumulators, which
/// is ±0 for finite entries and NaN as soon as one is not (∞ · 0 = NaN), so
/// the compiler packs it into SIMD and the result is exact — no overflow of a
/// plain sum to fear.
#[inline]
pub fn all_finite(v: &[f64]) -> bool {
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    let mut acc = [0.0f64; 4];
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x * 0.0;
        }
    }
    let tail: f64 = rest.iter().map(|x| x * 0.0).sum();
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail == 0.0
}

/// Checks that a square `m` is symmetric: every `|mᵢⱼ − mⱼᵢ| ≤ rel_tol · max|m|`.
///
/// # Errors
/// [`MathError::NonFinite`] first, then [`MathError::NotSymmetric`] naming the
/// worst pair (1-based indices in the message), or [`MathError::InvalidStep`]
/// if `m` is not square.
pub fn ensure_symmetric<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &str,
    rel_tol: f64,
) -> Result<(), MathError> {
    ensure_finite(m, what)?;
    if m.nrows() != m.ncols() {
        return Err(MathError::InvalidStep(format!("{what} is {}x{}, not square", m.nrows(), m.ncols())));
    }
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let mut worst = (0, 0, 0.0);
    for i in 0..m.nrows() {
        for j in (i + 1)..m.ncols() {
            let d = (m[(i, j)] - m[(j, i)]).abs();
            if d > worst.2 {
                worst = (i, j, d);
            }
        }
    }
    if worst.2 > rel_tol * scale {
        return Err(MathError::NotSymmetric { what: what.into(), row: worst.0 + 1, col: worst.1 + 1, diff: worst.2 });
    }
    Ok(())
}

/// The eigenvalues of the symmetric part `(m + mᵀ)/2` of a square matrix,
/// ascending.
pub fn symmetric_eigenvalues<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Vec<f64> {
    let n = m.nrows().min(m.ncols());
    let d = DMatrix::from_fn(n, n, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let mut e: Vec<f64> = SymmetricEigen::new(d).eigenvalues.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    e
}

/// Checks that `m` is symmetric (to `1e-9` relative) and positive definite:
/// its smallest eigenvalue is above `1e-12 · max|m|`.
///
/// # Errors
/// As [`ensure_symmetric`], then [`MathError::NotPositiveDefinite`] with the
/// smallest eigenvalue.
pub fn ensure_positive_definite<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &str,
) -> Result<(), MathError> {
    ensure_symmetric(m, what, 1e-9)?;
    let min = symmetric_eigenvalues(m).first().copied().unwrap_or(0.0);
    if min <= 1e-12 * m.amax() || m.nrows() == 0 {
        return Err(MathError::NotPositiveDefinite { what: what.into(), kind: "", min_eig: min });
    }
    Ok(())
}

/// Checks that `m` is symmetric (to `1e-9` relative) and positive
/// semidefinite: its smallest eigenvalue is above `−1e-9 · max|m|`.
///
/// # Errors
/// As [`ensure_symmetric`], then [`MathError::NotPositiveDefinite`] (kind
/// `"semi"`) with the smallest eigenvalue.
pub fn ensure_positive_semidefinite<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &str,
) -> Result<(), MathError> {
    ensure_symmetric(m, what, 1e-9)?;
    let min = symmetric_eigenvalues(m).first().copied().unwrap_or(0.0);
    if min < -1e-9 * m.amax() {
        return Err(MathError::NotPositiveDefinite { what: what.into(), kind: "semi", min_eig: min });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn names_the_entry() {
        let mut m = Matrix3::<f64>::identity();
        m[(1, 2)] = f64::NAN;
        let e = ensure_finite(&m, "M").unwrap_err();
        assert_eq!(e.to_string(), "M(2,3) is not finite (NaN)");
    }

    #[test]
    fn symmetric_and_definite() {
        let spd = Matrix3::new(4.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 2.0);
        assert!(ensure_positive_definite(&spd, "M").is_ok());
        let mut asym = spd;
        asym[(0, 1)] = 2.0;
        assert!(matches!(ensure_positive_definite(&asym, "M"), Err(MathError::NotSymmetric { row: 1, col: 2, .. })));
        let indef = Matrix3::new(1.0, 0.0, 0.0, 0.0, -3.1, 0.0, 0.0, 0.0, 2.0);
        match ensure_positive_definite(&indef, "M") {
            Err(MathError::NotPositiveDefinite { min_eig, .. }) => assert!((min_eig + 3.1).abs() < 1e-12),
            other => panic!("expected NotPositiveDefinite, got {other:?}"),
        }
        let psd = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0);
        assert!(ensure_positive_semidefinite(&psd, "D").is_ok());
        assert!(ensure_positive_definite(&psd, "D").is_err());
        assert!(ensure_positive_semidefinite(&indef, "D").is_err());
    }

    proptest::proptest! {
        /// `all_finite` agrees with the entry-by-entry test for every length
        /// and position of a NaN or ±∞, and for the largest finite values (whose
        /// plain sum would overflow).
        #[test]
        fn all_finite_is_the_entrywise_test(
            v in proptest::collection::vec(-1e308f64..1e308, 0..40),
            at in 0usize..40,
            bad in 0u8..4,
        ) {
            let mut v = v;
            if let (Some(x), true) = (v.get_mut(at), bad > 0) {
                *x = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][usize::from(bad - 1)];
            }
            proptest::prop_assert_eq!(all_finite(&v), v.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn all_finite_edges() {
        assert!(all_finite(&[]));
        assert!(all_finite(&[f64::MAX; 9]));
        assert!(all_finite(&[-0.0, 5e-324, f64::MIN]));
        let mut v = [1.0; 90];
        v[89] = f64::NAN;
        assert!(!all_finite(&v));
        v[89] = 1.0;
        v[3] = f64::NEG_INFINITY;
        assert!(!all_finite(&v));
    }
}
