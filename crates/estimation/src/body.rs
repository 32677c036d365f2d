//! Body-frame velocity and acceleration from the INS estimates, eq. (28)–(32).

use keel_math::rotation::yaw3;
use keel_math::skew::skew;
use nalgebra::Vector3;

/// Body-frame velocity estimate `v̂ᵇ = Rᵀ(ψ) v̂ⁿ` (eq. (28)); m/s. NaN propagates.
pub fn body_velocity(psi: f64, v_n: &Vector3<f64>) -> Vector3<f64> {
    yaw3(psi).transpose() * v_n
}

/// The yaw-rate skew matrix of eq. (23) applied to `v`: `S(r) v = [−r v_y, r v_x, 0]`.
pub fn yaw_rate_cross(r: f64, v: &Vector3<f64>) -> Vector3<f64> {
    skew(&Vector3::new(0.0, 0.0, r)) * v
}

/// Body-frame acceleration estimate `v̂̇ᵇ = u − b̂ᵇ − S(r) v̂ᵇ` (eq. (32)) from the
/// INS input `u = a_imu + Rᵀgⁿ` (m/s²), the bias estimate `b̂ᵇ` (m/s²), the yaw rate
/// `r` (rad/s, e.g. the bias-corrected gyro) and `v̂ᵇ` (m/s). NaN propagates.
pub fn body_acceleration(u: &Vector3<f64>, b_acc: &Vector3<f64>, r: f64, v_b: &Vector3<f64>) -> Vector3<f64> {
    u - b_acc - yaw_rate_cross(r, v_b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. (30)–(31): with the true bias, `Rᵀ v̇ⁿ − S(r) vᵇ` equals eq. (32).
    #[test]
    fn body_acceleration_inverts_eq_22() {
        let (psi, r) = (0.7, 0.05);
        let v_b = Vector3::new(5.0, -0.3, 0.1);
        let v_b_dot = Vector3::new(0.2, 0.1, 0.0);
        let v_n_dot = yaw3(psi) * (v_b_dot + yaw_rate_cross(r, &v_b));
        let b = Vector3::new(0.01, -0.02, 0.03);
        // u − b = Rᵀ v̇ⁿ by eq. (29).
        let u = yaw3(psi).transpose() * v_n_dot + b;
        let est = body_acceleration(&u, &b, r, &body_velocity(psi, &(yaw3(psi) * v_b)));
        assert!((est - v_b_dot).norm() < 1e-14);
    }
}
