//! A primal-dual interior-point solver specialised to the constrained
//! allocation problem of [`crate::Constrained`], on fixed-size storage (no
//! heap). In the scaled units of that problem it solves
//!
//! ```text
//! min  ½ Σ_i p_i |f_i|² + Σ_j c_j (s⁺_j + s⁻_j)
//! s.t. Σ_i A_i f_i + s⁺ − s⁻ = b,   s⁺, s⁻ ≥ 0,   |f_i|² ≤ 1
//! ```
//!
//! with `f_i` the (1- or 2-component) force of thruster `i` per unit of its
//! `F_max`, `A_i` its 3 × 2 block of the scaled `T_e` (second column zero for
//! a fixed-direction thruster) and `c_j` the slack penalty.
//!
//! The thrust limit is the smooth convex constraint `|f_i|² + u_i = 1`,
//! `u_i ≥ 0`, with its own slack `u_i` (a tiny distance to the limit is
//! carried exactly rather than as `1 − |f|²`) and multiplier `λ_i ≥ 0`. The
//! slack duals are `z⁺ = c + ν`, `z⁻ = c − ν` (ν: multiplier of the
//! equality). Each Newton step eliminates `u`, `λ`, `s±` and the
//! block-diagonal force Hessian (inverted in closed form per thruster),
//! leaving one 3 × 3 SPD system in `Δν` (Cholesky). Mehrotra
//! predictor–corrector: the affine and the centred step share that
//! factorization. The iterate may overshoot a limit by the limit residual
//! `|f|² + u − 1` (at most 1e-9 on return), which the caller projects away.

use crate::MAX_THRUSTERS;
use keel_math::validate::all_finite;
use nalgebra::{Cholesky, Const, Matrix2, Matrix3, Matrix3x2, Vector2, Vector3};

/// Iteration cap; most demands converge in 8–15.
const MAX_ITER: u32 = 50;
/// Fraction of the step to the boundary of the positive orthant.
const STEP_FRACTION: f64 = 0.99;
/// Stop when the average complementarity is below this fraction of the
/// starting one...
const TOL_MU: f64 = 1e-13;
/// ...the equality residual (relative to `1 + |b|∞`) and the force
/// stationarity (relative to `1 + |ν|∞`) below this...
const TOL_RES: f64 = 1e-11;
/// ...and the limit residual `|f|² + u − 1` below this.
const TOL_LIMIT: f64 = 1e-9;

/// One thruster's share of the problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Block {
    /// Scaled `T_e` columns of this thruster (3 × 2; second column zero for a
    /// fixed-direction thruster).
    pub a: Matrix3x2<f64>,
    /// Scaled weight `p_i = w_i (F_max,i / F_ref)²`.
    pub p: f64,
    /// False for a failed thruster: its force is zero and it takes no part.
    pub on: bool,
}

/// The specialised solver's data, fixed size.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ipm {
    blocks: [Block; MAX_THRUSTERS],
    /// Slack penalty per component of the demand.
    c: Vector3<f64>,
}

/// The specialised solver's result in scaled units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct IpmSolution {
    /// Force of each thruster per unit of its `F_max` (zero when off).
    pub f: [Vector2<f64>; MAX_THRUSTERS],
    /// Newton steps taken.
    pub iterations: u32,
}

/// A primal-dual iterate, or a Newton direction.
#[derive(Clone, Copy)]
struct Point {
    f: [Vector2<f64>; MAX_THRUSTERS],
    u: [f64; MAX_THRUSTERS],
    lam: [f64; MAX_THRUSTERS],
    sp: Vector3<f64>,
    sm: Vector3<f64>,
    nu: Vector3<f64>,
}

/// Complementarity right-hand sides of one Newton system.
#[derive(Clone, Copy)]
struct Rc {
    lam: [f64; MAX_THRUSTERS],
    sp: Vector3<f64>,
    sm: Vector3<f64>,
}

/// One iteration's residuals and factorization.
struct Factor {
    hinv: [Matrix2<f64>; MAX_THRUSTERS],
    chol: Cholesky<f64, Const<3>>,
    zp: Vector3<f64>,
    zm: Vector3<f64>,
    /// Force stationarity `(p + 2λ) f + Aᵀν` per thruster.
    rf: [Vector2<f64>; MAX_THRUSTERS],
    /// Limit residual `|f|² + u − 1` per thruster.
    ru: [f64; MAX_THRUSTERS],
    /// Equality residual `Σ A f + s⁺ − s⁻ − b`.
    rp: Vector3<f64>,
}

impl Ipm {
    /// Prepares the solver for the given blocks and slack penalties.
    pub fn new(blocks: [Block; MAX_THRUSTERS], c: Vector3<f64>) -> Self {
        Self { blocks, c }
    }

    /// Solves for the scaled demand `b`. `None` if the iteration does not
    /// converge within its cap or meets a non-finite number (the caller then
    /// falls back to the general conic solver).
    pub fn solve(&self, b: &Vector3<f64>) -> Option<IpmSolution> {
        let mu0 = self.c.max();
        let mut x = self.start(mu0);
        let m = (self.blocks.iter().filter(|bl| bl.on).count() + 6) as f64;
        let b_scale = 1.0 + b.amax();
        for k in 0..MAX_ITER {
            let fac = self.factor(&x, b)?;
            let mu = self.mu(&x, &x, 0.0) / m;
            let rf = fac.rf.iter().map(|r| r.amax()).fold(0.0, f64::max);
            let ru = fac.ru.iter().fold(0.0, |a: f64, r| a.max(r.abs()));
            if !(mu.is_finite() && rf.is_finite() && ru.is_finite()) {
                return None;
            }
            if mu < TOL_MU * mu0
                && fac.rp.amax() < TOL_RES * b_scale
                && ru < TOL_LIMIT
                && rf < TOL_RES * (1.0 + x.nu.amax())
            {
                return Some(IpmSolution { f: x.f, iterations: k });
            }
            // Predictor: the affine-scaling direction (σ = 0).
            let mut rc = Rc { lam: [0.0; MAX_THRUSTERS], sp: Vector3::zeros(), sm: Vector3::zeros() };
            for (i, bl) in self.blocks.iter().enumerate() {
                if bl.on {
                    rc.lam[i] = -x.lam[i] * x.u[i];
                }
            }
            rc.sp = -fac.zp.component_mul(&x.sp);
            rc.sm = -fac.zm.component_mul(&x.sm);
            let aff = self.direction(&x, &fac, &rc)?;
            let alpha_aff = self.max_step(&x, &fac, &aff).min(1.0);
            let mu_aff = self.mu(&x, &aff, alpha_aff) / m;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
            // Corrector: centring plus Mehrotra's second-order term.
            let smu = sigma * mu;
            for (i, bl) in self.blocks.iter().enumerate() {
                if bl.on {
                    rc.lam[i] = smu - x.lam[i] * x.u[i] - aff.lam[i] * aff.u[i];
                }
            }
            for j in 0..3 {
                rc.sp[j] = smu - fac.zp[j] * x.sp[j] - aff.nu[j] * aff.sp[j];
                rc.sm[j] = smu - fac.zm[j] * x.sm[j] + aff.nu[j] * aff.sm[j];
            }
            let d = self.direction(&x, &fac, &rc)?;
            let alpha = (STEP_FRACTION * self.max_step(&x, &fac, &d)).min(1.0);
            for (i, bl) in self.blocks.iter().enumerate() {
                if bl.on {
                    x.f[i] += alpha * d.f[i];
                    x.u[i] += alpha * d.u[i];
                    x.lam[i] += alpha * d.lam[i];
                }
            }
            x.sp += alpha * d.sp;
            x.sm += alpha * d.sm;
            x.nu += alpha * d.nu;
        }
        None
    }

    /// The start: `f = 0`, `u = 1`, `ν = 0` (so `z± = c` and the force
    /// stationarity holds) and complementarity `μ₀` everywhere: `λ = μ₀`,
    /// `s± = μ₀/c`. The demand enters through the equality residual, which the
    /// Newton steps remove.
    fn start(&self, mu0: f64) -> Point {
        let mut lam = [0.0; MAX_THRUSTERS];
        for (l, bl) in lam.iter_mut().zip(&self.blocks) {
            if bl.on {
                *l = mu0;
            }
        }
        let s = self.c.map(|c| mu0 / c);
        Point { f: [Vector2::zeros(); MAX_THRUSTERS], u: [1.0; MAX_THRUSTERS], lam, sp: s, sm: s, nu: Vector3::zeros() }
    }

    /// Residuals, per-thruster inverse Hessians and the Cholesky factor of the
    /// 3 × 3 Schur complement `Σ A_i H_i⁻¹ A_iᵀ + diag(s⁺/z⁺ + s⁻/z⁻)`.
    fn factor(&self, x: &Point, b: &Vector3<f64>) -> Option<Factor> {
        let zp = self.c + x.nu;
        let zm = self.c - x.nu;
        let mut s = Matrix3::from_diagonal(&(x.sp.component_div(&zp) + x.sm.component_div(&zm)));
        let mut rp = x.sp - x.sm - b;
        let mut hinv = [Matrix2::zeros(); MAX_THRUSTERS];
        let mut rf = [Vector2::zeros(); MAX_THRUSTERS];
        let mut ru = [0.0; MAX_THRUSTERS];
        for (i, bl) in self.blocks.iter().enumerate() {
            if !bl.on {
                continue;
            }
            let f = x.f[i];
            let n2 = f.norm_squared();
            rp += bl.a * f;
            ru[i] = n2 + x.u[i] - 1.0;
            let a = bl.p + 2.0 * x.lam[i];
            rf[i] = a * f + bl.a.tr_mul(&x.nu);
            // H = a I + β f fᵀ (β = 4λ/u), inverted along e = f/|f| and across
            // it, (I − eeᵀ)/a + eeᵀ/(a + β|f|²): no cancellation however
            // large β grows near the limit.
            let beta = 4.0 * x.lam[i] / x.u[i];
            let h = if n2 > 0.0 {
                let e = f / n2.sqrt();
                let eet = e * e.transpose();
                (Matrix2::identity() - eet) / a + eet / (a + beta * n2)
            } else {
                Matrix2::identity() / a
            };
            hinv[i] = h;
            s += bl.a * h * bl.a.transpose();
        }
        let chol = s.cholesky()?;
        Some(Factor { hinv, chol, zp, zm, rf, ru, rp })
    }

    /// The Newton direction for complementarity right-hand sides `rc`:
    /// `Δu = −r_u − 2fᵀΔf`, `Δλ = (rc − λΔu)/u`, `Δs± = (rc± ∓ s±Δν)/z±`, and
    /// `H Δf + AᵀΔν = −(r_f + 2f (rc + λ r_u)/u)`.
    fn direction(&self, x: &Point, fac: &Factor, rc: &Rc) -> Option<Point> {
        let mut rho = [Vector2::zeros(); MAX_THRUSTERS];
        let mut rhs = fac.rp + rc.sp.component_div(&fac.zp) - rc.sm.component_div(&fac.zm);
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                rho[i] = fac.rf[i] + (2.0 * (rc.lam[i] + x.lam[i] * fac.ru[i]) / x.u[i]) * x.f[i];
                rhs -= bl.a * (fac.hinv[i] * rho[i]);
            }
        }
        let dnu = fac.chol.solve(&rhs);
        let mut d = Point {
            f: [Vector2::zeros(); MAX_THRUSTERS],
            u: [0.0; MAX_THRUSTERS],
            lam: [0.0; MAX_THRUSTERS],
            sp: (rc.sp - x.sp.component_mul(&dnu)).component_div(&fac.zp),
            sm: (rc.sm + x.sm.component_mul(&dnu)).component_div(&fac.zm),
            nu: dnu,
        };
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                let df = -(fac.hinv[i] * (rho[i] + bl.a.tr_mul(&dnu)));
                d.f[i] = df;
                d.u[i] = -fac.ru[i] - 2.0 * x.f[i].dot(&df);
                let n2 = x.f[i].norm_squared();
                d.lam[i] = if x.u[i] < 0.25 && n2 > 0.25 {
                    // Near the limit, from the radial part of the linearised
                    // stationarity rf + (p + 2λ)Δf + 2fΔλ + AᵀΔν = 0: the
                    // complementarity form divides rounding errors by a tiny u.
                    let g = fac.rf[i] + (bl.p + 2.0 * x.lam[i]) * df + bl.a.tr_mul(&dnu);
                    -x.f[i].dot(&g) / (2.0 * n2)
                } else {
                    (rc.lam[i] - x.lam[i] * d.u[i]) / x.u[i]
                };
            }
        }
        let finite = all_finite(d.nu.as_slice()) && all_finite(d.sp.as_slice()) && all_finite(d.sm.as_slice());
        finite.then_some(d)
    }

    /// The step length `α` along `d` to the boundary of `u, λ, s±, z± ≥ 0`,
    /// capped at `1/STEP_FRACTION` (so that a full step is taken once the
    /// boundary is far).
    fn max_step(&self, x: &Point, fac: &Factor, d: &Point) -> f64 {
        let mut alpha: f64 = 1.0 / STEP_FRACTION;
        let limit = |alpha: &mut f64, v: f64, dv: f64| {
            if dv < 0.0 {
                *alpha = alpha.min(-v / dv);
            }
        };
        for j in 0..3 {
            limit(&mut alpha, x.sp[j], d.sp[j]);
            limit(&mut alpha, x.sm[j], d.sm[j]);
            limit(&mut alpha, fac.zp[j], d.nu[j]);
            limit(&mut alpha, fac.zm[j], -d.nu[j]);
        }
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                limit(&mut alpha, x.lam[i], d.lam[i]);
                limit(&mut alpha, x.u[i], d.u[i]);
            }
        }
        alpha.max(0.0)
    }

    /// Total complementarity `Σ λu + z⁺·s⁺ + z⁻·s⁻` at `x + α d`.
    fn mu(&self, x: &Point, d: &Point, alpha: f64) -> f64 {
        let mut total = 0.0;
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                total += (x.lam[i] + alpha * d.lam[i]) * (x.u[i] + alpha * d.u[i]);
            }
        }
        let nu = x.nu + alpha * d.nu;
        total + (self.c + nu).dot(&(x.sp + alpha * d.sp)) + (self.c - nu).dot(&(x.sm + alpha * d.sm))
    }
}
