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

use crate::{Recorder, Runner, SimError};
use keel_control::{
    ControlError,
    dp::{DpGains, DpPid},
};
use keel_math::integrate::rk4_step;
use keel_models::{error::ModelError, rig::Rig};
use nalgebra::{SVector, Vector3, Vector6};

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
    /// [`DpError::Model`] if the rig refuses the state (non-finite, gimbal lock).
    pub fn step(&mut self) -> Result<(), DpError> {
        let eta3 = Vector3::new(self.x[0], self.x[1], self.x[5]);
        let nu3 = Vector3::new(self.x[6], self.x[7], self.x[11]);
        self.tau3 = self.pid.update(&eta3, &nu3, &self.setpoint, &Vector3::zeros());
        let tau6 = self.thrust.tau6(&self.tau3);
        let mut err = None;
        let (rig, current) = (&self.rig, &self.current_n);
        let next = rk4_step(
            |_, s| match rig.state_derivative(s, &tau6, current) {
                Ok(d) => d,
                Err(e) => {
                    err.get_or_insert(e);
                    SVector::<f64, 12>::zeros()
                }
            },
            0.0,
            &self.x,
            self.pid.h(),
        );
        if let Some(e) = err {
            return Err(e.into());
        }
        self.x = next;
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
    /// [`DpError::Model`] for an unknown rig or bad current, [`DpError::Control`]
    /// for bad periods, damping, limits or sample time.
    pub fn build(&self) -> Result<DpLoop, DpError> {
        let rig = Rig::builtin(&self.rig)?;
        let dof3 = rig.reduce_3dof();
        let mut omega = [0.0; 3];
        for (i, (w, t)) in omega.iter_mut().zip(self.periods_s).enumerate() {
            if !(t.is_finite() && t > 0.0) {
                return Err(ControlError::NotPositive { what: format!("periods_s[{i}]"), value: t }.into());
            }
            *w = 2.0 * std::f64::consts::PI / t;
        }
        let mut gains = DpGains::pole_placement(&dof3.m, &dof3.d, omega, self.zeta)?;
        if self.integral {
            gains = gains.with_integral_rule(omega)?;
        }
        let pid = DpPid::new(gains, self.tau_max, self.h)?;
        let thrust =
            if self.thrust_depth_m == 0.0 { ThrustPoint::Origin } else { ThrustPoint::Depth(self.thrust_depth_m) };
        let current = Vector3::from(self.current_n);
        keel_math::validate::ensure_finite(&current, "current_n").map_err(ModelError::from)?;
        Ok(DpLoop::new(rig, pid, current, thrust, Vector3::from(self.setpoint), Vector6::from(self.eta0)))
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
        let bad = Config { periods_s: [150.0, 0.0, 120.0], ..Config::default() };
        assert!(matches!(bad.build(), Err(DpError::Control(ControlError::NotPositive { .. }))));
        let bad = Config { rig: "nope".into(), ..Config::default() };
        assert!(matches!(bad.build(), Err(DpError::Model(_))));
        assert!(toml::from_str::<Config>("colour = 1").is_err());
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
