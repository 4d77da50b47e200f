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
//! Every call of [`Integrator::integrate`] ends exactly at `t1` (the last step reports `t1`
//! itself as its end): the caller integrates interval by interval and so steps exactly onto
//! every switching time. An empty interval (`t1 <= t0`) takes no step.
//!
//! The three adaptive methods share one step loop (the private module `driver`): it owns the
//! error weights of a call, the first trial step (the step the controller wanted at the end of
//! the previous call, else 1e-5 s) and the largest step `max_step`, the shortening of the last
//! step onto `t1`, the step budget `max_steps` (accepted and rejected steps over all calls),
//! accept or reject by the method's step-size controller (no increase right after a
//! rejection), a non-finite error estimate (the step shrinks tenfold and the run fails when it
//! underflows), the counters ([`Stats`]), the observer of every accepted step's interpolant and
//! [`OdeSystem::after_step`]. A method supplies only its stages, its error norm and its
//! interpolant, and says whether its last stage is the next step's first (FSAL: dp54 and
//! dop853) or the first stage is evaluated anew after every step (ark436). [`Rk4`] has its own
//! fixed-step loop with the same budget: a call that would need more steps than are left
//! fails before its first step, with the same kind of error ([`crate::Error::Integration`]
//! naming `solver.max_steps`).
//!
//! One conformance suite (`tests/integrator_conformance.rs`) runs against every integrator:
//! convergence order and dense-output order on closed-form problems, exact stops, the step
//! budget, non-finite states, determinism and the counters.
//!
//! Why our own and not a crate: the problem is small (tens of states) and not stiff, so an
//! explicit pair with dense output is all it needs; owning the loop lets the step end exactly
//! at events, lets the observer see each step's interpolant without allocation, and keeps the
//! statistics exact. See `docs/model.md` §3 for the evaluation of the crates.

use crate::error::Result;

mod ark;
mod control;
mod dop853;
mod dp54;
mod driver;
mod rk4;
pub use ark::{Ark436, SplitSystem};
pub use dop853::Dop853;
pub use dp54::Dp54;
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
