//! Provenance of every resolved parameter: its value, unit and where it came from (the
//! scenario, a default, a convenience input, or an explicit variant), for the summaries. Plain
//! data at the bottom of the library, so that every part that resolves parameters (the model's
//! validation, each motor kind) can record them; re-exported as `model::{Resolved, Source}`.

use serde::Serialize;

/// Where a resolved parameter came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// Written in the scenario.
    Scenario,
    /// Not written: the documented default was used.
    Default,
    /// Computed from a convenience input (the note says from what).
    Derived,
    /// Changed after loading by an explicit variant of the model ([`crate::model::Model::variant`]);
    /// the note says by what.
    Override,
}

/// One resolved parameter, for the summary: name, value, unit and where it came from.
#[derive(Debug, Clone, Serialize)]
pub struct Resolved {
    /// Field path.
    pub name: String,
    /// Value; NaN (and absent from the JSON) for a setting that is not a number, whose note
    /// then holds the setting (`solver.method`: `dop853`).
    #[serde(skip_serializing_if = "is_nan")]
    pub value: f64,
    /// Unit.
    pub unit: String,
    /// Source.
    pub source: Source,
    /// Free note (for derived values: from what).
    #[serde(skip_serializing_if = "String::is_empty")]
    pub note: String,
}

fn is_nan(v: &f64) -> bool {
    v.is_nan()
}

impl Resolved {
    /// One line for people: `name = value unit (source) — note`; a setting without a number
    /// (value NaN) shows its note as the value.
    pub fn describe(&self) -> String {
        let how = match self.source {
            Source::Scenario => "scenario",
            Source::Default => "default",
            Source::Derived => "derived",
            Source::Override => "override",
        };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        if self.value.is_nan() {
            format!("{} = {} ({how})", self.name, self.note)
        } else if self.note.is_empty() {
            format!(
                "{} = {}{unit} ({how})",
                self.name,
                crate::units::fmt_num(self.value)
            )
        } else {
            format!(
                "{} = {}{unit} ({how}) — {}",
                self.name,
                crate::units::fmt_num(self.value),
                self.note
            )
        }
    }
}
