//! Built-in scenarios: the paper's experiments (Figs. 9 and 10).

use crate::error::{Error, Result};
use crate::spec::Spec;

/// (name, TOML text) of every built-in scenario.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "paper-fig9",
        include_str!("../../../scenarios/paper-fig9.toml"),
    ),
    (
        "paper-fig10",
        include_str!("../../../scenarios/paper-fig10.toml"),
    ),
];

/// Name of the default scenario.
pub const DEFAULT: &str = "paper-fig9";

/// TOML text of a built-in scenario.
pub fn builtin_text(name: &str) -> Result<&'static str> {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| Error::UnknownScenario(name.to_string(), names().join(", ")))
}

/// Parsed spec of a built-in scenario.
pub fn builtin(name: &str) -> Result<Spec> {
    Spec::from_toml(builtin_text(name)?)
}

/// Names of all built-in scenarios.
pub fn names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_builtin_validates() {
        for name in super::names() {
            let m = super::builtin(name).unwrap().validate().unwrap();
            assert_eq!(m.name(), name);
        }
    }
}
