//! Sweep throughput: points per second for a theory-only sweep and a simulation sweep on the
//! paper's rig (criterion reports the throughput as elements/s = points/s).
//!
//! Run with `cargo bench -p vibrosync --bench sweep`. The grids are small and the sample counts
//! low so that the whole run takes well under a minute.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;
use vibrosync::sweep::{self, Plan, RunOptions, Silent, SweepSpec};

fn plan(compute: &str, duration: f64, n: u32) -> Plan {
    let text = format!(
        r#"
base = "paper-fig9"
compute = "{compute}"
[overrides]
duration = {duration:?}
"rotor[1].initial_angle" = 0.3
schedule = [
    {{ t = 0.0, motor = "motor1", action = "on" }},
    {{ t = 0.0, motor = "motor2", action = "on" }},
]
[[axis]]
path = "r_psi"
from = 0.3
to = 1.9
count = {n}
[[axis]]
path = "eta"
values = [0.7, 1.0]
"#
    );
    let spec = SweepSpec::from_toml(&text).expect("benchmark sweep parses");
    Plan::new(&spec, None).expect("benchmark sweep is valid")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));

    let theory = plan("theory", 25.0, 8);
    g.throughput(Throughput::Elements(theory.len() as u64));
    g.bench_function("theory_16_points", |b| {
        b.iter(|| sweep::run(&theory, &RunOptions::default(), &Silent).expect("runs"))
    });

    let sim = plan("simulation", 10.0, 2);
    g.throughput(Throughput::Elements(sim.len() as u64));
    g.bench_function("simulation_4_points_10s", |b| {
        b.iter(|| sweep::run(&sim, &RunOptions::default(), &Silent).expect("runs"))
    });

    let both = plan("both", 10.0, 2);
    g.throughput(Throughput::Elements(both.len() as u64));
    g.bench_function("both_4_points_10s", |b| {
        b.iter(|| sweep::run(&both, &RunOptions::default(), &Silent).expect("runs"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
