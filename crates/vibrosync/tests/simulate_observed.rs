//! The observer hook of the simulation (progress, cancellation by the Python binding): called
//! once per sample in time order, and the results bit for bit those of `simulate`.

use vibrosync::simulate::{simulate, simulate_observed};
use vibrosync::Model;

/// The first `seconds` of a built-in scenario (its schedule cut there).
fn first_seconds(name: &str, seconds: f64) -> Model {
    vibrosync::scenarios::builtin(name)
        .and_then(|s| s.validate())
        .and_then(|m| {
            m.variant(&format!("the first {seconds} s"), |s| {
                s.duration = seconds;
                s.schedule.retain(|e| e.t <= seconds);
            })
        })
        .expect("model")
}

#[test]
fn the_observer_sees_every_sample_and_changes_nothing() {
    let model = first_seconds("paper-fig9", 4.0);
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

/// A run without the accelerations (what a sweep without measured columns asks for) skips
/// their evaluation of the right-hand side per sample and changes nothing else: the same
/// states, speeds, torques and currents bit for bit, the same windows, and no `measured`
/// (which needs the accelerations) instead of a wrong one.
#[test]
fn a_run_without_accelerations_is_the_same_run_without_measured() {
    use vibrosync::analysis::analyze_windows;
    use vibrosync::dynamics::Dynamics;
    use vibrosync::simulate::{simulate_dynamics, simulate_dynamics_without_accelerations};
    let model = first_seconds("paper-fig10", 6.0);
    let dynamics = Dynamics::with_energy(&model, false);
    let full = simulate_dynamics(&dynamics).expect("runs");
    let lean = simulate_dynamics_without_accelerations(&dynamics).expect("runs");
    let (a, b) = (&full.trajectory, &lean.trajectory);
    assert_eq!(a.t, b.t);
    assert_eq!(a.q, b.q);
    assert_eq!(a.qd, b.qd);
    assert_eq!(a.phi, b.phi);
    assert_eq!(a.omega, b.omega);
    assert_eq!(a.torque, b.torque);
    assert_eq!(a.current, b.current);
    assert_eq!(a.qdd.len(), a.t.len());
    assert!(b.qdd.is_empty());
    assert_eq!(full.stats.rhs_evaluations, lean.stats.rhs_evaluations);
    let (wa, wb) = (analyze_windows(&model, a), analyze_windows(&model, b));
    assert_eq!(wa.len(), wb.len());
    for (x, y) in wa.iter().zip(&wb) {
        assert_eq!(x.speed_rpm, y.speed_rpm);
        assert_eq!(x.phase_deg, y.phase_deg);
        assert_eq!(x.synchronized, y.synchronized);
        assert_eq!(x.amplitudes, y.amplitudes);
        assert!(x.measured.is_some() && y.measured.is_none());
    }
}
