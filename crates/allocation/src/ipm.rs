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
//! factorization. The limit is quadratic in `f`, so a full Newton step leaves
//! `|Δf|²` of it unmet; once the iteration is slow, the corrector carries the
//! affine step's share, `α_aff² |Δf_aff|²`, as Mehrotra's corrector carries
//! `Δλ Δu` (without it a
//! demand just beyond reach, where every thruster saturates and a multiplier
//! sits on its bound, met its unmet part by forces outside their discs and
//! stalled). The iterate may overshoot a limit by the limit residual
//! `|f|² + u − 1` (at most 1e-9 on return), which the caller projects away.

use crate::MAX_THRUSTERS;
use keel_math::validate::all_finite;
use nalgebra::{Cholesky, Const, Matrix2, Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};

/// Iteration cap; most demands converge in 8–15.
const MAX_ITER: u32 = 60;
/// After this many iterations without convergence, the centring parameter is
/// kept at least [`SAFE_SIGMA`]: a slower, monotone path instead of Mehrotra's
/// aggressive one, which can cycle when several limits are nearly active.
const SAFE_AFTER: u32 = 12;
/// See [`SAFE_AFTER`].
const SAFE_SIGMA: f64 = 0.2;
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
/// Or: stop as soon as the certified duality gap is below
/// `GAP_ABS + GAP_REL · |P|` (P the primal cost), whatever the residuals.
const GAP_ABS: f64 = 1e-11;
/// See [`GAP_ABS`].
const GAP_REL: f64 = 1e-12;
/// A solve that reaches the iteration cap is still accepted when its best
/// certified gap is below `ACCEPT_REL · (1 + |P|)`; otherwise it is refused.
/// Demands exactly on the boundary of what the thrusters reach (where a
/// capability search puts them) can stall the iteration with a gap between
/// 1e-8 and 1e-6; they are answered, with the gap in the solution.
const ACCEPT_REL: f64 = 1e-6;
/// A solution that meets the residual tolerances is returned once its
/// certified gap is below `CONVERGED_REL · (1 + |P|)`.
const CONVERGED_REL: f64 = 1e-9;
/// The slack fast path ([`Ipm::slack_optimum`]) is taken only when every
/// force of the unconstrained optimum is within `1 − SLACK_MARGIN` of its
/// limit (so none is reported at its limit) and every demand multiplier is
/// within `1 − SLACK_MARGIN` of its penalty.
pub(crate) const SLACK_MARGIN: f64 = 1e-5;
/// The fast path needs `Σ A_i A_iᵀ/p_i` well conditioned: smallest over
/// largest eigenvalue above this (a failure that leaves fewer than three
/// independent directions goes to the iteration, which handles it).
const SLACK_RCOND: f64 = 1e-12;
/// In the second pass of the dual Newton rescue, a multiplier within this
/// fraction of its bound whose gradient points outward is held (the ε-active
/// set of Bertsekas' projected Newton method); the first pass uses 1e-12.
const BOUND_TOL: f64 = 1e-6;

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
    /// Per demand component, one more than the largest `|(Σ A_i f_i)_j|` over
    /// `|f_i| ≤ 1`: a demand beyond it is clipped to it (see [`Ipm::solve`]).
    reach: Vector3<f64>,
    /// The unconstrained optimum as a linear map of the demand, when
    /// `M = Σ A_i A_iᵀ/p_i` is well conditioned: `M⁻¹` and, per thruster,
    /// `K_i = A_iᵀ M⁻¹ / p_i` (see [`Ipm::slack_optimum`]).
    slack_map: Option<(Matrix3<f64>, [Matrix2x3<f64>; MAX_THRUSTERS])>,
}

/// The specialised solver's result in scaled units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct IpmSolution {
    /// Force of each thruster per unit of its `F_max` (zero when off), on or
    /// inside its unit disc.
    pub f: [Vector2<f64>; MAX_THRUSTERS],
    /// Newton steps taken.
    pub iterations: u32,
    /// The certificate of `f`.
    pub cert: Certificate,
}

/// A certified bound on the distance to the optimum: the primal cost `P` of a
/// feasible point and the dual function `D(ν, λ)` at a dual-feasible point,
/// `D ≤ P* ≤ P`, so `P − D` bounds the sub-optimality (weak duality).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Certificate {
    /// Primal cost of the returned forces, with the demand as given.
    pub primal: f64,
    /// Dual function at `(ν, λ)`.
    pub dual: f64,
    /// Multiplier `ν` of the demand equality (`|ν_j| ≤ c_j`): the optimal cost
    /// changes by `−ν_j` per unit increase of `b_j`.
    pub nu: Vector3<f64>,
    /// Multiplier `λ_i ≥ 0` of the limit `|f_i|² ≤ 1` implied by `ν`.
    pub lam: [f64; MAX_THRUSTERS],
}

impl Certificate {
    /// `P − D ≥ 0` (up to rounding).
    pub fn gap(&self) -> f64 {
        self.primal - self.dual
    }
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
        let mut reach = Vector3::repeat(1.0);
        for bl in blocks.iter().filter(|bl| bl.on) {
            for j in 0..3 {
                reach[j] += bl.a[(j, 0)].hypot(bl.a[(j, 1)]);
            }
        }
        Self { blocks, c, reach, slack_map: slack_map(&blocks) }
    }

    /// The optimum when no thrust limit binds and the demand is met, in
    /// closed form: minimizing `½ Σ p_i |f_i|²` subject to `Σ A_i f_i = b`
    /// gives `ν = −M⁻¹ b` and `f_i = −A_iᵀ ν / p_i = K_i b`, the weighted
    /// least-norm solution of eq. (55)–(56). If every `|f_i| < 1` and every
    /// `|ν_j| < c_j` (each with [`SLACK_MARGIN`]), this point with the limit
    /// multipliers `λ_i = 0` and zero slack satisfies every KKT condition of
    /// the convex problem, so it is the unique optimum itself (Boyd &
    /// Vandenberghe, *Convex Optimization*, §5.5.3), not an approximation.
    /// `None` when a limit or the slack would bind (or `M` is ill
    /// conditioned): the iteration is needed. The certificate is computed as
    /// for any answer; its gap is rounding.
    pub fn slack_optimum(&self, b: &Vector3<f64>) -> Option<IpmSolution> {
        let (minv, k) = self.slack_map.as_ref()?;
        let nu = -(minv * b);
        let inside = (0..3).all(|j| nu[j].abs() < (1.0 - SLACK_MARGIN) * self.c[j]);
        if !inside {
            return None;
        }
        let mut f = [Vector2::zeros(); MAX_THRUSTERS];
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                f[i] = k[i] * b;
                // Also false for a non-finite force.
                let inside = f[i].norm_squared() < (1.0 - SLACK_MARGIN) * (1.0 - SLACK_MARGIN);
                if !inside {
                    return None;
                }
            }
        }
        let cert = self.certify(&f, &nu, b);
        Some(IpmSolution { f, iterations: 0, cert })
    }

    /// The demand as the iteration sees it: each component clipped to
    /// `±reach_j`. The thrusters cannot produce more than `reach_j − 1` in
    /// component `j`, so beyond `reach_j` its slack keeps its sign for every
    /// feasible force and its cost `c_j |b_j − (Σ A f)_j|` differs from the
    /// clipped one by the constant `c_j (|b_j| − reach_j)`: the optimal forces
    /// are the same, exactly, for any finite demand (1e308 included), and
    /// the iteration works on numbers of order one.
    pub fn clip(&self, b: &Vector3<f64>) -> Vector3<f64> {
        b.zip_map(&self.reach, |b, r| b.clamp(-r, r))
    }

    /// Certifies the forces `f` (projected onto their discs) with the dual
    /// point `ν` (clipped to `|ν_j| ≤ c_j`, and `ν_j = −c_j sign b_j` where
    /// the demand was clipped, so the certificate holds for the demand as
    /// given), for the demand `b` and its clipped form `bc`.
    ///
    /// Dual function of `min ½Σ p|f|² + c·|b − Σ A f|` over `|f_i| ≤ 1`:
    /// `D(ν) = −νᵀb + Σ_i φ_i(A_iᵀν)` for `|ν_j| ≤ c_j`, with
    /// `φ(g) = min_{|f|≤1} ½p|f|² + gᵀf`, which is `−|g|²/(2p)` when
    /// `|g| ≤ p` and `½p − |g|` otherwise (multiplier `λ = (|g| − p)/2`).
    /// Both costs are evaluated on the clipped demand; the constant that
    /// clipping removes is the same in both, so the gap is exact.
    pub fn certify(&self, f: &[Vector2<f64>; MAX_THRUSTERS], nu: &Vector3<f64>, b: &Vector3<f64>) -> Certificate {
        let bc = self.clip(b);
        let mut nu_c = Vector3::zeros();
        for j in 0..3 {
            nu_c[j] = if bc[j] != b[j] { -self.c[j] * b[j].signum() } else { nu[j].clamp(-self.c[j], self.c[j]) };
        }
        let mut produced = Vector3::zeros();
        let mut forces = 0.0;
        let mut dual = -nu_c.dot(&bc);
        let mut lam = [0.0; MAX_THRUSTERS];
        for (i, bl) in self.blocks.iter().enumerate() {
            if !bl.on {
                continue;
            }
            let n = f[i].norm();
            let fi = if n > 1.0 { f[i] / n } else { f[i] };
            produced += bl.a * fi;
            forces += 0.5 * bl.p * fi.norm_squared();
            let g = bl.a.tr_mul(&nu_c).norm();
            if g <= bl.p {
                dual -= g * g / (2.0 * bl.p);
            } else {
                dual += 0.5 * bl.p - g;
                lam[i] = 0.5 * (g - bl.p);
            }
        }
        let slack = (bc - produced).abs();
        let primal = forces + self.c.dot(&slack);
        // The constant removed by clipping, added to both sides.
        let removed = self.c.dot(&(b - bc).abs());
        Certificate { primal: primal + removed, dual: dual + removed, nu: nu_c, lam }
    }

    /// Forces projected onto their discs (zero for a thruster that is off).
    fn project(&self, f: &[Vector2<f64>; MAX_THRUSTERS]) -> [Vector2<f64>; MAX_THRUSTERS] {
        let mut out = [Vector2::zeros(); MAX_THRUSTERS];
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                let n = f[i].norm();
                out[i] = if n > 1.0 { f[i] / n } else { f[i] };
            }
        }
        out
    }

    /// Solves for the scaled demand `b`: the closed-form
    /// [`slack_optimum`](Self::slack_optimum) when it holds, the iteration
    /// otherwise. `None` if the iteration does not converge to an accepted
    /// certified gap within its cap.
    pub fn solve(&self, b_given: &Vector3<f64>) -> Option<IpmSolution> {
        self.slack_optimum(b_given).or_else(|| self.solve_iterative(b_given))
    }

    /// [`solve`](Self::solve) by the interior-point iteration alone.
    pub fn solve_iterative(&self, b_given: &Vector3<f64>) -> Option<IpmSolution> {
        let b = &self.clip(b_given);
        let mu0 = self.c.max();
        let mut best: Option<IpmSolution> = None;
        let mut x = self.start(mu0);
        let m = (self.blocks.iter().filter(|bl| bl.on).count() + 6) as f64;
        let b_scale = 1.0 + b.amax();
        for k in 0..MAX_ITER {
            let Some(fac) = self.factor(&x, b) else { break };
            let mu = self.mu(&x, &x, 0.0) / m;
            let rf = fac.rf.iter().map(|r| r.amax()).fold(0.0, f64::max);
            let ru = fac.ru.iter().fold(0.0, |a: f64, r| a.max(r.abs()));
            if !(mu.is_finite() && rf.is_finite() && ru.is_finite()) {
                break;
            }
            let converged = mu < TOL_MU * mu0
                && fac.rp.amax() < TOL_RES * b_scale
                && ru < TOL_LIMIT
                && rf < TOL_RES * (1.0 + x.nu.amax());
            // The certificate once the iterate is close (it costs a few per
            // cent of an iteration), and always at the stop.
            if converged || mu < 1e-7 * mu0 {
                let f = self.project(&x.f);
                let cert = self.certify(&f, &x.nu, b_given);
                let small = cert.gap() <= GAP_ABS + GAP_REL * cert.primal.abs();
                let sol = IpmSolution { f, iterations: k, cert };
                if small || (converged && cert.gap() <= CONVERGED_REL * (1.0 + cert.primal.abs())) {
                    return Some(sol);
                }
                if best.is_none_or(|b: IpmSolution| cert.gap() < b.cert.gap()) {
                    best = Some(sol);
                }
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
            let Some(aff) = self.direction(&x, &fac, &rc, &fac.ru) else { break };
            let alpha_aff = self.max_step(&x, &fac, &aff).min(1.0);
            let mu_aff = self.mu(&x, &aff, alpha_aff) / m;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
            let sigma = if k >= SAFE_AFTER { sigma.max(SAFE_SIGMA) } else { sigma };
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
            // Second-order term of the limit |f|² + u − 1 along the affine
            // step, once the iteration is slow (before, the plain Mehrotra
            // step: the answers that converge quickly are bit for bit those
            // the verification evidence was computed with).
            let mut ru2 = fac.ru;
            if k >= SAFE_AFTER {
                for (i, bl) in self.blocks.iter().enumerate() {
                    if bl.on {
                        ru2[i] += alpha_aff * alpha_aff * aff.f[i].norm_squared();
                    }
                }
            }
            let Some(d) = self.direction(&x, &fac, &rc, &ru2) else { break };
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
        // Not converged: finish on the dual from the best multipliers seen.
        let nu0 = best.map_or(x.nu, |s| s.cert.nu);
        let mut rescued = self.dual_newton(&nu0, b_given, MAX_ITER, 1e-12);
        if rescued.cert.gap() > GAP_ABS + GAP_REL * rescued.cert.primal.abs() {
            // A multiplier that creeps towards its bound without reaching
            // it: again, holding it once it is within `BOUND_TOL`.
            let held = self.dual_newton(&rescued.cert.nu, b_given, MAX_ITER, BOUND_TOL);
            if held.cert.gap() < rescued.cert.gap() {
                rescued = IpmSolution { iterations: rescued.iterations + held.iterations, ..held };
            }
        }
        let rescued = IpmSolution { iterations: MAX_ITER + rescued.iterations, ..rescued };
        let pick = match best {
            Some(s) if s.cert.gap() <= rescued.cert.gap() => s,
            _ => rescued,
        };
        (pick.cert.gap() <= ACCEPT_REL * (1.0 + pick.cert.primal.abs())).then_some(pick)
    }

    /// The minimizing forces of the Lagrangian at `ν`:
    /// `f_i = argmin_{|f|≤1} ½p|f|² + (A_iᵀν)ᵀf`.
    fn forces_at(&self, nu: &Vector3<f64>) -> [Vector2<f64>; MAX_THRUSTERS] {
        let mut f = [Vector2::zeros(); MAX_THRUSTERS];
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                let g = bl.a.tr_mul(nu);
                let n = g.norm();
                f[i] = if n <= bl.p { -g / bl.p } else { -g / n };
            }
        }
        f
    }

    /// Projected Newton ascent on the dual `D(ν)` over the box `|ν_j| ≤ c_j`
    /// (Bertsekas, *Nonlinear Programming*, 3rd ed., §3.4): `D` is concave and
    /// continuously differentiable, `∇D = −b + Σ A_i f_i(ν)`,
    /// `−∇²D = Σ A_i M_i A_iᵀ` with `M_i = I/p_i` for an unsaturated thruster
    /// and `(I − eeᵀ)/|g_i|` for a saturated one. Components at a bound that
    /// the gradient pushes outward are held; the others take a regularized
    /// Newton step, shortened (Armijo, along the projection arc) until `D`
    /// rises. Every iterate is dual feasible and its forces primal feasible,
    /// so the certificate holds at every step. Used when the interior-point
    /// iteration does not reach its tolerance.
    fn dual_newton(&self, nu0: &Vector3<f64>, b: &Vector3<f64>, max_iter: u32, bound_tol: f64) -> IpmSolution {
        let bc = self.clip(b);
        // Where the demand was clipped the multiplier is known exactly
        // (`−c_j sign b_j`, see `certify`) and held there.
        let held = [bc[0] != b[0], bc[1] != b[1], bc[2] != b[2]];
        let clip_nu = |v: Vector3<f64>| {
            Vector3::from_fn(
                |j, _| if held[j] { -self.c[j] * b[j].signum() } else { v[j].clamp(-self.c[j], self.c[j]) },
            )
        };
        let mut nu = clip_nu(*nu0);
        let mut f = self.forces_at(&nu);
        let mut cert = self.certify(&f, &nu, b);
        let mut k = 0;
        while k < max_iter && cert.gap() > GAP_ABS + GAP_REL * cert.primal.abs() {
            k += 1;
            let mut grad = -bc;
            let mut h = Matrix3::zeros();
            for (i, bl) in self.blocks.iter().enumerate() {
                if !bl.on {
                    continue;
                }
                grad += bl.a * f[i];
                let g = bl.a.tr_mul(&nu);
                let n = g.norm();
                let m = if n <= bl.p {
                    Matrix2::identity() / bl.p
                } else {
                    let e = g / n;
                    (Matrix2::identity() - e * e.transpose()) / n
                };
                h += bl.a * m * bl.a.transpose();
            }
            let mut step = Vector3::zeros();
            let mut free = [true; 3];
            for j in 0..3 {
                let at_top = nu[j] >= self.c[j] * (1.0 - bound_tol) && grad[j] > 0.0;
                let at_bottom = nu[j] <= -self.c[j] * (1.0 - bound_tol) && grad[j] < 0.0;
                free[j] = !(at_top || at_bottom || held[j]);
            }
            let reg = 1e-12 * (1.0 + h.trace());
            let mut hf = Matrix3::identity();
            let mut gf = Vector3::zeros();
            for r in 0..3 {
                if free[r] {
                    gf[r] = grad[r];
                    for c in 0..3 {
                        if free[c] {
                            hf[(r, c)] = h[(r, c)];
                        }
                    }
                    hf[(r, r)] += reg;
                }
            }
            if let Some(ch) = hf.cholesky() {
                step = ch.solve(&gf);
            }
            // Where the Newton step does not ascend (a nearly flat dual), the
            // gradient, scaled to the box.
            let ascends = step.dot(&grad) > 0.0;
            if !ascends || !all_finite(step.as_slice()) {
                step = gf * (self.c.max() / (1.0 + gf.amax()));
            }
            let d0 = cert.dual;
            let mut t = 1.0;
            let mut improved = false;
            for _ in 0..60 {
                let trial = clip_nu(nu + step * t);
                let ft = self.forces_at(&trial);
                let ct = self.certify(&ft, &trial, b);
                // Near the optimum the rise of `D` is below the rounding of
                // its terms (of order `c·|b|`, which cancel to `D`), so a step
                // that shrinks the certified gap is taken as well.
                let rises = ct.dual >= d0 + 1e-4 * grad.dot(&(trial - nu)) && ct.dual >= d0;
                if rises || ct.gap() < 0.5 * cert.gap() {
                    nu = trial;
                    f = ft;
                    cert = ct;
                    improved = true;
                    break;
                }
                t *= 0.5;
            }
            if !improved {
                break;
            }
        }
        IpmSolution { f, iterations: k, cert }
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
    /// `H Δf + AᵀΔν = −(r_f + 2f (rc + λ r_u)/u)`, with the limit residual
    /// `r_u` given (the corrector adds its second-order term).
    fn direction(&self, x: &Point, fac: &Factor, rc: &Rc, ru: &[f64; MAX_THRUSTERS]) -> Option<Point> {
        let mut rho = [Vector2::zeros(); MAX_THRUSTERS];
        let mut rhs = fac.rp + rc.sp.component_div(&fac.zp) - rc.sm.component_div(&fac.zm);
        for (i, bl) in self.blocks.iter().enumerate() {
            if bl.on {
                rho[i] = fac.rf[i] + (2.0 * (rc.lam[i] + x.lam[i] * ru[i]) / x.u[i]) * x.f[i];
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
                d.u[i] = -ru[i] - 2.0 * x.f[i].dot(&df);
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

/// `M⁻¹` and `K_i = A_iᵀ M⁻¹ / p_i` for `M = Σ_on A_i A_iᵀ / p_i`, if `M` is
/// well conditioned (see [`Ipm::slack_optimum`]).
fn slack_map(blocks: &[Block; MAX_THRUSTERS]) -> Option<(Matrix3<f64>, [Matrix2x3<f64>; MAX_THRUSTERS])> {
    let mut m = Matrix3::zeros();
    for bl in blocks.iter().filter(|bl| bl.on) {
        m += bl.a * bl.a.transpose() / bl.p;
    }
    let eig = m.symmetric_eigenvalues();
    let conditioned = eig.min() > SLACK_RCOND * eig.max();
    if !conditioned {
        return None;
    }
    let minv = m.cholesky()?.inverse();
    let mut k = [Matrix2x3::zeros(); MAX_THRUSTERS];
    for (ki, bl) in k.iter_mut().zip(blocks) {
        if bl.on {
            *ki = bl.a.transpose() * minv / bl.p;
        }
    }
    Some((minv, k))
}
