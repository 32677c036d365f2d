//! DP station keeping of the drilling rig: the 3-DOF PD/PID of keel-control
//! (eq. (44), gains by eq. (46)) closing the loop around the full 6-DOF rig
//! of keel-models (eq. (33)–(34)) in an irrotational current (eq. (38)–(40)).
//!
//! The controller sees `η₃ = [x, y, ψ]` and `ν₃ = [u, v, r]` taken from the
//! 6-DOF state; its body force `τ₃ = [X, Y, N]` is applied to the rig either
//! at the centre of origin CO or — as the rig's thrusters do — at a depth
//! `z_t` below CO. For horizontal thrusters all at the same `z_t`, whatever the
//! allocation, `r × F` summed over the thrusters gives
//! `τ₆ = [X, Y, 0, −z_t Y, z_t X, N]`: roll moment `K = −z_t Y`, pitch moment
//! `M = z_t X`.
//!
//! [`ThrusterDp`] closes the same loop through the rig's four azimuths with
//! keel-allocation's [`ThrusterDrive`]: the demanded `τ₃` is allocated
//! (pseudo-inverse, eq. (55)–(56), or the constrained allocator), the
//! revolutions `n_i` and angles `α_i` pass through each thruster's lag and
//! rate limits, and the 6-DOF force is rebuilt as `Σ [F_i; r_i × F_i]`
//! (eq. (47)–(49)). Set-points may change during the run (smoothed by the
//! third-order reference model of keel-control) and a thruster may fail.
//!
//! Both loops are configured by the one [`ThrusterConfig`] (what
//! `cargo xtask sim dp` parses); each step yields a typed sample
//! ([`PointSample`], [`ThrusterSample`]) handed to a [`Sink`], and both
//! summarize with the same [`DpMetrics`].

use crate::{Runner, Sample, SimError, Sink};
use keel_allocation::{AllocationError, Allocator, Constrained, MAX_THRUSTERS, PseudoInverse, ThrusterDrive};
use keel_control::reference::ReferenceModel3;
use keel_control::{
    ControlError,
    dp::{DpGains, DpPid},
};
use keel_math::integrate::{Method, try_step};
use keel_models::thruster::{ThrusterError, ThrusterLayout};
use keel_models::{error::ModelError, rig::Rig};
use nalgebra::{SVector, Vector3, Vector6};
use std::borrow::Cow;

/// Errors of the DP scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DpError {
    /// The rig model refused an input.
    #[error("rig model: {0}")]
    Model(#[from] ModelError),
    /// The controller refused its configuration.
    #[error("controller: {0}")]
    Control(#[from] ControlError),
    /// Timing or recording failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The thrust allocation refused its layout or a demand.
    #[error("allocation: {0}")]
    Allocation(#[from] AllocationError),
    /// A thruster (actuator) refused a command or its configuration.
    #[error("thruster: {0}")]
    Thruster(#[from] ThrusterError),
    /// A configuration value that cannot be used, naming its key.
    #[error("key `{key}`: {problem}")]
    Config {
        /// The configuration key, e.g. `failure.thruster`.
        key: String,
        /// What is wrong with it.
        problem: String,
    },
}

fn config_error(key: &str, problem: impl Into<String>) -> DpError {
    DpError::Config { key: key.into(), problem: problem.into() }
}

/// Where `τ₃` acts on the rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThrustPoint {
    /// At CO: `τ₆ = [X, Y, 0, 0, 0, N]`.
    Origin,
    /// At depth `z_t` (m, positive down) below CO: `τ₆ = [X, Y, 0, −z_t Y, z_t X, N]`.
    Depth(f64),
}

impl ThrustPoint {
    /// The 6-DOF generalized force (N, N·m) of body `τ₃`.
    pub fn tau6(&self, tau3: &Vector3<f64>) -> Vector6<f64> {
        let z = match self {
            ThrustPoint::Origin => 0.0,
            ThrustPoint::Depth(z) => *z,
        };
        Vector6::new(tau3[0], tau3[1], 0.0, -z * tau3[1], z * tau3[0], tau3[2])
    }
}

/// The closed DP loop: rig, controller, current, thrust point and the
/// 12-state `x = [η; ν]` (NED position and Euler angles; body velocities).
#[derive(Debug, Clone)]
pub struct DpLoop {
    rig: Rig,
    pid: DpPid,
    current_n: Vector3<f64>,
    thrust: ThrustPoint,
    setpoint: Vector3<f64>,
    x: SVector<f64, 12>,
    tau3: Vector3<f64>,
}

impl DpLoop {
    /// A loop starting at rest at `eta0` (6-DOF), holding `setpoint = [x, y, ψ]`
    /// (NED; m, m, rad) in the NED current `current_n` (m/s). The controller's
    /// sample time is the loop's step.
    pub fn new(
        rig: Rig,
        pid: DpPid,
        current_n: Vector3<f64>,
        thrust: ThrustPoint,
        setpoint: Vector3<f64>,
        eta0: Vector6<f64>,
    ) -> Self {
        let mut x = SVector::<f64, 12>::zeros();
        x.fixed_rows_mut::<6>(0).copy_from(&eta0);
        Self { rig, pid, current_n, thrust, setpoint, x, tau3: Vector3::zeros() }
    }

    /// One sample: the controller computes `τ₃` from the current state; the
    /// rig is advanced by one RK4 step of length `h` with `τ` held.
    ///
    /// # Errors
    /// [`DpError::Model`] if the rig refuses the state (non-finite, gimbal
    /// lock); [`DpError::Control`] if the controller is handed a non-finite
    /// sample (its state is then unchanged).
    pub fn step(&mut self) -> Result<(), DpError> {
        let eta3 = Vector3::new(self.x[0], self.x[1], self.x[5]);
        let nu3 = Vector3::new(self.x[6], self.x[7], self.x[11]);
        self.tau3 = self.pid.update(&eta3, &nu3, &self.setpoint, &Vector3::zeros())?;
        let tau6 = self.thrust.tau6(&self.tau3);
        let (rig, current) = (&self.rig, &self.current_n);
        self.x = try_step(Method::Rk4, |_, s| rig.state_derivative(s, &tau6, current), 0.0, &self.x, self.pid.h())?;
        Ok(())
    }

    /// The 12-state `[η; ν]`.
    pub fn state(&self) -> &SVector<f64, 12> {
        &self.x
    }

    /// The last commanded `τ₃` (N, N, N·m).
    pub fn tau3(&self) -> &Vector3<f64> {
        &self.tau3
    }
}

crate::sample! {
    /// One step of the τ-at-a-point loop ([`DpLoop`]), at the end of the
    /// step `t = (k + 1) h`: the 6-DOF pose (NED position, Euler angles) and
    /// the commanded `τ₃` (body frame).
    pub struct PointSample {
        /// Time at the end of the step (s).
        t: "s",
        /// North position x (m).
        x: "m",
        /// East position y (m).
        y: "m",
        /// Down position z (m).
        z: "m",
        /// Roll φ (rad).
        phi: "rad",
        /// Pitch θ (rad).
        theta: "rad",
        /// Heading ψ (rad, unwrapped).
        psi: "rad",
        /// Surge force X (N).
        tau_x ("X"): "N",
        /// Sway force Y (N).
        tau_y ("Y"): "N",
        /// Yaw moment N (N·m).
        tau_n ("N"): "N m",
    }
}

/// Station-keeping metrics, written once for both DP loops: position and
/// heading errors relative to what the PID was asked to hold, and the roll
/// and pitch the thrust's lever arm induces. RMS values are over every step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DpMetrics {
    /// RMS of the horizontal position error `√(e_x² + e_y²)` (m).
    pub position_error_rms: f64,
    /// Largest horizontal position error (m).
    pub position_error_max: f64,
    /// RMS of the heading error (rad).
    pub heading_error_rms: f64,
    /// Largest |heading error| (rad).
    pub heading_error_max: f64,
    /// RMS of roll (rad).
    pub roll_rms: f64,
    /// Largest |roll| (rad).
    pub roll_max: f64,
    /// RMS of pitch (rad).
    pub pitch_rms: f64,
    /// Largest |pitch| (rad).
    pub pitch_max: f64,
}

/// Running sums behind [`DpMetrics`], one step at a time.
#[derive(Debug, Clone, Copy, Default)]
struct MetricsTally {
    n: usize,
    s_pos: f64,
    s_psi: f64,
    s_roll: f64,
    s_pitch: f64,
    m: DpMetrics,
}

impl MetricsTally {
    /// Adds one step: NED error `e = [e_x, e_y, e_ψ]` and the 12-state `x`.
    fn add(&mut self, e: &Vector3<f64>, x: &SVector<f64, 12>) {
        let pe = e[0].hypot(e[1]);
        self.n += 1;
        self.s_pos += pe * pe;
        self.s_psi += e[2] * e[2];
        self.s_roll += x[3] * x[3];
        self.s_pitch += x[4] * x[4];
        let m = &mut self.m;
        m.position_error_max = m.position_error_max.max(pe);
        m.heading_error_max = m.heading_error_max.max(e[2].abs());
        m.roll_max = m.roll_max.max(x[3].abs());
        m.pitch_max = m.pitch_max.max(x[4].abs());
    }

    fn finish(&self) -> DpMetrics {
        let n = self.n.max(1) as f64;
        DpMetrics {
            position_error_rms: (self.s_pos / n).sqrt(),
            heading_error_rms: (self.s_psi / n).sqrt(),
            roll_rms: (self.s_roll / n).sqrt(),
            pitch_rms: (self.s_pitch / n).sqrt(),
            ..self.m
        }
    }
}

/// Summary of a τ-at-a-point run.
#[derive(Debug, Clone)]
pub struct DpRun {
    /// Station-keeping metrics (errors relative to the set-point).
    pub metrics: DpMetrics,
    /// The final 12-state.
    pub final_state: SVector<f64, 12>,
}

/// Runs `lp` for `duration` seconds, handing each step's sample to `sink`.
///
/// # Errors
/// [`DpError::Sim`] for a bad duration or a failing sink, [`DpError::Model`]
/// if the rig fails.
pub fn run(mut lp: DpLoop, duration: f64, sink: &mut impl Sink<PointSample>) -> Result<DpRun, DpError> {
    let runner = Runner::new(lp.pid.h(), duration)?;
    let h = runner.h();
    let mut tally = MetricsTally::default();
    runner.try_run((), |k, _, _| -> Result<(), DpError> {
        lp.step()?;
        let x = lp.state();
        let tau = lp.tau3();
        sink.record(&PointSample {
            t: (k + 1) as f64 * h,
            x: x[0],
            y: x[1],
            z: x[2],
            phi: x[3],
            theta: x[4],
            psi: x[5],
            tau_x: tau[0],
            tau_y: tau[1],
            tau_n: tau[2],
        })?;
        let e = keel_control::dp::error_ned(&Vector3::new(x[0], x[1], x[5]), &lp.setpoint);
        tally.add(&e, x);
        Ok(())
    })?;
    Ok(DpRun { metrics: tally.finish(), final_state: *lp.state() })
}

// ---------------------------------------------------------------------------
// Through the thrusters.
// ---------------------------------------------------------------------------

/// Which thrust allocator turns `τ₃` into thruster commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AllocatorKind {
    /// Unconstrained weighted pseudo-inverse, eq. (55)–(56) (limits enforced
    /// only by the actuator's clamp on `n`).
    PseudoInverse,
    /// Thrust limits `|F_i| ≤ F_max,i` as second-order cones
    /// ([`Constrained::solve`]): keel-allocation's specialised interior-point
    /// method, which answers every finite demand (clarabel is only its
    /// optional test reference, never a fallback).
    Constrained,
}

impl AllocatorKind {
    /// The allocator for `layout`, equal weights.
    ///
    /// # Errors
    /// As [`PseudoInverse::unweighted`] and [`Constrained::new`].
    pub fn build(self, layout: &ThrusterLayout) -> Result<Box<dyn Allocator + Send>, AllocationError> {
        Ok(match self {
            AllocatorKind::PseudoInverse => Box::new(PseudoInverse::unweighted(layout)?),
            AllocatorKind::Constrained => Box::new(Constrained::new(layout, &vec![1.0; layout.len()])?),
        })
    }
}

/// The TOML names of keel-math's [`Method`] (`euler`, `rk4`), for serde.
#[allow(dead_code, reason = "a serde remote definition: its variants mirror Method's and are never built")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(remote = "Method", rename_all = "kebab-case")]
enum MethodKey {
    Euler,
    Rk4,
}

/// A set-point change: from `time` (s) on, hold `setpoint = [x, y, ψ]` (NED; m, m, rad).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointChange {
    /// When the new set-point is commanded (s).
    pub time: f64,
    /// The new `[x, y, ψ]` (m, m, rad).
    pub setpoint: [f64; 3],
}

/// A thruster failure: from `time` (s) on, thruster `thruster` (1-based, the
/// layout's numbering) produces no thrust, and the allocator re-plans
/// without it ([`Allocator::fail`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Failure {
    /// When it fails (s).
    pub time: f64,
    /// Which thruster (1-based).
    pub thruster: usize,
}

/// The one DP configuration (TOML/serde), what `cargo xtask sim dp` parses:
/// every key has a default, so an empty file is the default scenario: the
/// printed rig (`exam2018`) with its four azimuths
/// (`ThrusterLayout::exam2018`, 800 kN each, 2 s revolution lag, 12 °/s
/// turning), holding the origin in a 0.5 m/s current (0.4 N, 0.3 E), PID of
/// eq. (44)/(46) with natural periods 150/180/120 s and ζ = 1, constrained
/// allocation, reference model on, RK4 at h = 0.1 s for 600 s.
/// [`build`](Self::build) gives the loop through the thrusters;
/// [`point_loop`](Self::point_loop) the same rig, PID, current and start
/// with `τ₃` applied at one point.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThrusterConfig {
    /// Built-in rig dataset name (`exam2018` or `rig-full`).
    pub rig: String,
    /// Closed-loop natural periods in surge, sway, yaw (s); ω = 2π/T.
    pub periods_s: [f64; 3],
    /// Relative damping ratios in surge, sway, yaw.
    pub zeta: [f64; 3],
    /// Add integral action with `Ki = Kp diag(ω/10)`.
    pub integral: bool,
    /// NED current (m/s).
    pub current_n: [f64; 3],
    /// Thrust allocator.
    pub allocator: AllocatorKind,
    /// Time constant of each thruster's revolution lag (s); 0 for none.
    pub lag_s: f64,
    /// Smooth set-point changes with the third-order reference model.
    pub reference: bool,
    /// Reference-model periods in x, y, ψ (s); ω = 2π/T.
    pub reference_periods_s: [f64; 3],
    /// Reference-model damping ratios.
    pub reference_zeta: [f64; 3],
    /// Set-point at the start `[x, y, ψ]` (m, m, rad).
    pub setpoint: [f64; 3],
    /// Set-point changes during the run.
    pub setpoints: Vec<SetpointChange>,
    /// An optional thruster failure.
    pub failure: Option<Failure>,
    /// Initial `η = [x, y, z, φ, θ, ψ]` (m, rad); the rig starts at rest.
    pub eta0: [f64; 6],
    /// Rig integrator (`euler` or `rk4`).
    #[serde(with = "MethodKey")]
    pub integrator: Method,
    /// Sample time of controller, allocation, thrusters and integrator (s).
    pub h: f64,
    /// Duration (s).
    pub duration: f64,
}

impl Default for ThrusterConfig {
    fn default() -> Self {
        Self {
            rig: "exam2018".into(),
            periods_s: [150.0, 180.0, 120.0],
            zeta: [1.0; 3],
            integral: true,
            current_n: [0.4, 0.3, 0.0],
            allocator: AllocatorKind::Constrained,
            lag_s: 2.0,
            reference: true,
            reference_periods_s: [200.0, 200.0, 150.0],
            reference_zeta: [1.0; 3],
            setpoint: [0.0; 3],
            setpoints: Vec::new(),
            failure: None,
            eta0: [0.0; 6],
            integrator: Method::Rk4,
            h: 0.1,
            duration: 600.0,
        }
    }
}

fn omegas(key: &str, periods: [f64; 3]) -> Result<[f64; 3], DpError> {
    let mut omega = [0.0; 3];
    for (i, (w, t)) in omega.iter_mut().zip(periods).enumerate() {
        if !(t.is_finite() && t > 0.0) {
            return Err(config_error(&format!("{key}[{i}]"), format!("must be a positive period in s, got {t}")));
        }
        *w = 2.0 * std::f64::consts::PI / t;
    }
    Ok(omega)
}

fn check_zeta(key: &str, zeta: [f64; 3]) -> Result<(), DpError> {
    for (i, z) in zeta.iter().enumerate() {
        if !(z.is_finite() && *z > 0.0) {
            return Err(config_error(&format!("{key}[{i}]"), format!("must be positive, got {z}")));
        }
    }
    Ok(())
}

/// Every entry of `v` finite, else a config error naming `key[i]`.
fn finite_key(key: &str, v: &[f64]) -> Result<(), DpError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(config_error(&format!("{key}[{i}]"), format!("must be finite, got {}", v[i]))),
        None => Ok(()),
    }
}

impl ThrusterConfig {
    /// The rig and the PID of eq. (44)/(46) (`Ki = Kp diag(ω/10)` with
    /// `integral`, no thrust limits), after checking every key both loops
    /// use; errors name the key.
    fn rig_and_pid(&self) -> Result<(Rig, DpPid), DpError> {
        let rig = Rig::builtin(&self.rig).map_err(|e| config_error("rig", e.to_string()))?;
        let omega = omegas("periods_s", self.periods_s)?;
        check_zeta("zeta", self.zeta)?;
        if !(self.h.is_finite() && self.h > 0.0) {
            return Err(config_error("h", format!("must be a positive sample time in s, got {}", self.h)));
        }
        if !(self.duration.is_finite() && self.duration >= self.h) {
            return Err(config_error("duration", format!("must be at least h = {} s, got {}", self.h, self.duration)));
        }
        finite_key("current_n", &self.current_n)?;
        finite_key("setpoint", &self.setpoint)?;
        finite_key("eta0", &self.eta0)?;
        let dof3 = rig.reduce_3dof();
        let mut gains = DpGains::pole_placement(&dof3.m, &dof3.d, omega, self.zeta)?;
        if self.integral {
            gains = gains.with_integral_rule(omega)?;
        }
        let pid = DpPid::new(gains, [f64::INFINITY; 3], self.h)?;
        Ok((rig, pid))
    }

    /// The τ-at-a-point loop of this configuration: the same rig, PID,
    /// current, set-point, start pose and `h`, with the PID's `τ₃` applied at
    /// `thrust` instead of through the thrusters (the allocator, thruster,
    /// reference-model, set-point-change and failure keys are not used).
    ///
    /// # Errors
    /// [`DpError::Config`] naming the key of a bad shared value.
    pub fn point_loop(&self, thrust: ThrustPoint) -> Result<DpLoop, DpError> {
        let (rig, pid) = self.rig_and_pid()?;
        let current = Vector3::from(self.current_n);
        Ok(DpLoop::new(rig, pid, current, thrust, Vector3::from(self.setpoint), Vector6::from(self.eta0)))
    }

    /// The thruster layout the loop through the thrusters drives (the rig's
    /// four azimuths, `ThrusterLayout::exam2018`).
    pub fn layout(&self) -> ThrusterLayout {
        ThrusterLayout::exam2018()
    }

    /// Builds the loop through the thrusters this configuration describes.
    ///
    /// # Errors
    /// [`DpError::Config`] naming the key of a bad value (rig, periods,
    /// damping, current, set-points and their times, initial pose, lag,
    /// failure index or time, h, duration), [`DpError::Allocation`] if the
    /// layout cannot be allocated.
    pub fn build(&self) -> Result<ThrusterDp, DpError> {
        let (rig, pid) = self.rig_and_pid()?;
        let layout = self.layout();
        let lag = if self.lag_s == 0.0 {
            None
        } else if self.lag_s.is_finite() && self.lag_s > 0.0 {
            Some(self.lag_s)
        } else {
            return Err(config_error(
                "lag_s",
                format!("must be 0 (no lag) or a positive time in s, got {}", self.lag_s),
            ));
        };
        let allocator = self.allocator.build(&layout)?;
        let drive = ThrusterDrive::new(layout, allocator, lag)?;
        let mut setpoints = self.setpoints.clone();
        for (k, sp) in setpoints.iter().enumerate() {
            if !(sp.time.is_finite() && sp.time >= 0.0) {
                return Err(config_error(&format!("setpoints[{k}].time"), format!("must be ≥ 0 s, got {}", sp.time)));
            }
            finite_key(&format!("setpoints[{k}].setpoint"), &sp.setpoint)?;
        }
        setpoints.sort_by(|a, b| a.time.total_cmp(&b.time));
        if let Some(f) = self.failure {
            if f.thruster == 0 || f.thruster > drive.len() {
                return Err(config_error(
                    "failure.thruster",
                    format!("must be 1 to {} (1-based), got {}", drive.len(), f.thruster),
                ));
            }
            if !(f.time.is_finite() && f.time >= 0.0) {
                return Err(config_error("failure.time", format!("must be ≥ 0 s, got {}", f.time)));
            }
        }
        let reference = if self.reference {
            let w = omegas("reference_periods_s", self.reference_periods_s)?;
            check_zeta("reference_zeta", self.reference_zeta)?;
            let start = [self.eta0[0], self.eta0[1], self.eta0[5]];
            Some(ReferenceModel3::new(w, self.reference_zeta, self.h, start)?)
        } else {
            None
        };
        let mut x = SVector::<f64, 12>::zeros();
        x.fixed_rows_mut::<6>(0).copy_from(&Vector6::from(self.eta0));
        let setpoint = Vector3::from(self.setpoint);
        Ok(ThrusterDp {
            rig,
            pid,
            current_n: Vector3::from(self.current_n),
            drive,
            reference,
            method: self.integrator,
            setpoints,
            next_setpoint: 0,
            failure: self.failure,
            setpoint,
            eta_d: setpoint,
            eta_d_dot: Vector3::zeros(),
            x,
            k: 0,
            tau3: Vector3::zeros(),
            tau6: Vector6::zeros(),
        })
    }
}

/// The drive of the thruster loop: either allocator, chosen by the config.
pub type Drive = ThrusterDrive<Box<dyn Allocator + Send>>;

/// The DP loop through the thrusters: reference model, PID, allocation,
/// thruster dynamics and the 6-DOF rig, one sample per [`step`](Self::step).
#[derive(Debug)]
pub struct ThrusterDp {
    rig: Rig,
    pid: DpPid,
    current_n: Vector3<f64>,
    drive: Drive,
    reference: Option<ReferenceModel3>,
    method: Method,
    setpoints: Vec<SetpointChange>,
    next_setpoint: usize,
    failure: Option<Failure>,
    setpoint: Vector3<f64>,
    eta_d: Vector3<f64>,
    eta_d_dot: Vector3<f64>,
    x: SVector<f64, 12>,
    k: u64,
    tau3: Vector3<f64>,
    tau6: Vector6<f64>,
}

impl ThrusterDp {
    /// One sample at `t = k h`: apply due set-point changes and the failure,
    /// advance the reference model, compute `τ₃` (PID on `η − η_d`, feed-forward
    /// of `η̇_d` in the damping term), allocate, step the thrusters, and
    /// advance the rig by `h` with the thrusters' `τ₆` held.
    ///
    /// # Errors
    /// [`DpError::Model`] if the rig refuses the state, [`DpError::Allocation`]
    /// from the drive (its allocator or a thruster).
    pub fn step(&mut self) -> Result<(), DpError> {
        let h = self.pid.h();
        let t = self.k as f64 * h;
        while let Some(sp) = self.setpoints.get(self.next_setpoint) {
            if sp.time > t + 1e-9 * h {
                break;
            }
            self.setpoint = Vector3::from(sp.setpoint);
            self.next_setpoint += 1;
        }
        if let Some(f) = self.failure
            && f.time <= t + 1e-9 * h
        {
            self.drive.fail(f.thruster - 1)?;
            self.failure = None;
        }
        match &mut self.reference {
            Some(rm) => {
                let (p, v, _) = rm.update(&self.setpoint)?;
                self.eta_d = p;
                self.eta_d_dot = v;
            }
            None => self.eta_d = self.setpoint,
        }
        let eta3 = Vector3::new(self.x[0], self.x[1], self.x[5]);
        let nu3 = Vector3::new(self.x[6], self.x[7], self.x[11]);
        self.tau3 = self.pid.update(&eta3, &nu3, &self.eta_d, &self.eta_d_dot)?;
        self.tau6 = self.drive.apply(&self.tau3, h)?;
        let (rig, current, tau6) = (&self.rig, &self.current_n, &self.tau6);
        self.x = try_step(self.method, |_, s| rig.state_derivative(s, tau6, current), t, &self.x, h)?;
        self.k += 1;
        Ok(())
    }

    /// Time at the end of the last step (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.pid.h()
    }

    /// The 12-state `[η; ν]`.
    pub fn state(&self) -> &SVector<f64, 12> {
        &self.x
    }

    /// The set-point in force `[x, y, ψ]` (m, m, rad).
    pub fn setpoint(&self) -> &Vector3<f64> {
        &self.setpoint
    }

    /// The desired `η_d` the PID held in the last step (the reference model's
    /// output, or the set-point without it).
    pub fn eta_d(&self) -> &Vector3<f64> {
        &self.eta_d
    }

    /// The last demanded `τ₃` (N, N, N·m).
    pub fn tau3(&self) -> &Vector3<f64> {
        &self.tau3
    }

    /// The last 6-DOF force of the thrusters (N, N·m).
    pub fn tau6(&self) -> &Vector6<f64> {
        &self.tau6
    }

    /// The thrusters.
    pub fn drive(&self) -> &Drive {
        &self.drive
    }

    /// The sample time (s).
    pub fn h(&self) -> f64 {
        self.pid.h()
    }
}

crate::sample! {
    /// The rig part of a [`ThrusterSample`]: pose, set-points, errors and
    /// the demanded `τ₃` at the end of the step.
    pub struct RigSample {
        /// Time at the end of the step (s).
        t: "s",
        /// North position x (m).
        x: "m",
        /// East position y (m).
        y: "m",
        /// Heading ψ (rad, unwrapped).
        psi: "rad",
        /// Set-point in force, north (m).
        x_sp: "m",
        /// Set-point in force, east (m).
        y_sp: "m",
        /// Set-point in force, heading (rad).
        psi_sp: "rad",
        /// Desired pose the PID held (reference-model output), north (m).
        x_d: "m",
        /// Desired pose, east (m).
        y_d: "m",
        /// Desired pose, heading (rad).
        psi_d: "rad",
        /// Error `η − η_d`, north (m, NED).
        e_x: "m",
        /// Error `η − η_d`, east (m, NED).
        e_y: "m",
        /// Heading error `ψ − ψ_d`, wrapped (rad).
        e_psi: "rad",
        /// Roll φ (rad).
        phi: "rad",
        /// Pitch θ (rad).
        theta: "rad",
        /// Demanded surge force X (N).
        tau_x ("X"): "N",
        /// Demanded sway force Y (N).
        tau_y ("Y"): "N",
        /// Demanded yaw moment N (N·m).
        tau_n ("N"): "N m",
    }
}

/// One step of the loop through the thrusters: the rig part, then per
/// thruster (1-based in the CSV: `f<i>`, `fc<i>`, `a<i>`) the actual thrust,
/// the allocated force and the actual azimuth, then the largest thrust limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrusterSample {
    /// Pose, set-points, errors and `τ₃`.
    pub rig: RigSample,
    /// Number of thrusters recorded (the layout's).
    pub thrusters: usize,
    /// Actual thrust `K|n|n` per thruster (N); entries past `thrusters` are 0.
    pub thrust: [f64; MAX_THRUSTERS],
    /// Allocated force magnitude `|F_i|` per thruster (N).
    pub commanded: [f64; MAX_THRUSTERS],
    /// Actual azimuth angle `α_i` per thruster (rad).
    pub azimuth: [f64; MAX_THRUSTERS],
    /// Largest thrust limit `max_i F_max,i` (N).
    pub f_max: f64,
}

impl ThrusterSample {
    /// The actual thrust of the recorded thrusters (N).
    pub fn thrust(&self) -> &[f64] {
        &self.thrust[..self.thrusters]
    }

    /// The allocated force magnitudes of the recorded thrusters (N).
    pub fn commanded(&self) -> &[f64] {
        &self.commanded[..self.thrusters]
    }

    /// The actual azimuths of the recorded thrusters (rad).
    pub fn azimuth(&self) -> &[f64] {
        &self.azimuth[..self.thrusters]
    }
}

impl Sample for ThrusterSample {
    /// The number of thrusters.
    type Shape = usize;

    fn columns(thrusters: usize) -> Vec<crate::Column> {
        let n = thrusters.min(MAX_THRUSTERS);
        let mut c = RigSample::columns(());
        for (prefix, unit) in [("f", "N"), ("fc", "N"), ("a", "rad")] {
            c.extend((1..=n).map(|i| crate::Column { name: Cow::Owned(format!("{prefix}{i}")), unit }));
        }
        c.push(crate::Column::new("f_max", "N"));
        c
    }

    fn values(&self, out: &mut Vec<f64>) {
        self.rig.values(out);
        out.extend_from_slice(self.thrust());
        out.extend_from_slice(self.commanded());
        out.extend_from_slice(self.azimuth());
        out.push(self.f_max);
    }
}

/// What a run through the thrusters produced. Errors are `η − η_d`, i.e.
/// relative to what the PID was asked to hold (the reference model's output).
#[derive(Debug, Clone)]
pub struct ThrusterRun {
    /// Station-keeping metrics.
    pub metrics: DpMetrics,
    /// Largest actual `|F_i| / F_max,i` over the run and the thrusters.
    pub peak_thrust_fraction: f64,
    /// Largest allocated `|F_i| / F_max,i` (above 1 means the allocator asked
    /// for more than a thruster can give).
    pub peak_command_fraction: f64,
    /// Usable thrust limit of each thruster (N).
    pub f_max: Vec<f64>,
    /// The final 12-state.
    pub final_state: SVector<f64, 12>,
}

/// [`run_thrusters_into`] keeping every sample in memory.
///
/// # Errors
/// As [`run_thrusters_into`].
pub fn run_thrusters(
    cfg: &ThrusterConfig,
    progress: impl FnMut(u64, u64),
) -> Result<(ThrusterRun, Vec<ThrusterSample>), DpError> {
    let mut samples = Vec::new();
    let run = run_thrusters_into(cfg, progress, &mut samples)?;
    Ok((run, samples))
}

/// Builds and runs a [`ThrusterConfig`], handing each step's sample to
/// `sink`; `progress(k, n)` is called every 100 steps. The metrics are
/// accumulated on the way, so memory does not grow with the duration.
///
/// # Errors
/// As [`ThrusterConfig::build`] and [`ThrusterDp::step`], or a failing sink.
pub fn run_thrusters_into(
    cfg: &ThrusterConfig,
    mut progress: impl FnMut(u64, u64),
    sink: &mut impl Sink<ThrusterSample>,
) -> Result<ThrusterRun, DpError> {
    let mut lp = cfg.build()?;
    let runner = Runner::new(cfg.h, cfg.duration)?;
    let n = lp.drive.len();
    let f_max: Vec<f64> = lp.drive.layout().thrusters().iter().map(|t| t.max_thrust()).collect();
    let f_max_all = f_max.iter().copied().fold(0.0, f64::max);
    let mut tally = MetricsTally::default();
    let (mut peak, mut peak_cmd) = (0.0_f64, 0.0_f64);
    let total = runner.steps() as u64;
    runner.try_run((), |k, _, _| -> Result<(), DpError> {
        if k % 100 == 0 {
            progress(k as u64, total);
        }
        lp.step()?;
        let x = *lp.state();
        let (sp, d, tau) = (*lp.setpoint(), *lp.eta_d(), *lp.tau3());
        let e = keel_control::dp::error_ned(&Vector3::new(x[0], x[1], x[5]), &d);
        let mut s = ThrusterSample {
            rig: RigSample {
                t: lp.time(),
                x: x[0],
                y: x[1],
                psi: x[5],
                x_sp: sp[0],
                y_sp: sp[1],
                psi_sp: sp[2],
                x_d: d[0],
                y_d: d[1],
                psi_d: d[2],
                e_x: e[0],
                e_y: e[1],
                e_psi: e[2],
                phi: x[3],
                theta: x[4],
                tau_x: tau[0],
                tau_y: tau[1],
                tau_n: tau[2],
            },
            thrusters: n,
            thrust: [0.0; MAX_THRUSTERS],
            commanded: [0.0; MAX_THRUSTERS],
            azimuth: [0.0; MAX_THRUSTERS],
            f_max: f_max_all,
        };
        let thrusters = lp.drive.layout().thrusters();
        for (i, &(nn, a)) in lp.drive.actual().iter().enumerate() {
            let f = thrusters[i].thrust(nn);
            peak = peak.max(f.abs() / f_max[i]);
            s.thrust[i] = f;
            s.azimuth[i] = a;
        }
        for (i, &fc) in lp.drive.commanded().iter().enumerate() {
            peak_cmd = peak_cmd.max(fc / f_max[i]);
            s.commanded[i] = fc;
        }
        sink.record(&s)?;
        tally.add(&e, &x);
        Ok(())
    })?;
    progress(total, total);
    Ok(ThrusterRun {
        metrics: tally.finish(),
        peak_thrust_fraction: peak,
        peak_command_fraction: peak_cmd,
        f_max,
        final_state: *lp.state(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short() -> ThrusterConfig {
        ThrusterConfig { eta0: [5.0, 5.0, 0.0, 0.0, 0.0, 10f64.to_radians()], ..ThrusterConfig::default() }
    }

    /// The τ-at-a-point loop of the one configuration holds the set-point in
    /// a current: position and heading converge, roll and pitch are excited
    /// by the lever arm of thrust 10 m below CO.
    #[test]
    fn point_loop_holds_position_in_a_current() {
        let cfg = ThrusterConfig { current_n: [0.3, 0.2, 0.0], h: 0.5, duration: 3000.0, ..short() };
        let lp = cfg.point_loop(ThrustPoint::Depth(10.0)).unwrap();
        let mut samples = Vec::new();
        let out = run(lp, cfg.duration, &mut samples).unwrap();
        let x = out.final_state;
        assert!(x[0].abs() < 0.05 && x[1].abs() < 0.05 && x[5].abs() < 1e-4, "{x}");
        assert!(out.metrics.roll_max > 0.0 && out.metrics.pitch_max > 0.0);
        assert_eq!(samples.len(), 6000);
        assert_eq!(samples[0].t, 0.5);
        assert!(
            out.metrics.position_error_max > 0.05 && out.metrics.position_error_rms < out.metrics.position_error_max
        );
        // Control: without integral action the current leaves a steady offset.
        let pd = ThrusterConfig { integral: false, ..cfg.clone() };
        let pd_run = run(pd.point_loop(ThrustPoint::Depth(10.0)).unwrap(), cfg.duration, &mut crate::Discard).unwrap();
        let offset = pd_run.final_state[0].hypot(pd_run.final_state[1]);
        assert!(offset > 0.05, "PD offset {offset}");
    }

    /// Every shared key is checked by the one configuration, for both loops;
    /// errors name the key.
    #[test]
    fn config_errors_name_the_key() {
        // The thruster loop's error names the key; the point loop, which
        // shares the rig/PID/current/start keys, names the same one for those.
        let shared = ["periods_s[1]", "rig", "zeta[1]", "current_n[2]", "eta0[4]", "duration", "h"];
        let key = |c: ThrusterConfig| {
            let Err(DpError::Config { key, .. }) = c.build() else { panic!("{c:?} accepted") };
            match c.point_loop(ThrustPoint::Origin) {
                Err(DpError::Config { key: k, .. }) => assert_eq!(k, key),
                Err(e) => panic!("{e}"),
                Ok(_) => assert!(!shared.contains(&key.as_str()), "point loop accepted {key}"),
            }
            key
        };
        let d = ThrusterConfig::default();
        assert_eq!(key(ThrusterConfig { periods_s: [150.0, 0.0, 120.0], ..d.clone() }), "periods_s[1]");
        assert_eq!(key(ThrusterConfig { rig: "nope".into(), ..d.clone() }), "rig");
        assert_eq!(key(ThrusterConfig { zeta: [1.0, -1.0, 1.0], ..d.clone() }), "zeta[1]");
        assert_eq!(key(ThrusterConfig { current_n: [0.0, 0.0, f64::INFINITY], ..d.clone() }), "current_n[2]");
        assert_eq!(key(ThrusterConfig { eta0: [0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0], ..d.clone() }), "eta0[4]");
        assert_eq!(key(ThrusterConfig { duration: 0.01, ..d.clone() }), "duration");
        assert_eq!(key(ThrusterConfig { h: 0.0, ..d.clone() }), "h");
        assert_eq!(
            key(ThrusterConfig { failure: Some(Failure { time: 1.0, thruster: 0 }), ..d.clone() }),
            "failure.thruster"
        );
        assert_eq!(key(ThrusterConfig { lag_s: -1.0, ..d.clone() }), "lag_s");
        assert_eq!(key(ThrusterConfig { reference_periods_s: [1.0, 0.0, 1.0], ..d.clone() }), "reference_periods_s[1]");
        let sp = vec![SetpointChange { time: f64::NAN, setpoint: [0.0; 3] }];
        assert_eq!(key(ThrusterConfig { setpoints: sp, ..d }), "setpoints[0].time");
        assert!(toml::from_str::<ThrusterConfig>("colour = 1").is_err());
        // The integrator is keel-math's Method under its TOML names.
        let c: ThrusterConfig = toml::from_str("integrator = \"euler\"").unwrap();
        assert_eq!(c.integrator, Method::Euler);
        assert!(toml::from_str::<ThrusterConfig>("integrator = \"rk45\"").is_err());
    }

    /// The CSV columns follow the layout: four thrusters give f1..f4, fc1..fc4,
    /// a1..a4, and each row has as many values as the header has names.
    #[test]
    fn thruster_sample_columns_match_values() {
        let cfg = ThrusterConfig { duration: 1.0, ..ThrusterConfig::default() };
        let (run, samples) = run_thrusters(&cfg, |_, _| {}).unwrap();
        let cols = ThrusterSample::columns(4);
        let names: Vec<&str> = cols.iter().map(|c| c.name.as_ref()).collect();
        assert_eq!(names[..3], ["t", "x", "y"]);
        assert_eq!(names[15..18], ["X", "Y", "N"]);
        assert_eq!(names[18..22], ["f1", "f2", "f3", "f4"]);
        assert_eq!(names[26..], ["a1", "a2", "a3", "a4", "f_max"]);
        let mut v = Vec::new();
        samples[0].values(&mut v);
        assert_eq!(v.len(), cols.len());
        assert_eq!(samples.len(), 10);
        assert_eq!(run.f_max.len(), 4);
        assert_eq!(v[cols.len() - 1], run.f_max.iter().copied().fold(0.0, f64::max));
    }

    #[test]
    fn thrust_point_lever_arm() {
        let t = ThrustPoint::Depth(10.0).tau6(&Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(t, Vector6::new(1.0, 2.0, 0.0, -20.0, 10.0, 3.0));
        // Same as the cross product r × F for r = (5, -3, 10), F = (1, 2, 0), plus the yaw moment.
        let m = Vector3::new(5.0, -3.0, 10.0).cross(&Vector3::new(1.0, 2.0, 0.0));
        assert_eq!((m[0], m[1]), (t[3], t[4]));
    }
}
