//! Collecting what a validation finds: every violated rule (field path, value, rule) and every
//! resolved parameter with its source. Used by the model's validation and by each motor kind's.

use crate::error::FieldError;
use crate::provenance::{Resolved, Source};

/// The violations and resolved values collected while validating (one section, one motor
/// table, a whole scenario).
#[derive(Debug, Default)]
pub struct Check {
    /// Field errors, in the order found.
    pub errors: Vec<FieldError>,
    /// Resolved values, in the order found.
    pub resolved: Vec<Resolved>,
}

impl Check {
    /// Records an error: field path, offending value, rule.
    pub fn err(&mut self, path: impl Into<String>, value: impl ToString, rule: impl Into<String>) {
        self.errors.push(FieldError {
            path: path.into(),
            value: value.to_string(),
            rule: rule.into(),
        });
    }
    /// Whether `v` is finite (else an error).
    pub fn finite(&mut self, path: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.err(path, v, "must be a finite number");
            false
        } else {
            true
        }
    }
    /// `v` must be finite and > 0.
    pub fn positive(&mut self, path: &str, v: f64) {
        if self.finite(path, v) && v <= 0.0 {
            self.err(path, v, "must be > 0");
        }
    }
    /// `v` must be finite and >= 0.
    pub fn non_negative(&mut self, path: &str, v: f64) {
        if self.finite(path, v) && v < 0.0 {
            self.err(path, v, "must be >= 0");
        }
    }
    /// Records a resolved value.
    pub fn note(&mut self, name: &str, value: f64, unit: &str, source: Source, note: &str) {
        self.resolved.push(Resolved {
            name: name.to_string(),
            value,
            unit: unit.to_string(),
            source,
            note: note.to_string(),
        });
    }
    /// A field that the kind `kind` requires: its value, or an error and NaN when it is missing
    /// (a scenario file reports a missing field when it is parsed; this catches specs built in
    /// code).
    pub fn required(&mut self, path: &str, v: Option<f64>, kind: &str) -> f64 {
        match v {
            Some(v) => v,
            None => {
                self.err(
                    path,
                    "missing",
                    format!("is required for kind = \"{kind}\""),
                );
                f64::NAN
            }
        }
    }
}

/// [`Source::Scenario`] when the field was given, else [`Source::Default`].
pub fn src(given: bool) -> Source {
    if given {
        Source::Scenario
    } else {
        Source::Default
    }
}
