//! Error types of the library.

use std::fmt;

/// One violated rule in a scenario: the field path, the offending value and the rule.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Path of the field, e.g. `rotor[1].mass`.
    pub path: String,
    /// The value found, as written (or `missing`).
    pub value: String,
    /// The rule it breaks, e.g. `must be > 0`.
    pub rule: String,
}

/// Longest value a message quotes in full; a longer one (a 300-digit number, a 200 KB string)
/// is shown by its first and last 40 characters and its length.
pub const QUOTED_VALUE: usize = 100;

/// `value` as a message quotes it: in full up to [`QUOTED_VALUE`] characters, else its first and
/// last 40 characters and how many there are.
pub fn quoted(value: &str) -> String {
    let n = value.chars().count();
    if n <= QUOTED_VALUE {
        return value.to_string();
    }
    let head: String = value.chars().take(40).collect();
    let tail: String = value.chars().skip(n - 40).collect();
    format!("{head}...{tail} ({n} characters)")
}

impl fmt::Display for FieldError {
    /// `path: rule, got value`, the value abbreviated by [`quoted`].
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {}, got {}",
            self.path,
            self.rule,
            quoted(&self.value)
        )
    }
}

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scenario text is not valid TOML or does not match the format.
    #[error("scenario could not be read: {0}")]
    Parse(String),
    /// The scenario parses but breaks one or more physical or structural rules.
    #[error("scenario is invalid:\n{}", format_list(.0))]
    Invalid(Vec<FieldError>),
    /// Settings of a command (not of the scenario) break a rule.
    #[error("invalid settings:\n{}", format_list(.0))]
    InvalidSettings(Vec<FieldError>),
    /// A run refused before it starts: its estimated work exceeds the budget
    /// (docs/limits.md); the message names the estimate and the setting to change.
    #[error("run refused before it starts: {0}")]
    Budget(String),
    /// The integrator failed (step size underflow, non-finite state, too many steps).
    #[error("integration failed at t = {t:.6} s: {reason}")]
    Integration {
        /// Time at which the failure happened, s.
        t: f64,
        /// What went wrong.
        reason: String,
    },
    /// A name that is not a built-in scenario.
    #[error("unknown built-in scenario '{0}' (known: {1})")]
    UnknownScenario(String, String),
    /// A scenario argument that is neither a built-in name nor an existing file.
    #[error("'{given}' is neither a built-in scenario ({known}) nor an existing file")]
    ScenarioNotFound {
        /// The argument as given.
        given: String,
        /// The built-in names, comma separated.
        known: String,
    },
    /// A scenario file that exists but cannot be read.
    #[error("cannot read scenario file {path}: {reason}")]
    ScenarioRead {
        /// The file as given.
        path: String,
        /// What the operating system said.
        reason: String,
    },
    /// The text of a scenario file could not be parsed ([`Error::Parse`]): the file and the
    /// error.
    #[error("in {path}: {error}")]
    InScenarioFile {
        /// The file as given.
        path: String,
        /// The parse error.
        error: Box<Error>,
    },
    /// A scenario (built-in or file) that parses but does not validate: the scenario as given
    /// and the error (usually [`Error::Invalid`]).
    #[error("in scenario {scenario}: {error}")]
    InScenario {
        /// The built-in name or file as given.
        scenario: String,
        /// The validation error.
        error: Box<Error>,
    },
    /// The averaged theory does not apply to this machine.
    #[error("the averaged theory does not apply: {0}")]
    TheoryNotApplicable(String),
}

fn format_list(errors: &[FieldError]) -> String {
    errors
        .iter()
        .map(|e| format!("  - {e}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Result alias of the library.
pub type Result<T> = std::result::Result<T, Error>;

/// Longest line an error message echoes, in characters.
pub const MAX_ECHO_CHARS: usize = 160;

/// A parser's message with every line longer than [`MAX_ECHO_CHARS`] cut, saying how much was
/// left out: an error about a 200 KB line or a 300-digit number stays readable.
pub fn shorten_lines(text: &str) -> String {
    text.lines()
        .map(|l| {
            let n = l.chars().count();
            if n > MAX_ECHO_CHARS {
                let head: String = l.chars().take(MAX_ECHO_CHARS).collect();
                format!("{head}... ({} more characters)", n - MAX_ECHO_CHARS)
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    #[test]
    fn long_lines_are_cut_and_say_how_much() {
        let long = format!("x = 1e{}", "9".repeat(300));
        let s = super::shorten_lines(&format!("short\n{long}"));
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines[0], "short");
        assert_eq!(
            lines[1].chars().count(),
            160 + " (146 more characters)".len() + 3
        );
        assert!(
            lines[1].ends_with("... (146 more characters)"),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn a_long_value_is_quoted_by_its_ends_and_its_length() {
        let digits = format!("-1{}", "0".repeat(300));
        let e = super::FieldError {
            path: "body.mass".into(),
            value: digits.clone(),
            rule: "must be > 0".into(),
        };
        let text = e.to_string();
        assert!(
            text.starts_with("body.mass: must be > 0, got -1000"),
            "{text}"
        );
        assert!(
            text.ends_with("000 (302 characters)") && text.len() < 140,
            "{text}"
        );
        // The field keeps the whole value for programs.
        assert_eq!(e.value, digits);
        let short = super::FieldError {
            path: "p".into(),
            value: "-6".into(),
            rule: "must be > 0".into(),
        };
        assert_eq!(short.to_string(), "p: must be > 0, got -6");
    }
}
