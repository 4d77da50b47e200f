//! Validation of the `[[motor]]` sections.

use super::Checker;
use crate::induction_motor::{MotorModel, MotorParams};
use crate::model::{Motor, Source};
use crate::spec::MotorSpec;
/// Every motor: electrical parameters, name, model.
pub(super) fn motors(c: &mut Checker, specs: &[MotorSpec]) -> Vec<Motor> {
    let mut motors = Vec::new();
    for (i, m) in specs.iter().enumerate() {
        let p = |f: &str| format!("motor[{i}].{f}");
        for (f, v) in [
            ("rs", m.rs),
            ("rr", m.rr),
            ("ls", m.ls),
            ("lr", m.lr),
            ("lm", m.lm),
            ("frequency", m.frequency),
        ] {
            c.positive(&p(f), v);
        }
        c.non_negative(&p("voltage_rms"), m.voltage_rms);
        // Only when ls, lr and lm are themselves valid (else their own error says it).
        if m.lm.is_finite()
            && m.ls.is_finite()
            && m.lr.is_finite()
            && m.ls > 0.0
            && m.lr > 0.0
            && m.lm >= m.ls.min(m.lr)
            && m.lm > 0.0
        {
            c.err(
                p("lm"),
                m.lm,
                format!("must be < min(ls, lr) = {}", m.ls.min(m.lr)),
            );
        }
        if m.pole_pairs == 0 {
            c.err(p("pole_pairs"), 0, "must be >= 1");
        }
        if m.name.trim().is_empty() {
            c.err(p("name"), "\"\"", "must not be empty");
        } else if m.name.contains([',', '"', ' ']) {
            c.err(
                p("name"),
                format!("\"{}\"", m.name),
                "must not contain spaces, commas or quotes (it names output columns)",
            );
        }
        if specs[..i].iter().any(|o| o.name == m.name) {
            c.err(
                p("name"),
                format!("\"{}\"", m.name),
                "must be unique among motors",
            );
        }
        let model = match m.model.as_deref() {
            None | Some("dynamic") => MotorModel::Dynamic,
            Some("quasi-static") => MotorModel::QuasiStatic,
            Some(other) => {
                c.err(
                    p("model"),
                    format!("\"{other}\""),
                    "must be \"dynamic\" or \"quasi-static\"",
                );
                MotorModel::Dynamic
            }
        };
        if m.model.is_none() {
            c.note(
                &p("model"),
                0.0,
                "dynamic",
                Source::Default,
                "dq model with flux states",
            );
        }
        for (f, v, unit) in [
            ("rs", m.rs, "ohm"),
            ("rr", m.rr, "ohm"),
            ("ls", m.ls, "H"),
            ("lr", m.lr, "H"),
            ("lm", m.lm, "H"),
            ("pole_pairs", m.pole_pairs as f64, ""),
            ("voltage_rms", m.voltage_rms, "V"),
            ("frequency", m.frequency, "Hz"),
        ] {
            c.note(&p(f), v, unit, Source::Scenario, "");
        }
        motors.push(Motor {
            name: m.name.clone(),
            model,
            params: MotorParams {
                rs: m.rs,
                rr: m.rr,
                ls: m.ls,
                lr: m.lr,
                lm: m.lm,
                pole_pairs: m.pole_pairs as f64,
                voltage_rms: m.voltage_rms,
                omega_s: 2.0 * std::f64::consts::PI * m.frequency,
            },
        });
    }
    motors
}
