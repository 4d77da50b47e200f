//! The cost of the exact stability (docs/stability.md) of `paper-fig9` with both motors on:
//! the orbit by Newton shooting and the Floquet multipliers, started from the converged orbit
//! of a previous call (what each step of a continuation pays), and the whole configuration
//! with its settling run from the schedule; and a 50-point continuation along r_psi.
//!
//! Run with `cargo bench -p vibrosync --bench stability -- --warm-up-time 1
//! --measurement-time 5`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use vibrosync::stability::{
    configuration_stability, configuration_stability_from, StabilityOptions,
};

fn at_r_psi(v: f64) -> vibrosync::Result<vibrosync::Model> {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").expect("built in");
    spec.rotors[0].axial_r_psi = Some(v);
    spec.rotors[1].axial_r_psi = Some(-v);
    spec.validate()
}

fn stability(c: &mut Criterion) {
    let m = at_r_psi(0.6).expect("valid");
    let opts = StabilityOptions::default();
    let on = [true, true];
    let first = configuration_stability(&m, &on, [3.0, 30.0], &opts).expect("runs");
    let orbit = first.orbit.expect("an orbit").state;
    let mut g = c.benchmark_group("stability");
    g.sample_size(10);
    g.bench_function("paper_fig9_both_on_orbit_and_multipliers", |b| {
        b.iter(|| configuration_stability_from(&m, &on, [3.0, 30.0], Some(&orbit), &opts))
    });
    g.bench_function("paper_fig9_both_on_with_settling_run", |b| {
        b.iter(|| configuration_stability(&m, &on, [3.0, 30.0], &opts))
    });
    let values: Vec<f64> = (0..50).map(|k| 0.3 + 0.01 * k as f64).collect();
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("paper_fig9_both_on_continuation_50_points", |b| {
        b.iter(|| {
            vibrosync::stability::continuation(&at_r_psi, &on, [3.0, 30.0], &values, 1e-3, &opts)
        })
    });
    g.finish();
}

criterion_group!(benches, stability);
criterion_main!(benches);
