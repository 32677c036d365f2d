//! Input checks shared by every Keel crate: finite entries, squareness,
//! symmetry, positive (semi)definiteness. Each returns an [`InvalidInput`]
//! naming the offending matrix and entry (1-based, as the book prints them).
//!
//! Positive definiteness has one test everywhere, a Cholesky factorization with
//! a stated relative tolerance ([`PD_REL_TOL`], [`PSD_REL_TOL`]); a refusal
//! reports the pivot that failed, so the message states the test that was
//! actually made (Golub & Van Loan, *Matrix Computations*, 4th ed., §4.2.5).

#[cfg(not(feature = "std"))]
use crate::float::FloatExt as _;
use crate::invalid::{Definiteness, Entry, InvalidInput, Reason};
#[cfg(all(feature = "alloc", not(feature = "std")))]
use alloc::vec::Vec;
use nalgebra::allocator::Allocator;
#[cfg(feature = "alloc")]
use nalgebra::{DMatrix, SymmetricEigen};
use nalgebra::{DefaultAllocator, Dim, Matrix, RawStorage, RawStorageMut, Storage};

/// Relative tolerance of [`ensure_positive_definite`]: the `k`-th Cholesky
/// pivot `d_k = m_kk − Σ_{j<k} l_kj²` must exceed `PD_REL_TOL · m_kk`, i.e. no
/// state may be, to this relative precision, a linear combination of the ones
/// before it. The test is invariant to a diagonal scaling of `m` (units), so a
/// covariance with 10⁹ m² and 10⁻⁶ (rad/s)² on its diagonal is judged alike.
pub const PD_REL_TOL: f64 = 1e-12;

/// Relative tolerance of [`ensure_positive_semidefinite`]: `m + PSD_REL_TOL ·
/// max|m| · I` must have a Cholesky factor (every pivot `> 0`).
pub const PSD_REL_TOL: f64 = 1e-9;

/// Relative tolerance on the asymmetry `|mᵢⱼ − mⱼᵢ| ≤ SYM_REL_TOL · max|m|`
/// that the definiteness checks accept.
pub const SYM_REL_TOL: f64 = 1e-9;

/// The entry of 0-based `(i, j)` of an `r × c` input: `Index(i + 1)` for a
/// column vector, `Element(i + 1, j + 1)` otherwise.
fn entry_of(i: usize, j: usize, ncols: usize, _nrows: usize) -> Entry {
    if ncols == 1 { Entry::Index(i + 1) } else { Entry::Element(i + 1, j + 1) }
}

/// Checks that every entry of `m` is finite, scanning row by row.
///
/// # Errors
/// [`Reason::NotFinite`] at the first NaN or infinite entry, named `what(i,j)`
/// (or `what(i)` for a column vector), 1-based.
pub fn ensure_finite<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &'static str,
) -> Result<(), InvalidInput> {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(InvalidInput::new(what, entry_of(i, j, m.ncols(), m.nrows()), v, Reason::NotFinite));
            }
        }
    }
    Ok(())
}

/// Checks that every entry of a list is finite.
///
/// # Errors
/// [`Reason::NotFinite`] at the first NaN or infinite entry, named `what(i)`
/// (1-based).
pub fn ensure_finite_slice(v: &[f64], what: &'static str) -> Result<(), InvalidInput> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(InvalidInput::new(what, Entry::Index(i + 1), v[i], Reason::NotFinite)),
        None => Ok(()),
    }
}

/// Checks that `m` is square.
///
/// # Errors
/// [`Reason::NotSquare`] with its shape.
pub fn ensure_square<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &'static str,
) -> Result<(), InvalidInput> {
    if m.nrows() == m.ncols() {
        Ok(())
    } else {
        let reason = Reason::NotSquare { rows: m.nrows(), cols: m.ncols() };
        Err(InvalidInput::new(what, Entry::Whole, f64::NAN, reason))
    }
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

/// Checks that `m` is finite, square and symmetric: every
/// `|mᵢⱼ − mⱼᵢ| ≤ rel_tol · max|m|`.
///
/// # Errors
/// [`Reason::NotFinite`] first, then [`Reason::NotSquare`], then
/// [`Reason::NotSymmetric`] at the worst pair `(i, j)`, `i < j` (1-based), with
/// `value = m(i,j)`.
pub fn ensure_symmetric<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &'static str,
    rel_tol: f64,
) -> Result<(), InvalidInput> {
    ensure_finite(m, what)?;
    ensure_square(m, what)?;
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let mut worst = (0, 0, 0.0);
    for i in 0..m.nrows() {
        for j in (i + 1)..m.ncols() {
            // Halves first: the difference of two entries near f64::MAX stays finite.
            let d = 2.0 * (0.5 * m[(i, j)] - 0.5 * m[(j, i)]).abs();
            if d > worst.2 {
                worst = (i, j, d);
            }
        }
    }
    if worst.2 > rel_tol * scale {
        let (i, j, diff) = worst;
        return Err(InvalidInput::new(what, Entry::Element(i + 1, j + 1), m[(i, j)], Reason::NotSymmetric { diff }));
    }
    Ok(())
}

/// The eigenvalues of the symmetric part `(m + mᵀ)/2` of a square matrix,
/// ascending (empty for a 0 × 0 matrix).
#[cfg(feature = "alloc")]
pub fn symmetric_eigenvalues<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Vec<f64> {
    let n = m.nrows().min(m.ncols());
    if n == 0 {
        return Vec::new();
    }
    let d = symmetric_part(m, n);
    let mut e: Vec<f64> = SymmetricEigen::new(d).eigenvalues.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    e
}

/// `(m + mᵀ)/2` of the leading `n × n` block, formed without overflow.
#[cfg(feature = "alloc")]
fn symmetric_part<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>, n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| 0.5 * m[(i, j)] + 0.5 * m[(j, i)])
}

/// The Cholesky factorization `a = L Lᵀ` of a square `a`, in place, reading
/// the lower triangle of `(a + aᵀ)/2` (so an asymmetry within tolerance does
/// not matter) after adding `shift` to the diagonal. At pivot `k` (0-based) it
/// computes `d_k = a_kk − Σ_{j<k} l_kj²` and stops at the first with
/// `!(d_k > floor_rel · a_kk)`, returning `(k, d_k)`. No heap for a
/// fixed-size `a`.
fn cholesky_pivots<D: Dim, S: RawStorageMut<f64, D, D>>(
    a: &mut Matrix<f64, D, D, S>,
    shift: f64,
    floor_rel: f64,
) -> Result<(), (usize, f64)> {
    let n = a.nrows();
    for i in 0..n {
        a[(i, i)] += shift;
        for j in 0..i {
            a[(i, j)] = 0.5 * a[(i, j)] + 0.5 * a[(j, i)];
        }
    }
    for k in 0..n {
        let akk = a[(k, k)];
        let mut d = akk;
        for j in 0..k {
            d -= a[(k, j)] * a[(k, j)];
        }
        // Refuses NaN as well: the pivot must compare above its floor.
        if d.partial_cmp(&(floor_rel * akk)) != Some(core::cmp::Ordering::Greater) {
            return Err((k, d));
        }
        let l = d.sqrt();
        a[(k, k)] = l;
        for i in (k + 1)..n {
            let mut s = a[(i, k)];
            for j in 0..k {
                s -= a[(i, j)] * a[(k, j)];
            }
            a[(i, k)] = s / l;
        }
    }
    Ok(())
}

fn ensure_nonempty<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &'static str,
) -> Result<(), InvalidInput> {
    if m.is_empty() { Err(InvalidInput::new(what, Entry::Whole, f64::NAN, Reason::Empty)) } else { Ok(()) }
}

/// Checks that `m` is symmetric (to [`SYM_REL_TOL`]) and positive definite by
/// one test: the Cholesky factorization of `m` succeeds with every pivot
/// `d_k > PD_REL_TOL · m_kk`. Allocates nothing for a fixed-size `m`, so a
/// filter may check a covariance on its hot path.
///
/// # Errors
/// [`Reason::Empty`] for a 0 × 0 matrix; as [`ensure_symmetric`]; then
/// [`Reason::NotPositiveDefinite`]`(Definite)` at the failed pivot
/// `Element(k, k)` with `value = d_k`.
pub fn ensure_positive_definite<R: Dim, C: Dim, S: Storage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &'static str,
) -> Result<(), InvalidInput>
where
    DefaultAllocator: Allocator<R, C>,
{
    definiteness(m, what, Definiteness::Definite)
}

/// Checks that `m` is symmetric (to [`SYM_REL_TOL`]) and positive
/// semidefinite by one test: `m + PSD_REL_TOL · max|m| · I` has a Cholesky
/// factor (every pivot `> 0`). The zero matrix passes. Allocates nothing for a
/// fixed-size `m`.
///
/// # Errors
/// [`Reason::Empty`] for a 0 × 0 matrix; as [`ensure_symmetric`]; then
/// [`Reason::NotPositiveDefinite`]`(Semidefinite)` at the failed pivot
/// `Element(k, k)` of the shifted matrix with `value = d_k`.
pub fn ensure_positive_semidefinite<R: Dim, C: Dim, S: Storage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &'static str,
) -> Result<(), InvalidInput>
where
    DefaultAllocator: Allocator<R, C>,
{
    definiteness(m, what, Definiteness::Semidefinite)
}

fn definiteness<R: Dim, C: Dim, S: Storage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    what: &'static str,
    kind: Definiteness,
) -> Result<(), InvalidInput>
where
    DefaultAllocator: Allocator<R, C>,
{
    ensure_nonempty(m, what)?;
    ensure_symmetric(m, what, SYM_REL_TOL)?;
    let scale = m.amax();
    let (shift, floor_rel) = match kind {
        Definiteness::Definite => (0.0, PD_REL_TOL),
        Definiteness::Semidefinite if scale == 0.0 => return Ok(()),
        Definiteness::Semidefinite => (PSD_REL_TOL * scale, 0.0),
    };
    let mut a = m.clone_owned();
    // Square (checked above): view the owned copy as R × R.
    let r = a.shape_generic().0;
    let mut sq = a.generic_view_mut((0, 0), (r, r));
    cholesky_pivots(&mut sq, shift, floor_rel)
        .map_err(|(k, d)| InvalidInput::new(what, Entry::Element(k + 1, k + 1), d, Reason::NotPositiveDefinite(kind)))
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
        assert_eq!((e.input, e.entry, e.reason), ("M", Entry::Element(2, 3), Reason::NotFinite));
        assert_eq!(e.to_string(), "M(2,3) = NaN is not finite");
        let v = nalgebra::Vector3::new(0.0, f64::INFINITY, 1.0);
        assert_eq!(ensure_finite(&v, "x0").unwrap_err().entry, Entry::Index(2));
        assert_eq!(ensure_finite_slice(&[1.0, 2.0, f64::NAN], "nu").unwrap_err().entry, Entry::Index(3));
        let r = nalgebra::Matrix2x3::<f64>::zeros();
        assert_eq!(ensure_symmetric(&r, "A", 1e-9).unwrap_err().reason, Reason::NotSquare { rows: 2, cols: 3 });
    }

    #[test]
    fn symmetric_and_definite() {
        let spd = Matrix3::new(4.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 2.0);
        assert!(ensure_positive_definite(&spd, "M").is_ok());
        let mut asym = spd;
        asym[(0, 1)] = 2.0;
        let e = ensure_positive_definite(&asym, "M").unwrap_err();
        assert_eq!((e.entry, e.reason), (Entry::Element(1, 2), Reason::NotSymmetric { diff: 1.0 }));
        let indef = Matrix3::new(1.0, 0.0, 0.0, 0.0, -3.1, 0.0, 0.0, 0.0, 2.0);
        let e = ensure_positive_definite(&indef, "M").unwrap_err();
        assert_eq!((e.entry, e.value), (Entry::Element(2, 2), -3.1));
        assert_eq!(e.reason, Reason::NotPositiveDefinite(Definiteness::Definite));
        let psd = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0);
        assert!(ensure_positive_semidefinite(&psd, "D").is_ok());
        assert!(ensure_positive_semidefinite(&Matrix3::zeros(), "D").is_ok());
        assert_eq!(ensure_positive_definite(&psd, "D").unwrap_err().entry, Entry::Element(2, 2));
        let e = ensure_positive_semidefinite(&indef, "D").unwrap_err();
        assert_eq!(
            (e.entry, e.reason),
            (Entry::Element(2, 2), Reason::NotPositiveDefinite(Definiteness::Semidefinite))
        );
    }

    /// Issue #21 item 5: a 0 × 0 matrix is refused as empty, not a panic in
    /// the eigen solver.
    #[test]
    fn empty_matrix_is_refused() {
        let m = nalgebra::SMatrix::<f64, 0, 0>::zeros();
        assert_eq!(ensure_positive_definite(&m, "P0").unwrap_err().reason, Reason::Empty);
        assert_eq!(ensure_positive_semidefinite(&m, "Q").unwrap_err().reason, Reason::Empty);
        assert!(symmetric_eigenvalues(&DMatrix::<f64>::zeros(0, 0)).is_empty());
    }

    /// Issue #21 item 11: the test is scale-invariant, so a covariance with
    /// wildly different units on its diagonal (and hence a smallest eigenvalue
    /// far below `1e-12 · max|P|`) is accepted, and a near-singular one of the
    /// same scale is refused with a message that states the test made.
    #[test]
    fn definiteness_is_relative_to_the_diagonal() {
        let p = Matrix3::new(1e10, 1e2, 0.0, 1e2, 1e-3, 0.0, 0.0, 0.0, 1e-6);
        // Independent route: the correlation of states 1 and 2 is below 0.4.
        assert!(1e2 / (1e10f64 * 1e-3).sqrt() < 0.4);
        assert!(symmetric_eigenvalues(&p)[0] < 1e-12 * p.amax(), "the old eigenvalue test would refuse it");
        assert!(ensure_positive_definite(&p, "P0").is_ok());
        // Control: the (1,2) correlation pushed to 1 − 1e-14 makes pivot 2 ~ 2e-14 × P(2,2).
        let mut q = p;
        let c = (1.0 - 1e-14) * (1e10f64 * 1e-3).sqrt();
        (q[(0, 1)], q[(1, 0)]) = (c, c);
        let e = ensure_positive_definite(&q, "P0").unwrap_err();
        assert_eq!(e.entry, Entry::Element(2, 2));
        assert!(e.value <= PD_REL_TOL * q[(1, 1)]);
        assert!(e.to_string().starts_with("P0 is not positive definite: Cholesky pivot (2,2) = "), "{e}");
        assert!(e.to_string().ends_with("is not above 1e-12 × P0(2,2)"), "{e}");
    }

    proptest::proptest! {
        /// The Cholesky test agrees with the eigenvalue test wherever the
        /// latter is unambiguous: `A Aᵀ + s I` is accepted for `s > 0` well
        /// above round-off, and `A Aᵀ − s I` refused when `s` exceeds the
        /// smallest eigenvalue of `A Aᵀ` by a clear margin.
        #[test]
        fn cholesky_agrees_with_eigenvalues(
            e in proptest::collection::vec(-3.0f64..3.0, 9),
            s in 0.01f64..2.0,
        ) {
            let a = Matrix3::from_column_slice(&e);
            let g = a * a.transpose();
            proptest::prop_assert!(ensure_positive_definite(&(g + Matrix3::identity() * s), "G").is_ok());
            let lmin = symmetric_eigenvalues(&g)[0];
            let shifted = g - Matrix3::identity() * (lmin + s);
            proptest::prop_assert!(ensure_positive_definite(&shifted, "G").is_err());
            proptest::prop_assert!(ensure_positive_semidefinite(&shifted, "G").is_err());
        }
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
