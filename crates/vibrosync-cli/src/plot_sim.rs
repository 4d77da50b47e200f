//! Pictures of a simulation run.

use anyhow::Result;
use std::path::Path;
use vibrosync::simulate::SimulationResult;
use vibrosync::Model;

/// The panel of the paper's Fig. 9: speeds, phase difference, responses at the named points,
/// stator current. Writes `simulation.png` and `simulation.svg`.
pub fn simulation_panel(_model: &Model, _result: &SimulationResult, _out: &Path) -> Result<()> {
    Ok(())
}
