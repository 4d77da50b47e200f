//! Supply schedules: how the supply of a motor starts after each switch-on (`[motor.start]`),
//! and its reversal (`reversed`). docs/motors.md §4.
//!
//! A start is a ramp of the supply's voltage and frequency over `T` seconds after the motor is
//! switched on (off -> on), as factors of the rated supply (the motor's `voltage_rms` and
//! `frequency`, or the DC motor's `voltage`):
//!
//! ```text
//! V/f inverter start:  f(tau) = f_0 + (f_n - f_0) tau / T,   U(tau) = U_n [b + (1 - b) f(tau) / f_n]
//! soft start:          f(tau) = f_n,                          U(tau) = U_n [u_0 + (1 - u_0) tau / T]
//! ```
//!
//! for 0 <= tau < T (tau: time since the switch-on), the rated supply from tau = T on. In the
//! dq model the reference frame turns with the supply's instantaneous angular frequency
//! omega_s(t) = 2 pi f(t) and the voltage vector stays on its d axis, so the flux equations of
//! [`crate::motor::induction::InductionPrepared::dq`] hold with omega_s(t) and u_sd(t) =
//! sqrt(2) U(t); the quasi-static model uses eq. (18) with that supply.
//!
//! Reversal swaps two phases of the supply (or the armature polarity): the field turns the other
//! way and the motor drives its rotor in the opposite geometric sense. The rotor's own angle
//! phi stays positive in its motor's driving sense (the format's convention), so reversing the
//! motor is the same machine as the rotor's `direction` negated: validation gives the rotor the
//! geometric sense `-direction` (docs/scenario-format.md).

use super::Check;
use crate::spec::StartSpec;
use serde::Serialize;

/// How the supply rises after a switch-on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "type")]
pub enum Start {
    /// V/f inverter start: the frequency ramps from `f0` (a fraction of the rated frequency) to
    /// the rated one, the voltage is proportional to the frequency plus `boost` (fraction of
    /// the rated voltage at zero frequency).
    #[serde(rename = "v/f")]
    VoverF {
        /// f_0 / f_n.
        f0: f64,
        /// b: U / U_n at zero frequency.
        boost: f64,
        /// T, s.
        duration: f64,
    },
    /// Soft start: the voltage ramps from `u0` (fraction of the rated voltage) to the rated one
    /// at the rated frequency.
    #[serde(rename = "soft")]
    Soft {
        /// u_0 = U(0) / U_n.
        u0: f64,
        /// T, s.
        duration: f64,
    },
}

/// The supply at one instant as factors of the rated supply: (voltage, frequency).
pub type SupplyFactors = (f64, f64);

impl Start {
    /// Length of the ramp T, s.
    pub fn duration(&self) -> f64 {
        match *self {
            Start::VoverF { duration, .. } | Start::Soft { duration, .. } => duration,
        }
    }

    /// The supply `tau` seconds after the switch-on as (U / U_n, f / f_n) (module docs);
    /// `None` from tau = T on: the rated supply itself, so that the motor is then evaluated
    /// exactly as one without a start.
    #[inline]
    pub fn factors(&self, tau: f64) -> Option<SupplyFactors> {
        if tau >= self.duration() || tau.is_nan() {
            return None;
        }
        let x = (tau / self.duration()).max(0.0);
        Some(match *self {
            Start::VoverF { f0, boost, .. } => {
                let f = f0 + (1.0 - f0) * x;
                (boost + (1.0 - boost) * f, f)
            }
            Start::Soft { u0, .. } => (u0 + (1.0 - u0) * x, 1.0),
        })
    }

    /// Reads `[motor.start]`: `type` "v/f" (only where `frequency_ok`: a motor with a supply
    /// frequency) or "soft"; duration > 0; initial_frequency in [0, rated frequency); boost
    /// and initial_voltage in [0, 1]. Errors into `check`.
    pub fn from_spec(
        spec: &StartSpec,
        rated_frequency: Option<f64>,
        path: &dyn Fn(&str) -> String,
        check: &mut Check,
    ) -> Option<Start> {
        let p = |f: &str| path(&format!("start.{f}"));
        let n = check.errors.len();
        if check.finite(&p("duration"), spec.duration) && spec.duration <= 0.0 {
            check.err(
                p("duration"),
                spec.duration,
                "must be > 0 (leave [motor.start] out for a direct-on-line start)",
            );
        }
        let fraction = |check: &mut Check, f: &str, v: f64| {
            if check.finite(&p(f), v) && !(0.0..=1.0).contains(&v) {
                check.err(
                    p(f),
                    v,
                    "must lie within [0, 1] (a fraction of the rated voltage)",
                );
            }
        };
        let start = match spec.kind.as_str() {
            "v/f" => {
                if spec.initial_voltage.is_some() {
                    check.err(
                        p("initial_voltage"),
                        spec.initial_voltage.unwrap_or_default(),
                        "is a field of type = \"soft\"; a V/f start sets the voltage by `boost`",
                    );
                }
                let Some(fr) = rated_frequency else {
                    check.err(
                        p("type"),
                        "\"v/f\"",
                        "needs a motor with a supply frequency (an induction motor)",
                    );
                    return None;
                };
                let f0 = spec.initial_frequency.unwrap_or(0.0);
                if check.finite(&p("initial_frequency"), f0) && !(f0 >= 0.0 && f0 < fr) {
                    check.err(
                        p("initial_frequency"),
                        f0,
                        format!("must lie within [0, frequency = {fr} Hz)"),
                    );
                }
                let boost = spec.boost.unwrap_or(0.0);
                fraction(check, "boost", boost);
                Start::VoverF {
                    f0: f0 / fr,
                    boost,
                    duration: spec.duration,
                }
            }
            "soft" => {
                for (f, v) in [
                    ("initial_frequency", spec.initial_frequency),
                    ("boost", spec.boost),
                ] {
                    if let Some(v) = v {
                        check.err(p(f), v, "is a field of type = \"v/f\"");
                    }
                }
                let Some(u0) = spec.initial_voltage else {
                    check.err(
                        p("initial_voltage"),
                        "missing",
                        "is required for type = \"soft\"",
                    );
                    return None;
                };
                fraction(check, "initial_voltage", u0);
                Start::Soft {
                    u0,
                    duration: spec.duration,
                }
            }
            other => {
                check.err(
                    p("type"),
                    format!("\"{other}\""),
                    "must be \"v/f\" or \"soft\"",
                );
                return None;
            }
        };
        (check.errors.len() == n).then_some(start)
    }
}

/// The supply of one motor beyond its rated values: its start and whether it is reversed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Supply {
    /// How the supply rises after each switch-on (`None`: direct on line).
    pub start: Option<Start>,
    /// Two phases swapped (armature polarity reversed): the rotor turns the other way.
    pub reversed: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vf_ramp_keeps_voltage_over_frequency_and_ends_at_the_rated_supply() {
        let s = Start::VoverF {
            f0: 0.1,
            boost: 0.05,
            duration: 2.0,
        };
        let (u, f) = s.factors(0.0).unwrap();
        assert_eq!(f, 0.1);
        assert!((u - (0.05 + 0.95 * 0.1)).abs() < 1e-15);
        let (u, f) = s.factors(1.0).unwrap();
        assert!((f - 0.55).abs() < 1e-15 && (u - (0.05 + 0.95 * 0.55)).abs() < 1e-15);
        assert!(s.factors(1.999_999).unwrap().1 < 1.0);
        assert_eq!(s.factors(2.0), None);
        assert_eq!(s.factors(10.0), None);
    }

    #[test]
    fn a_soft_start_ramps_the_voltage_at_the_rated_frequency() {
        let s = Start::Soft {
            u0: 0.4,
            duration: 4.0,
        };
        assert_eq!(s.factors(0.0), Some((0.4, 1.0)));
        assert_eq!(s.factors(2.0), Some((0.7, 1.0)));
        assert_eq!(s.factors(4.0), None);
    }
}
