//! Terminal output of the commands: `--quiet` (nothing on stdout on success, see [`set_quiet`]),
//! and the parameters that were not taken from the scenario, as a count line or as a table
//! (`--verbose`).

use std::io::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};
use vibrosync::model::{Resolved, Source};

/// Set once by `--quiet`, before a command runs.
static QUIET: AtomicBool = AtomicBool::new(false);

/// Turns the command's normal output on stdout (and its notes and progress on stderr) off or on;
/// errors are printed either way.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `--quiet` was given.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// `println!` unless `--quiet` was given.
macro_rules! say {
    ($($arg:tt)*) => {
        if !$crate::terminal::quiet() {
            println!($($arg)*);
        }
    };
}
pub(crate) use say;

/// Writes a whole report to stdout unless `--quiet` was given (a reader that went away is not
/// an error).
pub fn print_text(text: &str) {
    if !quiet() {
        let _ = std::io::stdout().lock().write_all(text.as_bytes());
    }
}

/// The parameters of a model that did not come from the scenario file: defaults, derived
/// values and overrides, in the model's order.
pub fn not_from_scenario(resolved: &[Resolved]) -> Vec<&Resolved> {
    resolved
        .iter()
        .filter(|p| p.source != Source::Scenario)
        .collect()
}

/// The short form: how many parameters were not taken from the scenario, and where the list is
/// (`json`: the file and field that hold it).
pub fn count_line(n: usize, json: &str) -> String {
    format!(
        "{n} parameter{} not from the scenario (defaults/derived): see {json}, or --verbose",
        if n == 1 { "" } else { "s" }
    )
}

/// Longest setting without a number that the table shows in its value column.
const SETTING: usize = 16;

/// The long form (`--verbose`): one row per parameter, columns name, value, unit, source and
/// note aligned, under a header row. A setting without a number (value NaN), which [`Resolved`]
/// keeps in the note, is shown as the value when it is short (`dop853`), else as the note.
pub fn table(params: &[&Resolved]) -> Vec<String> {
    let rows: Vec<[String; 5]> = params
        .iter()
        .map(|p| {
            let source = match p.source {
                Source::Scenario => "scenario",
                Source::Default => "default",
                Source::Derived => "derived",
                Source::Override => "override",
            };
            // A setting without a number: a short one is the value, a long one (a sentence) the
            // note, under "-"; its unit is part of its words.
            let (value, unit, note) = if p.value.is_nan() && p.note.chars().count() <= SETTING {
                (p.note.clone(), String::new(), String::new())
            } else if p.value.is_nan() {
                ("-".to_string(), String::new(), p.note.clone())
            } else {
                (
                    vibrosync::units::fmt_num(p.value),
                    p.unit.clone(),
                    p.note.clone(),
                )
            };
            [p.name.clone(), value, unit, source.to_string(), note]
        })
        .collect();
    let header = ["name", "value", "unit", "source", "note"].map(String::from);
    let mut width = [0usize; 5];
    for row in std::iter::once(&header).chain(&rows) {
        for (w, cell) in width.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    std::iter::once(&header)
        .chain(&rows)
        .map(|row| {
            let mut line = String::new();
            for (k, cell) in row.iter().enumerate() {
                if k + 1 == row.len() {
                    line.push_str(cell);
                } else {
                    let pad = width[k] - cell.chars().count();
                    line.push_str(cell);
                    line.push_str(&" ".repeat(pad + 2));
                }
            }
            line.trim_end().to_string()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(name: &str, value: f64, unit: &str, source: Source, note: &str) -> Resolved {
        Resolved {
            name: name.into(),
            value,
            unit: unit.into(),
            source,
            note: note.into(),
        }
    }

    #[test]
    fn table_aligns_columns_and_shows_settings_as_values() {
        // Every column starts at the same character in every row.
        let col = |row: &str, word: &str| row.find(word).unwrap();
        let a = p("gravity", 0.0, "m/s^2", Source::Default, "along -y");
        let b = p("solver.method", f64::NAN, "", Source::Default, "dop853");
        let c = p("rotor[0].position[2]", 0.3238, "m", Source::Derived, "l0");
        let long = "4 s, or half of an interval shorter than 8 s";
        let d = p("analysis.window", f64::NAN, "s", Source::Default, long);
        let rows = table(&[&a, &b, &c, &d]);
        assert_eq!(rows.len(), 5);
        // A long setting goes to the note column, its unit not repeated.
        assert_eq!(col(&rows[0], "value"), col(&rows[4], "- "));
        assert_eq!(col(&rows[0], "note"), col(&rows[4], long));
        assert!(!rows[4].contains(" s  default"));
        assert_eq!(col(&rows[0], "value"), col(&rows[1], "0 "));
        assert_eq!(col(&rows[0], "value"), col(&rows[2], "dop853"));
        assert_eq!(col(&rows[0], "source"), col(&rows[3], "derived"));
        assert_eq!(col(&rows[0], "note"), col(&rows[1], "along -y"));
        // The setting is the value, not repeated as a note.
        assert_eq!(rows[2].matches("dop853").count(), 1);
        assert!(rows[2].ends_with("default"));
    }

    #[test]
    fn count_line_says_how_many() {
        assert!(count_line(1, "x").starts_with("1 parameter not"));
        assert!(count_line(15, "summary.json `parameters`").starts_with("15 parameters not"));
    }
}
