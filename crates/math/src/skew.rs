//! Skew-symmetric matrices and the system transformation matrix.

use nalgebra::{Matrix3, Matrix6, Vector3};

/// Skew-symmetric (cross-product) matrix `S(a)` with `S(a) b = a × b`:
///
/// ```text
/// S(a) = [ 0   −a₃   a₂]
///        [ a₃   0   −a₁]
///        [−a₂   a₁   0 ]
/// ```
///
/// Properties: `S(a)ᵀ = −S(a)`, `vex(S(a)) = a`. With `a = [0, 0, r]` it is the
/// `S(r)` of eq. (23).
#[doc(alias = "Smtrx")]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// Inverse of [`skew`]: the vector `a` with `S(a) = (M − Mᵀ)/2`, the
/// skew-symmetric part of `m`. For a skew-symmetric `m`, `skew(vex(m)) = m`.
pub fn vex(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(0.5 * (m[(2, 1)] - m[(1, 2)]), 0.5 * (m[(0, 2)] - m[(2, 0)]), 0.5 * (m[(1, 0)] - m[(0, 1)]))
}

/// System transformation matrix `H(r)` (6×6) that moves a generalized velocity
/// from point O to a point P at `r = r_p − r_o` (m, body frame):
/// `ν_p = H(r) ν_o` with
///
/// ```text
/// H(r) = [I₃  S(r)ᵀ]
///        [0₃  I₃   ]
/// ```
///
/// Properties: `H(r)⁻¹ = H(−r)`; a mass matrix moves as `M_p = H(r)ᵀ M_o H(r)`.
#[doc(alias = "Hmtrx")]
pub fn hmtrx(r: &Vector3<f64>) -> Matrix6<f64> {
    let mut h = Matrix6::identity();
    h.fixed_view_mut::<3, 3>(0, 3).copy_from(&skew(r).transpose());
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn vec3() -> impl Strategy<Value = Vector3<f64>> {
        (-100.0f64..100.0, -100.0f64..100.0, -100.0f64..100.0).prop_map(|(a, b, c)| Vector3::new(a, b, c))
    }

    proptest! {
        #[test]
        fn skew_is_cross_product(a in vec3(), b in vec3()) {
            assert_relative_eq!(skew(&a) * b, a.cross(&b), epsilon = 1e-9);
            assert_relative_eq!(skew(&a).transpose(), -skew(&a));
        }

        #[test]
        fn vex_inverts_skew(a in vec3()) {
            assert_relative_eq!(vex(&skew(&a)), a, epsilon = 1e-12);
        }

        #[test]
        fn h_inverse_is_h_of_minus_r(r in vec3()) {
            assert_relative_eq!(hmtrx(&r) * hmtrx(&(-r)), Matrix6::identity(), epsilon = 1e-9);
        }

        /// Rigid-body kinematics: the linear velocity of P is v_o + ω × r.
        #[test]
        fn h_moves_velocity_to_point(r in vec3(), v in vec3(), w in vec3()) {
            let nu = nalgebra::Vector6::new(v[0], v[1], v[2], w[0], w[1], w[2]);
            let nu_p = hmtrx(&r) * nu;
            assert_relative_eq!(nu_p.fixed_rows::<3>(0).into_owned(), v + w.cross(&r), epsilon = 1e-8);
            assert_relative_eq!(nu_p.fixed_rows::<3>(3).into_owned(), w);
        }
    }
}
