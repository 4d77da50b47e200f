//! ODE integration behind a thin trait of our own.
//!
//! [`Dp54`] is the Dormand–Prince 5(4) pair with FSAL, standard step control and Hairer's
//! 4th-order dense output (the method of `dopri5`). [`Dop853`] is the Dormand–Prince 8(5,3)
//! pair with Hairer's 7th-order dense output (the method of `dop853`). [`Ark436`] is Kennedy &
//! Carpenter's implicit-explicit additive pair `ARK4(3)6L[2]SA` for systems split into a stiff
//! part that is linear in its own states and the rest ([`SplitSystem`]). [`Rk4`] is the
//! classical fixed-step Runge–Kutta method with cubic Hermite interpolation, kept as a simple
//! test oracle.
//!
//! Every call of [`Integrator::integrate`] ends exactly at `t1`: the caller integrates interval
//! by interval and so steps exactly onto every switching time. An empty interval (`t1 <= t0`)
//! takes no step. Every method has a step budget over all its calls; [`Rk4`], whose steps are
//! known in advance, refuses an interval that would exceed what is left before its first step.
//!
//! Why our own and not a crate: the problem is small (tens of states) and not stiff, so an
//! explicit pair with dense output is all it needs; owning the loop lets the step end exactly
//! at events, lets the observer see each step's interpolant without allocation, and keeps the
//! statistics exact. See `docs/model.md` §3 for the evaluation of the crates.

use crate::error::Result;

mod ark;
mod control;
mod dop853;
mod rk4;
pub use ark::{Ark436, SplitSystem};
pub use dop853::Dop853;
pub use rk4::Rk4;

/// A first-order system dy/dt = f(t, y).
pub trait OdeSystem {
    /// Number of states.
    fn dim(&self) -> usize;
    /// Writes f(t, y) into `dy`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]);
    /// Absolute floor of the error scale per state (default 1).
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
    /// Whether the error of state `i` is measured relative to its magnitude (default) or
    /// against `scale(i)` alone: angles that grow without bound (rotor angles) need a constant
    /// absolute accuracy, not one that loosens as the angle grows.
    fn relative(&self, _i: usize) -> bool {
        true
    }
    /// Called after every accepted step with the new state; may replace components that are
    /// physically zero but numerically tiny (values that would otherwise decay into subnormal
    /// numbers, whose arithmetic is many times slower). Returns whether it changed `y`; the
    /// integrator then re-evaluates f(t, y). Default: no change.
    fn after_step(&mut self, _t: f64, _y: &mut [f64]) -> bool {
        false
    }
    /// The system split into explicit and implicit parts, for IMEX methods ([`Ark436`]);
    /// default: not split.
    fn as_split(&mut self) -> Option<&mut dyn SplitSystem> {
        None
    }
}

/// Counters of an integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
}

/// The continuous solution over one accepted step.
pub trait DenseStep {
    /// Start of the step.
    fn t_start(&self) -> f64;
    /// End of the step.
    fn t_end(&self) -> f64;
    /// Writes y(t) for t in [t_start, t_end] into `out`.
    fn eval(&self, t: f64, out: &mut [f64]);
}

/// An ODE integrator.
pub trait Integrator {
    /// Integrates `y` from `t0` to exactly `t1`, calling `observer` after every accepted step.
    fn integrate(
        &mut self,
        sys: &mut dyn OdeSystem,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        observer: &mut dyn FnMut(&dyn DenseStep),
    ) -> Result<()>;
    /// Counters accumulated over all calls.
    fn stats(&self) -> Stats;
    /// Name of the method.
    fn name(&self) -> &'static str;
}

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
    stats: Stats,
    h: f64,
    /// Stages k_1..k_7, each of length n, one after the other.
    k: Vec<f64>,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    /// Dense-output coefficients, 5 blocks of length n.
    cont: Vec<f64>,
    /// Error weights of the current call.
    weights: control::Weights,
    /// dopri5's stabilized controller (order-4 estimate).
    control: control::Stabilized,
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
            stats: Stats::default(),
            h: 0.0,
            k: Vec::new(),
            ytmp: Vec::new(),
            ynew: Vec::new(),
            cont: Vec::new(),
            weights: control::Weights::default(),
            control: control::Stabilized::for_order(4),
        }
    }

    fn prepare(&mut self, sys: &dyn OdeSystem, n: usize) {
        if self.ytmp.len() != n {
            self.k = vec![0.0; 7 * n];
            self.cont = vec![0.0; 5 * n];
            self.ytmp = vec![0.0; n];
            self.ynew = vec![0.0; n];
        }
        self.weights.prepare(sys, self.rtol, n);
    }
}

struct Dp54Dense<'a> {
    t0: f64,
    h: f64,
    cont: &'a [f64],
}

impl DenseStep for Dp54Dense<'_> {
    fn t_start(&self) -> f64 {
        self.t0
    }
    fn t_end(&self) -> f64 {
        self.t0 + self.h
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

impl Integrator for Dp54 {
    fn name(&self) -> &'static str {
        "dp54 (Dormand-Prince 5(4), dense output)"
    }

    fn stats(&self) -> Stats {
        self.stats
    }

    fn integrate(
        &mut self,
        sys: &mut dyn OdeSystem,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        observer: &mut dyn FnMut(&dyn DenseStep),
    ) -> Result<()> {
        let n = sys.dim();
        self.prepare(sys, n);
        if t1 <= t0 {
            return Ok(());
        }
        let y = &mut y[..n];
        let mut t = t0;
        sys.rhs(t, y, &mut self.k[..n]);
        self.stats.rhs_evaluations += 1;
        let mut h = if self.h > 0.0 { self.h } else { 1e-5 };
        h = h.min(self.max_step);
        let mut rejected = false;
        loop {
            let last = t + h >= t1 - 1e-12 * t1.abs().max(1.0);
            if last {
                h = t1 - t;
            }
            control::check_budget(&self.stats, self.max_steps, t)?;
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
            self.stats.rhs_evaluations += 6;
            let err = self.weights.norm(y, yn, |i| {
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
            });
            if !err.is_finite() {
                rejected = true;
                control::after_non_finite(&mut self.stats, &mut h, t)?;
                continue;
            }
            let fac11 = self.control.fac11(err);
            if err <= 1.0 {
                let h_next = self.control.accept(err, fac11, h);
                // Dense output coefficients.
                {
                    let (c0, r) = self.cont.split_at_mut(n);
                    let (c1, r) = r.split_at_mut(n);
                    let (c2, r) = r.split_at_mut(n);
                    let (c3, c4) = r.split_at_mut(n);
                    for i in 0..n {
                        let ydiff = yn[i] - y[i];
                        let bspl = h * k1[i] - ydiff;
                        c0[i] = y[i];
                        c1[i] = ydiff;
                        c2[i] = bspl;
                        c3[i] = ydiff - h * k7[i] - bspl;
                        c4[i] = h
                            * (D1 * k1[i]
                                + D3 * k3[i]
                                + D4 * k4[i]
                                + D5 * k5[i]
                                + D6 * k6[i]
                                + D7 * k7[i]);
                    }
                }
                y.copy_from_slice(yn);
                k1.copy_from_slice(k7);
                self.stats.steps += 1;
                observer(&Dp54Dense {
                    t0: t,
                    h,
                    cont: &self.cont,
                });
                if sys.after_step(t + h, y) {
                    sys.rhs(t + h, y, &mut self.k[..n]);
                    self.stats.rhs_evaluations += 1;
                }
                if last {
                    // Keep the step size that the controller wanted, not the clipped one.
                    self.h = self.h.max(h);
                    return Ok(());
                }
                t += h;
                let mut hn = h_next.min(self.max_step);
                if rejected {
                    hn = hn.min(h);
                }
                rejected = false;
                self.h = hn;
                h = hn;
            } else {
                self.stats.rejected_steps += 1;
                rejected = true;
                h = self.control.reject(fac11, h);
                control::check_underflow(h, t)?;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    #[test]
    fn error_scale_is_absolute_for_states_that_say_so() {
        struct Angles;
        impl OdeSystem for Angles {
            fn dim(&self) -> usize {
                2
            }
            fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
                dy.fill(0.0);
            }
            fn relative(&self, i: usize) -> bool {
                i == 0
            }
        }
        // A relative state's allowance grows with it, an absolute one's does not.
        let mut w = control::Weights::default();
        w.prepare(&Angles, 1e-9, 2);
        assert_eq!(w.scale(0, 3000.0, 3001.0), 1e-9 * 3001.0 + 1e-9);
        assert_eq!(w.scale(1, 3000.0, 3001.0), 1e-9);
        // The norm is the RMS of error / scale: errors of 1 and 2 scales give sqrt(2.5).
        let e = w.norm(&[3000.0, 3000.0], &[3001.0, 3001.0], |i| {
            [3.002e-6, 2e-9][i]
        });
        assert!((e - 2.5f64.sqrt()).abs() < 1e-9, "{e}");
    }

    /// Harmonic oscillator y'' = -w^2 y with a decaying third component z' = -a z.
    struct Osc {
        w: f64,
        a: f64,
    }
    impl OdeSystem for Osc {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -self.w * self.w * y[0];
            dy[2] = -self.a * y[2];
        }
    }
    fn exact(o: &Osc, t: f64) -> [f64; 3] {
        [(o.w * t).cos(), -o.w * (o.w * t).sin(), (-o.a * t).exp()]
    }

    /// An adaptive method meets its tolerance over 30 periods of a fast oscillator: the global
    /// error stays within a few hundred times the local tolerance.
    fn meets_tolerance(make: impl Fn(f64) -> Box<dyn Integrator>) {
        for rtol in [1e-6, 1e-9, 1e-11] {
            let mut o = Osc {
                w: 2.0 * std::f64::consts::PI * 15.0,
                a: 3.0,
            };
            let mut y = [1.0, 0.0, 1.0];
            let mut dp = make(rtol);
            dp.integrate(&mut o, 0.0, 2.0, &mut y, &mut |_| {}).unwrap();
            let e = exact(&o, 2.0);
            let err = ((y[0] - e[0]).powi(2) + ((y[1] - e[1]) / o.w).powi(2)).sqrt();
            assert!(err < 3e3 * rtol, "{}, rtol {rtol}: error {err}", dp.name());
            assert!((y[2] - e[2]).abs() < 1e3 * rtol);
        }
    }

    #[test]
    fn dp54_meets_its_tolerance_on_a_closed_form_problem() {
        meets_tolerance(|rtol| Box::new(Dp54::new(rtol, 0.01, 10_000_000)));
    }

    #[test]
    fn dp54_ends_exactly_at_t1_and_counts_evaluations() {
        let mut o = Osc { w: 3.0, a: 1.0 };
        let mut y = [1.0, 0.0, 1.0];
        let mut dp = Dp54::new(1e-8, 0.05, 1_000_000);
        let mut last_end = 0.0;
        dp.integrate(&mut o, 0.0, 1.2345, &mut y, &mut |d| last_end = d.t_end())
            .unwrap();
        assert_eq!(last_end, 1.2345);
        let s = dp.stats();
        assert_eq!(s.rhs_evaluations, 1 + 6 * (s.steps + s.rejected_steps));
    }

    #[test]
    fn dp54_dense_output_is_fourth_order() {
        // Interpolation error at step midpoints falls like h^5 (local) when the step halves.
        let mid_error = |h: f64| {
            let mut o = Osc { w: 1.0, a: 0.0 };
            let mut y = [1.0, 0.0, 1.0];
            let mut dp = Dp54::new(1.0, h, 1_000_000); // loose rtol: steps fixed at max_step
            dp.h = h;
            let mut worst: f64 = 0.0;
            dp.integrate(&mut o, 0.0, 1.0, &mut y, &mut |d| {
                let tm = 0.5 * (d.t_start() + d.t_end());
                let mut out = [0.0; 3];
                d.eval(tm, &mut out);
                // Compare with the exact solution shifted by the step's own start error: use
                // the exact solution, the step error is O(h^6) and smaller.
                worst = worst.max((out[0] - tm.cos()).abs());
            })
            .unwrap();
            worst
        };
        let e1 = mid_error(0.2);
        let e2 = mid_error(0.1);
        let order = (e1 / e2).log2();
        assert!(
            order > 4.6,
            "dense output order {order} (errors {e1}, {e2})"
        );
    }

    #[test]
    fn rk4_oracle_converges_at_fourth_order() {
        let run = |h: f64| {
            let mut o = Osc { w: 5.0, a: 2.0 };
            let mut y = [1.0, 0.0, 1.0];
            let mut rk = Rk4::new(h, 1_000_000);
            rk.integrate(&mut o, 0.0, 1.0, &mut y, &mut |_| {}).unwrap();
            let e = exact(&o, 1.0);
            (y[0] - e[0]).abs()
        };
        let order = (run(0.01) / run(0.005)).log2();
        assert!((order - 4.0).abs() < 0.2, "order {order}");
    }

    #[test]
    fn dp54_agrees_with_the_rk4_oracle() {
        let mut o = Osc { w: 20.0, a: 1.5 };
        let mut y1 = [1.0, 0.0, 1.0];
        let mut y2 = y1;
        Dp54::new(1e-11, 0.01, 10_000_000)
            .integrate(&mut o, 0.0, 1.0, &mut y1, &mut |_| {})
            .unwrap();
        Rk4::new(1e-4, 1_000_000)
            .integrate(&mut o, 0.0, 1.0, &mut y2, &mut |_| {})
            .unwrap();
        for i in 0..3 {
            assert!(
                (y1[i] - y2[i]).abs() < 1e-8 * (1.0 + y1[i].abs()),
                "{i}: {} vs {}",
                y1[i],
                y2[i]
            );
        }
    }

    #[test]
    fn dop853_meets_its_tolerance_on_a_closed_form_problem() {
        meets_tolerance(|rtol| Box::new(Dop853::new(rtol, 0.01, 10_000_000)));
    }

    #[test]
    fn dop853_ends_exactly_at_t1_and_counts_evaluations() {
        let mut o = Osc { w: 3.0, a: 1.0 };
        let mut y = [1.0, 0.0, 1.0];
        // A first trial step far too large forces rejections.
        let mut dp = Dop853::new(1e-10, 0.5, 1_000_000);
        dp.h = 0.5;
        let mut last_end = 0.0;
        let mut prev_end = 0.0;
        let mut end_mismatch: f64 = 0.0;
        let mut y_end = [0.0; 3];
        let calls = [(0.0, 1.2345), (1.2345, 2.0), (2.0, 2.0 + 1e-3)];
        for (a, b) in calls {
            dp.integrate(&mut o, a, b, &mut y, &mut |d| {
                // Steps tile the interval without gaps.
                assert_eq!(d.t_start(), prev_end);
                prev_end = d.t_end();
                last_end = d.t_end();
                d.eval(d.t_end(), &mut y_end);
            })
            .unwrap();
            assert_eq!(last_end, b);
            // The interpolant ends on the step's solution.
            for i in 0..3 {
                end_mismatch = end_mismatch.max((y_end[i] - y[i]).abs());
            }
        }
        assert!(end_mismatch < 1e-14, "{end_mismatch}");
        let s = dp.stats();
        assert!(s.rejected_steps > 0);
        // Per call one initial evaluation; per attempt 11 stages; per accepted step the FSAL
        // stage and the 3 dense-output stages.
        assert_eq!(
            s.rhs_evaluations,
            calls.len() as u64 + 11 * (s.steps + s.rejected_steps) + 4 * s.steps
        );
        let e = exact(&o, 2.001);
        assert!((y[0] - e[0]).abs() < 1e-7, "{} vs {}", y[0], e[0]);
    }

    #[test]
    fn dop853_dense_output_is_seventh_order() {
        // Interpolation error at step midpoints falls like h^8 (local) when the step halves.
        let mid_error = |h: f64| {
            let mut o = Osc { w: 1.0, a: 0.0 };
            let mut y = [1.0, 0.0, 1.0];
            let mut dp = Dop853::new(1.0, h, 1_000_000); // loose rtol: steps fixed at max_step
            dp.h = h;
            let mut worst: f64 = 0.0;
            dp.integrate(&mut o, 0.0, 4.0, &mut y, &mut |d| {
                assert!((d.t_end() - d.t_start() - h).abs() < 1e-12);
                let tm = 0.5 * (d.t_start() + d.t_end());
                let mut out = [0.0; 3];
                d.eval(tm, &mut out);
                // The global error of the 8th-order steps is of the same order and smaller.
                worst = worst.max((out[0] - tm.cos()).abs());
            })
            .unwrap();
            worst
        };
        let e1 = mid_error(0.8);
        let e2 = mid_error(0.4);
        let order = (e1 / e2).log2();
        assert!(
            order > 6.5,
            "dense output order {order} (errors {e1}, {e2})"
        );
    }

    #[test]
    fn dop853_agrees_with_the_rk4_oracle() {
        let mut o = Osc { w: 20.0, a: 1.5 };
        let mut y1 = [1.0, 0.0, 1.0];
        let mut y2 = y1;
        Dop853::new(1e-11, 0.01, 10_000_000)
            .integrate(&mut o, 0.0, 1.0, &mut y1, &mut |_| {})
            .unwrap();
        Rk4::new(1e-4, 1_000_000)
            .integrate(&mut o, 0.0, 1.0, &mut y2, &mut |_| {})
            .unwrap();
        for i in 0..3 {
            assert!(
                (y1[i] - y2[i]).abs() < 1e-8 * (1.0 + y1[i].abs()),
                "{i}: {} vs {}",
                y1[i],
                y2[i]
            );
        }
    }

    /// y' = y^2, y(0) = 1: y = 1 / (1 - t) blows up at t = 1.
    struct BlowUp;
    impl OdeSystem for BlowUp {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[0] * y[0];
        }
    }

    #[test]
    fn dop853_reports_blow_up_and_the_step_budget() {
        let mut y = [1.0];
        let r = Dop853::new(1e-9, 0.01, 1_000_000).integrate(
            &mut BlowUp,
            0.0,
            2.0,
            &mut y,
            &mut |_| {},
        );
        match r {
            Err(Error::Integration { t, .. }) => assert!(t > 0.9 && t < 1.0 + 1e-6, "t {t}"),
            other => panic!("expected an integration error, got {other:?}"),
        }
        let mut y = [1.0];
        let mut dp = Dop853::new(1e-9, 0.01, 10);
        let r = dp.integrate(&mut BlowUp, 0.0, 0.5, &mut y, &mut |_| {});
        match r {
            Err(Error::Integration { reason, .. }) => assert!(reason.contains("max_steps")),
            other => panic!("expected the step budget error, got {other:?}"),
        }
        assert_eq!(dp.stats().steps + dp.stats().rejected_steps, 10);
    }
}
