//! Validation of the `[solver]` section.

use super::{src, Checker};
use crate::model::{
    Method, SolverOptions, DEFAULT_MAX_STEP, DEFAULT_MAX_STEPS, DEFAULT_RK4_STEP,
    DEFAULT_RTOL_ARK436, DEFAULT_RTOL_DOP853, DEFAULT_RTOL_DP54,
};
use crate::spec::Spec;
/// Method, tolerance, steps and budget, with the method's default tolerance.
pub(super) fn solver(c: &mut Checker, spec: &Spec) -> SolverOptions {
    let s = spec.solver.clone().unwrap_or_default();
    let method = match s.method.as_deref() {
        Some("dp54") => Method::Dp54,
        None | Some("dop853") => Method::Dop853,
        Some("rk4") => Method::Rk4,
        Some("ark436") => Method::Ark436,
        Some(o) => {
            c.err(
                "solver.method",
                format!("\"{o}\""),
                "must be \"dp54\", \"dop853\", \"rk4\" or \"ark436\"",
            );
            Method::Dop853
        }
    };
    c.note(
        "solver.method",
        f64::NAN,
        "",
        src(s.method.is_some()),
        match method {
            Method::Dp54 => "dp54",
            Method::Dop853 => "dop853",
            Method::Rk4 => "rk4",
            Method::Ark436 => "ark436",
        },
    );
    let rtol = s.rtol.unwrap_or(match method {
        Method::Dp54 => DEFAULT_RTOL_DP54,
        Method::Ark436 => DEFAULT_RTOL_ARK436,
        _ => DEFAULT_RTOL_DOP853,
    });
    if c.finite("solver.rtol", rtol) && !(1e-14..=1e-2).contains(&rtol) {
        c.err("solver.rtol", rtol, "must lie within [1e-14, 1e-2]");
    }
    c.note("solver.rtol", rtol, "", src(s.rtol.is_some()), "");
    let step = s.step.unwrap_or(DEFAULT_RK4_STEP);
    c.positive("solver.step", step);
    let max_step = s.max_step.unwrap_or(DEFAULT_MAX_STEP);
    c.positive("solver.max_step", max_step);
    c.note(
        "solver.max_step",
        max_step,
        "s",
        src(s.max_step.is_some()),
        "",
    );
    let max_steps = s.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
    if max_steps == 0 {
        c.err("solver.max_steps", 0, "must be >= 1");
    }
    SolverOptions {
        method,
        rtol,
        step,
        max_step,
        max_steps,
    }
}
