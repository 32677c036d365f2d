//! Problem 2, DP control: 2d (PD by pole placement), 2h (roll and pitch during station keeping).

use super::{Check, Outcome};

pub fn checks() -> Vec<Check> {
    vec![
        Check {
            id: "2d",
            title: "Nonlinear PD by pole placement",
            run: || Ok(Outcome::pending("Kp = M3 diag(w^2), Kd* = M3 diag(2 zeta w) - D3, w in 0.03-0.10 rad/s")),
        },
        Check {
            id: "2h",
            title: "Roll and pitch during station keeping",
            run: || Ok(Outcome::pending("Yes: tau_3 through thrusters at z = 10 m produces roll and pitch moments")),
        },
    ]
}
