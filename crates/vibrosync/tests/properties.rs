//! Properties over random valid machines (proptest): the built-in machines and the DC rig with
//! their masses, radii, stiffnesses, dampings, supplies, initial states, gravity, schedule and
//! integrator drawn at random, each run for 0.2 to 0.8 s. For every machine:
//!
//! - the energy closes: |input - (losses + stored-energy changes)| is a small part of the
//!   electrical input (the balance of `simulate::EnergyBalance`), within a bound per method;
//! - the same machine twice gives bit-identical results;
//! - no NaN or infinity in the trajectory, the energy balance, the window summaries or the
//!   averaged theory;
//! - bounded work: the integrator's steps stay within `solver.max_steps`, and a budget far too
//!   small for the run is an error that names the budget, never a longer run.
//!
//! The checks of a result are the fuzz targets' own (`fuzz/src/harness.rs`). The case count
//! is small (the file runs in seconds in release); `PROPTEST_CASES=N` runs more.

#[path = "../../../fuzz/src/harness.rs"]
#[allow(dead_code)]
mod harness;

use proptest::prelude::*;
use proptest::test_runner::Config;
use vibrosync::simulate::simulate;
use vibrosync::spec::{SolverSpec, SwitchSpec};
use vibrosync::{scenarios, theory, Spec};

/// The machines the random ones are drawn around.
const BASES: &[&str] = &[
    "paper-fig9",
    "paper-fig10",
    "linear-screen",
    "planar-corotating",
    "four-exciter",
    "dc-motors",
];

const METHODS: &[&str] = &["dop853", "dp54", "ark436", "rk4"];

/// Largest relative closure error of the energy balance per method over these short runs.
/// Seen over the draws: dop853 (rtol 1e-10) ~1e-12, dp54 (1e-9) ~1e-10, rk4 (1e-4 s) ~1e-9,
/// ark436 (2e-5) ~1e-5; each bound leaves a factor of 100 or more.
fn closure_bound(method: &str) -> f64 {
    match method {
        "dop853" | "dp54" => 1e-8,
        "rk4" => 1e-6,
        _ => 1e-3,
    }
}

/// A random machine: the scales multiply the base's values.
#[derive(Debug, Clone)]
struct Draw {
    base: usize,
    method: usize,
    body_mass: f64,
    stiffness: f64,
    damping: f64,
    rotor_mass: f64,
    radius: f64,
    supply: f64,
    angles: Vec<f64>,
    speeds: Vec<f64>,
    gravity: bool,
    duration: f64,
    late_switch_on: bool,
}

fn draw() -> impl Strategy<Value = Draw> {
    (
        (0..BASES.len(), 0..METHODS.len()),
        (1.0..2.0f64, 0.5..2.0f64, 0.5..2.0f64),
        (0.5..1.0f64, 0.7..1.3f64, 0.85..1.15f64),
        (
            prop::collection::vec(-3.2..3.2f64, 4),
            prop::collection::vec(0.0..60.0f64, 4),
        ),
        (any::<bool>(), 0.2..0.8f64, any::<bool>()),
    )
        .prop_map(
            |(
                (base, method),
                (body_mass, stiffness, damping),
                (rotor_mass, radius, supply),
                (angles, speeds),
                (gravity, duration, late_switch_on),
            )| Draw {
                base,
                method,
                body_mass,
                stiffness,
                damping,
                rotor_mass,
                radius,
                supply,
                angles,
                speeds,
                gravity,
                duration,
                late_switch_on,
            },
        )
}

fn base_spec(name: &str) -> Spec {
    if name == "dc-motors" {
        Spec::from_toml(include_str!("data/dc-motors.toml")).expect("the DC rig parses")
    } else {
        scenarios::builtin(name).expect("a built-in scenario")
    }
}

fn scale(v: &mut Option<f64>, s: f64) {
    if let Some(x) = v {
        *x *= s;
    }
}

/// The scenario of a draw: every motor on at t = 0, or (`late_switch_on`) the last one at
/// half the run.
fn machine(d: &Draw) -> Spec {
    let mut s = base_spec(BASES[d.base]);
    s.duration = d.duration;
    s.gravity = d.gravity.then_some(9.81);
    s.body.mass *= d.body_mass;
    for v in [
        &mut s.body.inertia.psi,
        &mut s.body.inertia.theta,
        &mut s.body.inertia.rz,
    ] {
        scale(v, d.body_mass);
    }
    let k = &mut s.body.stiffness;
    for v in [
        &mut k.x,
        &mut k.y,
        &mut k.z,
        &mut k.psi,
        &mut k.theta,
        &mut k.rz,
    ] {
        scale(v, d.stiffness);
    }
    if let Some(c) = &mut s.body.damping {
        for v in [
            &mut c.x,
            &mut c.y,
            &mut c.z,
            &mut c.psi,
            &mut c.theta,
            &mut c.rz,
        ] {
            scale(v, d.damping);
        }
    }
    for sup in &mut s.supports {
        sup.stiffness.iter_mut().for_each(|x| *x *= d.stiffness);
    }
    for (i, r) in s.rotors.iter_mut().enumerate() {
        r.mass *= d.rotor_mass;
        r.radius *= d.radius;
        r.initial_angle = Some(d.angles[i % d.angles.len()]);
        r.initial_speed = Some(d.speeds[i % d.speeds.len()]);
    }
    for m in &mut s.motors {
        scale(&mut m.voltage_rms, d.supply);
        scale(&mut m.voltage, d.supply);
    }
    let names: Vec<String> = s.motors.iter().map(|m| m.name.clone()).collect();
    s.schedule = names
        .iter()
        .enumerate()
        .map(|(k, name)| SwitchSpec {
            t: if d.late_switch_on && k + 1 == names.len() && k > 0 {
                d.duration / 2.0
            } else {
                0.0
            },
            motor: name.clone(),
            action: "on".into(),
        })
        .collect();
    // The window analysis: the default windows (half of each interval).
    s.analysis = None;
    s.solver = Some(SolverSpec {
        method: Some(METHODS[d.method].into()),
        ..Default::default()
    });
    s
}

fn config() -> Config {
    Config {
        // A few dozen short runs: seconds in release. PROPTEST_CASES overrides.
        cases: 48,
        max_global_rejects: 2000,
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_machines_close_their_energy_repeat_exactly_and_stay_finite(d in draw()) {
        let spec = machine(&d);
        // A draw outside the rules (e.g. rotors too heavy for the body) is not a machine.
        let model = spec.validate();
        prop_assume!(model.is_ok());
        let model = model.unwrap();
        let method = METHODS[d.method];
        let a = simulate(&model).map_err(|e| TestCaseError::fail(format!("{method}: {e}")))?;
        let b = simulate(&model).map_err(|e| TestCaseError::fail(format!("{method}: {e}")))?;
        // No NaN, the steps within the budget, the windows finite.
        harness::check_result(&model, &a);
        // Determinism.
        prop_assert!(harness::identical(&a, &b), "{method}: two runs differ");
        // The energy closes. The input is positive: every motor is on for most of the run.
        let e = &a.energy;
        prop_assert!(e.electrical_input_j > 0.0, "input {} J", e.electrical_input_j);
        prop_assert!(
            e.relative_closure_error <= closure_bound(method),
            "{method}: closure {:.3e} of the input {:.3e} J",
            e.relative_closure_error,
            e.electrical_input_j
        );
        // The averaged theory of a two-rotor machine: finite wherever it answers.
        if model.machine().rotors().len() == 2 {
            let opts = theory::Options { scan_points: 400, ..Default::default() };
            if let Ok(t) = theory::analyze(&model, &opts) {
                harness::check_theory(&t);
            }
        }
    }

    #[test]
    fn a_budget_too_small_is_an_error_naming_it_never_a_longer_run(
        d in draw(),
        budget in 1u64..20,
    ) {
        let mut spec = machine(&d);
        spec.solver.get_or_insert_with(SolverSpec::default).max_steps = Some(budget);
        let model = spec.validate();
        prop_assume!(model.is_ok());
        let model = model.unwrap();
        // Every run here needs more: a 0.2 s run takes 2000 steps of rk4 and 60 or more of the
        // adaptive methods (the motors' electrical time constants are a few ms).
        match simulate(&model) {
            Ok(r) => prop_assert!(
                false,
                "{} steps with a budget of {budget}",
                r.stats.steps + r.stats.rejected_steps
            ),
            Err(e) => prop_assert!(
                e.to_string().contains("solver.max_steps"),
                "the error does not name the budget: {e}"
            ),
        }
    }
}
