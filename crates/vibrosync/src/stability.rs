//! Exact stability of the synchronous motion (docs/stability.md): the periodic orbit of the
//! full electromechanical model found by Newton shooting, its Floquet multipliers from the
//! monodromy matrix, each named by the mode it belongs to, and the verdict beside the averaged
//! theory's.
//!
//! With the motors' dq equations in the synchronously rotating frame (docs/model.md §2) the
//! model is autonomous, and a synchronous motion of all rotors at the mean speed omega is a
//! periodic orbit of period T = 2 pi / omega: after T every state returns, except the rotor
//! angles, which advance by 2 pi each.
//!
//! - **The map.** One period is integrated with the classical Runge–Kutta method at a fixed
//!   number of steps (at least 1000 per period, more where an adaptive dop853 run at 1e-10
//!   takes more than an eighth of that): a fixed step sequence makes the period map a smooth
//!   function of the start, so that its finite-difference derivatives are clean (an adaptive
//!   step control would change its steps between the perturbed runs and add noise of order
//!   rtol / h). Its error is that of RK4 at 2 pi / 1000 per revolution: about 1e-10 of the
//!   state.
//! - **The orbit.** Unknowns: the start x0 with rotor 1's angle fixed (the phase condition, a
//!   Poincaré section phi_1 = const) and T. Equations: y(T; x0) - x0 - 2 pi e_phi = 0.
//!   Newton's method with the Jacobian [dy(T)/dx0 - I, f(y(T))] by central differences
//!   (steps of 1e-5 of each state's nominal scale), kept while it converges (a chord
//!   iteration) and rebuilt when it stalls. Converged when the residual, each component
//!   divided by its nominal scale, is below `tolerance`.
//! - **Motors switched off.** An off induction motor's fluxes are decoupled from the rest
//!   (no supply, no effect on the torque once decayed) and decay to zero: they are held at
//!   zero and left out of the orbit and of the multipliers (the output says so). Quasi-static
//!   motors have no states.
//! - **Multipliers.** The eigenvalues mu of the monodromy matrix dy(T)/dx0 at the orbit (the
//!   central differences again); exponents log(mu) / T (real part: growth rate; imaginary part:
//!   frequency, defined modulo the rotation frequency omega). The eigenvector of each
//!   (inverse iteration) names its mode by where its weight lies, each state divided by its
//!   nominal scale: the body (with its shape over the DOFs), the rotors (phases and speeds:
//!   the synchronization modes the averaged theory describes), or a motor's electrical states.
//!   One multiplier is 1: the direction along the orbit (the time shift); it is the rotor
//!   multiplier nearest 1, checked against f(x0), and left out of the verdict.
//! - **Verdict.** Stable when every other |mu| < 1 - `marginal`, unstable when one exceeds
//!   1 + `marginal` (with its mode, growth rate and time to double), marginal otherwise.

use crate::dynamics::{Dynamics, Layout};
use crate::error::{Error, Result};
use crate::integrator::{DenseStep, Dop853, Integrator, OdeSystem, Rk4};
use crate::model::Model;
use serde::Serialize;
use std::f64::consts::PI;

/// Settings of the orbit search and the verdict.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StabilityOptions {
    /// Largest scaled residual of a converged orbit (each component of y(T) - x0 - 2 pi e_phi
    /// divided by its nominal scale: 1e-3 m, 0.1 m/s, 1 rad, 100 rad/s, 1 Wb).
    pub tolerance: f64,
    /// Most Newton iterations.
    pub max_iterations: usize,
    /// Fewest RK4 steps per period.
    pub min_steps: usize,
    /// Central-difference step, relative to each state's nominal scale.
    pub fd_step: f64,
    /// |mu| within 1 +- this is marginal.
    pub marginal: f64,
    /// Settling time before the orbit search when a configuration's interval in the schedule
    /// is shorter, s (the start is the end of a simulation that holds the configuration this
    /// long).
    #[serde(rename = "settle_s")]
    pub settle: f64,
}

impl Default for StabilityOptions {
    fn default() -> Self {
        StabilityOptions {
            tolerance: 1e-9,
            max_iterations: 30,
            min_steps: 1000,
            fd_step: 1e-5,
            marginal: 1e-6,
            settle: 20.0,
        }
    }
}

/// What a Floquet multiplier belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeKind {
    /// The direction along the orbit (multiplier 1), not a stability mode.
    AlongOrbit,
    /// The rotors' phases and speeds: the synchronization modes.
    Rotors,
    /// The body's vibration.
    Body,
    /// A motor's electrical states.
    Electrical,
}

/// One Floquet multiplier.
#[derive(Debug, Clone, Serialize)]
pub struct Multiplier {
    /// mu = (re, im) (JSON: `{re, im}`).
    #[serde(serialize_with = "crate::units::serialize_complex")]
    pub mu: [f64; 2],
    /// |mu|.
    pub modulus: f64,
    /// Real part of log(mu) / T: growth (> 0) or decay (< 0) rate, 1/s.
    #[serde(rename = "rate_per_s")]
    pub rate: f64,
    /// Imaginary part of log(mu) / T, rad/s, in (-omega / 2, omega / 2] (defined modulo the
    /// rotation frequency).
    #[serde(rename = "frequency_rad_per_s")]
    pub frequency: f64,
    /// The mode it belongs to.
    pub kind: ModeKind,
    /// The mode in words: which rotor, DOFs or motor carry it.
    pub mode: String,
    /// Share of the eigenvector's scaled weight in the body, rotors and motors (JSON:
    /// `{body, rotors, motors}`).
    #[serde(serialize_with = "serialize_weights")]
    pub weights: [f64; 3],
    /// For a rotor mode: the averaged theory's eigenvalue (re, im) it corresponds to (the
    /// nearest one, each used once), 1/s (JSON: `{re_per_s, im_per_s}`).
    #[serde(serialize_with = "crate::units::serialize_rate_opt")]
    pub averaged: Option<[f64; 2]>,
}

/// The synchronous orbit of one motor configuration.
#[derive(Debug, Clone, Serialize)]
pub struct Orbit {
    /// Period, s.
    #[serde(rename = "period_s")]
    pub period: f64,
    /// Mean speed 2 pi / T, rad/s.
    #[serde(rename = "omega_rad_per_s")]
    pub omega: f64,
    /// The same, r/min.
    pub speed_rpm: f64,
    /// phi_1 - phi_k (k = 2..N) on the section, deg in [0, 360).
    pub phases_deg: Vec<f64>,
    /// The labels of `phases_deg`: `1-k` ([`crate::analysis::pair_labels`]).
    pub pairs: Vec<String>,
    /// The start x0 on the section (physical states, no energy accumulators).
    pub state: Vec<f64>,
    /// The labels of `state`, each with its unit ([`state_names`]).
    pub state_names: Vec<String>,
    /// Scaled residual of the converged orbit.
    pub residual: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// RK4 steps per period.
    pub steps_per_period: usize,
    /// States held at zero and left out (switched-off motors' electrical states), by name.
    pub left_out: Vec<String>,
}

/// The exact verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// "stable", "unstable" or "marginal".
    pub class: String,
    /// The largest modulus other than the trivial multiplier.
    pub dominant_modulus: f64,
    /// Its growth rate, 1/s.
    #[serde(rename = "dominant_rate_per_s")]
    pub dominant_rate: f64,
    /// Its mode.
    pub dominant_mode: String,
    /// Time to double (unstable) or to halve (stable) at the dominant rate, s (infinite for a
    /// rate of 0, written `"inf"`).
    #[serde(
        rename = "doubling_or_halving_time_s",
        serialize_with = "crate::units::serialize_extended"
    )]
    pub doubling_or_halving_time: f64,
    /// The verdict in words.
    pub text: String,
}

/// The exact stability of one motor configuration.
#[derive(Debug, Clone, Serialize)]
pub struct ConfigurationStability {
    /// Motor switches of the configuration.
    pub motors_on: Vec<bool>,
    /// The labels of `motors_on`: every motor's name, in the scenario's order.
    pub motors: Vec<String>,
    /// Names of the motors that are on.
    pub motors_on_names: Vec<String>,
    /// The schedule's first interval with this configuration, s.
    #[serde(rename = "interval_s")]
    pub interval: [f64; 2],
    /// The orbit, when one was found.
    pub orbit: Option<Orbit>,
    /// The multipliers, by decreasing modulus (the trivial one included and marked).
    pub multipliers: Vec<Multiplier>,
    /// The verdict, when an orbit was found.
    pub verdict: Option<Verdict>,
    /// Why there is no orbit, when none was found.
    pub no_orbit: Option<String>,
    /// The averaged theory's eigenvalues of its stable state nearest the orbit's speed (re, im),
    /// 1/s, when it has one (JSON: `{re_per_s, im_per_s}` each).
    #[serde(serialize_with = "crate::units::serialize_rates")]
    pub averaged_eigenvalues: Vec<[f64; 2]>,
    /// Where Newton's method started: the end of a settling run of the schedule, a given
    /// state (a neighbouring orbit), or a run started in the averaged theory's stable state.
    pub start: String,
    /// The averaged theory's verdict in words.
    pub averaged_verdict: String,
    /// The averaged theory's class of its state nearest the orbit (its stable state of highest
    /// speed where there is no orbit): `stable`, `unstable` or `no state`.
    pub averaged_class: String,
    /// Whether the two verdicts agree, and if not, which mode is responsible.
    pub comparison: String,
    /// The trivial multiplier's distance from 1 (absent from JSON when no orbit was found).
    #[serde(skip_serializing_if = "crate::units::undefined")]
    pub trivial_error: f64,
    /// The angle between its eigenvector and f(x0) (both scaled), rad: 0 for the direction
    /// along the orbit (absent from JSON when no orbit was found).
    #[serde(
        rename = "trivial_angle_rad",
        skip_serializing_if = "crate::units::undefined"
    )]
    pub trivial_angle: f64,
}

/// `[body, rotors, motors]` as `{"body": .., "rotors": .., "motors": ..}`.
fn serialize_weights<S: serde::Serializer>(
    w: &[f64; 3],
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(3))?;
    m.serialize_entry("body", &w[0])?;
    m.serialize_entry("rotors", &w[1])?;
    m.serialize_entry("motors", &w[2])?;
    m.end()
}

/// The labels of a physical state (no energy accumulators), each with its unit: `x_m`,
/// `psi_rad`, `x_dot_m_per_s`, `psi_dot_rad_per_s`, `phi_1_rad`, `omega_1_rad_per_s` (rotors
/// 1-based, as trajectory.csv), `<motor>.<state>_<unit>` for a motor's electrical states.
pub fn state_names(model: &Model, l: &Layout) -> Vec<String> {
    let dofs = &model.machine().body().dofs;
    let mut names = Vec::with_capacity(l.len);
    for d in dofs {
        let u = if d.is_rotation() { "rad" } else { "m" };
        names.push(format!("{}_{u}", d.name()));
    }
    for d in dofs {
        let u = if d.is_rotation() { "rad" } else { "m" };
        names.push(format!("{}_dot_{u}_per_s", d.name()));
    }
    for i in 0..l.nr {
        names.push(format!("phi_{}_rad", i + 1));
    }
    for i in 0..l.nr {
        names.push(format!("omega_{}_rad_per_s", i + 1));
    }
    for m in model.machine().motors() {
        for info in m.params.states(m.model) {
            names.push(format!(
                "{}.{}_{}",
                m.name,
                info.name,
                info.unit.to_lowercase().replace(' ', "_")
            ));
        }
    }
    names.truncate(l.len);
    names
}

/// The exact stability of every motor configuration the schedule visits.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityAnalysis {
    /// Scenario name.
    pub scenario: String,
    /// Settings used.
    pub options: StabilityOptions,
    /// One entry per distinct configuration, in order of first appearance.
    pub configurations: Vec<ConfigurationStability>,
}

/// The model's equations for one configuration ([`crate::simulate`]'s system; built on
/// equations without energy accumulators).
type Flow<'a, 'm> = crate::simulate::System<'a, 'm>;

/// The period map and the right-hand side on [`Flow`].
trait PeriodMap {
    /// y(T) from y0 by `steps` RK4 steps.
    fn period_map(&mut self, y0: &[f64], t: f64, steps: usize) -> Result<Vec<f64>>;
    /// f(y).
    fn f(&mut self, y: &[f64]) -> Vec<f64>;
}

impl PeriodMap for Flow<'_, '_> {
    fn period_map(&mut self, y0: &[f64], t: f64, steps: usize) -> Result<Vec<f64>> {
        let mut y = y0.to_vec();
        // ceil(T / step) = steps exactly.
        let mut rk = Rk4::new(t / (steps as f64 - 0.5), steps as u64 + 1);
        rk.integrate(self, 0.0, t, &mut y, &mut |_: &dyn DenseStep| {})?;
        Ok(y)
    }
    fn f(&mut self, y: &[f64]) -> Vec<f64> {
        let mut dy = vec![0.0; y.len()];
        self.rhs(0.0, y, &mut dy);
        dy
    }
}

/// The exact stability of every configuration of the model's schedule.
pub fn analyze_stability(model: &Model, opts: &StabilityOptions) -> Result<StabilityAnalysis> {
    // Each distinct configuration with every interval the schedule holds it.
    let visits = model.run().configurations();
    let mut configurations: Vec<ConfigurationStability> = vec![];
    for (on, ivs) in visits {
        // The latest interval first (the machine has run longest there); an earlier one when
        // it has no orbit (e.g. a motor switched off after both ran: the idle rotor is carried
        // along, while from rest it never starts).
        let mut tried = None;
        for iv in ivs.iter().rev() {
            let c = configuration_stability(model, &on, *iv, opts)?;
            let found = c.orbit.is_some();
            tried = Some(c);
            if found {
                break;
            }
        }
        configurations.extend(tried);
    }
    Ok(StabilityAnalysis {
        scenario: model.name().to_string(),
        options: *opts,
        configurations,
    })
}

/// The state at the end of `interval` of the schedule, the configuration held for at least
/// `opts.settle` s (the schedule up to the interval's start, then the configuration alone),
/// and the speeds (r/min) and synchronization of its last analysis window.
fn settled_start(
    model: &Model,
    interval: [f64; 2],
    opts: &StabilityOptions,
) -> Result<(Vec<f64>, crate::analysis::WindowSummary)> {
    let end = interval[1].max(interval[0] + opts.settle);
    let m = model.variant(
        "the schedule up to the configuration, held to settle",
        |s| {
            s.schedule.retain(|e| e.t <= interval[0]);
            s.duration = end;
        },
    )?;
    let r = crate::simulate::simulate(&m)?;
    let w = crate::analysis::analyze_windows(&m, &r.trajectory)
        .pop()
        .ok_or_else(|| Error::TheoryNotApplicable("the run has no analysis window".into()))?;
    let n = Layout::with_energy(&m, false).len;
    Ok((r.final_state[..n].to_vec(), w))
}

/// The exact stability of one configuration (`on`: per motor), started from the end of the
/// schedule's `interval` (held at least `opts.settle` s).
pub fn configuration_stability(
    model: &Model,
    on: &[bool],
    interval: [f64; 2],
    opts: &StabilityOptions,
) -> Result<ConfigurationStability> {
    configuration_stability_from(model, on, interval, None, opts)
}

/// [`configuration_stability`] started from `start` (a state of the model's layout without
/// energy accumulators, e.g. the orbit of a nearby machine) instead of a settling run; when
/// Newton's method does not converge from it, the settling run's end is tried as well.
pub fn configuration_stability_from(
    model: &Model,
    on: &[bool],
    interval: [f64; 2],
    start: Option<&[f64]>,
    opts: &StabilityOptions,
) -> Result<ConfigurationStability> {
    let n = Layout::with_energy(model, false).len;
    if let Some(x) = start.filter(|x| x.len() == n) {
        let c = stability_with_start(model, on, interval, Some(x.to_vec()), opts)?;
        if c.orbit.is_some() {
            return Ok(c);
        }
    }
    let c = stability_with_start(model, on, interval, None, opts)?;
    if c.orbit.is_some() {
        return Ok(c);
    }
    // No orbit from the schedule's own run: where the averaged theory has a stable state, a
    // settling run started in it (its phases and speed) is tried too, so that "no orbit" is
    // not only a start that fell outside the state's basin.
    let cfg = crate::theory::general::general_configuration(
        model,
        on,
        &crate::theory::general::GeneralOptions::default(),
    );
    let Some(state) = cfg.stable() else {
        return Ok(c);
    };
    let (x, _) = averaged_start(model, on, state, opts)?;
    let mut d = stability_with_start(model, on, interval, Some(x), opts)?;
    if d.orbit.is_some() {
        d.start = format!(
            "the end of a {} s run started in the averaged theory's stable state ({:.3} r/min); the schedule's own run found none: {}",
            opts.settle,
            state.speed_rpm,
            c.no_orbit.as_deref().unwrap_or("")
        );
        Ok(d)
    } else {
        let mut c = c;
        c.no_orbit = Some(format!(
            "{}; from a run started in the averaged theory's stable state ({:.3} r/min) none either: {}",
            c.no_orbit.as_deref().unwrap_or("no periodic orbit"),
            state.speed_rpm,
            d.no_orbit.as_deref().unwrap_or("")
        ));
        Ok(c)
    }
}

/// The state after `opts.settle` s of configuration `on` (its motors on from t = 0), started
/// with the rotors at the averaged theory's `state` (phases phi_1 - phi_k and speed) and the
/// body at rest, and its last analysis window.
fn averaged_start(
    model: &Model,
    on: &[bool],
    state: &crate::theory::general::GeneralSteadyState,
    opts: &StabilityOptions,
) -> Result<(Vec<f64>, crate::analysis::WindowSummary)> {
    let names: Vec<String> = model
        .machine()
        .motors()
        .iter()
        .map(|m| m.name.clone())
        .collect();
    let m = model.variant(
        "started in the averaged theory's stable state, held to settle",
        |s| {
            s.schedule = names
                .iter()
                .zip(on)
                .filter(|(_, &o)| o)
                .map(|(n, _)| crate::spec::SwitchSpec {
                    t: 0.0,
                    motor: n.clone(),
                    action: "on".into(),
                })
                .collect();
            s.duration = opts.settle;
            for (i, r) in s.rotors.iter_mut().enumerate() {
                let phase = if i == 0 {
                    0.0
                } else {
                    state.phases_deg.get(i - 1).copied().unwrap_or(0.0)
                };
                r.initial_angle = Some(-phase.to_radians());
                r.initial_speed = Some(state.omega);
            }
        },
    )?;
    let r = crate::simulate::simulate(&m)?;
    let w = crate::analysis::analyze_windows(&m, &r.trajectory)
        .pop()
        .ok_or_else(|| Error::TheoryNotApplicable("the run has no analysis window".into()))?;
    let n = Layout::with_energy(&m, false).len;
    Ok((r.final_state[..n].to_vec(), w))
}

fn stability_with_start(
    model: &Model,
    on: &[bool],
    interval: [f64; 2],
    given: Option<Vec<f64>>,
    opts: &StabilityOptions,
) -> Result<ConfigurationStability> {
    let mach = model.machine();
    let mut out = ConfigurationStability {
        motors_on: on.to_vec(),
        motors: mach.motors().iter().map(|m| m.name.clone()).collect(),
        motors_on_names: mach
            .motors()
            .iter()
            .zip(on)
            .filter(|(_, &o)| o)
            .map(|(m, _)| m.name.clone())
            .collect(),
        interval,
        orbit: None,
        multipliers: vec![],
        verdict: None,
        no_orbit: None,
        averaged_eigenvalues: vec![],
        start: if given.is_some() {
            "a given state (a neighbouring orbit)".into()
        } else {
            "the end of a settling run of the schedule".into()
        },
        averaged_verdict: String::new(),
        averaged_class: String::new(),
        comparison: String::new(),
        trivial_error: f64::NAN,
        trivial_angle: f64::NAN,
    };
    // The averaged theory's answer, for the comparison.
    let cfg = crate::theory::general::general_configuration(
        model,
        on,
        &crate::theory::general::GeneralOptions::default(),
    );
    out.averaged_verdict = cfg.verdict.clone();
    out.averaged_class = class_of(cfg.stable()).into();

    let dynamics = Dynamics::with_energy(model, false);
    let lay = &dynamics.layout;
    let (start, speeds) = match given {
        Some(x) => {
            let speeds = (0..lay.nr)
                .map(|i| format!("{:.2}", crate::units::rpm(x[lay.omega(i)])))
                .collect::<Vec<_>>()
                .join(", ");
            (x, speeds)
        }
        None => {
            let (start, window) = settled_start(model, interval, opts)?;
            let speeds = window
                .speed_rpm
                .iter()
                .map(|v| format!("{v:.2}"))
                .collect::<Vec<_>>()
                .join(", ");
            if window.running.iter().any(|r| !r) {
                out.no_orbit = Some(format!(
                    "no periodic orbit: not every rotor runs (rotor speeds {speeds} r/min at the end of the settling run)"
                ));
                return Ok(out);
            }
            // A window that is not locked yet but drifts by less than half a turn (a slow
            // phase mode, e.g. near a change of stability: the 5 deg lock rule of the
            // analysis fails while the orbit exists) is still a start for Newton's method; a
            // pair that slips by half a turn or more in the window has no orbit near it.
            let slipping = window.phase_drift_deg.iter().any(|d| d.abs() >= 180.0)
                || (window.synchronized != Some(true) && window.phase_drift_deg.is_empty());
            if slipping {
                out.no_orbit = Some(format!(
                    "no periodic orbit found from this start: the rotors slip at {speeds} r/min"
                ));
                return Ok(out);
            }
            (start, speeds)
        }
    };
    let l = lay;
    let n = l.len;
    let scales = dynamics.nominal_scales();
    let mut flow = Flow::new(&dynamics, on.to_vec());
    // States held at zero: the electrical states of motors that are off.
    let mut held = vec![false; n];
    let mut left_out = vec![];
    for (k, m) in mach.motors().iter().enumerate() {
        if !on[k] {
            for (info, slot) in m
                .params
                .states(m.model)
                .iter()
                .zip(l.motor_states[k].clone())
            {
                held[slot] = true;
                left_out.push(format!("{}.{}", m.name, info.name));
            }
        }
    }
    let mut x0 = start;
    for i in 0..n {
        if held[i] {
            x0[i] = 0.0;
        }
    }
    for i in 0..l.nr {
        x0[l.phi(i)] = x0[l.phi(i)].rem_euclid(2.0 * PI);
    }
    let mean_speed: f64 = (0..l.nr).map(|i| x0[l.omega(i)]).sum::<f64>() / l.nr as f64;
    let mut period = 2.0 * PI / mean_speed;
    // Steps per period: at least min_steps, and 8 per step of an adaptive dop853 run at 1e-10.
    let steps = {
        let mut y = x0.clone();
        let mut d = Dop853::new(1e-10, period / 4.0, 1_000_000);
        d.integrate(&mut flow, 0.0, period, &mut y, &mut |_: &dyn DenseStep| {})?;
        (8 * d.stats().steps as usize).max(opts.min_steps)
    };
    let rows: Vec<usize> = (0..n).filter(|&i| !held[i]).collect();
    let free: Vec<usize> = rows.iter().copied().filter(|&i| i != l.phi(0)).collect();
    let advance = |i: usize| {
        if (l.phi(0)..l.phi(0) + l.nr).contains(&i) {
            2.0 * PI
        } else {
            0.0
        }
    };
    let residual_of = |x: &[f64], y: &[f64]| -> Vec<f64> {
        rows.iter().map(|&i| y[i] - x[i] - advance(i)).collect()
    };
    let scaled_norm = |r: &[f64]| {
        rows.iter()
            .zip(r)
            .map(|(&i, v)| (v / scales[i]).abs())
            .fold(0.0, f64::max)
    };
    // Derivative of the period map at (x, T) along the states `cols`: central differences,
    // or forward differences from y = y(T; x) when `forward` holds y (Newton's Jacobian needs
    // no more; the monodromy is central).
    let jacobian = |flow: &mut Flow,
                    x: &[f64],
                    t: f64,
                    cols: &[usize],
                    forward: Option<&[f64]>|
     -> Result<Vec<f64>> {
        let m = rows.len();
        let mut jac = vec![0.0; m * cols.len()];
        for (c, &j) in cols.iter().enumerate() {
            let h = opts.fd_step * scales[j];
            let mut xp = x.to_vec();
            xp[j] += h;
            let yp = flow.period_map(&xp, t, steps)?;
            let (ym, div) = match forward {
                Some(y) => (y.to_vec(), h),
                None => {
                    let mut xm = x.to_vec();
                    xm[j] -= h;
                    (flow.period_map(&xm, t, steps)?, 2.0 * h)
                }
            };
            for (r, &i) in rows.iter().enumerate() {
                jac[r * cols.len() + c] = (yp[i] - ym[i]) / div;
            }
        }
        Ok(jac)
    };
    let mut y = flow.period_map(&x0, period, steps)?;
    let mut res = residual_of(&x0, &y);
    let mut norm = scaled_norm(&res);
    let mut jac: Option<Vec<f64>> = None;
    let mut iterations = 0;
    while norm > opts.tolerance && iterations < opts.max_iterations {
        iterations += 1;
        let fresh = jac.is_none();
        let a = match &jac {
            Some(a) => a.clone(),
            None => {
                // [dy/dx0 - I | f(y(T))] on the free states and T.
                let d = jacobian(&mut flow, &x0, period, &free, Some(&y))?;
                let fy = flow.f(&y);
                let m = rows.len();
                let mut a = vec![0.0; m * m];
                for r in 0..m {
                    for c in 0..free.len() {
                        a[r * m + c] =
                            d[r * free.len() + c] - if rows[r] == free[c] { 1.0 } else { 0.0 };
                    }
                    a[r * m + m - 1] = fy[rows[r]];
                }
                jac = Some(a.clone());
                a
            }
        };
        let m = rows.len();
        let mut dx: Vec<f64> = res.iter().map(|v| -v).collect();
        if !solve(a, m, &mut dx) {
            break;
        }
        // The full step; with a fresh Jacobian, halved until the residual falls (a damped
        // Newton step: from a start far along a slow phase mode the full step overshoots).
        let mut accepted = None;
        let mut lambda = 1.0;
        for _ in 0..if fresh { 8 } else { 1 } {
            let mut xt = x0.clone();
            for (c, &j) in free.iter().enumerate() {
                xt[j] += lambda * dx[c];
            }
            let tt = period + lambda * dx[m - 1];
            if tt.is_finite() && tt > 0.0 {
                let yt = flow.period_map(&xt, tt, steps)?;
                let rt = residual_of(&xt, &yt);
                let nt = scaled_norm(&rt);
                if nt.is_finite() && nt < norm {
                    accepted = Some((xt, tt, yt, rt, nt));
                    break;
                }
            }
            lambda *= 0.5;
        }
        let Some((xt, tt, yt, rt, nt)) = accepted else {
            if fresh {
                break;
            }
            // The chord iteration stalls: rebuild the Jacobian.
            jac = None;
            continue;
        };
        if nt > 0.5 * norm {
            // Slow progress: a fresh Jacobian for the next step.
            jac = None;
        }
        x0 = xt;
        period = tt;
        y = yt;
        res = rt;
        norm = nt;
    }
    if norm > opts.tolerance {
        out.no_orbit = Some(format!(
            "no periodic orbit found from this start: Newton shooting stopped at a scaled residual of {norm:.2e} after {iterations} iterations (the rotors ran at {speeds} r/min)"
        ));
        return Ok(out);
    }
    let omega = 2.0 * PI / period;
    // Monodromy over every non-held state (rotor 1's angle included).
    let mono = jacobian(&mut flow, &x0, period, &rows, None)?;
    let m = rows.len();
    let fx = flow.f(&x0);
    let eig = crate::linalg::eigenvalues(&mono, m);
    // Each multiplier's eigenvector and its names as each kind of mode.
    let vectors: Vec<Vec<(f64, f64)>> = eig
        .iter()
        .map(|&(re, im)| crate::linalg::eigenvector(&mono, m, (re, im)).unwrap_or_default())
        .collect();
    let mut named: Vec<[String; 3]> = vec![];
    let mut multipliers: Vec<Multiplier> = eig
        .iter()
        .zip(&vectors)
        .map(|(&(re, im), v)| {
            let modulus = re.hypot(im);
            let (weights, names) = classify(model, l, &rows, &scales, v);
            let mu = Multiplier {
                mu: [re, im],
                modulus,
                rate: modulus.ln() / period,
                frequency: im.atan2(re) / period,
                kind: ModeKind::Body,
                mode: names[0].clone(),
                weights,
                averaged: None,
            };
            named.push(names);
            mu
        })
        .collect();
    // The trivial multiplier: the rotor multiplier nearest 1 (its eigenvector is f(x0)).
    let trivial = multipliers
        .iter()
        .enumerate()
        .filter(|(_, mu)| mu.mu[1] == 0.0)
        .min_by(|a, b| (a.1.mu[0] - 1.0).abs().total_cmp(&(b.1.mu[0] - 1.0).abs()))
        .map(|(i, _)| i);
    if let Some(t) = trivial {
        let along = alignment(&vectors[t], &rows, &fx, &scales);
        out.trivial_error = (multipliers[t].mu[0] - 1.0).abs();
        multipliers[t].kind = ModeKind::AlongOrbit;
        multipliers[t].mode = "along the orbit (trivial)".into();
        out.trivial_angle = (1.0 - along * along).max(0.0).sqrt();
    }
    // The modes by count: as many electrical modes as there are electrical states (the
    // multipliers with the largest electrical share), 2N - 1 rotor modes (of the rest, the
    // largest rotor share: the 2N rotor states less the trivial direction), the body's 2 n_b
    // the rest. A share threshold alone would not do: a synchronization mode carries the body's
    // response along and may have most of its scaled weight there.
    let n_elec = rows.iter().filter(|&&i| i >= 2 * l.nb + 2 * l.nr).count();
    let n_rot = (2 * l.nr).saturating_sub(1);
    let mut rest: Vec<usize> = (0..multipliers.len())
        .filter(|&i| Some(i) != trivial)
        .collect();
    rest.sort_by(|&a, &b| multipliers[b].weights[2].total_cmp(&multipliers[a].weights[2]));
    for &i in rest.iter().take(n_elec) {
        multipliers[i].kind = ModeKind::Electrical;
        multipliers[i].mode = named[i][2].clone();
    }
    let mut rest: Vec<usize> = rest.into_iter().skip(n_elec).collect();
    rest.sort_by(|&a, &b| multipliers[b].weights[1].total_cmp(&multipliers[a].weights[1]));
    for &i in rest.iter().take(n_rot) {
        multipliers[i].kind = ModeKind::Rotors;
        multipliers[i].mode = named[i][1].clone();
    }
    multipliers.sort_by(|a, b| b.modulus.total_cmp(&a.modulus));
    let dominant = multipliers
        .iter()
        .find(|mu| mu.kind != ModeKind::AlongOrbit)
        .cloned();
    let phases_deg = (1..l.nr)
        .map(|k| crate::units::wrap_360((x0[l.phi(0)] - x0[l.phi(k)]).to_degrees()))
        .collect();
    out.orbit = Some(Orbit {
        period,
        omega,
        speed_rpm: crate::units::rpm(omega),
        phases_deg,
        pairs: crate::analysis::pair_labels(l.nr),
        state_names: state_names(model, l),
        state: x0,
        residual: norm,
        iterations,
        steps_per_period: steps,
        left_out,
    });
    if let Some(d) = dominant {
        let class = if d.modulus > 1.0 + opts.marginal {
            "unstable"
        } else if d.modulus < 1.0 - opts.marginal {
            "stable"
        } else {
            "marginal"
        };
        let time = (2.0f64).ln() / d.rate.abs();
        let text = match class {
            "unstable" => format!(
                "unstable: the {} mode grows at {:.4}/s (doubles in {:.3} s), |mu| = {:.6}",
                d.mode, d.rate, time, d.modulus
            ),
            "stable" => format!(
                "stable: every multiplier but the trivial one inside the unit circle; the slowest, {} mode, decays at {:.4}/s (halves in {:.3} s), |mu| = {:.6}",
                d.mode, d.rate, time, d.modulus
            ),
            _ => format!(
                "marginal: the {} mode has |mu| = {:.8}, within {:e} of 1",
                d.mode, d.modulus, opts.marginal
            ),
        };
        out.verdict = Some(Verdict {
            class: class.into(),
            dominant_modulus: d.modulus,
            dominant_rate: d.rate,
            dominant_mode: d.mode.clone(),
            doubling_or_halving_time: time,
            text,
        });
    }
    out.multipliers = multipliers;
    // The averaged theory's state nearest the orbit (phases, then speed).
    let averaged = out
        .orbit
        .as_ref()
        .and_then(|o| nearest_state(&cfg.steady_states, o.speed_rpm, &o.phases_deg));
    out.averaged_class = class_of(averaged).into();
    out.comparison = match (averaged, &out.verdict) {
        (Some(s), Some(v)) => {
            out.averaged_eigenvalues = s.eigenvalues.clone();
            // Pair the rotor modes with the averaged eigenvalues in order of decreasing real
            // part (the multipliers are in order of decreasing modulus, the same order), a
            // complex pair with the pair of the same sign of the imaginary part.
            let mut avg = s.eigenvalues.clone();
            avg.sort_by(|a, b| b[0].total_cmp(&a[0]).then(b[1].total_cmp(&a[1])));
            let mut next = avg.into_iter();
            for mu in out
                .multipliers
                .iter_mut()
                .filter(|mu| mu.kind == ModeKind::Rotors)
            {
                mu.averaged = next.next();
            }
            let theory_stable = s.stable;
            let exact_stable = v.class == "stable";
            match (theory_stable, exact_stable) {
                (true, true) => "agree: both stable".to_string(),
                (false, false) if v.class == "unstable" => {
                    "agree: both unstable".to_string()
                }
                (true, false) => format!(
                    "DISAGREE: the averaged theory calls the state at {:.3} r/min stable, the full model is {} ({})",
                    s.speed_rpm, v.class, v.dominant_mode
                ),
                (false, true) => format!(
                    "DISAGREE: the averaged theory calls the state at {:.3} r/min unstable, the full model keeps it (stable)",
                    s.speed_rpm
                ),
                _ => format!(
                    "the averaged theory calls the state at {:.3} r/min unstable; the full model is marginal",
                    s.speed_rpm
                ),
            }
        }
        (None, Some(v)) => format!(
            "the averaged theory finds no steady state near {:.3} r/min; the full model's orbit is {}",
            crate::units::rpm(omega),
            v.class
        ),
        _ => String::new(),
    };
    Ok(out)
}

/// One point of a continuation.
#[derive(Debug, Clone, Serialize)]
pub struct ContinuationPoint {
    /// The parameter's value.
    pub value: f64,
    /// Whether the point was added by the bisection of a change of stability.
    pub bisection: bool,
    /// The exact stability there.
    pub stability: ConfigurationStability,
}

/// A change of the verdict between two parameter values.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityChange {
    /// Which verdict changes: "exact" or "averaged".
    pub which: String,
    /// The bracket after bisection, [below, above].
    pub bracket: [f64; 2],
    /// The verdicts at the two ends.
    pub from: String,
    /// The verdict at the other end.
    pub to: String,
}

/// The orbit of one configuration followed along a parameter.
#[derive(Debug, Clone, Serialize)]
pub struct Continuation {
    /// The configuration.
    pub motors_on: Vec<bool>,
    /// The points by increasing parameter value (bisection points included).
    pub points: Vec<ContinuationPoint>,
    /// Every change of the exact or the averaged verdict, bracketed to `tolerance`.
    pub changes: Vec<StabilityChange>,
    /// Width of the brackets, in the parameter's unit.
    pub tolerance: f64,
}

fn exact_class(c: &ConfigurationStability) -> String {
    c.verdict
        .as_ref()
        .map(|v| v.class.clone())
        .unwrap_or_else(|| "no orbit".into())
}

/// The averaged theory's steady state nearest an orbit: by phase differences first (deg,
/// modulo 360), then by speed (r/min): near a change of stability several states branch off
/// at almost the same speed.
fn nearest_state<'a>(
    states: &'a [crate::theory::general::GeneralSteadyState],
    speed_rpm: f64,
    phases_deg: &[f64],
) -> Option<&'a crate::theory::general::GeneralSteadyState> {
    let distance = |s: &crate::theory::general::GeneralSteadyState| {
        let dp: f64 = s
            .phases_deg
            .iter()
            .zip(phases_deg)
            .map(|(a, b)| crate::units::wrap_pm180(a - b).abs())
            .sum();
        dp + (s.speed_rpm - speed_rpm).abs()
    };
    states
        .iter()
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
}

fn averaged_class(model: &Model, on: &[bool], orbit: Option<(f64, Vec<f64>)>) -> String {
    let cfg = crate::theory::general::general_configuration(
        model,
        on,
        &crate::theory::general::GeneralOptions::default(),
    );
    let near = match &orbit {
        Some((rpm, phases)) => nearest_state(&cfg.steady_states, *rpm, phases),
        None => cfg.stable(),
    };
    class_of(near).into()
}

/// The averaged theory's class of one of its states (or of none).
fn class_of(state: Option<&crate::theory::general::GeneralSteadyState>) -> &'static str {
    match state {
        Some(s) if s.stable => "stable",
        Some(_) => "unstable",
        None => "no state",
    }
}

/// How the exact verdict and the averaged theory's compare, as a category (the sweep's
/// `w<k>_exact_agreement` column and map; docs/stability.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agreement {
    /// Both have a stable state there.
    BothStable,
    /// Neither has a stable state (the full model's orbit unstable or absent; the averaged
    /// state unstable or absent).
    NeitherStable,
    /// The averaged theory has a stable state; the full model's is unstable or there is no
    /// orbit.
    AveragedOnly,
    /// The full model's orbit is stable; the averaged theory's nearest state is unstable or
    /// absent.
    ExactOnly,
    /// The full model's orbit is marginal (a multiplier within the tolerance of the unit
    /// circle): no verdict to compare.
    Marginal,
}

impl Agreement {
    /// The label written in tables: `both_stable`, `neither_stable`, `averaged_only`,
    /// `exact_only`, `marginal`.
    pub fn label(self) -> &'static str {
        match self {
            Agreement::BothStable => "both_stable",
            Agreement::NeitherStable => "neither_stable",
            Agreement::AveragedOnly => "averaged_only",
            Agreement::ExactOnly => "exact_only",
            Agreement::Marginal => "marginal",
        }
    }

    /// Whether the two verdicts agree (`None` for a marginal orbit).
    pub fn agree(self) -> Option<bool> {
        match self {
            Agreement::BothStable | Agreement::NeitherStable => Some(true),
            Agreement::AveragedOnly | Agreement::ExactOnly => Some(false),
            Agreement::Marginal => None,
        }
    }
}

impl ConfigurationStability {
    /// `stable`, `unstable` or `marginal` (the exact verdict), or `no orbit`.
    pub fn exact_class(&self) -> &str {
        self.verdict
            .as_ref()
            .map_or("no orbit", |v| v.class.as_str())
    }

    /// The exact verdict against the averaged theory's ([`Agreement`]).
    pub fn agreement(&self) -> Agreement {
        let averaged = self.averaged_class == "stable";
        match self.exact_class() {
            "marginal" => Agreement::Marginal,
            "stable" if averaged => Agreement::BothStable,
            "stable" => Agreement::ExactOnly,
            _ if averaged => Agreement::AveragedOnly,
            _ => Agreement::NeitherStable,
        }
    }
}

/// Follows the orbit of configuration `on` (started at the end of the schedule's `interval`)
/// along the parameter values `values` (increasing), each orbit the start of the next, with
/// the machine at value v built by `make(v)`; brackets every change of the exact verdict and
/// of the averaged theory's (its state nearest the orbit's speed) by bisection to
/// `tolerance`.
pub fn continuation(
    make: &dyn Fn(f64) -> Result<Model>,
    on: &[bool],
    interval: [f64; 2],
    values: &[f64],
    tolerance: f64,
    opts: &StabilityOptions,
) -> Result<Continuation> {
    let mut points: Vec<ContinuationPoint> = vec![];
    let mut prev: Option<Vec<f64>> = None;
    for &v in values {
        let m = make(v)?;
        let st = configuration_stability_from(&m, on, interval, prev.as_deref(), opts)?;
        prev = st.orbit.as_ref().map(|o| o.state.clone()).or(prev);
        points.push(ContinuationPoint {
            value: v,
            bisection: false,
            stability: st,
        });
    }
    // A backward pass: a point without an orbit retried from its right neighbour's orbit (an
    // orbit that exists may be unreachable from the left one, or from a settling run whose
    // transient falls out of its basin).
    for k in (0..points.len().saturating_sub(1)).rev() {
        if points[k].stability.orbit.is_none() {
            if let Some(x) = points[k + 1]
                .stability
                .orbit
                .as_ref()
                .map(|o| o.state.clone())
            {
                let m = make(points[k].value)?;
                let st = stability_with_start(&m, on, interval, Some(x), opts)?;
                if st.orbit.is_some() {
                    points[k].stability = st;
                }
            }
        }
    }
    let mut changes = vec![];
    let n = points.len();
    for k in 0..n.saturating_sub(1) {
        // The exact verdict.
        let (ca, cb) = (
            exact_class(&points[k].stability),
            exact_class(&points[k + 1].stability),
        );
        if ca != cb {
            let (mut lo, mut hi) = (points[k].value, points[k + 1].value);
            let orbit_of = |c: &ConfigurationStability| c.orbit.as_ref().map(|o| o.state.clone());
            let mut start_lo = orbit_of(&points[k].stability);
            let mut start_hi = orbit_of(&points[k + 1].stability);
            while (hi - lo).abs() > tolerance {
                let mid = 0.5 * (lo + hi);
                let m = make(mid)?;
                // From the nearer orbits on both sides, then from a settling run.
                let mut st = None;
                for x in [&start_lo, &start_hi].into_iter().flatten() {
                    let c = stability_with_start(&m, on, interval, Some(x.clone()), opts)?;
                    if c.orbit.is_some() {
                        st = Some(c);
                        break;
                    }
                }
                let st = match st {
                    Some(c) => c,
                    None => stability_with_start(&m, on, interval, None, opts)?,
                };
                let cm = exact_class(&st);
                if cm == ca {
                    lo = mid;
                    start_lo = orbit_of(&st).or(start_lo);
                } else {
                    hi = mid;
                    start_hi = orbit_of(&st).or(start_hi);
                }
                points.push(ContinuationPoint {
                    value: mid,
                    bisection: true,
                    stability: st,
                });
            }
            changes.push(StabilityChange {
                which: "exact".into(),
                bracket: [lo.min(hi), lo.max(hi)],
                from: ca,
                to: cb,
            });
        }
        // The averaged theory's verdict (cheap: bisected without orbits).
        let omega = |p: &ContinuationPoint| {
            p.stability
                .orbit
                .as_ref()
                .map(|o| (o.speed_rpm, o.phases_deg.clone()))
        };
        let (ma, mb) = (make(points[k].value)?, make(points[k + 1].value)?);
        let (aa, ab) = (
            averaged_class(&ma, on, omega(&points[k])),
            averaged_class(&mb, on, omega(&points[k + 1])),
        );
        if aa != ab {
            let w = omega(&points[k]).or(omega(&points[k + 1]));
            let (mut lo, mut hi) = (points[k].value, points[k + 1].value);
            while (hi - lo).abs() > tolerance {
                let mid = 0.5 * (lo + hi);
                if averaged_class(&make(mid)?, on, w.clone()) == aa {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            changes.push(StabilityChange {
                which: "averaged".into(),
                bracket: [lo.min(hi), lo.max(hi)],
                from: aa,
                to: ab,
            });
        }
    }
    points.sort_by(|a, b| a.value.total_cmp(&b.value));
    Ok(Continuation {
        motors_on: on.to_vec(),
        points,
        changes,
        tolerance,
    })
}

/// The scaled weight shares of an eigenvector in the body, the rotors and the motors, and its
/// name as each kind of mode: the body's DOFs, the rotors and the motors carrying at least a
/// tenth of that part's weight.
fn classify(
    model: &Model,
    l: &Layout,
    rows: &[usize],
    scales: &[f64],
    v: &[(f64, f64)],
) -> ([f64; 3], [String; 3]) {
    if v.len() != rows.len() {
        let u = "unidentified".to_string();
        return ([f64::NAN; 3], [u.clone(), u.clone(), u]);
    }
    let body_end = 2 * l.nb;
    let rotor_end = 2 * l.nb + 2 * l.nr;
    let w: Vec<f64> = rows
        .iter()
        .zip(v)
        .map(|(&i, z)| (z.0 * z.0 + z.1 * z.1) / (scales[i] * scales[i]))
        .collect();
    let total: f64 = w.iter().sum::<f64>().max(1e-300);
    let sum_of = |pred: &dyn Fn(usize) -> bool| {
        rows.iter()
            .zip(&w)
            .filter(|(&i, _)| pred(i))
            .map(|(_, x)| x)
            .sum::<f64>()
    };
    let weights = [
        sum_of(&|i| i < body_end) / total,
        sum_of(&|i| (body_end..rotor_end).contains(&i)) / total,
        sum_of(&|i| i >= rotor_end) / total,
    ];
    let carriers = |per: &[f64], names: &[String]| -> String {
        let top = per.iter().copied().fold(0.0, f64::max);
        per.iter()
            .zip(names)
            .filter(|(&x, _)| x > 0.0 && x >= 0.1 * top)
            .map(|(_, n)| n.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mach = model.machine();
    let body_per: Vec<f64> = (0..l.nb)
        .map(|j| sum_of(&|i| i == l.q(j) || i == l.qd(j)))
        .collect();
    let body_names: Vec<String> = mach
        .body()
        .dofs
        .iter()
        .map(|d| d.name().to_string())
        .collect();
    let rotor_per: Vec<f64> = (0..l.nr)
        .map(|k| sum_of(&|i| i == l.phi(k) || i == l.omega(k)))
        .collect();
    let rotor_names: Vec<String> = (1..=l.nr).map(|k| k.to_string()).collect();
    let motor_per: Vec<f64> = l
        .motor_states
        .iter()
        .map(|r| sum_of(&|i| r.contains(&i)))
        .collect();
    let motor_names: Vec<String> = mach.motors().iter().map(|m| m.name.clone()).collect();
    (
        weights,
        [
            format!("body ({})", carriers(&body_per, &body_names)),
            format!(
                "rotors {} (phases and speeds)",
                carriers(&rotor_per, &rotor_names)
            ),
            format!("electrical ({})", carriers(&motor_per, &motor_names)),
        ],
    )
}

/// |cos| of the angle between an eigenvector `v` (on `rows`) and f(x0), both scaled.
fn alignment(v: &[(f64, f64)], rows: &[usize], fx: &[f64], scales: &[f64]) -> f64 {
    if v.len() != rows.len() {
        return 0.0;
    }
    let f: Vec<f64> = rows.iter().map(|&i| fx[i] / scales[i]).collect();
    let vs: Vec<f64> = rows.iter().zip(v).map(|(&i, z)| z.0 / scales[i]).collect();
    let dot: f64 = f.iter().zip(&vs).map(|(a, b)| a * b).sum();
    let nf = f.iter().map(|a| a * a).sum::<f64>().sqrt();
    let nv = vs.iter().map(|a| a * a).sum::<f64>().sqrt();
    (dot / (nf * nv).max(1e-300)).abs()
}

/// Gaussian elimination with partial pivoting: a x = b (a: n x n row-major), b overwritten;
/// false when singular.
fn solve(mut a: Vec<f64>, n: usize, b: &mut [f64]) -> bool {
    for col in 0..n {
        let p = (col..n)
            .max_by(|&x, &y| a[x * n + col].abs().total_cmp(&a[y * n + col].abs()))
            .unwrap_or(col);
        let piv = a[p * n + col];
        if piv == 0.0 || !piv.is_finite() {
            return false;
        }
        if p != col {
            for c in 0..n {
                a.swap(p * n + c, col * n + c);
            }
            b.swap(p, col);
        }
        for r in col + 1..n {
            let f = a[r * n + col] / piv;
            for c in col..n {
                a[r * n + c] -= f * a[col * n + c];
            }
            b[r] -= f * b[col];
        }
    }
    for r in (0..n).rev() {
        let mut s = b[r];
        for c in r + 1..n {
            s -= a[r * n + c] * b[c];
        }
        b[r] = s / a[r * n + r];
    }
    b.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A decay rate predicted by Floquet is seen in a simulation by another integrator: the
    /// orbit of paper-fig9 (both motors on) perturbed along the eigenvector of its slowest
    /// rotor mode, integrated with dop853 at rtol 1e-11 beside the unperturbed orbit; the
    /// deviation of the phase difference decays at the mode's rate (within 10 %).
    #[test]
    fn the_slowest_rotor_modes_decay_is_seen_in_a_simulation() {
        let m = crate::scenarios::builtin("paper-fig9")
            .unwrap()
            .validate()
            .unwrap();
        let opts = StabilityOptions::default();
        let on = [true, true];
        let c = configuration_stability(&m, &on, [3.0, 30.0], &opts).unwrap();
        let orbit = c.orbit.as_ref().expect("an orbit");
        let mode = c
            .multipliers
            .iter()
            .find(|mu| mu.kind == ModeKind::Rotors && mu.mu[1] == 0.0)
            .expect("a real rotor mode");
        // Rebuild the monodromy's eigenvector of this multiplier.
        let dynamics = Dynamics::with_energy(&m, false);
        let l = dynamics.layout.clone();
        let scales = dynamics.nominal_scales();
        let mut flow = Flow::new(&dynamics, on.to_vec());
        let n = l.len;
        let steps = orbit.steps_per_period;
        let mut mono = vec![0.0; n * n];
        for j in 0..n {
            let h = opts.fd_step * scales[j];
            let mut xp = orbit.state.clone();
            xp[j] += h;
            let mut xm = orbit.state.clone();
            xm[j] -= h;
            let yp = flow.period_map(&xp, orbit.period, steps).unwrap();
            let ym = flow.period_map(&xm, orbit.period, steps).unwrap();
            for i in 0..n {
                mono[i * n + j] = (yp[i] - ym[i]) / (2.0 * h);
            }
        }
        let v = crate::linalg::eigenvector(&mono, n, (mode.mu[0], mode.mu[1])).unwrap();
        // Scale the perturbation to 1e-3 rad in the phase difference.
        let dphi = v[l.phi(0)].0 - v[l.phi(1)].0;
        let eps = 1e-3 / dphi;
        let perturbed: Vec<f64> = orbit
            .state
            .iter()
            .zip(&v)
            .map(|(x, z)| x + eps * z.0)
            .collect();
        let mut run = |y0: &[f64], t: f64| {
            let mut y = y0.to_vec();
            let mut d = Dop853::new(1e-11, 0.01, 10_000_000);
            d.integrate(&mut flow, 0.0, t, &mut y, &mut |_: &dyn DenseStep| {})
                .unwrap();
            y
        };
        let dev = |y0: &[f64], y1: &[f64]| {
            ((y1[l.phi(0)] - y1[l.phi(1)]) - (y0[l.phi(0)] - y0[l.phi(1)])).abs()
        };
        let (t0, t1) = (0.1, 0.5);
        let (a0, b0) = (run(&orbit.state, t0), run(&perturbed, t0));
        let (a1, b1) = (run(&orbit.state, t1), run(&perturbed, t1));
        let seen = (dev(&a1, &b1) / dev(&a0, &b0)).ln() / (t1 - t0);
        println!("Floquet rate {:.4}/s, seen {seen:.4}/s", mode.rate);
        assert!(
            ((seen - mode.rate) / mode.rate).abs() < 0.1,
            "Floquet {} against the simulation's {seen}",
            mode.rate
        );
    }

    /// A case where the two verdicts differ: the paper's rig with a very lightly damped body in
    /// x (f_x = 5 N s/m instead of 270). The averaged theory, which freezes the body's free
    /// vibration, keeps the anti-phase state stable; the full model's Floquet multipliers say
    /// the body's x mode grows (a weak negative damping from the rotors and the motors). A long
    /// simulation by another integrator sides with Floquet: the orbit perturbed by 10 um in x,
    /// beside the unperturbed one (dop853 at rtol 1e-10), separates at the Floquet rate (within
    /// 10 %), sampled once per period (a Poincare section) 60 s apart after 30 s.
    #[test]
    fn a_growing_body_mode_the_averaged_theory_cannot_see_is_seen_in_a_long_simulation() {
        let mut spec = crate::scenarios::builtin("paper-fig9").unwrap();
        spec.body.damping.as_mut().unwrap().x = Some(5.0);
        let m = spec.validate().unwrap();
        let opts = StabilityOptions::default();
        let on = [true, true];
        let c = configuration_stability(&m, &on, [3.0, 30.0], &opts).unwrap();
        let v = c.verdict.as_ref().expect("an orbit");
        println!("{}; averaged: {}", v.text, c.averaged_class);
        assert_eq!(v.class, "unstable");
        assert_eq!(v.dominant_mode, "body (x)");
        assert_eq!(c.averaged_class, "stable");
        assert_eq!(c.agreement(), Agreement::AveragedOnly);
        let orbit = c.orbit.as_ref().unwrap();
        let dynamics = Dynamics::with_energy(&m, false);
        let mut flow = Flow::new(&dynamics, on.to_vec());
        let mut perturbed = orbit.state.clone();
        perturbed[0] += 1e-5;
        // Both integrated period by period; the x deviation at each whole period (a Poincare
        // section), its envelope the largest value over blocks of 5 s (the deviation turns by
        // arg mu per period, many turns per block).
        let step = |y: &mut Vec<f64>, flow: &mut Flow| {
            let mut d = Dop853::new(1e-10, 0.01, 10_000_000);
            d.integrate(flow, 0.0, orbit.period, y, &mut |_: &dyn DenseStep| {})
                .unwrap();
        };
        let (mut a, mut b) = (orbit.state.clone(), perturbed);
        let per_block = (5.0 / orbit.period).round() as usize;
        let mut envelope = vec![];
        let mut block_max = 0.0f64;
        for k in 1..=18 * per_block {
            step(&mut a, &mut flow);
            step(&mut b, &mut flow);
            block_max = block_max.max((b[0] - a[0]).abs());
            if k % per_block == 0 {
                envelope.push(block_max);
                block_max = 0.0;
            }
        }
        // Blocks 7 (30-35 s) and 18 (85-90 s), 11 blocks apart.
        let (d0, d1) = (envelope[6], envelope[17]);
        let seen = (d1 / d0).ln() / (11.0 * per_block as f64 * orbit.period);
        println!(
            "Floquet rate {:.5}/s, seen {seen:.5}/s (envelope {d0:.3e} -> {d1:.3e} m; blocks {envelope:?})",
            v.dominant_rate
        );
        assert!(seen > 0.0, "the deviation must grow: {d0} -> {d1}");
        assert!(
            ((seen - v.dominant_rate) / v.dominant_rate).abs() < 0.1,
            "Floquet {} against the simulation's {seen}",
            v.dominant_rate
        );
    }
}
