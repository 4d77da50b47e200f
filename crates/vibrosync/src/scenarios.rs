//! Built-in scenarios (the paper's experiments, Figs. 9 and 10, and machines beyond the paper:
//! a linear-motion screen, a planar co-rotating pair, a four-exciter machine) and loading a
//! scenario given as a built-in name or a path to a TOML file.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::spec::Spec;
use std::path::{Path, PathBuf};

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
    (
        "linear-screen",
        include_str!("../../../scenarios/linear-screen.toml"),
    ),
    (
        "planar-corotating",
        include_str!("../../../scenarios/planar-corotating.toml"),
    ),
    (
        "four-exciter",
        include_str!("../../../scenarios/four-exciter.toml"),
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

/// Where a scenario argument points.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A built-in scenario of this name.
    Builtin(&'static str),
    /// A scenario file.
    File(PathBuf),
}

/// Resolves a scenario argument: a built-in name first, otherwise an existing path (a relative
/// one is looked up in `dir` when given). Fails with [`Error::ScenarioNotFound`] when it is
/// neither.
pub fn locate(arg: &str, dir: Option<&Path>) -> Result<Location> {
    if let Some((name, _)) = BUILTIN.iter().find(|(n, _)| *n == arg) {
        return Ok(Location::Builtin(name));
    }
    let path = match dir {
        Some(d) => d.join(arg),
        None => PathBuf::from(arg),
    };
    if path.exists() {
        Ok(Location::File(path))
    } else {
        Err(Error::ScenarioNotFound {
            given: arg.to_string(),
            known: names().join(", "),
        })
    }
}

/// Parses the scenario that `arg` names ([`locate`]), without validating it; the name is left
/// as the text gives it. A file that cannot be read is [`Error::ScenarioRead`], text that does
/// not parse [`Error::InScenarioFile`]; both name the file.
pub fn read(arg: &str, dir: Option<&Path>) -> Result<Spec> {
    match locate(arg, dir)? {
        Location::Builtin(name) => builtin(name),
        Location::File(path) => {
            let shown = path.display().to_string();
            if path.is_dir() {
                return Err(Error::ScenarioRead {
                    path: shown,
                    reason:
                        "is a directory, not a scenario file (give a built-in name or a .toml file)"
                            .into(),
                });
            }
            let bytes = std::fs::read(&path).map_err(|e| Error::ScenarioRead {
                path: shown.clone(),
                reason: e.to_string(),
            })?;
            let text = String::from_utf8(bytes).map_err(|e| {
                let at = e.utf8_error().valid_up_to();
                let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
                Error::ScenarioRead {
                    path: shown.clone(),
                    reason: format!(
                        "not UTF-8 text: invalid byte 0x{:02x} at byte offset {at} (line {line})",
                        e.as_bytes()[at]
                    ),
                }
            })?;
            Spec::from_toml(&text).map_err(|e| Error::InScenarioFile {
                path: shown,
                error: Box::new(e),
            })
        }
    }
}

/// Loads and validates a scenario given as a built-in name or a path to a TOML file (relative
/// to the working directory). A file without a `name` is named after its file stem. A
/// scenario that does not validate is [`Error::InScenario`], naming `arg`.
///
/// ```
/// let (spec, model) = vibrosync::scenarios::load("paper-fig10")?;
/// assert_eq!(model.name(), "paper-fig10");
/// assert_eq!(model.spec(), &spec);
/// let err = vibrosync::scenarios::load("no-such-scenario").unwrap_err();
/// assert!(err.to_string().contains("paper-fig9"), "{err}"); // it lists the built-ins
/// # Ok::<(), vibrosync::Error>(())
/// ```
pub fn load(arg: &str) -> Result<(Spec, Model)> {
    let mut spec = read(arg, None)?;
    if spec.name.is_none() {
        if let Location::File(path) = locate(arg, None)? {
            spec.name = Some(
                path.file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default(),
            );
        }
    }
    let model = spec.validate().map_err(|e| Error::InScenario {
        scenario: arg.to_string(),
        error: Box::new(e),
    })?;
    Ok((spec, model))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_validates() {
        for name in super::names() {
            let m = super::builtin(name).unwrap().validate().unwrap();
            assert_eq!(m.name(), name);
        }
    }

    /// A fresh, empty directory for one test.
    fn fresh_dir(tag: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("vibrosync-scenarios-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn load_finds_a_builtin_by_name() {
        let (spec, model) = load("paper-fig10").unwrap();
        assert_eq!(spec.name.as_deref(), Some("paper-fig10"));
        assert_eq!(model.name(), "paper-fig10");
        assert_eq!(
            locate("paper-fig9", None).unwrap(),
            Location::Builtin("paper-fig9")
        );
    }

    #[test]
    fn an_unknown_name_lists_the_builtins() {
        let e = load("no-such-rig").unwrap_err();
        assert!(matches!(e, Error::ScenarioNotFound { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "'no-such-rig' is neither a built-in scenario (paper-fig9, paper-fig10, linear-screen, \
             planar-corotating, four-exciter) nor an existing file"
        );
    }

    #[test]
    fn a_missing_file_is_not_found_and_named() {
        let dir = fresh_dir("missing");
        let path = dir.join("absent.toml");
        let arg = path.to_str().unwrap();
        let e = load(arg).unwrap_err();
        assert!(matches!(e, Error::ScenarioNotFound { .. }), "{e:?}");
        assert!(e.to_string().contains(arg), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_file_that_is_not_utf8_names_the_byte_and_the_line() {
        let dir = fresh_dir("utf8");
        let path = dir.join("latin1.toml");
        std::fs::write(&path, b"name = \"rig\"\n# caf\xe9\nduration = 1.0\n").unwrap();
        let arg = path.to_str().unwrap();
        let e = load(arg).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "cannot read scenario file {arg}: not UTF-8 text: invalid byte 0xe9 at byte offset 18 (line 2)"
            )
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_file_is_loaded_and_named_after_its_stem() {
        let dir = fresh_dir("stem");
        let mut spec = builtin("paper-fig9").unwrap();
        spec.name = None;
        let path = dir.join("my-rig.toml");
        std::fs::write(&path, spec.to_toml()).unwrap();
        let (spec, model) = load(path.to_str().unwrap()).unwrap();
        assert_eq!(spec.name.as_deref(), Some("my-rig"));
        assert_eq!(model.name(), "my-rig");
        // The same file relative to its directory, and `read` leaves the name unset.
        let read_back = read("my-rig.toml", Some(&dir)).unwrap();
        assert_eq!(read_back.name, None);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn invalid_toml_names_the_file_and_the_location() {
        let dir = fresh_dir("toml");
        let path = dir.join("broken.toml");
        std::fs::write(&path, "duration = 1.0\n[body\nmass = 3\n").unwrap();
        let arg = path.to_str().unwrap();
        let e = load(arg).unwrap_err();
        let Error::InScenarioFile { path: shown, error } = &e else {
            panic!("expected InScenarioFile, got {e:?}");
        };
        assert_eq!(shown, arg);
        assert!(matches!(**error, Error::Parse(_)), "{error:?}");
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!("in {arg}: scenario could not be read: ")),
            "{msg}"
        );
        assert!(msg.contains("line 2"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_scenario_against_a_rule_names_the_scenario_and_the_field() {
        let dir = fresh_dir("rule");
        let mut spec = builtin("paper-fig9").unwrap();
        spec.rotors[1].mass = -7.6;
        let path = dir.join("heavy.toml");
        std::fs::write(&path, spec.to_toml()).unwrap();
        let arg = path.to_str().unwrap();
        let e = load(arg).unwrap_err();
        let Error::InScenario { scenario, error } = &e else {
            panic!("expected InScenario, got {e:?}");
        };
        assert_eq!(scenario, arg);
        assert!(matches!(**error, Error::Invalid(_)), "{error:?}");
        assert_eq!(
            e.to_string(),
            format!(
                "in scenario {arg}: scenario is invalid:\n  - rotor[1].mass: must be > 0, got -7.6"
            )
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_unreadable_file_is_a_read_error() {
        // A directory exists but cannot be read as a file.
        let dir = fresh_dir("unreadable");
        let sub = dir.join("rig.toml");
        std::fs::create_dir_all(&sub).unwrap();
        let arg = sub.to_str().unwrap();
        let e = load(arg).unwrap_err();
        assert!(matches!(e, Error::ScenarioRead { .. }), "{e:?}");
        assert!(
            e.to_string()
                .starts_with(&format!("cannot read scenario file {arg}: ")),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
