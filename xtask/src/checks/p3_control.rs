//! Problem 3, autopilots: 3a (feedback-linearizing speed control), 3b (Nomoto heading PD).

use super::{Check, Outcome};

pub fn checks() -> Vec<Check> {
    vec![
        Check {
            id: "3a",
            title: "Feedback-linearizing surge speed control",
            run: || {
                Ok(Outcome::pending(
                    "tau = m a + d|u|u with a = m(u_d' - Kp e - Ki int e), Kp = 2 lambda, Ki = lambda^2",
                ))
            },
        },
        Check {
            id: "3b",
            title: "Nomoto heading PD by pole placement",
            run: || Ok(Outcome::pending("Kd = (2 zeta w0 - 1)/K, Kp = w0^2 / K")),
        },
    ]
}
