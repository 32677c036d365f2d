use crate::SimError;
use keel_math::Short;

/// A fixed-step runner: calls a step closure `steps` times at times
/// `t_k = k h` (s), `k = 0 … steps−1`, on a state it owns, and returns the
/// final state. The closure advances the state from `t_k` to `t_k + h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Runner {
    h: f64,
    steps: usize,
}

impl Runner {
    /// A runner with sample time `h` (s) covering `duration` (s); the number of
    /// steps is `round(duration / h)`.
    ///
    /// # Errors
    /// [`SimError::Timing`] unless `h > 0`, `duration ≥ 0`, both finite, and the
    /// step count fits in memory-sized integers.
    pub fn new(h: f64, duration: f64) -> Result<Self, SimError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SimError::Timing(format!("sample time h = {} s must be finite and positive", Short(h))));
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(SimError::Timing(format!("duration = {} s must be finite and non-negative", Short(duration))));
        }
        let n = (duration / h).round();
        if n > 1e12 {
            return Err(SimError::Timing(format!(
                "duration / h = {} / {} = {} steps is too many (at most 1e12)",
                Short(duration),
                Short(h),
                Short(n)
            )));
        }
        Ok(Self { h, steps: n as usize })
    }

    /// A runner with sample time `h` (s) and an explicit step count.
    ///
    /// # Errors
    /// [`SimError::Timing`] unless `h` is finite and positive.
    pub fn from_steps(h: f64, steps: usize) -> Result<Self, SimError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SimError::Timing(format!("sample time h = {} s must be finite and positive", Short(h))));
        }
        Ok(Self { h, steps })
    }

    /// The sample time (s).
    pub fn h(&self) -> f64 {
        self.h
    }

    /// The number of steps.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The simulated duration `steps · h` (s).
    pub fn duration(&self) -> f64 {
        self.steps as f64 * self.h
    }

    /// Runs `step(k, t_k, &mut state)` for every step and returns the final state.
    pub fn run<S>(&self, state: S, mut step: impl FnMut(usize, f64, &mut S)) -> S {
        let never = self.try_run(state, |k, t, s| -> Result<(), std::convert::Infallible> {
            step(k, t, s);
            Ok(())
        });
        match never {
            Ok(s) => s,
            Err(e) => match e {},
        }
    }

    /// Runs `step(k, t_k, &mut state)` for every step and returns the final
    /// state, or stops at the first step that fails and returns its error
    /// (later steps are not run).
    ///
    /// # Errors
    /// The first error a step returns.
    pub fn try_run<S, E>(
        &self,
        mut state: S,
        mut step: impl FnMut(usize, f64, &mut S) -> Result<(), E>,
    ) -> Result<S, E> {
        for k in 0..self.steps {
            step(k, k as f64 * self.h, &mut state)?;
        }
        Ok(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use keel_math::integrate::rk4_step;
    use nalgebra::Vector2;

    /// A damped oscillator ẍ + 2ζω ẋ + ω² x = 0 against its closed-form solution.
    #[test]
    fn runs_a_system_with_known_solution() {
        let (w, z) = (2.0_f64, 0.1_f64);
        let wd = w * (1.0 - z * z).sqrt();
        let runner = Runner::new(0.01, 5.0).unwrap();
        assert_eq!(runner.steps(), 500);
        let f = |_t: f64, x: &Vector2<f64>| Vector2::new(x[1], -2.0 * z * w * x[1] - w * w * x[0]);
        let x = runner.run(Vector2::new(1.0, 0.0), |_, t, x| *x = rk4_step(f, t, x, runner.h()));
        let t = runner.duration();
        let exact = (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
        assert!((x[0] - exact).abs() < 1e-8, "{} vs {exact}", x[0]);
    }

    /// Issue #21 minor item: numbers in timing messages are short.
    #[test]
    fn timing_messages_print_short_numbers() {
        let e = Runner::new(5e-300, 1e20).unwrap_err().to_string();
        assert!(e.ends_with("duration / h = 1.000e20 / 5.000e-300 = inf steps is too many (at most 1e12)"), "{e}");
        let e = Runner::new(1e-3, 1e300).unwrap_err().to_string();
        assert!(e.ends_with("duration / h = 1.000e300 / 0.001 = 1.000e303 steps is too many (at most 1e12)"), "{e}");
        let e = Runner::new(-5e-324, 1.0).unwrap_err().to_string();
        assert!(e.contains("h = -4.941e-324 s"), "{e}");
    }

    #[test]
    fn rejects_bad_timing() {
        assert!(Runner::new(0.0, 1.0).is_err());
        assert!(Runner::new(-0.1, 1.0).is_err());
        assert!(Runner::new(0.1, f64::NAN).is_err());
        assert!(Runner::new(0.1, -1.0).is_err());
        assert!(Runner::from_steps(f64::INFINITY, 3).is_err());
    }

    #[test]
    fn try_run_stops_at_the_first_error() {
        let r = Runner::from_steps(1.0, 10).unwrap();
        let mut calls = 0;
        let out = r.try_run(0_u32, |k, _, s| {
            calls += 1;
            *s += 1;
            if k == 3 { Err(k) } else { Ok(()) }
        });
        assert_eq!(out, Err(3));
        assert_eq!(calls, 4);
        // Control: without a failing step every step runs.
        assert_eq!(
            r.try_run(0_u32, |_, _, s| -> Result<(), ()> {
                *s += 1;
                Ok(())
            }),
            Ok(10)
        );
    }

    #[test]
    fn times_are_k_h() {
        let r = Runner::from_steps(0.25, 4).unwrap();
        let ts = r.run(Vec::new(), |k, t, v: &mut Vec<(usize, f64)>| v.push((k, t)));
        assert_eq!(ts, vec![(0, 0.0), (1, 0.25), (2, 0.5), (3, 0.75)]);
    }
}
