//! Problem 1, INS aided by GNSS: 1a–1f.

use super::{Check, CheckResult, Outcome, Verdict};
use keel_math::{rotation::yaw3, skew::skew};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng, rngs::StdRng};

pub fn checks() -> Vec<Check> {
    vec![
        Check {
            id: "1a",
            title: "Aided inertial navigation vs dead reckoning",
            run: || Ok(Outcome::pending("GNSS corrects the INS drift; without it the estimates drift with time")),
        },
        Check {
            id: "1b",
            title: "Assumptions behind eq. (1)-(6)",
            run: || {
                Ok(Outcome::pending(
                    "Zero roll and pitch; Gaussian measurement noise; time-varying accelerometer bias as a Gauss-Markov process",
                ))
            },
        },
        Check {
            id: "1c",
            title: "LTV state-space model for INS/GNSS",
            run: || Ok(Outcome::pending("A, B, C, E as in eq. (11)-(12)")),
        },
        Check {
            id: "1d",
            title: "Discrete-time Kalman filter pseudocode",
            run: || Ok(Outcome::pending("The for-loop of 1d with GNSS at 1 Hz and IMU at 100 Hz")),
        },
        Check {
            id: "1e",
            title: "Heading and gyro-bias observer, Lyapunov/LaSalle",
            run: || Ok(Outcome::pending("K1, K2 > 0 make the error dynamics exponentially stable")),
        },
        Check { id: "1f", title: "NED acceleration from body velocity, eq. (22)-(23)", run: check_1f },
    ]
}

/// A smooth random signal: a sum of three sinusoids with seeded amplitudes,
/// frequencies and phases, with its exact time derivative.
struct Smooth {
    terms: [(f64, f64, f64); 3],
    offset: f64,
}

impl Smooth {
    fn random(rng: &mut StdRng, amp: f64, offset: f64) -> Self {
        let mut term = || (amp * rng.random_range(0.2..1.0), rng.random_range(0.02..0.5), rng.random_range(0.0..6.3));
        Self { terms: [term(), term(), term()], offset }
    }
    fn value(&self, t: f64) -> f64 {
        self.offset + self.terms.iter().map(|(a, w, p)| a * (w * t + p).sin()).sum::<f64>()
    }
    fn rate(&self, t: f64) -> f64 {
        self.terms.iter().map(|(a, w, p)| a * w * (w * t + p).cos()).sum()
    }
}

/// 1f: differentiate vⁿ = R(ψ)vᵇ numerically along a random smooth trajectory
/// and hold eq. (22) against it; a sign-flipped S(r) and the S-free form are the
/// control cases that the same comparison must reject.
fn check_1f() -> CheckResult {
    let mut rng = StdRng::seed_from_u64(0x1f);
    let psi = Smooth::random(&mut rng, 1.5, 0.0);
    let vb =
        [Smooth::random(&mut rng, 2.0, 5.0), Smooth::random(&mut rng, 1.0, 0.0), Smooth::random(&mut rng, 0.3, 0.0)];
    let v_b = |t: f64| Vector3::new(vb[0].value(t), vb[1].value(t), vb[2].value(t));
    let v_b_dot = |t: f64| Vector3::new(vb[0].rate(t), vb[1].rate(t), vb[2].rate(t));
    let v_n = |t: f64| yaw3(psi.value(t)) * v_b(t);

    let h = 1e-4;
    let (mut err_ok, mut err_sign, mut err_no_s, mut scale) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for k in 0..400 {
        let t = 0.5 * k as f64;
        let fd = (v_n(t + h) - v_n(t - h)) / (2.0 * h);
        let r = psi.rate(t);
        let s = skew(&Vector3::new(0.0, 0.0, r));
        let rot = yaw3(psi.value(t));
        err_ok = err_ok.max((rot * (v_b_dot(t) + s * v_b(t)) - fd).norm());
        err_sign = err_sign.max((rot * (v_b_dot(t) - s * v_b(t)) - fd).norm());
        err_no_s = err_no_s.max((rot * v_b_dot(t) - fd).norm());
        scale = scale.max(fd.norm());
    }
    let (rel_ok, rel_sign, rel_no_s) = (err_ok / scale, err_sign / scale, err_no_s / scale);
    let confirmed = rel_ok < 1e-6 && rel_sign > 1e-2 && rel_no_s > 1e-2;
    let verdict = if confirmed { Verdict::Agrees } else { Verdict::Fails };
    Ok(Outcome::new(
        verdict,
        "v_n' = R(psi)(v_b' + S(r) v_b), S(r) = [[0,-r,0],[r,0,0],[0,0,0]]",
        format!(
            "confirmed by central differences of v_n = R(psi) v_b along a random trajectory (400 samples): \
             max relative error {rel_ok:.1e}; the wrong sign of S(r) is off by {:.0} % and dropping S(r) by {:.0} %",
            100.0 * rel_sign,
            100.0 * rel_no_s
        ),
    )
    .with("max_rel_error_eq22", rel_ok)
    .with("control_sign_flipped_rel_error", rel_sign)
    .with("control_without_S_rel_error", rel_no_s)
    .with("max_accel_norm_mps2", scale))
}
