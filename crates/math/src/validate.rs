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
}
