//! A small primal-dual interior-point method for the per-sample problem of
//! [`crate::RateAware`], in scaled units (forces per unit of each thruster's
//! `F_max`, demand per unit of `τ_ref`):
//!
//! ```text
//! min  ½ Σ_i p_i |f_i|² + Σ_j c_j (s⁺_j + s⁻_j)
//! s.t. Σ_i A_i f_i + s⁺ − s⁻ = b,  s± ≥ 0,
//!      a_kᵀ f_i ≤ r_k            (angle wedge, thrust-rate bounds: half-planes)
//!      |f_i| ≤ t_i                (reachable thrust)
//!      Σ_i π_i φ(f_i) ≤ π_max     (power, φ(f) = (|f|² + ε²)^{3/4} ≥ |f|^{3/2})
//! ```
//!
//! `s⁻` is eliminated (`s⁻ = s⁺ − (b − Σ A f) ≥ 0` becomes an inequality),
//! so the unknowns are `x = (f_1, …, f_n, s⁺)` (at most 19 numbers, fixed
//! size). Every constraint is convex and smooth, `g_k(x) + w_k = 0`,
//! `w_k ≥ 0`, multiplier `λ_k ≥ 0`; Newton's method on the perturbed KKT
//! conditions `λ_k w_k = σμ` with Mehrotra's predictor–corrector (Nocedal &
//! Wright, *Numerical Optimization*, 2nd ed., §19.1–19.3), whose matrix is
//! `∇²L + Σ_k (λ_k/w_k) ∇g_k ∇g_kᵀ`.
//!
//! **The Newton system, block-wise.** Every constraint but four touches one
//! thruster, so that matrix is a block-diagonal `D` (a 2 × 2 block per
//! thruster, a diagonal entry per `s⁺_j`) plus four rank-one terms: the three
//! `s⁻_j ≥ 0` rows (coupling every force with `s⁺_j`) and the power row
//! (coupling every force). Each step first eliminates `s⁺` exactly (it
//! leaves `D_f + Σ_j e_j a_j a_jᵀ + d_P g_P g_Pᵀ` on the forces,
//! `e_j = 1/(w_j⁺/λ_j⁺ + w_j⁻/λ_j⁻)`, computed without cancellation), then
//! solves that by the Woodbury identity: one 2 × 2 Cholesky per thruster
//! and one 4 × 4 Cholesky of the capacitance
//! `diag(1/e, 1/d_P) + Uᵀ D_f⁻¹ U`, `U = [a_1 a_2 a_3 g_P]` (Golub & Van Loan,
//! *Matrix Computations*, 4th ed., §2.1.4). Its three `τ` rows are the same
//! Schur system in demand space as [`crate::Constrained`]'s; the power row is
//! the Sherman–Morrison update of it by the single constraint that couples all
//! thrusters. The cost grows linearly with the number of thrusters; there is
//! no dense 19 × 19 factorization and no heap allocation.
//!
//! **Start and safeguards.** The iteration starts part of the way from the
//! caller's point toward the weighted least-norm forces ([`Qcqp::toward`]),
//! with centred multipliers. Two guards keep it from stalling: a floor on
//! `σμ` while the residuals are large ([`CENTRAL`]), and damped, centred
//! steps once the worst residual stops falling ([`STUCK_GAIN`]).
//!
//! **Crossover.** From the second iteration on, each iteration first guesses
//! the active set from its iterate and, if the exact optimum for that guess
//! passes every KKT test, returns it ([`Qcqp::polish`]). On
//! `alloc_rate_aware`'s two demands this ends the solve after 1 and 3
//! iterations instead of 8 and 12; on `tests/rate_aware.rs`'s random walk it
//! takes the mean from 9.9 to 7.0 iterations. Its answer is the exact optimum
//! of its active set, tighter than the iteration's own stopping test.

// Per-thruster data lives in parallel fixed-size arrays indexed by slot; an
// index loop over the slots in use reads better than zipping five of them.
#![allow(clippy::needless_range_loop)]

use crate::MAX_THRUSTERS;
use nalgebra::{Matrix2, Matrix2x4, Matrix3x2, Matrix4, Vector2, Vector3, Vector4};

/// Half-planes per thruster at most (two wedge edges, a thrust-rate bound,
/// a second bound for a fixed-direction thruster).
const MAX_LIN: usize = 4 * MAX_THRUSTERS;
/// Constraints at most: half-planes, discs, `s⁺ ≥ 0`, `s⁻ ≥ 0`, power.
const MAX_CON: usize = MAX_LIN + MAX_THRUSTERS + 7;
/// Smoothing of `|f|^{3/2}` at zero force (per unit of `F_max`): the power
/// model overstates a thruster's power by at most `ε^{3/2}` = 3e-5 of its
/// full power, so the limit is never exceeded on its account.
const POWER_EPS: f64 = 1e-3;
const MAX_ITER: u32 = 80;
/// The centring guard: when the average complementarity `μ` has fallen
/// below this fraction of the worst residual (constraint, or stationarity
/// per unit of `1 + max c_j`, times `1 + max c_j`), the corrector aims at
/// `σμ` no lower than that fraction of it (and `σ ≤ ½`). Mehrotra's `σ`
/// alone let `μ` collapse to 1e-14 while a demand row was still 1e-5 off
/// on a few saturating, power-bound samples, after which the `λ/w` ratios
/// broke the factorization (2 of 9 000 random samples stalled; none with
/// the guard, at 0.06 more iterations on average). It acts only while the
/// worst scaled residual is above [`CENTRAL_ABOVE`].
const CENTRAL: f64 = 1e-4;
/// See [`CENTRAL`]. Below this the last iterations run on Mehrotra's `σ`
/// alone: a guard held to the end stopped them at the tolerance with `μ`
/// barely under it, and the slack-path forces then differed from the
/// closed form by up to 6.7 N instead of 0.003 N.
const CENTRAL_ABOVE: f64 = 1e-6;
/// The recovery from a cycle: once the worst scaled residual has not fallen
/// below `STUCK_GAIN` of its lowest value for [`STUCK_AFTER`] iterations,
/// each further step aims at `σ ≥ ½` and goes half as far, until it does.
/// Full Newton steps on the curved constraints (discs, power) have no merit
/// function to keep them honest, and on a random walk of demands through the
/// exam rig 10 of 10 000 samples cycled between two or four iterates (the
/// disc residual alternating 1e-3 and 4e-4) until the iteration cap; with the
/// recovery none do (the benchmark's solves never meet it).
const STUCK_GAIN: f64 = 0.9;
/// See [`STUCK_GAIN`].
const STUCK_AFTER: u32 = 6;
/// How far the iteration's start goes from the caller's start toward the
/// least-norm forces, as a fraction of the way to the first constraint the
/// segment meets ([`Qcqp::toward`]).
const TOWARD: f64 = 0.9;
/// The fraction-to-the-boundary rule: a step goes `τ` of the way to where a
/// slack or multiplier would reach zero, `τ = 1 − μ/(1 + max c_j)` within
/// `[STEP_FRACTION, STEP_FRACTION_MAX]`, so that `τ → 1` as `μ → 0` and the
/// last iterations are not held to a 100-fold fall of `μ` each (Nocedal &
/// Wright §19.2); the upper bound keeps every slack far enough from zero that
/// the `λ/w` ratios of the Newton matrix stay representable.
const STEP_FRACTION: f64 = 0.99;
/// See [`STEP_FRACTION`].
const STEP_FRACTION_MAX: f64 = 0.999;
/// The starting point's slack of the smaller of `s⁺_j`, `s⁻_j` (the other is
/// that plus the unmet demand at the starting forces), its least slack `w_k`
/// of a constraint (one the starting forces touch or, being an infeasible
/// start, violate) and its complementarity `λ_k w_k` per unit of
/// `1 + max c_j`. Every `λ_k w_k` starts equal (a centred start), `λ_k` from
/// `w_k`; for the demand rows `λ⁺_j + λ⁻_j = 2c_j` is kept by splitting `2c_j`
/// in inverse proportion to `w⁺_j`, `w⁻_j`.
const START_SLACK: f64 = 1.0;
/// See [`START_SLACK`].
const START_W_MIN: f64 = 1e-3;
/// See [`START_SLACK`].
const START_MU: f64 = 1e-2;
/// Newton passes of [`Qcqp::polish`] on the met demand rows at most (one
/// suffices without a circle; with circles it converges quadratically).
const POLISH_NEWTON: usize = 8;
/// Candidates of [`Qcqp::polish`] per iteration at most: its guess and
/// three repairs.
const POLISH_ROUNDS: usize = 4;
/// Newton on the met demand rows stops once their residual is within this
/// of `b_j`, per unit of `1 + max |b_j|`, or stops halving; the certificate
/// then holds each met row to [`TOL`].
const POLISH_MET: f64 = 1e-14;
/// Stop when the constraint residuals are below this, and the stationarity
/// residual and the average complementarity below this times `1 + max c_j`.
const TOL: f64 = 1e-10;
/// Accepted worst scaled residual of the best iterate when the iteration
/// stalls at rounding level (a feasible point, stationary to 1e-5 of the
/// slack penalty).
const LOOSE: f64 = 1e-5;
/// Margins of the slack fast path ([`Qcqp::slack_optimum`]): a disc holds
/// when `|f_i| < (1 − SLACK_MARGIN) t_i`, a multiplier when
/// `|ν_j| < (1 − SLACK_MARGIN) c_j`, a half-plane when
/// `a_kᵀ f_i − r_k < −LIN_MARGIN` (per unit of `F_max`, 1e-9 F_max) and the
/// power when it is `LIN_MARGIN` below its cap.
const SLACK_MARGIN: f64 = crate::ipm::SLACK_MARGIN;
/// See [`SLACK_MARGIN`].
const LIN_MARGIN: f64 = 1e-9;

/// `aᵀ f_i ≤ r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HalfPlane {
    pub thruster: usize,
    pub a: Vector2<f64>,
    pub r: f64,
}

/// The per-sample problem.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Qcqp {
    /// Thruster slots in use (the layout's length); slots at and past it take
    /// no part.
    pub n: usize,
    /// Scaled `T_e` columns per thruster (zero when absent).
    pub a: [Matrix3x2<f64>; MAX_THRUSTERS],
    /// Scaled weights.
    pub p: [f64; MAX_THRUSTERS],
    /// Slack penalties.
    pub c: Vector3<f64>,
    /// Demand (already clipped to the thrusters' reach).
    pub b: Vector3<f64>,
    pub lin: [HalfPlane; MAX_LIN],
    pub n_lin: usize,
    /// `Some(t)`: the disc `|f_i| ≤ t`, as `(|f_i|² − t²)/(2t) ≤ 0` so that
    /// its gradient `f/t` is of unit size at the boundary however small `t`.
    pub disc: [Option<f64>; MAX_THRUSTERS],
    /// Power weights `π_i` (zero for no share) and the cap; `None` for no limit.
    pub power: Option<([f64; MAX_THRUSTERS], f64)>,
}

/// Result in scaled units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct QcqpSolution {
    pub f: [Vector2<f64>; MAX_THRUSTERS],
    /// Multiplier of the demand equality, `ν = c − z⁻` (the optimal cost
    /// falls by `ν_j` per unit increase of `b_j`).
    pub nu: Vector3<f64>,
    pub iterations: u32,
}

/// A vector in the space of the unknowns: forces and `s⁺`.
#[derive(Clone, Copy)]
struct Primal {
    f: [Vector2<f64>; MAX_THRUSTERS],
    s: Vector3<f64>,
}

impl Primal {
    fn zeros() -> Self {
        Self { f: [Vector2::zeros(); MAX_THRUSTERS], s: Vector3::zeros() }
    }
}

/// Where each constraint sits in the flat arrays of slacks and multipliers:
/// half-planes `0..n_lin`, then the discs in thruster order, then
/// `s⁺_j ≥ 0` and `s⁻_j ≥ 0` alternately, then the power.
#[derive(Clone, Copy)]
struct Layout {
    /// Index of thruster `i`'s disc, `usize::MAX` for none.
    disc: [usize; MAX_THRUSTERS],
    /// Index of `s⁺_0 ≥ 0`; `s⁻_j ≥ 0` is at `sp + 2j + 1`.
    sp: usize,
    /// Index of the power constraint, if any.
    power: Option<usize>,
    /// Number of constraints.
    m: usize,
}

/// One iteration's derivatives of the nonlinear constraints.
#[derive(Clone, Copy)]
struct Local {
    /// `f_i / t_i` per disc (the disc's gradient).
    disc_grad: [Vector2<f64>; MAX_THRUSTERS],
    /// `π_i ∇φ(f_i)` (the power constraint's gradient, per thruster).
    power_grad: [Vector2<f64>; MAX_THRUSTERS],
    /// `π_i ∇²φ(f_i)` (its Hessian, per thruster).
    power_hess: [Matrix2<f64>; MAX_THRUSTERS],
    /// `Σ A_i f_i`.
    produced: Vector3<f64>,
    /// `Σ π_i φ(f_i)`.
    power_value: f64,
}

/// The slacks `w_k` and multipliers `λ_k` of the constraints, with their
/// reciprocals, formed once per iteration so that the two Newton directions,
/// the matrix and the step-length test multiply rather than divide (2m
/// divisions an iteration instead of about 180; a division takes several
/// times a multiplication's throughput).
#[derive(Clone, Copy)]
struct Pairs {
    w: [f64; MAX_CON],
    lam: [f64; MAX_CON],
    /// `1/w_k`.
    iw: [f64; MAX_CON],
    /// `1/λ_k`.
    il: [f64; MAX_CON],
}

impl Pairs {
    /// Recomputes the reciprocals of the first `m` pairs.
    fn refresh(&mut self, m: usize) {
        for k in 0..m {
            self.iw[k] = 1.0 / self.w[k];
            self.il[k] = 1.0 / self.lam[k];
        }
    }
}

/// Scratch of [`Qcqp::direction`], kept across its calls so that it is not
/// zeroed twice an iteration: every entry it reads it has written first.
struct Work {
    /// The multipliers of the gradients summed into the right-hand side.
    coef: [f64; MAX_CON],
    /// `∇g_kᵀ Δx`.
    jd: [f64; MAX_CON],
    /// Per thruster: the stationarity residual of
    /// [`refine_active`](Qcqp::refine_active), its near-active constraints
    /// and their gradients.
    r: [Vector2<f64>; MAX_THRUSTERS],
    act: [[usize; 2]; MAX_THRUSTERS],
    grads: [[Vector2<f64>; 2]; MAX_THRUSTERS],
}

impl Work {
    fn new() -> Self {
        Self {
            coef: [0.0; MAX_CON],
            jd: [0.0; MAX_CON],
            r: [Vector2::zeros(); MAX_THRUSTERS],
            act: [[usize::MAX; 2]; MAX_THRUSTERS],
            grads: [[Vector2::zeros(); 2]; MAX_THRUSTERS],
        }
    }
}

/// The set a thruster's force may take for [`Qcqp::polish`]'s guess of
/// its active constraints.
#[derive(Clone, Copy)]
enum Shape {
    /// No constraint active.
    Plane,
    /// One half-plane active: the point of its line nearest the origin and
    /// the line's unit direction.
    Line(Vector2<f64>, Vector2<f64>),
    /// Two constraints active: their intersection.
    Point(Vector2<f64>),
    /// The disc alone active: its radius.
    Circle(f64),
}

/// [`Qcqp::polish`]'s guess of the active set.
#[derive(Clone, Copy, PartialEq)]
struct Guess {
    /// Per thruster: its active half-planes (indices into `lin`), how many,
    /// and whether its disc is active.
    lines: [[usize; 2]; MAX_THRUSTERS],
    n_lines: [usize; MAX_THRUSTERS],
    disc: [bool; MAX_THRUSTERS],
    /// Per demand row: 0 met, 1 more produced than demanded (`ν_j = c_j`),
    /// −1 less (`ν_j = −c_j`).
    row: [i8; 3],
}

impl Guess {
    /// Takes constraint `k` of thruster `i` (a half-plane index, `usize::MAX`
    /// for its disc) out of the active set.
    fn remove(&mut self, i: usize, k: usize) {
        if k == usize::MAX {
            self.disc[i] = false;
        } else {
            if self.lines[i][0] == k {
                self.lines[i][0] = self.lines[i][1];
            }
            self.n_lines[i] -= 1;
        }
    }

    /// Puts constraint `k` of thruster `i` into the active set (the caller
    /// has checked there is room).
    fn insert(&mut self, i: usize, k: usize) {
        if k == usize::MAX {
            self.disc[i] = true;
        } else {
            self.lines[i][self.n_lines[i]] = k;
            self.n_lines[i] += 1;
        }
    }
}

/// What [`Qcqp::polish`] keeps across the iterations of one solve.
struct Memo {
    /// The last guess tried (it is not tried again).
    last: Option<Guess>,
    /// Whether the last attempt's candidate exceeded the power (cleared by
    /// the one attempt it skips).
    power_exceeded: bool,
}

/// Why [`Qcqp::candidate`] returned no certified forces.
#[derive(Clone, Copy, Debug)]
enum Repair {
    /// The guess cannot be repaired: give up.
    Give,
    /// The guess has been repaired in place: try it.
    Changed,
    /// The power is exceeded: the crossover, taking it as inactive, cannot
    /// answer.
    Power,
}

/// The factorized Newton matrix (see the module documentation).
struct Newton {
    /// `∇²L` per thruster: `p_i I`, the disc's `λ/t I` and the power's
    /// `λ_P π_i ∇²φ(f_i)` (the Hessian of the Lagrangian, without the
    /// barrier's rank-one terms).
    hl: [Matrix2<f64>; MAX_THRUSTERS],
    /// `D_f⁻¹` per thruster.
    dinv: [Matrix2<f64>; MAX_THRUSTERS],
    /// `D_f⁻¹ U_i` per thruster, `U_i = [A_iᵀ | π_i ∇φ_i]`.
    v: [Matrix2x4<f64>; MAX_THRUSTERS],
    /// Cholesky factor of the capacitance matrix.
    cap: nalgebra::Cholesky<f64, nalgebra::Const<4>>,
}

impl Newton {
    /// Storage for [`Qcqp::factor`]: the identity's factors.
    fn new() -> Self {
        Self {
            hl: [Matrix2::identity(); MAX_THRUSTERS],
            dinv: [Matrix2::identity(); MAX_THRUSTERS],
            v: [Matrix2x4::zeros(); MAX_THRUSTERS],
            cap: nalgebra::Cholesky::new_unchecked(Matrix4::identity()),
        }
    }
}

/// `φ` of a force of size `t` (per unit of `F_max`): the per-sample
/// problem's power per unit of full power at that thrust.
pub(crate) fn power_fraction(t: f64) -> f64 {
    phi(&Vector2::new(t, 0.0)).0
}

/// `Σ π_i φ(f_i)` over the first `n` thrusters with a power share `π_i`.
fn power_sum(n: usize, pi: &[f64; MAX_THRUSTERS], f: &[Vector2<f64>; MAX_THRUSTERS]) -> f64 {
    (0..n).filter(|&i| pi[i] != 0.0).map(|i| pi[i] * phi(&f[i]).0).sum()
}

/// `φ(f) = (|f|² + ε²)^{3/4}`, its gradient and Hessian.
fn phi(f: &Vector2<f64>) -> (f64, Vector2<f64>, Matrix2<f64>) {
    let q = f.norm_squared() + POWER_EPS * POWER_EPS;
    let q14 = 1.0 / q.sqrt().sqrt();
    let val = q * q14;
    let grad = 1.5 * q14 * f;
    let hess = 1.5 * (q14 * Matrix2::identity() - 0.5 * q14 / q * (f * f.transpose()));
    (val, grad, hess)
}

impl Qcqp {
    fn layout(&self) -> Layout {
        let mut disc = [usize::MAX; MAX_THRUSTERS];
        let mut m = self.n_lin;
        for i in 0..self.n {
            if self.disc[i].is_some() {
                disc[i] = m;
                m += 1;
            }
        }
        let sp = m;
        m += 6;
        let power = self.power.map(|_| {
            m += 1;
            m - 1
        });
        Layout { disc, sp, power, m }
    }

    /// The derivatives at `x`.
    fn local(&self, x: &Primal) -> Local {
        let mut l = Local {
            disc_grad: [Vector2::zeros(); MAX_THRUSTERS],
            power_grad: [Vector2::zeros(); MAX_THRUSTERS],
            power_hess: [Matrix2::zeros(); MAX_THRUSTERS],
            produced: Vector3::zeros(),
            power_value: 0.0,
        };
        self.update_local(x, &mut l);
        l
    }

    /// Overwrites `l` (from [`local`](Self::local) of this problem) by the
    /// derivatives at `x`, in place: the iteration's 500-byte `Local` is not
    /// copied each time. The entries of thrusters without a disc or a power
    /// share stay zero.
    fn update_local(&self, x: &Primal, l: &mut Local) {
        l.produced = Vector3::zeros();
        l.power_value = 0.0;
        for i in 0..self.n {
            l.produced += self.a[i] * x.f[i];
            if let Some(t) = self.disc[i] {
                l.disc_grad[i] = x.f[i] / t;
            }
        }
        if let Some((w, cap)) = &self.power {
            for i in 0..self.n {
                if w[i] != 0.0 {
                    let (v, g, h) = phi(&x.f[i]);
                    l.power_value += w[i] * v;
                    l.power_grad[i] = w[i] * g;
                    l.power_hess[i] = h * w[i];
                }
            }
            l.power_value -= cap;
        }
    }

    /// `g_k(x)` for every constraint.
    fn values(&self, lay: &Layout, x: &Primal, loc: &Local, out: &mut [f64; MAX_CON]) {
        for (k, h) in self.lin[..self.n_lin].iter().enumerate() {
            out[k] = h.a.dot(&x.f[h.thruster]) - h.r;
        }
        for i in 0..self.n {
            if let Some(t) = self.disc[i] {
                out[lay.disc[i]] = (x.f[i].norm_squared() - t * t) / (2.0 * t);
            }
        }
        for j in 0..3 {
            out[lay.sp + 2 * j] = -x.s[j];
            out[lay.sp + 2 * j + 1] = self.b[j] - loc.produced[j] - x.s[j];
        }
        if let Some(k) = lay.power {
            out[k] = loc.power_value;
        }
    }

    /// `out += Σ_k coef_k ∇g_k(x)`.
    fn add_jt(&self, lay: &Layout, loc: &Local, coef: &[f64; MAX_CON], out: &mut Primal) {
        for (k, h) in self.lin[..self.n_lin].iter().enumerate() {
            out.f[h.thruster] += coef[k] * h.a;
        }
        let sm = Vector3::new(coef[lay.sp + 1], coef[lay.sp + 3], coef[lay.sp + 5]);
        let pw = lay.power.map_or(0.0, |k| coef[k]);
        for i in 0..self.n {
            if lay.disc[i] != usize::MAX {
                out.f[i] += coef[lay.disc[i]] * loc.disc_grad[i];
            }
            out.f[i] += pw * loc.power_grad[i] - self.a[i].tr_mul(&sm);
        }
        for j in 0..3 {
            out.s[j] -= coef[lay.sp + 2 * j] + coef[lay.sp + 2 * j + 1];
        }
    }

    /// `out_k = ∇g_k(x)ᵀ d` for every constraint.
    fn jv(&self, lay: &Layout, loc: &Local, d: &Primal, out: &mut [f64; MAX_CON]) {
        for (k, h) in self.lin[..self.n_lin].iter().enumerate() {
            out[k] = h.a.dot(&d.f[h.thruster]);
        }
        let mut ad = Vector3::zeros();
        let mut pw = 0.0;
        for i in 0..self.n {
            if lay.disc[i] != usize::MAX {
                out[lay.disc[i]] = loc.disc_grad[i].dot(&d.f[i]);
            }
            ad += self.a[i] * d.f[i];
            pw += loc.power_grad[i].dot(&d.f[i]);
        }
        for j in 0..3 {
            out[lay.sp + 2 * j] = -d.s[j];
            out[lay.sp + 2 * j + 1] = -ad[j] - d.s[j];
        }
        if let Some(k) = lay.power {
            out[k] = pw;
        }
    }

    /// Factorizes the Newton matrix `∇²L + Σ (λ_k/w_k) ∇g_k ∇g_kᵀ` at `x`
    /// (see the module documentation) into `nt`, in place (it is 1.2 kB).
    /// False if a block is not positive definite (a non-finite iterate);
    /// `nt` is then partly overwritten and must not be used.
    fn factor(&self, lay: &Layout, loc: &Local, pr: &Pairs, nt: &mut Newton) -> bool {
        let (lam, iw, il) = (&pr.lam, &pr.iw, &pr.il);
        let lam_p = lay.power.map_or(0.0, |k| lam[k]);
        let Newton { hl, dinv, v, cap: chol } = nt;
        let mut blocks = [Matrix2::zeros(); MAX_THRUSTERS];
        for i in 0..self.n {
            let mut h = Matrix2::identity() * self.p[i];
            let mut rank_one = Matrix2::zeros();
            if let Some(t) = self.disc[i] {
                let k = lay.disc[i];
                let g = loc.disc_grad[i];
                h += Matrix2::identity() * (lam[k] / t);
                rank_one = (g * g.transpose()) * (lam[k] * iw[k]);
            }
            if lay.power.is_some() {
                h += loc.power_hess[i] * lam_p;
            }
            hl[i] = h;
            blocks[i] = h + rank_one;
        }
        for (k, h) in self.lin[..self.n_lin].iter().enumerate() {
            blocks[h.thruster] += (h.a * h.a.transpose()) * (lam[k] * iw[k]);
        }
        let mut einv = Vector4::new(1.0, 1.0, 1.0, 1.0);
        for j in 0..3 {
            let (kp, km) = (lay.sp + 2 * j, lay.sp + 2 * j + 1);
            einv[j] = pr.w[kp] * il[kp] + pr.w[km] * il[km];
        }
        if let Some(k) = lay.power {
            einv[3] = pr.w[k] * il[k];
        }
        let mut cap = Matrix4::from_diagonal(&einv);
        for i in 0..self.n {
            let b = &blocks[i];
            let det = b[(0, 0)] * b[(1, 1)] - b[(0, 1)] * b[(1, 0)];
            if !(det > 0.0 && b[(0, 0)] > 0.0 && det.is_finite()) {
                return false;
            }
            let inv = Matrix2::new(b[(1, 1)], -b[(0, 1)], -b[(1, 0)], b[(0, 0)]) / det;
            let a = &self.a[i];
            let g = loc.power_grad[i];
            let u = Matrix2x4::new(a[(0, 0)], a[(1, 0)], a[(2, 0)], g.x, a[(0, 1)], a[(1, 1)], a[(2, 1)], g.y);
            let vi = inv * u;
            cap += u.tr_mul(&vi);
            dinv[i] = inv;
            v[i] = vi;
        }
        match cap.cholesky() {
            Some(c) => {
                *chol = c;
                true
            }
            None => false,
        }
    }

    /// Solves the Newton system in its saddle-point form (see the module
    /// documentation) `D_f Δf + U Δm = r`, `UᵀΔf − Ê Δm = ρ` for the forces
    /// `Δf` and the multiplier steps `Δm = (Δν, Δλ_P)`, by eliminating `Δf`:
    /// `(Ê + Uᵀ D_f⁻¹ U) Δm = Uᵀ D_f⁻¹ r − ρ`.
    fn newton_solve(
        &self,
        nt: &Newton,
        r: &[Vector2<f64>; MAX_THRUSTERS],
        rho: &Vector4<f64>,
        df: &mut [Vector2<f64>; MAX_THRUSTERS],
    ) -> Vector4<f64> {
        let mut t = -rho;
        for i in 0..self.n {
            // U_iᵀ D_i⁻¹ r_i = V_iᵀ r_i (D_i is symmetric).
            t += nt.v[i].tr_mul(&r[i]);
        }
        let dm = nt.cap.solve(&t);
        for i in 0..self.n {
            df[i] = nt.dinv[i] * r[i] - nt.v[i] * dm;
        }
        dm
    }

    /// The weighted least-norm forces meeting the demand, ignoring every
    /// inequality: `ν = −M⁻¹ b`, `f_i = −A_iᵀ ν / p_i`,
    /// `M = Σ A_i A_iᵀ / p_i` (one 3 × 3 Cholesky), returned with `ν`.
    /// `None` if `M` is not positive definite (fewer than three independent
    /// columns).
    fn least_norm(&self) -> Option<([Vector2<f64>; MAX_THRUSTERS], Vector3<f64>)> {
        let mut m = nalgebra::Matrix3::zeros();
        for i in 0..self.n {
            m += self.a[i] * self.a[i].transpose() / self.p[i];
        }
        let nu = -m.cholesky()?.solve(&self.b);
        let mut f = [Vector2::zeros(); MAX_THRUSTERS];
        for i in 0..self.n {
            f[i] = -self.a[i].tr_mul(&nu) / self.p[i];
        }
        Some((f, nu))
    }

    /// The optimum when no constraint binds, in closed form: the
    /// [least-norm forces](Self::least_norm) `f` with their multipliers `nu`.
    /// If they lie strictly inside every half-plane, disc and the power
    /// limit, and `|ν_j| < c_j` (with the margins above), every KKT condition
    /// holds with zero multipliers on those constraints and zero slack, so
    /// this is the unique optimum (Boyd & Vandenberghe, *Convex
    /// Optimization*, §5.5.3). `None` otherwise.
    fn slack_optimum(&self, f: [Vector2<f64>; MAX_THRUSTERS], nu: Vector3<f64>) -> Option<QcqpSolution> {
        if !(0..3).all(|j| nu[j].abs() < (1.0 - SLACK_MARGIN) * self.c[j]) {
            return None;
        }
        let mut produced = Vector3::zeros();
        for i in 0..self.n {
            produced += self.a[i] * f[i];
            if let Some(t) = self.disc[i] {
                // Also false for a non-finite force.
                let inside = f[i].norm() < (1.0 - SLACK_MARGIN) * t;
                if !inside {
                    return None;
                }
            }
        }
        // M must not be so ill conditioned that the demand is not met.
        let met = (produced - self.b).amax() <= 1e-12 * (1.0 + self.b.amax());
        if !met {
            return None;
        }
        if !self.lin[..self.n_lin].iter().all(|h| h.a.dot(&f[h.thruster]) - h.r < -LIN_MARGIN) {
            return None;
        }
        if let Some((w, cap)) = &self.power {
            let total = power_sum(self.n, w, &f);
            let below = total < cap - LIN_MARGIN;
            if !below {
                return None;
            }
        }
        Some(QcqpSolution { f, nu, iterations: 0 })
    }

    /// One Newton direction of the perturbed KKT system for the
    /// complementarity right-hand sides `rc`:
    /// `H Δx = −r_d − Σ_k ∇g_k (λ_k r_p,k − rc_k)/w_k`, `Δw = −r_p − ∇gᵀΔx`,
    /// `Δλ = (−rc − λ Δw)/w`, solved block-wise (module documentation);
    /// `Δx`, `Δw` and `Δλ` are written into `dx`, `dw`, `dl` (every entry in
    /// use). With `refine`, the near-active multiplier steps are then refined
    /// ([`refine_active`](Self::refine_active)); the predictor skips that, as
    /// it only sets the step estimate and `σ` (and its product `Δw∘Δλ`):
    /// skipping it left every iteration count of the benchmark, the random set
    /// and the random walk unchanged (mean 9.29 against 9.28) and saved a
    /// twentieth of the instructions. False if not finite.
    #[allow(clippy::too_many_arguments)]
    fn direction(
        &self,
        lay: &Layout,
        loc: &Local,
        nt: &Newton,
        rd: &Primal,
        rp: &[f64; MAX_CON],
        pr: &Pairs,
        rc: &[f64; MAX_CON],
        work: &mut Work,
        dx: &mut Primal,
        dw: &mut [f64; MAX_CON],
        dl: &mut [f64; MAX_CON],
        refine: bool,
    ) -> bool {
        let m = lay.m;
        let (w, lam, iw, il) = (&pr.w, &pr.lam, &pr.iw, &pr.il);
        let coef = &mut work.coef;
        // The constraints on one thruster are eliminated through
        // β_k = (λ_k r_p,k − rc_k)/w_k; the demand rows and the power
        // keep their multiplier steps as unknowns, with right-hand
        // sides free of 1/w (module documentation).
        let mut rhs = Primal::zeros();
        for i in 0..self.n {
            rhs.f[i] = -rd.f[i];
        }
        for k in 0..m {
            coef[k] = (rc[k] - lam[k] * rp[k]) * iw[k];
        }
        let mut rho = Vector4::zeros();
        for j in 0..3 {
            let (kp, km) = (lay.sp + 2 * j, lay.sp + 2 * j + 1);
            coef[kp] = 0.0;
            coef[km] = 0.0;
            // Δλ⁺ = Δν, Δλ⁻ = −Δν: the iteration keeps λ⁺ + λ⁻ = 2c (its s⁺
            // row), to rounding from the start on.
            rho[j] = rp[km] - rp[kp] - rc[km] * il[km] + rc[kp] * il[kp];
        }
        if let Some(k) = lay.power {
            coef[k] = 0.0;
            rho[3] = -rp[k] + rc[k] * il[k];
        }
        self.add_jt(lay, loc, coef, &mut rhs);
        let dm = self.newton_solve(nt, &rhs.f, &rho, &mut dx.f);
        let mut ay = Vector3::zeros();
        for i in 0..self.n {
            ay += self.a[i] * dx.f[i];
        }
        // Δs⁺ from the more active of the pair (its Δw from
        // complementarity), the other's Δw from its linearization.
        for j in 0..3 {
            let (kp, km) = (lay.sp + 2 * j, lay.sp + 2 * j + 1);
            dl[kp] = dm[j];
            dl[km] = -dm[j];
            if lam[kp] * w[km] >= lam[km] * w[kp] {
                dw[kp] = -(rc[kp] + w[kp] * dl[kp]) * il[kp];
                dx.s[j] = dw[kp] + rp[kp];
                dw[km] = -rp[km] + ay[j] + dx.s[j];
            } else {
                dw[km] = -(rc[km] + w[km] * dl[km]) * il[km];
                dx.s[j] = dw[km] + rp[km] - ay[j];
                dw[kp] = -rp[kp] + dx.s[j];
            }
        }
        self.jv(lay, loc, dx, &mut work.jd);
        let jd = &work.jd;
        for k in 0..lay.sp {
            dw[k] = -rp[k] - jd[k];
            dl[k] = -(rc[k] + lam[k] * dw[k]) * iw[k];
        }
        if let Some(k) = lay.power {
            dl[k] = dm[3];
            dw[k] = if lam[k] >= w[k] { -(rc[k] + w[k] * dl[k]) * il[k] } else { -rp[k] - jd[k] };
        }
        if refine {
            self.refine_active(lay, loc, nt, rd, dx, &dm, pr, rc, work, dw, dl);
        }
        dx.f[..self.n].iter().all(|v| v.x.is_finite() && v.y.is_finite()) && dx.s.iter().all(|v| v.is_finite())
    }

    /// The multiplier steps of the near-active constraints on each thruster
    /// (`λ_k ≥ w_k`, at most two per thruster) from the thruster's
    /// linearized stationarity `r_d,i + ∇²L_i Δf_i + U_i Δm + Σ_k ∇g_k Δλ_k = 0`
    /// (a least-squares fit on one gradient, a 2 × 2 solve on two), and their
    /// `Δw` from complementarity: `Δλ = (−rc − λΔw)/w` divides the rounding
    /// of `Δw` by a vanishing `w`, which stalled the stationarity residual
    /// near 1e-4 on saturating demands.
    #[allow(clippy::too_many_arguments)]
    fn refine_active(
        &self,
        lay: &Layout,
        loc: &Local,
        nt: &Newton,
        rd: &Primal,
        dx: &Primal,
        dm: &Vector4<f64>,
        pr: &Pairs,
        rc: &[f64; MAX_CON],
        work: &mut Work,
        dw: &mut [f64; MAX_CON],
        dl: &mut [f64; MAX_CON],
    ) {
        let (w, lam, il) = (&pr.w, &pr.lam, &pr.il);
        let Work { r, act, grads, .. } = work;
        let mut na = [0usize; MAX_THRUSTERS];
        let mut note = |i: usize, k: usize, g: Vector2<f64>, r: &mut [Vector2<f64>; MAX_THRUSTERS]| {
            if lam[k] >= w[k] {
                if na[i] < 2 {
                    act[i][na[i]] = k;
                    grads[i][na[i]] = g;
                }
                na[i] += 1;
            } else {
                r[i] += g * dl[k];
            }
        };
        for i in 0..self.n {
            r[i] = rd.f[i]
                + nt.hl[i] * dx.f[i]
                + self.a[i].tr_mul(&dm.fixed_rows::<3>(0).into_owned())
                + loc.power_grad[i] * dm[3];
            if lay.disc[i] != usize::MAX {
                note(i, lay.disc[i], loc.disc_grad[i], r);
            }
        }
        for (k, hp) in self.lin[..self.n_lin].iter().enumerate() {
            note(hp.thruster, k, hp.a, r);
        }
        for i in 0..self.n {
            let solved = match na[i] {
                1 => {
                    let g = grads[i][0];
                    let n2 = g.norm_squared();
                    (n2 > 0.0).then(|| [-g.dot(&r[i]) / n2, 0.0])
                }
                2 => {
                    let m = Matrix2::from_columns(&[grads[i][0], grads[i][1]]);
                    let det = m.determinant();
                    let scale = grads[i][0].norm_squared() * grads[i][1].norm_squared();
                    if det * det > 1e-8 * scale {
                        m.try_inverse().map(|inv| {
                            let v = -(inv * r[i]);
                            [v.x, v.y]
                        })
                    } else {
                        None
                    }
                }
                _ => None,
            };
            if let Some(v) = solved {
                for (q, &k) in act[i][..na[i]].iter().enumerate() {
                    dl[k] = v[q];
                    dw[k] = -(rc[k] + w[k] * dl[k]) * il[k];
                }
            }
        }
    }

    /// The active-set crossover: the exact optimum for the constraints the
    /// iterate `pr` takes as active, if that guess (or a repair of it) is
    /// right.
    ///
    /// **The guess.** Per thruster, the at most two constraints with the
    /// largest `λ_k/w_k` above 1; per demand row, met (both `s±_j ≥ 0`
    /// active, `ν_j` unknown) or not (one active, `ν_j = ±c_j`). The power
    /// is taken as inactive: a candidate that exceeds it ends the attempt,
    /// and the next iteration's attempt is skipped if the iterate still takes
    /// the power as active. An optimum with the power active is therefore
    /// left to the iteration (candidates with it active cost more than the
    /// iterations they saved; see `docs/performance.md`). A guess the same as
    /// the last attempt's is not tried again.
    ///
    /// **The candidate.** A thruster's active constraints fix the set its
    /// force may take ([`Shape`]): the plane, a half-plane's line, the disc's
    /// circle, or the intersection of two (the one nearer the iterate).
    /// Stationarity on it gives the force as a function of `ν`: `−A_iᵀν/p_i`
    /// on the plane, its projection along the line, the point, or `−t_i u`,
    /// `u = A_iᵀν/|A_iᵀν|`, on the circle. Newton's method solves the met rows
    /// `Σ A_i f_i(ν) = b` for the unknown `ν_j` (one step when no circle is
    /// involved, the map being affine).
    ///
    /// **The certificate.** The candidate is returned only if it satisfies
    /// every KKT condition of the problem to the iteration's tolerance
    /// [`TOL`]: every constraint holds, each unmet row's slack has the sign
    /// its `ν_j` implies, `|ν_j| ≤ c_j` on a met row, and each active
    /// constraint's multiplier, from the thruster's stationarity, is
    /// non-negative; stationarity and complementarity hold by construction.
    /// For this convex problem that certifies the optimum (Boyd &
    /// Vandenberghe, *Convex Optimization*, §5.5.3), and the forces are exact
    /// to rounding rather than within `TOL`.
    ///
    /// **Repairs.** A failed test changes the guess as a primal active-set
    /// method would (Nocedal & Wright, §16.5): a negative multiplier drops its
    /// constraint, a violated constraint joins a thruster with room for it, a
    /// met row the forces do not meet (none of them can move it, or Newton
    /// stalls because too few are free) or whose `|ν_j| > c_j` becomes unmet,
    /// and an unmet row with a slack of the wrong sign becomes met; at most
    /// [`POLISH_ROUNDS`] candidates. `None` when they run out or a guess
    /// cannot be repaired (a thruster with three active constraints, a line
    /// that misses its circle), and the iteration goes on. This is the
    /// crossover of an interior-point method to an active-set solution; the
    /// optimum of rate-limited allocation is often such a vertex (two
    /// constraints active on each thruster), which the iteration reaches only
    /// as the barrier vanishes, and then only to its tolerance.
    fn polish(&self, lay: &Layout, x: &Primal, pr: &Pairs, it: u32, memo: &mut Memo) -> Option<QcqpSolution> {
        let (w, lam) = (&pr.w, &pr.lam);
        // After a candidate exceeded the power, the next attempt is skipped if
        // the iterate still takes the power as active (the crossover takes it
        // as inactive, so it would most likely exceed it again).
        if memo.power_exceeded && lay.power.is_some_and(|k| lam[k] > w[k]) {
            memo.power_exceeded = false;
            return None;
        }
        let mut g = Guess {
            lines: [[0; 2]; MAX_THRUSTERS],
            n_lines: [0; MAX_THRUSTERS],
            disc: [false; MAX_THRUSTERS],
            row: [0; 3],
        };
        let mut top = [[(0usize, 0.0f64); 2]; MAX_THRUSTERS];
        let mut n_top = [0usize; MAX_THRUSTERS];
        let mut note = |i: usize, k: usize| {
            let ratio = lam[k] * pr.iw[k];
            if ratio <= 1.0 {
                return;
            }
            let t = &mut top[i];
            if n_top[i] < 2 {
                t[n_top[i]] = (k, ratio);
                n_top[i] += 1;
            } else if ratio > t[1].1 {
                t[1] = (k, ratio);
            } else {
                return;
            }
            if n_top[i] == 2 && t[1].1 > t[0].1 {
                t.swap(0, 1);
            }
        };
        for (k, h) in self.lin[..self.n_lin].iter().enumerate() {
            note(h.thruster, k);
        }
        for i in 0..self.n {
            if self.disc[i].is_some() {
                note(i, lay.disc[i]);
            }
        }
        for i in 0..self.n {
            for &(k, _) in &top[i][..n_top[i]] {
                g.insert(i, if k < self.n_lin { k } else { usize::MAX });
            }
        }
        // ν on the met rows starts from the iterate's.
        let mut nu = Vector3::zeros();
        for j in 0..3 {
            let (kp, km) = (lay.sp + 2 * j, lay.sp + 2 * j + 1);
            g.row[j] = match (lam[kp] > w[kp], lam[km] > w[km]) {
                // s⁺_j = 0 < s⁻_j: more produced than demanded.
                (true, false) => 1,
                (false, true) => -1,
                _ => 0,
            };
            nu[j] = self.c[j] - lam[km];
        }
        if memo.last == Some(g) {
            return None;
        }
        memo.last = Some(g);
        for _ in 0..POLISH_ROUNDS {
            match self.candidate(&mut g, x, &mut nu) {
                Ok(f) => return Some(QcqpSolution { f, nu, iterations: it }),
                Err(Repair::Give) => return None,
                Err(Repair::Power) => {
                    memo.power_exceeded = true;
                    return None;
                }
                Err(Repair::Changed) => {}
            }
        }
        None
    }

    /// One candidate of [`polish`](Self::polish) for the guess `g`: the
    /// certified forces (`nu` then holds the optimal `ν`), or the repair of
    /// the first test it fails. `nu` enters with the met rows' Newton start.
    fn candidate(
        &self,
        g: &mut Guess,
        x: &Primal,
        nu: &mut Vector3<f64>,
    ) -> Result<[Vector2<f64>; MAX_THRUSTERS], Repair> {
        let mut shape = [Shape::Plane; MAX_THRUSTERS];
        let line = |k: usize| {
            let h = &self.lin[k];
            let n2 = h.a.norm_squared();
            (h.a * (h.r / n2), Vector2::new(-h.a.y, h.a.x) / n2.sqrt())
        };
        for i in 0..self.n {
            let disc = self.disc[i].filter(|_| g.disc[i]);
            shape[i] = match (g.n_lines[i], disc) {
                (0, None) => Shape::Plane,
                (0, Some(t)) => Shape::Circle(t),
                (1, None) => {
                    let (q, e) = line(g.lines[i][0]);
                    Shape::Line(q, e)
                }
                (1, Some(t)) => {
                    let (q, e) = line(g.lines[i][0]);
                    let s2 = t * t - q.norm_squared();
                    if s2 < 0.0 {
                        return Err(Repair::Give);
                    }
                    Shape::Point(q + e * s2.sqrt().copysign(e.dot(&(x.f[i] - q))))
                }
                (2, None) => {
                    let (a1, a2) = (&self.lin[g.lines[i][0]], &self.lin[g.lines[i][1]]);
                    let m = Matrix2::new(a1.a.x, a1.a.y, a2.a.x, a2.a.y);
                    let det = m.determinant().abs();
                    if det.is_nan() || det <= 1e-9 * a1.a.norm() * a2.a.norm() {
                        return Err(Repair::Give);
                    }
                    Shape::Point(m.try_inverse().ok_or(Repair::Give)? * Vector2::new(a1.r, a2.r))
                }
                _ => return Err(Repair::Give),
            };
        }
        for j in 0..3 {
            if g.row[j] != 0 {
                nu[j] = f64::from(g.row[j]) * self.c[j];
            }
        }
        let mut f = [Vector2::zeros(); MAX_THRUSTERS];
        let mut pass = 0;
        let mut last_size = f64::INFINITY;
        let produced = loop {
            // f_i(ν), and (with a row to meet) the derivative of Σ A_i f_i in
            // ν, −Σ A_i S_i A_iᵀ.
            let any_met = g.row.contains(&0);
            let mut jac = nalgebra::Matrix3::zeros();
            let mut produced = Vector3::zeros();
            for i in 0..self.n {
                let a = &self.a[i];
                let gi = a.tr_mul(nu);
                let p = self.p[i];
                let s = match shape[i] {
                    Shape::Plane => {
                        f[i] = -gi / p;
                        any_met.then(|| Matrix2::identity() / p)
                    }
                    Shape::Line(q, e) => {
                        f[i] = q - e * (e.dot(&gi) / p);
                        any_met.then(|| e * e.transpose() / p)
                    }
                    Shape::Point(v) => {
                        f[i] = v;
                        None
                    }
                    Shape::Circle(t) => {
                        let n = gi.norm();
                        if !(n > 0.0 && n.is_finite()) {
                            return Err(Repair::Give);
                        }
                        let u = gi / n;
                        f[i] = -u * t;
                        any_met.then(|| (Matrix2::identity() - u * u.transpose()) * (t / n))
                    }
                };
                produced += a * f[i];
                if let Some(s) = s {
                    jac -= a * s * a.transpose();
                }
            }
            if !any_met {
                break produced;
            }
            let mut res = Vector3::zeros();
            for j in 0..3 {
                if g.row[j] == 0 {
                    res[j] = produced[j] - self.b[j];
                }
            }
            // Converged, or no longer converging (rounding): the certificate decides.
            let size = res.amax();
            if size <= POLISH_MET * (1.0 + self.b.amax()) || size > 0.5 * last_size {
                break produced;
            }
            last_size = size;
            pass += 1;
            if pass == POLISH_NEWTON || !size.is_finite() {
                return Err(Repair::Give);
            }
            // A met row no force can move cannot be met: it becomes unmet, with
            // the sign of its residual, and the forces are formed again.
            let scale = jac.amax();
            let mut moved = false;
            for j in 0..3 {
                let d = jac[(j, j)].abs();
                if g.row[j] == 0 && (d.is_nan() || d <= 1e-12 * scale) {
                    g.row[j] = if res[j] > 0.0 { 1 } else { -1 };
                    nu[j] = f64::from(g.row[j]) * self.c[j];
                    moved = true;
                }
            }
            if moved {
                last_size = f64::INFINITY;
                continue;
            }
            // Newton on the met rows: the others' rows and columns are the identity's.
            for j in 0..3 {
                if g.row[j] != 0 {
                    for k in 0..3 {
                        jac[(j, k)] = 0.0;
                        jac[(k, j)] = 0.0;
                    }
                    jac[(j, j)] = 1.0;
                }
            }
            *nu -= jac.try_inverse().ok_or(Repair::Give)? * res;
        };
        // The certificate, in the order: power, rows, multipliers, constraints.
        if let Some((pi, cap)) = &self.power
            && power_sum(self.n, pi, &f) - cap > TOL
        {
            return Err(Repair::Power);
        }
        let dual_tol = TOL * (1.0 + self.c.amax());
        let mut rows_hold = true;
        for j in 0..3 {
            let excess = produced[j] - self.b[j];
            let row = match g.row[j] {
                // Newton stopped short (too few forces free to meet the row).
                0 if excess.abs() > TOL => {
                    if excess > 0.0 {
                        1
                    } else {
                        -1
                    }
                }
                0 if nu[j].abs() > self.c[j] + dual_tol => {
                    if nu[j] > 0.0 {
                        1
                    } else {
                        -1
                    }
                }
                1 if excess < -TOL => 0,
                -1 if excess > TOL => 0,
                r => r,
            };
            rows_hold &= row == g.row[j];
            g.row[j] = row;
        }
        if !rows_hold {
            return Err(Repair::Changed);
        }
        // Per thruster, its most negative active multiplier.
        let mut drop = [None::<(f64, usize)>; MAX_THRUSTERS];
        for i in 0..self.n {
            if !(f[i].x.is_finite() && f[i].y.is_finite()) {
                return Err(Repair::Give);
            }
            // The active multipliers from r + Σ λ_k ∇g_k = 0.
            let r = self.p[i] * f[i] + self.a[i].tr_mul(nu);
            let mut check = |lam: f64, k: usize| {
                if lam < -dual_tol && drop[i].is_none_or(|(worst, _)| lam < worst) {
                    drop[i] = Some((lam, k));
                }
            };
            let l = g.lines[i];
            match shape[i] {
                Shape::Plane => {}
                Shape::Line(..) => {
                    let a = self.lin[l[0]].a;
                    check(-r.dot(&a) / a.norm_squared(), l[0]);
                }
                Shape::Circle(t) => check(-r.dot(&f[i]) / t, usize::MAX),
                Shape::Point(_) => {
                    let g1 = self.lin[l[0]].a;
                    let (g2, k2) = match self.disc[i].filter(|_| g.disc[i]) {
                        Some(t) => (f[i] / t, usize::MAX),
                        None => (self.lin[l[1]].a, l[1]),
                    };
                    let v = Matrix2::from_columns(&[g1, g2]).try_inverse().ok_or(Repair::Give)? * (-r);
                    check(v.x, l[0]);
                    check(v.y, k2);
                }
            }
        }
        let mut dropped = false;
        for i in 0..self.n {
            if let Some((_, k)) = drop[i] {
                g.remove(i, k);
                dropped = true;
            }
        }
        if dropped {
            return Err(Repair::Changed);
        }
        // Per thruster, its most violated inactive constraint.
        let mut add = [None::<(f64, usize)>; MAX_THRUSTERS];
        for (k, h) in self.lin[..self.n_lin].iter().enumerate() {
            let i = h.thruster;
            let v = h.a.dot(&f[i]) - h.r;
            if v > TOL && !g.lines[i][..g.n_lines[i]].contains(&k) && add[i].is_none_or(|(worst, _)| v > worst) {
                add[i] = Some((v, k));
            }
        }
        for i in 0..self.n {
            if let Some(t) = self.disc[i] {
                let v = (f[i].norm_squared() - t * t) / (2.0 * t);
                if v > TOL && !g.disc[i] && add[i].is_none_or(|(worst, _)| v > worst) {
                    add[i] = Some((v, usize::MAX));
                }
            }
        }
        let mut added = false;
        for i in 0..self.n {
            if let Some((_, k)) = add[i] {
                if g.n_lines[i] + usize::from(g.disc[i]) == 2 {
                    return Err(Repair::Give);
                }
                g.insert(i, k);
                added = true;
            }
        }
        if added {
            return Err(Repair::Changed);
        }
        Ok(f)
    }

    /// Solves: the closed-form [`slack_optimum`](Self::slack_optimum) when it
    /// holds, otherwise the interior-point iteration from `f0` (forces) moved
    /// [`toward`](Self::toward) the least-norm forces (the slacks are set
    /// there). `None` if the iteration meets a
    /// non-finite number or reaches its cap without a point within [`LOOSE`].
    pub fn solve(&self, f0: &[Vector2<f64>; MAX_THRUSTERS]) -> Option<QcqpSolution> {
        self.solve_with(f0, true)
    }

    /// [`solve`](Self::solve), with or without the iteration's
    /// [crossover](Self::polish) (tests compare the two).
    pub fn solve_with(&self, f0: &[Vector2<f64>; MAX_THRUSTERS], polish: bool) -> Option<QcqpSolution> {
        let least_norm = self.least_norm();
        if let Some((f, nu)) = least_norm
            && let Some(sol) = self.slack_optimum(f, nu)
        {
            return Some(sol);
        }
        let start = least_norm.map_or(*f0, |(f, _)| self.toward(f0, &f));
        self.iterate(&start, polish)
    }

    /// The iteration's starting forces: from `z` (the caller's start, inside
    /// every constraint it can be) toward the least-norm forces `target`,
    /// each thruster as far as [`TOWARD`] of the way to the first of its
    /// half-planes and disc that the segment meets, then all of them back
    /// along their segments until the power is within its cap (bisection).
    /// A saturating demand's least-norm forces point where its optimum
    /// lies; starting part of the way there rather than at the slowest
    /// thrust took its iterations on `alloc_rate_aware` from 15 to 12. `z`
    /// itself if `target` is not finite.
    fn toward(
        &self,
        z: &[Vector2<f64>; MAX_THRUSTERS],
        target: &[Vector2<f64>; MAX_THRUSTERS],
    ) -> [Vector2<f64>; MAX_THRUSTERS] {
        if !target[..self.n].iter().all(|t| t.x.is_finite() && t.y.is_finite()) {
            return *z;
        }
        let mut d = [Vector2::zeros(); MAX_THRUSTERS];
        let mut s = [1.0f64; MAX_THRUSTERS];
        for i in 0..self.n {
            d[i] = target[i] - z[i];
        }
        for h in &self.lin[..self.n_lin] {
            let i = h.thruster;
            let rate = h.a.dot(&d[i]);
            if rate > 0.0 {
                // A half-plane `z` already violates stops the thruster at `z`.
                s[i] = s[i].min((TOWARD * (h.r - h.a.dot(&z[i])) / rate).max(0.0));
            }
        }
        for i in 0..self.n {
            let Some(t) = self.disc[i] else { continue };
            // |z + σ d|² = t²: the positive root, if z is inside.
            let (a, b, c) = (d[i].norm_squared(), z[i].dot(&d[i]), z[i].norm_squared() - t * t);
            if a > 0.0 {
                let root = (-b + (b * b - a * c).max(0.0).sqrt()) / a;
                s[i] = if c < 0.0 { s[i].min(TOWARD * root) } else { 0.0 };
            }
        }
        let at = |u: f64| -> [Vector2<f64>; MAX_THRUSTERS] {
            let mut f = *z;
            for i in 0..self.n {
                f[i] += d[i] * (s[i] * u);
            }
            f
        };
        let Some((w, cap)) = &self.power else { return at(1.0) };
        let power = |f: &[Vector2<f64>; MAX_THRUSTERS]| power_sum(self.n, w, f);
        let full = at(1.0);
        if power(&full) <= *cap {
            return full;
        }
        // The power is convex along the segments and within its cap at z:
        // the forces within it are those up to one u.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..12 {
            let mid = 0.5 * (lo + hi);
            if power(&at(mid)) <= *cap {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        at(TOWARD * lo)
    }

    /// [`solve`](Self::solve) by the iteration alone (with its crossover).
    #[cfg(test)]
    pub fn solve_iterative(&self, f0: &[Vector2<f64>; MAX_THRUSTERS]) -> Option<QcqpSolution> {
        self.iterate(f0, true)
    }

    /// The interior-point iteration from `f0`; with `polish`, every iteration
    /// but the first begins by trying the [crossover](Self::polish), and
    /// returns its certified optimum. Without it (tests compare the two) the
    /// iteration runs to its tolerance.
    pub fn iterate(&self, f0: &[Vector2<f64>; MAX_THRUSTERS], polish: bool) -> Option<QcqpSolution> {
        let lay = self.layout();
        let m = lay.m;
        let mut x = Primal::zeros();
        x.f[..self.n].copy_from_slice(&f0[..self.n]);
        let mut loc = self.local(&x);
        for j in 0..3 {
            x.s[j] = (self.b[j] - loc.produced[j]).max(0.0) + START_SLACK;
        }
        let c_scale = 1.0 + self.c.amax();
        let mut pr = Pairs { w: [0.0; MAX_CON], lam: [0.0; MAX_CON], iw: [0.0; MAX_CON], il: [0.0; MAX_CON] };
        let mut g = [0.0; MAX_CON];
        self.values(&lay, &x, &loc, &mut g);
        let mu0 = START_MU * c_scale;
        for k in 0..m {
            pr.w[k] = (-g[k]).max(START_W_MIN);
            pr.lam[k] = mu0 / pr.w[k];
        }
        for j in 0..3 {
            let (kp, km) = (lay.sp + 2 * j, lay.sp + 2 * j + 1);
            let (wp, wm) = (pr.w[kp], pr.w[km]);
            pr.lam[kp] = 2.0 * self.c[j] * wm / (wp + wm);
            pr.lam[km] = 2.0 * self.c[j] * wp / (wp + wm);
        }
        let mut best: Option<(f64, QcqpSolution)> = None;
        let mut rp = [0.0; MAX_CON];
        let mut work = Work::new();
        let mut nt = Newton::new();
        // The lowest worst residual so far and the iterations since it fell.
        let (mut lowest, mut since) = (f64::INFINITY, 0u32);
        let mut memo = Memo { last: None, power_exceeded: false };
        // Written in full (to the constraints and thrusters in use) before
        // each read, so allocated once.
        let mut rd = Primal::zeros();
        let mut dx = Primal::zeros();
        let mut rc = [0.0; MAX_CON];
        let (mut dw_a, mut dl_a) = ([0.0; MAX_CON], [0.0; MAX_CON]);
        let (mut dw, mut dl) = ([0.0; MAX_CON], [0.0; MAX_CON]);
        for it in 0..MAX_ITER {
            self.update_local(&x, &mut loc);
            // Residuals: constraints and stationarity of the Lagrangian.
            self.values(&lay, &x, &loc, &mut g);
            pr.refresh(m);
            let (w, lam) = (&pr.w, &pr.lam);
            for k in 0..m {
                rp[k] = g[k] + w[k];
            }
            for i in 0..self.n {
                rd.f[i] = self.p[i] * x.f[i] + self.a[i].tr_mul(&self.c);
            }
            rd.s = self.c * 2.0;
            self.add_jt(&lay, &loc, lam, &mut rd);
            let rd_max = rd.f[..self.n].iter().fold(rd.s.amax(), |a, v| a.max(v.amax()));
            let mu = (0..m).map(|k| w[k] * lam[k]).sum::<f64>() / m as f64;
            let rp_max = rp[..m].iter().fold(0.0, |a: f64, r| a.max(r.abs()));
            if !(mu.is_finite() && rp_max.is_finite() && rd_max.is_finite()) {
                return None;
            }
            let finish = |it: u32| {
                let nu = Vector3::from_fn(|j, _| self.c[j] - lam[lay.sp + 2 * j + 1]);
                let mut f = [Vector2::zeros(); MAX_THRUSTERS];
                f[..self.n].copy_from_slice(&x.f[..self.n]);
                QcqpSolution { f, nu, iterations: it }
            };
            if mu < TOL * c_scale && rp_max < TOL && rd_max < TOL * c_scale {
                return Some(finish(it));
            }
            // The best iterate so far by its worst scaled residual: returned
            // should the iteration stall with its complementarity at rounding
            // level (the Newton matrix then carries λ/w ratios near 1e20 and the
            // stationarity residual stops falling). Only an iterate within
            // LOOSE can be returned, so only those are kept.
            let merit = rp_max.max(mu / c_scale).max(rd_max / c_scale);
            if merit <= LOOSE && best.as_ref().is_none_or(|b: &(f64, QcqpSolution)| merit < b.0) {
                best = Some((merit, finish(it)));
            }
            // Cycle detection (STUCK_GAIN).
            if merit < STUCK_GAIN * lowest {
                (lowest, since) = (merit, 0);
            } else {
                since += 1;
            }
            let stuck = since >= STUCK_AFTER;
            if polish
                && it > 0
                && let Some(sol) = self.polish(&lay, &x, &pr, it, &mut memo)
            {
                return Some(sol);
            }
            if !self.factor(&lay, &loc, &pr, &mut nt) {
                break;
            }
            let mut direction = |rc: &[f64; MAX_CON],
                                 dx: &mut Primal,
                                 dw: &mut [f64; MAX_CON],
                                 dl: &mut [f64; MAX_CON],
                                 refine: bool| {
                self.direction(&lay, &loc, &nt, &rd, &rp, &pr, rc, &mut work, dx, dw, dl, refine)
            };
            // The largest step keeping every w and λ non-negative, capped at
            // 1/STEP_FRACTION: the reciprocal of the largest fall per unit
            // step, −Δw_k/w_k or −Δλ_k/λ_k (one division, not 2m).
            // Four running maxima, so that the loop is not one chain of
            // dependent `max`es.
            let max_step = |dw: &[f64; MAX_CON], dl: &[f64; MAX_CON]| -> f64 {
                let mut fall = [STEP_FRACTION; 4];
                let chunks = dw[..m]
                    .chunks_exact(4)
                    .zip(dl[..m].chunks_exact(4))
                    .zip(pr.iw[..m].chunks_exact(4).zip(pr.il[..m].chunks_exact(4)));
                for ((dw4, dl4), (iw4, il4)) in chunks {
                    for j in 0..4 {
                        fall[j] = fall[j].max(-dw4[j] * iw4[j]).max(-dl4[j] * il4[j]);
                    }
                }
                for k in (m - m % 4)..m {
                    fall[0] = fall[0].max(-dw[k] * pr.iw[k]).max(-dl[k] * pr.il[k]);
                }
                1.0 / fall[0].max(fall[1]).max(fall[2].max(fall[3]))
            };
            for k in 0..m {
                rc[k] = w[k] * lam[k];
            }
            if !direction(&rc, &mut dx, &mut dw_a, &mut dl_a, false) {
                break;
            }
            let a_aff = max_step(&dw_a, &dl_a).min(1.0);
            let mu_aff = (0..m).map(|k| (w[k] + a_aff * dw_a[k]) * (lam[k] + a_aff * dl_a[k])).sum::<f64>() / m as f64;
            let mut sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
            let infeasibility = rp_max.max(rd_max / c_scale) * c_scale;
            if mu < CENTRAL * infeasibility && infeasibility > CENTRAL_ABOVE * c_scale {
                sigma = sigma.max((CENTRAL * infeasibility / mu).min(0.5));
            }
            if stuck {
                sigma = sigma.max(0.5);
            }
            for k in 0..m {
                rc[k] = w[k] * lam[k] + dw_a[k] * dl_a[k] - sigma * mu;
            }
            if !direction(&rc, &mut dx, &mut dw, &mut dl, true) {
                break;
            }
            let tau = (1.0 - mu / c_scale).clamp(STEP_FRACTION, STEP_FRACTION_MAX);
            let mut alpha = (tau * max_step(&dw, &dl)).min(1.0);
            if stuck {
                alpha *= 0.5;
            }
            for i in 0..self.n {
                x.f[i] += dx.f[i] * alpha;
            }
            x.s += dx.s * alpha;
            for k in 0..m {
                pr.w[k] += alpha * dw[k];
                pr.lam[k] += alpha * dl[k];
            }
        }
        best.map(|b| b.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    /// A random problem on four thrusters: two half-planes and a disc each,
    /// and a power limit.
    fn problem(rng: &mut StdRng) -> Qcqp {
        let mut q = Qcqp {
            n: 4,
            a: [Matrix3x2::zeros(); MAX_THRUSTERS],
            p: [1.0; MAX_THRUSTERS],
            c: Vector3::repeat(1e4),
            b: Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)),
            lin: [HalfPlane { thruster: 0, a: Vector2::zeros(), r: 0.0 }; MAX_LIN],
            n_lin: 0,
            disc: [None; MAX_THRUSTERS],
            power: None,
        };
        let mut pw = [0.0; MAX_THRUSTERS];
        for i in 0..4 {
            q.a[i] = Matrix3x2::from_fn(|_, _| rng.random_range(-1.0..1.0));
            q.p[i] = rng.random_range(0.5..2.0);
            q.disc[i] = Some(rng.random_range(0.3..1.0));
            pw[i] = rng.random_range(0.1..1.0);
            for _ in 0..2 {
                let ang: f64 = rng.random_range(-3.0..3.0);
                q.lin[q.n_lin] = HalfPlane { thruster: i, a: Vector2::new(ang.cos(), ang.sin()), r: 0.1 };
                q.n_lin += 1;
            }
        }
        q.power = Some((pw, 1.5));
        q
    }

    /// `∇g_k` in the unknowns `(f_1, …, f_4, s⁺)`, from the constraint
    /// definitions.
    fn gradient(q: &Qcqp, lay: &Layout, x: &Primal, k: usize) -> DVector<f64> {
        let mut g = DVector::zeros(11);
        if k < q.n_lin {
            let h = &q.lin[k];
            g[2 * h.thruster] = h.a.x;
            g[2 * h.thruster + 1] = h.a.y;
        } else if k < lay.sp {
            let i = (0..4).find(|&i| lay.disc[i] == k).unwrap();
            let t = q.disc[i].unwrap();
            g[2 * i] = x.f[i].x / t;
            g[2 * i + 1] = x.f[i].y / t;
        } else if k < lay.sp + 6 {
            let j = (k - lay.sp) / 2;
            g[8 + j] = -1.0;
            if (k - lay.sp) % 2 == 1 {
                for i in 0..4 {
                    g[2 * i] = -q.a[i][(j, 0)];
                    g[2 * i + 1] = -q.a[i][(j, 1)];
                }
            }
        } else {
            let (pw, _) = q.power.unwrap();
            for i in 0..4 {
                let d = phi(&x.f[i]).1 * pw[i];
                g[2 * i] = d.x;
                g[2 * i + 1] = d.y;
            }
        }
        g
    }

    /// The iteration's start moved toward the least-norm forces keeps every
    /// constraint the caller's start holds strictly: from zero forces toward
    /// random targets up to three times the discs' radii, every half-plane,
    /// disc and the power hold at the start, and the start has moved. Control:
    /// the targets themselves break some constraint in most cases.
    #[test]
    fn the_start_toward_the_least_norm_forces_stays_inside() {
        let mut rng = StdRng::seed_from_u64(12);
        let (mut moved, mut targets_outside) = (0, 0);
        for _ in 0..500 {
            let q = problem(&mut rng);
            let lay = q.layout();
            let z = [Vector2::zeros(); MAX_THRUSTERS];
            let mut target = [Vector2::zeros(); MAX_THRUSTERS];
            for t in &mut target[..4] {
                *t = Vector2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            }
            let inside = |f: &[Vector2<f64>; MAX_THRUSTERS]| {
                let mut x = Primal::zeros();
                x.f = *f;
                let mut g = [0.0; MAX_CON];
                q.values(&lay, &x, &q.local(&x), &mut g);
                // Half-planes, discs and the power (not the demand rows).
                (0..lay.sp).chain(lay.power).all(|k| g[k] < 0.0)
            };
            assert!(inside(&z));
            let start = q.toward(&z, &target);
            assert!(inside(&start), "start {start:?} toward {target:?}");
            moved += usize::from(start[..4].iter().any(|f| f.norm() > 1e-3));
            targets_outside += usize::from(!inside(&target));
        }
        assert!(moved > 400, "the start moved in {moved} of 500 cases");
        assert!(targets_outside > 400, "the targets broke a constraint in {targets_outside} of 500 cases");
    }

    /// The block-wise Newton direction (2 × 2 per thruster, 4 × 4
    /// capacitance, the near-active multipliers refined) equals the direction
    /// from the dense Newton matrix `∇²L + Σ (λ/w) ∇g ∇gᵀ` assembled from the
    /// constraint definitions and solved by LU, at random points with
    /// multipliers and slacks over six decades (and `λ⁺ + λ⁻ = 2c`, which the
    /// iteration keeps). Control: the dense direction
    /// without the power's rank-one term differs, so the comparison can fail.
    #[test]
    fn the_block_newton_step_is_the_dense_one() {
        let mut rng = StdRng::seed_from_u64(11);
        let mut control_fails = 0;
        for case in 0..200 {
            let q = problem(&mut rng);
            let lay = q.layout();
            let m = lay.m;
            let mut x = Primal::zeros();
            for i in 0..4 {
                x.f[i] = Vector2::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
            }
            x.s = Vector3::from_fn(|_, _| rng.random_range(0.0..1.0));
            let mut w = [0.0; MAX_CON];
            let mut lam = [0.0; MAX_CON];
            let mut rc = [0.0; MAX_CON];
            for k in 0..m {
                w[k] = 10f64.powf(rng.random_range(-3.0..1.0));
                lam[k] = 10f64.powf(rng.random_range(-3.0..3.0));
            }
            // The iteration keeps λ⁺_j + λ⁻_j = 2c_j (stationarity in s⁺).
            for j in 0..3 {
                let share = rng.random_range(1e-6..1.0);
                lam[lay.sp + 2 * j] = 2.0 * q.c[j] * share;
                lam[lay.sp + 2 * j + 1] = 2.0 * q.c[j] * (1.0 - share);
            }
            for k in 0..m {
                rc[k] = w[k] * lam[k] * rng.random_range(0.0..1.0);
            }
            let loc = q.local(&x);
            let mut g = [0.0; MAX_CON];
            q.values(&lay, &x, &loc, &mut g);
            let mut rp = [0.0; MAX_CON];
            for k in 0..m {
                rp[k] = g[k] + w[k];
            }
            let mut rd = Primal::zeros();
            for i in 0..4 {
                rd.f[i] = q.p[i] * x.f[i] + q.a[i].tr_mul(&q.c);
            }
            rd.s = q.c * 2.0;
            q.add_jt(&lay, &loc, &lam, &mut rd);
            let mut pr = Pairs { w, lam, iw: [0.0; MAX_CON], il: [0.0; MAX_CON] };
            pr.refresh(m);
            let mut nt = Newton::new();
            assert!(q.factor(&lay, &loc, &pr, &mut nt));
            let (mut dw, mut dl) = ([0.0; MAX_CON], [0.0; MAX_CON]);
            let mut dx = Primal::zeros();
            assert!(q.direction(
                &lay,
                &loc,
                &nt,
                &rd,
                &rp,
                &pr,
                &rc,
                &mut Work::new(),
                &mut dx,
                &mut dw,
                &mut dl,
                true
            ));

            // Dense reference.
            let dense = |with_power: bool| {
                let mut h = DMatrix::zeros(11, 11);
                let (pw, _) = q.power.unwrap();
                for i in 0..4 {
                    let t = q.disc[i].unwrap();
                    let mut blk = Matrix2::identity() * (q.p[i] + lam[lay.disc[i]] / t);
                    if with_power {
                        blk += phi(&x.f[i]).2 * (lam[lay.power.unwrap()] * pw[i]);
                    }
                    for r in 0..2 {
                        for c in 0..2 {
                            h[(2 * i + r, 2 * i + c)] += blk[(r, c)];
                        }
                    }
                }
                let mut rhs = DVector::zeros(11);
                for i in 0..4 {
                    rhs[2 * i] = -rd.f[i].x;
                    rhs[2 * i + 1] = -rd.f[i].y;
                }
                for j in 0..3 {
                    rhs[8 + j] = -rd.s[j];
                }
                for k in 0..m {
                    let gk = gradient(&q, &lay, &x, k);
                    if with_power || Some(k) != lay.power {
                        h += &gk * gk.transpose() * (lam[k] / w[k]);
                    }
                    rhs -= &gk * ((lam[k] * rp[k] - rc[k]) / w[k]);
                }
                let d = h.lu().solve(&rhs).unwrap();
                let dl_ref: Vec<f64> = (0..m)
                    .map(|k| {
                        let dwk = -rp[k] - gradient(&q, &lay, &x, k).dot(&d);
                        (-rc[k] - lam[k] * dwk) / w[k]
                    })
                    .collect();
                (d, dl_ref)
            };
            let (d, dl_ref) = dense(true);
            let mine = DVector::from_fn(11, |r, _| if r < 8 { dx.f[r / 2][r % 2] } else { dx.s[r - 8] });
            let err = (&mine - &d).amax() / (1.0 + d.amax());
            assert!(err < 1e-7, "case {case}: direction differs by {err:e}\n{mine}\n{d}");
            for k in 0..m {
                let e = (dl[k] - dl_ref[k]).abs() / (1.0 + dl_ref[k].abs() + lam[k]);
                assert!(e < 1e-6, "case {case}: multiplier {k} step {} vs {}", dl[k], dl_ref[k]);
            }
            let (d_np, _) = dense(false);
            if (&mine - &d_np).amax() / (1.0 + d.amax()) > 1e-4 {
                control_fails += 1;
            }
        }
        // Where the power multiplier is tiny its term barely matters.
        assert!(control_fails > 100, "the power term mattered in {control_fails} of 200 cases");
    }

    /// The crossover's certificate accepts the right active set, and no
    /// guess yields a point other than the optimum. On 400 random problems
    /// (demands scaled by 0.2 to 3), those whose optimum (the iteration's,
    /// without the crossover) leaves the power slack and no thruster with
    /// three constraints active: the active set read off that optimum yields
    /// a certified candidate whose forces agree with the iteration's to 1e-5.
    /// (The set is read to 1e-5, half-planes and discs that near their
    /// boundary and demand rows met that closely, or by the sign of their
    /// excess: the iteration stops with `λ_k w_k` up to 1e-10 × (1 + c), so an
    /// active constraint's slack can be 1e-6.) Controls: wrong guesses, the
    /// right set with one active constraint dropped, with one half-plane 1e-3
    /// inside added, or with a clearly unmet row (1e-3 off), or all of them,
    /// taken as met. Each is either refused or (a row without forces free to
    /// meet it is made unmet in place) repaired to the optimum itself. The
    /// rows taken as met all at once leave too few forces free to meet them,
    /// which a certificate that trusted Newton's last iterate would pass. The
    /// adds must all be refused, the drops almost all (a constraint active
    /// with a zero multiplier could be dropped rightly; none of this set's
    /// are).
    #[test]
    fn the_crossover_certifies_the_right_active_set_only() {
        let mut rng = StdRng::seed_from_u64(13);
        let (mut checked, mut vertices, mut drops, mut drops_refused, mut adds, mut adds_refused, mut rows) =
            (0, 0, 0, 0, 0, 0, 0);
        for _ in 0..400 {
            let mut q = problem(&mut rng);
            q.b *= rng.random_range(0.2..3.0);
            let Some(opt) = q.iterate(&[Vector2::zeros(); MAX_THRUSTERS], false) else { continue };
            let f = opt.f;
            let (pw, cap) = q.power.unwrap();
            if power_sum(4, &pw, &f) > cap - 1e-6 {
                continue;
            }
            let mut g = Guess {
                lines: [[0; 2]; MAX_THRUSTERS],
                n_lines: [0; MAX_THRUSTERS],
                disc: [false; MAX_THRUSTERS],
                row: [0; 3],
            };
            let mut ok = true;
            for (k, h) in q.lin[..q.n_lin].iter().enumerate() {
                if h.a.dot(&f[h.thruster]) - h.r > -1e-5 {
                    let i = h.thruster;
                    ok &= g.n_lines[i] < 2;
                    if g.n_lines[i] < 2 {
                        g.insert(i, k);
                    }
                }
            }
            for i in 0..4 {
                g.disc[i] = f[i].norm() > q.disc[i].unwrap() - 1e-5;
                ok &= g.n_lines[i] + usize::from(g.disc[i]) <= 2;
            }
            if !ok {
                continue;
            }
            let mut produced = Vector3::zeros();
            for i in 0..4 {
                produced += q.a[i] * f[i];
            }
            for j in 0..3 {
                let excess = produced[j] - q.b[j];
                g.row[j] = if excess.abs() <= 1e-5 { 0 } else { excess.signum() as i8 };
            }
            let mut x = Primal::zeros();
            x.f = f;
            let mut nu = opt.nu;
            let mut right = g;
            let got = q.candidate(&mut right, &x, &mut nu);
            let got = match got {
                Ok(v) => v,
                Err(e) => panic!("the optimum's active set was refused ({e:?}): rows {:?}", g.row),
            };
            for i in 0..4 {
                assert!((got[i] - f[i]).norm() < 1e-5, "{} vs {}", got[i], f[i]);
            }
            checked += 1;
            vertices += (0..4).filter(|&i| g.n_lines[i] + usize::from(g.disc[i]) == 2).count();
            // Controls: every wrong guess is refused or repaired to the optimum.
            let wrong_guess = |mut wrong: Guess| -> bool {
                let mut nu = opt.nu;
                match q.candidate(&mut wrong, &x, &mut nu) {
                    Ok(got) => {
                        for i in 0..4 {
                            assert!((got[i] - f[i]).norm() < 1e-5, "a wrong guess certified {} for {}", got[i], f[i]);
                        }
                        false
                    }
                    Err(_) => true,
                }
            };
            // Drop each active constraint in turn.
            for i in 0..4 {
                for q_drop in 0..g.n_lines[i] + usize::from(g.disc[i]) {
                    let mut wrong = g;
                    wrong.remove(i, if q_drop < g.n_lines[i] { g.lines[i][q_drop] } else { usize::MAX });
                    drops += 1;
                    drops_refused += usize::from(wrong_guess(wrong));
                }
            }
            // Add a clearly inactive half-plane where there is room.
            for (k, h) in q.lin[..q.n_lin].iter().enumerate() {
                let i = h.thruster;
                if h.a.dot(&f[i]) - h.r < -1e-3 && g.n_lines[i] + usize::from(g.disc[i]) < 2 {
                    let mut wrong = g;
                    wrong.insert(i, k);
                    adds += 1;
                    adds_refused += usize::from(wrong_guess(wrong));
                }
            }
            // Take a clearly unmet row as met, and every row.
            let mut all_met = g;
            for j in 0..3 {
                if (produced[j] - q.b[j]).abs() > 1e-3 {
                    let mut wrong = g;
                    wrong.row[j] = 0;
                    rows += 1;
                    wrong_guess(wrong);
                    all_met.row[j] = 0;
                }
            }
            if all_met != g {
                wrong_guess(all_met);
            }
        }
        assert!(checked > 300 && vertices > 400 && rows > 200, "{checked} problems, {vertices} vertices, {rows} rows");
        assert!(adds > 1000 && adds_refused == adds, "{adds_refused} of {adds} adds refused");
        // A drop of a constraint whose multiplier is zero (degenerate) may be
        // certified; random problems have almost none.
        assert!(drops > 1000 && drops_refused * 100 >= drops * 98, "{drops_refused} of {drops} drops refused");
    }
}
