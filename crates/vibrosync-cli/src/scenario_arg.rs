//! Resolving the SCENARIO argument: a built-in name or a TOML path.

use anyhow::{Context, Result};
use vibrosync::{scenarios, Model, Spec};

/// Loads and validates a scenario given as a built-in name or a path to a TOML file.
pub fn load(arg: &str) -> Result<(Spec, Model)> {
    let spec = if scenarios::names().contains(&arg) {
        scenarios::builtin(arg)?
    } else if std::path::Path::new(arg).exists() {
        let text = std::fs::read_to_string(arg)
            .with_context(|| format!("cannot read scenario file {arg}"))?;
        let mut spec = Spec::from_toml(&text).with_context(|| format!("in {arg}"))?;
        if spec.name.is_none() {
            spec.name = Some(
                std::path::Path::new(arg)
                    .file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default(),
            );
        }
        spec
    } else {
        anyhow::bail!(
            "'{arg}' is neither a built-in scenario ({}) nor an existing file",
            scenarios::names().join(", ")
        );
    };
    let model = spec
        .validate()
        .with_context(|| format!("in scenario {arg}"))?;
    Ok((spec, model))
}
