//! The step loop of the adaptive methods, shared by [`super::Dp54`], [`super::Dop853`] and
//! [`super::Ark436`].
//!
//! [`Driver::integrate`] owns everything of a call of [`super::Integrator::integrate`] that is
//! not the method itself: the error weights of the call, the first-step guess (the step the
//! controller wanted at the end of the previous call, else [`FIRST_STEP`]) and the largest
//! step, the exact stop at `t1` (a step that would end within 1e-12 max(|t1|, 1) of `t1` or
//! beyond is shortened to end on `t1` and reports `t1` itself as its end), the step budget,
//! accept or reject by the method's [`StepControl`] (no increase right after a rejection), a
//! non-finite error estimate (the step shrinks tenfold until it underflows), step underflow,
//! the counters, the observer of each accepted step's interpolant, and
//! [`OdeSystem::after_step`]. A method provides only its stages, its error estimate and its
//! interpolant ([`AdaptiveMethod`]).

use super::control::{self, Weights};
use super::{DenseStep, OdeSystem, Stats};
use crate::error::Result;

/// Trial step of a first call, s.
pub(crate) const FIRST_STEP: f64 = 1e-5;

/// The step-size controller of an adaptive method.
pub(crate) trait StepControl {
    /// The next step after an accepted step `h` with error norm `err` <= 1 (before the
    /// largest-step and no-increase-after-rejection limits, which the driver applies).
    fn accept(&mut self, err: f64, h: f64) -> f64;
    /// The retried step after a rejected step `h` with error norm `err` > 1.
    fn reject(&mut self, err: f64, h: f64) -> f64;
}

/// What an adaptive Runge–Kutta pair provides to the [`Driver`]: its stages, error estimate and
/// dense output. Right-hand-side evaluations are counted by the method into `evals`.
pub(crate) trait AdaptiveMethod {
    /// The system the method integrates ([`OdeSystem`], or [`super::SplitSystem`] for IMEX).
    type System<'s>: OdeSystem + ?Sized + 's;
    /// The interpolant of the last accepted step.
    type Dense<'a>: DenseStep
    where
        Self: 'a;
    /// First same as last: after an accepted step the first stage of the next one is already
    /// known (and is evaluated again only when [`OdeSystem::after_step`] changed the state).
    /// A method without it evaluates the first stage at the start of every step but the first
    /// of a call, which [`AdaptiveMethod::first_stage`] does at the call's start.
    const FSAL: bool;

    /// Sizes the stage storage for `n` states.
    fn resize(&mut self, n: usize);
    /// The first stage f(t, y) of the next step.
    fn first_stage(&mut self, sys: &mut Self::System<'_>, t: f64, y: &[f64], evals: &mut u64);
    /// The stages of a step of size `h` from (t, y) and the solution at t + h (kept in the
    /// method); returns the error norm of the step against `weights` (non-finite when the
    /// stages are).
    fn try_step(
        &mut self,
        sys: &mut Self::System<'_>,
        weights: &Weights,
        t: f64,
        h: f64,
        y: &[f64],
        evals: &mut u64,
    ) -> f64;
    /// Completes an accepted step from (t, y) to `t_new` (= t + h, or `t1` on the last step):
    /// the stages and coefficients of the interpolant (or what they are computed from on the
    /// interpolant's first evaluation), then the new solution into `y`. Fails when a stage it
    /// evaluates is not finite.
    fn accept(
        &mut self,
        sys: &mut Self::System<'_>,
        t: f64,
        t_new: f64,
        h: f64,
        y: &mut [f64],
        evals: &mut u64,
    ) -> Result<()>;
    /// The interpolant of the step just accepted, over [t, t_new], of size `h`.
    fn dense(&mut self, t: f64, t_new: f64, h: f64) -> Self::Dense<'_>;
}

/// The step loop with what it keeps between calls: counters, the next trial step, the error
/// weights, the controller and the method's storage.
#[derive(Debug, Clone)]
pub(crate) struct Driver<M, C> {
    /// Counters over all calls.
    pub(crate) stats: Stats,
    /// Trial step of the next call (0: [`FIRST_STEP`]).
    pub(crate) h: f64,
    weights: Weights,
    control: C,
    /// The method's stages and interpolant.
    pub(crate) method: M,
}

/// The settings of an adaptive integrator.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limits {
    /// Relative tolerance.
    pub(crate) rtol: f64,
    /// Largest step, s.
    pub(crate) max_step: f64,
    /// Step budget over all calls (accepted and rejected steps).
    pub(crate) max_steps: u64,
}

impl<M: AdaptiveMethod, C: StepControl> Driver<M, C> {
    /// A driver for `method` with step-size controller `control`.
    pub(crate) fn new(method: M, control: C) -> Self {
        Driver {
            stats: Stats::default(),
            h: 0.0,
            weights: Weights::default(),
            control,
            method,
        }
    }

    /// Integrates `y` from `t0` to exactly `t1` (the module docs say what the loop does).
    #[inline]
    pub(crate) fn integrate(
        &mut self,
        lim: Limits,
        sys: &mut M::System<'_>,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        observer: &mut dyn FnMut(&dyn DenseStep),
    ) -> Result<()> {
        let n = sys.dim();
        self.method.resize(n);
        self.weights.prepare(&*sys, lim.rtol, n);
        if t1 <= t0 {
            return Ok(());
        }
        let y = &mut y[..n];
        let stats = &mut self.stats;
        let mut t = t0;
        self.method
            .first_stage(sys, t, y, &mut stats.rhs_evaluations);
        let mut h = if self.h > 0.0 { self.h } else { FIRST_STEP };
        h = h.min(lim.max_step);
        let mut rejected = false;
        loop {
            let last = t + h >= t1 - 1e-12 * t1.abs().max(1.0);
            if last {
                h = t1 - t;
            }
            control::check_budget(stats, lim.max_steps, t)?;
            let err = self
                .method
                .try_step(sys, &self.weights, t, h, y, &mut stats.rhs_evaluations);
            if !err.is_finite() {
                rejected = true;
                control::after_non_finite(stats, &mut h, t)?;
                continue;
            }
            if err <= 1.0 {
                let h_next = self.control.accept(err, h);
                let t_new = if last { t1 } else { t + h };
                self.method
                    .accept(sys, t, t_new, h, y, &mut stats.rhs_evaluations)?;
                stats.steps += 1;
                observer(&self.method.dense(t, t_new, h));
                let changed = sys.after_step(t_new, y);
                if if M::FSAL { changed } else { !last } {
                    self.method
                        .first_stage(sys, t_new, y, &mut stats.rhs_evaluations);
                }
                if last {
                    // Keep the step size that the controller wanted, not the clipped one.
                    self.h = self.h.max(h);
                    return Ok(());
                }
                t = t_new;
                let mut hn = h_next.min(lim.max_step);
                if rejected {
                    hn = hn.min(h);
                }
                rejected = false;
                self.h = hn;
                h = hn;
            } else {
                stats.rejected_steps += 1;
                rejected = true;
                h = self.control.reject(err, h);
                control::check_underflow(h, t)?;
            }
        }
    }
}
