//! What the integrators share: the error weights, the step-size controllers (dopri5's
//! stabilized one and dop853's), the step budget, and the handling of non-finite estimates and
//! step underflow.

use super::driver::StepControl;
use super::{OdeSystem, Stats};
use crate::error::{Error, Result};

/// Per-state error weights, computed once per call of `integrate`: the error scale of state
/// `i` is `rel[i] max(|y|, |y_new|) + abs[i]`, with `rel[i] = rtol` for a relative state (0 for an
/// absolute one, [`OdeSystem::relative`]) and `abs[i] = rtol scale(i)`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Weights {
    rel: Vec<f64>,
    abs: Vec<f64>,
}

impl Weights {
    /// The weights of `sys` at relative tolerance `rtol`.
    pub(crate) fn prepare<S: OdeSystem + ?Sized>(&mut self, sys: &S, rtol: f64, n: usize) {
        self.rel = (0..n)
            .map(|i| if sys.relative(i) { rtol } else { 0.0 })
            .collect();
        self.abs = (0..n).map(|i| rtol * sys.scale(i)).collect();
    }

    /// The factors `rel` and `abs` of the scales.
    #[inline]
    pub(crate) fn parts(&self) -> (&[f64], &[f64]) {
        (&self.rel, &self.abs)
    }

    /// RMS norm of the error estimate `err(i)` against the scale of each state (the reference
    /// of the norm that dp54 computes in two passes, `dp54::last_stage` and `dp54::error_norm`).
    #[cfg(test)]
    pub(crate) fn norm(&self, y: &[f64], y_new: &[f64], err: impl Fn(usize) -> f64) -> f64 {
        let n = y.len();
        let (rel, abs, y_new) = (&self.rel[..n], &self.abs[..n], &y_new[..n]);
        let mut sum = 0.0;
        for i in 0..n {
            let sc = rel[i] * y[i].abs().max(y_new[i].abs()) + abs[i];
            let e = err(i) / sc;
            sum += e * e;
        }
        (sum / n as f64).sqrt()
    }

    /// Scale of state `i` (for methods that accumulate their norm themselves).
    #[inline]
    pub(crate) fn scale(&self, i: usize, y: f64, y_new: f64) -> f64 {
        self.rel[i] * y.abs().max(y_new.abs()) + self.abs[i]
    }
}

/// dopri5's stabilized step-size controller (Hairer, Nørsett & Wanner, *Solving ODEs I*,
/// §II.4, the code `dopri5` with its default beta = 0.04): safety 0.9, step factor within
/// [0.2, 10], for an error estimate of order `q` the exponent 1/(q+1) - 0.75 beta on the new
/// error and beta on the last accepted one.
#[derive(Debug, Clone)]
pub(crate) struct Stabilized {
    expo1: f64,
    err_old: f64,
}

const SAFE: f64 = 0.9;
const BETA: f64 = 0.04;
/// 1 / smallest factor.
const FACC1: f64 = 1.0 / 0.2;
/// 1 / largest factor.
const FACC2: f64 = 1.0 / 10.0;

impl Stabilized {
    /// The controller for an error estimate of order `q` (4 for dp54's, 3 for ark436's).
    pub(crate) fn for_order(q: u32) -> Self {
        Stabilized {
            expo1: 1.0 / f64::from(q + 1) - BETA * 0.75,
            err_old: 1e-4,
        }
    }

    /// err^expo1.
    #[inline]
    fn fac11(&self, err: f64) -> f64 {
        err.powf(self.expo1)
    }
}

impl StepControl for Stabilized {
    /// h / clamp(err^expo1 / err_old^beta / 0.9, 1/10, 5); the error becomes `err_old`
    /// (at least 1e-4).
    #[inline]
    fn accept(&mut self, err: f64, h: f64) -> f64 {
        let fac = (self.fac11(err) / self.err_old.powf(BETA) / SAFE).clamp(FACC2, FACC1);
        self.err_old = err.max(1e-4);
        h / fac
    }

    /// h / min(5, err^expo1 / 0.9).
    #[inline]
    fn reject(&mut self, err: f64, h: f64) -> f64 {
        h / FACC1.min(self.fac11(err) / SAFE)
    }
}

/// The step-size controller of `dop853.f` with its defaults: factor 0.9 err^(-1/8) within
/// [1/3, 6] (no stabilization, beta = 0); never an increase on a rejected step.
#[derive(Debug, Clone, Default)]
pub(crate) struct Dop853Control;

impl Dop853Control {
    const SAFETY: f64 = 0.9;
    const FAC_MIN: f64 = 1.0 / 3.0;
    const FAC_MAX: f64 = 6.0;

    #[inline]
    fn factor(err: f64) -> f64 {
        (Self::SAFETY * err.powf(-1.0 / 8.0)).clamp(Self::FAC_MIN, Self::FAC_MAX)
    }
}

impl StepControl for Dop853Control {
    #[inline]
    fn accept(&mut self, err: f64, h: f64) -> f64 {
        h * Self::factor(err)
    }

    #[inline]
    fn reject(&mut self, err: f64, h: f64) -> f64 {
        h * Self::factor(err).min(1.0)
    }
}

/// Fails when the step budget is spent.
#[inline]
pub(crate) fn check_budget(stats: &Stats, max_steps: u64, t: f64) -> Result<()> {
    if stats.steps + stats.rejected_steps >= max_steps {
        return Err(budget_error(max_steps, t, "exhausted"));
    }
    Ok(())
}

/// The error of a step budget that is spent (`what`: "exhausted") or would be, at `t`.
pub(crate) fn budget_error(max_steps: u64, t: f64, what: &str) -> Error {
    Error::Integration {
        t,
        reason: format!("step budget solver.max_steps = {max_steps} {what}"),
    }
}

/// The error of a non-finite state or right-hand side at `t`.
pub(crate) fn non_finite_error(t: f64) -> Error {
    Error::Integration {
        t,
        reason: "non-finite state (NaN or infinity in the right-hand side)".into(),
    }
}

/// A non-finite error estimate: counts the rejection and shrinks the step tenfold; fails when
/// the step underflows.
pub(crate) fn after_non_finite(stats: &mut Stats, h: &mut f64, t: f64) -> Result<()> {
    stats.rejected_steps += 1;
    *h *= 0.1;
    if *h < 1e-14 * t.abs().max(1.0) {
        return Err(non_finite_error(t));
    }
    Ok(())
}

/// Fails when a retried step has underflowed.
#[inline]
pub(crate) fn check_underflow(h: f64, t: f64) -> Result<()> {
    if h < 1e-14 * t.abs().max(1.0) {
        return Err(Error::Integration {
            t,
            reason: "step size underflow".into(),
        });
    }
    Ok(())
}
