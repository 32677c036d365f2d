//! A DP capability rose of the exam rig, printed as a table.
//!
//! The quasi-static DNV-ST-0111 Level 1 analysis of the exam rig
//! (`ThrusterLayout::exam2018`: four 800 kN azimuths) against its mean wind,
//! current and wave-drift loads (`keel_capability::vessel::exam_rig_loads`):
//! for each direction the environment comes from, the highest Beaufort row
//! of the Level 1 curve that is held and the limiting wind speed — intact,
//! after the loss of each single thruster, and the worst-case envelope.
//!
//! ```sh
//! cargo run -p keel-capability --example rose                 # every 30°
//! cargo run -p keel-capability --example rose -- 15 0.1      # every 15°, 10 % dynamic allowance
//! ```
//!
//! Arguments: the direction step (degrees, default 30) and the dynamic
//! allowance `a` (the thrusters must balance `(1 + a)` times the mean load;
//! default 0).

use keel_capability::vessel::exam_rig_loads;
use keel_capability::{Capability, EnvironmentCurve, FailureCase, Margins, envelope};
use keel_models::thruster::ThrusterLayout;
use nalgebra::Vector3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args().skip(1).map(|s| s.parse::<f64>()).collect::<Result<_, _>>()?;
    let step = args.first().copied().unwrap_or(30.0);
    if !(1.0..=180.0).contains(&step) {
        return Err(format!("direction step {step}° must be within [1°, 180°]").into());
    }
    let margins = Margins { dynamic_allowance: args.get(1).copied().unwrap_or(0.0), ..Margins::default() };
    let layout = ThrusterLayout::exam2018();
    let cap = Capability::new(
        &layout,
        &vec![1.0; layout.len()],
        &margins,
        exam_rig_loads(Vector3::zeros())?,
        EnvironmentCurve::st0111_level1(),
    )?;
    let directions: Vec<f64> = (0..).map(|k| k as f64 * step).take_while(|d| *d < 360.0).collect();
    let mut cases = vec![FailureCase::intact()];
    cases.extend((0..layout.len()).map(FailureCase::single));
    let results = cases.iter().map(|c| cap.rose(c, &directions)).collect::<Result<Vec<_>, _>>()?;
    let worst = envelope(&results).ok_or("no cases")?;

    print!("{:>7}", "dir (°)");
    for r in &results {
        print!(" {:>15}", r.case);
    }
    println!(" {:>18}", "worst case");
    for (i, d) in directions.iter().enumerate() {
        print!("{d:>7.0}");
        for r in &results {
            let l = &r.directions[i];
            let mark = if l.held_to_end { "+" } else { " " };
            print!(" {:>5.1} m/s Bf{:<2}{mark}", l.wind_mps, l.beaufort);
        }
        let (l, case) = &worst[i];
        println!(" Bf{:<2} ({case})", l.beaufort);
    }
    println!("wind speed: the limit on the Level 1 curve; Bf: DP capability number; + the whole curve is held");
    Ok(())
}
