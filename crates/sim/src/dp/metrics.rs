//! Station-keeping metrics shared by both DP loops.

use nalgebra::{SVector, Vector3};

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
pub(super) struct MetricsTally {
    n: usize,
    s_pos: f64,
    s_psi: f64,
    s_roll: f64,
    s_pitch: f64,
    m: DpMetrics,
}

impl MetricsTally {
    /// Adds one step: NED error `e = [e_x, e_y, e_ψ]` and the 12-state `x`.
    pub(super) fn add(&mut self, e: &Vector3<f64>, x: &SVector<f64, 12>) {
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

    pub(super) fn finish(&self) -> DpMetrics {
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
