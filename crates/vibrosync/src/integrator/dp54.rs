//! Dormand–Prince 5(4) with FSAL, dopri5's stabilized step control and Hairer's 4th-order
//! dense output (the method of `dopri5`: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary
//! Differential Equations I*, 2nd ed., Springer 1993, Section II.5, and the dense output
//! `contd5` of Section II.6): 6 evaluations per attempted step, the 7th stage
//! f(t + h, y_new) being the next step's first. The step loop is the [`super::driver`]'s.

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
    /// Stages k_1..k_7, each of length n, one after the other.
    k: Vec<f64>,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    /// Dense-output coefficients, 5 blocks of length n.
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
            driver: Driver::new(Stages::default(), control::Stabilized::for_order(4)),
        }
    }
}

/// The interpolant of one dp54 step (`contd5`).
pub(crate) struct Dp54Dense<'a> {
    t0: f64,
    t1: f64,
    h: f64,
    cont: &'a [f64],
}

impl DenseStep for Dp54Dense<'_> {
    fn t_start(&self) -> f64 {
        self.t0
    }
    fn t_end(&self) -> f64 {
        self.t1
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        let n = out.len();
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let (c0, r) = self.cont.split_at(n);
        let (c1, r) = r.split_at(n);
        let (c2, r) = r.split_at(n);
        let (c3, c4) = r.split_at(n);
        let (c4, out) = (&c4[..n], &mut out[..n]);
        for i in 0..n {
            out[i] = c0[i] + s * (c1[i] + s1 * (c2[i] + s * (c3[i] + s1 * c4[i])));
        }
    }
}

/// `out = y + h * sum_j a_j k_j` over the first stages, without bounds checks in the loop.
#[inline]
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

/// The dense-output coefficients of `dopri5` (`rcont1..rcont5`) into c0..c4 from y, y_new and the
/// stages k_1, k_3..k_7 of a step `h`. A function of its own that is not inlined: its output
/// slices are then distinct arguments, which the compiler knows not to overlap the inputs, and
/// the loop is vectorized without run-time overlap checks (which cost more than the loop at
/// tens of states).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn dense_coefficients(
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
    let [k1, k3, k4, k5, k6, k7] = k.map(|kj| &kj[..n]);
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

impl AdaptiveMethod for Stages {
    type System<'s> = dyn OdeSystem + 's;
    type Dense<'a> = Dp54Dense<'a>;
    const FSAL: bool = true;

    fn resize(&mut self, n: usize) {
        if self.ytmp.len() != n {
            self.k = vec![0.0; 7 * n];
            self.cont = vec![0.0; 5 * n];
            self.ytmp = vec![0.0; n];
            self.ynew = vec![0.0; n];
        }
    }

    #[inline]
    fn first_stage(&mut self, sys: &mut (dyn OdeSystem + '_), t: f64, y: &[f64], evals: &mut u64) {
        let n = y.len();
        sys.rhs(t, y, &mut self.k[..n]);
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
        let n = y.len();
        let mut ks = self.k.chunks_exact_mut(n);
        let (k1, k2, k3, k4, k5, k6, k7) = (
            ks.next().unwrap(),
            ks.next().unwrap(),
            ks.next().unwrap(),
            ks.next().unwrap(),
            ks.next().unwrap(),
            ks.next().unwrap(),
            ks.next().unwrap(),
        );
        let yt = &mut self.ytmp[..n];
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
        let yn = &mut self.ynew[..n];
        stage(yn, y, h, &[k1, k3, k4, k5, k6], &[A71, A73, A74, A75, A76]);
        sys.rhs(t + h, yn, k7);
        *evals += 6;
        weights.norm(y, yn, |i| {
            h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
        })
    }

    #[inline]
    fn accept(
        &mut self,
        _sys: &mut (dyn OdeSystem + '_),
        _t: f64,
        _t_new: f64,
        h: f64,
        y: &mut [f64],
        _evals: &mut u64,
    ) -> Result<()> {
        let n = y.len();
        let (k1, rest) = self.k.split_at_mut(n);
        let k = |j: usize| &rest[(j - 2) * n..][..n];
        let k7 = k(7);
        let yn = &self.ynew[..n];
        let (c0, r) = self.cont.split_at_mut(n);
        let (c1, r) = r.split_at_mut(n);
        let (c2, r) = r.split_at_mut(n);
        let (c3, c4) = r.split_at_mut(n);
        dense_coefficients(
            c0,
            c1,
            c2,
            c3,
            c4,
            y,
            yn,
            [k1, k(3), k(4), k(5), k(6), k7],
            h,
        );
        y.copy_from_slice(yn);
        k1.copy_from_slice(k7);
        Ok(())
    }

    fn dense(&self, t: f64, t_new: f64, h: f64) -> Dp54Dense<'_> {
        Dp54Dense {
            t0: t,
            t1: t_new,
            h,
            cont: &self.cont,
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
