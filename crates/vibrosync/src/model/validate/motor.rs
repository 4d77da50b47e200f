//! Validation of the `[[motor]]` sections: the name rules here, the kind's own rules (its
//! fields, its models) in the kind's file ([`crate::motor`]).

use super::Checker;
use crate::model::Motor;
use crate::motor::MotorParams;
use crate::spec::MotorSpec;

/// Every motor: the kind's parameters and model, and a name usable as an output column.
pub(super) fn motors(c: &mut Checker, specs: &[MotorSpec]) -> Vec<Motor> {
    let mut motors = Vec::new();
    for (i, m) in specs.iter().enumerate() {
        let p = |f: &str| format!("motor[{i}].{f}");
        let mut fields = crate::motor::Check::default();
        let params = crate::motor::params_from_spec(m, &p, &mut fields);
        c.errors.append(&mut fields.errors);
        if m.name.trim().is_empty() {
            c.err(p("name"), "\"\"", "must not be empty");
        } else if m.name.contains([',', '"', ' ']) {
            c.err(
                p("name"),
                format!("\"{}\"", m.name),
                "must not contain spaces, commas or quotes (it names output columns)",
            );
        } else if super::has_whitespace_or_control(&m.name) {
            c.err(
                p("name"),
                format!("{:?}", m.name),
                "must not contain whitespace or control characters (it names output columns)",
            );
        }
        if specs[..i].iter().any(|o| o.name == m.name) {
            c.err(
                p("name"),
                format!("\"{}\"", m.name),
                "must be unique among motors",
            );
        }
        circuit_in_range(c, &params, &p);
        let mut how = crate::motor::Check::default();
        let model = crate::motor::model_from_spec(m, &params, &p, &mut how);
        let (nameplate, supply) = crate::motor::nameplate_and_supply(m, &params, &p, &mut how);
        c.errors.append(&mut how.errors);
        for r in how.resolved.iter().chain(&fields.resolved) {
            c.note(&r.name, r.value, &r.unit, r.source, &r.note);
        }
        motors.push(Motor {
            name: m.name.clone(),
            model,
            params,
            nameplate,
            supply,
        });
    }
    motors
}

/// Resistances of any real motor, ohm: from a few milliohms (a megawatt machine) to a few
/// kilohms (a fractional-watt one), with a decade of margin on both sides.
pub const RESISTANCE_RANGE: (f64, f64) = (1e-4, 1e4);
/// Inductances of any real motor, H (same reasoning; an armature inductance may also be 0).
pub const INDUCTANCE_RANGE: (f64, f64) = (1e-6, 1e2);

/// The circuit values lie within any motor's range ([`RESISTANCE_RANGE`],
/// [`INDUCTANCE_RANGE`]); a value outside is a unit slip (1e9 ohm), and would set a time
/// scale far outside the machine's.
fn circuit_in_range(c: &mut Checker, params: &MotorParams, p: &dyn Fn(&str) -> String) {
    let mut check = |field: &str, v: f64, (lo, hi): (f64, f64), unit: &str| {
        if !v.is_finite() || v <= 0.0 {
            return; // refused, or for an armature inductance 0 allowed, by the kind's rules
        }
        if v < lo || v > hi {
            c.err(
                p(field),
                v,
                format!("must lie within [{lo:e}, {hi:e}] {unit}, the range of any real motor"),
            );
        }
    };
    match params {
        MotorParams::Induction(m) => {
            check("rs", m.rs, RESISTANCE_RANGE, "ohm");
            check("rr", m.rr, RESISTANCE_RANGE, "ohm");
            check("ls", m.ls, INDUCTANCE_RANGE, "H");
            check("lr", m.lr, INDUCTANCE_RANGE, "H");
            check("lm", m.lm, INDUCTANCE_RANGE, "H");
        }
        MotorParams::Dc(m) => {
            check(
                "armature_resistance",
                m.armature_resistance,
                RESISTANCE_RANGE,
                "ohm",
            );
            check(
                "armature_inductance",
                m.armature_inductance,
                INDUCTANCE_RANGE,
                "H",
            );
        }
    }
}
