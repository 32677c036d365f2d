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
//! [`ThrusterDp`] closes the same loop through the rig's four azimuths: the
//! demanded `τ₃` is allocated (pseudo-inverse, eq. (55)–(56), or the
//! constrained allocator of keel-allocation), the revolutions `n_i` and angles
//! `α_i` are extracted, pass through each thruster's lag and rate limits
//! (`ThrusterActuator`), and the 6-DOF force is rebuilt as `Σ [F_i; r_i × F_i]`
//! (eq. (47)–(49)). Set-points may change during the run (smoothed by the
//! third-order reference model of keel-control) and a thruster may fail.

use crate::{Recorder, Runner, SimError};
use keel_allocation::{AllocationError, AzimuthCommands, Constrained, MAX_THRUSTERS, PseudoInverse};
use keel_control::reference::ReferenceModel3;
use keel_control::{
    ControlError,
    dp::{DpGains, DpPid},
};
use keel_math::integrate::{Method, try_step};
use keel_models::thruster::{ThrusterActuator, ThrusterError, ThrusterLayout};
use keel_models::{error::ModelError, rig::Rig};
use nalgebra::{Matrix6x2, SVector, Vector3, Vector6};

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

/// A station-keeping scenario as a (TOML/serde) configuration; every field
/// has a default, so an empty file is the default scenario: the printed rig
/// (`exam2018`) starting 5 m and 10° off its set-point in a 0.5 m/s current,
/// PID of eq. (44)/(46) with natural periods 150/180/120 s, ζ = 1, thrust
/// 10 m below CO.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Built-in rig dataset name (`exam2018` or `rig-full`).
    pub rig: String,
    /// Closed-loop natural periods in surge, sway, yaw (s); ω = 2π/T.
    pub periods_s: [f64; 3],
    /// Relative damping ratios in surge, sway, yaw.
    pub zeta: [f64; 3],
    /// Add integral action with `Ki = Kp diag(ω/10)`.
    pub integral: bool,
    /// Thrust limits |X|, |Y|, |N| (N, N, N·m); `inf` for none.
    pub tau_max: [f64; 3],
    /// NED current (m/s).
    pub current_n: [f64; 3],
    /// Depth of the thrusters below CO (m); 0 applies τ at CO.
    pub thrust_depth_m: f64,
    /// Set-point `[x, y, ψ]` (m, m, rad).
    pub setpoint: [f64; 3],
    /// Initial `η = [x, y, z, φ, θ, ψ]` (m, rad).
    pub eta0: [f64; 6],
    /// Sample time (s).
    pub h: f64,
    /// Duration (s).
    pub duration: f64,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            rig: "exam2018".into(),
            periods_s: [150.0, 180.0, 120.0],
            zeta: [1.0; 3],
            integral: true,
            tau_max: [f64::INFINITY; 3],
            current_n: [0.4, 0.3, 0.0],
            thrust_depth_m: 10.0,
            setpoint: [0.0; 3],
            eta0: [5.0, 5.0, 0.0, 0.0, 0.0, 10f64.to_radians()],
            h: 0.5,
            duration: 3000.0,
        }
    }
}

impl Config {
    /// Builds the closed loop this configuration describes.
    ///
    /// # Errors
    /// [`DpError::Config`] naming the key of a bad value (rig, periods,
    /// damping, thrust limits, current, set-point, initial pose, thrust depth,
    /// h, duration).
    pub fn build(&self) -> Result<DpLoop, DpError> {
        let (rig, pid) = self.shared().build()?;
        if !self.thrust_depth_m.is_finite() {
            return Err(config_error("thrust_depth_m", format!("must be finite, got {}", self.thrust_depth_m)));
        }
        let thrust =
            if self.thrust_depth_m == 0.0 { ThrustPoint::Origin } else { ThrustPoint::Depth(self.thrust_depth_m) };
        let current = Vector3::from(self.current_n);
        Ok(DpLoop::new(rig, pid, current, thrust, Vector3::from(self.setpoint), Vector6::from(self.eta0)))
    }

    fn shared(&self) -> Shared<'_> {
        Shared {
            rig: &self.rig,
            periods_s: self.periods_s,
            zeta: self.zeta,
            integral: self.integral,
            tau_max: self.tau_max,
            current_n: self.current_n,
            setpoint: self.setpoint,
            eta0: self.eta0,
            h: self.h,
            duration: self.duration,
        }
    }
}

/// The keys both DP configurations have, checked and turned into the rig and
/// its pole-placement PID in one place. (The two configurations stay two
/// serde structs because `deny_unknown_fields` does not combine with
/// `flatten`.)
struct Shared<'a> {
    rig: &'a str,
    periods_s: [f64; 3],
    zeta: [f64; 3],
    integral: bool,
    tau_max: [f64; 3],
    current_n: [f64; 3],
    setpoint: [f64; 3],
    eta0: [f64; 6],
    h: f64,
    duration: f64,
}

impl Shared<'_> {
    /// The rig and the PID of eq. (44)/(46) (`Ki = Kp diag(ω/10)` with
    /// `integral`), after checking every shared key; errors name the key.
    fn build(&self) -> Result<(Rig, DpPid), DpError> {
        let rig = Rig::builtin(self.rig).map_err(|e| config_error("rig", e.to_string()))?;
        let omega = omegas("periods_s", self.periods_s)?;
        check_zeta("zeta", self.zeta)?;
        if !(self.h.is_finite() && self.h > 0.0) {
            return Err(config_error("h", format!("must be a positive sample time in s, got {}", self.h)));
        }
        if !(self.duration.is_finite() && self.duration >= self.h) {
            return Err(config_error("duration", format!("must be at least h = {} s, got {}", self.h, self.duration)));
        }
        for (i, t) in self.tau_max.iter().enumerate() {
            if t.is_nan() || *t <= 0.0 {
                return Err(config_error(
                    &format!("tau_max[{i}]"),
                    format!("must be positive (inf for none), got {t}"),
                ));
            }
        }
        finite_key("current_n", &self.current_n)?;
        finite_key("setpoint", &self.setpoint)?;
        finite_key("eta0", &self.eta0)?;
        let dof3 = rig.reduce_3dof();
        let mut gains = DpGains::pole_placement(&dof3.m, &dof3.d, omega, self.zeta)?;
        if self.integral {
            gains = gains.with_integral_rule(omega)?;
        }
        let pid = DpPid::new(gains, self.tau_max, self.h)?;
        Ok((rig, pid))
    }
}

/// Every entry of `v` finite, else a config error naming `key[i]`.
fn finite_key(key: &str, v: &[f64]) -> Result<(), DpError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(config_error(&format!("{key}[{i}]"), format!("must be finite, got {}", v[i]))),
        None => Ok(()),
    }
}

/// Builds and runs a [`Config`]; `progress(k, n)` is called every 100 steps.
///
/// # Errors
/// As [`Config::build`] and [`run`].
pub fn run_config(cfg: &Config, mut progress: impl FnMut(u64, u64)) -> Result<DpRun, DpError> {
    let lp = cfg.build()?;
    run_with_progress(lp, cfg.duration, &mut progress)
}

/// Summary of a station-keeping run.
#[derive(Debug, Clone)]
pub struct DpRun {
    /// Signals `t, x, y, z, phi, theta, psi, X, Y, N` (s, m, rad, N, N·m).
    pub recorder: Recorder,
    /// RMS of roll over the run (rad).
    pub roll_rms: f64,
    /// Largest |roll| (rad).
    pub roll_max: f64,
    /// RMS of pitch over the run (rad).
    pub pitch_rms: f64,
    /// Largest |pitch| (rad).
    pub pitch_max: f64,
    /// The final 12-state.
    pub final_state: SVector<f64, 12>,
}

/// Runs `lp` for `duration` seconds, recording every sample.
///
/// # Errors
/// [`DpError::Sim`] for a bad duration, [`DpError::Model`] if the rig fails.
pub fn run(lp: DpLoop, duration: f64) -> Result<DpRun, DpError> {
    run_with_progress(lp, duration, &mut |_, _| {})
}

fn run_with_progress(mut lp: DpLoop, duration: f64, progress: &mut dyn FnMut(u64, u64)) -> Result<DpRun, DpError> {
    let runner = Runner::new(lp.pid.h(), duration)?;
    let mut rec = Recorder::new(&[
        ("t", "s"),
        ("x", "m"),
        ("y", "m"),
        ("z", "m"),
        ("phi", "rad"),
        ("theta", "rad"),
        ("psi", "rad"),
        ("X", "N"),
        ("Y", "N"),
        ("N", "N m"),
    ]);
    let (mut s_roll, mut s_pitch, mut roll_max, mut pitch_max) = (0.0, 0.0, 0.0_f64, 0.0_f64);
    let total = runner.steps() as u64;
    for k in 0..runner.steps() {
        if k % 100 == 0 {
            progress(k as u64, total);
        }
        lp.step()?;
        let x = lp.state();
        let t = (k + 1) as f64 * runner.h();
        let tau = lp.tau3();
        rec.push(&[t, x[0], x[1], x[2], x[3], x[4], x[5], tau[0], tau[1], tau[2]])?;
        s_roll += x[3] * x[3];
        s_pitch += x[4] * x[4];
        roll_max = roll_max.max(x[3].abs());
        pitch_max = pitch_max.max(x[4].abs());
    }
    progress(total, total);
    let n = runner.steps().max(1) as f64;
    Ok(DpRun {
        recorder: rec,
        roll_rms: (s_roll / n).sqrt(),
        roll_max,
        pitch_rms: (s_pitch / n).sqrt(),
        pitch_max,
        final_state: *lp.state(),
    })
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
    /// Second-order-cone allocation with `|F_i| ≤ F_max,i` (clarabel).
    Constrained,
}

/// Which fixed-step method integrates the 6-DOF rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Forward Euler (one derivative evaluation per step).
    Euler,
    /// Classical RK4.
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
/// layout's numbering) produces no thrust; the constrained allocator is told
/// (`Constrained::fail`), the pseudo-inverse is rebuilt without it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Failure {
    /// When it fails (s).
    pub time: f64,
    /// Which thruster (1-based).
    pub thruster: usize,
}

/// DP through the thrusters as a (TOML/serde) configuration; every key has a
/// default, so an empty file is the default scenario: the printed rig
/// (`exam2018`) with its four azimuths (`ThrusterLayout::exam2018`, 800 kN
/// each, 2 s revolution lag, 12 °/s turning), holding the origin in a 0.5 m/s
/// current (0.4 N, 0.3 E), PID of eq. (44)/(46) with natural periods
/// 150/180/120 s and ζ = 1, constrained allocation, reference model on,
/// RK4 at h = 0.1 s for 600 s.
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
    /// Rig integrator.
    pub integrator: Integrator,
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
            integrator: Integrator::Rk4,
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

impl ThrusterConfig {
    fn shared(&self) -> Shared<'_> {
        Shared {
            rig: &self.rig,
            periods_s: self.periods_s,
            zeta: self.zeta,
            integral: self.integral,
            tau_max: [f64::INFINITY; 3],
            current_n: self.current_n,
            setpoint: self.setpoint,
            eta0: self.eta0,
            h: self.h,
            duration: self.duration,
        }
    }

    /// Builds the closed loop this configuration describes.
    ///
    /// # Errors
    /// [`DpError::Config`] naming the key of a bad value (rig, periods,
    /// damping, current, set-points and their times, initial pose, lag,
    /// failure index or time, h, duration), [`DpError::Allocation`] if the
    /// layout cannot be allocated.
    pub fn build(&self) -> Result<ThrusterDp, DpError> {
        let (rig, pid) = self.shared().build()?;
        let layout = ThrusterLayout::exam2018();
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
        let drive = ThrusterDrive::new(layout, self.allocator, lag)?;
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
        let method = match self.integrator {
            Integrator::Euler => Method::Euler,
            Integrator::Rk4 => Method::Rk4,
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
            method,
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

/// `map` of an allocator that commands every thruster in layout order.
const IDENTITY_MAP: [usize; MAX_THRUSTERS] = {
    let mut m = [0; MAX_THRUSTERS];
    let mut i = 0;
    while i < MAX_THRUSTERS {
        m[i] = i;
        i += 1;
    }
    m
};

// The pseudo-inverse stays inline (the hot path reads it every step).
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
enum Allocator {
    /// The pseudo-inverse of the working thrusters; `map[j]` is the layout
    /// index of the allocator's thruster `j`.
    Pinv {
        alloc: PseudoInverse,
        map: [usize; MAX_THRUSTERS],
    },
    Constrained(Box<Constrained>),
}

/// Allocation plus thruster dynamics: `τ₃` in, the generalized force
/// `Σ [F_i; r_i × F_i]` of the thrusters' actual `(n_i, α_i)` out.
#[derive(Debug)]
pub struct ThrusterDrive {
    layout: ThrusterLayout,
    allocator: Allocator,
    actuators: Vec<ThrusterActuator>,
    /// Per thruster the 6 × 2 map from its horizontal force to `[F; r × F]`.
    force_maps: [Matrix6x2<f64>; MAX_THRUSTERS],
    /// Per thruster `K` (N/(rev/s)²): the commanded `|F| = K n²`.
    ks: [f64; MAX_THRUSTERS],
    failed: [bool; MAX_THRUSTERS],
    /// Actual `(n, α)` per thruster (rev/s, rad).
    actual: [(f64, f64); MAX_THRUSTERS],
    /// Force magnitude the allocator asked of each thruster (N).
    commanded: [f64; MAX_THRUSTERS],
    /// The allocator's output buffer, reused every sample.
    out: AzimuthCommands,
}

impl ThrusterDrive {
    /// A drive for `layout` (at most [`MAX_THRUSTERS`]) with the chosen
    /// allocator and revolution lag `lag` (s, `None` for none), all thrusters at rest.
    ///
    /// # Errors
    /// [`DpError::Allocation`] for a layout that cannot be allocated,
    /// [`DpError::Thruster`] for a bad lag.
    pub fn new(layout: ThrusterLayout, kind: AllocatorKind, lag: Option<f64>) -> Result<Self, DpError> {
        let allocator = match kind {
            AllocatorKind::PseudoInverse => {
                Allocator::Pinv { alloc: PseudoInverse::unweighted(&layout)?, map: IDENTITY_MAP }
            }
            AllocatorKind::Constrained => {
                Allocator::Constrained(Box::new(Constrained::new(&layout, &vec![1.0; layout.len()])?))
            }
        };
        let actuators =
            layout.thrusters().iter().map(|t| ThrusterActuator::new(t, lag)).collect::<Result<Vec<_>, _>>()?;
        let mut force_maps = [Matrix6x2::zeros(); MAX_THRUSTERS];
        let mut ks = [0.0; MAX_THRUSTERS];
        for ((m, k), t) in force_maps.iter_mut().zip(ks.iter_mut()).zip(layout.thrusters()) {
            *m = t.force_map();
            *k = t.k();
        }
        Ok(Self {
            layout,
            allocator,
            actuators,
            force_maps,
            ks,
            failed: [false; MAX_THRUSTERS],
            actual: [(0.0, 0.0); MAX_THRUSTERS],
            commanded: [0.0; MAX_THRUSTERS],
            out: AzimuthCommands::zeros(0),
        })
    }

    /// Number of thrusters.
    pub fn len(&self) -> usize {
        self.layout.len()
    }

    /// Always false: a layout has at least one thruster.
    pub fn is_empty(&self) -> bool {
        self.layout.is_empty()
    }

    /// The layout.
    pub fn layout(&self) -> &ThrusterLayout {
        &self.layout
    }

    /// Thruster `index` (0-based) stops producing thrust; the allocator re-plans without it.
    ///
    /// # Errors
    /// [`DpError::Allocation`] if the index is out of range or what is left
    /// cannot be allocated (the pseudo-inverse needs rank 3).
    pub fn fail(&mut self, index: usize) -> Result<(), DpError> {
        if index >= self.len() {
            return Err(AllocationError::IndexOutOfRange { index, len: self.len() }.into());
        }
        self.failed[index] = true;
        let len = self.layout.len();
        let failed = self.failed;
        let layout_all = &self.layout;
        match &mut self.allocator {
            Allocator::Constrained(c) => {
                c.fail(index)?;
            }
            Allocator::Pinv { alloc, map } => {
                let working: Vec<usize> = (0..len).filter(|&i| !failed[i]).collect();
                let layout = ThrusterLayout::new(working.iter().map(|&i| layout_all.thrusters()[i]).collect())?;
                *alloc = PseudoInverse::unweighted(&layout)?;
                for (m, &w) in map.iter_mut().zip(&working) {
                    *m = w;
                }
            }
        }
        self.actual[index].0 = 0.0;
        Ok(())
    }

    /// Allocates `tau3` (N, N, N·m), steps every working thruster's actuator
    /// by `dt` (s) towards its `(n_i, α_i)` command and returns the 6-DOF
    /// generalized force of the actual thrusters about CO (N, N·m).
    /// No heap allocation with the pseudo-inverse.
    ///
    /// # Errors
    /// [`DpError::Allocation`] for a non-finite demand or a solver failure,
    /// [`DpError::Thruster`] for a non-positive `dt`.
    pub fn apply(&mut self, tau3: &Vector3<f64>, dt: f64) -> Result<Vector6<f64>, DpError> {
        // The commands land in `out`; `map[j]` is the layout index of command `j`.
        let map = match &mut self.allocator {
            Allocator::Pinv { alloc, map } => {
                alloc.allocate_into(tau3, &mut self.out)?;
                &*map
            }
            Allocator::Constrained(c) => {
                self.out = c.solve(tau3)?.commands;
                &IDENTITY_MAP
            }
        };
        let mut tau6 = Vector6::zeros();
        let out = &self.out;
        for (j, (&(n, _), dir)) in out.as_slice().iter().zip(out.directions()).enumerate() {
            let i = map[j];
            if self.failed[i] {
                continue;
            }
            let act = &mut self.actuators[i];
            // |F| = K n², without a second square root.
            self.commanded[i] = self.ks[i] * n * n;
            // The allocator's direction: an azimuth that reaches its command
            // takes F/|F| instead of evaluating cos α, sin α.
            self.actual[i] = act.step_toward(n, dir, dt)?;
            tau6 += self.force_maps[i] * act.horizontal_force();
        }
        for (i, act) in self.actuators.iter().enumerate() {
            if self.failed[i] {
                self.commanded[i] = 0.0;
                self.actual[i] = (0.0, act.alpha());
            }
        }
        Ok(tau6)
    }

    /// Actual `(n_i, α_i)` per thruster (rev/s, rad).
    pub fn actual(&self) -> &[(f64, f64)] {
        &self.actual[..self.len()]
    }

    /// The force magnitude `|F_i|` the allocator last asked of each thruster (N).
    pub fn commanded(&self) -> &[f64] {
        &self.commanded[..self.len()]
    }

    /// Whether each thruster has failed.
    pub fn failed(&self) -> &[bool] {
        &self.failed[..self.len()]
    }
}

/// The DP loop through the thrusters: reference model, PID, allocation,
/// thruster dynamics and the 6-DOF rig, one sample per [`step`](Self::step).
#[derive(Debug)]
pub struct ThrusterDp {
    rig: Rig,
    pid: DpPid,
    current_n: Vector3<f64>,
    drive: ThrusterDrive,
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
    /// or [`DpError::Thruster`] from the drive.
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
    pub fn drive(&self) -> &ThrusterDrive {
        &self.drive
    }

    /// The sample time (s).
    pub fn h(&self) -> f64 {
        self.pid.h()
    }
}

/// What a run through the thrusters produced. Errors are `η − η_d`, i.e.
/// relative to what the PID was asked to hold (the reference model's output).
#[derive(Debug, Clone)]
pub struct ThrusterRun {
    /// Signals `t, x, y, psi, x_sp, y_sp, psi_sp, x_d, y_d, psi_d, e_x, e_y,
    /// e_psi, phi, theta, X, Y, N`, then per thruster `f<i>` (actual thrust
    /// `K|n|n`, N), `fc<i>` (allocated `|F|`, N), `a<i>` (actual α, rad), and
    /// `f_max` (N).
    pub recorder: Recorder,
    /// RMS of the horizontal position error `√(e_x² + e_y²)` (m).
    pub position_error_rms: f64,
    /// Largest horizontal position error (m).
    pub position_error_max: f64,
    /// RMS of the heading error (rad).
    pub heading_error_rms: f64,
    /// Largest |heading error| (rad).
    pub heading_error_max: f64,
    /// Largest actual `|F_i| / F_max,i` over the run and the thrusters.
    pub peak_thrust_fraction: f64,
    /// Largest allocated `|F_i| / F_max,i` (above 1 means the allocator asked
    /// for more than a thruster can give).
    pub peak_command_fraction: f64,
    /// Largest |roll| (rad).
    pub roll_max: f64,
    /// Largest |pitch| (rad).
    pub pitch_max: f64,
    /// Usable thrust limit of each thruster (N).
    pub f_max: Vec<f64>,
    /// The final 12-state.
    pub final_state: SVector<f64, 12>,
}

/// Builds and runs a [`ThrusterConfig`], recording every sample;
/// `progress(k, n)` is called every 100 steps.
///
/// # Errors
/// As [`ThrusterConfig::build`] and [`ThrusterDp::step`].
pub fn run_thrusters(cfg: &ThrusterConfig, mut progress: impl FnMut(u64, u64)) -> Result<ThrusterRun, DpError> {
    let mut lp = cfg.build()?;
    let runner = Runner::new(cfg.h, cfg.duration)?;
    let n = lp.drive.len();
    let mut names: Vec<(String, &str)> = [
        ("t", "s"),
        ("x", "m"),
        ("y", "m"),
        ("psi", "rad"),
        ("x_sp", "m"),
        ("y_sp", "m"),
        ("psi_sp", "rad"),
        ("x_d", "m"),
        ("y_d", "m"),
        ("psi_d", "rad"),
        ("e_x", "m"),
        ("e_y", "m"),
        ("e_psi", "rad"),
        ("phi", "rad"),
        ("theta", "rad"),
        ("X", "N"),
        ("Y", "N"),
        ("N", "N m"),
    ]
    .iter()
    .map(|&(a, u)| (a.to_string(), u))
    .collect();
    for prefix in ["f", "fc"] {
        names.extend((1..=n).map(|i| (format!("{prefix}{i}"), "N")));
    }
    names.extend((1..=n).map(|i| (format!("a{i}"), "rad")));
    names.push(("f_max".into(), "N"));
    let refs: Vec<(&str, &str)> = names.iter().map(|(a, u)| (a.as_str(), *u)).collect();
    let mut rec = Recorder::new(&refs);
    let f_max: Vec<f64> = lp.drive.layout().thrusters().iter().map(|t| t.max_thrust()).collect();
    let (mut s_pos, mut s_psi) = (0.0, 0.0);
    let (mut pos_max, mut psi_max, mut peak, mut peak_cmd, mut roll_max, mut pitch_max) =
        (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    let total = runner.steps() as u64;
    let mut row = Vec::with_capacity(refs.len());
    for k in 0..runner.steps() {
        if k % 100 == 0 {
            progress(k as u64, total);
        }
        lp.step()?;
        let x = *lp.state();
        let (sp, d, tau) = (*lp.setpoint(), *lp.eta_d(), *lp.tau3());
        let e = keel_control::dp::error_ned(&Vector3::new(x[0], x[1], x[5]), &d);
        row.clear();
        row.extend([lp.time(), x[0], x[1], x[5], sp[0], sp[1], sp[2], d[0], d[1], d[2], e[0], e[1], e[2]]);
        row.extend([x[3], x[4], tau[0], tau[1], tau[2]]);
        let thrusters = lp.drive.layout().thrusters();
        for (i, &(nn, _)) in lp.drive.actual().iter().enumerate() {
            let f = thrusters[i].thrust(nn);
            peak = peak.max(f.abs() / f_max[i]);
            row.push(f);
        }
        for (i, &fc) in lp.drive.commanded().iter().enumerate() {
            peak_cmd = peak_cmd.max(fc / f_max[i]);
            row.push(fc);
        }
        row.extend(lp.drive.actual().iter().map(|a| a.1));
        row.push(f_max.iter().copied().fold(0.0, f64::max));
        rec.push(&row)?;
        let pe = e[0].hypot(e[1]);
        s_pos += pe * pe;
        s_psi += e[2] * e[2];
        pos_max = pos_max.max(pe);
        psi_max = psi_max.max(e[2].abs());
        roll_max = roll_max.max(x[3].abs());
        pitch_max = pitch_max.max(x[4].abs());
    }
    progress(total, total);
    let steps = runner.steps().max(1) as f64;
    Ok(ThrusterRun {
        recorder: rec,
        position_error_rms: (s_pos / steps).sqrt(),
        position_error_max: pos_max,
        heading_error_rms: (s_psi / steps).sqrt(),
        heading_error_max: psi_max,
        peak_thrust_fraction: peak,
        peak_command_fraction: peak_cmd,
        roll_max,
        pitch_max,
        f_max,
        final_state: *lp.state(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use keel_control::dp::DpGains;

    #[test]
    fn holds_position_in_a_current() {
        let rig = Rig::builtin("exam2018").unwrap();
        let d3 = rig.reduce_3dof();
        let w = [0.05; 3];
        let g = DpGains::pole_placement(&d3.m, &d3.d, w, [1.0; 3]).unwrap().with_integral_rule(w).unwrap();
        let pid = DpPid::new(g, [f64::INFINITY; 3], 0.5).unwrap();
        let lp = DpLoop::new(
            rig,
            pid,
            Vector3::new(0.3, 0.2, 0.0),
            ThrustPoint::Depth(10.0),
            Vector3::zeros(),
            Vector6::zeros(),
        );
        let out = run(lp, 3000.0).unwrap();
        let x = out.final_state;
        assert!(x[0].abs() < 0.05 && x[1].abs() < 0.05 && x[5].abs() < 1e-4, "{x}");
        assert!(out.roll_max > 0.0 && out.pitch_max > 0.0);
        assert_eq!(out.recorder.len(), 6000);
    }

    #[test]
    fn default_config_converges_and_bad_config_is_refused() {
        let cfg: Config = toml::from_str("duration = 2500.0").unwrap();
        let mut calls = 0;
        let out = run_config(&cfg, |_, _| calls += 1).unwrap();
        assert!(calls > 10);
        let x = out.final_state;
        assert!(x[0].abs() < 0.1 && x[1].abs() < 0.1 && x[5].abs() < 1e-3, "{x}");
        // The keys it shares with ThrusterConfig are checked by the same code.
        let key = |c: Config| match c.build() {
            Err(DpError::Config { key, .. }) => key,
            other => panic!("{other:?}"),
        };
        let d = Config::default();
        assert_eq!(key(Config { periods_s: [150.0, 0.0, 120.0], ..d.clone() }), "periods_s[1]");
        assert_eq!(key(Config { rig: "nope".into(), ..d.clone() }), "rig");
        assert_eq!(key(Config { zeta: [1.0, -1.0, 1.0], ..d.clone() }), "zeta[1]");
        assert_eq!(key(Config { tau_max: [1e6, f64::NAN, 1e9], ..d.clone() }), "tau_max[1]");
        assert_eq!(key(Config { current_n: [0.0, 0.0, f64::INFINITY], ..d.clone() }), "current_n[2]");
        assert_eq!(key(Config { eta0: [0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0], ..d.clone() }), "eta0[4]");
        assert_eq!(key(Config { duration: 0.1, ..d.clone() }), "duration");
        assert_eq!(key(Config { thrust_depth_m: f64::NAN, ..d }), "thrust_depth_m");
        assert!(toml::from_str::<Config>("colour = 1").is_err());
    }

    #[test]
    fn drive_reproduces_the_demand_and_its_lever_arm() {
        let mut d = ThrusterDrive::new(ThrusterLayout::exam2018(), AllocatorKind::PseudoInverse, None).unwrap();
        let tau = Vector3::new(3e5, -2e5, 1e7);
        let settle = |d: &mut ThrusterDrive| (0..200).map(|_| d.apply(&tau, 0.5).unwrap()).last().unwrap();
        for failed in [false, true] {
            if failed {
                d.fail(0).unwrap();
            }
            let t6 = settle(&mut d);
            let err = (Vector3::new(t6[0], t6[1], t6[5]) - tau).component_div(&Vector3::new(1e5, 1e5, 1e7));
            assert!(err.norm() < 1e-9, "failed {failed}: {t6}");
            // All thrusters 10 m below CO: K = −z Y, M = z X, no heave force.
            assert!((t6[3] + 10.0 * tau[1]).abs() < 1e-3 && (t6[4] - 10.0 * tau[0]).abs() < 1e-3 && t6[2] == 0.0);
        }
        assert_eq!(d.actual()[0].0, 0.0);
        assert_eq!(d.failed(), [true, false, false, false]);
        assert!(d.fail(4).is_err());
    }

    #[test]
    fn thruster_config_errors_name_the_key() {
        let key = |c: ThrusterConfig| match c.build() {
            Err(DpError::Config { key, .. }) => key,
            other => panic!("{other:?}"),
        };
        let d = ThrusterConfig::default();
        assert_eq!(
            key(ThrusterConfig { failure: Some(Failure { time: 1.0, thruster: 0 }), ..d.clone() }),
            "failure.thruster"
        );
        assert_eq!(key(ThrusterConfig { lag_s: -1.0, ..d.clone() }), "lag_s");
        assert_eq!(key(ThrusterConfig { reference_periods_s: [1.0, 0.0, 1.0], ..d.clone() }), "reference_periods_s[1]");
        let sp = vec![SetpointChange { time: f64::NAN, setpoint: [0.0; 3] }];
        assert_eq!(key(ThrusterConfig { setpoints: sp, ..d.clone() }), "setpoints[0].time");
        assert_eq!(key(ThrusterConfig { rig: "nope".into(), ..d }), "rig");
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
