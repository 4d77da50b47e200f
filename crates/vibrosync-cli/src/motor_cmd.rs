//! `vibrosync motor`: each motor of a scenario as the simulation uses it — its circuit (fitted
//! to its nameplate or given), its supply (start ramp, reversal), its rating, and the nameplate's
//! figures against the model's (docs/motors.md); optionally as JSON.

use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;
use vibrosync::model::Motor;
use vibrosync::motor::nameplate::NameplateReport;
use vibrosync::motor::supply::Start;
use vibrosync::motor::MotorParams;
use vibrosync::units::fmt_sig;

/// Motor parameters as printed: six significant digits (`--json` keeps every digit).
fn fmt_num(v: f64) -> String {
    fmt_sig(v, 6)
}

/// Runs the command: the report on stdout, the motors as JSON into `json` ([`motors_json`]).
pub fn run(scenario: &str, json: Option<&Path>) -> Result<()> {
    let (_spec, model) = crate::scenario_arg::load(scenario)?;
    print!("{}", report(model.machine().motors()));
    if let Some(path) = json {
        let v = serde_json::to_string_pretty(&motors_json(model.machine().motors()))?;
        crate::output::write_atomic(path, v.as_bytes())?;
    }
    Ok(())
}

/// The motors as `motor --json` writes them (docs/outputs.md), in the text's units: per motor
/// its name, model, circuit (`rs_ohm`, ..., `frequency_hz`), nameplate report (the given
/// figures, the rating, the fit and each figure against the model; absent without a
/// nameplate) and supply (start ramp, absent for a direct start; reversal). Speeds in r/min,
/// a nameplate figure that was not given is absent.
pub fn motors_json(motors: &[Motor]) -> serde_json::Value {
    use serde_json::{json, Value};
    /// Renames the keys of an object by (from, to, factor); drops `null`s (figures not given).
    fn rename(v: Value, keys: &[(&str, &str, f64)]) -> Value {
        let Value::Object(m) = v else { return v };
        let mut out = serde_json::Map::new();
        for (k, x) in m {
            if x.is_null() {
                continue;
            }
            match keys.iter().find(|(from, _, _)| *from == k) {
                Some((_, to, f)) => {
                    let x = match x.as_f64() {
                        Some(n) if *f != 1.0 => json!(n * f),
                        _ => x,
                    };
                    out.insert((*to).to_string(), x);
                }
                None => {
                    out.insert(k, x);
                }
            }
        }
        Value::Object(out)
    }
    let rpm = 60.0 / (2.0 * std::f64::consts::PI);
    motors
        .iter()
        .map(|m| {
            let mut o = json!({
                "name": m.name,
                "model": m.model,
                "circuit": vibrosync::theory::json::motor(&m.params),
            });
            if let Some(n) = &m.nameplate {
                let mut v = serde_json::to_value(n).unwrap_or(Value::Null);
                if let Some(g) = v.get_mut("nameplate") {
                    *g = rename(
                        g.take(),
                        &[
                            ("rated_power", "rated_power_w", 1.0),
                            ("voltage", "voltage_line_v", 1.0),
                            ("frequency", "frequency_hz", 1.0),
                            ("rated_speed", "rated_speed_rpm", rpm),
                            ("rated_current", "rated_current_a", 1.0),
                        ],
                    );
                }
                if let Some(r) = v.get_mut("rating") {
                    *r = rename(
                        r.take(),
                        &[
                            ("power", "power_w", 1.0),
                            ("torque", "torque_nm", 1.0),
                            ("current", "current_a", 1.0),
                            ("speed", "speed_rpm", rpm),
                            ("voltage", "voltage_line_v", 1.0),
                            ("frequency", "frequency_hz", 1.0),
                        ],
                    );
                }
                if let Some(Value::Object(n)) = v.get_mut("nameplate") {
                    n.retain(|_, x| !x.is_null());
                }
                o["nameplate"] = v;
            }
            let mut supply = json!({"reversed": m.supply.reversed});
            if let Some(start) = &m.supply.start {
                supply["start"] = rename(
                    serde_json::to_value(start).unwrap_or(Value::Null),
                    &[("duration", "duration_s", 1.0)],
                );
            }
            o["supply"] = supply;
            o
        })
        .collect()
}

/// The text report of all motors.
pub fn report(motors: &[Motor]) -> String {
    let mut t = String::new();
    for m in motors {
        motor(&mut t, m);
    }
    t
}

fn motor(t: &mut String, m: &Motor) {
    let how = match &m.nameplate {
        Some(n) if n.fitted => format!("circuit fitted to its nameplate ({})", n.method),
        Some(_) => "circuit given; the nameplate is its rating".to_string(),
        None => "circuit given, no nameplate".to_string(),
    };
    let _ = writeln!(t, "{}: {}, {}", m.name, m.params.kind_name(), how);
    match m.params {
        MotorParams::Induction(c) => {
            let _ = writeln!(
                t,
                "  circuit (per phase, equivalent star): R_s = {} ohm, R_r = {} ohm, L_s = {} H, L_r = {} H, L_m = {} H, n_p = {}",
                fmt_num(c.rs),
                fmt_num(c.rr),
                fmt_num(c.ls),
                fmt_num(c.lr),
                fmt_num(c.lm),
                c.pole_pairs
            );
            let _ = writeln!(
                t,
                "  supply: {} V per phase ({} V line), {} Hz; synchronous speed {} r/min",
                fmt_num(c.voltage_rms),
                fmt_num(c.voltage_rms * 3f64.sqrt()),
                fmt_num(c.omega_s / (2.0 * std::f64::consts::PI)),
                fmt_num(c.synchronous_speed() * 30.0 / std::f64::consts::PI)
            );
        }
        MotorParams::Dc(p) => {
            let _ = writeln!(
                t,
                "  armature: R = {} ohm, L = {} H, k = {} N m/A, U = {} V",
                fmt_num(p.armature_resistance),
                fmt_num(p.armature_inductance),
                fmt_num(p.torque_constant),
                fmt_num(p.voltage)
            );
        }
    }
    let f_rated = match m.params {
        MotorParams::Induction(c) => c.omega_s / (2.0 * std::f64::consts::PI),
        _ => f64::NAN,
    };
    let start = match m.supply.start {
        None => "direct on line".to_string(),
        Some(Start::VoverF {
            f0,
            boost,
            duration,
        }) => format!(
            "V/f ramp from {} Hz to {} Hz over {} s, boost {} (U / U_n at 0 Hz)",
            fmt_num(f0 * f_rated),
            fmt_num(f_rated),
            fmt_num(duration),
            fmt_num(boost)
        ),
        Some(Start::Soft { u0, duration }) => format!(
            "soft start, voltage from {} to 1 times the rated one over {} s",
            fmt_num(u0),
            fmt_num(duration)
        ),
    };
    let _ = writeln!(
        t,
        "  start: {start}{}",
        if m.supply.reversed {
            "; reversed (the rotor turns the other way)"
        } else {
            ""
        }
    );
    if let Some(n) = &m.nameplate {
        nameplate(t, n);
    }
}

fn nameplate(t: &mut String, n: &NameplateReport) {
    let r = &n.rating;
    let _ = writeln!(
        t,
        "  rating: {} W, {} N m, {} A, {} r/min ({} V line, {} Hz)",
        fmt_num(r.power),
        fmt_num(r.torque),
        fmt_num(r.current),
        fmt_num(r.speed_rpm()),
        fmt_num(r.voltage),
        fmt_num(r.frequency)
    );
    let _ = writeln!(
        t,
        "  {:<24} {:>14} {:>14} {:>10}",
        "figure", "given", "model", "error"
    );
    for f in &n.figures {
        let unit = if f.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", f.unit)
        };
        let given = f.given.map_or("-".to_string(), |g| format!("{g:.6}"));
        let error = f
            .relative_error
            .map_or("-".to_string(), |e| format!("{:+.3} %", 100.0 * e));
        let _ = writeln!(
            t,
            "  {:<24} {:>14} {:>14} {:>10}",
            format!("{}{unit}", f.name),
            given,
            format!("{:.6}", f.model),
            error
        );
    }
}
