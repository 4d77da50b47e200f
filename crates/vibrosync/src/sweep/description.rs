//! The sweep description (TOML): a base scenario, axes, what to compute, overrides.
//!
//! Every field is documented in `docs/sweeps.md`.

use super::path;
use super::SweepError;
use crate::error::FieldError;
use serde::{Deserialize, Serialize};
use std::path::Path;
use toml::Value;

/// A sweep, as written in the TOML file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Short name (used in output).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text: what the sweep asks.
    #[serde(default)]
    pub description: Option<String>,
    /// Base scenario: a built-in scenario name or a path to a scenario TOML file (relative to
    /// the sweep file).
    pub base: String,
    /// `theory`, `simulation` or `both` (default `both`).
    #[serde(default)]
    pub compute: Option<String>,
    /// Inputs set on the base scenario before the axes: parameter path = TOML value
    /// (e.g. `duration = 25.0`, `"rotor[1].initial_angle" = 0.2`, `schedule = [...]`).
    #[serde(default)]
    pub overrides: Option<toml::Table>,
    /// The axes; the grid is their product.
    #[serde(default, rename = "axis")]
    pub axes: Vec<AxisSpec>,
    /// How theory and simulation are compared.
    #[serde(default)]
    pub compare: Option<CompareSpec>,
    /// Also the measured vibration of each window as columns (`w<k>_meas_*`, docs/sweeps.md;
    /// default `false`).
    #[serde(default)]
    pub measured: Option<bool>,
    /// Also the exact stability of each window's motor configuration (Floquet multipliers of
    /// the full model, `crate::stability`) as columns (`w<k>_exact_*`, docs/sweeps.md; default
    /// `false`).
    #[serde(default)]
    pub exact: Option<bool>,
    /// The simulations' solver: `answer` (default: the sweep's answer setting,
    /// [`super::ANSWER_RTOL`], unless the base scenario or the overrides set a solver field) or
    /// `scenario` (the scenario's own `[solver]`, as `vibrosync simulate` integrates it).
    #[serde(default)]
    pub solver: Option<String>,
}

/// One axis: a parameter path and its values (a range or a list).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Parameter path (`rotor[1].mass`, `body.stiffness.x`, `motor.motor2.voltage_rms`) or a
    /// derived input (`r_psi`, `eta`, `radius`).
    pub path: String,
    /// First value of a range.
    #[serde(default)]
    pub from: Option<f64>,
    /// Last value of a range (included).
    #[serde(default)]
    pub to: Option<f64>,
    /// Number of values of a range (>= 1).
    #[serde(default)]
    pub count: Option<u32>,
    /// `linear` (default) or `log` spacing of a range.
    #[serde(default)]
    pub scale: Option<String>,
    /// An explicit list of values (instead of a range).
    #[serde(default)]
    pub values: Option<Vec<f64>>,
}

/// Comparison of theory and simulation.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CompareSpec {
    /// Largest |theory - simulation| of 2alpha for agreement, deg (default
    /// [`DEFAULT_TOLERANCE_DEG`] = 1).
    #[serde(default)]
    pub tolerance_deg: Option<f64>,
}

/// Which solver the simulations of a sweep use (`solver` in the description).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverMode {
    /// The sweep's answer setting ([`super::ANSWER_METHOD`], [`super::ANSWER_RTOL`],
    /// [`super::ANSWER_MAX_STEP`]) where the base scenario and the overrides set no solver
    /// field; the scenario's own otherwise.
    Answer,
    /// The scenario's own `[solver]`, as `vibrosync simulate` integrates it.
    Scenario,
}

/// What is computed per point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compute {
    /// The averaged theory only.
    Theory,
    /// The time-domain simulation only.
    Simulation,
    /// Both, side by side.
    Both,
}

impl Compute {
    /// Theory requested.
    pub fn theory(self) -> bool {
        matches!(self, Compute::Theory | Compute::Both)
    }
    /// Simulation requested.
    pub fn simulation(self) -> bool {
        matches!(self, Compute::Simulation | Compute::Both)
    }
    /// Name as written in the description.
    pub fn name(self) -> &'static str {
        match self {
            Compute::Theory => "theory",
            Compute::Simulation => "simulation",
            Compute::Both => "both",
        }
    }
}

/// An axis with its values expanded.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Parameter path.
    pub path: String,
    /// The values, in order.
    pub values: Vec<f64>,
    /// Log spacing (for plots).
    pub log: bool,
}

/// Default tolerance of the phase comparison, deg.
pub const DEFAULT_TOLERANCE_DEG: f64 = 1.0;

fn fe(path: impl Into<String>, value: impl ToString, rule: impl Into<String>) -> FieldError {
    FieldError {
        path: path.into(),
        value: value.to_string(),
        rule: rule.into(),
    }
}

impl SweepSpec {
    /// Parses a sweep description from TOML text.
    pub fn from_toml(text: &str) -> Result<SweepSpec, SweepError> {
        toml::from_str(text)
            .map_err(|e| SweepError::Parse(crate::error::shorten_lines(&e.to_string())))
    }

    /// The compute mode, checked.
    pub fn compute_mode(&self) -> Result<Compute, FieldError> {
        match self.compute.as_deref() {
            None | Some("both") => Ok(Compute::Both),
            Some("theory") => Ok(Compute::Theory),
            Some("simulation") => Ok(Compute::Simulation),
            Some(other) => Err(fe(
                "compute",
                format!("\"{other}\""),
                "must be \"theory\", \"simulation\" or \"both\"",
            )),
        }
    }

    /// The simulations' solver mode (`solver`; default `answer`).
    pub fn solver_mode(&self) -> Result<SolverMode, FieldError> {
        match self.solver.as_deref() {
            None | Some("answer") => Ok(SolverMode::Answer),
            Some("scenario") => Ok(SolverMode::Scenario),
            Some(other) => Err(fe(
                "solver",
                format!("\"{other}\""),
                "must be \"answer\" (the sweep's answer setting, docs/sweeps.md) or \"scenario\" (the scenario's own [solver])",
            )),
        }
    }

    /// Expands and checks the axes. All violations are reported together. The size of the grid
    /// (the product of the counts and list lengths, in overflow-checked arithmetic) is checked
    /// first, so that no value is made for a grid over [`MAX_POINTS`].
    pub fn expand_axes(&self) -> Result<Vec<Axis>, Vec<FieldError>> {
        let mut errors = Vec::new();
        let mut axes = Vec::new();
        if self.axes.is_empty() {
            errors.push(fe("axis", "[]", "at least one [[axis]] is required"));
        }
        let sizes: Vec<u64> = self.axes.iter().map(AxisSpec::size).collect();
        let total = sizes.iter().try_fold(1u64, |n, &k| n.checked_mul(k));
        if !matches!(total, Some(n) if n <= MAX_POINTS as u64) {
            errors.push(fe(
                "axis",
                sizes
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(" x "),
                format!("the grid must have at most {MAX_POINTS} points"),
            ));
            return Err(errors);
        }
        for (i, a) in self.axes.iter().enumerate() {
            match expand_axis(i, a) {
                Ok(ax) => {
                    if axes.iter().any(|b: &Axis| b.path == ax.path) {
                        errors.push(fe(
                            format!("axis[{i}].path"),
                            format!("\"{}\"", ax.path),
                            "is swept by two axes",
                        ));
                    }
                    axes.push(ax);
                }
                Err(mut e) => errors.append(&mut e),
            }
        }
        if errors.is_empty() {
            Ok(axes)
        } else {
            Err(errors)
        }
    }

    /// Checks the name, which names the default output folder `out/sweep-NAME`: it must be a
    /// plain file name (not empty; no `/`, `\`, `..` or control characters), so that the
    /// folder stays inside `out`.
    pub fn check_name(&self) -> Result<(), FieldError> {
        match self.name.as_deref() {
            Some(n)
                if n.is_empty()
                    || n.contains(['/', '\\'])
                    || n.contains("..")
                    || n.chars().any(char::is_control) =>
            {
                Err(fe(
                    "name",
                    format!("{n:?}"),
                    "must be a plain file name (not empty; no '/', '\\', '..' or control characters)",
                ))
            }
            _ => Ok(()),
        }
    }

    /// Loads the base scenario (built-in name, or path relative to `dir`) as a TOML value with
    /// the overrides applied.
    pub fn base_value(&self, dir: Option<&Path>) -> Result<Value, SweepError> {
        let spec = match crate::scenarios::read(&self.base, dir) {
            Ok(spec) => spec,
            Err(crate::Error::ScenarioNotFound { known, .. }) => {
                return Err(SweepError::Invalid(vec![fe(
                    "base",
                    format!("\"{}\"", self.base),
                    format!("must be a built-in scenario ({known}) or an existing scenario file"),
                )]))
            }
            Err(crate::Error::ScenarioRead { path, reason }) => {
                return Err(SweepError::Invalid(vec![fe(
                    "base",
                    format!("\"{path}\""),
                    format!("cannot be read: {reason}"),
                )]))
            }
            Err(e) => return Err(SweepError::Scenario(e)),
        };
        let mut v = Value::try_from(&spec).map_err(|e| SweepError::Parse(e.to_string()))?;
        if let Some(o) = &self.overrides {
            let mut errors = Vec::new();
            apply_overrides(&mut v, "", o, &mut errors);
            if !errors.is_empty() {
                return Err(SweepError::Invalid(errors));
            }
        }
        Ok(v)
    }
}

/// Largest grid.
pub const MAX_POINTS: usize = 1_000_000;

fn apply_overrides(v: &mut Value, prefix: &str, table: &toml::Table, errors: &mut Vec<FieldError>) {
    for (k, val) in table {
        let p = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match val {
            // `body.stiffness.x = 1` in TOML is a nested table: descend.
            Value::Table(t) => apply_overrides(v, &p, t, errors),
            _ => {
                let r = if path::is_derived(&p) {
                    match val {
                        Value::Float(f) => path::set_number(v, &p, *f),
                        Value::Integer(i) => path::set_number(v, &p, *i as f64),
                        _ => Err("must be a number".into()),
                    }
                } else {
                    path::set_value(v, &p, val.clone())
                };
                if let Err(rule) = r {
                    errors.push(fe(format!("overrides.{p}"), val, rule));
                }
            }
        }
    }
}

impl AxisSpec {
    /// Number of values the axis asks for, before they are made: the length of `values`, else
    /// `count` (0 when neither is given; such an axis is refused when expanded).
    pub fn size(&self) -> u64 {
        match (&self.values, self.count) {
            (Some(vs), _) => vs.len() as u64,
            (None, Some(c)) => u64::from(c),
            (None, None) => 0,
        }
    }
}

fn expand_axis(i: usize, a: &AxisSpec) -> Result<Axis, Vec<FieldError>> {
    let p = |f: &str| format!("axis[{i}].{f}");
    let mut errors = Vec::new();
    let range_given = a.from.is_some() || a.to.is_some() || a.count.is_some();
    let log = match a.scale.as_deref() {
        None | Some("linear") => false,
        Some("log") => true,
        Some(s) => {
            errors.push(fe(
                p("scale"),
                format!("\"{s}\""),
                "must be \"linear\" or \"log\"",
            ));
            false
        }
    };
    let values = match (&a.values, range_given) {
        (Some(_), true) => {
            errors.push(fe(
                p("values"),
                "a list",
                "give either values or from/to/count, not both",
            ));
            vec![]
        }
        (Some(vs), false) => {
            if vs.is_empty() {
                errors.push(fe(p("values"), "[]", "must hold at least one value"));
            }
            for (k, v) in vs.iter().enumerate() {
                if !v.is_finite() {
                    errors.push(fe(format!("axis[{i}].values[{k}]"), v, "must be finite"));
                }
            }
            if a.scale.is_some() {
                errors.push(fe(
                    p("scale"),
                    a.scale.clone().unwrap_or_default(),
                    "applies to a range (from/to/count), not to a list of values",
                ));
            }
            vs.clone()
        }
        (None, _) => {
            let mut ok = true;
            let mut need = |name: &str, v: Option<f64>| match v {
                None => {
                    errors.push(fe(
                        p(name),
                        "missing",
                        "a range needs from, to and count (or give values)",
                    ));
                    ok = false;
                    0.0
                }
                Some(x) if !x.is_finite() => {
                    errors.push(fe(p(name), x, "must be finite"));
                    ok = false;
                    0.0
                }
                Some(x) => x,
            };
            let from = need("from", a.from);
            let to = need("to", a.to);
            let count = match a.count {
                None => {
                    errors.push(fe(
                        p("count"),
                        "missing",
                        "a range needs from, to and count (or give values)",
                    ));
                    ok = false;
                    0
                }
                Some(0) => {
                    errors.push(fe(p("count"), 0, "must be >= 1"));
                    ok = false;
                    0
                }
                Some(c) => c as usize,
            };
            if log && ok && (from <= 0.0 || to <= 0.0) {
                errors.push(fe(
                    p("from"),
                    format!("{from} .. {to}"),
                    "a log range needs from > 0 and to > 0",
                ));
                ok = false;
            }
            if ok {
                range(from, to, count, log)
            } else {
                vec![]
            }
        }
    };
    if a.path.is_empty() {
        errors.push(fe(p("path"), "\"\"", "must name a parameter"));
    }
    if errors.is_empty() {
        Ok(Axis {
            path: a.path.clone(),
            values,
            log,
        })
    } else {
        Err(errors)
    }
}

/// `count` values from `from` to `to` (both included), linear or geometric. The end points are
/// exact.
pub fn range(from: f64, to: f64, count: usize, log: bool) -> Vec<f64> {
    if count == 1 {
        return vec![from];
    }
    let n = (count - 1) as f64;
    (0..count)
        .map(|k| {
            if k == 0 {
                from
            } else if k == count - 1 {
                to
            } else {
                let s = k as f64 / n;
                if log {
                    (from.ln() + s * (to.ln() - from.ln())).exp()
                } else {
                    from + s * (to - from)
                }
            }
        })
        .collect()
}
