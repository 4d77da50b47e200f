//! The library's data path in one program: load a built-in scenario, simulate it, analyse the
//! steady windows, and compare with the averaged theory.
//!
//! ```sh
//! cargo run --release -p vibrosync --example simulate_and_analyze [SCENARIO]
//! ```
//!
//! SCENARIO is a built-in name (default `paper-fig9`) or a path to a scenario TOML file.

use vibrosync::analysis::analyze_windows;
use vibrosync::simulate::simulate;
use vibrosync::{scenarios, theory};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| scenarios::DEFAULT.to_string());
    // Scenario TOML -> Spec (plain data) -> Model (validated, immutable: machine + run).
    let (_spec, model) = scenarios::load(&name)?;
    let machine = model.machine();
    println!(
        "{}: {} rotors, {} motors, body DOFs {}, {} s",
        model.name(),
        machine.rotors().len(),
        machine.motors().len(),
        machine
            .body()
            .dofs
            .iter()
            .map(|d| d.name())
            .collect::<Vec<_>>()
            .join(", "),
        model.run().duration()
    );
    // The full electromechanical model in the time domain.
    let result = simulate(&model)?;
    println!(
        "simulated with {}: {} steps, {} evaluations, energy closure {:.1e} of the input",
        result.method,
        result.stats.steps,
        result.stats.rhs_evaluations,
        result.energy.relative_closure_error
    );
    // The steady window at the end of every interval of the schedule.
    for w in analyze_windows(&model, &result.trajectory) {
        let speeds: Vec<String> = w.speed_rpm.iter().map(|s| format!("{s:.2}")).collect();
        println!(
            "  {:>5.1}-{:>5.1} s, {}: {} r/min, 2alpha = {:.2} deg, synchronized: {:?}",
            w.interval[0],
            w.interval[1],
            w.motors_on.join("+"),
            speeds.join(" / "),
            w.phase_deg.first().copied().unwrap_or(f64::NAN),
            w.synchronized
        );
    }
    // The averaged theory for every motor configuration the schedule visits.
    match theory::analyze(&model, &theory::Options::default()) {
        Ok(a) => {
            for c in &a.configurations {
                match c.stable() {
                    Some(s) => println!(
                        "  theory, {}: {:.2} r/min, 2alpha = {:.2} deg ({:?})",
                        c.motors_on_names.join("+"),
                        s.quantities.speed_rpm,
                        s.quantities.two_alpha_deg,
                        s.motion
                    ),
                    None => println!(
                        "  theory, {}: no stable synchronous state",
                        c.motors_on_names.join("+")
                    ),
                }
            }
        }
        Err(e) => println!("  theory: {e}"),
    }
    Ok(())
}
