//! Induction motors as engineers know them: nameplate or catalogue data (`[motor.nameplate]`),
//! the equivalent circuit fitted to it, the motor's rating, and how well a circuit meets each
//! given figure. The method and its assumptions are in docs/motors.md; in short:
//!
//! - the per-phase T-equivalent circuit (R_s, X_ls, X_m, X_lr, R_r/s) of the equivalent star,
//!   U = U_line / sqrt(3), I = line current, at the rated frequency; X_ls = X_lr = X_l
//!   (IEEE Std 112 and IEC 60034-28 use the same split for design A/N machines);
//! - the circuit has no iron-loss resistance and the model no friction inside the motor: every
//!   loss P_in - P_out except the rotor copper loss is booked in R_s, so the circuit's
//!   electromagnetic torque at rated speed is the rated shaft torque P_out / omega_n and its
//!   efficiency is the rated one;
//! - the rated point is met exactly: speed, output, power factor and efficiency, with the
//!   input current I = P_out / (3 U pf eta) (the given current differs from it by the
//!   nameplate's own rounding, which validation bounds by [`CONSISTENCY_TOLERANCE`]);
//! - that leaves a one-parameter family of circuits (the leakage reactance X_l, eqs. M1–M5 of
//!   docs/motors.md), in which X_l is chosen to meet the given starting-torque,
//!   starting-current and breakdown-torque ratios in the least-squares sense (relative errors);
//!   without any of them a breakdown torque ratio of [`DEFAULT_BREAKDOWN_RATIO`] is assumed.
//!
//! The figures of the fitted (or of a given) circuit are computed from the model itself
//! ([`InductionParams::steady_state`], the dq model's steady state, which is eq. 18).

use super::induction::InductionParams;
use super::Check;
use crate::provenance::Source;
use crate::spec::{MotorSpec, NameplateSpec, INDUCTION_CIRCUIT_FIELDS};
use serde::Serialize;
use std::f64::consts::PI;

/// Largest accepted relative difference between the given rated current and the current of the
/// other rated figures, P_out / (sqrt(3) U pf eta): the rounding of a catalogue's figures.
pub const CONSISTENCY_TOLERANCE: f64 = 0.05;

/// Breakdown torque ratio assumed when a nameplate gives none of the three ratios (typical of
/// IEC 4-pole motors of 0.75 to 7.5 kW: 2.3 to 3.5; IEC 60034-12 design N requires >= 1.6).
pub const DEFAULT_BREAKDOWN_RATIO: f64 = 2.5;

/// Tolerance stated for the rated figures that the fit meets by construction (speed at rated
/// torque, output at rated speed, power factor, efficiency): relative.
pub const EXACT_TOLERANCE: f64 = 1e-6;

/// A motor's nameplate, checked, in SI (speeds in rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Nameplate {
    /// Rated mechanical output at the shaft P_n, W.
    pub rated_power: f64,
    /// Rated line-to-line RMS voltage, V.
    pub voltage: f64,
    /// Rated frequency f_n, Hz.
    pub frequency: f64,
    /// Pole pairs n_p.
    pub pole_pairs: f64,
    /// Rated speed omega_n, rad/s.
    pub rated_speed: f64,
    /// Rated line current (RMS), A.
    pub rated_current: f64,
    /// Rated power factor (when given).
    pub power_factor: Option<f64>,
    /// Rated efficiency (when given).
    pub efficiency: Option<f64>,
    /// Starting torque / rated torque (when given).
    pub starting_torque_ratio: Option<f64>,
    /// Starting current / rated current (when given).
    pub starting_current_ratio: Option<f64>,
    /// Breakdown torque / rated torque (when given).
    pub breakdown_torque_ratio: Option<f64>,
}

/// The rating of a motor, for checks of overload against it: rated output, torque, current and
/// speed. [`crate::model::Motor::rating`] exposes it; the verdict is left to its users.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rating {
    /// Rated mechanical output P_n, W.
    pub power: f64,
    /// Rated torque T_n = P_n / omega_n, N m.
    pub torque: f64,
    /// Rated current, RMS per phase of the equivalent star (= line current), A: the quantity
    /// the simulation reports as `current_<motor>_a`.
    pub current: f64,
    /// Rated speed omega_n, rad/s.
    pub speed: f64,
    /// Rated line-to-line voltage, V.
    pub voltage: f64,
    /// Rated frequency, Hz.
    pub frequency: f64,
}

impl Rating {
    /// Rated speed in r/min.
    pub fn speed_rpm(&self) -> f64 {
        self.speed * 30.0 / PI
    }
}

impl Nameplate {
    /// Synchronous speed 2 pi f_n / n_p, rad/s.
    pub fn synchronous_speed(&self) -> f64 {
        2.0 * PI * self.frequency / self.pole_pairs
    }
    /// Rated slip s_n = 1 - omega_n / omega_sync.
    pub fn rated_slip(&self) -> f64 {
        1.0 - self.rated_speed / self.synchronous_speed()
    }
    /// Rated torque P_n / omega_n, N m.
    pub fn rated_torque(&self) -> f64 {
        self.rated_power / self.rated_speed
    }
    /// Phase voltage of the equivalent star, U_line / sqrt(3), V.
    pub fn phase_voltage(&self) -> f64 {
        self.voltage / 3f64.sqrt()
    }
    /// The rating.
    pub fn rating(&self) -> Rating {
        Rating {
            power: self.rated_power,
            torque: self.rated_torque(),
            current: self.rated_current,
            speed: self.rated_speed,
            voltage: self.voltage,
            frequency: self.frequency,
        }
    }
}

/// One figure of a nameplate beside the model's value.
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    /// The nameplate field (`rated_speed_rpm`, `rated_current`, ...).
    pub name: &'static str,
    /// Its unit (empty: a ratio).
    pub unit: &'static str,
    /// The nameplate's value (`None`: not given; the model's value is shown alone).
    pub given: Option<f64>,
    /// The model's value (how it is computed: docs/motors.md §3).
    pub model: f64,
    /// model / given - 1.
    pub relative_error: Option<f64>,
}

/// What a `[motor.nameplate]` gave: the nameplate, whether the circuit was fitted to it, the
/// fitted leakage reactance, and every figure against the model.
#[derive(Debug, Clone, Serialize)]
pub struct NameplateReport {
    /// The checked nameplate.
    pub nameplate: Nameplate,
    /// The rating it gives.
    pub rating: Rating,
    /// true: the circuit was fitted to the nameplate; false: the circuit was given and the
    /// nameplate is the rating (the figures say how well the circuit meets it).
    pub fitted: bool,
    /// How X_l was chosen (fitted circuits): which ratios were met in the least-squares sense,
    /// or the assumed breakdown ratio.
    pub method: String,
    /// Every figure, given or not, against the model at the nameplate's supply.
    pub figures: Vec<Figure>,
}

/// Which fields a nameplate needs.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Use<'a> {
    /// To fit the circuit: every rated figure.
    Fit,
    /// As the rating of the given circuit: power, current and speed; voltage, frequency and
    /// pole pairs default to the circuit's.
    Rating(&'a InductionParams),
}

/// Reads and checks a `[motor.nameplate]` (docs/scenario-format.md, "[motor.nameplate]"):
/// every violation into `check`, `None` when any.
fn parse(
    np: &NameplateSpec,
    use_: Use,
    path: &dyn Fn(&str) -> String,
    check: &mut Check,
) -> Option<Nameplate> {
    let p = |f: &str| path(&format!("nameplate.{f}"));
    let n_errors = check.errors.len();
    let circuit = match use_ {
        Use::Fit => None,
        Use::Rating(c) => Some(c),
    };
    let why = match use_ {
        Use::Fit => "is required to fit the circuit (rs, rr, ls, lr, lm, pole_pairs not given)",
        Use::Rating(_) => "is required for the motor's rating",
    };
    let need = |f: &str, v: Option<f64>, needed: bool, check: &mut Check| {
        if v.is_none() && needed {
            check.err(p(f), "missing", why);
        }
        v
    };
    let fit = use_ == Use::Fit;
    let power = need("rated_power", np.rated_power, true, check);
    let current = need("rated_current", np.rated_current, true, check);
    let pf = need("power_factor", np.power_factor, fit, check);
    let eta = need("efficiency", np.efficiency, fit, check);
    let voltage =
        need("voltage", np.voltage, fit, check).or(circuit.map(|c| c.voltage_rms * 3f64.sqrt()));
    let frequency =
        need("frequency", np.frequency, fit, check).or(circuit.map(|c| c.omega_s / (2.0 * PI)));
    for (f, v) in [
        ("rated_power", power),
        ("rated_current", current),
        ("voltage", np.voltage),
        ("frequency", np.frequency),
    ] {
        if let Some(v) = v {
            check.positive(&p(f), v);
        }
    }
    if let Some(v) = pf {
        if check.finite(&p("power_factor"), v) && !(v > 0.0 && v < 1.0) {
            let rule = if v >= 1.0 {
                "must be < 1 (cos phi; an induction motor draws magnetizing current)"
            } else {
                "must be > 0"
            };
            check.err(p("power_factor"), v, rule);
        }
    }
    if let Some(v) = eta {
        if check.finite(&p("efficiency"), v) && !(v > 0.0 && v < 1.0) {
            let rule = if v >= 1.0 {
                "must be < 1 (a fraction: shaft output / electrical input)"
            } else {
                "must be > 0"
            };
            check.err(p("efficiency"), v, rule);
        }
    }
    for (f, v, min, rule) in [
        (
            "starting_torque_ratio",
            np.starting_torque_ratio,
            0.0,
            "must be > 0",
        ),
        (
            "starting_current_ratio",
            np.starting_current_ratio,
            1.0,
            "must be > 1 (the locked-rotor current exceeds the rated one)",
        ),
        (
            "breakdown_torque_ratio",
            np.breakdown_torque_ratio,
            1.0,
            "must be > 1 (the pull-out torque exceeds the rated one)",
        ),
    ] {
        if let Some(v) = v {
            if check.finite(&p(f), v) && v <= min {
                check.err(p(f), v, rule);
            }
        }
    }
    if let (Some(tb), Some(ts)) = (np.breakdown_torque_ratio, np.starting_torque_ratio) {
        if tb.is_finite() && ts.is_finite() && tb > 1.0 && ts > 0.0 && tb < ts {
            check.err(
                p("breakdown_torque_ratio"),
                tb,
                format!(
                    "must be >= starting_torque_ratio = {ts} (the breakdown torque is the largest \
                     torque from standstill to the synchronous speed)"
                ),
            );
        }
    }
    // Pole pairs: the nameplate's, the circuit's, or from the rated speed.
    if np.pole_pairs == Some(0) {
        check.err(p("pole_pairs"), 0, "must be >= 1");
    }
    if let (Some(a), Some(c)) = (np.pole_pairs, circuit) {
        if a >= 1 && f64::from(a) != c.pole_pairs {
            check.err(
                p("pole_pairs"),
                a,
                format!("must equal the motor's pole_pairs = {}", c.pole_pairs),
            );
        }
    }
    let speed_rpm = match (np.rated_speed_rpm, np.rated_slip) {
        (Some(n), None) => {
            check.positive(&p("rated_speed_rpm"), n);
            Some(n)
        }
        (None, Some(_)) => None,
        (Some(n), Some(s)) => {
            check.err(
                p("rated_slip"),
                s,
                format!("give rated_speed_rpm (got {n}) or rated_slip, not both"),
            );
            None
        }
        (None, None) => {
            check.err(
                p("rated_speed_rpm"),
                "missing",
                format!("{why}: give rated_speed_rpm or rated_slip"),
            );
            None
        }
    };
    let pole_pairs = np
        .pole_pairs
        .map(f64::from)
        .or(circuit.map(|c| c.pole_pairs))
        .or_else(|| {
            // The largest n_p whose synchronous speed 60 f / n_p lies above the rated speed.
            let (n, f) = (speed_rpm?, frequency?);
            let np = (60.0 * f / n).floor();
            if n.is_finite() && f.is_finite() && n > 0.0 && f > 0.0 && np < 1.0 {
                check.err(
                    p("rated_speed_rpm"),
                    n,
                    format!(
                        "must be < 60 frequency = {} r/min (the synchronous speed of one pole pair)",
                        60.0 * f
                    ),
                );
            }
            Some(np.max(1.0))
        });
    if np.rated_slip.is_some() && np.rated_speed_rpm.is_none() && pole_pairs.is_none() {
        check.err(
            p("pole_pairs"),
            "missing",
            "is required with rated_slip (the synchronous speed needs it)",
        );
    }
    if check.errors.len() > n_errors {
        return None;
    }
    let (power, current, voltage, frequency, pole_pairs) =
        (power?, current?, voltage?, frequency?, pole_pairs?);
    let n_sync = 60.0 * frequency / pole_pairs;
    let slip = match (speed_rpm, np.rated_slip) {
        (Some(n), _) => {
            let s = 1.0 - n / n_sync;
            if s <= 0.0 {
                check.err(
                    p("rated_speed_rpm"),
                    n,
                    format!(
                        "must be < the synchronous speed 60 frequency / pole_pairs = {n_sync} r/min \
                         (the rated slip must be > 0)"
                    ),
                );
            }
            s
        }
        (None, Some(s)) => {
            if check.finite(&p("rated_slip"), s) && !(s > 0.0 && s < 1.0) {
                check.err(p("rated_slip"), s, "must lie within (0, 1)");
            }
            s
        }
        (None, None) => f64::NAN,
    };
    // The rated figures must belong to one operating point.
    if let (Some(pf), Some(eta)) = (pf, eta) {
        let input = 3f64.sqrt() * voltage * current * pf;
        if power > input {
            check.err(
                p("rated_power"),
                power,
                format!(
                    "must be <= sqrt(3) voltage rated_current power_factor = {input:.6} W \
                     (the electrical input; the efficiency would exceed 1)"
                ),
            );
        } else {
            let i_other = power / (3f64.sqrt() * voltage * pf * eta);
            if (current / i_other - 1.0).abs() > CONSISTENCY_TOLERANCE {
                check.err(
                    p("rated_current"),
                    current,
                    format!(
                        "must lie within {} % of rated_power / (sqrt(3) voltage power_factor \
                         efficiency) = {i_other:.6} A (the figures of one rated point)",
                        CONSISTENCY_TOLERANCE * 100.0
                    ),
                );
            }
        }
        if slip > 0.0 && slip < 1.0 && eta >= 1.0 - slip {
            check.err(
                p("efficiency"),
                eta,
                format!(
                    "must be < 1 - rated slip = {:.6} (the rotor copper loss alone is the slip \
                     times the air-gap power)",
                    1.0 - slip
                ),
            );
        }
    }
    if check.errors.len() > n_errors {
        return None;
    }
    Some(Nameplate {
        rated_power: power,
        voltage,
        frequency,
        pole_pairs,
        rated_speed: (1.0 - slip) * 2.0 * PI * frequency / pole_pairs,
        rated_current: current,
        power_factor: pf,
        efficiency: eta,
        starting_torque_ratio: np.starting_torque_ratio,
        starting_current_ratio: np.starting_current_ratio,
        breakdown_torque_ratio: np.breakdown_torque_ratio,
    })
}

/// The circuit of the one-parameter family (module docs) with leakage reactance `x` (X_ls =
/// X_lr = x, ohm), or `None` where no circuit of the family has it:
///
/// ```text
/// (M1) P_in = P_n / eta,  I = P_in / (3 U pf),  Z = (U / I) (pf + j sqrt(1 - pf^2))
/// (M2) R_s = (P_in - P_n / (1 - s)) / (3 I^2)           (all losses but the rotor copper loss)
/// (M3) Y = 1 / (Z - R_s - j x) = G + j B                  (magnetizing || rotor branch)
/// (M4) 1 / (R_r / s + j x) = G + j c:  x c^2 + c + x G^2 = 0,  c = (-1 + sqrt(1 - 4 x^2 G^2)) / (2 x)
/// (M5) X_m = 1 / (c - B) (> 0),  R_r = s G / (G^2 + c^2)
/// ```
fn family(np: &Nameplate, x: f64) -> Option<InductionParams> {
    let (pf, eta) = (np.power_factor?, np.efficiency?);
    let u = np.phase_voltage();
    let s = np.rated_slip();
    let w = 2.0 * PI * np.frequency;
    let p_in = np.rated_power / eta;
    let i = p_in / (3.0 * u * pf);
    let (zr, zi) = (u / i * pf, u / i * (1.0 - pf * pf).sqrt());
    let rs = (p_in - np.rated_power / (1.0 - s)) / (3.0 * i * i);
    let (a, b) = (zr - rs, zi - x);
    let d = a * a + b * b;
    let (g, bb) = (a / d, -b / d);
    let disc = 1.0 - 4.0 * x * x * g * g;
    if !(disc >= 0.0 && g > 0.0 && rs > 0.0) {
        return None;
    }
    let c = (-1.0 + disc.sqrt()) / (2.0 * x);
    if c - bb <= 0.0 {
        return None;
    }
    let xm = 1.0 / (c - bb);
    let rr = s * g / (g * g + c * c);
    Some(InductionParams {
        rs,
        rr,
        ls: (x + xm) / w,
        lr: (x + xm) / w,
        lm: xm / w,
        pole_pairs: np.pole_pairs,
        voltage_rms: u,
        omega_s: w,
    })
}

/// The circuit at the nameplate's supply (phase voltage U_line / sqrt(3), rated frequency).
fn at_nameplate_supply(c: &InductionParams, np: &Nameplate) -> InductionParams {
    InductionParams {
        voltage_rms: np.phase_voltage(),
        omega_s: 2.0 * PI * np.frequency,
        ..*c
    }
}

/// Largest torque of the steady curve from standstill to the synchronous speed and the speed
/// where it lies (golden-section search; the curve of the T-circuit has one maximum in slip).
fn breakdown(c: &InductionParams) -> (f64, f64) {
    let ws = c.synchronous_speed();
    let t = |w: f64| c.steady_state(w).torque;
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (0.0, ws);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (t(x1), t(x2));
    for _ in 0..200 {
        if b - a <= 1e-12 * ws {
            break;
        }
        if f1 < f2 {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = t(x2);
        } else {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = t(x1);
        }
    }
    let (w, tm) = if f1 > f2 { (x1, f1) } else { (x2, f2) };
    // The maximum may sit at standstill (breakdown slip >= 1).
    if t(0.0) >= tm {
        (t(0.0), 0.0)
    } else {
        (tm, w)
    }
}

/// Speed where the steady torque is `torque` on the stable branch (between the breakdown speed
/// and the synchronous speed), by bisection; NaN when `torque` exceeds the breakdown torque.
fn speed_at_torque(c: &InductionParams, torque: f64) -> f64 {
    let (tb, wb) = breakdown(c);
    if torque > tb {
        return f64::NAN;
    }
    let (mut a, mut b) = (wb, c.synchronous_speed());
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if c.steady_state(m).torque > torque {
            a = m;
        } else {
            b = m;
        }
        if b - a <= 1e-15 * b {
            break;
        }
    }
    0.5 * (a + b)
}

/// The model's values of the three ratios (starting torque, starting current, breakdown
/// torque) at the nameplate's supply.
fn ratios(c: &InductionParams, np: &Nameplate) -> [f64; 3] {
    let c = at_nameplate_supply(c, np);
    let tn = np.rated_torque();
    let st = c.steady_state(0.0);
    [
        st.torque / tn,
        st.current_rms / np.rated_current,
        breakdown(&c).0 / tn,
    ]
}

/// Fits the circuit to a nameplate (module docs): the rated point exactly, X_l by least squares
/// on the given ratios (log-spaced scan of X_l from 1e-4 to 1 times U / I, then golden-section
/// refinement). Returns the circuit at the nameplate's supply and how X_l was chosen, or why no
/// circuit meets the rated point.
pub fn fit(np: &Nameplate) -> Result<(InductionParams, String), String> {
    let given = [
        np.starting_torque_ratio,
        np.starting_current_ratio,
        np.breakdown_torque_ratio,
    ];
    let (targets, method) = if given.iter().all(Option::is_none) {
        (
            [None, None, Some(DEFAULT_BREAKDOWN_RATIO)],
            format!(
                "X_ls = X_lr from an assumed breakdown_torque_ratio = {DEFAULT_BREAKDOWN_RATIO} (none given)"
            ),
        )
    } else {
        let names: Vec<&str> = [
            "starting_torque_ratio",
            "starting_current_ratio",
            "breakdown_torque_ratio",
        ]
        .iter()
        .zip(&given)
        .filter(|(_, g)| g.is_some())
        .map(|(n, _)| *n)
        .collect();
        (
            given,
            format!("X_ls = X_lr by least squares on {}", names.join(", ")),
        )
    };
    let cost = |x: f64| -> f64 {
        match family(np, x) {
            None => f64::INFINITY,
            Some(c) => ratios(&c, np)
                .iter()
                .zip(&targets)
                .filter_map(|(m, t)| t.map(|t| (m / t - 1.0).powi(2)))
                .sum(),
        }
    };
    let z_base = np.phase_voltage() / np.rated_current;
    let n = 240;
    let lx = |k: f64| (z_base * 1e-4).ln() + k / n as f64 * 4.0 * 10f64.ln();
    let mut best: Option<(usize, f64)> = None;
    for k in 0..=n {
        let v = cost(lx(k as f64).exp());
        if v.is_finite() && best.is_none_or(|(_, b)| v < b) {
            best = Some((k, v));
        }
    }
    let Some((k, _)) = best else {
        return Err(
            "no T-equivalent circuit meets the rated point (speed, power, power factor, \
             efficiency): check the figures"
                .into(),
        );
    };
    // Golden-section refinement in log X_l between the neighbours of the best scan point.
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lx(k as f64 - 1.0), lx(k as f64 + 1.0));
    let f = |l: f64| cost(l.exp());
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..80 {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
    }
    let lbest = [(lx(k as f64), cost(lx(k as f64).exp())), (x1, f1), (x2, f2)]
        .into_iter()
        .filter(|(_, v)| v.is_finite())
        .min_by(|p, q| p.1.total_cmp(&q.1))
        .map_or(lx(k as f64), |(l, _)| l);
    let circuit = family(np, lbest.exp()).ok_or("the fit left the family of circuits")?;
    Ok((circuit, method))
}

/// The circuit's own nameplate at rated speed `rated_speed` (rad/s): the figures of its
/// steady state at its own supply (line voltage sqrt(3) U, its frequency) — output T omega,
/// current, power factor P_in / (3 U I), efficiency T omega / P_in (copper losses only: the
/// circuit has no others) — and its three ratios. Used to test the fit on the paper's motor.
pub fn nameplate_of(c: &InductionParams, rated_speed: f64) -> NameplateSpec {
    let out = c.steady_state(rated_speed);
    let power = out.torque * rated_speed;
    let np = Nameplate {
        rated_power: power,
        voltage: c.voltage_rms * 3f64.sqrt(),
        frequency: c.omega_s / (2.0 * PI),
        pole_pairs: c.pole_pairs,
        rated_speed,
        rated_current: out.current_rms,
        power_factor: None,
        efficiency: None,
        starting_torque_ratio: None,
        starting_current_ratio: None,
        breakdown_torque_ratio: None,
    };
    let [ts, is, tb] = ratios(c, &np);
    NameplateSpec {
        rated_power: Some(power),
        voltage: Some(np.voltage),
        frequency: Some(np.frequency),
        rated_speed_rpm: Some(rated_speed * 30.0 / PI),
        rated_slip: None,
        rated_current: Some(out.current_rms),
        power_factor: Some(out.power_in / (3.0 * c.voltage_rms * out.current_rms)),
        efficiency: Some(power / out.power_in),
        pole_pairs: Some(c.pole_pairs as u32),
        starting_torque_ratio: Some(ts),
        starting_current_ratio: Some(is),
        breakdown_torque_ratio: Some(tb),
    }
}

/// Every figure of the nameplate against the circuit `c` at the nameplate's supply: the speed
/// where the steady torque is the rated torque, and at the rated speed the output T omega_n,
/// the current, the power factor P_in / (3 U I) and the efficiency T omega_n / P_in; the
/// starting torque and current and the breakdown torque over the rated ones.
pub fn figures(c: &InductionParams, np: &Nameplate) -> Vec<Figure> {
    let c = at_nameplate_supply(c, np);
    let wn = np.rated_speed;
    let out = c.steady_state(wn);
    let u = np.phase_voltage();
    let [ts, is, tb] = ratios(&c, np);
    let fig = |name, unit, given: Option<f64>, model: f64| Figure {
        name,
        unit,
        given,
        model,
        relative_error: given.map(|g| model / g - 1.0),
    };
    vec![
        fig(
            "rated_speed_rpm",
            "r/min",
            Some(wn * 30.0 / PI),
            speed_at_torque(&c, np.rated_torque()) * 30.0 / PI,
        ),
        fig("rated_power", "W", Some(np.rated_power), out.torque * wn),
        fig(
            "rated_current",
            "A",
            Some(np.rated_current),
            out.current_rms,
        ),
        fig(
            "power_factor",
            "",
            np.power_factor,
            out.power_in / (3.0 * u * out.current_rms),
        ),
        fig(
            "efficiency",
            "",
            np.efficiency,
            out.torque * wn / out.power_in,
        ),
        fig("starting_torque_ratio", "", np.starting_torque_ratio, ts),
        fig("starting_current_ratio", "", np.starting_current_ratio, is),
        fig("breakdown_torque_ratio", "", np.breakdown_torque_ratio, tb),
    ]
}

/// Whether the motor table gives any field of the equivalent circuit.
pub(crate) fn circuit_given(spec: &MotorSpec) -> bool {
    spec.kind_fields()
        .iter()
        .any(|(f, v)| v.is_some() && INDUCTION_CIRCUIT_FIELDS.contains(f))
}

/// An induction motor whose circuit comes from its nameplate: the fit, the supply
/// (`voltage_rms` and `frequency` of the table, else the nameplate's U_line / sqrt(3) and f_n)
/// and the resolved values (source `derived`, "fitted from the nameplate"). Errors into `check`;
/// NaN parameters when the nameplate cannot be fitted.
pub(crate) fn fitted_params(
    spec: &MotorSpec,
    np: &NameplateSpec,
    path: &dyn Fn(&str) -> String,
    check: &mut Check,
) -> InductionParams {
    let nan = InductionParams {
        rs: f64::NAN,
        rr: f64::NAN,
        ls: f64::NAN,
        lr: f64::NAN,
        lm: f64::NAN,
        pole_pairs: f64::NAN,
        voltage_rms: f64::NAN,
        omega_s: f64::NAN,
    };
    if let Some(v) = spec.voltage_rms {
        check.non_negative(&path("voltage_rms"), v);
    }
    if let Some(v) = spec.frequency {
        check.positive(&path("frequency"), v);
    }
    let Some(plate) = parse(np, Use::Fit, path, check) else {
        return nan;
    };
    let (c, method) = match fit(&plate) {
        Ok(f) => f,
        Err(why) => {
            check.err(path("nameplate"), "(the rated point)", why);
            return nan;
        }
    };
    let note = format!("fitted from the nameplate: {method} (docs/motors.md)");
    for (f, v, unit) in [
        ("rs", c.rs, "ohm"),
        ("rr", c.rr, "ohm"),
        ("ls", c.ls, "H"),
        ("lr", c.lr, "H"),
        ("lm", c.lm, "H"),
    ] {
        check.note(&path(f), v, unit, Source::Derived, &note);
    }
    let pp_note = if np.pole_pairs.is_some() {
        "from the nameplate"
    } else {
        "from the nameplate's rated speed: the largest n_p with 60 f / n_p above it"
    };
    check.note(
        &path("pole_pairs"),
        c.pole_pairs,
        "",
        Source::Derived,
        pp_note,
    );
    let voltage_rms = spec.voltage_rms.unwrap_or(c.voltage_rms);
    let frequency = spec.frequency.unwrap_or(plate.frequency);
    let (vs, vn) = match spec.voltage_rms {
        Some(_) => (Source::Scenario, ""),
        None => (
            Source::Derived,
            "the nameplate's line voltage / sqrt(3) (equivalent star)",
        ),
    };
    check.note(&path("voltage_rms"), voltage_rms, "V", vs, vn);
    let (fs, fnote) = match spec.frequency {
        Some(_) => (Source::Scenario, ""),
        None => (Source::Derived, "the nameplate's frequency"),
    };
    check.note(&path("frequency"), frequency, "Hz", fs, fnote);
    InductionParams {
        voltage_rms,
        omega_s: 2.0 * PI * frequency,
        ..c
    }
}

/// The nameplate report of an induction motor with a `[motor.nameplate]`: `fitted` when its
/// circuit was fitted to it (the nameplate was checked then), else the nameplate is checked
/// here as the rating of the given circuit `c`. `None` when the nameplate is invalid (its
/// errors are in `check`).
pub(crate) fn report(
    spec: &MotorSpec,
    c: &InductionParams,
    path: &dyn Fn(&str) -> String,
    check: &mut Check,
) -> Option<NameplateReport> {
    let np = spec.nameplate.as_ref()?;
    let fitted = !circuit_given(spec);
    let plate = if fitted {
        // Checked (and its errors recorded) by `fitted_params`.
        parse(np, Use::Fit, path, &mut Check::default())?
    } else {
        parse(np, Use::Rating(c), path, check)?
    };
    if c.rs.is_nan() {
        return None;
    }
    let method = if fitted {
        fit(&plate).map(|f| f.1).unwrap_or_default()
    } else {
        "the circuit is given; the nameplate is its rating".to_string()
    };
    Some(NameplateReport {
        rating: plate.rating(),
        figures: figures(c, &plate),
        nameplate: plate,
        fitted,
        method,
    })
}
