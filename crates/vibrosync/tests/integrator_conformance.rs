//! One conformance suite, run against every integrator (dp54, dop853, ark436, rk4): what each
//! must do behind the `Integrator` trait, checked on closed-form problems.
//!
//! - convergence order: the global error of steps h and h/2 falls by 2^p, p within a band of
//!   the method's order;
//! - dense output: the interpolant's error at step midpoints falls by 2^(q+1) (order q);
//! - exact stops: over a chain of intervals (as between switching times) the steps tile every
//!   interval with no gap, the last one ends on `t1` itself, the interpolant ends on the state,
//!   an empty interval takes no step; the counters match the method's cost per step;
//! - the step budget: a run gets exactly its budget of steps, one fewer fails with the budget
//!   error (rk4 before its first step);
//! - non-finite states: a solution that blows up and a right-hand side that turns NaN end in
//!   an error, and no interpolant the observer sees holds a non-finite value;
//! - determinism: two runs are bit-identical;
//! - for the adaptive methods, the tolerance: the error follows rtol.
//!
//! The method-specific tests stay with their methods: the tableaux' order conditions
//! (`integrator/dop853.rs`, `integrator/ark.rs`), ark436's L-stability, stiff accuracy and IMEX
//! coupling (`tests/ark.rs`).

use vibrosync::integrator::{
    Ark436, DenseStep, Dop853, Dp54, Integrator, OdeSystem, Rk4, SplitSystem, Stats,
};
use vibrosync::Error;

/// The closed-form problem: a harmonic oscillator x'' = -w^2 x driving a relaxation
/// z' = -a (z - x). The split for IMEX methods: f_I = (0, 0, -a z) (linear in z, the implicit
/// component), f_E = (v, -w^2 x, a x).
#[derive(Clone, Copy)]
struct Driven {
    w: f64,
    a: f64,
}

/// y(0) of [`Driven`].
const Y0: [f64; 3] = [1.0, 0.0, 1.0];

impl Driven {
    /// The solution from [`Y0`]: x = cos wt, v = -w sin wt and
    /// z = (w^2 e^(-at) + a (a cos wt + w sin wt)) / (a^2 + w^2).
    fn exact(&self, t: f64) -> [f64; 3] {
        let (w, a) = (self.w, self.a);
        let (s, c) = (w * t).sin_cos();
        [
            c,
            -w * s,
            (w * w * (-a * t).exp() + a * (a * c + w * s)) / (a * a + w * w),
        ]
    }

    /// Largest error of `y` against the solution at `t`, the velocity measured in units of w.
    fn error(&self, t: f64, y: &[f64]) -> f64 {
        let e = self.exact(t);
        (y[0] - e[0])
            .abs()
            .max(((y[1] - e[1]) / self.w).abs())
            .max((y[2] - e[2]).abs())
    }
}

impl OdeSystem for Driven {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -self.w * self.w * y[0];
        dy[2] = -self.a * (y[2] - y[0]);
    }
    fn as_split(&mut self) -> Option<&mut dyn SplitSystem> {
        Some(self)
    }
}

impl SplitSystem for Driven {
    fn rhs_split(&mut self, _t: f64, y: &[f64], fe: &mut [f64], fi: &mut [f64]) {
        fe[0] = y[1];
        fe[1] = -self.w * self.w * y[0];
        fe[2] = self.a * y[0];
        fi[0] = 0.0;
        fi[1] = 0.0;
        fi[2] = -self.a * y[2];
    }
    fn solve_implicit(&mut self, _t: f64, alpha: f64, z: &mut [f64]) {
        // z - alpha (-a z) = r.
        z[2] /= 1.0 + alpha * self.a;
    }
}

/// y' = y^2, y(0) = 1: y = 1 / (1 - t) blows up at t = 1 (all explicit for IMEX methods).
struct BlowUp;

impl OdeSystem for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[0] * y[0];
    }
    fn as_split(&mut self) -> Option<&mut dyn SplitSystem> {
        Some(self)
    }
}

impl SplitSystem for BlowUp {
    fn rhs_split(&mut self, t: f64, y: &[f64], fe: &mut [f64], fi: &mut [f64]) {
        self.rhs(t, y, fe);
        fi[0] = 0.0;
    }
    fn solve_implicit(&mut self, _t: f64, _a: f64, _z: &mut [f64]) {}
}

/// y' = 1 whose right-hand side turns NaN after t = 0.5.
struct NanAfterHalf;

impl OdeSystem for NanAfterHalf {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, _y: &[f64], dy: &mut [f64]) {
        dy[0] = if t > 0.5 { f64::NAN } else { 1.0 };
    }
    fn as_split(&mut self) -> Option<&mut dyn SplitSystem> {
        Some(self)
    }
}

impl SplitSystem for NanAfterHalf {
    fn rhs_split(&mut self, t: f64, y: &[f64], fe: &mut [f64], fi: &mut [f64]) {
        self.rhs(t, y, fe);
        fi[0] = 0.0;
    }
    fn solve_implicit(&mut self, _t: f64, _a: f64, _z: &mut [f64]) {}
}

/// What the suite needs to know of a method.
struct Method {
    /// Steps fixed at `h` (an adaptive method at a tolerance so loose that only its largest
    /// step limits, after the growth from its first trial step).
    fixed: fn(h: f64) -> Box<dyn Integrator>,
    /// An ordinary setting with step budget `max_steps` (adaptive: rtol 1e-10, largest step
    /// 0.5 s; rk4: step 0.01 s).
    typical: fn(max_steps: u64) -> Box<dyn Integrator>,
    /// The adaptive method at relative tolerance `rtol` (largest step 0.01 s).
    tolerance: Option<fn(rtol: f64) -> Box<dyn Integrator>>,
    /// Order of the solution.
    order: f64,
    /// Order of the interpolant.
    dense_order: f64,
    /// The coarser step of the order measurements: solution, interpolant.
    h_order: f64,
    h_dense: f64,
    /// Right-hand-side evaluations of `calls` nonempty calls with counters `s`.
    evaluations: fn(calls: u64, s: Stats) -> u64,
    /// Whether a run beyond the budget fails before its first step (fixed steps).
    budget_up_front: bool,
}

const BIG: u64 = 100_000_000;

const DP54: Method = Method {
    fixed: |h| Box::new(Dp54::new(1e12, h, BIG)),
    typical: |max_steps| Box::new(Dp54::new(1e-10, 0.5, max_steps)),
    tolerance: Some(|rtol| Box::new(Dp54::new(rtol, 0.01, BIG))),
    order: 5.0,
    dense_order: 4.0,
    h_order: 0.1,
    h_dense: 0.2,
    // One evaluation per call, 6 per attempted step (the 7th stage is the next one's first).
    evaluations: |calls, s| calls + 6 * (s.steps + s.rejected_steps),
    budget_up_front: false,
};

const DOP853: Method = Method {
    fixed: |h| Box::new(Dop853::new(1e12, h, BIG)),
    typical: |max_steps| Box::new(Dop853::new(1e-10, 0.5, max_steps)),
    tolerance: Some(|rtol| Box::new(Dop853::new(rtol, 0.01, BIG))),
    order: 8.0,
    dense_order: 7.0,
    h_order: 0.4,
    h_dense: 0.8,
    // One per call, 11 stages per attempt, per accepted step the FSAL stage and the 3 stages
    // of the dense output.
    evaluations: |calls, s| calls + 11 * (s.steps + s.rejected_steps) + 4 * s.steps,
    budget_up_front: false,
};

const ARK436: Method = Method {
    fixed: |h| Box::new(Ark436::new(1e12, h, BIG)),
    typical: |max_steps| Box::new(Ark436::new(1e-10, 0.5, max_steps)),
    tolerance: Some(|rtol| Box::new(Ark436::new(rtol, 0.01, BIG))),
    order: 4.0,
    dense_order: 3.0,
    h_order: 0.1,
    h_dense: 0.1,
    // One per call, 5 stages per attempt, f(y_{n+1}) for every accepted step but a call's last.
    evaluations: |calls, s| calls + 5 * (s.steps + s.rejected_steps) + (s.steps - calls),
    budget_up_front: false,
};

const RK4: Method = Method {
    fixed: |h| Box::new(Rk4::new(h, BIG)),
    typical: |max_steps| Box::new(Rk4::new(0.01, max_steps)),
    tolerance: None,
    order: 4.0,
    dense_order: 3.0,
    h_order: 0.02,
    h_dense: 0.05,
    // One per call, 4 stages per step (the end slope of the interpolant is the next k1).
    evaluations: |calls, s| calls + 4 * s.steps,
    budget_up_front: true,
};

/// The oscillator of the order measurements (one radian per second, mild relaxation).
const SLOW: Driven = Driven { w: 1.0, a: 0.5 };

/// Integrates over the intervals `calls` one after the other.
fn run(
    it: &mut dyn Integrator,
    sys: &mut dyn OdeSystem,
    calls: &[(f64, f64)],
    y: &mut [f64],
    observer: &mut dyn FnMut(&dyn DenseStep),
) -> Result<(), Error> {
    for &(a, b) in calls {
        it.integrate(sys, a, b, y, observer)?;
    }
    Ok(())
}

fn converges_at_its_order(m: &Method) {
    // Global error at t = 4 of steps h and h/2 (4 / h a whole number of steps).
    let error = |h: f64| {
        let mut y = Y0;
        let mut sys = SLOW;
        (m.fixed)(h)
            .integrate(&mut sys, 0.0, 4.0, &mut y, &mut |_| {})
            .unwrap();
        SLOW.error(4.0, &y)
    };
    let (e1, e2) = (error(m.h_order), error(m.h_order / 2.0));
    let order = (e1 / e2).log2();
    assert!(
        (m.order - 0.3..m.order + 0.3).contains(&order),
        "order {order} against {} (errors {e1:e}, {e2:e})",
        m.order
    );
}

fn dense_output_has_its_order(m: &Method) {
    // The interpolant at the midpoints of the full-length steps against the closed form: the
    // local error of an order-q interpolant falls like h^(q+1) (the solution's own error is
    // of that order or smaller).
    let mid_error = |h: f64| {
        let mut y = Y0;
        let mut sys = SLOW;
        let mut worst: f64 = 0.0;
        let mut used = 0;
        (m.fixed)(h)
            .integrate(&mut sys, 0.0, 4.0, &mut y, &mut |d| {
                if d.t_end() - d.t_start() < 0.9 * h {
                    return; // the first steps, while an adaptive step grows to h
                }
                let tm = 0.5 * (d.t_start() + d.t_end());
                let mut out = [0.0; 3];
                d.eval(tm, &mut out);
                worst = worst.max(SLOW.error(tm, &out));
                used += 1;
            })
            .unwrap();
        assert!(used as f64 >= 0.8 * 4.0 / h, "{used} full steps of {h}");
        worst
    };
    let (e1, e2) = (mid_error(m.h_dense), mid_error(m.h_dense / 2.0));
    let order = (e1 / e2).log2() - 1.0;
    assert!(
        (m.dense_order - 0.3..m.dense_order + 0.3).contains(&order),
        "dense output order {order} against {} (errors {e1:e}, {e2:e})",
        m.dense_order
    );
}

/// Intervals as between switching times, an empty one among them.
const CALLS: [(f64, f64); 5] = [
    (0.0, 1.2345),
    (1.2345, 2.0),
    (2.0, 2.0 + 1e-3),
    (2.0 + 1e-3, 2.0 + 1e-3),
    (2.0 + 1e-3, 3.0),
];

/// Relaxation rate of [`Driven`] before and after the switch at the start of `CALLS[3]`: the
/// fast transient that follows makes the step carried over from the last call far too long.
const RATES: (f64, f64) = (2.0, 200.0);

fn stops_exactly_at_interval_ends_and_counts_its_work(m: &Method) {
    let mut sys = Driven { w: 3.0, a: RATES.0 };
    let mut it = (m.typical)(BIG);
    let mut y = Y0;
    let mut prev_end = 0.0;
    let mut observed = 0u64;
    let mut worst_end: f64 = 0.0;
    let mut worst_join: f64 = 0.0;
    let mut prev_y_end = Y0;
    for (k, (a, b)) in CALLS.into_iter().enumerate() {
        if k == 3 {
            sys.a = RATES.1;
        }
        let mut last_end = f64::NAN;
        let mut y_end = [0.0; 3];
        let before = it.stats();
        let y_before = y;
        it.integrate(&mut sys, a, b, &mut y, &mut |d| {
            // The steps tile the intervals: each starts where the last ended, across calls.
            assert_eq!(d.t_start(), prev_end, "gap or overlap");
            assert!(d.t_end() > d.t_start() && d.t_end() <= b);
            prev_end = d.t_end();
            last_end = d.t_end();
            // The interpolant starts on the state the last one ended on.
            let mut y_start = [0.0; 3];
            d.eval(d.t_start(), &mut y_start);
            for i in 0..3 {
                worst_join = worst_join.max((y_start[i] - prev_y_end[i]).abs());
            }
            d.eval(d.t_end(), &mut y_end);
            prev_y_end = y_end;
            observed += 1;
        })
        .unwrap();
        if b > a {
            // The last step ends on t1 itself, and its interpolant on the state returned.
            assert_eq!(last_end, b);
            for i in 0..3 {
                worst_end = worst_end.max((y_end[i] - y[i]).abs());
            }
        } else {
            assert_eq!(it.stats(), before, "an empty interval takes no step");
            assert_eq!(y, y_before);
        }
    }
    // Both to rounding (|y| <= 3).
    assert!(
        worst_end < 1e-13,
        "interpolant vs state at t1: {worst_end:e}"
    );
    assert!(
        worst_join < 1e-13,
        "interpolant jumps between steps: {worst_join:e}"
    );
    // The oscillator does not feel the relaxation: its closed form holds throughout.
    let e = sys.exact(3.0);
    let err = (y[0] - e[0]).abs().max(((y[1] - e[1]) / sys.w).abs());
    assert!(err < 1e-6, "error {err:e}");
    // The counters: one observed interpolant per accepted step, the method's evaluations.
    let s = it.stats();
    assert_eq!(observed, s.steps);
    let calls = CALLS.iter().filter(|(a, b)| b > a).count() as u64;
    assert_eq!(s.rhs_evaluations, (m.evaluations)(calls, s), "{s:?}");
    if m.tolerance.is_some() {
        // After the switch the step carried over is rejected.
        assert!(s.rejected_steps > 0, "{s:?}");
    } else {
        assert_eq!(s.rejected_steps, 0);
    }
}

fn gets_exactly_its_step_budget(m: &Method) {
    let calls = [(0.0, 1.0), (1.0, 2.0)];
    let attempts = |s: Stats| s.steps + s.rejected_steps;
    let outcome = |max_steps: u64| {
        let mut it = (m.typical)(max_steps);
        let mut y = Y0;
        let mut observed = 0u64;
        let mut sys = SLOW;
        let r = run(&mut *it, &mut sys, &calls, &mut y, &mut |_| observed += 1);
        (r, it.stats(), observed, y)
    };
    let (r, s, _, y) = outcome(BIG);
    r.unwrap();
    let need = attempts(s);
    // Exactly the budget: the same run.
    let (r, s_exact, _, y_exact) = outcome(need);
    r.unwrap();
    assert_eq!(s_exact, s);
    assert_eq!(y_exact, y);
    // One fewer: the budget error, naming the setting and its value, and no more attempts.
    let (r, s_short, observed, y_short) = outcome(need - 1);
    match r {
        Err(Error::Integration { reason, .. }) => assert!(
            reason.contains(&format!("step budget solver.max_steps = {}", need - 1)),
            "{reason}"
        ),
        other => panic!("expected the step budget error, got {other:?}"),
    }
    assert!(attempts(s_short) < need, "{s_short:?}");
    if m.budget_up_front {
        // The second call needs more than is left: it fails before its first step.
        let first = outcome(need / 2).1;
        assert_eq!(s_short, first, "work done in the call that failed");
        assert_eq!(observed, need / 2);
        // A budget too small for the first call: nothing is done at all.
        let (r, s0, observed0, y0) = outcome(need / 2 - 1);
        assert!(r.is_err());
        assert_eq!((s0, observed0, y0), (Stats::default(), 0, Y0));
    } else {
        assert_eq!(attempts(s_short), need - 1, "{s_short:?}");
        assert_eq!(observed, s_short.steps);
    }
    assert!(y_short.iter().all(|v| v.is_finite()));
}

/// Runs `sys` from y(0) = `y0` over [0, t1] and returns the error's time and reason, and the
/// first time at which an interpolant the observer saw was not finite.
fn failure(
    it: &mut dyn Integrator,
    sys: &mut dyn OdeSystem,
    y0: f64,
    t1: f64,
) -> (f64, String, Option<f64>) {
    let mut y = [y0];
    let mut first_bad = None;
    let r = it.integrate(sys, 0.0, t1, &mut y, &mut |d| {
        for t in [d.t_start(), 0.5 * (d.t_start() + d.t_end()), d.t_end()] {
            let mut out = [0.0];
            d.eval(t, &mut out);
            if !out[0].is_finite() && first_bad.is_none() {
                first_bad = Some(t);
            }
        }
    });
    match r {
        Err(Error::Integration { t, reason }) => (t, reason, first_bad),
        other => panic!("expected an integration error, got {other:?}"),
    }
}

fn fails_on_non_finite_states_without_output_of_them(m: &Method) {
    // A blow-up: the adaptive methods stop short of the singularity at t = 1 as the step
    // underflows (or the state overflows on the way); rk4's fixed steps pass it by a few steps
    // until the state overflows.
    let (t, reason, bad) = failure(&mut *(m.typical)(BIG), &mut BlowUp, 1.0, 2.0);
    assert!(t > 0.9 && t < 1.1, "t {t}: {reason}");
    assert!(
        reason.contains("non-finite") || reason.contains("underflow"),
        "{reason}"
    );
    assert_eq!(bad, None, "non-finite interpolant at t = {bad:?}");
    // A right-hand side that turns NaN after t = 0.5.
    let (t, reason, bad) = failure(&mut *(m.typical)(BIG), &mut NanAfterHalf, 0.0, 1.0);
    assert!((0.4..=0.5).contains(&t), "t {t}: {reason}");
    assert!(reason.contains("non-finite"), "{reason}");
    assert_eq!(bad, None, "non-finite interpolant at t = {bad:?}");
}

fn runs_are_bit_identical(m: &Method) {
    let once = || {
        let mut it = (m.typical)(BIG);
        let mut y = Y0;
        let mut samples = Vec::new();
        run(
            &mut *it,
            &mut Driven { w: 3.0, a: 2.0 },
            &CALLS,
            &mut y,
            &mut |d| {
                let mut out = [0.0; 3];
                d.eval(0.5 * (d.t_start() + d.t_end()), &mut out);
                samples.push(d.t_end().to_bits());
                samples.extend(out.map(f64::to_bits));
            },
        )
        .unwrap();
        (it.stats(), y.map(f64::to_bits), samples)
    };
    let (a, b) = (once(), once());
    assert!(a.0.steps > 10, "{:?}", a.0);
    assert_eq!(a, b);
}

fn meets_its_tolerance(m: &Method) {
    // 30 periods of a fast oscillator: the global error stays within a few thousand times
    // the local tolerance and falls with it.
    let make = m.tolerance.expect("an adaptive method");
    let fast = Driven {
        w: 2.0 * std::f64::consts::PI * 15.0,
        a: 3.0,
    };
    let mut last = f64::INFINITY;
    for rtol in [1e-6, 1e-9, 1e-11] {
        let mut y = Y0;
        let mut it = make(rtol);
        let mut sys = fast;
        it.integrate(&mut sys, 0.0, 2.0, &mut y, &mut |_| {})
            .unwrap();
        let err = fast.error(2.0, &y);
        assert!(
            err < 3e3 * rtol,
            "{}, rtol {rtol}: error {err:e}",
            it.name()
        );
        assert!(err < last, "rtol {rtol}: error {err:e} not below {last:e}");
        last = err;
    }
}

/// The suite for one method (`adaptive`: with the tolerance test).
macro_rules! conformance {
    ($name:ident: $method:expr $(, $extra:ident)*) => {
        mod $name {
            use super::*;

            #[test]
            fn converges_at_its_order() {
                super::converges_at_its_order(&$method);
            }
            #[test]
            fn dense_output_has_its_order() {
                super::dense_output_has_its_order(&$method);
            }
            #[test]
            fn stops_exactly_at_interval_ends_and_counts_its_work() {
                super::stops_exactly_at_interval_ends_and_counts_its_work(&$method);
            }
            #[test]
            fn gets_exactly_its_step_budget() {
                super::gets_exactly_its_step_budget(&$method);
            }
            #[test]
            fn fails_on_non_finite_states_without_output_of_them() {
                super::fails_on_non_finite_states_without_output_of_them(&$method);
            }
            #[test]
            fn runs_are_bit_identical() {
                super::runs_are_bit_identical(&$method);
            }
            $(
                #[test]
                fn $extra() {
                    super::$extra(&$method);
                }
            )*
        }
    };
}

conformance!(dp54: DP54, meets_its_tolerance);
conformance!(dop853: DOP853, meets_its_tolerance);
conformance!(ark436: ARK436, meets_its_tolerance);
conformance!(rk4: RK4);

#[test]
fn rk4_refuses_at_once_a_run_beyond_its_budget() {
    // 40 s at a step of 1e-12 s would be 4e13 steps (days): the budget check comes first.
    let start = std::time::Instant::now();
    let mut rk = Rk4::new(1e-12, 50_000_000);
    let (mut y, mut sys) = (Y0, SLOW);
    let r = rk.integrate(&mut sys, 0.0, 40.0, &mut y, &mut |_| {});
    match r {
        Err(Error::Integration { t, reason }) => {
            assert_eq!(t, 0.0);
            for piece in [
                "step budget solver.max_steps = 50000000",
                "solver.step = 1e-12 s",
                "needs 40000000000000 steps",
            ] {
                assert!(reason.contains(piece), "{piece:?} not in {reason:?}");
            }
        }
        other => panic!("expected the step budget error, got {other:?}"),
    }
    assert_eq!(rk.stats(), Stats::default());
    assert!(start.elapsed().as_secs_f64() < 1.0);
}
