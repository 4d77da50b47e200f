//! Kernel costs on the paper's rig: one right-hand-side evaluation, one whole paper-fig9 run at
//! the fast setting of `vibrosync bench` (`bench::FAST_*`), one theory point,
//! and how a run scales with the simulated duration and with the number of rotors.
//!
//! Run with `cargo bench -p vibrosync --bench kernel`. Sample counts and measurement times are
//! kept small so that the whole file takes under about two minutes. Every run group sets the
//! throughput to the run's right-hand-side evaluations, so criterion's elements/s is the
//! evaluation rate (its inverse, the cost per evaluation, includes the integrator's and the
//! recording's overhead); the solver counters of each run case are printed once on stderr.

use criterion::{
    black_box, criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput,
};
use std::time::Duration;
use vibrosync::bench::{run_once, FAST_MAX_STEP, FAST_METHOD, FAST_RTOL};
use vibrosync::dynamics::Dynamics;
use vibrosync::integrator::Stats;
use vibrosync::model::SolverOptions;
use vibrosync::simulate::StateRecord;
use vibrosync::{scenarios, theory, Model, Spec};

fn fig9() -> Spec {
    scenarios::builtin("paper-fig9").expect("paper-fig9 is built in")
}

fn validate(spec: Spec) -> Model {
    spec.validate()
        .unwrap_or_else(|e| panic!("benchmark scenario is invalid: {e}"))
}

/// paper-fig9 with another duration, keeping the schedule's events that fall inside the run
/// (motor 1 on at 0 s, motor 2 on at 3 s, motor 2 off at 30 s when the run is longer).
fn fig9_for(duration: f64) -> Spec {
    let mut spec = fig9();
    spec.duration = duration;
    spec.schedule.retain(|e| e.t < duration);
    spec
}

/// The fast setting of `vibrosync bench`: the model's step budget and rk4 step, dp54, max step
/// 0.05 s, rtol `FAST_RTOL`.
fn fast(model: &Model) -> SolverOptions {
    SolverOptions {
        method: FAST_METHOD,
        rtol: FAST_RTOL,
        max_step: FAST_MAX_STEP,
        ..*model.run().solver()
    }
}

/// One whole run of the physical state at the fast setting.
fn run(dynamics: &Dynamics<'_>, solver: &SolverOptions, record: &mut StateRecord) -> Stats {
    run_once(dynamics, solver, record).expect("benchmark run integrates")
}

fn print_stats(case: &str, model: &Model, dynamics: &Dynamics<'_>, stats: &Stats) {
    eprintln!(
        "{case}: {} s, {} rotors, {} states: {} rhs evaluations, {} steps ({} rejected), \
         {:.1} evaluations per simulated second",
        model.run().duration(),
        model.machine().rotors().len(),
        dynamics.layout.len,
        stats.rhs_evaluations,
        stats.steps,
        stats.rejected_steps,
        stats.rhs_evaluations as f64 / model.run().duration()
    );
}

/// The N-rotor machine of the scaling measurement ([`vibrosync::scaling::rotors_spec`]):
/// paper-fig9's body with N identical rotors of its rotor 1 spread along the axis, each with
/// its own dynamic motor, all on at t = 0, 10 s.
fn rotors_spec(n: usize) -> Spec {
    vibrosync::scaling::rotors_spec(n, 10.0).expect("the built-in paper-fig9")
}

fn rhs(c: &mut Criterion) {
    // A mid-run state: paper-fig9's schedule up to 8 s (motor 2 on since 3 s), the last sample.
    let warm = validate(fig9_for(8.0));
    let d = Dynamics::with_energy(&warm, false);
    let mut rec = StateRecord::default();
    run(&d, &fast(&warm), &mut rec);
    let last = rec.t.len() - 1;
    let state = rec.y[last * rec.dim..].to_vec();
    let l = &d.layout;
    let rpm = |i: usize| state[l.omega(i)] * 60.0 / (2.0 * std::f64::consts::PI);
    eprintln!(
        "rhs state: t = {} s, rotor speeds {:.1} and {:.1} r/min, motor 1 fluxes {:?} Wb",
        rec.t[last],
        rpm(0),
        rpm(1),
        &state[l.motor_states[0].clone()]
    );

    let model = validate(fig9());
    let on = [true, true];
    let mut g = c.benchmark_group("rhs");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for (name, d) in [
        ("physical", Dynamics::with_energy(&model, false)),
        ("with_energy", Dynamics::new(&model)),
    ] {
        // The physical state comes first in both layouts; the accumulators (zero) follow.
        let mut y = state.clone();
        y.resize(d.layout.len, 0.0);
        let mut dy = vec![0.0; d.layout.len];
        let mut ws = d.workspace();
        g.bench_function(name, |b| {
            b.iter(|| {
                d.rhs(black_box(&on), black_box(&y), &mut dy, &mut ws);
                black_box(&dy);
            })
        });
    }
    g.finish();
}

fn fig9_run(c: &mut Criterion) {
    let dynamic = validate(fig9());
    let quasi = dynamic
        .variant("quasi-static motors", |s| {
            for m in &mut s.motors {
                m.model = Some("quasi-static".into());
            }
        })
        .unwrap();
    let mut g = c.benchmark_group("fig9_run");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4));
    for (name, model) in [("dynamic", &dynamic), ("quasi_static", &quasi)] {
        let d = Dynamics::with_energy(model, false);
        let solver = fast(model);
        let mut rec = StateRecord::default();
        let stats = run(&d, &solver, &mut rec);
        print_stats(&format!("fig9_run/{name}"), model, &d, &stats);
        g.throughput(Throughput::Elements(stats.rhs_evaluations));
        g.bench_function(name, |b| b.iter(|| run(&d, &solver, &mut rec)));
    }
    g.finish();
}

fn theory_point(c: &mut Criterion) {
    let model = validate(fig9());
    let opts = theory::Options::default();
    let mut g = c.benchmark_group("theory_point");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("paper-fig9", |b| {
        b.iter(|| theory::analyze(black_box(&model), &opts).expect("theory applies"))
    });
    g.finish();
}

fn scaling_duration(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling_duration");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for duration in [10.0, 20.0, 40.0, 80.0] {
        let model = validate(fig9_for(duration));
        let d = Dynamics::with_energy(&model, false);
        let solver = fast(&model);
        let mut rec = StateRecord::default();
        let stats = run(&d, &solver, &mut rec);
        print_stats(&format!("scaling_duration/{duration}"), &model, &d, &stats);
        g.throughput(Throughput::Elements(stats.rhs_evaluations));
        g.bench_with_input(BenchmarkId::from_parameter(duration), &d, |b, d| {
            b.iter(|| run(d, &solver, &mut rec))
        });
    }
    g.finish();
}

fn scaling_rotors(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling_rotors");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for n in [2usize, 4, 8] {
        let model = validate(rotors_spec(n));
        let d = Dynamics::with_energy(&model, false);
        let solver = fast(&model);
        let mut rec = StateRecord::default();
        let stats = run(&d, &solver, &mut rec);
        print_stats(&format!("scaling_rotors/{n}"), &model, &d, &stats);
        g.throughput(Throughput::Elements(stats.rhs_evaluations));
        g.bench_with_input(BenchmarkId::from_parameter(n), &d, |b, d| {
            b.iter(|| run(d, &solver, &mut rec))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    rhs,
    fig9_run,
    theory_point,
    scaling_duration,
    scaling_rotors
);
criterion_main!(benches);
