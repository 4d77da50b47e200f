//! Vibration as it is measured (`vibrosync::measure`, docs/measured.md) against closed forms and
//! balances: one rotor on a body with one translational DOF (the amplitudes of displacement,
//! velocity, acceleration and support force against the steady harmonic solution), the support
//! forces against the rate of change of the momentum, the motor powers against the energy
//! balance; and the resonance passage (`vibrosync::resonance`) of a slow start-up against the
//! closed-form steady resonance curve.

use std::f64::consts::PI;
use vibrosync::analysis::analyze_windows;
use vibrosync::resonance::{passage, passages, PassageKind};
use vibrosync::simulate::simulate;
use vibrosync::{Model, Spec};

/// One rotor (m = 2 kg, r = 0.05 m) at G of a body with the x DOF only (M = 100 kg in all,
/// stiffness k, damping c), an induction motor (paper-fig9's) on at t = 0 or a DC motor.
fn one_rotor(k: f64, c: f64, motor: &str, inertia: f64, duration: f64, rate: f64) -> Model {
    one_rotor_with(k, c, motor, inertia, 0.003, duration, rate)
}

/// [`one_rotor`] with the shaft damping `shaft`, N m s/rad.
fn one_rotor_with(
    k: f64,
    c: f64,
    motor: &str,
    inertia: f64,
    shaft: f64,
    duration: f64,
    rate: f64,
) -> Model {
    let text = format!(
        "name = \"one-rotor\"\ndescription = \"one rotor on a spring\"\nduration = {duration}\nsample_rate = {rate}\n\n\
         [body]\nmass = 100.0\ndofs = [\"x\"]\n[body.stiffness]\nx = {k}\n[body.damping]\nx = {c}\n\n\
         [[rotor]]\nmass = 2.0\nradius = 0.05\ninertia = {inertia}\nshaft_damping = {shaft}\nmotor = \"m1\"\n\n\
         {motor}\n[[schedule]]\nt = 0.0\nmotor = \"m1\"\naction = \"on\"\n\n\
         [[point]]\nname = \"tip\"\nposition = [0.0, 0.3, 0.0]\n"
    );
    Spec::from_toml(&text)
        .expect("the scenario parses")
        .validate()
        .expect("the scenario is valid")
}

const INDUCTION: &str = "[[motor]]\nname = \"m1\"\nmodel = \"dynamic\"\nrs = 22.89\nrr = 13.34\nls = 0.873\nlr = 0.875\nlm = 0.830\npole_pairs = 3\nvoltage_rms = 198.0\nfrequency = 45.0\n";

/// Closed form of the steady amplitude: X = m r w^2 / sqrt((k - M w^2)^2 + (c w)^2), M the
/// total mass (docs/measured.md §1).
fn closed_form(k: f64, c: f64, w: f64) -> f64 {
    let (m, r, big_m) = (2.0, 0.05, 100.0);
    m * r * w * w / ((k - big_m * w * w).powi(2) + (c * w).powi(2)).sqrt()
}

#[test]
fn measure_matches_the_closed_form_of_one_rotor_on_a_spring() {
    let (k, c) = (2e5, 400.0);
    // A heavy rotor (j0 = 0.3 kg m^2): the vibration's torque on it makes its speed ripple by
    // about 1e-4 (0.4 % with 0.01 kg m^2, which distorts the harmonic motion by 2e-3).
    let model = one_rotor(k, c, INDUCTION, 0.3, 14.0, 1000.0);
    let r = simulate(&model).unwrap();
    let w = analyze_windows(&model, &r.trajectory).pop().unwrap();
    let m = w.measured.as_ref().expect("measured");
    let omega = w.speed_rpm[0] * PI / 30.0;
    let x = closed_form(k, c, omega);
    let g = &m.points[0];
    let tip = &m.points[1];
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    println!(
        "omega {omega:.4} rad/s: X {:.6e} vs {x:.6e}, V {:.6e} vs {:.6e}, A {:.6e} vs {:.6e}, F {:.6e} vs {:.6e}",
        g.displacement_m,
        g.velocity_m_s,
        omega * x,
        g.acceleration_m_s2,
        omega * omega * x,
        m.supports[0].dynamic_amplitude,
        (k * k + (c * omega).powi(2)).sqrt() * x
    );
    assert!(
        rel(g.displacement_m, x) < 2e-4,
        "{} vs {x}",
        g.displacement_m
    );
    assert!(rel(g.velocity_m_s, omega * x) < 2e-4);
    assert!(rel(g.acceleration_m_s2, omega * omega * x) < 2e-4);
    assert!(rel(g.acceleration_g, omega * omega * x / 9.80665) < 2e-4);
    assert!(rel(g.stroke_m, 2.0 * x) < 2e-4);
    // Harmonic: RMS velocity = amplitude / sqrt 2.
    assert!(rel(g.velocity_rms_m_s, omega * x / 2f64.sqrt()) < 1e-3);
    // A straight line along x, at every point of the body (the body only translates).
    assert_eq!(g.motion, vibrosync::motion::MotionClass::StraightLine);
    assert!(g.direction_deg.abs() < 1e-6 && rel(tip.displacement_m, x) < 2e-4);
    let f = (k * k + (c * omega).powi(2)).sqrt() * x;
    assert_eq!(m.supports.len(), 1);
    assert_eq!(m.supports[0].name, "dof x");
    assert!(rel(m.supports[0].dynamic_amplitude, f) < 2e-4);
    assert!(rel(m.support_total.force_amplitude_n, f) < 2e-4);
    // No y DOF: the weight has nowhere to go.
    assert!(m.supports[0].static_force.is_none());
    // The motor: input = output + copper losses in the steady window, a plausible power factor.
    let p = &m.motors[0];
    assert!(p.on && p.input_w > 0.0 && p.output_w > 0.0);
    assert!((p.input_w - p.output_w - p.copper_loss_w).abs() < 1e-3 * p.input_w);
    let eff = p.efficiency.unwrap();
    assert!((eff - p.output_w / p.input_w).abs() < 1e-15 && eff > 0.0 && eff < 1.0);
    let pf = p.power_factor.unwrap();
    assert!(pf > 0.0 && pf < 1.0, "{pf}");
    assert!(p.against_rating.is_none());
    // Mechanical output = the load of the rotor: shaft damping + the vibration's mean load
    // (c x'^2 averaged: the power the support damping takes out), in steady state.
    let load = 0.003 * omega * omega + 0.5 * c * (omega * x).powi(2);
    assert!(rel(p.output_w, load) < 2e-3, "{} vs {load}", p.output_w);
}

/// The momentum of the one-DOF machine: M x' + m d/dt (r cos phi) = M x' - m r phi' sin phi.
#[test]
fn support_forces_balance_the_momentum() {
    let (k, c) = (2e5, 400.0);
    let model = one_rotor(k, c, INDUCTION, 0.3, 14.0, 1000.0);
    let r = simulate(&model).unwrap();
    let tr = &r.trajectory;
    let p: Vec<f64> = (0..tr.len())
        .map(|s| 100.0 * tr.qd[s][0] - 2.0 * 0.05 * tr.omega(s, 0) * tr.phi(s, 0).sin())
        .collect();
    let dt = model.run().sample_interval();
    let w = analyze_windows(&model, tr).pop().unwrap();
    let amp = w.measured.unwrap().support_total.force_amplitude_n;
    let mut worst: f64 = 0.0;
    for s in 10002..tr.len() - 2 {
        // Fourth-order central difference of the momentum.
        let dp = (-p[s + 2] + 8.0 * p[s + 1] - 8.0 * p[s - 1] + p[s - 2]) / (12.0 * dt);
        let f = -(k * tr.q[s][0] + c * tr.qd[s][0]);
        worst = worst.max((dp - f).abs());
    }
    println!("largest |dP/dt - F_support| {worst:.3e} N of amplitude {amp:.3e} N");
    assert!(worst < 1e-4 * amp, "{worst} vs {amp}");
}

#[test]
fn motor_powers_balance_the_energy_of_the_run() {
    let model = vibrosync::scenarios::builtin("paper-fig9")
        .unwrap()
        .validate()
        .unwrap();
    let r = simulate(&model).unwrap();
    let tr = &r.trajectory;
    let dt = model.run().sample_interval();
    let nm = tr.nm;
    let trapezoid = |f: &dyn Fn(usize) -> f64| {
        (1..tr.len())
            .map(|s| 0.5 * dt * (f(s - 1) + f(s)))
            .sum::<f64>()
    };
    let mut input = 0.0;
    let mut copper = 0.0;
    let mut shaft = 0.0;
    for k in 0..nm {
        input += trapezoid(&|s| tr.power_in[s * nm + k]);
        copper += trapezoid(&|s| tr.copper_loss[s * nm + k]);
        shaft += trapezoid(&|s| tr.torque(s, k) * tr.omega(s, k));
    }
    let e = &r.energy;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    println!(
        "input {input:.3} vs {:.3} J, copper {copper:.3} vs {:.3} J, shaft {shaft:.3} vs {:.3} J",
        e.electrical_input_j, e.copper_loss_j, e.motor_shaft_work_j
    );
    assert!(rel(input, e.electrical_input_j) < 1e-3);
    assert!(rel(copper, e.copper_loss_j) < 1e-3);
    assert!(rel(shaft, e.motor_shaft_work_j) < 1e-3);
    for w in analyze_windows(&model, tr) {
        for p in &w.measured.unwrap().motors {
            if p.on {
                assert!(
                    (p.input_w - p.output_w - p.copper_loss_w).abs() < 1e-3 * p.input_w,
                    "{p:?}"
                );
                assert!(p.efficiency.unwrap() > 0.0 && p.efficiency.unwrap() < 1.0);
            } else {
                // Switched off (open stator): no input, no current, no power factor.
                assert!(p.input_w == 0.0 && p.current_rms_a == 0.0 && p.power_factor.is_none());
            }
        }
    }
}

/// A DC motor whose no-load speed is 60 rad/s (V = 60 V, K = 1 N m/A, R = 1 ohm: T = 60 - w at
/// steady current).
const DC: &str = "[[motor]]\nname = \"m1\"\nkind = \"dc\"\narmature_resistance = 1.0\narmature_inductance = 0.01\ntorque_constant = 1.0\nvoltage = 60.0\n";

#[test]
fn slow_start_up_peak_matches_the_steady_resonance_curve() {
    // omega_n = sqrt(1e5 / 100) = 31.6 rad/s (5.03 Hz), xi = c / (2 sqrt(k M)) = 0.1.
    let (k, c) = (1e5, 632.46);
    let slow = one_rotor(k, c, DC, 100.0, 110.0, 200.0);
    let r = simulate(&slow).unwrap();
    let found = passages(&slow, &r.trajectory);
    assert_eq!(found.len(), 1, "one start-up");
    let (p, curves) = &found[0];
    assert_eq!(p.kind, PassageKind::StartUp);
    assert!(p.passes_all && p.modes[0].entered && p.modes[0].passed);
    assert_eq!(curves.t.len(), curves.speed_rpm.len());
    // The closed form's maximum over a fine grid of speeds, and where it lies.
    let (mut best, mut w_best) = (0.0, 0.0);
    for i in 0..200_000 {
        let w = 20.0 + i as f64 * 1e-4;
        let x = closed_form(k, c, w);
        if x > best {
            (best, w_best) = (x, w);
        }
    }
    let peak = &p.modes[0].peaks[0];
    let w_peak = peak.speed_rpm * PI / 30.0;
    println!(
        "slow start-up: peak {:.5e} m at {w_peak:.3} rad/s; closed form {best:.5e} m at {w_best:.3} rad/s; {:.1} s near resonance",
        peak.amplitude_m, p.modes[0].time_in_band_s
    );
    assert!((peak.amplitude_m - best).abs() < 0.03 * best);
    assert!((w_peak - w_best).abs() < 0.02 * w_best);
    // The same machine with a light rotor runs through fast: lower peak, later speed.
    let fast = one_rotor(k, c, DC, 0.05, 10.0, 200.0);
    let rf = simulate(&fast).unwrap();
    let (pf, _) = passage(
        &fast,
        &rf.trajectory,
        PassageKind::StartUp,
        [0.0, 10.0],
        &[0],
    )
    .unwrap();
    let fpk = &pf.modes[0].peaks[0];
    println!(
        "fast start-up: peak {:.5e} m at {:.3} rad/s, {:.3} s near resonance",
        fpk.amplitude_m,
        fpk.speed_rpm * PI / 30.0,
        pf.modes[0].time_in_band_s
    );
    assert!(fpk.amplitude_m < 0.9 * best);
    assert!(fpk.speed_rpm * PI / 30.0 > w_best);
    assert!(pf.modes[0].time_in_band_s < 0.2 * p.modes[0].time_in_band_s);
}

/// A weak DC motor (R = 300 ohm: T = (60 - w) / 300 N m) on the same body: without the body's
/// vibration its rotor would run at 60 / 1.09 = 55 rad/s, well above the mode (31.6 rad/s),
/// but the vibration's load near the resonance, c (w X)^2 / 2 / w, grows above the motor's
/// torque on the way up: the start-up is captured below the resonance (the Sommerfeld effect).
#[test]
fn a_weak_motor_is_captured_below_the_resonance() {
    let weak = DC.replace("armature_resistance = 1.0", "armature_resistance = 300.0");
    let (k, c) = (1e5, 632.46);
    let model = one_rotor_with(k, c, &weak, 0.05, 3e-4, 80.0, 200.0);
    let r = simulate(&model).unwrap();
    let found = passages(&model, &r.trajectory);
    assert_eq!(found.len(), 1);
    let p = &found[0].0;
    println!("{}", p.describe());
    let end = p.speed_rpm[1] * PI / 30.0;
    assert!(end < 31.6 && end > 20.0, "{end}");
    assert!(p.modes[0].in_range && !p.modes[0].passed && !p.passes_all);
    assert!(p.describe().contains("NOT pass"));
}

#[test]
fn trajectory_columns_on_request() {
    use vibrosync::trajectory_table::{ExtraColumns, TrajectoryTable};
    let model = vibrosync::scenarios::builtin("paper-fig9")
        .unwrap()
        .validate()
        .unwrap()
        .variant("the first 2 s", |s| {
            s.duration = 2.0;
            s.schedule.retain(|e| e.t <= 2.0);
        })
        .unwrap();
    let r = simulate(&model).unwrap();
    let plain = TrajectoryTable::from_run(&model, &r);
    // Nothing asked: the default table.
    assert_eq!(
        TrajectoryTable::with_extra(&model, &r.trajectory, &[], 1),
        plain
    );
    let all = ExtraColumns::ALL;
    let t = TrajectoryTable::with_extra(&model, &r.trajectory, &all, 10);
    // G, p5, p6 x 3 axes x (velocity, acceleration) + 2 motors x 3 powers + forces: the
    // per-DOF springs of x, y, psi, theta and the total's 3 force and 3 moment components.
    assert_eq!(t.columns.len(), plain.columns.len() + 18 + 6 + 4 + 6);
    assert_eq!(t.len(), 201);
    assert_eq!(t.column("t_s").unwrap().values[1], 0.01);
    // The velocity column is the rate of the displacement column, the acceleration that of
    // the velocity (central differences at 1 kHz: relative error (w dt)^2 / 6 = 1.5e-3).
    let full = TrajectoryTable::with_extra(&model, &r.trajectory, &all, 1);
    let col = |h: &str| &full.column(h).unwrap().values;
    for (u, v) in [("p5_x_m", "p5_vx_m_s"), ("p5_vx_m_s", "p5_ax_m_s2")] {
        let (u, v) = (col(u), col(v));
        let big = v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for s in 1000..u.len() - 1 {
            let d = (u[s + 1] - u[s - 1]) / 2e-3;
            assert!((d - v[s]).abs() < 3e-3 * big, "{s}: {d} vs {}", v[s]);
        }
    }
}
