//! Problem 2, rig model: 2a (modes), 2b (ocean current), 2c (3-DOF reduction).

use super::{Check, Outcome};

pub fn checks() -> Vec<Check> {
    vec![
        Check {
            id: "2a",
            title: "Decoupled time constants and natural periods",
            run: || {
                Ok(Outcome::pending(
                    "Surge/sway/yaw time constants 110 s, 230 s, 80 s; heave/roll/pitch natural frequencies 0.354, 0.545, 0.659 rad/s",
                ))
            },
        },
        Check {
            id: "2b",
            title: "Irrotational ocean current by relative velocity",
            run: || Ok(Outcome::pending("Use nu_r = nu - [v_c^b; 0] in (34); v_c^b' = -S(omega) v_c^b")),
        },
        Check {
            id: "2c",
            title: "3-DOF horizontal-plane reduction",
            run: || Ok(Outcome::pending("M3 and D3 as in eq. (43)")),
        },
    ]
}
