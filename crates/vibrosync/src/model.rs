//! The validated, immutable machine model: everything in SI, every derived quantity computed
//! once. Built from a [`Spec`] by [`Spec::validate`].

use crate::error::{Error, FieldError, Result};
use crate::motor::{MotorModel, MotorParams};
use crate::spec::{PerDof, Spec};
use serde::Serialize;

/// A body degree of freedom. The paper uses all four.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Dof {
    /// Translation along the body x axis, m.
    X,
    /// Translation along the body y axis (vertical when gravity is on), m.
    Y,
    /// psi: rotation about the x axis, rad.
    Psi,
    /// theta: rotation about the y axis, rad.
    Theta,
}

impl Dof {
    /// All supported degrees of freedom, in state order.
    pub const ALL: [Dof; 4] = [Dof::X, Dof::Y, Dof::Psi, Dof::Theta];

    /// Index in the full (x, y, psi, theta) vector.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Name as written in scenarios.
    pub fn name(self) -> &'static str {
        ["x", "y", "psi", "theta"][self as usize]
    }

    /// Unit of the coordinate.
    pub fn unit(self) -> &'static str {
        ["m", "m", "rad", "rad"][self as usize]
    }
}

/// The rigid body on its springs.
#[derive(Debug, Clone, Serialize)]
pub struct Body {
    /// Active degrees of freedom, in state order.
    pub dofs: Vec<Dof>,
    /// M: total mass including the eccentric masses, kg.
    pub mass: f64,
    /// J_psi, J_theta: total tilt inertias including the eccentric masses at their centres.
    pub inertia: [f64; 2],
    /// k_x, k_y, k_psi, k_theta.
    pub stiffness: [f64; 4],
    /// f_x, f_y, f_psi, f_theta (damping coefficients).
    pub damping: [f64; 4],
}

impl Body {
    /// Diagonal inertia of a degree of freedom: M for x and y, J for the tilts.
    pub fn diagonal_inertia(&self, d: Dof) -> f64 {
        match d {
            Dof::X | Dof::Y => self.mass,
            Dof::Psi => self.inertia[0],
            Dof::Theta => self.inertia[1],
        }
    }

    /// Undamped natural frequency omega_i = sqrt(k_i / inertia_i) of the uncoupled DOF (eq. 14), rad/s.
    pub fn natural_frequency(&self, d: Dof) -> f64 {
        (self.stiffness[d.index()] / self.diagonal_inertia(d)).sqrt()
    }

    /// Damping ratio xi_i = f_i / (2 sqrt(inertia_i k_i)) of the uncoupled DOF (eq. 14).
    pub fn damping_ratio(&self, d: Dof) -> f64 {
        let k = self.stiffness[d.index()];
        if k > 0.0 {
            self.damping[d.index()] / (2.0 * (self.diagonal_inertia(d) * k).sqrt())
        } else {
            f64::INFINITY
        }
    }

    /// Whether a degree of freedom is active.
    pub fn has(&self, d: Dof) -> bool {
        self.dofs.contains(&d)
    }
}

/// One eccentric rotor.
#[derive(Debug, Clone, Serialize)]
pub struct Rotor {
    /// m_i, kg.
    pub mass: f64,
    /// r, m.
    pub radius: f64,
    /// Centre in the body frame, m.
    pub position: [f64; 3],
    /// +1 or -1: the geometric angle of the mass is `direction * phi`.
    pub direction: f64,
    /// j_0i, kg m^2 (without the eccentric mass).
    pub inertia: f64,
    /// f_i, N m s/rad.
    pub shaft_damping: f64,
    /// Coulomb friction torque T_f, N m (applied as T_f tanh(omega / FRICTION_SPEED)).
    pub friction_torque: f64,
    /// Index of the driving motor.
    pub motor: usize,
    /// phi_i(0), rad.
    pub initial_angle: f64,
    /// dphi_i/dt(0), rad/s.
    pub initial_speed: f64,
}

/// Speed scale of the friction smoothing T_f tanh(omega / FRICTION_SPEED), rad/s: at the
/// operating speed (~94 rad/s for the paper's rig) tanh = 1 to 1e-80, at rest the torque vanishes
/// (no stick-slip discontinuity for the integrator).
pub const FRICTION_SPEED: f64 = 0.5;

impl Rotor {
    /// Friction torque opposing the rotation at speed `omega`, N m.
    pub fn friction(&self, omega: f64) -> f64 {
        self.friction_torque * (omega / FRICTION_SPEED).tanh()
    }

    /// J_0i = j_0i + m_i r^2 (eq. 9).
    pub fn total_inertia(&self) -> f64 {
        self.inertia + self.mass * self.radius * self.radius
    }
}

/// One motor, of any kind ([`crate::motor`]).
#[derive(Debug, Clone, Serialize)]
pub struct Motor {
    /// Name from the scenario.
    pub name: String,
    /// Time-domain model.
    pub model: MotorModel,
    /// Kind and electrical parameters.
    pub params: MotorParams,
}

/// A switching event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SwitchEvent {
    /// Time, s.
    pub t: f64,
    /// Motor index.
    pub motor: usize,
    /// Supply on (true) or inverter output disabled (false).
    pub on: bool,
}

/// A named body point.
#[derive(Debug, Clone, Serialize)]
pub struct BodyPoint {
    /// Name.
    pub name: String,
    /// Position in the body frame, m.
    pub position: [f64; 3],
}

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand–Prince 5(4) with step control and dense output.
    Dp54,
    /// Dormand–Prince 8(5,3) with step control and 7th-order dense output.
    Dop853,
    /// Classical fixed-step Runge–Kutta 4 (test oracle).
    Rk4,
    /// Kennedy & Carpenter's IMEX pair `ARK4(3)6L[2]SA` with the motor fluxes implicit, step
    /// control and order-3 dense output.
    Ark436,
}

/// Integrator settings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SolverOptions {
    /// Method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Fixed step of rk4, s.
    pub step: f64,
    /// Largest adaptive step, s.
    pub max_step: f64,
    /// Step budget.
    pub max_steps: u64,
}

/// Steady-window analysis settings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct AnalysisOptions {
    /// Window length, s; `None` means the default rule (4 s, or half a shorter interval).
    pub window: Option<f64>,
    /// Largest phase drift over the window for `synchronized`, deg.
    pub max_drift_deg: f64,
    /// Largest peak-to-peak phase spread over the window for `synchronized`, deg.
    pub max_spread_deg: f64,
}

/// Where a resolved parameter came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// Written in the scenario.
    Scenario,
    /// Not written: the documented default was used.
    Default,
    /// Computed from a convenience input (the note says from what).
    Derived,
}

/// One resolved parameter, for the summary: name, value, unit and where it came from.
#[derive(Debug, Clone, Serialize)]
pub struct Resolved {
    /// Field path.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Unit.
    pub unit: String,
    /// Source.
    pub source: Source,
    /// Free note (for derived values: from what).
    #[serde(skip_serializing_if = "String::is_empty")]
    pub note: String,
}

impl Resolved {
    /// One line for people: `name = value unit (source) — note`; a setting without a number
    /// (value NaN) shows its note as the value.
    pub fn describe(&self) -> String {
        let how = match self.source {
            Source::Scenario => "scenario",
            Source::Default => "default",
            Source::Derived => "derived",
        };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        if self.value.is_nan() {
            format!("{} = {} ({how})", self.name, self.note)
        } else if self.note.is_empty() {
            format!(
                "{} = {}{unit} ({how})",
                self.name,
                crate::analysis::fmt_num(self.value)
            )
        } else {
            format!(
                "{} = {}{unit} ({how}) — {}",
                self.name,
                crate::analysis::fmt_num(self.value),
                self.note
            )
        }
    }
}

/// The validated model of a machine and its run.
#[derive(Debug, Clone, Serialize)]
pub struct Model {
    /// Scenario name.
    pub name: String,
    /// Scenario description.
    pub description: String,
    /// Simulated time, s.
    pub duration: f64,
    /// Output sample interval, s.
    pub sample_interval: f64,
    /// Gravity along -y, m/s^2 (0 = off).
    pub gravity: f64,
    /// The body.
    pub body: Body,
    /// The rotors.
    pub rotors: Vec<Rotor>,
    /// The motors.
    pub motors: Vec<Motor>,
    /// Switching events sorted by time (stable for equal times).
    pub schedule: Vec<SwitchEvent>,
    /// Named points.
    pub points: Vec<BodyPoint>,
    /// Integrator settings.
    pub solver: SolverOptions,
    /// Analysis settings.
    pub analysis: AnalysisOptions,
    /// Every parameter with its source.
    pub resolved: Vec<Resolved>,
}

impl Model {
    /// l_psi = sqrt(J_psi / M) (eq. 14), m.
    pub fn l_psi(&self) -> f64 {
        (self.body.inertia[0] / self.body.mass).sqrt()
    }

    /// The schedule's distinct event times in (0, duration), sorted: interval boundaries.
    pub fn event_times(&self) -> Vec<f64> {
        let mut ts: Vec<f64> = self
            .schedule
            .iter()
            .map(|e| e.t)
            .filter(|&t| t > 0.0 && t < self.duration)
            .collect();
        ts.dedup();
        ts
    }

    /// Which motors are on during the interval that starts at `t` (events at `t` applied).
    pub fn motors_on_at(&self, t: f64) -> Vec<bool> {
        let mut on = vec![false; self.motors.len()];
        for e in &self.schedule {
            if e.t <= t {
                on[e.motor] = e.on;
            }
        }
        on
    }
}

/// Collects field errors during validation.
struct Checker {
    errors: Vec<FieldError>,
}

impl Checker {
    fn err(&mut self, path: impl Into<String>, value: impl ToString, rule: impl Into<String>) {
        self.errors.push(FieldError {
            path: path.into(),
            value: value.to_string(),
            rule: rule.into(),
        });
    }
    fn finite(&mut self, path: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.err(path, v, "must be a finite number");
            false
        } else {
            true
        }
    }
    fn positive(&mut self, path: &str, v: f64) {
        if self.finite(path, v) && v <= 0.0 {
            self.err(path, v, "must be > 0");
        }
    }
    fn non_negative(&mut self, path: &str, v: f64) {
        if self.finite(path, v) && v < 0.0 {
            self.err(path, v, "must be >= 0");
        }
    }
}

const DEFAULT_SAMPLE_RATE: f64 = 1000.0;
/// Default relative tolerance of `dp54`.
const DEFAULT_RTOL_DP54: f64 = 1e-9;
/// Default relative tolerance of `dop853` (the default method): at 1e-10 it is at least as
/// accurate over a whole paper-fig9 run as dp54 at 1e-9, with 1.8x fewer evaluations
/// (docs/model.md §3).
const DEFAULT_RTOL_DOP853: f64 = 1e-10;
/// Default relative tolerance of `ark436`, chosen by measurement: it keeps the steady-window
/// speeds and phases of both built-in scenarios within 1e-3 r/min and deg of a tight dop853
/// reference with a margin of 2 (at most 7e-5 on `paper-fig9`, 5e-4 on `paper-fig10`; the
/// `paper-fig10` phase after the switch-off is the harder one).
const DEFAULT_RTOL_ARK436: f64 = 2e-5;
const DEFAULT_RK4_STEP: f64 = 1e-4;
const DEFAULT_MAX_STEP: f64 = 0.01;
const DEFAULT_MAX_STEPS: u64 = 50_000_000;
const DEFAULT_MAX_DRIFT_DEG: f64 = 5.0;
const DEFAULT_MAX_SPREAD_DEG: f64 = 90.0;

impl Spec {
    /// Checks every rule and builds the [`Model`]. All violations are reported together.
    pub fn validate(&self) -> Result<Model> {
        let mut c = Checker { errors: Vec::new() };
        let mut resolved = Vec::new();
        let mut note = |name: &str, value: f64, unit: &str, source: Source, n: &str| {
            resolved.push(Resolved {
                name: name.to_string(),
                value,
                unit: unit.to_string(),
                source,
                note: n.to_string(),
            })
        };
        let src = |given: bool| {
            if given {
                Source::Scenario
            } else {
                Source::Default
            }
        };

        // Run settings.
        c.positive("duration", self.duration);
        note("duration", self.duration, "s", Source::Scenario, "");
        let sample_rate = self.sample_rate.unwrap_or(DEFAULT_SAMPLE_RATE);
        c.positive("sample_rate", sample_rate);
        note(
            "sample_rate",
            sample_rate,
            "Hz",
            src(self.sample_rate.is_some()),
            "",
        );
        if sample_rate.is_finite()
            && sample_rate > 0.0
            && self.duration.is_finite()
            && self.duration * sample_rate > 2e7
        {
            c.err(
                "sample_rate",
                sample_rate,
                "duration * sample_rate must be <= 2e7 samples",
            );
        }
        let gravity = self.gravity.unwrap_or(0.0);
        c.non_negative("gravity", gravity);
        note(
            "gravity",
            gravity,
            "m/s^2",
            src(self.gravity.is_some()),
            "along -y; 0 = off",
        );

        // Body.
        let b = &self.body;
        c.positive("body.mass", b.mass);
        note(
            "body.mass",
            b.mass,
            "kg",
            Source::Scenario,
            "M, eccentric masses included",
        );
        let dof_names = b
            .dofs
            .clone()
            .unwrap_or_else(|| Dof::ALL.iter().map(|d| d.name().to_string()).collect());
        let mut dofs = Vec::new();
        for (i, name) in dof_names.iter().enumerate() {
            let d = match name.as_str() {
                "x" => Some(Dof::X),
                "y" => Some(Dof::Y),
                "psi" => Some(Dof::Psi),
                "theta" => Some(Dof::Theta),
                "z" | "phi" | "rz" => {
                    c.err(
                        format!("body.dofs[{i}]"),
                        format!("\"{name}\""),
                        "is not supported (supported: x, y, psi, theta; the paper fixes z and the rotation about z)",
                    );
                    None
                }
                _ => {
                    c.err(
                        format!("body.dofs[{i}]"),
                        format!("\"{name}\""),
                        "must be one of x, y, psi, theta",
                    );
                    None
                }
            };
            if let Some(d) = d {
                if dofs.contains(&d) {
                    c.err(
                        format!("body.dofs[{i}]"),
                        format!("\"{name}\""),
                        "is listed twice",
                    );
                } else {
                    dofs.push(d);
                }
            }
        }
        dofs.sort_by_key(|d| d.index());
        note(
            "body.dofs",
            dofs.len() as f64,
            "",
            src(b.dofs.is_some()),
            &dofs.iter().map(|d| d.name()).collect::<Vec<_>>().join(", "),
        );
        let mut inertia = [0.0; 2];
        for (k, (name, v)) in [("psi", b.inertia.psi), ("theta", b.inertia.theta)]
            .into_iter()
            .enumerate()
        {
            let d = if k == 0 { Dof::Psi } else { Dof::Theta };
            match v {
                Some(v) => {
                    c.positive(&format!("body.inertia.{name}"), v);
                    inertia[k] = v;
                    note(
                        &format!("body.inertia.{name}"),
                        v,
                        "kg m^2",
                        Source::Scenario,
                        "eccentric masses at their centres included",
                    );
                }
                None if dofs.contains(&d) => {
                    c.err(
                        format!("body.inertia.{name}"),
                        "missing",
                        format!("is required when '{name}' is an active degree of freedom"),
                    );
                }
                None => {}
            }
        }
        let get = |p: &PerDof, d: Dof| match d {
            Dof::X => p.x,
            Dof::Y => p.y,
            Dof::Psi => p.psi,
            Dof::Theta => p.theta,
        };
        let mut stiffness = [0.0; 4];
        let mut damping = [0.0; 4];
        for d in Dof::ALL {
            let active = dofs.contains(&d);
            let unit_k = if d.index() < 2 { "N/m" } else { "N m/rad" };
            let unit_f = if d.index() < 2 { "N s/m" } else { "N m s/rad" };
            match get(&b.stiffness, d) {
                Some(k) => {
                    c.non_negative(&format!("body.stiffness.{}", d.name()), k);
                    stiffness[d.index()] = k;
                    if active {
                        note(
                            &format!("body.stiffness.{}", d.name()),
                            k,
                            unit_k,
                            Source::Scenario,
                            "",
                        );
                    }
                }
                None if active => c.err(
                    format!("body.stiffness.{}", d.name()),
                    "missing",
                    "is required for an active degree of freedom",
                ),
                None => {}
            }
            let coef = b.damping.as_ref().and_then(|p| get(p, d));
            let ratio = b.damping_ratio.as_ref().and_then(|p| get(p, d));
            match (coef, ratio) {
                (Some(f), Some(z)) => c.err(
                    format!("body.damping_ratio.{}", d.name()),
                    format!("{z} (and body.damping.{} = {f})", d.name()),
                    format!(
                        "give either body.damping.{0} or body.damping_ratio.{0}, not both",
                        d.name()
                    ),
                ),
                (Some(f), None) => {
                    c.non_negative(&format!("body.damping.{}", d.name()), f);
                    damping[d.index()] = f;
                    if active {
                        note(
                            &format!("body.damping.{}", d.name()),
                            f,
                            unit_f,
                            Source::Scenario,
                            "",
                        );
                    }
                }
                (None, Some(z)) => {
                    c.non_negative(&format!("body.damping_ratio.{}", d.name()), z);
                    let inert = match d {
                        Dof::X | Dof::Y => b.mass,
                        Dof::Psi => inertia[0],
                        Dof::Theta => inertia[1],
                    };
                    let f = 2.0 * z * (inert * stiffness[d.index()]).sqrt();
                    damping[d.index()] = f;
                    if active {
                        note(
                            &format!("body.damping.{}", d.name()),
                            f,
                            unit_f,
                            Source::Derived,
                            &format!("from damping_ratio {z}: f = 2 xi sqrt(inertia k)"),
                        );
                    }
                }
                (None, None) => {
                    if active {
                        note(
                            &format!("body.damping.{}", d.name()),
                            0.0,
                            unit_f,
                            Source::Default,
                            "no damping given",
                        );
                    }
                }
            }
        }
        let body = Body {
            dofs,
            mass: b.mass,
            inertia,
            stiffness,
            damping,
        };

        // Motors: the kind-specific rules are the kind's (crate::motor).
        let mut motors = Vec::new();
        for (i, m) in self.motors.iter().enumerate() {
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
            }
            if self.motors[..i].iter().any(|o| o.name == m.name) {
                c.err(
                    p("name"),
                    format!("\"{}\"", m.name),
                    "must be unique among motors",
                );
            }
            let mut how = crate::motor::Check::default();
            let model = crate::motor::model_from_spec(m, &params, &p, &mut how);
            c.errors.append(&mut how.errors);
            for r in how.notes.iter().chain(&fields.notes) {
                note(&r.name, r.value, &r.unit, r.source, &r.note);
            }
            motors.push(Motor {
                name: m.name.clone(),
                model,
                params,
            });
        }
        let motor_index = |name: &str| self.motors.iter().position(|m| m.name == name);

        // The output must resolve a revolution: at least 20 samples per revolution at the
        // fastest no-load speed (an induction motor's synchronous speed).
        if let Some((name, f_rev, speed)) = motors
            .iter()
            .map(|m| {
                (
                    m.name.clone(),
                    m.params.no_load_speed() / (2.0 * std::f64::consts::PI),
                    m.params.no_load_speed_name(),
                )
            })
            .filter(|(_, f, _)| f.is_finite())
            .max_by(|a, b| a.1.total_cmp(&b.1))
        {
            if sample_rate.is_finite() && sample_rate > 0.0 && sample_rate < 20.0 * f_rev {
                c.err(
                    "sample_rate",
                    sample_rate,
                    format!(
                        "must be >= 20 samples per revolution at the fastest {speed} ({:.1} Hz for motor \"{name}\" at {:.0} r/min)",
                        20.0 * f_rev,
                        60.0 * f_rev
                    ),
                );
            }
        }
        // Rotors.
        if self.rotors.is_empty() {
            c.err("rotor", "[]", "at least one [[rotor]] is required");
        }
        let l_psi = if b.mass > 0.0 && inertia[0] > 0.0 {
            (inertia[0] / b.mass).sqrt()
        } else {
            f64::NAN
        };
        let mut rotors = Vec::new();
        let mut driven_by: Vec<Option<usize>> = vec![None; self.motors.len()];
        for (i, r) in self.rotors.iter().enumerate() {
            let p = |f: &str| format!("rotor[{i}].{f}");
            c.positive(&p("mass"), r.mass);
            c.positive(&p("radius"), r.radius);
            c.positive(&p("inertia"), r.inertia);
            let shaft = r.shaft_damping.unwrap_or(0.0);
            c.non_negative(&p("shaft_damping"), shaft);
            let friction = r.friction_torque.unwrap_or(0.0);
            c.non_negative(&p("friction_torque"), friction);
            note(
                &p("friction_torque"),
                friction,
                "N m",
                src(r.friction_torque.is_some()),
                "",
            );
            note(
                &p("shaft_damping"),
                shaft,
                "N m s/rad",
                src(r.shaft_damping.is_some()),
                "",
            );
            let mut pos = r.position.unwrap_or([0.0; 3]);
            for (k, v) in pos.iter().enumerate() {
                c.finite(&format!("rotor[{i}].position[{k}]"), *v);
            }
            if let Some(rp) = r.axial_r_psi {
                if c.finite(&p("axial_r_psi"), rp) {
                    if r.position.is_some_and(|q| q[2] != 0.0) {
                        c.err(
                            p("axial_r_psi"),
                            rp,
                            "give either axial_r_psi or a nonzero position[2], not both",
                        );
                    } else if !l_psi.is_finite() {
                        c.err(p("axial_r_psi"), rp, "needs body.mass > 0 and body.inertia.psi > 0 (l_psi = sqrt(J_psi / M))");
                    } else {
                        pos[2] = rp * l_psi;
                        note(
                            &format!("rotor[{i}].position[2]"),
                            pos[2],
                            "m",
                            Source::Derived,
                            &format!("l0 = axial_r_psi {rp} * l_psi {l_psi:.6} m"),
                        );
                    }
                }
            }
            let dir = r.direction.unwrap_or(1);
            if dir != 1 && dir != -1 {
                c.err(p("direction"), dir, "must be +1 or -1");
            }
            let motor = match motor_index(&r.motor) {
                Some(k) => {
                    if let Some(prev) = driven_by[k] {
                        c.err(
                            p("motor"),
                            format!("\"{}\"", r.motor),
                            format!(
                                "motor already drives rotor[{prev}]; each motor drives one rotor"
                            ),
                        );
                    }
                    driven_by[k] = Some(i);
                    k
                }
                None => {
                    c.err(
                        p("motor"),
                        format!("\"{}\"", r.motor),
                        "must name a [[motor]] of the scenario",
                    );
                    0
                }
            };
            let a0 = r.initial_angle.unwrap_or(0.0);
            let w0 = r.initial_speed.unwrap_or(0.0);
            c.finite(&p("initial_angle"), a0);
            c.finite(&p("initial_speed"), w0);
            note(&p("mass"), r.mass, "kg", Source::Scenario, "");
            note(&p("radius"), r.radius, "m", Source::Scenario, "");
            note(
                &p("inertia"),
                r.inertia,
                "kg m^2",
                Source::Scenario,
                "j_0, without m r^2",
            );
            note(
                &p("direction"),
                dir as f64,
                "",
                src(r.direction.is_some()),
                "",
            );
            note(
                &p("initial_angle"),
                a0,
                "rad",
                src(r.initial_angle.is_some()),
                "",
            );
            note(
                &p("initial_speed"),
                w0,
                "rad/s",
                src(r.initial_speed.is_some()),
                "",
            );
            rotors.push(Rotor {
                mass: r.mass,
                radius: r.radius,
                position: pos,
                direction: dir as f64,
                inertia: r.inertia,
                shaft_damping: shaft,
                friction_torque: friction,
                motor,
                initial_angle: a0,
                initial_speed: w0,
            });
        }
        for (k, m) in self.motors.iter().enumerate() {
            if driven_by[k].is_none() && c.errors.is_empty() {
                c.err(
                    format!("motor[{k}].name"),
                    format!("\"{}\"", m.name),
                    "drives no rotor; every motor must drive one rotor",
                );
            }
        }
        // The body without the eccentric masses must keep positive mass and inertia.
        if c.errors.is_empty() {
            let m_ecc: f64 = rotors.iter().map(|r| r.mass).sum();
            if b.mass <= m_ecc {
                c.err(
                    "body.mass",
                    b.mass,
                    format!("must exceed the sum of eccentric masses {m_ecc} (M includes them)"),
                );
            }
            for (k, d) in [(0usize, Dof::Psi), (1, Dof::Theta)] {
                if !body.has(d) {
                    continue;
                }
                let own: f64 = rotors
                    .iter()
                    .map(|r| r.mass * (r.position[2].powi(2) + r.position[1 - k].powi(2)))
                    .sum();
                if inertia[k] <= own {
                    let lever = ["y_i^2 + z_i^2", "x_i^2 + z_i^2"][k];
                    c.err(
                        format!("body.inertia.{}", d.name()),
                        inertia[k],
                        format!(
                            "must exceed sum m_i ({lever}) = {own:.6} kg m^2, the share of the \
                             eccentric masses it includes (the rotors sit too far from G)"
                        ),
                    );
                }
            }
        }

        // Schedule.
        let mut schedule = Vec::new();
        for (i, e) in self.schedule.iter().enumerate() {
            let p = |f: &str| format!("schedule[{i}].{f}");
            if c.finite(&p("t"), e.t) && (e.t < 0.0 || e.t > self.duration) {
                c.err(
                    p("t"),
                    e.t,
                    format!("must lie within [0, duration = {}]", self.duration),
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
        for (j, e) in self.schedule.iter().enumerate() {
            let clash = self.schedule[..j]
                .iter()
                .position(|o| o.motor == e.motor && o.t == e.t && o.action != e.action);
            if let Some(i) = clash {
                c.err(
                    format!("schedule[{j}].t"),
                    e.t,
                    format!(
                        "must differ from schedule[{i}].t, which switches motor \"{}\" {} at \
                         the same instant (the order would be ambiguous)",
                        e.motor, self.schedule[i].action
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

        // Points.
        let mut points = Vec::new();
        for (i, pt) in self.points.iter().enumerate() {
            for (k, v) in pt.position.iter().enumerate() {
                c.finite(&format!("point[{i}].position[{k}]"), *v);
            }
            if pt.name.trim().is_empty() || pt.name.contains([',', '"', ' ']) {
                c.err(
                    format!("point[{i}].name"),
                    format!("\"{}\"", pt.name),
                    "must be non-empty without spaces, commas or quotes",
                );
            }
            if self.points[..i].iter().any(|o| o.name == pt.name) {
                c.err(
                    format!("point[{i}].name"),
                    format!("\"{}\"", pt.name),
                    "must be unique among points",
                );
            }
            points.push(BodyPoint {
                name: pt.name.clone(),
                position: pt.position,
            });
        }

        // Solver.
        let s = self.solver.clone().unwrap_or_default();
        let method = match s.method.as_deref() {
            Some("dp54") => Method::Dp54,
            None | Some("dop853") => Method::Dop853,
            Some("rk4") => Method::Rk4,
            Some("ark436") => Method::Ark436,
            Some(o) => {
                c.err(
                    "solver.method",
                    format!("\"{o}\""),
                    "must be \"dp54\", \"dop853\", \"rk4\" or \"ark436\"",
                );
                Method::Dop853
            }
        };
        note(
            "solver.method",
            f64::NAN,
            "",
            src(s.method.is_some()),
            match method {
                Method::Dp54 => "dp54",
                Method::Dop853 => "dop853",
                Method::Rk4 => "rk4",
                Method::Ark436 => "ark436",
            },
        );
        let rtol = s.rtol.unwrap_or(match method {
            Method::Dp54 => DEFAULT_RTOL_DP54,
            Method::Ark436 => DEFAULT_RTOL_ARK436,
            _ => DEFAULT_RTOL_DOP853,
        });
        if c.finite("solver.rtol", rtol) && !(1e-14..=1e-2).contains(&rtol) {
            c.err("solver.rtol", rtol, "must lie within [1e-14, 1e-2]");
        }
        note("solver.rtol", rtol, "", src(s.rtol.is_some()), "");
        let step = s.step.unwrap_or(DEFAULT_RK4_STEP);
        c.positive("solver.step", step);
        let max_step = s.max_step.unwrap_or(DEFAULT_MAX_STEP);
        c.positive("solver.max_step", max_step);
        note(
            "solver.max_step",
            max_step,
            "s",
            src(s.max_step.is_some()),
            "",
        );
        let max_steps = s.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
        if max_steps == 0 {
            c.err("solver.max_steps", 0, "must be >= 1");
        }

        // Analysis.
        let a = self.analysis.clone().unwrap_or_default();
        match a.window {
            Some(w) => {
                c.positive("analysis.window", w);
                if w.is_finite() && w > 0.0 && sample_rate.is_finite() && w * sample_rate < 20.0 {
                    c.err(
                        "analysis.window",
                        w,
                        format!("must hold at least 20 samples at sample_rate = {sample_rate} Hz (>= {} s)", 20.0 / sample_rate),
                    );
                }
                note("analysis.window", w, "s", Source::Scenario, "");
            }
            None => note(
                "analysis.window",
                f64::NAN,
                "s",
                Source::Default,
                "4 s, or half of an interval shorter than 8 s",
            ),
        }
        let max_drift_deg = a.max_drift_deg.unwrap_or(DEFAULT_MAX_DRIFT_DEG);
        c.positive("analysis.max_drift_deg", max_drift_deg);
        note(
            "analysis.max_drift_deg",
            max_drift_deg,
            "deg",
            src(a.max_drift_deg.is_some()),
            "",
        );
        let max_spread_deg = a.max_spread_deg.unwrap_or(DEFAULT_MAX_SPREAD_DEG);
        c.positive("analysis.max_spread_deg", max_spread_deg);
        note(
            "analysis.max_spread_deg",
            max_spread_deg,
            "deg",
            src(a.max_spread_deg.is_some()),
            "",
        );

        if !c.errors.is_empty() {
            return Err(Error::Invalid(c.errors));
        }
        Ok(Model {
            name: self.name.clone().unwrap_or_else(|| "unnamed".into()),
            description: self.description.clone().unwrap_or_default(),
            duration: self.duration,
            sample_interval: 1.0 / sample_rate,
            gravity,
            body,
            rotors,
            motors,
            schedule,
            points,
            solver: SolverOptions {
                method,
                rtol,
                step,
                max_step,
                max_steps,
            },
            analysis: AnalysisOptions {
                window: a.window,
                max_drift_deg,
                max_spread_deg,
            },
            resolved,
        })
    }
}
