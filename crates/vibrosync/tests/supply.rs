//! Supply schedules (`[motor.start]`, `reversed`; docs/motors.md §4): a V/f start runs the
//! rotor up along the supply's frequency with a far lower current peak than a direct-on-line
//! start, a soft start lowers it too, the energy balance still closes, a reversed motor turns
//! its rotor the other way (the mirror image of the forward machine), and a motor whose ramp is
//! over is evaluated bit for bit as one without a ramp.

use vibrosync::dynamics::Dynamics;
use vibrosync::simulate::{simulate, SimulationResult};
use vibrosync::spec::StartSpec;
use vibrosync::{Error, Spec};

/// paper-fig9's rig with motor 1 alone, on from t = 0, for `duration` s.
fn one_motor(duration: f64) -> Spec {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.duration = duration;
    spec.schedule.retain(|e| e.motor == "motor1");
    spec
}

fn vf(duration: f64, f0: f64, boost: f64) -> StartSpec {
    StartSpec {
        kind: "v/f".into(),
        duration,
        initial_frequency: Some(f0),
        boost: Some(boost),
        initial_voltage: None,
    }
}

fn run(spec: &Spec) -> SimulationResult {
    simulate(&spec.validate().unwrap()).unwrap()
}

fn rpm(w: f64) -> f64 {
    w * 30.0 / std::f64::consts::PI
}

fn peak_current(r: &SimulationResult, until: f64) -> f64 {
    let t = &r.trajectory;
    (0..t.len())
        .filter(|&s| t.t[s] <= until)
        .map(|s| t.current(s, 0))
        .fold(0.0, f64::max)
}

#[test]
fn a_vf_start_follows_the_supply_frequency_with_a_lower_current_peak() {
    let dol = run(&one_motor(12.0));
    let mut spec = one_motor(12.0);
    spec.motors[0].start = Some(vf(4.0, 0.0, 0.05));
    let ramp = run(&spec);
    let t = &ramp.trajectory;
    // The speed follows the synchronous speed of the instantaneous frequency, 45 Hz t / 4 s
    // over 3 pole pairs, a little below it (the slip of the light load).
    for time in [1.0, 2.0, 3.0] {
        let s = (time * 1000.0) as usize;
        assert_eq!(t.t[s], time);
        let sync = 60.0 * 45.0 * time / 4.0 / 3.0;
        let n = rpm(t.omega(s, 0));
        assert!(
            n < sync && n > sync - 40.0,
            "t = {time} s: {n} r/min against the supply's {sync}"
        );
    }
    // 8 s after the ramp: the direct-on-line start's steady speed.
    let end = t.len() - 1;
    let (a, b) = (rpm(t.omega(end, 0)), rpm(dol.trajectory.omega(end, 0)));
    assert!((a - b).abs() < 0.5, "{a} vs {b} r/min");
    // The current peak: the direct-on-line start draws the locked-rotor current (about 4.5 A),
    // the V/f start at most about twice the no-load current.
    let (pr, pd) = (peak_current(&ramp, 5.0), peak_current(&dol, 5.0));
    assert!(pr < 0.5 * pd, "peak {pr} A with V/f, {pd} A direct on line");
    assert!(
        ramp.energy.relative_closure_error < 1e-7,
        "{:?}",
        ramp.energy
    );
}

#[test]
fn a_soft_start_lowers_the_current_peak_and_reaches_the_same_speed() {
    let dol = run(&one_motor(8.0));
    let mut spec = one_motor(8.0);
    spec.motors[0].start = Some(StartSpec {
        kind: "soft".into(),
        duration: 3.0,
        initial_frequency: None,
        boost: None,
        initial_voltage: Some(0.5),
    });
    let soft = run(&spec);
    let (ps, pd) = (peak_current(&soft, 7.0), peak_current(&dol, 7.0));
    assert!(ps < 0.7 * pd, "peak {ps} A soft, {pd} A direct on line");
    let end = soft.trajectory.len() - 1;
    let (a, b) = (
        rpm(soft.trajectory.omega(end, 0)),
        rpm(dol.trajectory.omega(end, 0)),
    );
    assert!((a - b).abs() < 0.05, "{a} vs {b} r/min");
    assert!(soft.energy.relative_closure_error < 1e-7);
}

#[test]
fn a_soft_start_from_full_voltage_is_the_direct_on_line_start() {
    let dol = run(&one_motor(2.0));
    let mut spec = one_motor(2.0);
    spec.motors[0].start = Some(StartSpec {
        kind: "soft".into(),
        duration: 1.0,
        initial_frequency: None,
        boost: None,
        initial_voltage: Some(1.0),
    });
    let same = run(&spec);
    for s in 0..dol.trajectory.len() {
        let (a, b) = (same.trajectory.omega(s, 0), dol.trajectory.omega(s, 0));
        assert!(
            (a - b).abs() < 1e-7 * b.abs().max(1.0),
            "sample {s}: {a} vs {b}"
        );
    }
}

#[test]
fn after_its_ramp_a_motor_is_evaluated_bit_for_bit_as_one_without_a_ramp() {
    let plain = one_motor(5.0).validate().unwrap();
    let mut spec = one_motor(5.0);
    spec.motors[0].start = Some(vf(2.0, 5.0, 0.1));
    spec.motors[1].start = Some(vf(2.0, 5.0, 0.1));
    let ramped = spec.validate().unwrap();
    let (d0, d1) = (Dynamics::new(&plain), Dynamics::new(&ramped));
    assert!(!d0.ramped() && d1.ramped());
    let (mut w0, mut w1) = (d0.workspace(), d1.workspace());
    let n = d0.layout.len;
    let on = [true, false];
    for k in 0..50 {
        let y: Vec<f64> = (0..n)
            .map(|i| ((k * 31 + i * 7) as f64 * 0.37).sin())
            .collect();
        // 2 s after a switch-on at 0: the ramp is over.
        d1.set_supply(2.0 + k as f64, &[0.0, 0.0], &mut w1);
        let (mut f0, mut f1) = (vec![0.0; n], vec![0.0; n]);
        d0.rhs(&on, &y, &mut f0, &mut w0);
        d1.rhs(&on, &y, &mut f1, &mut w1);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&f0), bits(&f1), "state {k}");
    }
    // During the ramp the supply differs, and with it the flux derivatives.
    d1.set_supply(1.0, &[0.0, 0.0], &mut w1);
    let y = vec![0.1; n];
    let (mut f0, mut f1) = (vec![0.0; n], vec![0.0; n]);
    d0.rhs(&on, &y, &mut f0, &mut w0);
    d1.rhs(&on, &y, &mut f1, &mut w1);
    let fl = d0.layout.motor_states[0].clone();
    assert_ne!(f0[fl.clone()], f1[fl]);
}

#[test]
fn a_reversed_motor_turns_its_rotor_the_other_way_as_the_mirror_image() {
    let forward = run(&one_motor(3.0));
    let mut spec = one_motor(3.0);
    spec.motors[0].reversed = Some(true);
    let model = spec.validate().unwrap();
    assert_eq!(model.machine().rotors()[0].direction, -1.0);
    let reversed = simulate(&model).unwrap();
    // The same machine as the rotor's direction negated, bit for bit.
    let mut mirror = one_motor(3.0);
    mirror.rotors[0].direction = Some(-1);
    let negated = run(&mirror);
    assert_eq!(reversed.trajectory.omega, negated.trajectory.omega);
    assert_eq!(reversed.trajectory.q, negated.trajectory.q);
    // Against the forward machine: the same speed (phi is positive in the driving sense), the
    // geometric angle beta = -phi, and the body's motion mirrored in the x-z plane (x and
    // theta the same, y and psi negated).
    let (f, r) = (&forward.trajectory, &reversed.trajectory);
    let scale = f.q.iter().map(|q| q[1].abs()).fold(0.0, f64::max);
    assert!(scale > 1e-5, "the body moves: {scale} m");
    for s in 0..f.len() {
        let (a, b) = (f.omega(s, 0), r.omega(s, 0));
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1.0),
            "sample {s}: {a} vs {b}"
        );
        for (dof, sign) in [(0, 1.0), (1, -1.0), (3, -1.0), (4, 1.0)] {
            let (a, b) = (f.q[s][dof], sign * r.q[s][dof]);
            assert!(
                (a - b).abs() <= 1e-7 * scale,
                "sample {s} dof {dof}: {a} vs {b}"
            );
        }
    }
    let summary = model
        .resolved()
        .iter()
        .find(|p| p.name == "rotor[0].direction")
        .unwrap();
    assert!(summary.note.contains("reversed"), "{}", summary.note);
}

#[test]
fn start_rules_name_field_value_and_rule() {
    let lines = |spec: &Spec| match spec.validate() {
        Err(Error::Invalid(e)) => e.iter().map(|e| e.to_string()).collect::<Vec<_>>(),
        other => panic!("expected errors, got {other:?}"),
    };
    let mut spec = one_motor(1.0);
    spec.motors[0].start = Some(vf(0.0, 50.0, 1.5));
    let l = lines(&spec);
    for e in [
        "motor[0].start.duration: must be > 0 (leave [motor.start] out for a direct-on-line start), got 0",
        "motor[0].start.initial_frequency: must lie within [0, frequency = 45 Hz), got 50",
        "motor[0].start.boost: must lie within [0, 1] (a fraction of the rated voltage), got 1.5",
    ] {
        assert!(l.iter().any(|x| x == e), "{e} not among {l:#?}");
    }
    let mut spec = one_motor(1.0);
    spec.motors[0].start = Some(StartSpec {
        kind: "star-delta".into(),
        ..vf(1.0, 0.0, 0.0)
    });
    assert!(lines(&spec)
        .iter()
        .any(|x| x == "motor[0].start.type: must be \"v/f\" or \"soft\", got \"star-delta\""));
}
