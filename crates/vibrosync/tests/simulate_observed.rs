//! The observer hook of the simulation (progress, cancellation by the Python binding): called
//! once per sample in time order, and the results bit for bit those of `simulate`.

use vibrosync::simulate::{simulate, simulate_observed};

#[test]
fn the_observer_sees_every_sample_and_changes_nothing() {
    let model = vibrosync::scenarios::builtin("paper-fig9")
        .and_then(|s| s.validate())
        .and_then(|m| {
            m.variant("the first 4 s", |s| {
                s.duration = 4.0;
                s.schedule.retain(|e| e.t <= 4.0);
            })
        })
        .expect("model");
    let plain = simulate(&model).expect("runs");
    let mut times = Vec::new();
    let observed = simulate_observed(&model, &mut |t| times.push(t)).expect("runs");
    assert_eq!(times, plain.trajectory.t);
    assert_eq!(times.len(), 4001);
    assert_eq!(observed.trajectory.phi, plain.trajectory.phi);
    assert_eq!(observed.trajectory.q, plain.trajectory.q);
    assert_eq!(observed.final_state, plain.final_state);
    assert_eq!(observed.stats.steps, plain.stats.steps);
}

#[test]
fn unwinding_out_of_the_observer_stops_the_run() {
    let model = vibrosync::scenarios::builtin("paper-fig9")
        .and_then(|s| s.validate())
        .expect("model");
    struct Stop;
    let mut last = 0.0;
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        simulate_observed(&model, &mut |t| {
            last = t;
            if t >= 1.0 {
                std::panic::resume_unwind(Box::new(Stop));
            }
        })
    }));
    assert!(r.is_err_and(|p| p.is::<Stop>()));
    assert!((last - 1.0).abs() < 1e-9, "{last}");
}
