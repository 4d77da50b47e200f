//! What the fuzz targets do with one input, shared with the test that replays the fuzz
//! regressions (`crates/vibrosync/tests/fuzz_regressions.rs` includes this file), so that a
//! finding is replayed by exactly the code that found it.
//!
//! An input is TOML text. Whatever it holds, parsing, validation and a short run must return
//! (an error is a fine answer) and never panic; what they return must hold:
//!
//! - a parsed scenario prints back to TOML that parses to the same scenario;
//! - a refused scenario names at least one field and rule;
//! - a valid scenario runs, cut to a short bounded run ([`bound`]: at most
//!   [`MAX_DURATION`] s, [`MAX_SAMPLES`] samples and [`MAX_STEPS`] integrator steps, so that
//!   no input can hang the fuzzer), either to an error or to a result whose every sample,
//!   energy term, window summary and steady state of the theory is finite, with the steps within the
//!   budget, bit-identical when run twice;
//! - a sweep description is refused with a message or resolves to a plan whose first and last
//!   points give scenarios (their validation may refuse them).

use vibrosync::spec::{SolverSpec, Spec};
use vibrosync::{analysis, simulate, sweep, theory, Error, Model};

/// Longest simulated time of a fuzzed run, s.
pub const MAX_DURATION: f64 = 0.05;
/// Most output samples of a fuzzed run.
pub const MAX_SAMPLES: f64 = 2000.0;
/// Step budget of a fuzzed run.
pub const MAX_STEPS: u64 = 20_000;

/// The scenario target: parse, validate, a short bounded run, the window analysis and the
/// averaged theory.
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let spec = match Spec::from_toml(text) {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty(), "a parse error without a message");
            return;
        }
    };
    round_trip(&spec);
    let model = match spec.validate() {
        Ok(m) => m,
        Err(e) => {
            refused_with_reason(&e);
            return;
        }
    };
    if model.machine().rotors().len() == 2 {
        // The averaged theory of a two-rotor machine (a refusal is an answer).
        let opts = theory::Options {
            scan_points: 200,
            ..Default::default()
        };
        if let Ok(a) = theory::analyze(&model, &opts) {
            check_theory(&a);
        }
    }
    let Ok(short) = model.variant("bounded for fuzzing", bound) else {
        return;
    };
    let first = simulate::simulate(&short);
    let second = simulate::simulate(&short);
    match (&first, &second) {
        (Ok(a), Ok(b)) => {
            check_result(&short, a);
            assert!(
                identical(a, b),
                "the same machine twice gave different results"
            );
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "different errors"),
        _ => panic!("the same machine ran once and failed once"),
    }
}

/// The sweep target: parse, validate and plan a sweep description, and the scenarios of its
/// first and last points. Only built-in bases are read (a path would let the input read any
/// file of the machine).
pub fn sweep(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let spec = match sweep::SweepSpec::from_toml(text) {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty(), "a parse error without a message");
            return;
        }
    };
    if vibrosync::scenarios::builtin(&spec.base).is_err() {
        return;
    }
    let plan = match sweep::Plan::new(&spec, None) {
        Ok(p) => p,
        Err(e) => {
            assert!(!e.to_string().is_empty(), "a refusal without a message");
            return;
        }
    };
    assert!(!plan.is_empty(), "a plan without points");
    assert!(plan.len() <= sweep::description::MAX_POINTS);
    assert_eq!(plan.fingerprint, plan.compute_fingerprint());
    for i in [0, plan.len() - 1] {
        let values = plan.values(i);
        assert_eq!(values.len(), plan.axes.len());
        if let Ok(model) = plan.model(&values) {
            if let Ok(short) = model.variant("bounded for fuzzing", bound) {
                if let Ok(r) = simulate::simulate(&short) {
                    check_result(&short, &r);
                }
            }
        }
    }
}

/// Cuts a scenario to a short run: at most [`MAX_DURATION`] s and [`MAX_SAMPLES`] samples (at
/// the scenario's own sample rate, which validation ties to the motors' speeds), the events
/// inside it, the step budget at most [`MAX_STEPS`] and rk4's fixed step no finer than the
/// budget allows.
pub fn bound(s: &mut Spec) {
    let rate = s
        .sample_rate
        .unwrap_or(vibrosync::model::DEFAULT_SAMPLE_RATE);
    let cap = MAX_DURATION.min(MAX_SAMPLES / rate);
    if s.duration > cap {
        s.duration = cap;
    }
    let d = s.duration;
    s.schedule.retain(|e| e.t < d);
    if let Some(a) = &mut s.analysis {
        a.window = None;
    }
    let solver = s.solver.get_or_insert_with(SolverSpec::default);
    solver.max_steps = Some(solver.max_steps.unwrap_or(MAX_STEPS).min(MAX_STEPS));
    if let Some(step) = solver.step {
        solver.step = Some(step.max(d / MAX_STEPS as f64));
    }
}

/// The averaged theory's answer: every steady state it finds is finite, but for the documented
/// exceptions: zeta = |T_C / T_L| is infinite where T_L = 0 (an undamped body), a DOF's xi where
/// it has no spring, and a
/// configuration's `speed_range`, `running_speed`, `sync_ratio` and `min_sync_ratio` are NaN or
/// infinite where there is no operating range or no running speed (`theory::Configuration`).
pub fn check_theory(a: &theory::Analysis) {
    for (k, c) in a.configurations.iter().enumerate() {
        let mut states = c.steady_states.clone();
        for s in &mut states {
            let q = &mut s.quantities;
            if q.zeta == f64::INFINITY && q.T_L == 0.0 {
                q.zeta = 0.0;
            }
            // xi_i is infinite without a spring (k_i = 0: natural frequency 0), as documented
            // (theory::DofResponse::xi).
            for d in &mut q.coefficients.dofs {
                if d.xi == f64::INFINITY && d.natural_frequency == 0.0 {
                    d.xi = 0.0;
                }
            }
        }
        assert_finite(&format!("theory, configuration {k}"), &states);
        assert!(!c.verdict.is_empty(), "configuration {k} without a verdict");
        if !c.steady_states.is_empty() {
            assert_finite(
                &format!("theory, configuration {k}, speed range"),
                &c.speed_range,
            );
        }
        if let Some(i) = c.stable_index {
            assert!(i < c.steady_states.len(), "stable index {i} out of range");
        }
    }
}

/// A successful run: finite, within its budget, its energy balance and windows finite.
pub fn check_result(model: &Model, r: &simulate::SimulationResult) {
    let budget = model.run().solver().max_steps;
    assert!(
        r.stats.steps <= budget,
        "{} steps over a budget of {budget}",
        r.stats.steps
    );
    let t = &r.trajectory;
    assert_eq!(t.len(), model.run().n_samples(), "sample count");
    let all =
        t.t.iter()
            .chain(t.q.iter().flatten())
            .chain(&t.phi)
            .chain(&t.omega)
            .chain(&t.torque)
            .chain(&t.current)
            .chain(t.qd.iter().flatten())
            .chain(t.qdd.iter().flatten())
            .chain(&t.power_in)
            .chain(&t.copper_loss)
            .chain(&r.final_state);
    for v in all {
        assert!(v.is_finite(), "a non-finite sample {v} in a successful run");
    }
    assert_finite("energy balance", &energy_terms(&r.energy));
    let windows = analysis::analyze_windows(model, t);
    assert_finite("window summaries", &windows);
}

fn energy_terms(e: &simulate::EnergyBalance) -> Vec<f64> {
    vec![
        e.electrical_input_j,
        e.copper_loss_j,
        e.motor_shaft_work_j,
        e.shaft_damping_j,
        e.support_damping_j,
        e.switching_loss_j,
        e.delta_kinetic_j,
        e.delta_potential_j,
        e.delta_magnetic_j,
        e.closure_error_j,
        e.relative_closure_error,
        e.mechanical_closure_error_j,
    ]
}

/// Bit-identical trajectories, energy balances and counters.
pub fn identical(a: &simulate::SimulationResult, b: &simulate::SimulationResult) -> bool {
    let bits = |r: &simulate::SimulationResult| -> Vec<u64> {
        let t = &r.trajectory;
        t.t.iter()
            .chain(t.q.iter().flatten())
            .chain(&t.phi)
            .chain(&t.omega)
            .chain(&t.torque)
            .chain(&t.current)
            .chain(t.qd.iter().flatten())
            .chain(t.qdd.iter().flatten())
            .chain(&t.power_in)
            .chain(&t.copper_loss)
            .chain(&r.final_state)
            .chain(&energy_terms(&r.energy))
            .map(|v| v.to_bits())
            .collect()
    };
    a.stats.steps == b.stats.steps
        && a.stats.rejected_steps == b.stats.rejected_steps
        && a.stats.rhs_evaluations == b.stats.rhs_evaluations
        && bits(a) == bits(b)
}

/// The printed scenario parses back to itself (compared as printed, so that a NaN compares).
pub fn round_trip(spec: &Spec) {
    let printed = spec.to_toml();
    let back = Spec::from_toml(&printed)
        .unwrap_or_else(|e| panic!("the printed scenario does not parse: {e}\n{printed}"));
    assert_eq!(
        back.to_toml(),
        printed,
        "the printed scenario changed on reading"
    );
}

fn refused_with_reason(e: &Error) {
    if let Error::Invalid(rules) = e {
        assert!(!rules.is_empty(), "refused without a rule");
        for r in rules {
            assert!(!r.path.is_empty(), "a rule without a field: {r}");
            assert!(!r.rule.is_empty(), "a rule without its rule: {r}");
        }
    }
    assert!(!e.to_string().is_empty(), "a refusal without a message");
}

/// Fails on any NaN or infinity in the serialized value.
pub fn assert_finite<T: serde::Serialize>(what: &str, v: &T) {
    let value = serde_value::to_value(v).expect("serializable");
    let mut path = String::new();
    if let Some(bad) = non_finite(&value, &mut path) {
        panic!("{what}: {bad}");
    }
}

fn non_finite(v: &serde_value::Value, path: &mut String) -> Option<String> {
    use serde_value::Value as V;
    let here = |x: f64, path: &str| (!x.is_finite()).then(|| format!("{x} at {path}"));
    match v {
        V::F64(x) => here(*x, path),
        V::F32(x) => here(f64::from(*x), path),
        V::Option(Some(b)) | V::Newtype(b) => non_finite(b, path),
        V::Seq(items) => items.iter().enumerate().find_map(|(i, x)| {
            let len = path.len();
            path.push_str(&format!("[{i}]"));
            let r = non_finite(x, path);
            path.truncate(len);
            r
        }),
        V::Map(m) => m.iter().find_map(|(k, x)| {
            let len = path.len();
            match k {
                V::String(s) => path.push_str(&format!(".{s}")),
                other => path.push_str(&format!(".{other:?}")),
            }
            let r = non_finite(x, path);
            path.truncate(len);
            r
        }),
        _ => None,
    }
}
