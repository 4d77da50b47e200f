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
use vibrosync::units::fmt_num;

/// Runs the command: the report on stdout, the motors as JSON into `json` (the model's
/// [`Motor`]s: name, model, params, nameplate report, supply).
pub fn run(scenario: &str, json: Option<&Path>) -> Result<()> {
    let (_spec, model) = crate::scenario_arg::load(scenario)?;
    print!("{}", report(model.machine().motors()));
    if let Some(path) = json {
        let v = serde_json::to_string_pretty(model.machine().motors())?;
        crate::output::write_atomic(path, v.as_bytes())?;
    }
    Ok(())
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
