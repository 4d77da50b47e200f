//! The classical Runge–Kutta method of order 4 (Kutta 1901; E. Hairer, S. P. Nørsett,
//! G. Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., Springer 1993, Section
//! II.1) with a fixed step and cubic Hermite dense output: the test oracle.
//!
//! ```text
//! k1 = f(t, y), k2 = f(t + h/2, y + h/2 k1), k3 = f(t + h/2, y + h/2 k2), k4 = f(t + h, y + h k3)
//! y_new = y + h/6 (k1 + 2 k2 + 2 k3 + k4)
//! ```
//!
//! The interpolant is the cubic through y, y_new with slopes f(t, y), f(t + h, y_new): one more
//! evaluation per step, which is the next step's k1.

use super::control;
use super::{DenseStep, Integrator, OdeSystem, Stats};
use crate::error::Result;

/// Classical Runge–Kutta 4 with a fixed step and cubic Hermite dense output: the test oracle.
///
/// Each call of [`Integrator::integrate`] divides [t0, t1] into ceil((t1 - t0) / step) equal
/// steps, the last ending on `t1` itself. A call that would need more steps than are left of
/// the budget fails before its first step.
#[derive(Debug, Clone)]
pub struct Rk4 {
    /// Step, s (each interval is divided into equal steps no longer than this).
    pub step: f64,
    /// Step budget over all calls.
    pub max_steps: u64,
    stats: Stats,
    k: [Vec<f64>; 4],
    y0: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    /// A new fixed-step integrator with the given step and step budget.
    pub fn new(step: f64, max_steps: u64) -> Self {
        Rk4 {
            step,
            max_steps,
            stats: Stats::default(),
            k: Default::default(),
            y0: vec![],
            f0: vec![],
            f1: vec![],
            tmp: vec![],
        }
    }
}

/// The cubic Hermite interpolant of one step from its end values and derivatives.
struct HermiteDense<'a> {
    t0: f64,
    t1: f64,
    h: f64,
    y0: &'a [f64],
    f0: &'a [f64],
    y1: &'a [f64],
    f1: &'a [f64],
}

impl DenseStep for HermiteDense<'_> {
    fn t_start(&self) -> f64 {
        self.t0
    }
    fn t_end(&self) -> f64 {
        self.t1
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        // The cubic Hermite basis on s = (t - t0) / h in [0, 1].
        let s = (t - self.t0) / self.h;
        let h00 = 2.0 * s * s * s - 3.0 * s * s + 1.0;
        let h10 = s * s * s - 2.0 * s * s + s;
        let h01 = -2.0 * s * s * s + 3.0 * s * s;
        let h11 = s * s * s - s * s;
        for (i, o) in out.iter_mut().enumerate() {
            *o = h00 * self.y0[i]
                + h10 * self.h * self.f0[i]
                + h01 * self.y1[i]
                + h11 * self.h * self.f1[i];
        }
    }
}

impl Integrator for Rk4 {
    fn name(&self) -> &'static str {
        "rk4 (classical, fixed step, Hermite dense output)"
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
        if self.y0.len() != n {
            for v in self.k.iter_mut() {
                *v = vec![0.0; n];
            }
            self.y0 = vec![0.0; n];
            self.f0 = vec![0.0; n];
            self.f1 = vec![0.0; n];
            self.tmp = vec![0.0; n];
        }
        if t1 <= t0 {
            return Ok(());
        }
        // The whole interval's steps against what is left of the budget, before any work.
        let needed = ((t1 - t0) / self.step).ceil().max(1.0);
        let left = self.max_steps.saturating_sub(self.stats.steps);
        if needed > left as f64 {
            return Err(control::budget_error(
                self.max_steps,
                t0,
                &format!(
                    "too small: rk4 with solver.step = {:e} s needs {} steps to reach t = {t1} s, \
                     {left} left (raise solver.step or solver.max_steps)",
                    self.step, needed as u64
                ),
            ));
        }
        let steps = needed as u64;
        let h = (t1 - t0) / steps as f64;
        sys.rhs(t0, y, &mut self.f0);
        self.stats.rhs_evaluations += 1;
        for s in 0..steps {
            let t = t0 + s as f64 * h;
            let t_end = if s + 1 == steps {
                t1
            } else {
                t0 + (s + 1) as f64 * h
            };
            self.y0.copy_from_slice(y);
            let [k1, k2, k3, k4] = &mut self.k;
            k1.copy_from_slice(&self.f0);
            for i in 0..n {
                self.tmp[i] = y[i] + 0.5 * h * k1[i];
            }
            sys.rhs(t + 0.5 * h, &self.tmp, k2);
            for i in 0..n {
                self.tmp[i] = y[i] + 0.5 * h * k2[i];
            }
            sys.rhs(t + 0.5 * h, &self.tmp, k3);
            for i in 0..n {
                self.tmp[i] = y[i] + h * k3[i];
            }
            sys.rhs(t + h, &self.tmp, k4);
            for i in 0..n {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            sys.rhs(t_end, y, &mut self.f1);
            self.stats.rhs_evaluations += 4;
            // The interpolant is made of y and f1: both must be finite.
            if y.iter().chain(&self.f1).any(|v| !v.is_finite()) {
                return Err(control::non_finite_error(t));
            }
            self.stats.steps += 1;
            observer(&HermiteDense {
                t0: t,
                t1: t_end,
                h,
                y0: &self.y0,
                f0: &self.f0,
                y1: y,
                f1: &self.f1,
            });
            if sys.after_step(t_end, y) {
                sys.rhs(t_end, y, &mut self.f1);
                self.stats.rhs_evaluations += 1;
            }
            std::mem::swap(&mut self.f0, &mut self.f1);
        }
        Ok(())
    }
}
