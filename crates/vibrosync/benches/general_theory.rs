//! The cost of one theory point: the general averaged theory (docs/theory.md §14) for one motor
//! configuration of the paper's two-rotor rig (`paper-fig9`, both motors on) and of the
//! four-rotor, six-DOF `four-exciter` (all motors on) — each through `general_configuration`
//! (the machine prepared on every call), on a `GeneralMachine` prepared once, and on that
//! machine without the point paths (`details: false`, a sweep's point) — and for the
//! ratio the paper-specific
//! theory's configuration on the same two-rotor rig (its 4000-point speed scan).
//!
//! Run with `cargo bench -p vibrosync --bench general_theory -- --warm-up-time 1
//! --measurement-time 3`. Each case prints its steady states once on stderr, so that a change
//! of the result shows beside the timing.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Duration;
use vibrosync::theory::general::{general_configuration, GeneralMachine, GeneralOptions};
use vibrosync::theory::{self, TwoRotorMachine};
use vibrosync::{scenarios, Model};

fn model(name: &str) -> Model {
    scenarios::builtin(name)
        .unwrap_or_else(|e| panic!("{name} is built in: {e}"))
        .validate()
        .unwrap_or_else(|e| panic!("benchmark scenario {name} is invalid: {e}"))
}

fn general(c: &mut Criterion) {
    let opts = GeneralOptions::default();
    let mut g = c.benchmark_group("general_theory");
    for (name, case) in [
        ("paper-fig9", "two_rotors_paper_fig9"),
        ("four-exciter", "four_rotors_four_exciter"),
    ] {
        let m = model(name);
        let on = vec![true; m.machine().motors().len()];
        let cfg = general_configuration(&m, &on, &opts);
        eprintln!(
            "{case}: {} steady states, {} search points, stable: {:?}",
            cfg.steady_states.len(),
            cfg.search.points,
            cfg.stable().map(|s| (s.speed_rpm, s.phases_deg.clone()))
        );
        // A four-rotor point takes long enough that 20 samples keep the case within seconds.
        g.sample_size(if m.machine().rotors().len() > 2 {
            20
        } else {
            100
        });
        g.bench_function(case, |b| {
            b.iter(|| general_configuration(black_box(&m), black_box(&on), &opts))
        });
        // The same point on a machine prepared once (what a sweep over configurations or
        // settings pays per point).
        let machine = GeneralMachine::new(&m);
        g.bench_function(format!("{case}_prepared"), |b| {
            b.iter(|| machine.configuration(black_box(&on), &opts))
        });
        // What a sweep's theory columns pay per point: the prepared machine without the point
        // paths (`details: false`; the same states, speeds, phases and eigenvalues).
        let lean = GeneralOptions {
            details: false,
            ..GeneralOptions::default()
        };
        g.bench_function(format!("{case}_sweep_point"), |b| {
            b.iter(|| machine.configuration(black_box(&on), &lean))
        });
    }
    g.finish();
}

fn paper(c: &mut Criterion) {
    let m = model("paper-fig9");
    let machine = TwoRotorMachine::from_model(&m).expect("the paper's theory applies");
    let opts = theory::Options::default();
    let mut g = c.benchmark_group("paper_theory");
    g.bench_function("paper_fig9_configuration", |b| {
        b.iter(|| theory::configuration(black_box(&machine), [true, true], &opts))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // Short defaults (the command line overrides them).
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    targets = general, paper
}
criterion_main!(benches);
