//! The data of the paper's Figs. 2-7, computed from the theory, for any front end to draw.
//!
//! Every figure is evaluated at a fixed speed omega_m0 (default 896 r/min, the rig's measured
//! speed) with both motors on, so that it depends on the dimensionless parameters r_m, eta
//! and r_psi only through W_c, W_s, W_c0, W_s0 and the motor stiffness, as in the paper's
//! Section 4 (which treats mu_i as constant). A machine for (r_m, eta, r_psi) is the paper's
//! rig with m0 = r_m M, m_2 = eta m0 and l0 = r_psi l_psi ([`TwoRotorMachine::with_dimensionless`]).
//! Points beyond r_psi_max (eq. 35) are kept and flagged as not buildable.

use super::{quantities, r_psi_max, residual_torques, Formulas, TwoRotorMachine};
use serde::Serialize;
use std::f64::consts::PI;

/// Settings of the figures.
#[derive(Debug, Clone, Serialize)]
pub struct FigureOptions {
    /// Corrected or as-printed formulas.
    pub formulas: Formulas,
    /// The fixed speed omega_m0, r/min.
    pub speed_rpm: f64,
    /// r_m of Figs. 3, 5 and 6.
    pub r_m: f64,
    /// The two r_m of Figs. 4 and 7 (panels a and b).
    pub r_m_panels: [f64; 2],
    /// The mass ratios of the curves.
    pub etas: Vec<f64>,
    /// Largest r_psi of the sweeps.
    pub r_psi_end: f64,
    /// Points per curve.
    pub points: usize,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions {
            formulas: Formulas::Corrected,
            speed_rpm: 896.0,
            r_m: 0.03,
            r_m_panels: [0.03, 0.09],
            etas: vec![1.0, 0.9, 0.8, 0.6, 0.4],
            r_psi_end: 7.0,
            points: 351,
        }
    }
}

/// One curve of a panel.
#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values (NaN where undefined, e.g. no synchronized state).
    pub y: Vec<f64>,
    /// Whether each point is a buildable machine (r_psi <= r_psi_max).
    pub buildable: Vec<bool>,
    /// Drawn dashed (a comparison curve).
    pub dashed: bool,
}

/// One panel of a figure.
#[derive(Debug, Clone, Serialize)]
pub struct PanelData {
    /// Title.
    pub title: String,
    /// x label with unit.
    pub x_label: String,
    /// y label with unit.
    pub y_label: String,
    /// The curves.
    pub curves: Vec<Curve>,
    /// x spans of machines that cannot be built, with a label.
    pub not_buildable: Vec<(f64, f64, String)>,
    /// Fixed x range, if any.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range, if any.
    pub y_range: Option<(f64, f64)>,
}

/// A line-chart figure.
#[derive(Debug, Clone, Serialize)]
pub struct FigureData {
    /// File stem, e.g. `fig4`.
    pub id: String,
    /// Title.
    pub title: String,
    /// Panels.
    pub panels: Vec<PanelData>,
}

/// Region codes of Fig. 3.
pub mod region {
    /// Region I: synchronization, stable 2alpha in (-90, 90) deg.
    pub const I: f64 = 1.0;
    /// Region II: synchronization, stable 2alpha in (90, 270) deg.
    pub const II: f64 = 2.0;
    /// Region III: no synchronization (|T_D| > |T_C|) or no stable state.
    pub const III: f64 = 3.0;
    /// Not buildable (r_psi > r_psi_max).
    pub const NOT_BUILDABLE: f64 = 4.0;
}

/// Fig. 3: the regions in the (r_psi, eta) plane.
#[derive(Debug, Clone, Serialize)]
pub struct RegionMap {
    /// Title.
    pub title: String,
    /// r_psi grid.
    pub r_psi: Vec<f64>,
    /// eta grid.
    pub eta: Vec<f64>,
    /// Region code ([`region`]) per point, row-major with eta as the row.
    pub region: Vec<f64>,
    /// (code, label) of each region.
    pub categories: Vec<(f64, String)>,
    /// r_psi_max(eta) (eq. 35) as a boundary line: (r_psi, eta) points.
    pub r_psi_max: Curve,
}

/// The theory at one (r_m, eta, r_psi) at the figure speed, both motors on.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PointEval {
    /// W_c (Appendix B).
    pub w_c: f64,
    /// T_C (eq. 21), N m.
    pub t_c: f64,
    /// T_D (eq. 21), N m.
    pub t_d: f64,
    /// |T_C| >= |T_D| (eq. 22).
    pub synchronizes: bool,
    /// Stable 2alpha0 in [-90, 270) deg (so that both branches plot without a wrap), NaN
    /// without a stable state.
    pub two_alpha_deg: f64,
    /// zeta (eq. 23) at the stable state; without synchronization at the clamped
    /// sin 2alpha = +-1.
    pub zeta: f64,
    /// H_0' (eq. 28) on the branch with W_c cos 2alpha0 > 0 (eq. 33) wherever (22) holds, so
    /// that its zero crossing (loss of stability) shows; NaN where (22) fails.
    pub h0p: f64,
    /// H_1' (eq. 28).
    pub h1p: f64,
    /// H_3' (eq. 28).
    pub h3p: f64,
    /// r_psi <= r_psi_max.
    pub buildable: bool,
}

/// Evaluates the theory for the figures at one point.
pub fn evaluate(
    base: &TwoRotorMachine,
    r_m: f64,
    eta: f64,
    r_psi: f64,
    opts: &FigureOptions,
) -> PointEval {
    let m = base.with_dimensionless(r_m, eta, r_psi);
    let omega = opts.speed_rpm * 2.0 * PI / 60.0;
    let on = [true, true];
    let co = super::coefficients(&m, omega, opts.formulas);
    let (tr1, tr2) = residual_torques(&m, on, omega, &co);
    let t_c = m.m0 * m.radius * m.radius * omega * omega * co.w_c;
    let t_d = tr1 - tr2;
    let ratio = t_d / t_c;
    let synchronizes = ratio.is_finite() && ratio.abs() <= 1.0;
    let a = ratio.clamp(-1.0, 1.0).asin();
    let mut out = PointEval {
        w_c: co.w_c,
        t_c,
        t_d,
        synchronizes,
        two_alpha_deg: f64::NAN,
        zeta: f64::NAN,
        h0p: f64::NAN,
        h1p: f64::NAN,
        h3p: f64::NAN,
        buildable: r_psi <= r_psi_max(r_m, eta, opts.formulas),
    };
    // The branch with W_c cos 2alpha > 0 (eq. 33); the stability is then confirmed below.
    let two_alpha = if co.w_c >= 0.0 { a } else { PI - a };
    let q = quantities(&m, on, omega, two_alpha, opts.formulas);
    out.zeta = q.zeta;
    if synchronizes && q.stable {
        let d = q.two_alpha_deg;
        out.two_alpha_deg = if d >= 270.0 { d - 360.0 } else { d };
    }
    if synchronizes {
        out.h0p = q.H0p;
        out.h1p = q.H1p;
        out.h3p = q.H3p;
    }
    out
}

fn grid(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n.max(2) - 1) as f64)
        .collect()
}

fn eta_label(eta: f64) -> String {
    format!("eta = {eta}")
}

/// Shaded spans for a sweep over r_psi with the given etas: from the smallest r_psi_max to
/// the largest "for some eta", and beyond the largest "for all eta".
fn shades(r_m: f64, etas: &[f64], end: f64, formulas: Formulas) -> Vec<(f64, f64, String)> {
    let rs: Vec<f64> = etas.iter().map(|&e| r_psi_max(r_m, e, formulas)).collect();
    let lo = rs.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = rs.iter().cloned().fold(0.0, f64::max);
    let mut v = vec![];
    if lo < end {
        if hi > lo {
            v.push((lo, hi.min(end), "partly buildable".to_string()));
        }
        if hi < end {
            v.push((hi, end, "not buildable".to_string()));
        }
    }
    v
}

/// A panel of some per-point quantity over r_psi for each eta.
fn sweep_panel(
    base: &TwoRotorMachine,
    r_m: f64,
    opts: &FigureOptions,
    title: String,
    y_label: &str,
    f: impl Fn(&PointEval) -> f64,
) -> PanelData {
    let x = grid(0.0, opts.r_psi_end, opts.points);
    let curves = opts
        .etas
        .iter()
        .map(|&eta| {
            let ev: Vec<PointEval> = x
                .iter()
                .map(|&r| evaluate(base, r_m, eta, r, opts))
                .collect();
            Curve {
                label: eta_label(eta),
                x: x.clone(),
                y: ev.iter().map(&f).collect(),
                buildable: ev.iter().map(|e| e.buildable).collect(),
                dashed: false,
            }
        })
        .collect();
    PanelData {
        title,
        x_label: "r_psi = l0 / l_psi".into(),
        y_label: y_label.into(),
        curves,
        not_buildable: shades(r_m, &opts.etas, opts.r_psi_end, opts.formulas),
        x_range: Some((0.0, opts.r_psi_end)),
        y_range: None,
    }
}

fn suffix(f: Formulas) -> &'static str {
    match f {
        Formulas::Corrected => "",
        Formulas::AsPrinted => " (as printed)",
    }
}

/// Fig. 2: r_psi_max versus r_m (eq. 35) for each eta; the other form of (35) dashed.
pub fn fig2(opts: &FigureOptions) -> FigureData {
    let x = grid(0.005, 0.1, 191);
    let other = match opts.formulas {
        Formulas::Corrected => Formulas::AsPrinted,
        Formulas::AsPrinted => Formulas::Corrected,
    };
    let mut curves = vec![];
    for (form, dashed) in [(opts.formulas, false), (other, true)] {
        for &eta in &opts.etas {
            curves.push(Curve {
                label: format!(
                    "{}{}",
                    eta_label(eta),
                    match form {
                        Formulas::Corrected => ", corrected",
                        Formulas::AsPrinted => ", as printed",
                    }
                ),
                x: x.clone(),
                y: x.iter().map(|&r| r_psi_max(r, eta, form)).collect(),
                buildable: vec![true; x.len()],
                dashed,
            });
        }
    }
    FigureData {
        id: "fig2".into(),
        title: format!("Fig. 2: maximum of r_psi (eq. 35){}", suffix(opts.formulas)),
        panels: vec![PanelData {
            title: "r_psi_max versus r_m".into(),
            x_label: "r_m = m0 / M".into(),
            y_label: "r_psi_max".into(),
            curves,
            not_buildable: vec![],
            x_range: None,
            y_range: Some((0.0, 15.0)),
        }],
    }
}

/// Fig. 3: regions of synchronization in the (r_psi, eta) plane at r_m = `opts.r_m`.
pub fn fig3(base: &TwoRotorMachine, opts: &FigureOptions) -> RegionMap {
    // Fine in r_psi: Region III is a thin wedge around W_c = 0.
    let r_psi = grid(0.0, opts.r_psi_end, 8 * opts.points.max(3));
    let eta = grid(0.02, 1.0, 50);
    let mut region = Vec::with_capacity(r_psi.len() * eta.len());
    for &e in &eta {
        for &r in &r_psi {
            let ev = evaluate(base, opts.r_m, e, r, opts);
            region.push(if !ev.buildable {
                region::NOT_BUILDABLE
            } else if ev.two_alpha_deg.is_nan() {
                region::III
            } else if ev.two_alpha_deg < 90.0 || ev.two_alpha_deg > 270.0 {
                region::I
            } else {
                region::II
            });
        }
    }
    let line_eta = grid(0.02, 1.0, 99);
    RegionMap {
        title: format!(
            "Fig. 3: regions of synchronization, r_m = {}{}",
            opts.r_m,
            suffix(opts.formulas)
        ),
        r_psi,
        eta,
        region,
        categories: vec![
            (region::I, "I: 2alpha in (-90, 90) deg".into()),
            (region::II, "II: 2alpha in (90, 270) deg".into()),
            (region::III, "III: no synchronization".into()),
            (region::NOT_BUILDABLE, "not buildable".into()),
        ],
        r_psi_max: Curve {
            label: "r_psi_max (35)".into(),
            x: line_eta
                .iter()
                .map(|&e| r_psi_max(opts.r_m, e, opts.formulas))
                .collect(),
            y: line_eta.clone(),
            buildable: vec![true; line_eta.len()],
            dashed: false,
        },
    }
}

/// Fig. 4: T_C versus r_psi, panels (a) and (b) for the two r_m.
pub fn fig4(base: &TwoRotorMachine, opts: &FigureOptions) -> FigureData {
    FigureData {
        id: "fig4".into(),
        title: format!(
            "Fig. 4: synchronization torque T_C at {} r/min{}",
            opts.speed_rpm,
            suffix(opts.formulas)
        ),
        panels: ["a", "b"]
            .iter()
            .zip(opts.r_m_panels)
            .map(|(p, r_m)| {
                sweep_panel(
                    base,
                    r_m,
                    opts,
                    format!("({p}) r_m = {r_m}"),
                    "T_C (N m)",
                    |e| e.t_c,
                )
            })
            .collect(),
    }
}

/// Fig. 5: the coefficient of synchronization ability zeta versus r_psi.
pub fn fig5(base: &TwoRotorMachine, opts: &FigureOptions) -> FigureData {
    let mut p = sweep_panel(
        base,
        opts.r_m,
        opts,
        format!("r_m = {}", opts.r_m),
        "zeta = |T_C / T_L|",
        |e| e.zeta,
    );
    p.y_range = Some((0.0, 100.0));
    FigureData {
        id: "fig5".into(),
        title: format!(
            "Fig. 5: coefficient of synchronization ability (eq. 23){}",
            suffix(opts.formulas)
        ),
        panels: vec![p],
    }
}

/// Fig. 6: the stable 2alpha0 versus r_psi (NaN where there is no synchronized state).
pub fn fig6(base: &TwoRotorMachine, opts: &FigureOptions) -> FigureData {
    let mut p = sweep_panel(
        base,
        opts.r_m,
        opts,
        format!("r_m = {}", opts.r_m),
        "2alpha0 (deg)",
        |e| e.two_alpha_deg,
    );
    p.y_range = Some((-90.0, 270.0));
    FigureData {
        id: "fig6".into(),
        title: format!(
            "Fig. 6: stable phase difference 2alpha0 (eqs. 21, 33){}",
            suffix(opts.formulas)
        ),
        panels: vec![p],
    }
}

/// Fig. 7: H0', H1', H3' (eq. 28) versus r_psi at the stable state, for the two r_m.
pub fn fig7(base: &TwoRotorMachine, opts: &FigureOptions) -> FigureData {
    let mut panels = vec![];
    type Pick = fn(&PointEval) -> f64;
    let picks: [(&str, Pick); 3] = [("H0'", |e| e.h0p), ("H1'", |e| e.h1p), ("H3'", |e| e.h3p)];
    for (name, pick) in picks {
        for (p, r_m) in ["a", "b"].iter().zip(opts.r_m_panels) {
            panels.push(sweep_panel(
                base,
                r_m,
                opts,
                format!("({p}) {name}, r_m = {r_m}"),
                name,
                pick,
            ));
        }
    }
    FigureData {
        id: "fig7".into(),
        title: format!(
            "Fig. 7: coefficients of stability (eq. 28){}",
            suffix(opts.formulas)
        ),
        panels,
    }
}

/// The paper's rig (built-in scenario `paper-fig9`) as the base machine of the figures.
pub fn paper_machine() -> crate::Result<TwoRotorMachine> {
    let model = crate::scenarios::builtin("paper-fig9")?.validate()?;
    TwoRotorMachine::from_model(&model)
}

/// All line-chart figures (2, 4, 5, 6, 7) in order.
pub fn line_figures(base: &TwoRotorMachine, opts: &FigureOptions) -> Vec<FigureData> {
    vec![
        fig2(opts),
        fig4(base, opts),
        fig5(base, opts),
        fig6(base, opts),
        fig7(base, opts),
    ]
}
