//! Motor models behind one interface.
//!
//! Each motor kind lives in its own file and implements [`Kind`] (for its parameters: scenario
//! fields, validation, steady torque-speed curve for the theory) and [`Prepared`] (for its
//! constants folded for the right-hand side: state derivatives and torque, the implicit part
//! for `ark436`, outputs, switch-off, magnetic energy). The `kinds!` list at the end of this
//! file registers the kinds: it generates the enums [`MotorParams`] and [`PreparedMotor`] and
//! their dispatch (an `#[inline(always)]` `match`, no dynamic dispatch in the hot loop). The
//! rest of the library ([`crate::dynamics`], [`crate::simulate`], [`crate::theory`],
//! [`crate::model`]) uses only these two enums and never branches on the kind.
//!
//! Adding a kind: its file (an implementation of both traits), one line in `kinds!`, and, in
//! the scenario format ([`crate::spec`]), its fields in [`crate::spec::MotorSpec`] and in
//! [`crate::spec::MotorSpec::kind_fields`], its field list (`*_MOTOR_FIELDS`) and one entry
//! in [`crate::spec::MOTOR_KIND_FIELDS`] (the `[[motor]]` table is one flat table; a test keeps
//! the format's list of kinds and `kinds!` equal).
//!
//! Every kind has the two time-domain models of [`MotorModel`]: `Dynamic` integrates its
//! electrical states ([`Kind::STATES`]); `QuasiStatic` has none and uses the steady state of
//! the electrical equations at the instantaneous rotor speed ([`Kind::steady_state`]). The
//! two are one kind with two variants, not two kinds, because they share the parameters, the
//! scenario fields, the steady curve and the theory; only the number of states differs.

pub mod dc;
pub mod induction;
pub mod nameplate;
pub mod supply;

use crate::provenance::Source;
use crate::spec::MotorSpec;
use serde::Serialize;
use std::fmt::Debug;

pub use dc::DcParams;
pub use induction::InductionParams;

/// How a motor's electrical part is modelled in the time domain (every kind has both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotorModel {
    /// The electrical states of the kind ([`Kind::STATES`]) are integrated.
    Dynamic,
    /// No electrical states: the steady state of the electrical equations at the instantaneous
    /// rotor speed (for the induction motor the torque of eq. 18).
    QuasiStatic,
}

/// Instantaneous electrical quantities of a motor.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MotorOutput {
    /// Electromagnetic torque T_e on the rotor, in its driving sense, N m.
    pub torque: f64,
    /// Current: stator RMS current |i_s| / sqrt(2) of an induction motor, |i| of a DC motor, A.
    pub current_rms: f64,
    /// Electrical input power, W.
    pub power_in: f64,
    /// Copper (resistive) losses, W.
    pub copper_loss: f64,
}

/// One electrical state of a kind's dynamic model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateInfo {
    /// Name (for diagnostics).
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Nominal magnitude: the absolute floor of the integrators' error scale.
    pub scale: f64,
}

/// What a motor kind provides, implemented by its parameter type (the constants of one motor,
/// in SI).
pub trait Kind: Copy + PartialEq + Debug + Serialize {
    /// The kind in scenarios: `kind = "<NAME>"`.
    const NAME: &'static str;
    /// The kind in error messages, with its article: `is <ADJECTIVE> field` ("an induction-motor").
    const ADJECTIVE: &'static str;
    /// Its scenario fields (all required), in the order they are checked.
    const SPEC_FIELDS: &'static [&'static str];
    /// The electrical states of its dynamic model, in state order.
    const STATES: &'static [StateInfo];
    /// What [`Kind::no_load_speed`] is called in messages ("synchronous speed").
    const NO_LOAD_SPEED_NAME: &'static str;
    /// What the reported current of the kind is ("stator current (RMS)").
    const CURRENT_NAME: &'static str;
    /// Its key in the summary's derived values ("synchronous_speed": `motor[k].<key>_rpm`).
    const NO_LOAD_SPEED_KEY: &'static str;
    /// Constants folded for the right-hand side.
    type Prepared: Prepared;

    /// Reads and checks the kind's fields of a `[[motor]]` table; errors and the resolved
    /// values go into `check` (missing or invalid values come back as NaN: validation fails).
    fn from_spec(spec: &MotorSpec, path: &dyn Fn(&str) -> String, check: &mut Check) -> Self;
    /// The model when the scenario gives none: the model and a note on it.
    fn default_model(&self) -> (MotorModel, &'static str, &'static str) {
        (MotorModel::Dynamic, "dynamic", "")
    }
    /// Rules that tie the model to the parameters (errors into `check`).
    fn check_model(&self, _model: MotorModel, _path: &dyn Fn(&str) -> String, _check: &mut Check) {}
    /// The constants for the right-hand side: `states` is the offset of the electrical states
    /// (used only for `MotorModel::Dynamic`), `omega` the offset of the driven rotor's speed.
    fn prepare(&self, model: MotorModel, states: usize, omega: usize) -> Self::Prepared;
    /// The highest speed at which the motor drives (induction: synchronous speed omega_s / n_p;
    /// DC: U / k), rad/s.
    fn no_load_speed(&self) -> f64;
    /// Steady torque at constant mechanical speed `omega_m` (the theory's T_e0, eq. 17), N m.
    fn steady_torque(&self, omega_m: f64) -> f64;
    /// The stiffness k_e0 = -omega_m dT_e0/domega_m of eq. (17), N m.
    fn steady_torque_slope(&self, omega_m: f64) -> f64;
    /// Steady state at constant speed: torque, current and powers (the quasi-static model).
    fn steady_state(&self, omega_m: f64) -> MotorOutput;
}

/// A motor of some kind ready for the right-hand side. `y`, `dy`, `z` are whole state vectors;
/// each method touches only the motor's own states (and reads its rotor's speed).
pub trait Prepared: Debug + Clone {
    /// Offset of the driven rotor's speed in the state.
    fn omega(&self) -> usize;
    /// Writes the derivatives of the motor's states into `dy` and returns its torque; with
    /// `energy`, writes (electrical input, copper losses) into `power`, W.
    fn rhs(&self, on: bool, y: &[f64], dy: &mut [f64], energy: bool, power: &mut (f64, f64))
        -> f64;
    /// Torque, current and powers at state `y`.
    fn outputs(&self, on: bool, y: &[f64]) -> MotorOutput;
    /// Solves the implicit stage equation z - a f(z) = r of the motor's states in place (`z`
    /// holds r on entry; the rotor speed in `z` is read, not changed). The motor's state
    /// derivatives must be affine in its states for a given rotor speed: all of them form the
    /// implicit part of `ark436` ([`crate::dynamics::Dynamics::rhs_split`]).
    fn solve_implicit(&self, on: bool, a: f64, z: &mut [f64]);
    /// Applies the switch-off (supply disconnected) to the state; returns the magnetic energy
    /// it releases, J (booked as switching loss).
    fn switch_off(&self, y: &mut [f64]) -> f64;
    /// Magnetic energy stored in the motor, J.
    fn magnetic_energy(&self, y: &[f64]) -> f64;
    /// After an accepted step: may reset decayed states to exact zeros (see the kind); returns
    /// whether it changed `y`.
    fn after_step(&self, _on: bool, _y: &mut [f64]) -> bool {
        false
    }
    /// The motor on the supply `factors` = (U / U_n, f / f_n) of its rated supply (a start
    /// ramp, [`supply::Start`]): the same constants with the supply's voltage and frequency
    /// scaled. A kind without a supply frequency ignores the second factor (validation refuses
    /// a frequency ramp for it).
    fn at_supply(&self, factors: supply::SupplyFactors) -> Self;
}

pub use crate::field_check::Check;

/// The kind of a `[[motor]]` table when `kind` is not given.
pub const DEFAULT_KIND: &str = crate::spec::DEFAULT_MOTOR_KIND;

/// Checks the kind-specific part of a `[[motor]]` table: `kind`, the kind's own fields
/// ([`Kind::from_spec`]) and that no field of another kind is given. Errors and the fields'
/// resolved values go into `check`. An unknown kind gives an error and placeholder parameters
/// (validation fails).
pub(crate) fn params_from_spec(
    spec: &MotorSpec,
    path: &dyn Fn(&str) -> String,
    check: &mut Check,
) -> MotorParams {
    let kind = spec.kind.as_deref().unwrap_or(DEFAULT_KIND);
    let Some(own) = MotorParams::spec_fields(kind) else {
        let names: Vec<String> = MotorParams::KINDS
            .iter()
            .map(|k| format!("\"{}\"", k.0))
            .collect();
        check.err(
            path("kind"),
            format!("\"{kind}\""),
            format!("must be {}", names.join(" or ")),
        );
        return MotorParams::placeholder();
    };
    let params =
        MotorParams::from_spec(kind, spec, path, check).unwrap_or_else(MotorParams::placeholder);
    let of_kind = if spec.kind.is_some() {
        format!("kind = \"{kind}\"")
    } else {
        format!("kind = \"{kind}\" (the default)")
    };
    for (field, value) in spec.kind_fields() {
        let Some(value) = value else { continue };
        if own.contains(&field) {
            continue;
        }
        let owner = MotorParams::KINDS
            .iter()
            .find(|k| k.2.contains(&field))
            .map_or("another kind's", |k| k.1);
        check.err(
            path(field),
            value,
            format!("is {owner} field, not allowed for {of_kind}"),
        );
    }
    params
}

/// The nameplate report of a `[[motor]]` table ([`nameplate::report`]; an induction-motor
/// table only) and its supply (`[motor.start]`, `reversed`). Errors into `check`.
pub(crate) fn nameplate_and_supply(
    spec: &MotorSpec,
    params: &MotorParams,
    path: &dyn Fn(&str) -> String,
    check: &mut Check,
) -> (Option<nameplate::NameplateReport>, supply::Supply) {
    let report = match params {
        MotorParams::Induction(c) => nameplate::report(spec, c, path, check),
        _ => {
            if spec.nameplate.is_some() {
                check.err(
                    path("nameplate"),
                    "[motor.nameplate]",
                    format!(
                        "is an induction-motor table, not allowed for kind = \"{}\"",
                        params.kind_name()
                    ),
                );
            }
            None
        }
    };
    let rated_frequency = match params {
        MotorParams::Induction(c) => Some(c.omega_s / (2.0 * std::f64::consts::PI)),
        _ => None,
    };
    let start = spec
        .start
        .as_ref()
        .and_then(|s| supply::Start::from_spec(s, rated_frequency, path, check));
    let reversed = spec.reversed.unwrap_or(false);
    if spec.reversed.is_some() {
        check.note(
            &path("reversed"),
            f64::from(u8::from(reversed)),
            "",
            Source::Scenario,
            if reversed {
                "the supply reversed: the rotor turns the other way"
            } else {
                ""
            },
        );
    }
    (report, supply::Supply { start, reversed })
}

/// Resolves `model` of a `[[motor]]` table: `"dynamic"` or `"quasi-static"`, the kind's default
/// when absent ([`Kind::default_model`]) and the kind's rules ([`Kind::check_model`]). Errors
/// and the resolved values (`kind` when given, `model` when defaulted) go into `check`.
pub(crate) fn model_from_spec(
    spec: &MotorSpec,
    params: &MotorParams,
    path: &dyn Fn(&str) -> String,
    check: &mut Check,
) -> MotorModel {
    let model = match spec.model.as_deref() {
        None => None,
        Some("dynamic") => Some(MotorModel::Dynamic),
        Some("quasi-static") => Some(MotorModel::QuasiStatic),
        Some(other) => {
            check.err(
                path("model"),
                format!("\"{other}\""),
                "must be \"dynamic\" or \"quasi-static\"",
            );
            Some(MotorModel::Dynamic)
        }
    };
    if let Some(kind) = &spec.kind {
        check.note(&path("kind"), f64::NAN, "", Source::Scenario, kind);
    }
    let model = match model {
        Some(m) => m,
        None => {
            let (m, name, why) = params.default_model();
            check.note(
                &path("model"),
                f64::NAN,
                "",
                Source::Default,
                &format!("{name} — {why}"),
            );
            m
        }
    };
    params.check_model(model, path, check);
    model
}

/// Registers the motor kinds: `Variant(ParamsType)` per kind. Generates [`MotorParams`] (one
/// variant per kind, serialized as its parameter struct), [`PreparedMotor`] and their dispatch.
macro_rules! kinds {
    ($($(#[$doc:meta])* $variant:ident($params:ty)),+ $(,)?) => {
        /// The parameters of one motor, of any kind.
        #[derive(Debug, Clone, Copy, PartialEq, Serialize)]
        #[serde(untagged)]
        pub enum MotorParams {
            $($(#[$doc])* $variant($params),)+
        }

        /// The constants of one motor, of any kind, folded for the right-hand side.
        #[derive(Debug, Clone)]
        pub enum PreparedMotor {
            $($(#[$doc])* $variant(<$params as Kind>::Prepared),)+
        }

        impl MotorParams {
            /// (scenario name, adjective, scenario fields) of every registered kind.
            pub const KINDS: &'static [(&'static str, &'static str, &'static [&'static str])] = &[$((
                <$params as Kind>::NAME,
                <$params as Kind>::ADJECTIVE,
                <$params as Kind>::SPEC_FIELDS,
            ),)+];

            /// The scenario fields of the kind named `kind`, `None` for an unknown kind.
            pub fn spec_fields(kind: &str) -> Option<&'static [&'static str]> {
                Self::KINDS.iter().find(|k| k.0 == kind).map(|k| k.2)
            }

            /// [`Kind::from_spec`] of the kind named `kind`.
            fn from_spec(
                kind: &str,
                spec: &MotorSpec,
                path: &dyn Fn(&str) -> String,
                check: &mut Check,
            ) -> Option<MotorParams> {
                $(if kind == <$params as Kind>::NAME {
                    let p = <$params as Kind>::from_spec(spec, path, check);
                    return Some(MotorParams::$variant(p));
                })+
                None
            }

            /// The scenario name of the kind.
            pub fn kind_name(&self) -> &'static str {
                match self { $(MotorParams::$variant(_) => <$params as Kind>::NAME,)+ }
            }
            /// [`Kind::STATES`] of the model (none for the quasi-static model).
            pub fn states(&self, model: MotorModel) -> &'static [StateInfo] {
                match (model, self) {
                    (MotorModel::QuasiStatic, _) => &[],
                    $((MotorModel::Dynamic, MotorParams::$variant(_)) => {
                        <$params as Kind>::STATES
                    })+
                }
            }
            /// [`Kind::CURRENT_NAME`].
            pub fn current_name(&self) -> &'static str {
                match self {
                    $(MotorParams::$variant(_) => <$params as Kind>::CURRENT_NAME,)+
                }
            }
            /// [`Kind::NO_LOAD_SPEED_NAME`].
            pub fn no_load_speed_name(&self) -> &'static str {
                match self {
                    $(MotorParams::$variant(_) => <$params as Kind>::NO_LOAD_SPEED_NAME,)+
                }
            }
            /// [`Kind::NO_LOAD_SPEED_KEY`].
            pub fn no_load_speed_key(&self) -> &'static str {
                match self {
                    $(MotorParams::$variant(_) => <$params as Kind>::NO_LOAD_SPEED_KEY,)+
                }
            }
            /// [`Kind::default_model`].
            pub fn default_model(&self) -> (MotorModel, &'static str, &'static str) {
                match self { $(MotorParams::$variant(p) => p.default_model(),)+ }
            }
            /// [`Kind::check_model`].
            pub fn check_model(
                &self,
                model: MotorModel,
                path: &dyn Fn(&str) -> String,
                check: &mut Check,
            ) {
                match self { $(MotorParams::$variant(p) => p.check_model(model, path, check),)+ }
            }
            /// [`Kind::prepare`].
            pub fn prepare(&self, model: MotorModel, states: usize, omega: usize) -> PreparedMotor {
                match self {
                    $(MotorParams::$variant(p) => {
                        PreparedMotor::$variant(p.prepare(model, states, omega))
                    })+
                }
            }
            /// [`Kind::no_load_speed`], rad/s.
            pub fn no_load_speed(&self) -> f64 {
                match self { $(MotorParams::$variant(p) => p.no_load_speed(),)+ }
            }
            /// [`Kind::steady_torque`], N m.
            pub fn steady_torque(&self, omega_m: f64) -> f64 {
                match self { $(MotorParams::$variant(p) => p.steady_torque(omega_m),)+ }
            }
            /// [`Kind::steady_torque_slope`], N m.
            pub fn steady_torque_slope(&self, omega_m: f64) -> f64 {
                match self { $(MotorParams::$variant(p) => p.steady_torque_slope(omega_m),)+ }
            }
            /// [`Kind::steady_state`].
            pub fn steady_state(&self, omega_m: f64) -> MotorOutput {
                match self { $(MotorParams::$variant(p) => p.steady_state(omega_m),)+ }
            }
        }

        impl PreparedMotor {
            /// [`Prepared::omega`].
            #[inline(always)]
            pub fn omega(&self) -> usize {
                match self { $(PreparedMotor::$variant(m) => m.omega(),)+ }
            }
            /// [`Prepared::rhs`].
            #[inline(always)]
            pub fn rhs(
                &self,
                on: bool,
                y: &[f64],
                dy: &mut [f64],
                energy: bool,
                power: &mut (f64, f64),
            ) -> f64 {
                match self { $(PreparedMotor::$variant(m) => m.rhs(on, y, dy, energy, power),)+ }
            }
            /// [`Prepared::outputs`].
            pub fn outputs(&self, on: bool, y: &[f64]) -> MotorOutput {
                match self { $(PreparedMotor::$variant(m) => m.outputs(on, y),)+ }
            }
            /// [`Prepared::solve_implicit`].
            #[inline]
            pub fn solve_implicit(&self, on: bool, a: f64, z: &mut [f64]) {
                match self { $(PreparedMotor::$variant(m) => m.solve_implicit(on, a, z),)+ }
            }
            /// [`Prepared::switch_off`], J.
            pub fn switch_off(&self, y: &mut [f64]) -> f64 {
                match self { $(PreparedMotor::$variant(m) => m.switch_off(y),)+ }
            }
            /// [`Prepared::magnetic_energy`], J.
            pub fn magnetic_energy(&self, y: &[f64]) -> f64 {
                match self { $(PreparedMotor::$variant(m) => m.magnetic_energy(y),)+ }
            }
            /// [`Prepared::after_step`].
            #[inline]
            pub fn after_step(&self, on: bool, y: &mut [f64]) -> bool {
                match self { $(PreparedMotor::$variant(m) => m.after_step(on, y),)+ }
            }
            /// [`Prepared::at_supply`].
            #[inline]
            pub fn at_supply(&self, factors: supply::SupplyFactors) -> PreparedMotor {
                match self {
                    $(PreparedMotor::$variant(m) => PreparedMotor::$variant(m.at_supply(factors)),)+
                }
            }
        }
    };
}

kinds! {
    /// Three-phase induction motor (dq model; quasi-static: eq. 18).
    Induction(InductionParams),
    /// DC motor with constant excitation (separately excited or permanent magnet).
    Dc(DcParams),
}

impl MotorParams {
    /// Parameters that stand in for a motor whose kind is unknown (validation fails).
    fn placeholder() -> MotorParams {
        MotorParams::Induction(InductionParams {
            rs: f64::NAN,
            rr: f64::NAN,
            ls: f64::NAN,
            lr: f64::NAN,
            lm: f64::NAN,
            pole_pairs: f64::NAN,
            voltage_rms: f64::NAN,
            omega_s: f64::NAN,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_registered_kinds_are_the_kinds_of_the_scenario_format() {
        let registered: Vec<(&str, &[&str])> =
            MotorParams::KINDS.iter().map(|k| (k.0, k.2)).collect();
        assert_eq!(registered, crate::spec::MOTOR_KIND_FIELDS);
        assert!(MotorParams::spec_fields(DEFAULT_KIND).is_some());
        // No field belongs to two kinds.
        let mut all: Vec<&str> = registered
            .iter()
            .flat_map(|k| k.1.iter().copied())
            .collect();
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n);
    }
}
