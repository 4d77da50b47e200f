//! Validation of the `[[motor]]` sections: the name rules here, the kind's own rules (its
//! fields, its models) in the kind's file ([`crate::motor`]).

use super::Checker;
use crate::model::Motor;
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
