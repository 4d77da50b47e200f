//! The work budget and physical plausibility (docs/limits.md): every run is estimated before
//! it starts and refused beyond its budget; machines the model does not mean are refused by
//! validation; a numerical breakdown names the time, the state and the likely input.

use vibrosync::dynamics::Dynamics;
use vibrosync::scenarios::builtin;
use vibrosync::simulate::{estimate_work, simulate};
use vibrosync::spec::{LimitsSpec, SolverSpec};
use vibrosync::{Error, FieldError, Spec};

fn fig9() -> Spec {
    builtin("paper-fig9").expect("built-in paper-fig9")
}

fn solver(s: &mut Spec) -> &mut SolverSpec {
    s.solver.get_or_insert_with(Default::default)
}

fn limits(s: &mut Spec) -> &mut LimitsSpec {
    s.limits.get_or_insert_with(Default::default)
}

/// The refusal of a run before it starts.
fn refused(spec: &Spec) -> String {
    let model = spec.validate().expect("valid scenario");
    match simulate(&model) {
        Err(Error::Budget(m)) => m,
        Err(other) => panic!("expected a refusal before the start, got {other}"),
        Ok(r) => panic!("ran {} steps", r.stats.steps),
    }
}

/// The violations of a spec that must be refused by validation.
fn invalid(spec: &Spec) -> Vec<FieldError> {
    match spec.validate() {
        Err(Error::Invalid(e)) => e,
        Err(other) => panic!("expected Error::Invalid, got {other}"),
        Ok(_) => panic!("the spec was accepted"),
    }
}

#[test]
fn the_estimate_of_the_built_in_runs_is_a_lower_bound_within_a_factor_of_five_of_their_steps() {
    for name in ["paper-fig9", "four-exciter", "linear-screen"] {
        let model = builtin(name).unwrap().validate().unwrap();
        let w = estimate_work(&Dynamics::new(&model));
        let r = simulate(&model).unwrap();
        let steps = (r.stats.steps + r.stats.rejected_steps) as f64;
        // A lower bound (the stability limit and the largest step; accuracy and rejected
        // steps add to it), not far below.
        assert!(
            w.steps > steps / 5.0 && w.steps < steps * 1.5,
            "{name}: estimated {} steps, took {steps}",
            w.steps
        );
        assert!(w.seconds < 10.0, "{name}: {w:?}");
        assert_eq!(w.samples, r.trajectory.len());
    }
}

#[test]
fn rk4_with_a_step_of_1e_300_is_refused_before_it_starts() {
    let mut s = fig9();
    solver(&mut s).method = Some("rk4".into());
    solver(&mut s).step = Some(1e-300);
    let m = refused(&s);
    assert!(m.contains("solver.step = 1e-300"), "{m}");
    assert!(m.contains("solver.max_steps = 50000000"), "{m}");
}

#[test]
fn a_max_step_of_1e_300_is_refused_before_it_starts() {
    let mut s = fig9();
    solver(&mut s).max_step = Some(1e-300);
    let m = refused(&s);
    assert!(m.contains("set by solver.max_step = 1e-300 s"), "{m}");
}

#[test]
fn a_shaft_damping_of_1e6_is_refused_naming_the_rotor_and_its_time_scale() {
    let mut s = fig9();
    s.rotors[0].shaft_damping = Some(1e6);
    let m = refused(&s);
    assert!(m.contains("rotor[0].shaft_damping / J_0"), "{m}");
    assert!(m.contains("fastest eigenvalue"), "{m}");
    // The power iteration finds the eigenvalue f / J_0 = 1e6 / 0.0184 = 5.4e7 1/s.
    let model = s.validate().unwrap();
    let w = estimate_work(&Dynamics::new(&model));
    assert!(
        w.spectral_radius > 3e7 && w.spectral_radius < 1e8,
        "{}",
        w.spectral_radius
    );
}

#[test]
fn the_time_and_memory_budgets_refuse_and_allow_long_lifts_them() {
    let mut s = fig9();
    s.duration = 2.0;
    s.schedule.retain(|e| e.t <= 2.0);
    limits(&mut s).max_seconds = Some(1e-6);
    let m = refused(&s);
    assert!(m.contains("limits.max_seconds = 0.000001 s"), "{m}");
    assert!(m.contains("--allow-long"), "{m}");
    limits(&mut s).max_seconds = None;
    limits(&mut s).max_memory_mb = Some(0.01);
    let m = refused(&s);
    assert!(m.contains("limits.max_memory_mb = 0.01 MB"), "{m}");
    limits(&mut s).allow_long = Some(true);
    let r = simulate(&s.validate().unwrap()).unwrap();
    assert_eq!(r.trajectory.len(), 2001);
}

#[test]
fn the_step_budget_still_applies_with_allow_long() {
    let mut s = fig9();
    solver(&mut s).max_step = Some(1e-300);
    limits(&mut s).allow_long = Some(true);
    let m = refused(&s);
    assert!(m.contains("more than the step budget"), "{m}");
}

#[test]
fn budget_settings_are_validated() {
    let mut s = fig9();
    limits(&mut s).max_seconds = Some(-1.0);
    limits(&mut s).max_memory_mb = Some(f64::NAN);
    let paths: Vec<String> = invalid(&s).into_iter().map(|e| e.path).collect();
    assert_eq!(paths, ["limits.max_seconds", "limits.max_memory_mb"]);
}

#[test]
fn resistances_and_inductances_outside_any_motors_range_are_refused() {
    let mut s = fig9();
    s.motors[0].rr = Some(1e9);
    s.motors[1].ls = Some(1e-9);
    s.motors[1].lm = Some(1e-10);
    let e = invalid(&s);
    let rr = e
        .iter()
        .find(|e| e.path == "motor[0].rr")
        .expect("rr refused");
    assert!(rr.rule.contains("[1e-4, 1e4] ohm"), "{rr}");
    assert!(e.iter().any(|e| e.path == "motor[1].ls"), "{e:?}");
}

#[test]
fn gravity_beyond_twice_earths_needs_the_opt_in() {
    let mut s = fig9();
    // 25 m/s^2: the paper's motor (8.14 N m locked) still lifts 7.6 x 25 x 0.042 = 7.98 N m.
    s.gravity = Some(25.0);
    let e = invalid(&s);
    assert_eq!(e.len(), 1, "{e:?}");
    assert_eq!(e[0].path, "gravity");
    assert!(e[0].rule.contains("limits.any_gravity"), "{}", e[0]);
    limits(&mut s).any_gravity = Some(true);
    s.validate().expect("accepted with the opt-in");
    s.gravity = Some(1e12);
    // Still refused: no motor lifts its eccentric mass under 1e12 m/s^2.
    let e = invalid(&s);
    assert!(e.iter().all(|e| e.path.starts_with("motor[")), "{e:?}");
}

#[test]
fn a_motor_that_cannot_start_its_rotor_is_refused_with_both_torques() {
    let mut s = fig9();
    // Locked-rotor torque of the paper's motor at 198 V, 45 Hz: 8.14 N m (eq. 18 at slip 1).
    s.rotors[1].friction_torque = Some(10.0);
    let e = invalid(&s);
    assert_eq!(e.len(), 1, "{e:?}");
    assert_eq!(e[0].path, "motor[1]");
    assert!(
        e[0].rule.contains("locked-rotor torque 8.1447 N m")
            && e[0].rule.contains("load at rest 10.0000 N m"),
        "{}",
        e[0]
    );
    // With gravity the load is friction + m g r = 10 + 7.6 x 9.81 x 0.042 = 13.13 N m.
    s.gravity = Some(9.81);
    let e = invalid(&s);
    assert!(e[0].rule.contains("13.1314 N m"), "{}", e[0]);
    s.rotors[1].friction_torque = Some(1.0);
    s.validate().expect("8.14 N m starts 1 + 3.13 N m");
}

#[test]
fn eccentric_radii_out_of_proportion_to_the_body_are_refused() {
    let mut s = fig9();
    s.rotors[0].radius = 1e6;
    let e = invalid(&s);
    assert_eq!(e[0].path, "rotor[0].radius");
    assert!(e[0].rule.contains("<= 1 m"), "{}", e[0]);
    let mut s = fig9();
    s.rotors[0].radius = 0.9;
    s.rotors[0].mass = 40.0;
    s.rotors[0].inertia = 0.05;
    let e = invalid(&s);
    let r = e
        .iter()
        .find(|e| e.path == "rotor[0].radius")
        .expect("{e:?}");
    assert!(r.rule.contains("free amplitude m r / M = 0.157 m"), "{r}");
}

#[test]
fn rotors_without_voltage_are_not_running_never_synchronized() {
    let mut s = fig9();
    for m in &mut s.motors {
        m.voltage_rms = Some(0.0);
    }
    s.duration = 10.0;
    s.schedule.retain(|e| e.t <= 10.0);
    let model = s.validate().unwrap();
    let r = simulate(&model).unwrap();
    let windows = vibrosync::analysis::analyze_windows(&model, &r.trajectory);
    assert!(!windows.is_empty());
    for w in &windows {
        assert_ne!(w.synchronized, Some(true), "{w:?}");
        assert!(w.speed_rpm.iter().all(|&n| n.abs() < 1e-6), "{w:?}");
    }
}

#[test]
fn a_numerical_breakdown_names_the_time_the_state_and_the_likely_input() {
    // rk4 beyond its stability limit: the flux modes (|lambda| ~ 500 1/s) with h = 0.02 s.
    let mut s = fig9();
    solver(&mut s).method = Some("rk4".into());
    solver(&mut s).step = Some(0.02);
    let model = s.validate().unwrap();
    let e = simulate(&model).expect_err("rk4 at 0.02 s is unstable");
    let Error::Integration { t, reason } = &e else {
        panic!("{e}");
    };
    assert!(*t > 0.0 && *t < 3.0, "{e}");
    assert!(reason.contains("non-finite state"), "{e}");
    assert!(
        reason.contains(" = NaN") || reason.contains(" = inf"),
        "{e}"
    );
    assert!(reason.contains("beyond its stability limit 2.8"), "{e}");
    assert!(reason.contains("most likely responsible: motor["), "{e}");
}

/// A machine of `n` rotors in a grid on the plane body, each with the paper's motor, and
/// `events` switching events spread over `duration`.
fn many(n: usize, events: usize, duration: f64) -> Spec {
    let mut t = format!(
        "duration = {duration}\n[body]\nmass = {}\ndofs = [\"x\", \"y\"]\n\
         stiffness = {{ x = 160e3, y = 160e3 }}\ndamping = {{ x = 270.0, y = 270.0 }}\n",
        230.0 + 7.6 * n as f64
    );
    for i in 0..n {
        t += &format!(
            "[[rotor]]\nmass = 7.6\nradius = 0.042\nposition = [{}, {}, 0.0]\n\
             inertia = 0.005\nshaft_damping = 0.003473\nmotor = \"m{i}\"\n",
            (i % 8) as f64 * 0.1,
            (i / 8) as f64 * 0.1
        );
    }
    for i in 0..n {
        t += &format!(
            "[[motor]]\nname = \"m{i}\"\nrs = 22.89\nrr = 13.34\nls = 0.873\nlr = 0.875\n\
             lm = 0.830\npole_pairs = 3\nvoltage_rms = 198.0\nfrequency = 45.0\n"
        );
    }
    for k in 0..events {
        // Every motor on at 0, then each in turn off and on again.
        let (at, on) = if k < n {
            (0.0, true)
        } else {
            (
                duration * (k - n + 1) as f64 / (events - n + 1) as f64,
                k % 2 == 0,
            )
        };
        t += &format!(
            "[[schedule]]\nt = {at}\nmotor = \"m{}\"\naction = \"{}\"\n",
            k % n,
            if on { "on" } else { "off" }
        );
    }
    Spec::from_toml(&t).expect("generated scenario parses")
}

#[test]
fn ten_thousand_events_on_64_rotors_run_within_the_budget_every_event_applied() {
    let model = many(64, 10_000, 0.5).validate().unwrap();
    let w = estimate_work(&Dynamics::new(&model));
    assert!(w.seconds < model.run().limits().max_seconds, "{w:?}");
    let intervals = model.run().event_times().len() + 1;
    assert!(intervals > 9_000, "{intervals}");
    let r = simulate(&model).unwrap();
    // One step at least per interval, and not many more: no work per event beyond its own.
    let steps = r.stats.steps as usize;
    assert!(
        steps >= intervals && steps < 4 * intervals,
        "{steps} steps, {intervals} intervals"
    );
    // The motors' states at the end are those of the schedule's last event of each motor.
    let on = model.run().motors_on_at(0.5);
    let last = r.trajectory.len() - 1;
    for (k, &is_on) in on.iter().enumerate() {
        let torque = r.trajectory.torque(last, k);
        assert_eq!(
            is_on,
            torque != 0.0,
            "motor {k}: on {is_on}, torque {torque}"
        );
    }
}

#[test]
fn the_design_check_of_64_rotors_is_refused_by_its_budget() {
    let model = many(64, 64, 10.0).validate().unwrap();
    let e = vibrosync::check::check_budget(&model).expect_err("refused");
    let m = e.to_string();
    assert!(
        m.contains("the design check simulates 2625 s (64 motors"),
        "{m}"
    );
    assert!(m.contains("--allow-long"), "{m}");
    let two = fig9().validate().unwrap();
    vibrosync::check::check_budget(&two).expect("the paper's rig fits");
}

/// With soft starts on every motor the supply of each sample depends on when its motor was
/// last switched on. That time is advanced through the schedule once for the whole run
/// (`Dynamics::since_tracker`), not searched for per sample or interval (events x samples):
/// it equals the search at every event time, between events and after the last, and the
/// ramped run of 10,000 events goes through.
#[test]
fn the_switch_on_times_of_ramped_supplies_advance_in_one_pass_over_10000_events() {
    // Seven rotors: with an odd count each motor is switched off and on again in turn.
    let mut spec = many(7, 10_000, 0.5);
    for m in &mut spec.motors {
        m.start = Some(vibrosync::spec::StartSpec {
            kind: "soft".into(),
            duration: 0.02,
            initial_frequency: None,
            boost: None,
            initial_voltage: Some(0.5),
        });
    }
    let model = spec.validate().unwrap();
    let dynamics = Dynamics::new(&model);
    assert!(dynamics.ramped());
    let mut tracker = dynamics.since_tracker();
    let mut times: Vec<f64> = model.run().event_times();
    times.extend((0..=1000).map(|k| k as f64 * 5e-4));
    times.sort_by(f64::total_cmp);
    let mut switched_on_later = 0;
    for (i, &t) in times.iter().enumerate() {
        let searched = dynamics.switched_on_since(t);
        assert_eq!(tracker.at(&dynamics, t), &searched[..], "t = {t}");
        if i > 0 && searched.iter().any(|&s| s > times[0]) {
            switched_on_later += 1;
        }
    }
    assert!(switched_on_later > 1000, "{switched_on_later}");
    let r = simulate(&model).unwrap();
    assert!(r.stats.steps as usize >= model.run().event_times().len());
}

/// The schedule's intervals and configurations come from one pass over the schedule
/// (`Run::intervals`, `Run::configurations`), not a scan of it per interval: over 10,000
/// events they equal `motors_on_at` at every interval's start, and the configurations hold
/// every interval once, in order of first appearance, each with its own switches.
#[test]
fn intervals_and_configurations_of_10000_events_match_the_scan_per_interval() {
    let model = many(7, 10_000, 0.5).validate().unwrap();
    let run = model.run();
    let intervals = run.intervals();
    let mut bounds = vec![0.0];
    bounds.extend(run.event_times());
    bounds.push(run.duration());
    assert_eq!(intervals.len(), bounds.len() - 1);
    for ((iv, on), b) in intervals.iter().zip(bounds.windows(2)) {
        assert_eq!(iv, &[b[0], b[1]]);
        assert_eq!(on, &run.motors_on_at(b[0]), "at {}", b[0]);
    }
    let configs = run.configurations();
    let held: usize = configs.iter().map(|(_, ivs)| ivs.len()).sum();
    assert_eq!(held, intervals.len());
    assert!(configs.len() > 7, "{} configurations", configs.len());
    let mut firsts = vec![];
    for (on, ivs) in &configs {
        for iv in ivs {
            assert_eq!(on, &run.motors_on_at(iv[0]));
        }
        firsts.push(ivs[0][0]);
    }
    assert!(
        firsts.windows(2).all(|w| w[0] < w[1]),
        "not in order of first appearance"
    );
    let distinct: std::collections::HashSet<&Vec<bool>> = configs.iter().map(|c| &c.0).collect();
    assert_eq!(distinct.len(), configs.len());
}
