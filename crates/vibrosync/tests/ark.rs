//! The IMEX integrator `ark436` (Kennedy & Carpenter's ARK4(3)6L[2]SA), what is its own (the
//! conformance suite `tests/integrator_conformance.rs` checks what all integrators share):
//! convergence order with a nonlinear two-way coupling of the explicit and implicit parts and
//! stiff stability on a split test problem, the need for a split system, the split of the
//! motor equations (f_E + f_I = f, the flux solve), and on `paper-fig9` the accuracy against a
//! tight reference, the work against dp54 and determinism.

use vibrosync::bench::{self, BenchSettings};
use vibrosync::dynamics::Dynamics;
use vibrosync::integrator::{Ark436, Dop853, Dp54, Integrator, OdeSystem, SplitSystem};
use vibrosync::model::{Method, SolverOptions};
use vibrosync::scenarios::builtin;
use vibrosync::simulate::StateRecord;
use vibrosync::spec::SolverSpec;
use vibrosync::Error;

/// y = (x, v, z): x' = v, v' = -x + 0.5 z + cos t (explicit part) and z' = -lambda (z - sin x)
/// (implicit part: linear in z for a given x, like the motor fluxes for a given rotor speed).
struct Split {
    lambda: f64,
}

impl OdeSystem for Split {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -y[0] + 0.5 * y[2] + t.cos();
        dy[2] = -self.lambda * (y[2] - y[0].sin());
    }
    fn as_split(&mut self) -> Option<&mut dyn SplitSystem> {
        Some(self)
    }
}

impl SplitSystem for Split {
    fn rhs_split(&mut self, t: f64, y: &[f64], fe: &mut [f64], fi: &mut [f64]) {
        self.rhs(t, y, fe);
        fi.fill(0.0);
        fi[2] = fe[2];
        fe[2] = 0.0;
    }
    fn solve_implicit(&mut self, _t: f64, a: f64, z: &mut [f64]) {
        // z - a (-lambda (z - sin x)) = r.
        z[2] = (z[2] + a * self.lambda * z[0].sin()) / (1.0 + a * self.lambda);
    }
}

const Y0: [f64; 3] = [1.0, 0.0, 0.3];

/// The test problem integrated tightly by dop853 (explicit: small steps, fine at these lambdas).
fn reference(lambda: f64, t1: f64) -> [f64; 3] {
    let mut y = Y0;
    Dop853::new(1e-13, 1e-3, 100_000_000)
        .integrate(&mut Split { lambda }, 0.0, t1, &mut y, &mut |_| {})
        .unwrap();
    y
}

/// ark436 with steps fixed at `h` (a tolerance so loose that only the largest step limits).
fn fixed_step(lambda: f64, h: f64, t1: f64) -> ([f64; 3], Ark436) {
    let mut y = Y0;
    let mut ark = Ark436::new(1e12, h, 10_000_000);
    ark.integrate(&mut Split { lambda }, 0.0, t1, &mut y, &mut |_| {})
        .unwrap();
    (y, ark)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn ark436_converges_at_fourth_order_on_a_split_problem() {
    // Non-stiff regime (h lambda <= 0.2): the IMEX method shows its order 4 with the explicit
    // and implicit parts coupled nonlinearly both ways (the coupling order conditions).
    let exact = reference(2.0, 2.0);
    let errs: Vec<f64> = [0.1, 0.05, 0.025]
        .iter()
        .map(|&h| max_diff(&fixed_step(2.0, h, 2.0).0, &exact))
        .collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (3.6..4.6).contains(&order),
            "order {order}, errors {errs:?}"
        );
    }
}

#[test]
fn ark436_is_stable_and_accurate_far_beyond_the_explicit_limit() {
    // lambda = 1e4 at h = 0.05: h lambda = 500, about 150 times dp54's stability limit.
    let lambda = 1e4;
    let exact = reference(lambda, 5.0);
    let (y, ark) = fixed_step(lambda, 0.05, 5.0);
    let err = max_diff(&y, &exact);
    assert!(y.iter().all(|v| v.is_finite()) && err < 1e-5, "error {err}");
    assert!(ark.stats().steps < 110, "{:?}", ark.stats());
    // Adaptive at rtol 1e-6: accuracy, not stability, sets the steps; dp54 is held at its
    // stability limit (about 3.3 / lambda).
    let mut y = Y0;
    let mut ark = Ark436::new(1e-6, 1.0, 10_000_000);
    ark.integrate(&mut Split { lambda }, 0.0, 5.0, &mut y, &mut |_| {})
        .unwrap();
    assert!(max_diff(&y, &exact) < 1e-4, "{}", max_diff(&y, &exact));
    let mut y = Y0;
    let mut dp = Dp54::new(1e-6, 1.0, 10_000_000);
    dp.integrate(&mut Split { lambda }, 0.0, 5.0, &mut y, &mut |_| {})
        .unwrap();
    assert!(
        20 * ark.stats().rhs_evaluations < dp.stats().rhs_evaluations,
        "ark436 {:?} vs dp54 {:?}",
        ark.stats(),
        dp.stats()
    );
}

#[test]
fn both_ways_of_taking_the_implicit_stage_derivative_agree() {
    // f_I(Z_i) from the solve, (Z_i - R_i) / (h gamma), or from rhs_split: equal to rounding
    // for an exact linear solve.
    let lambda = 1e3;
    let mut a = Y0;
    let mut b = Y0;
    let mut from_solve = Ark436::new(1e-8, 0.1, 1_000_000);
    from_solve.implicit_from_solve = true;
    from_solve
        .integrate(&mut Split { lambda }, 0.0, 3.0, &mut a, &mut |_| {})
        .unwrap();
    Ark436::new(1e-8, 0.1, 1_000_000)
        .integrate(&mut Split { lambda }, 0.0, 3.0, &mut b, &mut |_| {})
        .unwrap();
    assert!(max_diff(&a, &b) < 1e-12, "{a:?} vs {b:?}");
}

#[test]
fn ark436_needs_a_split_system() {
    struct Plain;
    impl OdeSystem for Plain {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
            dy[0] = 1.0;
        }
    }
    let mut ark = Ark436::new(1e-6, 0.1, 1000);
    let r = ark.integrate(&mut Plain, 0.0, 1.0, &mut [0.0], &mut |_| {});
    match r {
        Err(Error::Integration { reason, .. }) => assert!(reason.contains("split"), "{reason}"),
        other => panic!("expected an integration error, got {other:?}"),
    }
    assert_eq!(ark.stats().rhs_evaluations, 0);
}

/// A state of `paper-fig9` with nonzero body motion, rotor speeds and fluxes.
fn fig9_state(d: &Dynamics<'_>) -> Vec<f64> {
    let l = &d.layout;
    let mut y = d.initial_state();
    for (i, v) in y.iter_mut().enumerate() {
        *v += 1e-3 * ((i as f64) * 0.7).sin();
    }
    for i in 0..l.nr {
        y[l.omega(i)] = 90.0 + 3.0 * i as f64;
    }
    for states in &l.motor_states {
        for (slot, v) in states.clone().zip([0.9, -0.4, 0.7, -0.5]) {
            y[slot] = v;
        }
    }
    y
}

#[test]
fn motor_equations_split_into_explicit_and_linear_implicit_parts() {
    let model = builtin("paper-fig9").unwrap().validate().unwrap();
    for with_energy in [false, true] {
        let d = Dynamics::with_energy(&model, with_energy);
        let l = &d.layout;
        let mut ws = d.workspace();
        let y = fig9_state(&d);
        let n = l.len;
        for on in [[true, true], [true, false], [false, false]] {
            let mut f = vec![0.0; n];
            let (mut fe, mut fi) = (vec![7.0; n], vec![7.0; n]);
            d.rhs(&on, &y, &mut f, &mut ws);
            d.rhs_split(&on, &y, &mut fe, &mut fi, &mut ws);
            let flux: Vec<usize> = l.motor_states.iter().flat_map(|r| r.clone()).collect();
            assert_eq!(flux.len(), 8, "two dynamic motors, four fluxes each");
            for i in 0..n {
                assert_eq!(fe[i] + fi[i], f[i], "component {i}");
                if flux.contains(&i) {
                    assert_eq!(fe[i], 0.0);
                } else {
                    assert_eq!(fi[i], 0.0);
                }
            }
            // The stage equation z - a f_I(z) = r holds after the solve, the explicit
            // components untouched, for stiff and mild a.
            for a in [1e-4, 2.5e-3, 0.05, 10.0] {
                let r = y.clone();
                let mut z = r.clone();
                d.solve_motor_states(&on, a, &mut z);
                d.rhs_split(&on, &z, &mut fe, &mut fi, &mut ws);
                for i in 0..n {
                    if flux.contains(&i) {
                        let res = z[i] - a * fi[i] - r[i];
                        assert!(
                            res.abs() < 1e-12 * (1.0 + r[i].abs() + (a * fi[i]).abs()),
                            "on {on:?}, a {a}, component {i}: residual {res:e}"
                        );
                    } else {
                        assert_eq!(z[i], r[i]);
                    }
                }
            }
        }
    }
}

fn fig9_model_with(method: &str, rtol: Option<f64>) -> vibrosync::Model {
    let mut spec = builtin("paper-fig9").unwrap();
    spec.solver = Some(SolverSpec {
        method: Some(method.into()),
        rtol,
        ..Default::default()
    });
    spec.validate().unwrap()
}

#[test]
fn scenarios_accept_ark436_and_its_default_tolerance_meets_the_goal() {
    let model = fig9_model_with("ark436", None);
    assert_eq!(model.run().solver().method, Method::Ark436);
    let rtol = model.run().solver().rtol;
    assert_eq!(rtol, 2e-5);
    // The bench setting of this tolerance agrees with dop853 at rtol / 1000 within 1e-3 r/min
    // and deg, with margin (the measured deviation is ~7e-5).
    let settings = BenchSettings {
        method: Method::Ark436,
        rtol,
        repeat: 1,
        ..BenchSettings::default()
    };
    let r = bench::bench("paper-fig9", &model, &settings).unwrap();
    assert!(r.method.starts_with("ark436"), "{}", r.method);
    assert!(r.accuracy.max < 3e-4, "{:?}", r.accuracy);
    // An unknown method names the accepted ones.
    let mut spec = builtin("paper-fig9").unwrap();
    spec.solver = Some(SolverSpec {
        method: Some("euler".into()),
        ..Default::default()
    });
    let e = spec.validate().unwrap_err().to_string();
    assert!(e.contains("\"ark436\""), "{e}");
}

#[test]
fn ark436_needs_fewer_evaluations_than_dp54_at_the_accuracy_goal_on_paper_fig9() {
    // dp54 at rtol 1e-4 (the bench fast setting) is held at the flux modes' stability limit;
    // ark436 at rtol 3e-4 meets the same 1e-3 goal with ~20 % fewer evaluations, its steps set
    // by the accuracy of the body's rocking angles.
    let model = builtin("paper-fig9").unwrap().validate().unwrap();
    let run = |method, rtol| {
        let settings = BenchSettings {
            method,
            rtol,
            repeat: 1,
            ..BenchSettings::default()
        };
        bench::bench("paper-fig9", &model, &settings).unwrap()
    };
    let ark = run(Method::Ark436, 3e-4);
    let dp = run(Method::Dp54, 1e-4);
    assert!(ark.accuracy.max <= 1e-3, "{:?}", ark.accuracy);
    assert!(
        ark.rhs_evaluations * 10 < dp.rhs_evaluations * 9,
        "ark436 {} vs dp54 {}",
        ark.rhs_evaluations,
        dp.rhs_evaluations
    );
}

#[test]
fn ark436_runs_are_deterministic_and_simulate_uses_it() {
    let model = builtin("paper-fig9").unwrap().validate().unwrap();
    let d = Dynamics::with_energy(&model, false);
    let solver = SolverOptions {
        method: Method::Ark436,
        rtol: 3e-4,
        max_step: 0.05,
        ..*model.run().solver()
    };
    let (mut a, mut b) = (StateRecord::default(), StateRecord::default());
    let sa = bench::run_once(&d, &solver, &mut a).unwrap();
    let sb = bench::run_once(&d, &solver, &mut b).unwrap();
    assert_eq!(sa, sb);
    assert_eq!(a.t, b.t);
    assert_eq!(a.y.len(), b.y.len());
    assert!(a
        .y
        .iter()
        .zip(&b.y)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    // The full simulation (energy accumulators, default largest step) with ark436 at its
    // default tolerance closes the energy balance and reproduces dop853's windows.
    let m = fig9_model_with("ark436", None);
    let r = vibrosync::simulate::simulate(&m).unwrap();
    assert!(r.method.starts_with("ark436"));
    assert!(r.energy.relative_closure_error < 1e-4, "{:?}", r.energy);
    let reference = vibrosync::simulate::simulate(&model).unwrap();
    let wa = vibrosync::analysis::analyze_windows(&m, &r.trajectory);
    let wr = vibrosync::analysis::analyze_windows(&model, &reference.trajectory);
    assert_eq!(wa.len(), wr.len());
    for (x, y) in wa.iter().zip(&wr) {
        assert_eq!(x.speed_rpm.len(), y.speed_rpm.len());
        for (u, v) in x.speed_rpm.iter().zip(&y.speed_rpm) {
            assert!((u - v).abs() < 1e-3, "{u} vs {v}");
        }
    }
}
