//! Dormand–Prince 5(4) with FSAL, dopri5's stabilized step control and Hairer's 4th-order
//! dense output (the method of `dopri5`: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary
//! Differential Equations I*, 2nd ed., Springer 1993, Section II.5, and the dense output
//! `contd5` of Section II.6): 6 evaluations per attempted step, the 7th stage
//! f(t + h, y_new) being the next step's first. The step loop is the [`super::driver`]'s.

use std::cell::{Cell, OnceCell};

use super::control::{self, Weights};
use super::driver::{AdaptiveMethod, Driver, Limits};
use super::{DenseStep, Integrator, OdeSystem, Stats};
use crate::error::Result;

/// Dormand–Prince 5(4) with step-size control and dense output.
///
/// Step control is Hairer's `dopri5` controller with its default stabilization (beta = 0.04):
/// near the stability boundary of the stiff motor-flux modes it rejects far fewer steps than
/// the plain controller. The loops run over flat stage storage with the error weights computed
/// once per call (`docs/performance.md`).
#[derive(Debug, Clone)]
pub struct Dp54 {
    /// Relative tolerance.
    pub rtol: f64,
    /// Largest step, s.
    pub max_step: f64,
    /// Step budget over all calls.
    pub max_steps: u64,
    /// The step loop with dopri5's stabilized controller (order-4 estimate).
    driver: Driver<Stages, control::Stabilized>,
}

/// The stage storage of [`Dp54`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Stages {
    /// Seven blocks of length n: k_2..k_6 in blocks 1..5, k_1 and k_7 in blocks 0 and 6 or,
    /// after every other accepted step, in blocks 6 and 0 ([`Stages::k1_last`]): a step's
    /// k_7 is the next step's k_1 (FSAL) without a copy, and stays beside the step's own k_1
    /// until the step's interpolant is done with both.
    k: Vec<f64>,
    /// Whether k_1 is in block 6 and k_7 in block 0.
    k1_last: bool,
    /// Which compilation of the loops runs.
    loops: Loops,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    /// The state at the start of the step last accepted (for its interpolant).
    yold: Vec<f64>,
    /// The error estimate of a step without its k_7 term, and the error scales ([`last_stage`]).
    err: Vec<f64>,
    scale: Vec<f64>,
    /// Dense-output coefficients, 5 blocks of length n, computed on the first evaluation of
    /// a step's interpolant (a step without an output point does not compute them).
    cont: Vec<f64>,
}

// Dormand & Prince (1980) coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer, Norsett & Wanner, dopri5 `contd5`).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

impl Dp54 {
    /// A new integrator with the given relative tolerance, largest step and step budget.
    pub fn new(rtol: f64, max_step: f64, max_steps: u64) -> Self {
        Dp54 {
            rtol,
            max_step,
            max_steps,
            driver: Driver::new(
                Stages {
                    loops: Loops::detect(),
                    ..Stages::default()
                },
                control::Stabilized::for_order(4),
            ),
        }
    }

    /// Runs the baseline compilation of the loops whatever the CPU has (the AVX2 one gives the
    /// same bits; tests compare the two).
    #[cfg(test)]
    pub(crate) fn portable(mut self) -> Self {
        self.driver.method.loops = Loops::Portable;
        self
    }

    /// Which compilation of the loops runs.
    #[cfg(test)]
    pub(crate) fn loops(&self) -> Loops {
        self.driver.method.loops
    }
}

/// Which compilation of dp54's loops (stage sums, error norm, dense-output coefficients and
/// evaluation) runs: the target's baseline (2-wide SSE2 on x86-64), or, on an x86-64 CPU with
/// AVX2, the same source compiled with AVX2 enabled (4-wide), chosen once per integrator. Not
/// with FMA: a fused multiply-add rounds once where a multiply and an add round twice, so it
/// would change the results; AVX2's adds, multiplies, divisions and maxima round element by
/// element as SSE2's do, and the sums keep their order, so both give the same bits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) enum Loops {
    /// The target's baseline.
    #[default]
    Portable,
    /// Compiled with AVX2 (only ever chosen where the CPU has it).
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Loops {
    /// AVX2 where the CPU has it, else the baseline.
    pub(crate) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Loops::Avx2;
        }
        Loops::Portable
    }
}

/// Defines the two compilations of a loop `$body` (an `#[inline(always)]` function): `$base`
/// for the target's baseline and, on x86-64, `$avx2` with AVX2, plus a method `$name` of
/// [`Loops`] that calls the chosen one. The loops are functions of their own that are not
/// inlined: their slices are then distinct arguments, which the compiler knows not to overlap,
/// and the loops are vectorized without run-time overlap checks (which cost more than the loop
/// at tens of states).
macro_rules! two_compilations {
    ($name:ident, $base:ident, $avx2:ident, $body:ident, ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?) => {
        #[inline(never)]
        #[allow(clippy::too_many_arguments)]
        fn $base($($arg: $ty),*) $(-> $ret)? {
            $body($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[inline(never)]
        #[allow(clippy::too_many_arguments)]
        fn $avx2($($arg: $ty),*) $(-> $ret)? {
            $body($($arg),*)
        }

        impl Loops {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn $name(self, $($arg: $ty),*) $(-> $ret)? {
                match self {
                    Loops::Portable => $base($($arg),*),
                    // SAFETY: `Avx2` is chosen only where the CPU has AVX2 (`Loops::detect`).
                    #[cfg(target_arch = "x86_64")]
                    Loops::Avx2 => unsafe { $avx2($($arg),*) },
                }
            }
        }
    };
}

two_compilations!(last_stage, last_stage_base, last_stage_avx2, last_stage_body, (
    yn: &mut [f64],
    e: &mut [f64],
    sc: &mut [f64],
    y: &[f64],
    k: [&[f64]; 5],
    h: f64,
    rel: &[f64],
    abs: &[f64],
));
two_compilations!(dense_coefficients, dense_coefficients_base, dense_coefficients_avx2, dense_coefficients_body, (
    c0: &mut [f64],
    c1: &mut [f64],
    c2: &mut [f64],
    c3: &mut [f64],
    c4: &mut [f64],
    y: &[f64],
    yn: &[f64],
    k: [&[f64]; 6],
    h: f64,
));

/// [`dense_eval_blocks`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn dense_eval_avx2(cont: &[f64], s: f64, out: &mut [f64]) {
    dense_eval_blocks(cont, s, out)
}

impl Loops {
    /// The interpolant (the baseline compilation inline: it is the hot path of every sample).
    #[inline(always)]
    fn dense_eval(self, cont: &[f64], s: f64, out: &mut [f64]) {
        match self {
            Loops::Portable => dense_eval_body(cont, s, out),
            // SAFETY: `Avx2` is chosen only where the CPU has AVX2 (`Loops::detect`).
            #[cfg(target_arch = "x86_64")]
            Loops::Avx2 => unsafe { dense_eval_avx2(cont, s, out) },
        }
    }
}

/// The interpolant of one dp54 step (`contd5`). Its coefficients are computed on its first
/// [`DenseStep::eval`] from what the step left in the stage storage, into `out`, and kept for
/// the step's other output points.
pub(crate) struct Dp54Dense<'a> {
    t0: f64,
    t1: f64,
    h: f64,
    /// The coefficients, once computed.
    cont: OnceCell<&'a [f64]>,
    /// Where they go (taken by the first evaluation).
    out: Cell<&'a mut [f64]>,
    y: &'a [f64],
    yn: &'a [f64],
    /// k_1, k_3..k_7.
    k: [&'a [f64]; 6],
    loops: Loops,
}

impl Dp54Dense<'_> {
    /// The first evaluation: computes the coefficients, then evaluates. Kept out of
    /// [`DenseStep::eval`], whose other calls then need no registers saved for it.
    #[cold]
    #[inline(never)]
    fn eval_first(&self, t: f64, out: &mut [f64]) {
        let cont = self.cont.get_or_init(|| {
            let cont = self.out.take();
            let n = self.y.len();
            let (c0, r) = cont.split_at_mut(n);
            let (c1, r) = r.split_at_mut(n);
            let (c2, r) = r.split_at_mut(n);
            let (c3, c4) = r.split_at_mut(n);
            self.loops
                .dense_coefficients(c0, c1, c2, c3, c4, self.y, self.yn, self.k, self.h);
            cont
        });
        self.loops.dense_eval(cont, (t - self.t0) / self.h, out);
    }
}

impl DenseStep for Dp54Dense<'_> {
    fn t_start(&self) -> f64 {
        self.t0
    }
    fn t_end(&self) -> f64 {
        self.t1
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        match self.cont.get() {
            Some(cont) => self.loops.dense_eval(cont, (t - self.t0) / self.h, out),
            None => self.eval_first(t, out),
        }
    }
}

/// The interpolant with coefficients `cont` at s = (t - t0) / h into `out`.
#[inline(always)]
fn dense_eval_body(cont: &[f64], s: f64, out: &mut [f64]) {
    let n = out.len();
    let s1 = 1.0 - s;
    let (c0, r) = cont.split_at(n);
    let (c1, r) = r.split_at(n);
    let (c2, r) = r.split_at(n);
    let (c3, c4) = r.split_at(n);
    let (c4, out) = (&c4[..n], &mut out[..n]);
    for i in 0..n {
        out[i] = c0[i] + s * (c1[i] + s1 * (c2[i] + s * (c3[i] + s1 * c4[i])));
    }
}

/// [`dense_eval_body`] in blocks of 4 states, then the rest one by one: the same operations on
/// every state (the same bits). With AVX2 a plain loop is vectorized 8 states at a time and
/// leaves up to 7 to scalar code (4 of 20), a block of 4 is one 4-wide operation; with SSE2
/// the plain loop is the cheaper one.
#[inline(always)]
fn dense_eval_blocks(cont: &[f64], s: f64, out: &mut [f64]) {
    let n = out.len();
    let s1 = 1.0 - s;
    let (c0, r) = cont.split_at(n);
    let (c1, r) = r.split_at(n);
    let (c2, r) = r.split_at(n);
    let (c3, c4) = r.split_at(n);
    let (c4, out) = (&c4[..n], &mut out[..n]);
    let one = |a: f64, b: f64, c: f64, d: f64, e: f64| a + s * (b + s1 * (c + s * (d + s1 * e)));
    let (o4, ot) = out.as_chunks_mut::<4>();
    let (a4, at) = c0.as_chunks::<4>();
    let (b4, bt) = c1.as_chunks::<4>();
    let (q4, qt) = c2.as_chunks::<4>();
    let (d4, dt) = c3.as_chunks::<4>();
    let (e4, et) = c4.as_chunks::<4>();
    for (((((o, a), b), c), d), e) in o4.iter_mut().zip(a4).zip(b4).zip(q4).zip(d4).zip(e4) {
        for j in 0..4 {
            o[j] = one(a[j], b[j], c[j], d[j], e[j]);
        }
    }
    for (((((o, a), b), c), d), e) in ot.iter_mut().zip(at).zip(bt).zip(qt).zip(dt).zip(et) {
        *o = one(*a, *b, *c, *d, *e);
    }
}

/// `out = y + h * sum_j a_j k_j` over the first stages, without bounds checks in the loop.
#[inline(always)]
fn stage(out: &mut [f64], y: &[f64], h: f64, ks: &[&[f64]], a: &[f64]) {
    let n = out.len();
    let (out, y) = (&mut out[..n], &y[..n]);
    match ks.len() {
        1 => {
            let k0 = &ks[0][..n];
            for i in 0..n {
                out[i] = y[i] + h * (a[0] * k0[i]);
            }
        }
        2 => {
            let (k0, k1) = (&ks[0][..n], &ks[1][..n]);
            for i in 0..n {
                out[i] = y[i] + h * (a[0] * k0[i] + a[1] * k1[i]);
            }
        }
        3 => {
            let (k0, k1, k2) = (&ks[0][..n], &ks[1][..n], &ks[2][..n]);
            for i in 0..n {
                out[i] = y[i] + h * (a[0] * k0[i] + a[1] * k1[i] + a[2] * k2[i]);
            }
        }
        4 => {
            let (k0, k1, k2, k3) = (&ks[0][..n], &ks[1][..n], &ks[2][..n], &ks[3][..n]);
            for i in 0..n {
                out[i] = y[i] + h * (a[0] * k0[i] + a[1] * k1[i] + a[2] * k2[i] + a[3] * k3[i]);
            }
        }
        _ => {
            let (k0, k1, k2, k3, k4) = (
                &ks[0][..n],
                &ks[1][..n],
                &ks[2][..n],
                &ks[3][..n],
                &ks[4][..n],
            );
            for i in 0..n {
                out[i] = y[i]
                    + h * (a[0] * k0[i]
                        + a[1] * k1[i]
                        + a[2] * k2[i]
                        + a[3] * k3[i]
                        + a[4] * k4[i]);
            }
        }
    }
}

/// The last stage `y_new = y + h (a_71 k_1 + a_73 k_3 + ... + a_76 k_6)` and, in the same pass,
/// what the error norm needs of the step but k_7: the sum `e = e_1 k_1 + e_3 k_3 + ... + e_6
/// k_6` and the error scale `sc = rel max(|y|, |y_new|) + abs` of every state (the terms of
/// [`Weights`] in the same order: [`error_norm`] then gives the norm bit for bit).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn last_stage_body(
    yn: &mut [f64],
    e: &mut [f64],
    sc: &mut [f64],
    y: &[f64],
    k: [&[f64]; 5],
    h: f64,
    rel: &[f64],
    abs: &[f64],
) {
    let n = y.len();
    let (yn, e, sc, rel, abs) = (
        &mut yn[..n],
        &mut e[..n],
        &mut sc[..n],
        &rel[..n],
        &abs[..n],
    );
    let [k1, k3, k4, k5, k6] = k;
    let (k1, k3, k4, k5, k6) = (&k1[..n], &k3[..n], &k4[..n], &k5[..n], &k6[..n]);
    for i in 0..n {
        let ynew = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        yn[i] = ynew;
        e[i] = E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i];
        sc[i] = rel[i] * y[i].abs().max(ynew.abs()) + abs[i];
    }
}

/// The RMS norm of the error estimate `h (e + e_7 k_7)` against the scales `sc`
/// ([`last_stage_body`]).
#[inline(always)]
fn error_norm(e: &[f64], sc: &[f64], k7: &[f64], h: f64) -> f64 {
    let n = e.len();
    let (sc, k7) = (&sc[..n], &k7[..n]);
    let mut sum = 0.0;
    for i in 0..n {
        let q = h * (e[i] + E7 * k7[i]) / sc[i];
        sum += q * q;
    }
    (sum / n as f64).sqrt()
}

/// The dense-output coefficients of `dopri5` (`rcont1..rcont5`) into c0..c4 from y, y_new and the
/// stages k_1, k_3..k_7 of a step `h`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn dense_coefficients_body(
    c0: &mut [f64],
    c1: &mut [f64],
    c2: &mut [f64],
    c3: &mut [f64],
    c4: &mut [f64],
    y: &[f64],
    yn: &[f64],
    k: [&[f64]; 6],
    h: f64,
) {
    let n = y.len();
    let (c0, c1, c2, c3, c4) = (
        &mut c0[..n],
        &mut c1[..n],
        &mut c2[..n],
        &mut c3[..n],
        &mut c4[..n],
    );
    let yn = &yn[..n];
    let [k1, k3, k4, k5, k6, k7] = k;
    let (k1, k3, k4, k5, k6, k7) = (&k1[..n], &k3[..n], &k4[..n], &k5[..n], &k6[..n], &k7[..n]);
    for i in 0..n {
        let ydiff = yn[i] - y[i];
        let bspl = h * k1[i] - ydiff;
        c0[i] = y[i];
        c1[i] = ydiff;
        c2[i] = bspl;
        c3[i] = ydiff - h * k7[i] - bspl;
        c4[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
    }
}

/// The seven stage blocks of `k` (length n each) in the order k_1..k_7: k_1 and k_7 in blocks
/// 0 and 6, or 6 and 0 when `k1_last`.
#[inline(always)]
fn stage_blocks(k: &mut [f64], n: usize, k1_last: bool) -> [&mut [f64]; 7] {
    let (b0, r) = k.split_at_mut(n);
    let (b1, r) = r.split_at_mut(n);
    let (b2, r) = r.split_at_mut(n);
    let (b3, r) = r.split_at_mut(n);
    let (b4, r) = r.split_at_mut(n);
    let (b5, b6) = r.split_at_mut(n);
    let b6 = &mut b6[..n];
    if k1_last {
        [b6, b1, b2, b3, b4, b5, b0]
    } else {
        [b0, b1, b2, b3, b4, b5, b6]
    }
}

impl Stages {
    /// The block of k_1.
    #[inline]
    fn k1(&mut self, n: usize) -> &mut [f64] {
        let at = if self.k1_last { 6 * n } else { 0 };
        &mut self.k[at..at + n]
    }
}

/// The stages of a step of size `h` from (t, y), y_new, and the error norm (of
/// [`AdaptiveMethod::try_step`]).
#[inline(always)]
fn step_body(
    st: &mut Stages,
    sys: &mut (dyn OdeSystem + '_),
    weights: &Weights,
    t: f64,
    h: f64,
    y: &[f64],
) -> f64 {
    let n = y.len();
    let [k1, k2, k3, k4, k5, k6, k7] = stage_blocks(&mut st.k, n, st.k1_last);
    let yt = &mut st.ytmp[..n];
    stage(yt, y, h, &[k1], &[A21]);
    sys.rhs(t + C2 * h, yt, k2);
    stage(yt, y, h, &[k1, k2], &[A31, A32]);
    sys.rhs(t + C3 * h, yt, k3);
    stage(yt, y, h, &[k1, k2, k3], &[A41, A42, A43]);
    sys.rhs(t + C4 * h, yt, k4);
    stage(yt, y, h, &[k1, k2, k3, k4], &[A51, A52, A53, A54]);
    sys.rhs(t + C5 * h, yt, k5);
    stage(yt, y, h, &[k1, k2, k3, k4, k5], &[A61, A62, A63, A64, A65]);
    sys.rhs(t + h, yt, k6);
    let yn = &mut st.ynew[..n];
    let (e, sc) = (&mut st.err[..n], &mut st.scale[..n]);
    let (rel, abs) = weights.parts();
    st.loops
        .last_stage(yn, e, sc, y, [k1, k3, k4, k5, k6], h, rel, abs);
    sys.rhs(t + h, yn, k7);
    error_norm(e, sc, k7, h)
}

/// [`step_body`] compiled with AVX2 (the right-hand side it calls keeps its own compilation).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn step_avx2(
    st: &mut Stages,
    sys: &mut (dyn OdeSystem + '_),
    weights: &Weights,
    t: f64,
    h: f64,
    y: &[f64],
) -> f64 {
    step_body(st, sys, weights, t, h, y)
}

impl AdaptiveMethod for Stages {
    type System<'s> = dyn OdeSystem + 's;
    type Dense<'a> = Dp54Dense<'a>;
    const FSAL: bool = true;

    fn resize(&mut self, n: usize) {
        if self.ytmp.len() != n {
            self.k = vec![0.0; 7 * n];
            self.k1_last = false;
            self.cont = vec![0.0; 5 * n];
            self.ytmp = vec![0.0; n];
            self.ynew = vec![0.0; n];
            self.yold = vec![0.0; n];
            self.err = vec![0.0; n];
            self.scale = vec![0.0; n];
        }
    }

    #[inline]
    fn first_stage(&mut self, sys: &mut (dyn OdeSystem + '_), t: f64, y: &[f64], evals: &mut u64) {
        let n = y.len();
        sys.rhs(t, y, self.k1(n));
        *evals += 1;
    }

    #[inline]
    fn try_step(
        &mut self,
        sys: &mut (dyn OdeSystem + '_),
        weights: &Weights,
        t: f64,
        h: f64,
        y: &[f64],
        evals: &mut u64,
    ) -> f64 {
        *evals += 6;
        match self.loops {
            Loops::Portable => step_body(self, sys, weights, t, h, y),
            // SAFETY: `Avx2` is chosen only where the CPU has AVX2 (`Loops::detect`).
            #[cfg(target_arch = "x86_64")]
            Loops::Avx2 => unsafe { step_avx2(self, sys, weights, t, h, y) },
        }
    }

    /// The new state into `y`, the old one kept for the interpolant; this step's k_7 becomes
    /// the next step's k_1 by swapping the roles of blocks 0 and 6. The interpolant's
    /// coefficients wait for its first evaluation ([`Dp54Dense`]).
    #[inline]
    fn accept(
        &mut self,
        _sys: &mut (dyn OdeSystem + '_),
        _t: f64,
        _t_new: f64,
        _h: f64,
        y: &mut [f64],
        _evals: &mut u64,
    ) -> Result<()> {
        let n = y.len();
        self.yold[..n].copy_from_slice(y);
        y.copy_from_slice(&self.ynew[..n]);
        self.k1_last = !self.k1_last;
        Ok(())
    }

    #[inline]
    fn dense(&mut self, t: f64, t_new: f64, h: f64) -> Dp54Dense<'_> {
        let n = self.yold.len();
        // The step's k_1 is the block of the next step's k_7, and the other way round.
        let [k7, _, k3, k4, k5, k6, k1] = stage_blocks(&mut self.k, n, self.k1_last);
        Dp54Dense {
            t0: t,
            t1: t_new,
            h,
            cont: OnceCell::new(),
            out: Cell::new(&mut self.cont),
            y: &self.yold,
            yn: &self.ynew,
            k: [k1, k3, k4, k5, k6, k7],
            loops: self.loops,
        }
    }
}

impl Integrator for Dp54 {
    fn name(&self) -> &'static str {
        "dp54 (Dormand-Prince 5(4), dense output)"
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
        let lim = Limits {
            rtol: self.rtol,
            max_step: self.max_step,
            max_steps: self.max_steps,
        };
        self.driver.integrate(lim, sys, t0, t1, y, observer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A forced, damped oscillator driving a decaying mode.
    struct Forced;
    impl OdeSystem for Forced {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -40.0 * y[0] - 0.3 * y[1] + (7.0 * t).sin();
            dy[2] = -5.0 * y[2] + y[0];
        }
    }

    #[test]
    fn fused_error_norm_is_the_weighted_rms_norm_bit_for_bit() {
        // The last stage computes the error estimate's terms but k_7 and the scales in its
        // pass; the norm after k_7 must be what the one-pass definition gives, to the bit,
        // for relative and absolute states, signs, and magnitudes far apart.
        let n = 23;
        let v = |j: usize, i: usize| {
            ((i * 7 + j * 13) as f64 * 0.37).sin() * 10f64.powi((i % 7) as i32 - 3)
        };
        let k: Vec<Vec<f64>> = (0..7).map(|j| (0..n).map(|i| v(j, i)).collect()).collect();
        let y: Vec<f64> = (0..n).map(|i| v(9, i) * 100.0).collect();
        struct Sys(usize);
        impl OdeSystem for Sys {
            fn dim(&self) -> usize {
                self.0
            }
            fn rhs(&mut self, _t: f64, _y: &[f64], _dy: &mut [f64]) {}
            fn scale(&self, i: usize) -> f64 {
                [1.0, 1e-3, 20.0][i % 3]
            }
            fn relative(&self, i: usize) -> bool {
                i % 4 != 1
            }
        }
        let mut w = Weights::default();
        w.prepare(&Sys(n), 1e-4, n);
        let (rel, abs) = w.parts();
        for h in [1e-3, 0.0123, 0.05] {
            let (mut yn, mut e, mut sc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            last_stage_body(
                &mut yn,
                &mut e,
                &mut sc,
                &y,
                [&k[0], &k[2], &k[3], &k[4], &k[5]],
                h,
                rel,
                abs,
            );
            let mut yt = vec![0.0; n];
            stage(
                &mut yt,
                &y,
                h,
                &[&k[0], &k[2], &k[3], &k[4], &k[5]],
                &[A71, A73, A74, A75, A76],
            );
            assert_eq!(yn, yt);
            let reference = w.norm(&y, &yn, |i| {
                h * (E1 * k[0][i]
                    + E3 * k[2][i]
                    + E4 * k[3][i]
                    + E5 * k[4][i]
                    + E6 * k[5][i]
                    + E7 * k[6][i])
            });
            let fused = error_norm(&e, &sc, &k[6], h);
            assert!(reference > 0.0 && reference.is_finite());
            assert_eq!(fused.to_bits(), reference.to_bits(), "h = {h}");
        }
    }

    #[test]
    fn avx2_loops_give_the_bits_of_the_portable_ones_on_paper_fig9() {
        // The whole fast-setting run of paper-fig9 (40 s, 5 000 steps, 40 001 samples of 20
        // states) through the loops the CPU gets and through the baseline ones: the same
        // steps, the same samples, the same final state, value for value. (On a CPU without
        // AVX2 both runs take the baseline loops and the comparison holds trivially.)
        let model = crate::scenarios::builtin("paper-fig9")
            .unwrap()
            .validate()
            .unwrap();
        let d = crate::dynamics::Dynamics::with_energy(&model, false);
        let run = |mut dp: Dp54| {
            let mut rec = crate::simulate::StateRecord::default();
            let y = crate::simulate::simulate_states(&d, &mut dp, &mut rec).unwrap();
            (rec, y, dp.stats())
        };
        let chosen = Dp54::new(1e-4, 0.05, 10_000_000);
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            chosen.loops() == Loops::Avx2,
            std::arch::is_x86_feature_detected!("avx2")
        );
        let portable = Dp54::new(1e-4, 0.05, 10_000_000).portable();
        assert_eq!(portable.loops(), Loops::Portable);
        let (a, ya, sa) = run(chosen);
        let (b, yb, sb) = run(portable);
        assert_eq!(sa, sb);
        assert!(sa.steps > 1000, "{sa:?}");
        assert_eq!(a.t, b.t);
        assert_eq!(a.y.len(), b.y.len());
        assert!(a.y.len() > 20 * 40_000);
        let same =
            a.y.iter()
                .zip(&b.y)
                .filter(|(p, q)| p == q && p.to_bits() == q.to_bits());
        assert_eq!(same.count(), a.y.len());
        assert!(ya == yb);
        // Not a trivial run: the rotors turn.
        assert!(ya.iter().any(|v| v.abs() > 100.0), "{ya:?}");
    }

    /// One output: step index, t, y(t).
    type Output = (usize, f64, Vec<f64>);

    /// The interpolant at 0, 0.5, 0.3, 0.5 and 1 of every `every`-th accepted step (rtol 1e-6).
    fn outputs(every: usize) -> Vec<Output> {
        let mut dp = Dp54::new(1e-6, 0.05, 100_000);
        let mut y = vec![1.0, 0.0, 0.5];
        let (mut out, mut step) = (Vec::new(), 0);
        dp.integrate(&mut Forced, 0.0, 8.0, &mut y, &mut |d| {
            if step % every == 0 {
                for f in [0.0, 0.5, 0.3, 0.5, 1.0] {
                    let t = d.t_start() + f * (d.t_end() - d.t_start());
                    let mut v = vec![0.0; 3];
                    d.eval(t, &mut v);
                    out.push((step, t, v));
                }
            }
            step += 1;
        })
        .unwrap();
        out
    }

    #[test]
    fn interpolant_is_the_same_whichever_steps_are_evaluated() {
        // The coefficients are computed on a step's first evaluation: a run that evaluates
        // every third step gives, on those steps, what a run that evaluates every step gives,
        // bit for bit (nothing of a skipped step leaks into the next), and a second
        // evaluation at the same point repeats the first.
        let all = outputs(1);
        let some = outputs(3);
        assert!(all.len() > 1000, "{} outputs", all.len());
        let expected: Vec<Output> = all.iter().filter(|o| o.0 % 3 == 0).cloned().collect();
        assert_eq!(some, expected);
        for w in all.chunks(5) {
            assert_eq!(w[1], w[3]);
        }
        // And it is the step's solution: at the midpoint within the tolerance of a run 1e5
        // times tighter from the step's start (its value at s = 0, the state there exactly; a
        // mix-up of the step's first and last stages would be off by ~1e-2).
        let mut worst = 0.0f64;
        for w in all.chunks(5) {
            let ((_, t0, y0), (_, tm, ym)) = (&w[0], &w[1]);
            let mut y = y0.clone();
            Dp54::new(1e-11, 0.05, 100_000)
                .integrate(&mut Forced, *t0, *tm, &mut y, &mut |_| {})
                .unwrap();
            for (a, b) in ym.iter().zip(&y) {
                worst = worst.max((a - b).abs());
            }
        }
        assert!(worst < 5e-6 && worst > 0.0, "{worst}");
    }
}
