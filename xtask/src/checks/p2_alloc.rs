//! Problem 2, thrust allocation: 2e (roll moment), 2f (k, Te, pseudo-inverse), 2g (limitations).

use super::{Check, Outcome};

pub fn checks() -> Vec<Check> {
    vec![
        Check {
            id: "2e",
            title: "Roll moment of the four azimuths",
            run: || Ok(Outcome::pending("K = sum -200 |n_i| n_i sin(alpha_i) l_z = sum -2000 |n_i| n_i sin(alpha_i)")),
        },
        Check {
            id: "2f",
            title: "Thrust configuration and unconstrained allocation",
            run: || Ok(Outcome::pending("k = 200; u_e = T^T (T T^T)^-1 tau / k; alpha_i = arctan(F_y/F_x)")),
        },
        Check {
            id: "2g",
            title: "Limitations of the unconstrained solution",
            run: || Ok(Outcome::pending("Saturation, thruster dynamics, model errors, loss of controllability")),
        },
    ]
}
