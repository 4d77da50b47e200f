//! Validation of the `schedule`: switching events.

use super::rotor::motor_index;
use super::Checker;
use crate::model::{Rotor, SwitchEvent};
use crate::spec::Spec;
/// Every event (time within the run, action, motor), no contradictory events at one instant,
/// and something must turn.
pub(super) fn schedule(c: &mut Checker, spec: &Spec, rotors: &[Rotor]) -> Vec<SwitchEvent> {
    let motor_index = |name: &str| motor_index(spec, name);
    let mut schedule = Vec::new();
    for (i, e) in spec.schedule.iter().enumerate() {
        let p = |f: &str| format!("schedule[{i}].{f}");
        if c.finite(&p("t"), e.t) && (e.t < 0.0 || e.t > spec.duration) {
            c.err(
                p("t"),
                e.t,
                format!("must lie within [0, duration = {}]", spec.duration),
            );
        }
        let on = match e.action.as_str() {
            "on" => true,
            "off" => false,
            other => {
                c.err(
                    p("action"),
                    format!("\"{other}\""),
                    "must be \"on\" or \"off\"",
                );
                false
            }
        };
        match motor_index(&e.motor) {
            Some(k) => schedule.push(SwitchEvent {
                t: e.t,
                motor: k,
                on,
            }),
            None => c.err(
                p("motor"),
                format!("\"{}\"", e.motor),
                "must name a [[motor]] of the scenario",
            ),
        }
    }
    for (j, e) in spec.schedule.iter().enumerate() {
        let clash = spec.schedule[..j]
            .iter()
            .position(|o| o.motor == e.motor && o.t == e.t && o.action != e.action);
        if let Some(i) = clash {
            c.err(
                format!("schedule[{j}].t"),
                e.t,
                format!(
                    "must differ from schedule[{i}].t, which switches motor \"{}\" {} at \
                     the same instant (the order would be ambiguous)",
                    e.motor, spec.schedule[i].action
                ),
            );
        }
    }
    schedule.sort_by(|a, b| a.t.total_cmp(&b.t));
    if c.errors.is_empty()
        && !schedule.iter().any(|e| e.on)
        && !rotors.iter().any(|r| r.initial_speed != 0.0)
    {
        c.err(
            "schedule",
            "no \"on\" event",
            "at least one motor must be switched on, or a rotor given an initial_speed",
        );
    }
    schedule
}
