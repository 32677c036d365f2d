//! A bank of rotating phasors `w_k(t) = a_k e^{i(ω_k t + φ_k)}` on a fixed
//! time grid `t = t₀ + n h`: the shared state of every sum of regular
//! components (wave motions and drift, elevation, wind gusts) that a
//! simulation evaluates once per sample.
//!
//! # Why, and the recursion
//!
//! Evaluating `Σ_k c_k cos(ω_k t + φ_k)` directly costs one cosine per
//! component per sample. On a fixed grid each phasor advances by a constant
//! rotation, `w_k(t + h) = w_k(t) r_k` with `r_k = e^{iω_k h}` — four
//! multiplications and two additions — and every output channel is a real
//! dot product of per-component coefficients with `(Re w_k, Im w_k)`, so one
//! pass over the components serves all channels (the owners of a bank,
//! [`crate::wave_loads::HorizontalWaves`] and [`crate::wind::GustStepper`],
//! fuse that pass with the rotation).
//!
//! # Drift, and the exact re-seeding that bounds it
//!
//! The rounded rotation has `|r_k| = 1 + δ_k` and an angle `ω_k h + ε_k`
//! with `|δ_k|, |ε_k|` of the order of the unit roundoff `u = 2⁻⁵³`, and each
//! product rounds again, so the modulus and phase of `w_k` drift linearly in
//! the number of steps, by about `n · 2u` relative after `n` steps.
//! Every [`Phasors::RESYNC`] steps the phasors are re-seeded from `sin`/`cos`
//! of the exact phase, which bounds the drift by about
//! `RESYNC · 2u ≈ 2.3e-13` relative to `a_k` for any record length. The phase
//! `φ_k + ω_k (t₀ + n h)` is formed in double-double arithmetic (error-free
//! products by `mul_add`) and reduced by 2π carried in three parts, so the
//! seed is accurate to a few units of 1e-16 even when `ω_k t` is 10⁴–10⁶ rad
//! (a plain `ω_k * t` would round the phase by `ulp(ω_k t)`, 2e-12 rad at
//! 10⁴ rad). The tests check both the bound and, as the control, that without
//! re-seeding the error grows with the number of steps.
//!
//! # Layout
//!
//! The phasors are stored in chunks of [`LANES`] components (padded with
//! zero-amplitude components of zero frequency, which stay exactly zero), so
//! the fused loops run without a tail and without bounds checks; their
//! per-lane accumulators make the summation order explicit, so the result is
//! bit-identical whether the compiler packs the lanes into SSE2 or AVX2
//! registers (pulp's runtime dispatch) or not.

use crate::EnvironmentError;
use core::f64::consts::TAU;
use keel_math::{Entry, InvalidInput, Reason};

/// Components per chunk of a bank: four `f64` lanes, one AVX2 register.
pub const LANES: usize = 4;

/// Four components of a bank: current phasors `w` and their per-step
/// rotations `r = e^{iω h}`, as separate real and imaginary lanes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct PhasorLanes {
    /// `Re w_k`.
    pub re: [f64; LANES],
    /// `Im w_k`.
    pub im: [f64; LANES],
    /// `cos ω_k h`.
    pub rot_re: [f64; LANES],
    /// `sin ω_k h`.
    pub rot_im: [f64; LANES],
}

impl PhasorLanes {
    /// `w ← w r`, lane by lane.
    #[inline(always)]
    pub fn rotate(&mut self) {
        for l in 0..LANES {
            let (a, b) = (self.re[l], self.im[l]);
            self.re[l] = a * self.rot_re[l] - b * self.rot_im[l];
            self.im[l] = a * self.rot_im[l] + b * self.rot_re[l];
        }
    }
}

/// `Σ` of the lanes of `x` in a fixed order, `(x₀ + x₁) + (x₂ + x₃)`.
#[inline(always)]
pub(crate) fn reduce(x: &[f64; LANES]) -> f64 {
    (x[0] + x[1]) + (x[2] + x[3])
}

/// 2π in three parts: `TAU_A` keeps the leading 32 significant bits of
/// `TAU` (so `k · TAU_A` is exact for `|k| < 2²¹`), `TAU_B = TAU − TAU_A`
/// (21 bits, exact products), and `TAU_C = 2π − TAU` (the rounding of `TAU`).
const TAU_A: f64 = f64::from_bits(TAU.to_bits() & 0xFFFF_FFFF_FFE0_0000);
const TAU_B: f64 = TAU - TAU_A;
const TAU_C: f64 = 2.449_293_598_294_706_4e-16;

/// Largest multiple of 2π the three-part reduction handles exactly.
const REDUCE_MAX_TURNS: f64 = 2_097_152.0;

/// `(sin θ, cos θ)` of `θ = φ + ω (t₀ + n h)`, with `ω (t₀ + n h)` formed in
/// double-double arithmetic and reduced modulo 2π in three parts, so the
/// angle handed to `sin_cos` (in `[−π, π]`) is within about 5e-16 rad of the
/// exact one for `|ω t| < 2²¹ · 2π ≈ 1.3e7` rad; beyond
/// that, `sin_cos(φ + ω t)` with the rounded product.
pub(crate) fn exact_phasor(omega: f64, phase: f64, t0: f64, h: f64, n: u64) -> (f64, f64) {
    let nf = n as f64;
    // t = t0 + n h = t_hi + t_lo.
    let p = nf * h;
    let pe = nf.mul_add(h, -p);
    let s = t0 + p;
    let bp = s - t0;
    let se = (t0 - (s - bp)) + (p - bp);
    let (t_hi, t_lo) = (s, se + pe);
    // ω t = q + qe.
    let q = omega * t_hi;
    let qe = omega.mul_add(t_hi, -q) + omega * t_lo;
    // The nearest multiple of 2π to the whole angle, so |θ| ≤ π (+ rounding):
    // `q − k TAU_A` is exact (Sterbenz), adding φ rounds at ulp(π), and the
    // small parts follow.
    let k = ((q + phase) / TAU).round();
    let theta = if k.abs() < REDUCE_MAX_TURNS {
        (((q - k * TAU_A) + phase) - k * TAU_B) + (qe - k * TAU_C)
    } else {
        q + (qe + phase)
    };
    keel_math::trig::sin_cos(theta)
}

/// Phasors `w_k(t) = a_k e^{i(ω_k t + φ_k)}` at `t = t₀ + n h`, advanced one
/// step at a time by a fixed rotation and re-seeded exactly every
/// [`Phasors::RESYNC`] steps (module doc).
///
/// ```
/// use keel_environment::phasor::Phasors;
///
/// let mut p = Phasors::new(&[0.5, 1.2], &[1.0, 0.3], &[0.0, 2.0], 0.0, 0.1)?;
/// for _ in 0..10_000 {
///     p.advance();
/// }
/// // After 1000 s the recursion still agrees with cos/sin of the phase.
/// let (re, im) = p.get(1).unwrap_or_default();
/// let (er, ei) = p.exact(1).unwrap_or_default();
/// assert!((re - er).abs() < 1e-12 && (im - ei).abs() < 1e-12);
/// # Ok::<(), keel_environment::EnvironmentError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Phasors {
    omega: Vec<f64>,
    amplitude: Vec<f64>,
    phase: Vec<f64>,
    lanes: Vec<PhasorLanes>,
    t0: f64,
    h: f64,
    step: u64,
    resync: Option<u64>,
}

impl Phasors {
    /// Steps between exact re-seedings of the phasors (module doc: the drift
    /// is then below about `1024 · 2u ≈ 2.3e-13` relative to each amplitude).
    pub const RESYNC: u64 = 1024;

    /// A bank of components with frequencies `omega` (rad/s, finite, ≥ 0),
    /// amplitudes `amplitude` (finite, ≥ 0, any unit) and phases `phase`
    /// (rad, finite), starting at `t0` (s) with the step `h` (s).
    ///
    /// # Errors
    /// [`EnvironmentError::Invalid`] naming `amplitude` or `phase`
    /// ([`Reason::WrongLength`] against `omega`), an entry of `omega`,
    /// `amplitude` or `phase` (1-based), `t0` (not finite) or `h` (not finite
    /// and positive).
    pub fn new(omega: &[f64], amplitude: &[f64], phase: &[f64], t0: f64, h: f64) -> Result<Self, EnvironmentError> {
        let n = omega.len();
        for (name, len) in [("amplitude", amplitude.len()), ("phase", phase.len())] {
            if len != n {
                return Err(
                    InvalidInput::scalar(name, len as f64, Reason::WrongLength { expected: n, got: len }).into()
                );
            }
        }
        for k in 0..n {
            let e = Entry::from_zero_based(k);
            InvalidInput::check_non_negative("omega", e, omega[k])?;
            InvalidInput::check_non_negative("amplitude", e, amplitude[k])?;
            InvalidInput::check_finite("phase", e, phase[k])?;
        }
        InvalidInput::check_finite("t0", Entry::Whole, t0)?;
        InvalidInput::check_positive("h", Entry::Whole, h)?;
        let mut out = Self {
            omega: omega.to_vec(),
            amplitude: amplitude.to_vec(),
            phase: phase.to_vec(),
            lanes: vec![PhasorLanes::default(); n.div_ceil(LANES)],
            t0,
            h,
            step: 0,
            resync: Some(Self::RESYNC),
        };
        out.rotations();
        out.reseed();
        Ok(out)
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.omega.len()
    }

    /// Whether the bank has no components.
    pub fn is_empty(&self) -> bool {
        self.omega.is_empty()
    }

    /// The time `t₀ + n h` (s) the phasors hold now.
    pub fn time(&self) -> f64 {
        self.t0 + self.h * self.step as f64
    }

    /// The step `h` (s).
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// The steps between exact re-seedings (`None`: never, which lets the
    /// drift grow without bound; for tests of the drift only).
    pub fn resync_period(&self) -> Option<u64> {
        self.resync
    }

    /// Sets the steps between exact re-seedings (`None` or `Some(0)`: never).
    pub fn set_resync_period(&mut self, every: Option<u64>) {
        self.resync = every.filter(|&n| n > 0);
    }

    /// Changes the step to `h` (s) from the current time on: the grid
    /// restarts at `t₀ ← time()`, the rotations `e^{iω_k h}` are rebuilt and
    /// the phasors re-seeded, so the next values are those of the new grid.
    ///
    /// # Errors
    /// [`EnvironmentError::Invalid`] naming `h` if it is not finite and
    /// positive; the bank is then unchanged.
    pub fn set_step(&mut self, h: f64) -> Result<(), EnvironmentError> {
        InvalidInput::check_positive("h", Entry::Whole, h)?;
        self.t0 = self.time();
        self.step = 0;
        self.h = h;
        self.rotations();
        self.reseed();
        Ok(())
    }

    /// Replaces the phases `φ_k` (rad) and re-seeds the phasors at the
    /// current time (e.g. the vessel moved, which shifts each component's
    /// phase by `κ_k (N cos β_k + E sin β_k)`).
    ///
    /// # Errors
    /// [`EnvironmentError::Invalid`] naming `phase` (wrong length, or an entry
    /// not finite); the bank is then unchanged.
    pub fn set_phases(&mut self, phase: &[f64]) -> Result<(), EnvironmentError> {
        if phase.len() != self.len() {
            let got = phase.len();
            return Err(
                InvalidInput::scalar("phase", got as f64, Reason::WrongLength { expected: self.len(), got }).into()
            );
        }
        for (k, p) in phase.iter().enumerate() {
            InvalidInput::check_finite("phase", Entry::from_zero_based(k), *p)?;
        }
        self.phase.copy_from_slice(phase);
        self.reseed();
        Ok(())
    }

    /// The phasor `(Re w_k, Im w_k)` of component `k` (0-based) now, or
    /// `None` past the end.
    pub fn get(&self, k: usize) -> Option<(f64, f64)> {
        if k >= self.len() {
            return None;
        }
        let c = &self.lanes[k / LANES];
        Some((c.re[k % LANES], c.im[k % LANES]))
    }

    /// Component `k`'s phasor at the current time evaluated directly,
    /// `a_k (cos θ_k, sin θ_k)` with the exactly formed phase θ_k (module
    /// doc): what the recursion is re-seeded to. `None` past the end.
    pub fn exact(&self, k: usize) -> Option<(f64, f64)> {
        if k >= self.len() {
            return None;
        }
        let (s, c) = exact_phasor(self.omega[k], self.phase[k], self.t0, self.h, self.step);
        Some((self.amplitude[k] * c, self.amplitude[k] * s))
    }

    /// `Σ_k Re w_k = Σ_k a_k cos(ω_k t + φ_k)` now (lane order fixed).
    pub fn sum_re(&self) -> f64 {
        let mut acc = [0.0; LANES];
        for c in &self.lanes {
            for (a, r) in acc.iter_mut().zip(&c.re) {
                *a += r;
            }
        }
        reduce(&acc)
    }

    /// Advances every phasor by one step `h` (one complex multiply each;
    /// an exact re-seed when the re-sync period is due).
    pub fn advance(&mut self) {
        for c in &mut self.lanes {
            c.rotate();
        }
        self.stepped();
    }

    /// The chunks, for a fused sum-and-rotate pass by an owner that then
    /// calls [`Self::stepped`].
    #[inline(always)]
    pub(crate) fn lanes_mut(&mut self) -> &mut [PhasorLanes] {
        &mut self.lanes
    }

    /// The bookkeeping after the owner rotated every chunk once: the step
    /// count, and the exact re-seed when due.
    #[inline]
    pub(crate) fn stepped(&mut self) {
        self.step += 1;
        if let Some(n) = self.resync
            && self.step.is_multiple_of(n)
        {
            self.reseed();
        }
    }

    /// `r_k = e^{iω_k h}` (padding lanes: 1).
    fn rotations(&mut self) {
        for c in &mut self.lanes {
            c.rot_re = [1.0; LANES];
            c.rot_im = [0.0; LANES];
        }
        for (k, w) in self.omega.iter().enumerate() {
            let (s, c) = keel_math::trig::sin_cos(w * self.h);
            let lane = &mut self.lanes[k / LANES];
            lane.rot_re[k % LANES] = c;
            lane.rot_im[k % LANES] = s;
        }
    }

    /// `w_k ← a_k e^{iθ_k}` with the exact phase at the current time
    /// (padding lanes: 0).
    fn reseed(&mut self) {
        for k in 0..self.omega.len() {
            let (s, c) = exact_phasor(self.omega[k], self.phase[k], self.t0, self.h, self.step);
            let lane = &mut self.lanes[k / LANES];
            lane.re[k % LANES] = self.amplitude[k] * c;
            lane.im[k % LANES] = self.amplitude[k] * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reference phasor with an independently exact phase: `h` a power of
    /// two and `ω` a multiple of 2⁻¹⁰ with few bits, so `ω n h` is exact in
    /// f64, and `sin(ωt + φ)` by the angle sum with libm's `sin_cos`.
    fn reference(omega: f64, a: f64, phase: f64, t: f64) -> (f64, f64) {
        let (s, c) = (omega * t).sin_cos();
        let (sp, cp) = phase.sin_cos();
        (a * (c * cp - s * sp), a * (s * cp + c * sp))
    }

    fn bank() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = 37;
        let omega = (0..n).map(|k| f64::from(300 + 53 * k) / 1024.0).collect();
        let amp = (0..n).map(|k| 0.1 + 0.01 * f64::from(k)).collect();
        let phase = (0..n).map(|k| 0.7 * f64::from(k)).collect();
        (omega, amp, phase)
    }

    /// Largest `|w_k − w_k,ref| / a_k` over the components.
    fn worst(p: &Phasors, omega: &[f64], amp: &[f64], phase: &[f64]) -> f64 {
        let t = p.time();
        (0..p.len())
            .map(|k| {
                let (re, im) = p.get(k).unwrap();
                let (rr, ri) = reference(omega[k], amp[k], phase[k], t);
                (re - rr).hypot(im - ri) / amp[k]
            })
            .fold(0.0, f64::max)
    }

    /// After 10⁵ steps (h = 1/8 s, 12 500 s, ω t up to 1.2e4 rad) the
    /// re-seeded recursion stays within 1e-12 of each amplitude; control:
    /// without re-seeding the error grows with the steps, past 10× that at
    /// 10⁵ steps and larger at 10⁵ than at 10⁴.
    #[test]
    fn drift_is_bounded_by_reseeding_and_grows_without() {
        let (omega, amp, phase) = bank();
        let h = 0.125;
        let mut with = Phasors::new(&omega, &amp, &phase, 0.0, h).unwrap();
        let mut without = with.clone();
        without.set_resync_period(None);
        let (mut e_with, mut e_without_1e4) = (0.0_f64, 0.0);
        for n in 1..=100_000u32 {
            with.advance();
            without.advance();
            if n % 997 == 0 || n % 1024 == 1023 {
                e_with = e_with.max(worst(&with, &omega, &amp, &phase));
            }
            if n == 10_000 {
                e_without_1e4 = worst(&without, &omega, &amp, &phase);
            }
        }
        let e_without = worst(&without, &omega, &amp, &phase);
        println!("max error with re-seeding {e_with:.2e}; without: {e_without_1e4:.2e} at 1e4, {e_without:.2e} at 1e5");
        assert!(e_with < 1e-12, "re-seeded drift {e_with}");
        assert!(e_without > 10.0 * e_with, "control: no growth without re-seeding ({e_without})");
        assert!(e_without > 3.0 * e_without_1e4, "control: the drift does not grow ({e_without_1e4} → {e_without})");
    }

    /// The re-seed is exact: right after one, every phasor equals the
    /// reference to 1e-15 of its amplitude, even at ω t ≈ 1.2e4 rad where a
    /// plain `ω * t + φ` rounds the phase by up to 9e-13.
    #[test]
    fn reseed_uses_the_exact_phase() {
        let (omega, amp, phase) = bank();
        let mut p = Phasors::new(&omega, &amp, &phase, 0.0, 0.125).unwrap();
        for _ in 0..100 * Phasors::RESYNC {
            p.advance();
        }
        let e = worst(&p, &omega, &amp, &phase);
        println!("error right after a re-seed at ω t ≤ 2.8e4 rad: {e:.2e}");
        assert!(e < 1e-15, "{e}");
    }

    /// A new step size restarts the grid at the current time with the new
    /// rotations: 5000 more steps of 0.05 s agree with the reference at
    /// `t₁ + n · 0.05`. Control: the old rotations would put the phasors at
    /// the wrong time.
    #[test]
    fn a_new_step_size_rebuilds_the_rotations() {
        let (omega, amp, phase) = bank();
        let mut p = Phasors::new(&omega, &amp, &phase, 0.0, 0.125).unwrap();
        for _ in 0..3000 {
            p.advance();
        }
        let mut stale = p.clone();
        p.set_step(0.0625).unwrap();
        for _ in 0..5000 {
            p.advance();
            stale.advance();
        }
        assert_eq!(p.time(), 375.0 + 5000.0 * 0.0625);
        assert!(worst(&p, &omega, &amp, &phase) < 1e-12);
        let t = p.time();
        let off = (0..stale.len())
            .map(|k| {
                let (re, _) = stale.get(k).unwrap();
                (re - reference(omega[k], amp[k], phase[k], t).0).abs()
            })
            .fold(0.0, f64::max);
        assert!(off > 1e-2, "control: {off}");
        assert!(p.set_step(f64::NAN).is_err() && p.set_step(0.0).is_err());
        assert_eq!(p.step_size(), 0.0625);
    }

    /// Bad input is refused with the input named, and the padding lanes stay
    /// exactly zero.
    #[test]
    fn refuses_bad_input_and_pads_with_zeros() {
        let e = Phasors::new(&[1.0, 2.0], &[1.0], &[0.0, 0.0], 0.0, 0.1).unwrap_err();
        assert!(e.to_string().contains("amplitude"), "{e}");
        let e = Phasors::new(&[1.0, f64::NAN], &[1.0, 1.0], &[0.0, 0.0], 0.0, 0.1).unwrap_err();
        assert!(e.to_string().contains("omega"), "{e}");
        let e = Phasors::new(&[1.0], &[1.0], &[0.0], 0.0, -0.1).unwrap_err();
        assert!(e.to_string().contains('h'), "{e}");
        let mut p = Phasors::new(&[1.0], &[2.0], &[0.5], 0.0, 0.1).unwrap();
        assert!(p.set_phases(&[0.0, 1.0]).is_err());
        assert!(p.set_phases(&[f64::INFINITY]).is_err());
        for _ in 0..2500 {
            p.advance();
        }
        let c = p.lanes_mut()[0];
        assert_eq!(&c.re[1..], &[0.0; 3]);
        assert_eq!(&c.im[1..], &[0.0; 3]);
        assert!((p.sum_re() - 2.0 * (250.0f64 + 0.5).cos()).abs() < 1e-12);
        assert_eq!(p.get(1), None);
    }
}
