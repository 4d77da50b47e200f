//! The scenario format: plain serde types that mirror the TOML file, without logic.
//!
//! All quantities are SI. Every field is documented in `docs/scenario-format.md`. A [`Spec`]
//! becomes a [`crate::model::Model`] through [`Spec::validate`] (in `model/validate/`), which
//! checks every physical rule and resolves defaults and convenience inputs.

use serde::{Deserialize, Serialize};

/// A whole scenario, as written in the TOML file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Short name of the scenario (used in output).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text describing the machine and where its numbers come from.
    #[serde(default)]
    pub description: Option<String>,
    /// Simulated time, s.
    pub duration: f64,
    /// Output sample rate, Hz (default 1000).
    #[serde(default)]
    pub sample_rate: Option<f64>,
    /// Gravitational acceleration along -y, m/s^2 (default: off).
    #[serde(default)]
    pub gravity: Option<f64>,
    /// The elastically supported rigid body.
    pub body: BodySpec,
    /// The eccentric rotors.
    #[serde(default, rename = "rotor")]
    pub rotors: Vec<RotorSpec>,
    /// The motors.
    #[serde(default, rename = "motor")]
    pub motors: Vec<MotorSpec>,
    /// Switching events: motor on/off at a time.
    #[serde(default)]
    pub schedule: Vec<SwitchSpec>,
    /// Springs and dampers at body points (corner springs), assembled into coupled stiffness
    /// and damping matrices besides the per-DOF values of `[body]`.
    #[serde(default, rename = "support")]
    pub supports: Vec<SupportSpec>,
    /// Named body points whose motion is reported.
    #[serde(default, rename = "point")]
    pub points: Vec<PointSpec>,
    /// Integrator settings.
    #[serde(default)]
    pub solver: Option<SolverSpec>,
    /// Steady-window analysis settings.
    #[serde(default)]
    pub analysis: Option<AnalysisSpec>,
    /// The work budget of a run and the opt-ins for machines outside the usual range
    /// (docs/limits.md).
    #[serde(default)]
    pub limits: Option<LimitsSpec>,
}

/// The `[limits]` table: the budget a run must fit before it starts, and opt-ins.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Run even when the estimated work exceeds the budget (as `--allow-long`); the step
    /// budget `solver.max_steps` still applies.
    #[serde(default)]
    pub allow_long: Option<bool>,
    /// Budget of the estimated computing time of one run, s (default 300).
    #[serde(default)]
    pub max_seconds: Option<f64>,
    /// Budget of the estimated memory of one run's samples, MB (default 4096).
    #[serde(default)]
    pub max_memory_mb: Option<f64>,
    /// Accept a gravity beyond 2 x 9.81 m/s^2 (another planet, a centrifuge test).
    #[serde(default)]
    pub any_gravity: Option<bool>,
}

/// Values per body degree of freedom (x, y, z: translations; psi, theta, rz: rotations about
/// the body's x, y and z axes).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PerDof {
    /// Value for x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    /// Value for y.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    /// Value for z (translation along the shaft direction).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<f64>,
    /// Value for psi (rotation about the body x axis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi: Option<f64>,
    /// Value for theta (rotation about the body y axis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
    /// Value for rz (rotation about the body z axis, the shaft direction).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rz: Option<f64>,
}

/// The body's inertia tensor about G: moments and (optional) off-diagonal entries.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InertiaSpec {
    /// J_psi: moment of inertia about the body x axis, kg m^2, eccentric masses included.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi: Option<f64>,
    /// J_theta: moment of inertia about the body y axis, kg m^2, eccentric masses included.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
    /// J_rz: moment of inertia about the body z axis, kg m^2, eccentric masses included and the
    /// rotors' own J_0 = j_0 + m r^2 (they turn with the body).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rz: Option<f64>,
    /// Tensor entry J_xy = -sum m x y (psi-theta), kg m^2 (default: the eccentric masses' share
    /// -sum m_i x_i y_i at their centres, the rest of the body symmetric).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xy: Option<f64>,
    /// Tensor entry J_xz = -sum m x z (psi-rz), kg m^2 (default: the eccentric masses' share).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xz: Option<f64>,
    /// Tensor entry J_yz = -sum m y z (theta-rz), kg m^2 (default: the eccentric masses' share).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yz: Option<f64>,
}

/// A support element: a spring and damper between a body point and the ground, with its
/// stiffness along the body's x, y and z axes (and optionally rotational stiffness about them).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SupportSpec {
    /// Optional name (for messages and the summary).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Attachment point in the body frame [x, y, z], m.
    pub position: [f64; 3],
    /// Stiffness along the body's x, y, z axes, N/m.
    pub stiffness: [f64; 3],
    /// Damping along x, y, z, N s/m (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<[f64; 3]>,
    /// Rotational stiffness about x, y, z, N m/rad (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotational_stiffness: Option<[f64; 3]>,
    /// Rotational damping about x, y, z, N m s/rad (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotational_damping: Option<[f64; 3]>,
}

/// The rigid body on its springs.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// M: total mass of the vibrating machine, eccentric masses included, kg.
    pub mass: f64,
    /// Moments of inertia (needed for the active tilt degrees of freedom).
    #[serde(default)]
    pub inertia: InertiaSpec,
    /// Active degrees of freedom (default `["x", "y", "psi", "theta"]`).
    #[serde(default)]
    pub dofs: Option<Vec<String>>,
    /// Support stiffness per degree of freedom: N/m for x, y, z; N m/rad for psi, theta, rz.
    /// Required for every active DOF when there is no `[[support]]`; optional (default 0)
    /// beside supports.
    #[serde(default)]
    pub stiffness: PerDof,
    /// Support damping coefficients: N s/m for x, y, z; N m s/rad for psi, theta, rz.
    #[serde(default)]
    pub damping: Option<PerDof>,
    /// Support damping as damping ratios (dimensionless); exclusive with `damping` per DOF.
    #[serde(default)]
    pub damping_ratio: Option<PerDof>,
}

/// One eccentric rotor (vibration exciter).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RotorSpec {
    /// m_i: eccentric mass, kg.
    pub mass: f64,
    /// r: eccentric radius, m.
    pub radius: f64,
    /// Rotor centre in the body frame [x, y, z], m (default [0, 0, 0]).
    #[serde(default)]
    pub position: Option<[f64; 3]>,
    /// Convenience: axial position z as a multiple of l_psi = sqrt(J_psi / M) (signed);
    /// exclusive with a nonzero `position[2]`.
    #[serde(default)]
    pub axial_r_psi: Option<f64>,
    /// Direction of rotation about the body z axis: +1 or -1 (default +1).
    #[serde(default)]
    pub direction: Option<i32>,
    /// j_0i: inertia of the motor rotor and shaft, kg m^2 (the eccentric mass m r^2 is added).
    pub inertia: f64,
    /// f_i: viscous shaft damping, N m s/rad (default 0).
    #[serde(default)]
    pub shaft_damping: Option<f64>,
    /// Constant (Coulomb) friction torque opposing the rotation — bearings, seals, fan —, N m
    /// (default 0). Smoothed as T_f tanh(omega / 0.5 rad/s) so that it vanishes at rest.
    #[serde(default)]
    pub friction_torque: Option<f64>,
    /// Name of the motor that drives this rotor.
    pub motor: String,
    /// Initial rotor angle phi_i(0), rad (default 0).
    #[serde(default)]
    pub initial_angle: Option<f64>,
    /// Initial rotor speed, rad/s (default 0).
    #[serde(default)]
    pub initial_speed: Option<f64>,
}

/// One motor: `kind = "induction"` (the default; a three-phase induction motor) or `"dc"` (a
/// DC motor with constant excitation). Each kind has its own fields (`crate::motor`); the
/// fields of the other kind must not be given. A table that lacks a field of its kind is
/// refused when it is parsed (`missing field`), like any other required field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct MotorSpec {
    /// Name referred to by rotors and the schedule.
    pub name: String,
    /// `induction` (default) or `dc`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// `dynamic` (electrical states integrated; the default, except for a DC motor with
    /// `armature_inductance = 0`, which has no current state and defaults to `quasi-static`) or
    /// `quasi-static` (steady electrical state at the instantaneous speed: eq. 18 for the
    /// induction motor).
    #[serde(default)]
    pub model: Option<String>,
    /// Induction: R_s, stator resistance, ohm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rs: Option<f64>,
    /// Induction: R_r, rotor resistance referred to the stator, ohm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rr: Option<f64>,
    /// Induction: L_s, stator inductance, H.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ls: Option<f64>,
    /// Induction: L_r, rotor inductance, H.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr: Option<f64>,
    /// Induction: L_m, mutual inductance, H.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lm: Option<f64>,
    /// Induction: n_p, number of pole pairs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pole_pairs: Option<u32>,
    /// Induction: U, RMS phase voltage of the supply, V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voltage_rms: Option<f64>,
    /// Induction: supply frequency, Hz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f64>,
    /// DC: R, armature resistance, ohm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub armature_resistance: Option<f64>,
    /// DC: L, armature inductance, H (0: no current state, quasi-static).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub armature_inductance: Option<f64>,
    /// DC: k, torque constant = back-emf constant, N m/A = V s/rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_constant: Option<f64>,
    /// DC: U, supply voltage, V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voltage: Option<f64>,
    /// Induction: nameplate or catalogue data (`[motor.nameplate]`): without `rs`, `rr`, `ls`,
    /// `lr`, `lm`, `pole_pairs` the equivalent circuit is fitted from it (docs/motors.md); with
    /// them the circuit is used and the nameplate is the motor's rating.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nameplate: Option<NameplateSpec>,
    /// How the supply starts after each switch-on (`[motor.start]`): a V/f inverter ramp or a
    /// soft start (voltage ramp); absent: direct on line, the full supply at once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StartSpec>,
    /// The supply reversed (two phases swapped, or the armature polarity): the motor drives its
    /// rotor the other way, i.e. the rotor's geometric sense is `-direction` (default false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversed: Option<bool>,
}

/// Nameplate or catalogue data of an induction motor (`[motor.nameplate]`), docs/motors.md.
/// Voltages are line-to-line RMS; the model uses the equivalent star circuit whatever the
/// winding connection (phase voltage = line voltage / sqrt(3), phase current = line current).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NameplateSpec {
    /// Rated mechanical output at the shaft, W.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_power: Option<f64>,
    /// Rated line-to-line RMS voltage, V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voltage: Option<f64>,
    /// Rated frequency, Hz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f64>,
    /// Rated speed, r/min (or `rated_slip`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_speed_rpm: Option<f64>,
    /// Rated slip (n_s - n) / n_s (or `rated_speed_rpm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_slip: Option<f64>,
    /// Rated line current (RMS), A.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_current: Option<f64>,
    /// Rated power factor cos phi.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub power_factor: Option<f64>,
    /// Rated efficiency (shaft output / electrical input), as a fraction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub efficiency: Option<f64>,
    /// Pole pairs (default: from the rated speed, the largest n_p with 60 f / n_p above it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pole_pairs: Option<u32>,
    /// Starting (locked-rotor) torque / rated torque.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub starting_torque_ratio: Option<f64>,
    /// Starting (locked-rotor) current / rated current.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub starting_current_ratio: Option<f64>,
    /// Breakdown (pull-out) torque / rated torque.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub breakdown_torque_ratio: Option<f64>,
}

/// How the supply of a motor starts after each switch-on (`[motor.start]`), docs/motors.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// `"v/f"` (inverter: frequency ramp, voltage proportional to frequency plus a boost) or
    /// `"soft"` (voltage ramp at the rated frequency).
    #[serde(rename = "type")]
    pub kind: String,
    /// Length of the ramp T, s.
    pub duration: f64,
    /// v/f: frequency at switch-on f_0, Hz (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_frequency: Option<f64>,
    /// v/f: voltage at zero frequency as a fraction of the rated voltage (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boost: Option<f64>,
    /// soft: voltage at switch-on as a fraction of the rated voltage (required for "soft").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_voltage: Option<f64>,
}

/// The kind of a `[[motor]]` table when `kind` is not given.
pub const DEFAULT_MOTOR_KIND: &str = "induction";
/// The fields of an induction motor (`kind = "induction"`).
pub const INDUCTION_MOTOR_FIELDS: &[&str] = &[
    "rs",
    "rr",
    "ls",
    "lr",
    "lm",
    "pole_pairs",
    "voltage_rms",
    "frequency",
];
/// The fields of a DC motor (`kind = "dc"`).
pub const DC_MOTOR_FIELDS: &[&str] = &[
    "armature_resistance",
    "armature_inductance",
    "torque_constant",
    "voltage",
];
/// Every motor kind of the format with its own fields (the kinds' equations are in
/// `crate::motor`, which takes its field lists from here; a test keeps both registries equal).
pub const MOTOR_KIND_FIELDS: &[(&str, &[&str])] = &[
    ("induction", INDUCTION_MOTOR_FIELDS),
    ("dc", DC_MOTOR_FIELDS),
];

/// The own fields of the motor kind named `kind` (`None`: not a kind of the format).
pub fn motor_kind_fields(kind: &str) -> Option<&'static [&'static str]> {
    MOTOR_KIND_FIELDS
        .iter()
        .find(|(k, _)| *k == kind)
        .map(|(_, f)| *f)
}

/// The fields of [`MotorSpec`] (as written in scenarios).
const MOTOR_FIELDS: &[&str] = &[
    "name",
    "kind",
    "model",
    "rs",
    "rr",
    "ls",
    "lr",
    "lm",
    "pole_pairs",
    "voltage_rms",
    "frequency",
    "armature_resistance",
    "armature_inductance",
    "torque_constant",
    "voltage",
    "nameplate",
    "start",
    "reversed",
];

/// The fields of an induction motor's equivalent circuit: all of them or (with a
/// `[motor.nameplate]`) none, which the nameplate fit then supplies.
pub const INDUCTION_CIRCUIT_FIELDS: &[&str] = &["rs", "rr", "ls", "lr", "lm", "pole_pairs"];

impl MotorSpec {
    /// Every kind-specific field with its value (`None`: not given); which kind owns which
    /// field is [`MOTOR_KIND_FIELDS`].
    pub fn kind_fields(&self) -> [(&'static str, Option<f64>); 12] {
        [
            ("rs", self.rs),
            ("rr", self.rr),
            ("ls", self.ls),
            ("lr", self.lr),
            ("lm", self.lm),
            ("pole_pairs", self.pole_pairs.map(f64::from)),
            ("voltage_rms", self.voltage_rms),
            ("frequency", self.frequency),
            ("armature_resistance", self.armature_resistance),
            ("armature_inductance", self.armature_inductance),
            ("torque_constant", self.torque_constant),
            ("voltage", self.voltage),
        ]
    }
}

impl Serialize for MotorSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        MotorSpec::serialize(self, s)
    }
}

/// Reads the table with the derived (field-by-field) deserializer, then requires the fields of
/// its kind. Both happen inside the table's visitor, so a missing field is reported at the
/// table, with the same message serde gives a missing required field.
impl<'de> Deserialize<'de> for MotorSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Table;
        impl<'de> serde::de::Visitor<'de> for Table {
            type Value = MotorSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("struct MotorSpec")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<MotorSpec, A::Error> {
                let spec =
                    MotorSpec::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                let kind = spec.kind.as_deref().unwrap_or(DEFAULT_MOTOR_KIND);
                // An unknown kind is a validation error (it names the allowed kinds).
                if let Some(required) = motor_kind_fields(kind) {
                    let given = spec.kind_fields();
                    // With a nameplate, the circuit and the supply of an induction motor may
                    // come from it (validation checks the rest: docs/motors.md).
                    let from_nameplate = spec.nameplate.is_some() && kind == DEFAULT_MOTOR_KIND;
                    for f in required.iter().filter(|_| !from_nameplate) {
                        if given.iter().any(|(g, v)| g == f && v.is_none()) {
                            return Err(serde::de::Error::missing_field(f));
                        }
                    }
                }
                Ok(spec)
            }
        }
        d.deserialize_struct("MotorSpec", MOTOR_FIELDS, Table)
    }
}

/// One switching event.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SwitchSpec {
    /// Time of the event, s.
    pub t: f64,
    /// Motor name.
    pub motor: String,
    /// `on` or `off`.
    pub action: String,
}

/// A named point of the body whose motion is reported.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// Name used in column headers and the summary.
    pub name: String,
    /// Position in the body frame [x, y, z], m.
    pub position: [f64; 3],
}

/// Integrator settings.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// `dop853` (Dormand–Prince 8(5,3), default), `dp54` (Dormand–Prince 5(4)), `ark436`
    /// (Kennedy & Carpenter's IMEX pair, the motors' electrical states implicit) or `rk4` (fixed-step oracle).
    #[serde(default)]
    pub method: Option<String>,
    /// Relative tolerance; the default depends on the method: 1e-10 for dop853, 1e-9 for dp54,
    /// 2e-5 for ark436 ([`crate::model::DEFAULT_RTOL_DOP853`] and its neighbours). rk4 ignores it.
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Fixed step for `rk4`, s (default 1e-4).
    #[serde(default)]
    pub step: Option<f64>,
    /// Largest step the adaptive method may take, s (default 0.01).
    #[serde(default)]
    pub max_step: Option<f64>,
    /// Step budget for the whole run (default 50 000 000).
    #[serde(default)]
    pub max_steps: Option<u64>,
}

/// Settings of the steady-window analysis.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSpec {
    /// Length of the steady window at the end of each interval, s (default 4, or half the
    /// interval when it is shorter than 8 s).
    #[serde(default)]
    pub window: Option<f64>,
    /// Largest drift of the phase difference over the window for `synchronized`, deg (default 5).
    #[serde(default)]
    pub max_drift_deg: Option<f64>,
    /// Largest peak-to-peak spread of the phase difference for `synchronized`, deg (default 90).
    #[serde(default)]
    pub max_spread_deg: Option<f64>,
}

impl Spec {
    /// Parses a scenario from TOML text.
    pub fn from_toml(text: &str) -> crate::Result<Spec> {
        toml::from_str(text)
            .map_err(|e| crate::Error::Parse(crate::error::shorten_lines(&e.to_string())))
    }

    /// Serializes the scenario back to TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }
}
