//! The averaged theory against the time-domain simulation of the full model, for the paper's
//! rig with eta in {1.0, 0.8} and r_psi in {0.3, 0.6, 0.9, 1.1, 1.5}: both motors on, then
//! motor 2 off. Steady speed within 0.05 r/min and 2alpha within 0.1 deg, except where
//! docs/theory.md documents a larger bound (the (m1 - m2) l0 inertial coupling that eq. (9)
//! omits; it vanishes for eta = 1).

use vibrosync::analysis::analyze_windows;
use vibrosync::theory::{self, Options};
use vibrosync::units::wrap_pm180;

/// Motor 1 on at 0 s, motor 2 on at 3 s, motor 2 off at 40 s, end at 70 s.
fn case(eta: f64, r_psi: f64) -> vibrosync::Model {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.rotors[1].mass = eta * spec.rotors[0].mass;
    spec.rotors[0].axial_r_psi = Some(r_psi);
    spec.rotors[1].axial_r_psi = Some(-r_psi);
    spec.schedule[2].t = 40.0;
    spec.duration = 70.0;
    spec.validate().unwrap()
}

/// Phase bound (deg) documented in docs/theory.md for the cases where 0.1 deg does not hold.
fn phase_bound(eta: f64, r_psi: f64) -> f64 {
    if eta != 1.0 && r_psi == 1.1 {
        0.2
    } else {
        0.1
    }
}

#[test]
fn theory_matches_simulation_on_the_papers_rig() {
    let mut table = String::from("eta  r_psi  motors    sim r/min   theory r/min  d r/min   sim 2a deg  theory 2a deg  d deg\n");
    let mut failures = vec![];
    for eta in [1.0, 0.8] {
        for r_psi in [0.3, 0.6, 0.9, 1.1, 1.5] {
            let model = case(eta, r_psi);
            let th = theory::analyze(&model, &Options::default()).unwrap();
            let run = vibrosync::simulate::simulate(&model).unwrap();
            let windows = analyze_windows(&model, &run.trajectory);
            assert_eq!(windows.len(), 3);
            for w in &windows[1..] {
                let cfg = th
                    .configurations
                    .iter()
                    .find(|c| c.intervals.iter().any(|iv| iv[0] == w.interval[0]))
                    .unwrap();
                let label = w.motors_on.join("+");
                let Some(s) = cfg.stable() else {
                    // No synchronized state in theory: the simulation must not lock either.
                    assert_eq!(
                        w.synchronized,
                        Some(false),
                        "eta {eta} r_psi {r_psi} {label}: {}",
                        cfg.verdict
                    );
                    table.push_str(&format!("{eta:<4} {r_psi:<6} {label:<15} not synchronized (theory and simulation)\n"));
                    continue;
                };
                let q = &s.quantities;
                assert_eq!(
                    w.synchronized,
                    Some(true),
                    "eta {eta} r_psi {r_psi} {label}"
                );
                let d_speed = w.speed_rpm[0] - q.speed_rpm;
                let d_speed2 = w.speed_rpm[1] - q.speed_rpm;
                let d_phase = wrap_pm180(w.phase_deg[0] - q.two_alpha_deg);
                table.push_str(&format!(
                    "{eta:<4} {r_psi:<6} {label:<15} {:>10.4} {:>12.4} {:>8.4} {:>11.4} {:>12.4} {:>8.4}\n",
                    w.speed_rpm[0], q.speed_rpm, d_speed, w.phase_deg[0], q.two_alpha_deg, d_phase
                ));
                if d_speed.abs() > 0.05
                    || d_speed2.abs() > 0.05
                    || d_phase.abs() > phase_bound(eta, r_psi)
                {
                    failures.push(format!("eta {eta} r_psi {r_psi} {label}: d speed {d_speed:.4} r/min, d phase {d_phase:.4} deg"));
                }
                if eta == 1.0 {
                    // Without the (m1 - m2) l0 coupling the agreement is far tighter than the
                    // specification: the remaining difference is the averaging error itself.
                    assert!(
                        d_speed.abs() < 1e-3 && d_phase.abs() < 1e-3,
                        "eta 1 r_psi {r_psi} {label}: {d_speed} {d_phase}"
                    );
                }
            }
        }
    }
    println!("{table}");
    assert!(failures.is_empty(), "{}\n{table}", failures.join("\n"));
}

#[test]
fn fig9_and_fig10_scenarios_match_the_theory() {
    // The built-in experiments: both motors on, and the switch-off interval of Fig. 9 (long
    // enough to settle); Fig. 10's 3 s switch-off interval is too short to settle and is not
    // compared.
    for (name, intervals) in [("paper-fig9", vec![1, 2]), ("paper-fig10", vec![1, 3])] {
        let model = vibrosync::scenarios::builtin(name)
            .unwrap()
            .validate()
            .unwrap();
        let th = theory::analyze(&model, &Options::default()).unwrap();
        let run = vibrosync::simulate::simulate(&model).unwrap();
        let windows = analyze_windows(&model, &run.trajectory);
        for k in intervals {
            let w = &windows[k];
            let cfg = th
                .configurations
                .iter()
                .find(|c| c.intervals.iter().any(|iv| iv[0] == w.interval[0]))
                .unwrap();
            let q = &cfg.stable().unwrap().quantities;
            assert!(
                (w.speed_rpm[0] - q.speed_rpm).abs() < 0.05,
                "{name} interval {k}"
            );
            assert!(
                wrap_pm180(w.phase_deg[0] - q.two_alpha_deg).abs() < 0.1,
                "{name} interval {k}"
            );
        }
    }
}

#[test]
fn the_eta_08_gap_is_the_inertial_coupling_that_eq9_omits() {
    // Switch the (m1 - m2) l0 couplings of the body mass matrix off (x-theta and y-psi entries,
    // model-notes §1): the simulation then solves eq. (9) as printed, which is what the
    // averaged theory averages, and the phase gap at eta = 0.8, r_psi = 1.1 must shrink.
    let model = case(0.8, 1.1);
    let th = theory::analyze(&model, &Options::default()).unwrap();
    let both = th
        .configurations
        .iter()
        .find(|c| c.motors_on == [true, true])
        .and_then(|c| c.stable())
        .unwrap()
        .quantities
        .two_alpha_deg;
    let gap = |dynamics: &vibrosync::dynamics::Dynamics| {
        let r = vibrosync::simulate::simulate_dynamics(dynamics).unwrap();
        let w = analyze_windows(&model, &r.trajectory);
        wrap_pm180(w[1].phase_deg[0] - both).abs()
    };
    let full = vibrosync::dynamics::Dynamics::new(&model);
    let mut printed = full.clone();
    let nb = printed.layout.nb;
    let idx = |d: usize| {
        printed
            .layout
            .dof_index
            .iter()
            .position(|&x| x == d)
            .unwrap()
    };
    let (x, y, psi, theta) = (idx(0), idx(1), idx(3), idx(4));
    let mut m = printed.body_mass().to_vec();
    for (a, b) in [(x, theta), (y, psi)] {
        assert!(m[a * nb + b].abs() > 0.1, "coupling term present");
        m[a * nb + b] = 0.0;
        m[b * nb + a] = 0.0;
    }
    printed
        .set_body_mass(m)
        .expect("a symmetric positive definite matrix");
    let (g_full, g_printed) = (gap(&full), gap(&printed));
    println!("phase gap to the theory: full model {g_full:.4} deg, eq. (9) as printed {g_printed:.4} deg");
    assert!(g_full > 0.1, "full model: gap {g_full} deg");
    assert!(
        g_printed < 0.01,
        "eq. (9) as printed: gap {g_printed} deg vs {g_full} deg"
    );
}

/// The paper's rig with a Coulomb friction torque on both rotors, motor 2 off from 27 s.
fn with_friction(name: &str, friction: f64) -> vibrosync::Model {
    let mut spec = vibrosync::scenarios::builtin(name).unwrap();
    for r in &mut spec.rotors {
        r.friction_torque = Some(friction);
    }
    spec.schedule = vec![
        vibrosync::spec::SwitchSpec {
            t: 0.0,
            motor: "motor1".into(),
            action: "on".into(),
        },
        vibrosync::spec::SwitchSpec {
            t: 3.0,
            motor: "motor2".into(),
            action: "on".into(),
        },
        vibrosync::spec::SwitchSpec {
            t: 27.0,
            motor: "motor2".into(),
            action: "off".into(),
        },
    ];
    spec.duration = 60.0;
    spec.validate().unwrap()
}

#[test]
fn friction_of_the_idle_motor_reproduces_both_experiments_in_theory_and_simulation() {
    // 0.5 N m of friction per rotor: at r_psi = 0.6 (Fig. 9) the transmission holds, at
    // r_psi = 1.1 (Fig. 10) condition (22) fails and rotor 2 coasts to rest, as the paper saw.
    for (name, holds) in [("paper-fig9", true), ("paper-fig10", false)] {
        let model = with_friction(name, 0.5);
        let th = theory::analyze(&model, &Options::default()).unwrap();
        let alone = th
            .configurations
            .iter()
            .find(|c| c.motors_on == [true, false])
            .unwrap();
        let r = vibrosync::simulate::simulate(&model).unwrap();
        assert!(
            r.energy.relative_closure_error < 1e-6,
            "{name}: energy closure"
        );
        let w = analyze_windows(&model, &r.trajectory);
        let (both, off) = (&w[1], &w[2]);
        // Both motors on: theory and simulation agree as without friction.
        let s = th
            .configurations
            .iter()
            .find(|c| c.motors_on == [true, true])
            .and_then(|c| c.stable())
            .unwrap();
        assert!(
            (both.speed_rpm[0] - s.quantities.speed_rpm).abs() < 0.05,
            "{name}"
        );
        assert!(
            wrap_pm180(both.phase_deg[0] - s.quantities.two_alpha_deg).abs() < 0.1,
            "{name}"
        );
        if holds {
            let s = alone.stable().expect("transmission state");
            assert_eq!(off.synchronized, Some(true), "{name}");
            assert!(
                (off.speed_rpm[0] - s.quantities.speed_rpm).abs() < 0.05,
                "{name}"
            );
            assert!(
                wrap_pm180(off.phase_deg[0] - s.quantities.two_alpha_deg).abs() < 0.1,
                "{name}"
            );
        } else {
            assert!(alone.stable().is_none(), "{name}: {}", alone.verdict);
            assert_eq!(off.synchronized, Some(false), "{name}");
            assert!(
                off.speed_rpm[1].abs() < 1.0,
                "{name}: rotor 2 at {} r/min",
                off.speed_rpm[1]
            );
        }
    }
}
