//! One-parameter curves of the general averaged theory: the paper's Figs. 2-7 kind of curves
//! (synchronization torque, ability coefficient, stable phase, stability, amplitudes) for any
//! machine against one scenario input.
//!
//! [`curves_vs`] sets the input named by a parameter path ([`super::path`], the syntax of the
//! sweep axes) to each of `count` evenly spaced values, validates the scenario again (a value
//! that breaks a rule is a gap in the curves, recorded with its error) and runs the general
//! theory ([`crate::theory::general`], docs/theory.md §14) for the motor configuration with
//! every motor on. Each point reports the stable steady state with the highest speed; where the
//! theory finds none the state's columns are NaN.

use super::path;
use crate::error::{Error, FieldError, Result};
use crate::model::Model;
use crate::spec::Spec;
use crate::theory::general::{general_configuration, GeneralOptions, GeneralSteadyState};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use toml::Value;

/// Largest number of values of a curve.
pub const MAX_COUNT: usize = 2000;

/// The stable steady state at one parameter value (docs/theory.md §14).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize)]
pub struct CurveState {
    /// Synchronous speed, r/min.
    pub speed_rpm: f64,
    /// phi_1 - phi_k for k = 2..N in [0, 360), deg.
    pub phases_deg: Vec<f64>,
    /// Largest real part of the eigenvalues of the linearization, 1/s (negative: stable; the
    /// distance from zero is the stability margin, the decay rate of the slowest mode).
    pub max_re_eigenvalue: f64,
    /// N = 2: T_C, the amplitude of the synchronization torque (eq. 21), N m.
    pub T_C: Option<f64>,
    /// N = 2: T_D = T_R,1 - T_R,2, the difference of the residual torques (eq. 21), N m.
    pub T_D: Option<f64>,
    /// N = 2: zeta = |T_C / T_L|, the coefficient of synchronization ability (eq. 23).
    pub zeta: Option<f64>,
    /// Per rotor: the largest synchronization torque over the phases (§14.3), N m.
    pub sync_torque_amplitude: Vec<f64>,
    /// Per rotor: the vibration load L_ii of its own response (§14.3), N m.
    pub vibration_load: Vec<f64>,
    /// Per point of [`Curves::points`]: the semi-major axis of its path, m.
    pub semi_major_m: Vec<f64>,
}

/// The result at one parameter value.
#[derive(Debug, Clone, Serialize)]
pub struct CurvePoint {
    /// The parameter value.
    pub value: f64,
    /// `ok` (a stable state), `no stable state: <verdict>`, or `invalid: <rules>` (the
    /// scenario with this value does not validate: a gap in the curves).
    pub status: String,
    /// Number of steady states found (stable or not); 0 for an invalid value.
    pub states: usize,
    /// The stable state with the highest speed, if any.
    pub stable: Option<CurveState>,
    /// Without a stable state: the smallest of the steady states' largest eigenvalue real
    /// parts (> 0: how unstable the least unstable state is), 1/s.
    pub least_unstable_re_eigenvalue: Option<f64>,
}

/// Curves of the general theory against one parameter.
#[derive(Debug, Clone, Serialize)]
pub struct Curves {
    /// Scenario name.
    pub scenario: String,
    /// The parameter path.
    pub path: String,
    /// Unit of the parameter (empty: dimensionless or not known).
    pub unit: String,
    /// Number of rotors N.
    pub rotors: usize,
    /// Names of the motors that are on (all of them).
    pub motors_on: Vec<String>,
    /// Names of the points whose motion is reported: the named body points, then the rotor
    /// centres (`rotor[i]`).
    pub points: Vec<String>,
    /// One entry per value, in increasing order.
    pub values: Vec<CurvePoint>,
}

fn settings(path: &str, value: String, rule: impl Into<String>) -> Error {
    Error::InvalidSettings(vec![FieldError {
        path: path.into(),
        value,
        rule: rule.into(),
    }])
}

fn deserialize(v: &Value) -> std::result::Result<Spec, String> {
    v.clone()
        .try_into::<Spec>()
        .map_err(|e| e.to_string().trim().replace('\n', " "))
}

/// Unit of a parameter path: of the derived inputs, else as the model resolves it.
fn unit_of(model: &Model, p: &str) -> String {
    match p {
        "r_psi" | "eta" => String::new(),
        "radius" | "spacing" => "m".into(),
        _ if p.contains(".position[") => "m".into(),
        _ => model
            .resolved()
            .iter()
            .find(|r| r.name == p)
            .map(|r| r.unit.clone())
            .filter(|u| u != "1" && u != "-")
            .unwrap_or_default(),
    }
}

/// The machine with the parameter at `v`: the scenario value with the path set, read and
/// validated again.
fn model_at(base: &Value, p: &str, v: f64) -> std::result::Result<Model, String> {
    let mut val = base.clone();
    path::set_number(&mut val, p, v)?;
    deserialize(&val)?.validate().map_err(|e| match e {
        Error::Invalid(rules) => rules
            .iter()
            .map(|r| r.to_string())
            .collect::<Vec<_>>()
            .join("; "),
        e => e.to_string(),
    })
}

fn state_of(s: &GeneralSteadyState) -> CurveState {
    CurveState {
        speed_rpm: s.speed_rpm,
        phases_deg: s.phases_deg.clone(),
        max_re_eigenvalue: s.eigenvalues.first().map_or(f64::NAN, |e| e[0]),
        T_C: s.pair.as_ref().map(|q| q.T_C),
        T_D: s.pair.as_ref().map(|q| q.T_D),
        zeta: s.pair.as_ref().map(|q| q.zeta),
        sync_torque_amplitude: s.rotors.iter().map(|r| r.sync_torque_amplitude).collect(),
        vibration_load: s.rotors.iter().map(|r| r.vibration_load).collect(),
        semi_major_m: s.points.iter().map(|p| p.path.semi_axes_m[0]).collect(),
    }
}

fn point_at(base: &Value, p: &str, v: f64) -> CurvePoint {
    let model = match model_at(base, p, v) {
        Ok(m) => m,
        Err(e) => {
            return CurvePoint {
                value: v,
                status: format!("invalid: {e}"),
                states: 0,
                stable: None,
                least_unstable_re_eigenvalue: None,
            }
        }
    };
    let on = vec![true; model.machine().motors().len()];
    let cfg = general_configuration(&model, &on, &GeneralOptions::default());
    let stable = cfg.stable().map(state_of);
    let least_unstable = if stable.is_none() {
        cfg.steady_states
            .iter()
            .filter_map(|s| s.eigenvalues.first().map(|e| e[0]))
            .reduce(f64::min)
    } else {
        None
    };
    CurvePoint {
        value: v,
        status: if stable.is_some() {
            "ok".into()
        } else {
            format!("no stable state: {}", cfg.verdict)
        },
        states: cfg.steady_states.len(),
        stable,
        least_unstable_re_eigenvalue: least_unstable,
    }
}

/// The general theory's stable state (all motors on) at `count` evenly spaced values of the
/// parameter `path` from `from` to `to` (both included), in parallel.
///
/// Refused (as [`Error::InvalidSettings`], naming `path`, `from`, `to` or `count`): a machine
/// without rotors or motors, `from >= to` or a bound that is not finite, `count` outside
/// 2..=[`MAX_COUNT`], a path that is not a settable scenario parameter, and a path none of whose
/// values gives a valid scenario. A single invalid value is a gap ([`CurvePoint::status`]).
///
/// ```
/// let model = vibrosync::scenarios::builtin("paper-fig9")?.validate()?;
/// let c = vibrosync::sweep::curves::curves_vs(&model, "r_psi", 0.6, 1.2, 2)?;
/// let phase = |k: usize| c.values[k].stable.as_ref().unwrap().phases_deg[0];
/// // Cone motion (180 deg) at the paper's r_psi = 0.6, circle motion (0 deg) at 1.2.
/// assert!((phase(0) - 180.0).abs() < 1.0);
/// assert!(phase(1).min(360.0 - phase(1)) < 1.0);
/// # Ok::<(), vibrosync::Error>(())
/// ```
pub fn curves_vs(model: &Model, path: &str, from: f64, to: f64, count: usize) -> Result<Curves> {
    let mach = model.machine();
    if mach.rotors().is_empty() || mach.motors().is_empty() {
        return Err(Error::TheoryNotApplicable(format!(
            "curves need at least one rotor and one motor; the machine has {} rotor(s) and {} motor(s)",
            mach.rotors().len(),
            mach.motors().len()
        )));
    }
    let mut errors = Vec::new();
    if !from.is_finite() {
        errors.push(FieldError {
            path: "from".into(),
            value: from.to_string(),
            rule: "must be a finite number".into(),
        });
    }
    if !to.is_finite() {
        errors.push(FieldError {
            path: "to".into(),
            value: to.to_string(),
            rule: "must be a finite number".into(),
        });
    }
    if from.is_finite() && to.is_finite() && from >= to {
        errors.push(FieldError {
            path: "to".into(),
            value: to.to_string(),
            rule: format!("must be greater than from = {from}"),
        });
    }
    if !(2..=MAX_COUNT).contains(&count) {
        errors.push(FieldError {
            path: "count".into(),
            value: count.to_string(),
            rule: format!("must lie within [2, {MAX_COUNT}]"),
        });
    }
    if !errors.is_empty() {
        return Err(Error::InvalidSettings(errors));
    }
    let base = Value::try_from(model.spec()).map_err(|e| Error::Parse(e.to_string()))?;
    // The path must name a settable scenario number (checked once, like a sweep's axes).
    let mut probe = base.clone();
    if let Err(rule) = path::set_number(&mut probe, path, from) {
        return Err(settings("path", format!("\"{path}\""), rule));
    }
    if let Err(e) = deserialize(&probe) {
        if e.contains("unknown field") {
            return Err(settings(
                "path",
                format!("\"{path}\""),
                format!("is not a scenario parameter ({e})"),
            ));
        }
        if e.contains("invalid type") {
            return Err(settings(
                "path",
                format!("\"{path}\""),
                format!("must name a number of the scenario ({e})"),
            ));
        }
    }
    let values = super::description::range(from, to, count, false);
    let points: Vec<CurvePoint> = values
        .par_iter()
        .map(|&v| point_at(&base, path, v))
        .collect();
    if points.iter().all(|p| p.status.starts_with("invalid: ")) {
        return Err(settings(
            "path",
            format!("\"{path}\""),
            format!(
                "no value in [from, to] = [{from}, {to}] gives a valid scenario (at {from}: {})",
                points[0].status.trim_start_matches("invalid: ")
            ),
        ));
    }
    let mut names: Vec<String> = mach.points().iter().map(|p| p.name.clone()).collect();
    names.extend((0..mach.rotors().len()).map(|i| format!("rotor[{i}]")));
    Ok(Curves {
        scenario: model.name().to_string(),
        path: path.to_string(),
        unit: unit_of(model, path),
        rotors: mach.rotors().len(),
        motors_on: mach.motors().iter().map(|m| m.name.clone()).collect(),
        points: names,
        values: points,
    })
}

fn num(v: Option<f64>) -> String {
    super::point::fmt_f64(v.unwrap_or(f64::NAN))
}

impl Curves {
    /// The name of the value column: the path with its unit, spaces as dots
    /// (`rotor[1].mass_kg`, `body.inertia.rz_kg.m^2`, `r_psi`).
    pub fn value_column(&self) -> String {
        if self.unit.is_empty() {
            self.path.clone()
        } else {
            format!("{}_{}", self.path, self.unit.replace(' ', "."))
        }
    }

    /// The CSV header: the columns of [`Curves::to_csv`], units as suffixes (`_rpm`, `_deg`,
    /// `_per_s`, `_Nm`, `_m`).
    pub fn header(&self) -> Vec<String> {
        let mut h = vec![self.value_column(), "states".into(), "speed_rpm".into()];
        for k in 2..=self.rotors {
            h.push(format!("phi_1_minus_phi_{k}_deg"));
        }
        h.push("max_re_eigenvalue_per_s".into());
        h.push("least_unstable_re_eigenvalue_per_s".into());
        if self.rotors == 2 {
            h.extend(["T_C_Nm".into(), "T_D_Nm".into(), "zeta".into()]);
        }
        for i in 0..self.rotors {
            h.push(format!("rotor{i}_sync_torque_amplitude_Nm"));
            h.push(format!("rotor{i}_vibration_load_Nm"));
        }
        for p in &self.points {
            h.push(format!("{p}_semi_major_m"));
        }
        h.push("status".into());
        h
    }

    /// The table as CSV: one row per value, NaN where there is no stable state, the status
    /// quoted last.
    pub fn to_csv(&self) -> String {
        let mut s = self.header().join(",");
        s.push('\n');
        let n = self.rotors;
        for p in &self.values {
            let st = p.stable.as_ref();
            let mut row = vec![
                super::point::fmt_f64(p.value),
                p.states.to_string(),
                num(st.map(|s| s.speed_rpm)),
            ];
            for k in 0..n.saturating_sub(1) {
                row.push(num(st.and_then(|s| s.phases_deg.get(k).copied())));
            }
            row.push(num(st.map(|s| s.max_re_eigenvalue)));
            row.push(num(p.least_unstable_re_eigenvalue));
            if n == 2 {
                row.push(num(st.and_then(|s| s.T_C)));
                row.push(num(st.and_then(|s| s.T_D)));
                row.push(num(st.and_then(|s| s.zeta)));
            }
            for i in 0..n {
                row.push(num(st.and_then(|s| s.sync_torque_amplitude.get(i).copied())));
                row.push(num(st.and_then(|s| s.vibration_load.get(i).copied())));
            }
            for k in 0..self.points.len() {
                row.push(num(st.and_then(|s| s.semi_major_m.get(k).copied())));
            }
            row.push(format!("\"{}\"", p.status.replace('"', "'")));
            let _ = writeln!(s, "{}", row.join(","));
        }
        s
    }

    /// A column of the stable states over the values (NaN where there is none).
    pub fn series(&self, f: impl Fn(&CurveState) -> Option<f64>) -> Vec<f64> {
        self.values
            .iter()
            .map(|p| p.stable.as_ref().and_then(&f).unwrap_or(f64::NAN))
            .collect()
    }

    /// The parameter values.
    pub fn xs(&self) -> Vec<f64> {
        self.values.iter().map(|p| p.value).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig9() -> Model {
        crate::scenarios::builtin("paper-fig9")
            .unwrap()
            .validate()
            .unwrap()
    }

    fn rule(e: Error) -> Vec<FieldError> {
        match e {
            Error::InvalidSettings(v) => v,
            e => panic!("expected invalid settings, got {e}"),
        }
    }

    #[test]
    fn paper_switch_at_r_psi_one() {
        // Figs. 2 and 4 of the paper: below r_psi ~ 1 the stable state is the cone motion
        // (2alpha = 180 deg) with T_C < 0, above it the circle motion (0 deg) with T_C > 0.
        let c = curves_vs(&fig9(), "r_psi", 0.3, 1.5, 25).unwrap();
        assert_eq!(c.values.len(), 25);
        let mut switch_phase = None;
        let mut switch_tc = None;
        for w in c.values.windows(2) {
            let (a, b) = (w[0].stable.as_ref().unwrap(), w[1].stable.as_ref().unwrap());
            let near0 = |p: f64| p.min(360.0 - p) < 20.0;
            if !near0(a.phases_deg[0]) && near0(b.phases_deg[0]) {
                switch_phase = Some(w[1].value);
            }
            if a.T_C.unwrap() * b.T_C.unwrap() < 0.0 {
                switch_tc = Some(w[1].value);
            }
        }
        for p in &c.values {
            let s = p.stable.as_ref().unwrap();
            let ph = s.phases_deg[0];
            if p.value <= 0.85 {
                assert!((ph - 180.0).abs() < 20.0, "r_psi {}: {ph}", p.value);
                assert!(s.T_C.unwrap() < 0.0);
            }
            if p.value >= 1.15 {
                assert!(ph.min(360.0 - ph) < 20.0, "r_psi {}: {ph}", p.value);
                assert!(s.T_C.unwrap() > 0.0);
            }
            assert!(s.max_re_eigenvalue < 0.0);
        }
        let sp = switch_phase.expect("the phase switches");
        let st = switch_tc.expect("T_C changes sign");
        assert!((sp - 1.0).abs() <= 0.15, "phase switch at {sp}");
        assert!((st - 1.0).abs() <= 0.15, "T_C sign change at {st}");
        // The CSV has one row per value and the columns of the header.
        let csv = c.to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 26);
        assert!(lines[0].starts_with("r_psi,states,speed_rpm,phi_1_minus_phi_2_deg,"));
        assert!(lines[0].contains("T_C_Nm") && lines[0].ends_with(",status"));
        let cols = lines[0].split(',').count();
        assert!(lines[1..].iter().all(|l| l.split(',').count() == cols));
    }

    fn planar() -> Model {
        crate::scenarios::builtin("planar-corotating")
            .unwrap()
            .validate()
            .unwrap()
    }

    #[test]
    fn planar_spacing_switches_anti_phase_to_in_phase() {
        // Blekhman's planar problem: close exciters synchronize in anti-phase (the translations
        // win), far ones in phase (the rotation rz wins); T_C changes sign at the switch.
        let c = curves_vs(&planar(), "spacing", 0.5, 1.6, 23).unwrap();
        assert_eq!(c.value_column(), "spacing_m");
        assert_eq!(c.points, ["G", "end", "rotor[0]", "rotor[1]"]);
        let ph: Vec<f64> = c.series(|s| Some(s.phases_deg[0]));
        let tc: Vec<f64> = c.series(|s| s.T_C);
        assert!(
            (ph[0] - 180.0).abs() < 1.0 && tc[0] < 0.0,
            "{} {}",
            ph[0],
            tc[0]
        );
        assert!(ph[22].min(360.0 - ph[22]) < 1.0 && tc[22] > 0.0);
        let k = ph.iter().position(|p| p.min(360.0 - p) < 1.0).unwrap();
        let at = c.values[k].value;
        assert!((0.9..=1.2).contains(&at), "switch at spacing {at}");
        assert!(tc[k - 1] < 0.0 && tc[k] > 0.0);
        // Anti-phase: the forces cancel and G barely moves; in phase G circles.
        let g = c.series(|s| Some(s.semi_major_m[0]));
        assert!(g[22] > 10.0 * g[0], "G: {} vs {}", g[0], g[22]);
        // The margin shrinks towards the switch from both sides.
        let m = c.series(|s| Some(s.max_re_eigenvalue));
        assert!(m[0] < m[k - 1] && m[22] < m[k] && m.iter().all(|v| *v < 0.0));
    }

    #[test]
    fn one_exciter_moved_drifts_then_loses_synchronization() {
        // Moving only rotor[1] outwards makes the machine asymmetric: T_D grows, the stable
        // phase leaves 180 deg towards 360 (= 0) deg, and where |T_D| > |T_C| no synchronized
        // state is left (eq. 22): gaps with the theory's verdict.
        let c = curves_vs(&planar(), "rotor[1].position[0]", 0.3, 1.0, 15).unwrap();
        assert_eq!(c.value_column(), "rotor[1].position[0]_m");
        let ph = c.series(|s| Some(s.phases_deg[0]));
        assert!((ph[0] - 180.0).abs() < 5.0, "{}", ph[0]);
        let last = ph.iter().rposition(|p| p.is_finite()).unwrap();
        assert!(ph[last] > 200.0, "{}", ph[last]);
        assert!(ph[..=last].windows(2).all(|w| w[1] > w[0]));
        let end = &c.values[14];
        assert!(end.stable.is_none());
        assert!(
            end.status.starts_with("no stable state: "),
            "{}",
            end.status
        );
        assert!(c.to_csv().lines().last().unwrap().contains(",NaN,"));
    }

    #[test]
    fn invalid_values_are_gaps_and_all_invalid_is_refused() {
        let m = fig9();
        // rotor[1].mass <= 0 breaks a rule: those values are gaps with the error.
        let c = curves_vs(&m, "rotor[1].mass", -1.0, 2.0, 4).unwrap();
        assert!(
            c.values[0].status.starts_with("invalid: "),
            "{}",
            c.values[0].status
        );
        assert!(c.values[0].status.contains("rotor[1].mass"));
        assert!(c.values[0].stable.is_none());
        assert_eq!(c.values[3].status, "ok");
        assert_eq!(c.unit, "kg");
        assert_eq!(c.value_column(), "rotor[1].mass_kg");
        let e = rule(curves_vs(&m, "rotor[1].mass", -2.0, -1.0, 3).unwrap_err());
        assert_eq!(e[0].path, "path");
        assert!(
            e[0].rule.contains("no value in [from, to] = [-2, -1]"),
            "{}",
            e[0].rule
        );
        let e = rule(curves_vs(&m, "name", 0.0, 1.0, 3).unwrap_err());
        assert!(e[0].rule.starts_with("must name a number"), "{}", e[0].rule);
    }

    #[test]
    fn bad_settings_are_refused_with_the_rule() {
        let m = fig9();
        let e = rule(curves_vs(&m, "rotor[7].mass", 0.1, 1.0, 3).unwrap_err());
        assert_eq!(e[0].path, "path");
        assert!(e[0].rule.contains("out of range"), "{}", e[0].rule);
        let e = rule(curves_vs(&m, "body.stifness.x", 0.1, 1.0, 3).unwrap_err());
        assert!(
            e[0].rule.contains("is not a scenario parameter"),
            "{}",
            e[0].rule
        );
        let e = rule(curves_vs(&m, "r_psi", 1.0, 1.0, 3).unwrap_err());
        assert_eq!((e[0].path.as_str(), e[0].value.as_str()), ("to", "1"));
        let e = rule(curves_vs(&m, "r_psi", 0.1, 1.0, 1).unwrap_err());
        assert_eq!(e[0].path, "count");
        let e = rule(curves_vs(&m, "r_psi", 0.1, 1.0, 2001).unwrap_err());
        assert!(e[0].rule.contains("[2, 2000]"));
        let e = rule(curves_vs(&m, "r_psi", f64::NAN, 1.0, 3).unwrap_err());
        assert_eq!(e[0].path, "from");
    }
}
