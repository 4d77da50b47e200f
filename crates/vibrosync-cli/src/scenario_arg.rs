//! Resolving the SCENARIO argument: a built-in name or a TOML path
//! ([`vibrosync::scenarios::load`]).

use anyhow::Result;
use vibrosync::{Model, Spec};

/// Loads and validates a scenario given as a built-in name or a path to a TOML file.
pub fn load(arg: &str) -> Result<(Spec, Model)> {
    Ok(vibrosync::scenarios::load(arg)?)
}
