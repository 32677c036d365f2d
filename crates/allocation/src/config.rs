//! The extended thrust configuration matrix of a thruster layout (eq. (51)–(53)).

#[cfg(not(feature = "std"))]
use alloc::vec::Vec;

use crate::AllocationError;
use keel_models::thruster::{ThrusterKind, ThrusterLayout};
use nalgebra::{DMatrix, Vector3, Vector6};

/// Which force component a column of the extended configuration matrix carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// The body-x force of azimuth `thruster` (0-based).
    AzimuthX {
        /// Thruster index in the layout.
        thruster: usize,
    },
    /// The body-y force of azimuth `thruster`.
    AzimuthY {
        /// Thruster index in the layout.
        thruster: usize,
    },
    /// The signed thrust of a fixed-direction thruster (tunnel, main propeller).
    Fixed {
        /// Thruster index in the layout.
        thruster: usize,
    },
}

/// The extended thrust configuration of a layout: one column per force
/// component (two per azimuth, for `F_x` and `F_y`; one per fixed thruster),
/// mapping the force vector `u` (N) to the generalized force about CO.
///
/// Column of a unit force `d` at `r`: `[d; r × d]`. For an azimuth at
/// `(x, y, z)`: the x column is `[1, 0, 0, 0, z, −y]` and the y column
/// `[0, 1, 0, −z, 0, x]` (surge, sway, heave, roll, pitch, yaw). The
/// horizontal-plane matrix `T_e` (3 × c) keeps the surge, sway and yaw rows,
/// so that `τ₃ = T_e u`; the guide's `τ₃ = k T_e u_e` (eq. (51)) is the same
/// with `u = k u_e`, `k = K`.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustConfig {
    te6: DMatrix<f64>,
    columns: Vec<Column>,
}

/// The 3 × c horizontal-plane extended configuration matrix `T_e` of a layout
/// (rows surge, sway, yaw; columns as in [`ThrustConfig`]), eq. (52).
#[doc(alias = "T_e")]
pub fn extended_te(layout: &ThrusterLayout) -> DMatrix<f64> {
    ThrustConfig::new(layout).te3()
}

impl ThrustConfig {
    /// Builds the configuration of `layout`.
    pub fn new(layout: &ThrusterLayout) -> Self {
        let mut cols: Vec<Vector6<f64>> = Vec::new();
        let mut columns = Vec::new();
        let mut push = |r: Vector3<f64>, d: Vector3<f64>, c: Column| {
            let m = r.cross(&d);
            cols.push(Vector6::new(d.x, d.y, d.z, m.x, m.y, m.z));
            columns.push(c);
        };
        for (i, t) in layout.thrusters().iter().enumerate() {
            let r = t.position();
            match t.kind() {
                ThrusterKind::Azimuth => {
                    push(r, Vector3::x(), Column::AzimuthX { thruster: i });
                    push(r, Vector3::y(), Column::AzimuthY { thruster: i });
                }
                ThrusterKind::Tunnel | ThrusterKind::MainPropeller => {
                    push(r, t.direction(0.0), Column::Fixed { thruster: i });
                }
            }
        }
        let te6 = DMatrix::from_fn(6, cols.len(), |r, c| cols[c][r]);
        Self { te6, columns }
    }

    /// The full 6 × c map to `[X, Y, Z, K, M, N]` (N, N·m), roll and pitch
    /// included (eq. (49), (58)).
    pub fn te6(&self) -> &DMatrix<f64> {
        &self.te6
    }

    /// The 3 × c horizontal-plane map to `[X, Y, N]` (eq. (52)).
    pub fn te3(&self) -> DMatrix<f64> {
        DMatrix::from_fn(3, self.te6.ncols(), |r, c| self.te6[([0, 1, 5][r], c)])
    }

    /// What each column carries.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Numerical rank of `T_e` (3 × c) with a relative singular-value
    /// tolerance of 1e-10, and its smallest relative singular value.
    pub fn rank3(&self) -> (usize, f64) {
        rank_of(&self.te3())
    }

    /// `Ok` if `T_e` has full rank 3, else [`AllocationError::RankDeficient`].
    pub fn ensure_full_rank(&self) -> Result<(), AllocationError> {
        let (rank, smallest) = self.rank3();
        if rank < 3 { Err(AllocationError::RankDeficient { rank, smallest_singular_value: smallest }) } else { Ok(()) }
    }
}

/// Numerical rank (relative singular-value tolerance 1e-10) and smallest
/// relative singular value of `m`. The matrix is divided by its largest
/// entry first (the rank and the relative values do not change), so the SVD
/// iterates on numbers of order one whatever the magnitudes; a matrix with a
/// non-finite entry, on which the SVD would not terminate, has rank 0.
pub(crate) fn rank_of(m: &DMatrix<f64>) -> (usize, f64) {
    let scale = m.amax();
    if !scale.is_finite() || scale == 0.0 {
        return (0, 0.0);
    }
    let sv = (m / scale).singular_values();
    let max = sv.max();
    let mut rel: Vec<f64> = sv.iter().map(|s| if max > 0.0 { s / max } else { 0.0 }).collect();
    rel.resize(m.nrows(), 0.0);
    let rank = rel.iter().filter(|&&s| s > 1e-10).count();
    (rank, rel.iter().copied().fold(f64::INFINITY, f64::min))
}
