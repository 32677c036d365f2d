//! Time-domain capability in the manner of DNV-ST-0111 Level 3: per direction,
//! the largest environment on a curve under which a closed-loop simulation
//! keeps the vessel inside a position footprint and a heading band.
//!
//! This module owns the search, not the simulation. A [`Trial`] runs one
//! closed loop (keel-sim provides one: gusts, first-order and slowly varying
//! waves, current, observer, controller, allocation, thruster dynamics) and
//! reports its [`Excursion`]; [`DynamicAnalysis`] decides acceptance by the
//! [`Criteria`] and bisects the environment level per direction.
//!
//! Acceptance is conservative over seeds: a level is held only when every
//! seed's run stays inside the footprint. The hold/no-hold boundary of a
//! time-domain run is noisy (a different gust history can break a marginal
//! level), so the bisection assumes monotonicity only to its tolerance, as
//! ST-0111 Level 3 analyses do when they search a limit by successive runs.

use crate::{CapabilityError, CaseResult, DirectionLimit, EnvironmentCurve, EnvironmentLevel, FailureCase};
use keel_math::{Entry, InvalidInput};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// When a run keeps station: the largest horizontal distance from the
/// set-point and the largest heading deviation allowed over the whole run.
///
/// Keel's defaults, 5 m and 3°, are typical drilling-rig DP operating limits
/// (a watch circle of a few percent of a shallow water depth, and the
/// heading band of an advisory alarm); ST-0111 Level 3 leaves the criteria
/// to the project, so set them from the vessel's operating manual.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Criteria {
    /// Largest horizontal excursion from the set-point (m), `> 0`.
    pub radius_m: f64,
    /// Largest heading deviation from the set-point (°), `> 0`.
    pub heading_deg: f64,
}

impl Default for Criteria {
    fn default() -> Self {
        Self { radius_m: 5.0, heading_deg: 3.0 }
    }
}

impl Criteria {
    /// Refuses a radius or band that is not finite and positive.
    pub fn validate(&self) -> Result<(), InvalidInput> {
        InvalidInput::check_positive("radius_m", Entry::Whole, self.radius_m)?;
        InvalidInput::check_positive("heading_deg", Entry::Whole, self.heading_deg)?;
        Ok(())
    }

    /// Whether `e` stays inside the footprint and the band (a diverged run
    /// never does).
    pub fn accepts(&self, e: &Excursion) -> bool {
        !e.diverged && e.max_radius_m <= self.radius_m && e.max_heading_deg <= self.heading_deg
    }
}

/// What one closed-loop run reports of itself.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Excursion {
    /// Largest horizontal distance from the set-point over the run (m).
    pub max_radius_m: f64,
    /// Largest |heading − set-point| over the run (°).
    pub max_heading_deg: f64,
    /// Thrusters (1-based) that sat at their thrust limit for part of the
    /// run, ascending.
    pub saturated: Vec<usize>,
    /// The run left the state's finite range or an obviously lost position
    /// (the trial's own judgement); such a run is never accepted.
    pub diverged: bool,
}

/// One run to ask a [`Trial`] for.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSpec<'a> {
    /// The thrusters lost.
    pub case: &'a FailureCase,
    /// Where wind, waves and current come from, relative to the bow,
    /// clockwise (°).
    pub direction_deg: f64,
    /// The environment.
    pub level: EnvironmentLevel,
    /// Seed of the run's random processes (gusts, wave phases, sensor noise).
    pub seed: u64,
    /// `None`: the case's thrusters are lost from the start. `Some(t)`: they
    /// are lost at time `t` (s), a failure transient.
    pub failure_at_s: Option<f64>,
}

/// A time-domain station-keeping simulation that [`DynamicAnalysis`] can
/// search over. It must be deterministic in its [`TrialSpec`] (same spec,
/// same excursion), so that sharded and parallel searches agree.
pub trait Trial: Sync {
    /// The simulation's own error type.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Run the closed loop for `spec` and report its excursion.
    fn run(&self, spec: &TrialSpec<'_>) -> Result<Excursion, Self::Error>;
}

/// Why a time-domain search stopped.
#[derive(Debug, thiserror::Error)]
pub enum DynamicError<E: std::error::Error + 'static> {
    /// The search's own inputs were refused.
    #[error(transparent)]
    Capability(#[from] CapabilityError),
    /// A run failed.
    #[error("time-domain run from {direction_deg}° at {wind_mps} m/s wind: {source}")]
    Trial {
        /// Direction of the failed run (°).
        direction_deg: f64,
        /// Wind speed of the failed run (m/s).
        wind_mps: f64,
        /// The trial's error.
        #[source]
        source: E,
    },
}

/// A Level 3 search: an environment curve, acceptance criteria, the seeds
/// every level is run with, and the bisection tolerance on the wind speed.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicAnalysis {
    curve: EnvironmentCurve,
    criteria: Criteria,
    seeds: Vec<u64>,
    wind_tolerance: f64,
    failure_at_s: Option<f64>,
}

/// One direction's time-domain limit, with the excursion of the last run
/// held and the first one beyond.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DynamicLimit {
    /// The limit in the quasi-static result's form (`limiting`: the
    /// thrusters saturated in the first run not held).
    pub limit: DirectionLimit,
    /// The worst excursion over seeds at the limit (`None` when not even
    /// the calm end of the curve is held).
    pub held: Option<Excursion>,
    /// The worst excursion over seeds just beyond the limit (`None` when the
    /// whole curve is held).
    pub beyond: Option<Excursion>,
}

impl DynamicAnalysis {
    /// A search along `curve` to `wind_tolerance` (m/s), every level run once
    /// per seed. Refuses invalid criteria, an empty seed list and a tolerance
    /// that is not finite and positive.
    pub fn new(
        curve: EnvironmentCurve,
        criteria: Criteria,
        seeds: &[u64],
        wind_tolerance: f64,
    ) -> Result<Self, CapabilityError> {
        criteria.validate()?;
        if seeds.is_empty() {
            return Err(InvalidInput::new("seeds", Entry::Whole, 0.0, keel_math::Reason::Empty).into());
        }
        InvalidInput::check_positive("wind_tolerance", Entry::Whole, wind_tolerance)?;
        Ok(Self { curve, criteria, seeds: seeds.to_vec(), wind_tolerance, failure_at_s: None })
    }

    /// Lose each case's thrusters at time `t` (s) instead of from the start.
    pub fn with_failure_at(mut self, t: f64) -> Result<Self, CapabilityError> {
        InvalidInput::check_non_negative("failure_at_s", Entry::Whole, t)?;
        self.failure_at_s = Some(t);
        Ok(self)
    }

    /// The acceptance criteria.
    pub fn criteria(&self) -> &Criteria {
        &self.criteria
    }

    /// The environment curve.
    pub fn curve(&self) -> &EnvironmentCurve {
        &self.curve
    }

    /// How many runs one direction costs at most: the top of the curve, the
    /// calm end, and `⌈log₂(V_max / tol)⌉` bisection levels, each once per
    /// seed. A progress bar's total.
    pub fn runs_per_direction(&self) -> usize {
        let levels = (self.curve.max_wind() / self.wind_tolerance).log2().ceil().max(0.0) as usize + 2;
        levels * self.seeds.len()
    }

    /// Worst excursion over the seeds at one level, or `None` if some seed's
    /// run is not accepted (then the worst of those not accepted).
    fn level<T: Trial>(
        &self,
        trial: &T,
        case: &FailureCase,
        direction_deg: f64,
        wind: f64,
        done: &dyn Fn(),
    ) -> Result<(bool, Excursion), DynamicError<T::Error>> {
        let level = self.curve.at(wind);
        let mut worst: Option<Excursion> = None;
        let mut held = true;
        for &seed in &self.seeds {
            let spec = TrialSpec { case, direction_deg, level, seed, failure_at_s: self.failure_at_s };
            let e = trial.run(&spec).map_err(|source| DynamicError::Trial { direction_deg, wind_mps: wind, source })?;
            done();
            let ok = self.criteria.accepts(&e);
            let worse = match &worst {
                None => true,
                Some(w) => (!ok && held) || (ok == held && severity(&e) > severity(w)),
            };
            if worse {
                worst = Some(e);
            }
            held &= ok;
        }
        // `seeds` is non-empty (checked by `new`), so `worst` is set.
        let worst = worst.unwrap_or(Excursion {
            max_radius_m: 0.0,
            max_heading_deg: 0.0,
            saturated: Vec::new(),
            diverged: false,
        });
        Ok((held, worst))
    }

    /// The time-domain limit from `direction_deg` (°, from the bow, clockwise)
    /// for `case`, by bisection on the wind speed along the curve. `done` is
    /// called after every run (for a progress bar).
    pub fn limit<T: Trial>(
        &self,
        trial: &T,
        case: &FailureCase,
        direction_deg: f64,
        done: &dyn Fn(),
    ) -> Result<DynamicLimit, DynamicError<T::Error>> {
        InvalidInput::check_finite("direction_deg", Entry::Whole, direction_deg).map_err(CapabilityError::from)?;
        let top = self.curve.max_wind();
        let (held_top, at_top) = self.level(trial, case, direction_deg, top, done)?;
        if held_top {
            let limit = DirectionLimit {
                direction_deg,
                wind_mps: top,
                beaufort: self.curve.beaufort(top),
                limiting: Vec::new(),
                held_to_end: true,
            };
            return Ok(DynamicLimit { limit, held: Some(at_top), beyond: None });
        }
        let (held_calm, at_calm) = self.level(trial, case, direction_deg, 0.0, done)?;
        if !held_calm {
            let limit = DirectionLimit {
                direction_deg,
                wind_mps: 0.0,
                beaufort: 0,
                limiting: at_calm.saturated.clone(),
                held_to_end: false,
            };
            return Ok(DynamicLimit { limit, held: None, beyond: Some(at_calm) });
        }
        let (mut lo, mut hi) = (0.0, top);
        let (mut held, mut beyond) = (at_calm, at_top);
        while hi - lo > self.wind_tolerance {
            let mid = 0.5 * (lo + hi);
            let (ok, e) = self.level(trial, case, direction_deg, mid, done)?;
            if ok {
                lo = mid;
                held = e;
            } else {
                hi = mid;
                beyond = e;
            }
        }
        let limit = DirectionLimit {
            direction_deg,
            wind_mps: lo,
            beaufort: self.curve.beaufort(lo),
            limiting: beyond.saturated.clone(),
            held_to_end: false,
        };
        Ok(DynamicLimit { limit, held: Some(held), beyond: Some(beyond) })
    }

    /// The limits of `case` in every direction of `directions_deg`, the
    /// directions run in parallel (rayon, one direction per task). `progress`
    /// is called with the number of runs finished so far after each run; the
    /// total is at most `directions_deg.len() · runs_per_direction()`.
    pub fn rose<T: Trial>(
        &self,
        trial: &T,
        case: &FailureCase,
        directions_deg: &[f64],
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<(CaseResult, Vec<DynamicLimit>), DynamicError<T::Error>> {
        let count = AtomicUsize::new(0);
        let done = || progress(count.fetch_add(1, Ordering::Relaxed) + 1);
        let limits: Vec<DynamicLimit> =
            directions_deg.par_iter().map(|&d| self.limit(trial, case, d, &done)).collect::<Result<_, _>>()?;
        let result =
            CaseResult { case: case.name().to_string(), directions: limits.iter().map(|l| l.limit.clone()).collect() };
        Ok((result, limits))
    }
}

/// Orders excursions by how far they go, relative to nothing in particular:
/// radius in metres plus heading in degrees, a diverged run beyond all.
fn severity(e: &Excursion) -> f64 {
    if e.diverged { f64::INFINITY } else { e.max_radius_m + e.max_heading_deg }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trial whose excursion grows as the square of the wind speed, with a
    /// per-seed scatter, so the limit is known in closed form.
    struct Quadratic {
        /// Radius (m) per (m/s)².
        k: f64,
    }

    #[derive(Debug, thiserror::Error)]
    #[error("never")]
    struct Never;

    impl Trial for Quadratic {
        type Error = Never;
        fn run(&self, spec: &TrialSpec<'_>) -> Result<Excursion, Never> {
            let scatter = 1.0 + 0.01 * (spec.seed % 3) as f64;
            let w = spec.level.wind;
            Ok(Excursion {
                max_radius_m: self.k * w * w * scatter,
                max_heading_deg: 0.0,
                saturated: vec![2],
                diverged: false,
            })
        }
    }

    fn analysis(seeds: &[u64]) -> DynamicAnalysis {
        DynamicAnalysis::new(EnvironmentCurve::st0111_level1(), Criteria::default(), seeds, 0.05).unwrap()
    }

    #[test]
    fn bisection_finds_the_closed_form_limit_of_the_worst_seed() {
        // Radius 5 m at k·V²·1.02 = 5 with k = 0.02: V = √(5 / 0.0204).
        let a = analysis(&[0, 1, 2]);
        let l = a.limit(&Quadratic { k: 0.02 }, &FailureCase::intact(), 30.0, &|| {}).unwrap();
        let exact = (5.0_f64 / (0.02 * 1.02)).sqrt();
        assert!(l.limit.wind_mps <= exact && exact - l.limit.wind_mps <= 0.05, "{} vs {exact}", l.limit.wind_mps);
        assert_eq!(l.limit.limiting, vec![2]);
        assert!(a.criteria().accepts(l.held.as_ref().unwrap()));
        assert!(!a.criteria().accepts(l.beyond.as_ref().unwrap()));
        // Control: with one lenient seed only, the limit is higher.
        let lenient = analysis(&[0]).limit(&Quadratic { k: 0.02 }, &FailureCase::intact(), 30.0, &|| {}).unwrap();
        assert!(lenient.limit.wind_mps > l.limit.wind_mps + 0.05);
    }

    #[test]
    fn a_weak_environment_is_held_to_the_end_and_progress_counts_every_run() {
        let a = analysis(&[7]);
        let count = AtomicUsize::new(0);
        let (rose, _) = a
            .rose(&Quadratic { k: 1e-4 }, &FailureCase::intact(), &[0.0, 90.0], &|n| {
                count.fetch_max(n, Ordering::Relaxed);
            })
            .unwrap();
        assert!(rose.directions.iter().all(|d| d.held_to_end && d.wind_mps == 32.6));
        assert_eq!(count.load(Ordering::Relaxed), 2);
        let (_, limits) = a.rose(&Quadratic { k: 0.02 }, &FailureCase::intact(), &[0.0], &|_| {}).unwrap();
        assert!(limits[0].limit.wind_mps < 32.6);
        assert!(a.runs_per_direction() >= 2 + (32.6_f64 / 0.05).log2().ceil() as usize);
    }

    #[test]
    fn bad_inputs_are_refused_by_name() {
        let c = EnvironmentCurve::st0111_level1();
        let bad = Criteria { radius_m: 0.0, ..Criteria::default() };
        let e = DynamicAnalysis::new(c.clone(), bad, &[1], 0.5).unwrap_err();
        assert_eq!(e.invalid().map(|i| i.input), Some("radius_m"));
        let e = DynamicAnalysis::new(c.clone(), Criteria::default(), &[], 0.5).unwrap_err();
        assert_eq!(e.invalid().map(|i| i.input), Some("seeds"));
        let e = DynamicAnalysis::new(c, Criteria::default(), &[1], f64::NAN).unwrap_err();
        assert_eq!(e.invalid().map(|i| i.input), Some("wind_tolerance"));
    }
}
