//! Problem 3, guidance: 3c (constant bearing), 3d (offset aim point), 3e (range/bearing).

use super::{Check, Outcome};

pub fn checks() -> Vec<Check> {
    vec![
        Check {
            id: "3c",
            title: "Constant-bearing target tracking",
            run: || Ok(Outcome::pending("chi_d = arctan(v_d(2)/v_d(1)) to the heading loop, |v_d| to the speed loop")),
        },
        Check {
            id: "3d",
            title: "Offset aim point 100 m along the body x axis",
            run: || Ok(Outcome::pending("The ship settles 100 m in front of the target on the same course")),
        },
        Check {
            id: "3e",
            title: "Range/bearing form of the guidance law",
            run: || Ok(Outcome::pending("v_d = v_t - k R [sin a, cos a]^T; k = U_max r / sqrt(r + Delta^2)")),
        },
    ]
}
