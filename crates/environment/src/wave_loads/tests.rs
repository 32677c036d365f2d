#![allow(clippy::needless_range_loop, reason = "DOF loops index several tables by the same DOF")]
use super::*;
use approx::assert_relative_eq;
use keel_models::wamit::semisub;
use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::f64::consts::{PI, TAU};

const RHO_G: f64 = 1025.0 * 9.81;

fn vessel() -> WamitVessel {
    semisub().unwrap()
}

fn regular(omega: f64, amplitude: f64, phase: f64, direction: f64) -> WaveComponents {
    WaveComponents { omega: vec![omega], amplitude: vec![amplitude], phase: vec![phase], direction: vec![direction] }
}

/// `n` components at ω_k = k Δω (so every difference frequency is a multiple
/// of Δω and the field repeats after 2π/Δω), a Pierson–Moskowitz-like shape
/// and seeded random phases and directions within ±`spread` of `mean_dir`.
fn commensurate(n: usize, d_omega: f64, mean_dir: f64, spread: f64, seed: u64) -> WaveComponents {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut w = WaveComponents::default();
    for k in 0..n {
        let omega = 0.3 + d_omega * (k as f64 + 1.0);
        let s = (5.0 / omega.powi(5)) * (-1.25 * (0.6 / omega).powi(4)).exp();
        w.omega.push(omega);
        w.amplitude.push((2.0 * s * d_omega).sqrt());
        w.phase.push(rng.random_range(0.0..TAU));
        w.direction.push(mean_dir + rng.random_range(-spread..=spread));
    }
    w
}

#[test]
fn one_regular_wave_is_x_times_a_cos() {
    // Head seas, 10 s, a = 1.5 m, φ = 0.4 rad: F_i(t) = |X_i| a cos(ωt + φ + ∠X_i), with X
    // from the file row "10.0 180.0 I Mod Pha Re Im" (BETA = 180° is Keel's 0°) in Keel's
    // signs: surge +, heave −, pitch −. An independent computation of the whole chain.
    let omega = TAU / 10.0;
    let (a, phi) = (1.5, 0.4);
    let mut loads = WaveLoads::new(&vessel(), &regular(omega, a, phi, 0.0), 0.1).unwrap();
    let x = [
        (0, 1.0 * Complex64::new(-5.097717e1, -4.915376e2)),
        (2, -1.0 * Complex64::new(-5.266772e2, 3.776315e2)),
        (4, -1.0 * Complex64::new(2.990964e3, 3.251731e4)),
    ];
    for step in 0..500 {
        let t = f64::from(step) * 0.1;
        let load = loads.step();
        for (i, xi) in x {
            let xi = xi * RHO_G;
            let expected = xi.norm() * a * (omega * t + phi + xi.arg()).cos();
            assert!((load.first_order[i] - expected).abs() < 1e-9 * xi.norm() * a, "dof {i} at {t}");
        }
        // No sway, roll or yaw in head seas.
        for i in [1, 3, 5] {
            assert!(load.first_order[i].abs() < 1e-9 * load.first_order.amax());
        }
        // A regular wave's slowly varying drift is its mean: a² D, D from ".9" row
        // "10.0 180 180 1 ... Re -1.716895E+01" (ρ g L per m²).
        assert_relative_eq!(load.slow_drift[0], a * a * -1.716895e1 * RHO_G, max_relative = 1e-9);
        assert_relative_eq!(load.mean_drift[0], a * a * -1.716895e1 * RHO_G, max_relative = 1e-12);
    }
}

type Complex64 = nalgebra::Complex<f64>;

#[test]
fn newman_slow_drift_averages_to_the_mean_drift() {
    // Commensurate frequencies: over one repeat period T = 2π/Δω sampled at N
    // points, every difference-frequency term sums to zero exactly, so the time
    // average of τ_sv equals Σ a² D to rounding (tolerance 1e-9 of |τ̄|).
    let d_omega = 0.01;
    let waves = commensurate(60, d_omega, 0.4, 0.5, 7);
    let period = TAU / d_omega;
    let steps = 6284usize;
    let dt = period / steps as f64;
    let mut loads = WaveLoads::new(&vessel(), &waves, dt).unwrap();
    loads.set_pose(3.0, -2.0, 0.1).unwrap();
    let mean = loads.mean_drift();
    let mut avg = Vector6::zeros();
    let mut partial = Vector6::zeros();
    for s in 0..steps {
        let l = loads.step();
        avg += l.slow_drift / steps as f64;
        if s < steps * 37 / 100 {
            partial += l.slow_drift / (steps * 37 / 100) as f64;
        }
    }
    for i in [0, 1, 5] {
        assert!((avg[i] - mean[i]).abs() < 1e-9 * mean.norm(), "dof {i}: {} vs {}", avg[i], mean[i]);
    }
    // Control: over 37 % of the period the average has not converged: the test can fail.
    assert!((partial - mean).norm() > 1e-3 * mean.norm());
    // And the slowly varying part really varies (it is not the mean alone).
    let spread = (0..200).map(|_| loads.step().slow_drift[0]).fold(f64::NEG_INFINITY, f64::max) - mean[0];
    assert!(spread.abs() > 0.1 * mean[0].abs());
}

#[test]
fn stepping_matches_direct_evaluation_after_an_hour() {
    let waves = commensurate(200, 0.0071, 1.0, 0.8, 3);
    let mut loads = WaveLoads::new(&vessel(), &waves, 0.1).unwrap();
    loads.set_pose(-5.0, 8.0, 0.3).unwrap();
    for _ in 0..36_000 {
        loads.step();
    }
    let t = loads.time();
    let direct = loads.evaluate(t).unwrap();
    let stepped = loads.step();
    for i in 0..6 {
        let scale_f = direct.first_order.amax();
        assert!((stepped.first_order[i] - direct.first_order[i]).abs() < 1e-8 * scale_f, "first order {i}");
        let scale_s = direct.slow_drift.amax().max(direct.mean_drift.amax());
        assert!((stepped.slow_drift[i] - direct.slow_drift[i]).abs() < 1e-8 * scale_s, "slow {i}");
    }
}

/// Sign flips of surge … yaw under the port–starboard mirror.
const MIRROR: [f64; 6] = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0];

#[test]
fn mirrored_seas_give_mirrored_loads() {
    // Waves from ψ + β and ψ − β on a port–starboard symmetric body: every load
    // component equals its mirror image with sway, roll and yaw negated.
    let base = commensurate(40, 0.02, 0.0, 0.0, 11);
    let mut plus = base.clone();
    let mut minus = base.clone();
    let mut rng = StdRng::seed_from_u64(5);
    for k in 0..base.len() {
        let b = rng.random_range(0.05..3.0);
        plus.direction[k] = 0.7 + b;
        minus.direction[k] = 0.7 - b;
    }
    let v = vessel();
    let mut lp = WaveLoads::new(&v, &plus, 0.1).unwrap();
    let mut lm = WaveLoads::new(&v, &minus, 0.1).unwrap();
    lp.set_pose(0.0, 0.0, 0.7).unwrap();
    lm.set_pose(0.0, 0.0, 0.7).unwrap();
    for _ in 0..300 {
        let (p, m) = (lp.step(), lm.step());
        for i in 0..6 {
            let sf = p.first_order.amax();
            assert!((m.first_order[i] - MIRROR[i] * p.first_order[i]).abs() < 1e-9 * sf, "first order {i}");
            let ss = p.slow_drift.amax();
            assert!((m.slow_drift[i] - MIRROR[i] * p.slow_drift[i]).abs() < 1e-9 * ss, "slow {i}");
        }
    }
    // Control: without the sign flips sway would disagree.
    let p = lp.step();
    let m = lm.step();
    assert!((m.first_order[1] - p.first_order[1]).abs() > 1e-3 * p.first_order.amax());
}

#[test]
fn motions_of_a_regular_wave_follow_the_rao() {
    // Beam seas from starboard at 12 s: heave motion = |ξ₃| a cos(ωt + φ + ∠ξ₃).
    let v = vessel();
    let omega = TAU / 12.0;
    let mut loads = WaveLoads::new(&v, &regular(omega, 2.0, -1.0, PI / 2.0), 0.1).unwrap();
    let xi = v.motion.as_ref().unwrap().interpolate(omega, PI / 2.0).unwrap()[2];
    for s in 0..100 {
        let t = f64::from(s) * 0.1;
        let m = loads.motions().unwrap();
        let expected = xi.norm() * 2.0 * (omega * t - 1.0 + xi.arg()).cos();
        assert!((m[2] - expected).abs() < 1e-9 * xi.norm() * 2.0);
        loads.step();
    }
}

#[test]
fn bad_input_is_refused_and_leaves_the_loads_unchanged() {
    let v = vessel();
    let mut w = regular(0.5, 1.0, 0.0, 0.0);
    w.amplitude[0] = f64::NAN;
    match WaveLoads::new(&v, &w, 0.1).unwrap_err() {
        EnvironmentError::Invalid(e) => {
            assert_eq!((e.input, e.entry), ("amplitude", Entry::Index(1)));
        }
        #[allow(unreachable_patterns)]
        other => panic!("{other:?}"),
    }
    let mut w = regular(0.5, 1.0, 0.0, 0.0);
    w.phase.push(0.0);
    assert!(WaveLoads::new(&v, &w, 0.1).is_err());
    assert!(WaveLoads::new(&v, &regular(-0.5, 1.0, 0.0, 0.0), 0.1).is_err());
    assert!(WaveLoads::new(&v, &regular(0.5, 1.0, 0.0, 0.0), 0.0).is_err());
    let mut no_drift = v.clone();
    no_drift.drift = None;
    assert!(WaveLoads::new(&no_drift, &regular(0.5, 1.0, 0.0, 0.0), 0.1).is_err());
    let mut loads = WaveLoads::new(&v, &regular(0.5, 1.0, 0.0, 0.3), 0.1).unwrap();
    let before = loads.evaluate(1.0).unwrap();
    assert!(loads.set_pose(0.0, f64::NAN, 0.0).is_err());
    assert!(loads.evaluate(f64::INFINITY).is_err());
    assert_eq!(loads.evaluate(1.0).unwrap(), before);
    assert_eq!(loads.pose(), [0.0; 3]);
    // A calm sea is no load.
    let mut calm = WaveLoads::new(&v, &WaveComponents::default(), 0.1).unwrap();
    assert_eq!(calm.step().total(), Vector6::zeros());
}

/// Channel scales of [`HorizontalWaves`]: `Σ |ξ_i| a` per motion DOF,
/// `(Σ |D_i| a)(Σ a)` per drift DOF, and `Σ a` for the elevation, at the pose:
/// the sizes the stepped sums are compared relative to (a sum can cross zero).
fn horizontal_scales(loads: &WaveLoads) -> ([f64; 3], [f64; 3], f64) {
    let n = loads.omega.len();
    let (mut m, mut d, mut a) = ([0.0; 3], [0.0; 3], 0.0);
    for k in 0..n {
        let ak = loads.amplitude[k];
        a += ak;
        for (j, i) in [0, 1, 5].into_iter().enumerate() {
            m[j] += loads.m_re[i * n + k].hypot(loads.m_im[i * n + k]) * ak;
            d[j] += loads.d[i * n + k].abs() * ak;
        }
    }
    (m, d.map(|x| x * a), a)
}

/// The deep-water elevation at `(north, east)` with the vessel's `g` (which
/// the phases of [`WaveLoads`] use), summed directly.
fn elevation_at(loads: &WaveLoads, w: &WaveComponents, north: f64, east: f64, t: f64) -> f64 {
    (0..w.len())
        .map(|k| {
            let kappa = w.omega[k] * w.omega[k] / loads.g;
            let (sb, cb) = w.direction[k].sin_cos();
            w.amplitude[k] * (w.omega[k] * t + kappa * (north * cb + east * sb) + w.phase[k]).cos()
        })
        .sum()
}

/// Largest relative difference of two horizontal samples against the scales.
fn horizontal_error(a: &HorizontalWaveSample, b: &HorizontalWaveSample, s: &([f64; 3], [f64; 3], f64)) -> f64 {
    let (ma, mb) = (a.motion.unwrap(), b.motion.unwrap());
    let mut e = (a.elevation - b.elevation).abs() / s.2;
    for j in 0..3 {
        e = e.max((ma[j] - mb[j]).abs() / s.0[j]);
        e = e.max((a.slow_drift[j] - b.slow_drift[j]).abs() / s.1[j]);
    }
    e
}

/// A 200-component JONSWAP-like field at 10 Hz: after 10⁵ steps (10⁴ s, ω t up
/// to 2e4 rad) the stepped motions, Newman drift and elevation agree with the
/// direct evaluation to 1e-9 of each channel's scale (measured: about 1e-12,
/// the direct evaluation's own rounding of ω t). At every checked step of the
/// first ten minutes they also equal the 6-DOF [`WaveLoads`] stepper's surge,
/// sway and yaw (its drift and motions, a different recursion) to 1e-11.
#[test]
fn horizontal_waves_match_direct_evaluation_after_1e5_steps() {
    let waves = commensurate(200, 0.0071, 1.0, 0.8, 3);
    let v = vessel();
    let mut sea = HorizontalWaves::new(&v, &waves, 0.1).unwrap();
    sea.set_pose(-5.0, 8.0, 0.3).unwrap();
    let mut six = WaveLoads::new(&v, &waves, 0.1).unwrap();
    six.set_pose(-5.0, 8.0, 0.3).unwrap();
    let scales = horizontal_scales(&sea.loads);
    let mut worst = 0.0_f64;
    for k in 0..100_000u32 {
        if k % 9973 == 0 {
            let direct = sea.evaluate(sea.time()).unwrap();
            let s = sea.next_sample();
            worst = worst.max(horizontal_error(&s, &direct, &scales));
        } else {
            sea.next_sample();
        }
        if k < 6000 {
            let m = six.motions().unwrap();
            let l = six.step();
            if k % 97 == 0 {
                let d = sea.evaluate(f64::from(k) * 0.1).unwrap();
                let from_six = HorizontalWaveSample {
                    motion: Some(Vector3::new(m[0], m[1], m[5])),
                    slow_drift: Vector3::new(l.slow_drift[0], l.slow_drift[1], l.slow_drift[5]),
                    mean_drift: d.mean_drift,
                    elevation: d.elevation,
                };
                assert!(horizontal_error(&from_six, &d, &scales) < 1e-11, "6-DOF stepper at step {k}");
            }
        }
    }
    let t = sea.time();
    assert!((t - 1e4).abs() < 1e-9);
    let direct = sea.evaluate(t).unwrap();
    let s = sea.next_sample();
    worst = worst.max(horizontal_error(&s, &direct, &scales));
    println!("largest relative difference stepped vs direct over 1e5 steps: {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
    // The elevation is the one at the pose's position.
    let z = elevation_at(&sea.loads, &waves, -5.0, 8.0, t + 0.1);
    assert!((sea.next_sample().elevation - z).abs() < 1e-9 * scales.2);
}

/// Moving the vessel shifts every phase by `κ_k (N cos β_k + E sin β_k)` at
/// the current time, and turning it changes the coefficients: after both,
/// the stepped samples still equal the direct ones, and the elevation is the
/// deep-water one at the new position. Control: the mean drift really changes
/// with the heading, so the recomputation matters.
#[test]
fn horizontal_waves_follow_a_new_pose() {
    let waves = commensurate(120, 0.011, 0.6, 0.5, 9);
    let v = vessel();
    let mut sea = HorizontalWaves::new(&v, &waves, 0.1).unwrap();
    let scales = horizontal_scales(&sea.loads);
    for _ in 0..1234 {
        sea.next_sample();
    }
    let before = sea.next_sample().mean_drift;
    sea.set_pose(40.0, -25.0, 1.1).unwrap();
    assert_eq!(sea.pose(), [40.0, -25.0, 1.1]);
    for _ in 0..500 {
        let t = sea.time();
        let d = sea.evaluate(t).unwrap();
        let s = sea.next_sample();
        assert!(horizontal_error(&s, &d, &scales) < 1e-11, "at {t}");
        assert!((s.elevation - elevation_at(&sea.loads, &waves, 40.0, -25.0, t)).abs() < 1e-10 * scales.2);
    }
    let after = sea.next_sample().mean_drift;
    assert!((after - before).norm() > 0.05 * before.norm(), "control: {before} vs {after}");
    // Bad poses are refused and leave the waves unchanged.
    let at = sea.time();
    assert!(sea.set_pose(f64::NAN, 0.0, 0.0).is_err());
    assert_eq!(sea.pose(), [40.0, -25.0, 1.1]);
    assert_eq!(sea.time(), at);
    assert!(sea.evaluate(f64::NAN).is_err());
}

/// A change of the step size rebuilds the rotations: the samples after it
/// are those of the new grid.
#[test]
fn horizontal_waves_take_a_new_step_size() {
    let waves = commensurate(50, 0.02, 0.2, 0.3, 4);
    let mut sea = HorizontalWaves::new(&vessel(), &waves, 0.1).unwrap();
    let scales = horizontal_scales(&sea.loads);
    for _ in 0..100 {
        sea.next_sample();
    }
    sea.set_step(0.25).unwrap();
    assert!(sea.set_step(-1.0).is_err());
    for k in 0..400 {
        let t = 10.0 + 0.25 * f64::from(k);
        assert!((sea.time() - t).abs() < 1e-12);
        let d = sea.evaluate(t).unwrap();
        assert!(horizontal_error(&sea.next_sample(), &d, &scales) < 1e-11);
    }
}
