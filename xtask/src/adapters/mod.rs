//! The adapters that put keel-sim's scenarios on the command line and in the
//! report: parse the config, run the scenario, choose figures and summary
//! numbers. The scenarios themselves live in `keel_sim`; one file per scenario.

mod dp;
mod ins;
mod tracking;

pub use dp::Dp;
pub use ins::Ins;
pub use tracking::Tracking;

/// Element-wise `a − b`.
pub fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(a, b)| a - b).collect()
}

/// Root mean square of a sequence (NaN for an empty one).
pub fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 { f64::NAN } else { (s / n as f64).sqrt() }
}
