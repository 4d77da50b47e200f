//! Evaluating one point of a sweep: build the machine, run the theory and/or the simulation,
//! and flatten the results into named, typed cells. A failure becomes the point's `status`.
//!
//! The text form of a cell ([`Cell`]'s `Display`) is what `points.csv` and the journal
//! `points.jsonl` hold; [`PointRecord::from_text`] reads it back to the same typed cells.

use super::theory_adapter::{self, TheoryPoint};
use super::Plan;
use crate::analysis::{analyze_windows, WindowSummary};
use crate::model::Model;
use crate::units::wrap_pm180;
use std::fmt;

/// The value of one cell of a point.
#[derive(Debug, Clone)]
pub enum Cell {
    /// A number (NaN and infinities included).
    Number(f64),
    /// A count or index.
    Integer(u64),
    /// A yes/no result.
    Bool(bool),
    /// A text: names, a region label, the status.
    Text(String),
    /// No value: the point has no such result (e.g. the theory does not apply).
    Missing,
}

impl Cell {
    /// The number of a `Number` or `Integer` cell; `true`/`false` as 1/0.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Cell::Number(v) => Some(*v),
            Cell::Integer(v) => Some(*v as f64),
            Cell::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
            Cell::Text(_) | Cell::Missing => None,
        }
    }

    /// The value of a `Bool` cell.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Cell::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// The text of a `Text` cell.
    pub fn as_text(&self) -> Option<&str> {
        match self {
            Cell::Text(s) => Some(s),
            _ => None,
        }
    }

    /// Whether the cell has no value.
    pub fn is_missing(&self) -> bool {
        matches!(self, Cell::Missing)
    }

    /// Reads the text form of a cell of the given kind back. Text that the kind would not
    /// write (a journal edited by hand) is kept as `Text`, so that it is written back as found.
    pub fn parse(kind: CellKind, s: &str) -> Cell {
        let text = || Cell::Text(s.to_string());
        match kind {
            CellKind::Text => text(),
            _ if s.is_empty() => Cell::Missing,
            CellKind::Label => text(),
            CellKind::Integer => match s.parse::<u64>() {
                Ok(v) if v.to_string() == s => Cell::Integer(v),
                _ => text(),
            },
            CellKind::Number => match s.parse::<f64>() {
                Ok(v) if fmt_f64(v) == s => Cell::Number(v),
                _ => text(),
            },
            CellKind::Bool => match s {
                "true" => Cell::Bool(true),
                "false" => Cell::Bool(false),
                _ => text(),
            },
        }
    }
}

/// Two cells are equal when they hold the same value: numbers bit for bit, with every NaN
/// equal to every NaN (both are written `NaN`).
impl PartialEq for Cell {
    fn eq(&self, other: &Cell) -> bool {
        match (self, other) {
            (Cell::Number(a), Cell::Number(b)) => {
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
            }
            (Cell::Integer(a), Cell::Integer(b)) => a == b,
            (Cell::Bool(a), Cell::Bool(b)) => a == b,
            (Cell::Text(a), Cell::Text(b)) => a == b,
            (Cell::Missing, Cell::Missing) => true,
            _ => false,
        }
    }
}

/// The text form of the CSV and the journal: numbers in their shortest form that reads back to the same bits (`NaN`, `inf` as such), `true`/`false`, the text
/// as it is, and nothing for a missing value.
impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cell::Number(v) => f.write_str(&fmt_f64(*v)),
            Cell::Integer(v) => write!(f, "{v}"),
            Cell::Bool(b) => write!(f, "{b}"),
            Cell::Text(s) => f.write_str(s),
            Cell::Missing => Ok(()),
        }
    }
}

/// What a column holds, by its name: how its text form is read back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// `index`.
    Integer,
    /// The axes and every numeric result; empty = missing.
    Number,
    /// `wK_theory_synchronized`, `wK_synchronized`, `wK_settled`, `wK_agree`; empty = missing.
    Bool,
    /// `wK_theory_region`: a label; empty = missing.
    Label,
    /// `wK_motors_on` (empty when no motor is on) and `status`: text, also when empty.
    Text,
}

impl CellKind {
    /// The kind of a column of [`evaluate`]'s records.
    pub fn of(column: &str) -> CellKind {
        match column {
            "index" => return CellKind::Integer,
            "status" => return CellKind::Text,
            _ => {}
        }
        let suffix = column
            .strip_prefix('w')
            .and_then(|r| r.split_once('_'))
            .filter(|(k, _)| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
            .map(|(_, s)| s);
        match suffix {
            Some("motors_on") => CellKind::Text,
            Some(
                "theory_region" | "exact_verdict" | "exact_mode" | "exact_agreement"
                | "exact_no_orbit" | "averaged_class",
            ) => CellKind::Label,
            Some("theory_synchronized" | "synchronized" | "settled" | "agree" | "exact_agree") => {
                CellKind::Bool
            }
            _ => CellKind::Number,
        }
    }
}

/// The result of one point: its index in the grid and its cells (column, value) in order.
#[derive(Debug, Clone, PartialEq)]
pub struct PointRecord {
    /// Index of the point in the grid (last axis fastest).
    pub index: usize,
    /// (column, value) pairs; the last one is `status`.
    pub cells: Vec<(String, Cell)>,
}

impl PointRecord {
    /// The value of a column, if the point has it.
    pub fn get(&self, column: &str) -> Option<&Cell> {
        self.cells.iter().find(|(c, _)| c == column).map(|(_, v)| v)
    }

    /// `ok`, or the reasons the point failed.
    pub fn status(&self) -> &str {
        self.get("status").and_then(Cell::as_text).unwrap_or("")
    }

    /// The cells in their text form, as the journal stores them.
    pub fn text_cells(&self) -> Vec<(String, String)> {
        self.cells
            .iter()
            .map(|(c, v)| (c.clone(), v.to_string()))
            .collect()
    }

    /// A record from the text form of its cells (a journal line), each read by the kind of
    /// its column ([`CellKind::of`]).
    pub fn from_text(index: usize, cells: Vec<(String, String)>) -> PointRecord {
        let cells = cells
            .into_iter()
            .map(|(c, v)| {
                let cell = Cell::parse(CellKind::of(&c), &v);
                (c, cell)
            })
            .collect();
        PointRecord { index, cells }
    }
}

/// Formats a number so that it reads back to the same bits (`NaN`, `inf`, `-inf` as such).
pub fn fmt_f64(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v}")
    }
}

struct Cells(Vec<(String, Cell)>);

impl Cells {
    fn num(&mut self, c: impl Into<String>, v: f64) {
        self.0.push((c.into(), Cell::Number(v)));
    }
    fn text(&mut self, c: impl Into<String>, v: impl Into<String>) {
        self.0.push((c.into(), Cell::Text(v.into())));
    }
    fn opt(&mut self, c: impl Into<String>, v: Option<f64>) {
        self.0
            .push((c.into(), v.map_or(Cell::Missing, Cell::Number)));
    }
    fn flag(&mut self, c: impl Into<String>, v: Option<bool>) {
        self.0.push((c.into(), v.map_or(Cell::Missing, Cell::Bool)));
    }
    fn label(&mut self, c: impl Into<String>, v: Option<&str>) {
        self.0
            .push((c.into(), v.map_or(Cell::Missing, |s| Cell::Text(s.into()))));
    }
}

/// One line, no separators that would need care in a log (the CSV writer quotes anyway).
fn one_line(s: &str) -> String {
    s.split('\n')
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Evaluates point `index` of `plan`. Never panics on a bad machine: every failure (invalid
/// scenario, theory not applicable, integration failure, non-finite result, even a panic in the
/// solver) is recorded in `status`.
pub fn evaluate(plan: &Plan, index: usize) -> PointRecord {
    let values = plan.values(index);
    let mut cells = Cells(Vec::new());
    cells.0.push(("index".into(), Cell::Integer(index as u64)));
    for (a, v) in plan.axes.iter().zip(&values) {
        cells.num(a.path.clone(), *v);
    }
    let mut errors: Vec<String> = Vec::new();
    let body = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut c = Cells(Vec::new());
        let mut errs = Vec::new();
        match plan.model(&values) {
            Ok(model) => results(plan, &model, &mut c, &mut errs),
            Err(e) => errs.push(format!("invalid machine: {}", one_line(&e))),
        }
        (c, errs)
    }));
    match body {
        Ok((c, mut e)) => {
            cells.0.extend(c.0);
            errors.append(&mut e);
        }
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            errors.push(format!("internal error: {}", one_line(&msg)));
        }
    }
    let status = if errors.is_empty() {
        "ok".to_string()
    } else {
        errors.join("; ")
    };
    cells.text("status", status);
    PointRecord {
        index,
        cells: cells.0,
    }
}

fn results(plan: &Plan, model: &Model, c: &mut Cells, errs: &mut Vec<String>) {
    let mut b = vec![0.0];
    b.extend(model.run().event_times());
    b.push(model.run().duration());
    let n_windows = b.len() - 1;

    // Theory per schedule interval, computed once per motor configuration.
    let mut theory: Vec<Option<TheoryPoint>> = vec![None; n_windows];
    if plan.compute.theory() {
        let mut cache: Vec<(Vec<bool>, Result<TheoryPoint, String>)> = Vec::new();
        for (k, t) in theory.iter_mut().enumerate() {
            let on = model.run().motors_on_at(b[k]);
            if !cache.iter().any(|(o, _)| *o == on) {
                let r = theory_adapter::evaluate(model, &on).and_then(|t| {
                    let finite = t.speed_rpm.is_finite() || !t.synchronizable;
                    let angle_ok = !matches!(t.two_alpha_deg, Some(a) if !a.is_finite());
                    if finite && angle_ok {
                        Ok(t)
                    } else {
                        Err("non-finite result".into())
                    }
                });
                if let Err(e) = &r {
                    errs.push(format!("theory: {}", one_line(e)));
                }
                cache.push((on.clone(), r));
            }
            *t = cache
                .iter()
                .find(|(o, _)| *o == on)
                .and_then(|(_, r)| r.as_ref().ok().cloned());
        }
    }

    let mut windows: Option<Vec<WindowSummary>> = None;
    if plan.compute.simulation() {
        // The physical state only: the sweep reports no energy balance, and the accumulators
        // would cost a quarter of every evaluation.
        let dynamics = crate::dynamics::Dynamics::with_energy(model, false);
        // The accelerations only where the measured columns need them (one evaluation of the
        // right-hand side per sample saved otherwise; every other column the same).
        // Only the steady windows' samples (the columns are their analysis): the others are
        // neither interpolated nor kept.
        let spans = crate::analysis::steady_windows(model);
        let run = crate::simulate::simulate_spans(&dynamics, plan.measured, &spans);
        match run {
            Ok(r) => {
                let ws = analyze_windows(model, &r.trajectory);
                match first_non_finite(&ws) {
                    None => windows = Some(ws),
                    Some(what) => errs.push(format!("simulation: non-finite result ({what})")),
                }
            }
            Err(e) => errs.push(format!("simulation: {}", one_line(&e.to_string()))),
        }
    }

    // The exact stability of every configuration the schedule visits (its own settling runs).
    let exact = if plan.exact {
        match crate::stability::analyze_stability(
            model,
            &crate::stability::StabilityOptions::default(),
        ) {
            Ok(a) => Some(a),
            Err(e) => {
                errs.push(format!("exact stability: {}", one_line(&e.to_string())));
                None
            }
        }
    } else {
        None
    };

    let nr = model.machine().rotors().len();
    let names = amplitude_names(model);
    for k in 0..n_windows {
        let p = format!("w{}_", k + 1);
        let on = model.run().motors_on_at(b[k]);
        let on_names: Vec<&str> = model
            .machine()
            .motors()
            .iter()
            .zip(&on)
            .filter(|(_, &o)| o)
            .map(|(m, _)| m.name.as_str())
            .collect();
        c.text(format!("{p}motors_on"), on_names.join("+"));
        if plan.compute.theory() {
            // Numbers the theory does not have (no state: NaN) are empty cells, not NaN.
            let t = theory[k].as_ref();
            c.flag(
                format!("{p}theory_synchronized"),
                t.map(|t| t.predicts_synchronization()),
            );
            c.opt(
                format!("{p}theory_2alpha_deg"),
                t.and_then(|t| t.two_alpha_deg),
            );
            c.opt(
                format!("{p}theory_speed_rpm"),
                t.map(|t| t.speed_rpm).filter(|v| v.is_finite()),
            );
            // The margin of a state where there is one; where there is none, the best value
            // over the operating range in its own column (never a margin of a state that does
            // not exist).
            c.opt(
                format!("{p}theory_margin"),
                t.filter(|t| t.best_margin.is_none()).map(|t| t.margin()),
            );
            c.opt(
                format!("{p}theory_best_margin"),
                t.and_then(|t| t.best_margin),
            );
            c.opt(
                format!("{p}theory_tc_nm"),
                t.map(|t| t.tc_nm).filter(|v| v.is_finite()),
            );
            c.opt(
                format!("{p}theory_td_nm"),
                t.map(|t| t.td_nm).filter(|v| v.is_finite()),
            );
            c.opt(
                format!("{p}theory_zeta"),
                t.map(|t| t.zeta).filter(|v| v.is_finite()),
            );
            c.opt(
                format!("{p}theory_h0"),
                t.map(|t| t.h0).filter(|v| v.is_finite()),
            );
            c.label(format!("{p}theory_region"), t.map(|t| t.region().label()));
        }
        let w = windows.as_ref().and_then(|ws| ws.get(k));
        if plan.compute.simulation() {
            c.flag(format!("{p}synchronized"), w.and_then(|w| w.synchronized));
            c.flag(format!("{p}settled"), w.and_then(|w| w.settled));
            for j in 1..nr {
                let sfx = if nr == 2 {
                    String::new()
                } else {
                    format!("_1{}", j + 1)
                };
                // A mean phase only where the rotors are locked: a drifting phase has none.
                c.opt(
                    format!("{p}2alpha_deg{sfx}"),
                    w.filter(|w| w.synchronized == Some(true))
                        .and_then(|w| w.phase_deg.get(j - 1).copied()),
                );
                c.opt(
                    format!("{p}spread_deg{sfx}"),
                    w.and_then(|w| w.phase_spread_deg.get(j - 1).copied()),
                );
                c.opt(
                    format!("{p}drift_deg{sfx}"),
                    w.and_then(|w| w.phase_drift_deg.get(j - 1).copied()),
                );
            }
            for i in 0..nr {
                c.opt(
                    format!("{p}speed_rpm_{}", i + 1),
                    w.and_then(|w| w.speed_rpm.get(i).copied()),
                );
            }
            for n in &names {
                c.opt(
                    format!("{p}amp_{n}"),
                    w.and_then(|w| w.amplitudes.get(n).copied()),
                );
            }
            if plan.measured {
                measured_cells(model, &p, w.and_then(|w| w.measured.as_ref()), c);
            }
        }
        if plan.exact {
            let st = exact
                .as_ref()
                .and_then(|a| a.configurations.iter().find(|c| c.motors_on == on));
            exact_cells(&p, nr, st, c);
        }
        if plan.compute.theory() && plan.compute.simulation() {
            let (err, agree) = match (theory[k].as_ref(), w) {
                (Some(t), Some(w)) => {
                    let sim_sync = w.synchronized.unwrap_or(false);
                    let th_sync = t.predicts_synchronization();
                    let err = match (t.two_alpha_deg, w.phase_deg.first()) {
                        (Some(a), Some(b)) if th_sync && sim_sync => Some(wrap_pm180(a - b)),
                        _ => None,
                    };
                    let agree = th_sync == sim_sync
                        && !matches!(err, Some(e) if e.abs() > plan.tolerance_deg);
                    (err, Some(agree))
                }
                _ => (None, None),
            };
            c.opt(format!("{p}phase_error_deg"), err);
            c.flag(format!("{p}agree"), agree);
        }
    }
}

/// The exact stability's columns of one window (`exact = true`; docs/sweeps.md): the verdict
/// of the full model's orbit for the window's motor configuration, its dominant multiplier
/// (rate, modulus, mode), the orbit's speed and phases, the averaged theory's class and slowest
/// eigenvalue, and how the two compare. Empty cells where there is no orbit (the verdict says
/// `no_orbit`) or the exact analysis failed (then the point's status says why).
fn exact_cells(
    p: &str,
    nr: usize,
    st: Option<&crate::stability::ConfigurationStability>,
    c: &mut Cells,
) {
    let label = |s: &str| s.replace(' ', "_");
    c.label(
        format!("{p}exact_verdict"),
        st.map(|s| label(s.exact_class())).as_deref(),
    );
    let v = st.and_then(|s| s.verdict.as_ref());
    c.opt(format!("{p}exact_rate_per_s"), v.map(|v| v.dominant_rate));
    c.opt(format!("{p}exact_modulus"), v.map(|v| v.dominant_modulus));
    c.label(
        format!("{p}exact_mode"),
        v.map(|v| v.dominant_mode.as_str()),
    );
    // The slowest rotor mode, the one the averaged theory's eigenvalues describe.
    c.opt(
        format!("{p}exact_rotor_rate_per_s"),
        st.filter(|s| s.verdict.is_some()).and_then(|s| {
            s.multipliers
                .iter()
                .filter(|m| m.kind == crate::stability::ModeKind::Rotors)
                .map(|m| m.rate)
                .reduce(f64::max)
        }),
    );
    let o = st.and_then(|s| s.orbit.as_ref());
    c.opt(format!("{p}exact_speed_rpm"), o.map(|o| o.speed_rpm));
    for j in 1..nr {
        let sfx = if nr == 2 {
            String::new()
        } else {
            format!("_1{}", j + 1)
        };
        c.opt(
            format!("{p}exact_2alpha_deg{sfx}"),
            o.and_then(|o| o.phases_deg.get(j - 1).copied()),
        );
    }
    c.opt(format!("{p}exact_residual"), o.map(|o| o.residual));
    c.label(
        format!("{p}exact_no_orbit"),
        st.and_then(|s| s.no_orbit.as_deref()),
    );
    c.label(
        format!("{p}averaged_class"),
        st.map(|s| label(&s.averaged_class)).as_deref(),
    );
    c.opt(
        format!("{p}averaged_rate_per_s"),
        st.and_then(|s| s.averaged_eigenvalues.iter().map(|e| e[0]).reduce(f64::max)),
    );
    let a = st.map(|s| s.agreement());
    c.label(format!("{p}exact_agreement"), a.map(|a| a.label()));
    c.flag(format!("{p}exact_agree"), a.and_then(|a| a.agree()));
}

/// The measured vibration's columns of one window (`measured = true`; docs/sweeps.md): per
/// point (G first) displacement, velocity, acceleration in g, stroke and direction; the total
/// dynamic support force; per motor input, output, efficiency, power factor and RMS current.
/// Empty cells where the window has no measurement.
fn measured_cells(model: &Model, p: &str, m: Option<&crate::measure::Measured>, c: &mut Cells) {
    let mut names = vec!["G".to_string()];
    names.extend(model.machine().points().iter().map(|q| q.name.clone()));
    for (k, n) in names.iter().enumerate() {
        let pt = m.and_then(|m| m.points.get(k));
        c.opt(format!("{p}meas_{n}.disp_m"), pt.map(|v| v.displacement_m));
        c.opt(format!("{p}meas_{n}.vel_m_s"), pt.map(|v| v.velocity_m_s));
        c.opt(format!("{p}meas_{n}.acc_g"), pt.map(|v| v.acceleration_g));
        c.opt(format!("{p}meas_{n}.stroke_m"), pt.map(|v| v.stroke_m));
        c.opt(format!("{p}meas_{n}.dir_deg"), pt.map(|v| v.direction_deg));
    }
    c.opt(
        format!("{p}meas_support_force_n"),
        m.map(|m| m.support_total.force_amplitude_n),
    );
    for (k, mo) in model.machine().motors().iter().enumerate() {
        let q = m.and_then(|m| m.motors.get(k));
        let n = &mo.name;
        c.opt(format!("{p}meas_{n}.input_w"), q.map(|v| v.input_w));
        c.opt(format!("{p}meas_{n}.output_w"), q.map(|v| v.output_w));
        c.opt(
            format!("{p}meas_{n}.efficiency"),
            q.and_then(|v| v.efficiency),
        );
        c.opt(
            format!("{p}meas_{n}.power_factor"),
            q.and_then(|v| v.power_factor),
        );
        c.opt(
            format!("{p}meas_{n}.current_rms_a"),
            q.map(|v| v.current_rms_a),
        );
    }
}

/// Names of the amplitudes the analysis reports for this model, in its order.
fn amplitude_names(model: &Model) -> Vec<String> {
    let mut v: Vec<String> = model
        .machine()
        .body()
        .dofs
        .iter()
        .map(|d| format!("{}_{}", d.name(), d.unit()))
        .collect();
    for p in model.machine().points() {
        for axis in ["x", "y", "z"] {
            v.push(format!("{}.{}_m", p.name, axis));
        }
    }
    v.sort();
    v
}

fn first_non_finite(ws: &[WindowSummary]) -> Option<String> {
    for (k, w) in ws.iter().enumerate() {
        let k = k + 1;
        for (i, v) in w.speed_rpm.iter().enumerate() {
            if !v.is_finite() {
                return Some(format!("w{k}_speed_rpm_{} = {}", i + 1, fmt_f64(*v)));
            }
        }
        for v in &w.phase_deg {
            if !v.is_finite() {
                return Some(format!("w{k}_2alpha_deg = {}", fmt_f64(*v)));
            }
        }
        for (n, v) in &w.amplitudes {
            if !v.is_finite() {
                return Some(format!("w{k}_amp_{n} = {}", fmt_f64(*v)));
            }
        }
    }
    None
}
