//! The thin adapter between a sweep point and the averaged theory (`crate::theory`).
//!
//! The sweep asks one question of the theory: for this machine, with these motors on, is there
//! a synchronized state, is it stable, and at which phase difference 2alpha and speed? The
//! adapter maps the theory's answer onto [`TheoryPoint`]; nothing else in the sweep depends on
//! the theory's types.

use crate::model::Model;
use crate::theory;

/// The theory's answer for one machine and motor configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct TheoryPoint {
    /// Synchronization condition |T_C| >= |T_D| (eqs. (21), (22), with the sign of T_C kept).
    pub synchronizable: bool,
    /// Stability of the synchronized state (Routh–Hurwitz on eq. (26), reduced to
    /// W_c cos 2alpha0 > 0, eq. (33)).
    pub stable: bool,
    /// Phase difference 2alpha0 of the stable branch in [0, 360), deg (eq. (21)); `None` when
    /// there is none.
    pub two_alpha_deg: Option<f64>,
    /// Synchronous speed omega_m0, r/min.
    pub speed_rpm: f64,
    /// Synchronization torque T_C = m0 r^2 omega_m0^2 W_c, N m (eq. (21)).
    pub tc_nm: f64,
    /// Difference of the residual torques T_D = T_R1 - T_R2, N m (eq. (21)).
    pub td_nm: f64,
    /// Coefficient of synchronization ability zeta = |T_C / T_L| (eq. (23)).
    pub zeta: f64,
    /// Stability coefficient H0' (eq. (28)).
    pub h0: f64,
    /// Without a steady state: the best |T_C / T_D| over the operating range (eq. (22)).
    pub best_margin: Option<f64>,
}

impl TheoryPoint {
    /// No steady state at all, with the best margin over the operating range (NaN: unknown).
    fn no_state(best_margin: f64) -> TheoryPoint {
        TheoryPoint {
            synchronizable: false,
            stable: false,
            two_alpha_deg: None,
            speed_rpm: f64::NAN,
            tc_nm: f64::NAN,
            td_nm: f64::NAN,
            zeta: f64::NAN,
            h0: f64::NAN,
            best_margin: Some(best_margin),
        }
    }

    /// |T_C| / |T_D|: > 1 where the synchronization condition (22) holds (infinite for T_D = 0).
    pub fn margin(&self) -> f64 {
        self.best_margin
            .unwrap_or_else(|| self.tc_nm.abs() / self.td_nm.abs())
    }

    /// A synchronized state exists and is stable.
    pub fn predicts_synchronization(&self) -> bool {
        self.synchronizable && self.stable && self.two_alpha_deg.is_some()
    }

    /// The paper's regions of Fig. 3: `I` (stable 2alpha in (-90, 90) deg), `II` (in (90, 270)
    /// deg), `III` (no synchronized motion), `unstable` (a solution of (21) exists but none is
    /// stable).
    pub fn region(&self) -> Region {
        if !self.synchronizable {
            return Region::III;
        }
        match (self.stable, self.two_alpha_deg) {
            (true, Some(a)) => {
                let a = crate::units::wrap_360(a);
                if !(90.0..=270.0).contains(&a) {
                    Region::I
                } else {
                    Region::II
                }
            }
            _ => Region::Unstable,
        }
    }
}

/// The regions of the paper's Fig. 3 (named as in the paper).
#[allow(clippy::upper_case_acronyms)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    /// Stable synchronized state with 2alpha in (-90, 90) deg (spatial circle motion).
    I,
    /// Stable synchronized state with 2alpha in (90, 270) deg (spatial cone motion).
    II,
    /// No synchronized motion: |T_C| < |T_D| (eq. (22) fails).
    III,
    /// The condition holds but no branch is stable.
    Unstable,
}

impl Region {
    /// Label written to the table.
    pub fn label(self) -> &'static str {
        match self {
            Region::I => "I",
            Region::II => "II",
            Region::III => "III",
            Region::Unstable => "unstable",
        }
    }
}

/// Evaluates the theory for `model` with the motors `on` (one flag per model motor): the
/// steady states of u_1 = u_2 = 0 (eqs. (19)-(21)) over the operating range and their stability
/// (eqs. (24)-(29)), through [`crate::theory::configuration`]. The margin |T_C| / |T_D| is taken
/// at the stable state (or, without one, the first steady state); with no steady state at all it
/// is the best over the operating range, 1 / min |T_D / T_C|.
pub fn evaluate(model: &Model, on: &[bool]) -> Result<TheoryPoint, String> {
    let machine = match theory::TwoRotorMachine::from_model(model) {
        Ok(m) => m,
        Err(crate::Error::TheoryNotApplicable(_)) => return evaluate_general(model, on),
        Err(e) => return Err(e.to_string()),
    };
    let er_on = [
        on.get(model.machine().rotors()[0].motor)
            .copied()
            .unwrap_or(false),
        on.get(model.machine().rotors()[1].motor)
            .copied()
            .unwrap_or(false),
    ];
    let cfg = theory::configuration(&machine, er_on, &theory::Options::default());
    let state = cfg.stable().or(cfg.steady_states.first());
    let stable = cfg.stable().is_some();
    Ok(match state {
        Some(s) => {
            let q = &s.quantities;
            TheoryPoint {
                synchronizable: true,
                stable,
                two_alpha_deg: stable.then(|| crate::units::wrap_360(q.two_alpha_deg)),
                speed_rpm: q.speed_rpm,
                tc_nm: q.T_C,
                td_nm: q.T_D,
                zeta: q.zeta,
                h0: q.H0p,
                best_margin: None,
            }
        }
        // Eq. (22) fails over the whole operating range (or u_1 = 0 has no root there).
        None => TheoryPoint::no_state(1.0 / cfg.min_sync_ratio),
    })
}

/// The general theory's answer ([`crate::theory::general`], docs/theory.md §14) for machines
/// beyond the paper's geometry: the stable state with the highest speed, its first phase
/// difference phi_1 - phi_2, and for two rotors T_C, T_D and zeta in their general form (H0'
/// has no general counterpart: NaN). Without a stable state the first steady state found is
/// reported as unstable; without any, the point is "no synchronized motion" with an unknown
/// margin.
fn evaluate_general(model: &Model, on: &[bool]) -> Result<TheoryPoint, String> {
    // The columns need no point paths (`details: false`: the same states, speeds and phases).
    let cfg = theory::general::general_configuration(
        model,
        on,
        &theory::general::GeneralOptions {
            details: false,
            ..Default::default()
        },
    );
    let stable = cfg.stable().is_some();
    let state = cfg.stable().or(cfg.steady_states.first());
    Ok(match state {
        Some(s) => {
            let pair = s.pair.as_ref();
            TheoryPoint {
                synchronizable: true,
                stable,
                two_alpha_deg: if stable {
                    s.phases_deg.first().copied()
                } else {
                    None
                },
                speed_rpm: s.speed_rpm,
                tc_nm: pair.map_or(f64::NAN, |p| p.T_C),
                td_nm: pair.map_or(f64::NAN, |p| p.T_D),
                zeta: pair.map_or(f64::NAN, |p| p.zeta),
                h0: f64::NAN,
                best_margin: None,
            }
        }
        None => TheoryPoint::no_state(f64::NAN),
    })
}
