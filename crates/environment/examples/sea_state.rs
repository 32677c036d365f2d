//! A JONSWAP sea state's Hs, Tp and Tz, and the wind load on the exam rig.
//!
//! Builds the DNV JONSWAP spectrum for your `H_s` and `T_p`
//! (`keel_environment::spectrum::Jonswap::dnv`, DNV-RP-C205 §3.5.5), prints
//! its peak enhancement γ and the parameters its spectral moments give
//! (`H_m0 = 4√m₀`, `T₁`, `T_z`, bandwidth), then the mean wind load of a
//! 10-m wind `U₁₀` on the exam rig's above-water structure
//! (`keel_environment::wind::SemiSubmersibleWind::exam_rig`, ½ρ V² A C) from
//! the bow, the quarter and the beam.
//!
//! ```sh
//! cargo run -p keel-environment --example sea_state                 # Hs 6 m, Tp 10 s, U10 20 m/s
//! cargo run -p keel-environment --example sea_state -- 8 13 30
//! ```
//!
//! Arguments: `H_s` (m), `T_p` (s), `U₁₀` (m/s). The rig's dimensions are
//! typical values, not drawings; see `SemiSubmersibleWind::wamit_semisub`.

use keel_environment::spectrum::{Jonswap, Spectrum};
use keel_environment::wind::{RHO_AIR, SemiSubmersibleWind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args().skip(1).map(|s| s.parse::<f64>()).collect::<Result<_, _>>()?;
    let get = |i: usize, default: f64| args.get(i).copied().unwrap_or(default);
    let (hs, tp, u10) = (get(0, 6.0), get(1, 10.0), get(2, 20.0));

    let jonswap = Jonswap::dnv(hs, tp)?;
    let spectrum = Spectrum::Jonswap(jonswap);
    // Cut-off well above the peak: 10 ω_p holds all but a negligible part of m₀ and m₂.
    let m = spectrum.moments(10.0 * spectrum.peak_frequency())?;
    println!("JONSWAP (DNV-RP-C205): Hs = {hs} m, Tp = {tp} s, γ = {:.2}", jonswap.gamma());
    println!(
        "  from the moments up to 10 ω_p: Hm0 = {:.3} m, T1 = {:.2} s, Tz = {:.2} s, bandwidth ε = {:.3}",
        m.hs(),
        m.t1(),
        m.tz(),
        m.bandwidth()
    );
    println!(
        "  peak density S(ω_p) = {:.3} m²s/rad at ω_p = {:.4} rad/s",
        spectrum.density(spectrum.peak_frequency()),
        spectrum.peak_frequency()
    );

    let wind = SemiSubmersibleWind::exam_rig().coefficients()?;
    println!(
        "wind U10 = {u10} m/s on the exam rig (A_F = {:.0} m², A_L = {:.0} m²):",
        wind.frontal_area, wind.lateral_area
    );
    for gamma_deg in [0.0_f64, 45.0, 90.0, 135.0, 180.0] {
        let tau = wind.load(RHO_AIR, u10, gamma_deg.to_radians())?;
        println!(
            "  from {gamma_deg:>5.1}° off the bow: X = {:>9.1} kN, Y = {:>9.1} kN, N = {:>9.1} kN·m",
            tau[0] / 1e3,
            tau[1] / 1e3,
            tau[2] / 1e3
        );
    }
    Ok(())
}
