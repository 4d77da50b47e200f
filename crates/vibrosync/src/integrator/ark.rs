//! Kennedy & Carpenter's additive Runge–Kutta pair `ARK4(3)6L[2]SA`: an implicit-explicit
//! (IMEX) method for f = f_E + f_I that treats f_I implicitly.
//!
//! Source: C. A. Kennedy, M. H. Carpenter, "Additive Runge–Kutta schemes for
//! convection–diffusion–reaction equations", *Applied Numerical Mathematics* 44 (2003)
//! 139–181, method `ARK4(3)6L[2]SA`. The coefficients below are those of SUNDIALS ARKODE's
//! Butcher tables `ARKODE_ARK436L2SA_ERK_6_3_4` (explicit part, `arkode_butcher_erk.def`) and
//! `ARKODE_ARK436L2SA_DIRK_6_3_4` (implicit part, `arkode_butcher_dirk.def`), written as the
//! rationals given there; the dense-output coefficients b*_jk are those of KC (2003) for this
//! method as registered in PETSc's `TSARKIMEX4` (`binterpt`, `src/ts/impls/arkimex/arkimex.c`).
//! The explicit part's rationals are KC's rounded values (ARKODE marks the table "not quad
//! precision"), yet in exact arithmetic they meet the row-sum and order conditions to about
//! 1e-26; the unit tests check every condition in double precision.
//!
//! The method: 6 stages, order 4 with an embedded order-3 solution, both for the explicit and
//! implicit tableaux and for their coupling; the implicit part is an ESDIRK (explicit first
//! stage, diagonal gamma = 1/4) that is L-stable and stiffly accurate (its last row is b), and
//! both parts share b, the embedded weights and the nodes c. One step from (t_n, y_n):
//!
//! ```text
//! Z_1 = y_n
//! Z_i = R_i + h gamma f_I(t_n + c_i h, Z_i),  R_i = y_n + h sum_{j<i} (aE_ij f_E(Z_j) + aI_ij f_I(Z_j))
//! y_{n+1} = y_n + h sum_j b_j (f_E(Z_j) + f_I(Z_j)),   error = h sum_j (b_j - bhat_j) (f_E + f_I)(Z_j)
//! ```
//!
//! Only the implicit tableau is stiffly accurate: the explicit part's last row differs from b, so
//! Z_6 is not y_{n+1} (their implicit components agree, the explicit ones do not) and the first
//! stage of the next step, f(y_{n+1}), is one more evaluation. Cost: 5 evaluations per attempted
//! step, 1 more per accepted step that is not the last of an [`Integrator::integrate`] call,
//! and 1 at the start of each call; no Jacobian, no Newton iteration: the system solves the
//! stage equations itself ([`SplitSystem::solve_implicit`]), which for an f_I linear in the
//! implicit components is one linear solve per stage.
//!
//! Dense output: KC's order-3 interpolant y(t_n + theta h) = y_n + h sum_j b*_j(theta) (f_E +
//! f_I)(Z_j) with b*_j(theta) = sum_k b*_jk theta^k (k = 1..3); it ends on y_{n+1} and is
//! continuous (not C1) across steps. Step control: as [`super::Dp54`] (same error scale, dopri5's
//! stabilized controller), with the exponent of the order-3 embedded solution; the step loop is
//! the [`super::driver`]'s.

use super::control::{self, Weights};
use super::driver::{AdaptiveMethod, Driver, Limits};
use super::{DenseStep, Integrator, OdeSystem, Stats};
use crate::error::{Error, Result};

/// A system split as f = f_E + f_I whose implicit part f_I acts on a subset of the states (the
/// implicit components) and is linear in them for fixed values of the others (the explicit
/// components), so that the stage equations of an IMEX method are linear solves.
pub trait SplitSystem: OdeSystem {
    /// The implicit part f_I(t, y) into `fi` (zero on the explicit components) and the rest
    /// f_E = f - f_I into `fe`.
    fn rhs_split(&mut self, t: f64, y: &[f64], fe: &mut [f64], fi: &mut [f64]);
    /// Solves z - a f_I(t, z) = r for the implicit components of z, in place: `z` holds r on
    /// entry; its explicit components are final and enter f_I as they are.
    fn solve_implicit(&mut self, t: f64, a: f64, z: &mut [f64]);
}

/// Number of stages.
const S: usize = 6;
/// Diagonal of the implicit tableau.
const GAMMA: f64 = 0.25;

/// Nodes c (both parts).
const C: [f64; S] = [0.0, 1.0 / 2.0, 83.0 / 250.0, 31.0 / 50.0, 17.0 / 20.0, 1.0];

/// Explicit tableau A_E (ARKODE `ARKODE_ARK436L2SA_ERK_6_3_4`, KC 2003 `ARK4(3)6L[2]SA-ERK`).
const AE: [[f64; S]; S] = [
    [0.0; S],
    [1.0 / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [13861.0 / 62500.0, 6889.0 / 62500.0, 0.0, 0.0, 0.0, 0.0],
    [
        -116923316275.0 / 2393684061468.0,
        -2731218467317.0 / 15368042101831.0,
        9408046702089.0 / 11113171139209.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        -451086348788.0 / 2902428689909.0,
        -2682348792572.0 / 7519795681897.0,
        12662868775082.0 / 11960479115383.0,
        3355817975965.0 / 11060851509271.0,
        0.0,
        0.0,
    ],
    [
        647845179188.0 / 3216320057751.0,
        73281519250.0 / 8382639484533.0,
        552539513391.0 / 3454668386233.0,
        3354512671639.0 / 8306763924573.0,
        4040.0 / 17871.0,
        0.0,
    ],
];

/// Implicit tableau A_I (ARKODE `ARKODE_ARK436L2SA_DIRK_6_3_4`, KC 2003 `ARK4(3)6L[2]SA-ESDIRK`).
const AI: [[f64; S]; S] = [
    [0.0; S],
    [1.0 / 4.0, GAMMA, 0.0, 0.0, 0.0, 0.0],
    [8611.0 / 62500.0, -1743.0 / 31250.0, GAMMA, 0.0, 0.0, 0.0],
    [
        5012029.0 / 34652500.0,
        -654441.0 / 2922500.0,
        174375.0 / 388108.0,
        GAMMA,
        0.0,
        0.0,
    ],
    [
        15267082809.0 / 155376265600.0,
        -71443401.0 / 120774400.0,
        730878875.0 / 902184768.0,
        2285395.0 / 8070912.0,
        GAMMA,
        0.0,
    ],
    [
        82889.0 / 524892.0,
        0.0,
        15625.0 / 83664.0,
        69875.0 / 102672.0,
        -2260.0 / 8211.0,
        GAMMA,
    ],
];

/// Weights b (both parts; equal to the last row of A_I).
const B: [f64; S] = [
    82889.0 / 524892.0,
    0.0,
    15625.0 / 83664.0,
    69875.0 / 102672.0,
    -2260.0 / 8211.0,
    1.0 / 4.0,
];

/// Embedded order-3 weights (both parts; ARKODE's `d`).
const BHAT: [f64; S] = [
    4586570599.0 / 29645900160.0,
    0.0,
    178811875.0 / 945068544.0,
    814220225.0 / 1159782912.0,
    -3700637.0 / 11593932.0,
    61727.0 / 225920.0,
];

/// Dense output b*_jk, k = 1..3: b*_j(theta) = sum_k b*_jk theta^k (KC 2003; PETSc
/// `TSARKIMEX4` `binterpt`, both parts).
const BSTAR: [[f64; 3]; S] = [
    [
        6943876665148.0 / 7220017795957.0,
        -54480133.0 / 30881146.0,
        6818779379841.0 / 7100303317025.0,
    ],
    [0.0, 0.0, 0.0],
    [
        7640104374378.0 / 9702883013639.0,
        -11436875.0 / 14766696.0,
        2173542590792.0 / 12501825683035.0,
    ],
    [
        -20649996744609.0 / 7521556579894.0,
        174696575.0 / 18121608.0,
        -31592104683404.0 / 5083833661969.0,
    ],
    [
        8854892464581.0 / 2390941311638.0,
        -12120380.0 / 966161.0,
        61146701046299.0 / 7138195549469.0,
    ],
    [
        -11397109935349.0 / 6675773540249.0,
        3843.0 / 706.0,
        -17219254887155.0 / 4939391667607.0,
    ],
];

/// Kennedy & Carpenter's `ARK4(3)6L[2]SA` with step-size control and order-3 dense output, for
/// systems that provide a [`SplitSystem`] through [`OdeSystem::as_split`] (the module docs
/// give the method and its sources).
#[derive(Debug, Clone)]
pub struct Ark436 {
    /// Relative tolerance.
    pub rtol: f64,
    /// Largest step, s.
    pub max_step: f64,
    /// Step budget over all calls.
    pub max_steps: u64,
    /// Take f_I(Z_i) of stages 2..6 from the stage solve, (Z_i - R_i) / (h gamma), instead of
    /// the value [`SplitSystem::rhs_split`] returns at Z_i. Both agree to rounding when the
    /// solve is exact; the solve's value is the one the stage equation implies (Shampine's
    /// remedy for inexact solves). Default: false (measured alike on `paper-fig9`).
    pub implicit_from_solve: bool,
    /// The step loop with dopri5's stabilized controller (order-3 estimate).
    driver: Driver<Stages, control::Stabilized>,
}

/// The stage storage of [`Ark436`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Stages {
    /// Copy of [`Ark436::implicit_from_solve`] for the current call.
    implicit_from_solve: bool,
    /// f_E, f_I and f = f_E + f_I at the stages, S blocks of length n each.
    fe: Vec<f64>,
    fi: Vec<f64>,
    k: Vec<f64>,
    /// R_i (kept only when `implicit_from_solve`).
    r: Vec<f64>,
    /// The stage value Z_i.
    z: Vec<f64>,
    ynew: Vec<f64>,
    /// Dense output: y_n and the coefficients of theta, theta^2, theta^3 (4 blocks of n).
    cont: Vec<f64>,
}

impl Ark436 {
    /// A new integrator with the given relative tolerance, largest step and step budget.
    pub fn new(rtol: f64, max_step: f64, max_steps: u64) -> Self {
        Ark436 {
            rtol,
            max_step,
            max_steps,
            implicit_from_solve: false,
            driver: Driver::new(Stages::default(), control::Stabilized::for_order(3)),
        }
    }
}

/// The interpolant of one ark436 step.
pub(crate) struct ArkDense<'a> {
    t0: f64,
    t1: f64,
    h: f64,
    cont: &'a [f64],
}

impl DenseStep for ArkDense<'_> {
    fn t_start(&self) -> f64 {
        self.t0
    }
    fn t_end(&self) -> f64 {
        self.t1
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        let n = out.len();
        let s = (t - self.t0) / self.h;
        let (y0, r) = self.cont.split_at(n);
        let (q1, r) = r.split_at(n);
        let (q2, q3) = r.split_at(n);
        let (q3, out) = (&q3[..n], &mut out[..n]);
        for i in 0..n {
            out[i] = y0[i] + s * (q1[i] + s * (q2[i] + s * q3[i]));
        }
    }
}

/// `out[k] = base[k] + sum_j c_j v_j[k]` (the loops unroll over the N vectors).
#[inline(always)]
fn lincomb<const N: usize>(out: &mut [f64], base: &[f64], c: &[f64; N], v: &[&[f64]; N]) {
    let n = out.len();
    let base = &base[..n];
    for vj in v {
        assert!(vj.len() >= n);
    }
    for k in 0..n {
        let mut s = 0.0;
        for j in 0..N {
            s += c[j] * v[j][k];
        }
        out[k] = base[k] + s;
    }
}

/// R_i = y + h sum_{j < i} (aE_ij fe_j + aI_ij fi_j) into `out` for stage i = M / 2, with `fe`,
/// `fi` the flat stage storage (blocks of length n = `out.len()`).
#[inline(always)]
fn stage_value<const M: usize>(out: &mut [f64], y: &[f64], h: f64, fe: &[f64], fi: &[f64]) {
    let (n, i) = (out.len(), M / 2);
    let mut c = [0.0; M];
    let mut v: [&[f64]; M] = [&[]; M];
    for j in 0..i {
        c[j] = h * AE[i][j];
        c[i + j] = h * AI[i][j];
        v[j] = &fe[j * n..][..n];
        v[i + j] = &fi[j * n..][..n];
    }
    lincomb(out, y, &c, &v);
}

/// The stages of block storage `k` (S blocks of length n) as slices.
#[inline(always)]
fn blocks(k: &[f64], n: usize) -> [&[f64]; S] {
    let mut v: [&[f64]; S] = [&[]; S];
    for (j, vj) in v.iter_mut().enumerate() {
        *vj = &k[j * n..][..n];
    }
    v
}

/// k_i = fe_i + fi_i in the flat stage storage.
#[inline(always)]
fn sum_stage(k: &mut [f64], fe: &[f64], fi: &[f64], i: usize, n: usize) {
    let (k, fe, fi) = (&mut k[i * n..][..n], &fe[i * n..][..n], &fi[i * n..][..n]);
    for j in 0..n {
        k[j] = fe[j] + fi[j];
    }
}

impl AdaptiveMethod for Stages {
    type System<'s> = dyn SplitSystem + 's;
    type Dense<'a> = ArkDense<'a>;
    /// The explicit tableau is not stiffly accurate: f(y_{n+1}) is one more evaluation.
    const FSAL: bool = false;

    fn resize(&mut self, n: usize) {
        if self.ynew.len() != n {
            self.fe = vec![0.0; S * n];
            self.fi = vec![0.0; S * n];
            self.k = vec![0.0; S * n];
            self.r = vec![0.0; n];
            self.z = vec![0.0; n];
            self.ynew = vec![0.0; n];
            self.cont = vec![0.0; 4 * n];
        }
    }

    #[inline]
    fn first_stage(
        &mut self,
        sys: &mut (dyn SplitSystem + '_),
        t: f64,
        y: &[f64],
        evals: &mut u64,
    ) {
        let n = y.len();
        sys.rhs_split(t, y, &mut self.fe[..n], &mut self.fi[..n]);
        *evals += 1;
        sum_stage(&mut self.k, &self.fe, &self.fi, 0, n);
    }

    #[inline]
    fn try_step(
        &mut self,
        sys: &mut (dyn SplitSystem + '_),
        weights: &Weights,
        t: f64,
        h: f64,
        y: &[f64],
        evals: &mut u64,
    ) -> f64 {
        let n = y.len();
        // Stages 2..6: R_i from the earlier stages, the implicit solve, f at Z_i.
        let hg = h * GAMMA;
        for (i, ci) in C.iter().enumerate().skip(1) {
            let ti = t + ci * h;
            let z = &mut self.z[..n];
            let (fe_done, fe_i) = self.fe.split_at_mut(i * n);
            let (fi_done, fi_i) = self.fi.split_at_mut(i * n);
            let (fe_i, fi_i) = (&mut fe_i[..n], &mut fi_i[..n]);
            match i {
                1 => stage_value::<2>(z, y, h, fe_done, fi_done),
                2 => stage_value::<4>(z, y, h, fe_done, fi_done),
                3 => stage_value::<6>(z, y, h, fe_done, fi_done),
                4 => stage_value::<8>(z, y, h, fe_done, fi_done),
                _ => stage_value::<10>(z, y, h, fe_done, fi_done),
            }
            if self.implicit_from_solve {
                self.r[..n].copy_from_slice(z);
            }
            sys.solve_implicit(ti, hg, z);
            sys.rhs_split(ti, z, fe_i, fi_i);
            if self.implicit_from_solve {
                let inv = 1.0 / hg;
                for ((f, zk), rk) in fi_i.iter_mut().zip(z.iter()).zip(&self.r[..n]) {
                    *f = (zk - rk) * inv;
                }
            }
            sum_stage(&mut self.k, &self.fe, &self.fi, i, n);
        }
        *evals += (S - 1) as u64;
        // Solution y_n + h sum b_j k_j, error estimate h sum (b_j - bhat_j) k_j and its
        // scaled norm, in one pass.
        let yn = &mut self.ynew[..n];
        let ks = blocks(&self.k, n);
        let cb: [f64; S] = B.map(|b| h * b);
        let mut ce = [0.0; S];
        for j in 0..S {
            ce[j] = h * (B[j] - BHAT[j]);
        }
        let y0 = &y[..n];
        let mut err = 0.0;
        for m in 0..n {
            let (mut s, mut e) = (0.0, 0.0);
            for j in 0..S {
                s += cb[j] * ks[j][m];
                e += ce[j] * ks[j][m];
            }
            yn[m] = y0[m] + s;
            let sc = weights.scale(m, y0[m], yn[m]);
            err += (e / sc) * (e / sc);
        }
        (err / n as f64).sqrt()
    }

    #[inline]
    fn accept(
        &mut self,
        _sys: &mut (dyn SplitSystem + '_),
        _t: f64,
        _t_new: f64,
        h: f64,
        y: &mut [f64],
        _evals: &mut u64,
    ) -> Result<()> {
        let n = y.len();
        let ks = blocks(&self.k, n);
        // Dense output: y_n, then h sum_j b*_jm k_j for m = 1..3.
        {
            let (c0, rest) = self.cont.split_at_mut(n);
            let (q1, rest) = rest.split_at_mut(n);
            let (q2, q3) = rest.split_at_mut(n);
            let q3 = &mut q3[..n];
            c0.copy_from_slice(y);
            let mut bs = [[0.0; S]; 3];
            for j in 0..S {
                for m in 0..3 {
                    bs[m][j] = h * BSTAR[j][m];
                }
            }
            for m in 0..n {
                let (mut a1, mut a2, mut a3) = (0.0, 0.0, 0.0);
                for j in 0..S {
                    a1 += bs[0][j] * ks[j][m];
                    a2 += bs[1][j] * ks[j][m];
                    a3 += bs[2][j] * ks[j][m];
                }
                q1[m] = a1;
                q2[m] = a2;
                q3[m] = a3;
            }
        }
        y.copy_from_slice(&self.ynew[..n]);
        Ok(())
    }

    fn dense(&mut self, t: f64, t_new: f64, h: f64) -> ArkDense<'_> {
        ArkDense {
            t0: t,
            t1: t_new,
            h,
            cont: &self.cont,
        }
    }
}

impl Integrator for Ark436 {
    fn name(&self) -> &'static str {
        "ark436 (Kennedy-Carpenter ARK4(3)6L[2]SA IMEX, order-3 dense output)"
    }

    fn stats(&self) -> Stats {
        self.driver.stats
    }

    fn integrate(
        &mut self,
        sys: &mut dyn OdeSystem,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        observer: &mut dyn FnMut(&dyn DenseStep),
    ) -> Result<()> {
        let Some(sys) = sys.as_split() else {
            return Err(Error::Integration {
                t: t0,
                reason: "ark436 needs a system split into explicit and implicit parts \
                         (OdeSystem::as_split returned None)"
                    .into(),
            });
        };
        let lim = Limits {
            rtol: self.rtol,
            max_step: self.max_step,
            max_steps: self.max_steps,
        };
        self.driver.method.implicit_from_solve = self.implicit_from_solve;
        self.driver.integrate(lim, sys, t0, t1, y, observer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (A c)_i for a tableau.
    fn ac(a: &[[f64; S]; S], v: &[f64; S]) -> [f64; S] {
        let mut out = [0.0; S];
        for i in 0..S {
            out[i] = (0..S).map(|j| a[i][j] * v[j]).sum();
        }
        out
    }
    fn dot(a: &[f64; S], b: &[f64; S]) -> f64 {
        (0..S).map(|i| a[i] * b[i]).sum()
    }
    fn pow(v: &[f64; S], p: i32) -> [f64; S] {
        v.map(|x| x.powi(p))
    }
    fn mul(a: &[f64; S], b: &[f64; S]) -> [f64; S] {
        let mut out = [0.0; S];
        for i in 0..S {
            out[i] = a[i] * b[i];
        }
        out
    }

    /// Residuals of the order conditions of an additive method with weights `w` (b or bhat) up
    /// to order `p` (4 or 3): every tree with each of its non-root vertices' tableau chosen from
    /// A_E or A_I (with equal nodes c for both, the conditions of all colourings of the trees
    /// up to order 4 reduce to these).
    fn order_residuals(w: &[f64; S], p: usize) -> Vec<(String, f64)> {
        let tabs = [("E", &AE), ("I", &AI)];
        let mut r = vec![
            ("sum w".to_string(), w.iter().sum::<f64>() - 1.0),
            ("w.c".into(), dot(w, &C) - 0.5),
        ];
        if p >= 3 {
            r.push(("w.c^2".into(), dot(w, &pow(&C, 2)) - 1.0 / 3.0));
            for (x, a) in tabs {
                r.push((format!("w.A{x}c"), dot(w, &ac(a, &C)) - 1.0 / 6.0));
            }
        }
        if p >= 4 {
            r.push(("w.c^3".into(), dot(w, &pow(&C, 3)) - 0.25));
            for (x, a) in tabs {
                r.push((
                    format!("w.(c*A{x}c)"),
                    dot(w, &mul(&C, &ac(a, &C))) - 1.0 / 8.0,
                ));
                r.push((
                    format!("w.A{x}c^2"),
                    dot(w, &ac(a, &pow(&C, 2))) - 1.0 / 12.0,
                ));
                for (yn, a2) in tabs {
                    r.push((
                        format!("w.A{x}A{yn}c"),
                        dot(w, &ac(a, &ac(a2, &C))) - 1.0 / 24.0,
                    ));
                }
            }
        }
        r
    }

    #[test]
    fn tableau_has_consistent_rows_and_weights() {
        for (name, a) in [("E", &AE), ("I", &AI)] {
            for i in 0..S {
                let s: f64 = a[i].iter().sum();
                assert!(
                    (s - C[i]).abs() < 1e-15,
                    "row sum {name}{i}: {s} vs {}",
                    C[i]
                );
            }
        }
        // Explicit part strictly lower triangular, implicit part ESDIRK with diagonal gamma.
        for i in 0..S {
            for j in i..S {
                assert_eq!(AE[i][j], 0.0);
                if j > i || i == 0 {
                    assert_eq!(AI[i][j], 0.0);
                } else {
                    assert_eq!(AI[i][i], GAMMA);
                }
            }
        }
        // Stiffly accurate implicit part.
        assert_eq!(AI[S - 1], B);
        assert_eq!(C[S - 1], 1.0);
        // The explicit part is not: its last row differs from b (hence f(y_{n+1}) costs one
        // more evaluation per step).
        assert!((0..S).any(|j| (AE[S - 1][j] - B[j]).abs() > 1e-3));
    }

    #[test]
    fn tableau_meets_the_order_conditions() {
        // Order 4 for b (explicit, implicit and coupling conditions), 3 for the embedded
        // weights, to rounding.
        for (w, p, tol) in [(&B, 4, 1e-14), (&BHAT, 3, 1e-14)] {
            for (name, res) in order_residuals(w, p) {
                assert!(
                    res.abs() < tol,
                    "order {p} condition {name}: residual {res:e}"
                );
            }
        }
        // The embedded method is genuinely of order 3: it misses an order-4 condition.
        let worst = order_residuals(&BHAT, 4)
            .iter()
            .map(|(_, r)| r.abs())
            .fold(0.0, f64::max);
        assert!(worst > 1e-4, "{worst}");
    }

    #[test]
    fn dense_output_is_third_order_and_ends_on_b() {
        // b*_j(1) = b_j, and sum_j b*_j(theta) phi_j = theta^q / gamma(tree) for the trees up
        // to order 3, coefficient by coefficient of theta^k.
        for j in 0..S {
            let s: f64 = BSTAR[j].iter().sum();
            assert!((s - B[j]).abs() < 1e-13, "b*_{j}(1) = {s} vs {}", B[j]);
        }
        let coef = |phi: &[f64; S], k: usize| (0..S).map(|j| BSTAR[j][k] * phi[j]).sum::<f64>();
        let ones = [1.0; S];
        let c2 = pow(&C, 2);
        let mut conds: Vec<([f64; S], [f64; 3])> = vec![
            (ones, [1.0, 0.0, 0.0]),
            (C, [0.0, 0.5, 0.0]),
            (c2, [0.0, 0.0, 1.0 / 3.0]),
        ];
        for a in [&AE, &AI] {
            conds.push((ac(a, &C), [0.0, 0.0, 1.0 / 6.0]));
        }
        for (phi, want) in conds {
            for (k, w) in want.iter().enumerate() {
                let got = coef(&phi, k);
                assert!((got - w).abs() < 1e-11, "theta^{}: {got} vs {w}", k + 1);
            }
        }
    }

    #[test]
    fn implicit_part_is_l_stable() {
        // R(z) = 1 + z b^T (I - z A_I)^-1 1 by forward substitution; |R| <= 1 on the left
        // half-plane samples and R(z) -> 0 as z -> -infinity.
        let r = |zr: f64, zi: f64| -> f64 {
            // Complex stage values u_i = 1 + z sum_j a_ij u_j.
            let mut u = [(0.0f64, 0.0f64); S];
            for i in 0..S {
                let (mut sr, mut si) = (1.0, 0.0);
                for j in 0..i {
                    let (ur, ui) = u[j];
                    sr += AI[i][j] * (zr * ur - zi * ui);
                    si += AI[i][j] * (zr * ui + zi * ur);
                }
                // u_i (1 - gamma z) = s.
                let (dr, di) = (1.0 - GAMMA * zr, -GAMMA * zi);
                let d2 = dr * dr + di * di;
                u[i] = if i == 0 {
                    (1.0, 0.0)
                } else {
                    ((sr * dr + si * di) / d2, (si * dr - sr * di) / d2)
                };
            }
            // Stiffly accurate: R = u_S.
            (u[S - 1].0.powi(2) + u[S - 1].1.powi(2)).sqrt()
        };
        for zr in [-1e-2, -1.0, -10.0, -100.0, -1e4] {
            for zi in [0.0, 1.0, 10.0, 100.0, -50.0] {
                assert!(r(zr, zi) <= 1.0 + 1e-12, "|R({zr}+{zi}i)| = {}", r(zr, zi));
            }
        }
        assert!(r(-1e8, 0.0) < 1e-6, "{}", r(-1e8, 0.0));
        for zi in [1.0, 10.0, 1e3] {
            assert!(r(0.0, zi) <= 1.0 + 1e-12);
        }
    }
}
