//! The exact stability of the synchronous motion (docs/stability.md): the orbit, the trivial
//! multiplier, agreement with the averaged theory where it is sound, independence of the
//! discretization and of the Poincaré section, and the answer where there is no orbit.

use vibrosync::stability::{
    analyze_stability, configuration_stability, ModeKind, StabilityOptions,
};

fn paper_fig9() -> vibrosync::Model {
    vibrosync::scenarios::builtin("paper-fig9")
        .unwrap()
        .validate()
        .unwrap()
}

#[test]
fn paper_fig9_orbits_are_stable_and_their_slow_modes_match_the_averaged_theory() {
    let a = analyze_stability(&paper_fig9(), &StabilityOptions::default()).unwrap();
    assert_eq!(a.configurations.len(), 2);
    for c in &a.configurations {
        let orbit = c
            .orbit
            .as_ref()
            .unwrap_or_else(|| panic!("{:?}", c.no_orbit));
        assert!(orbit.residual < 1e-9, "{}", orbit.residual);
        assert!(
            c.trivial_error < 1e-6,
            "trivial multiplier {} off 1",
            c.trivial_error
        );
        assert!(c.trivial_angle < 1e-3, "{}", c.trivial_angle);
        let v = c.verdict.as_ref().unwrap();
        assert_eq!(v.class, "stable", "{}", v.text);
        assert!(c.comparison.starts_with("agree"), "{}", c.comparison);
        // Exactly one multiplier along the orbit.
        assert_eq!(
            c.multipliers
                .iter()
                .filter(|m| m.kind == ModeKind::AlongOrbit)
                .count(),
            1
        );
        // The slowest rotor mode against the averaged theory's slowest eigenvalue.
        let slow = c
            .multipliers
            .iter()
            .find(|m| m.kind == ModeKind::Rotors)
            .unwrap();
        let e = slow.averaged.unwrap();
        let rel_re = ((slow.rate - e[0]) / e[0]).abs();
        println!(
            "{:?}: Floquet {:.4} {:+.4}i, averaged {:.4} {:+.4}i ({:.1} % apart)",
            c.motors_on,
            slow.rate,
            slow.frequency,
            e[0],
            e[1],
            100.0 * rel_re
        );
        if c.motors_on == [true, true] {
            // Both on: 180 deg, the phase mode -6.86/s against -7.28/s (the averaging's
            // quasi-static body at omega / omega_n = 3.5).
            assert!((orbit.phases_deg[0] - 180.0).abs() < 1e-3);
            assert!(rel_re < 0.08, "{rel_re}");
        } else {
            // Motor 2 off, its rotor carried by the vibration: an oscillatory phase mode,
            // -1.767 +- 12.42i against -1.776 +- 12.57i; motor 2's fluxes left out.
            assert!(rel_re < 0.02, "{rel_re}");
            assert!(((slow.frequency.abs() - e[1].abs()) / e[1]).abs() < 0.02);
            assert_eq!(orbit.left_out.len(), 4, "{:?}", orbit.left_out);
            assert!(orbit.left_out.iter().all(|s| s.starts_with("motor2.")));
        }
        // The body's free vibration: pairs near its natural frequency (26.4 rad/s, about
        // omega / 3.5), decaying at zeta omega_n.
        let body: Vec<_> = c
            .multipliers
            .iter()
            .filter(|m| m.kind == ModeKind::Body)
            .collect();
        assert_eq!(body.len(), 8, "four DOFs, four complex pairs");
        assert!(body
            .iter()
            .all(|m| (m.frequency.abs() - 26.45).abs() < 0.2 && m.rate < 0.0));
    }
}

#[test]
fn multipliers_do_not_depend_on_the_discretization_or_the_section() {
    let m = paper_fig9();
    let on = [true, true];
    let base = StabilityOptions::default();
    let fine = StabilityOptions {
        min_steps: 2000,
        ..base
    };
    // Another settling time ends the start run at another point of the orbit: another
    // Poincare section phi_1 = const (0.02 s is 0.3 of a period).
    let shifted = StabilityOptions {
        settle: base.settle + 0.02,
        ..base
    };
    let runs: Vec<_> = [base, fine, shifted]
        .iter()
        .map(|o| configuration_stability(&m, &on, [3.0, 30.0], o).unwrap())
        .collect();
    let moduli = |c: &vibrosync::stability::ConfigurationStability| -> Vec<f64> {
        c.multipliers
            .iter()
            .map(|m| m.modulus)
            .filter(|v| *v > 1e-3)
            .collect()
    };
    let m0 = moduli(&runs[0]);
    for r in &runs[1..] {
        let mr = moduli(r);
        assert_eq!(m0.len(), mr.len());
        for (a, b) in m0.iter().zip(&mr) {
            assert!((a - b).abs() < 1e-6, "{m0:?} against {mr:?}");
        }
        let (p0, p1) = (
            runs[0].orbit.as_ref().unwrap().period,
            r.orbit.as_ref().unwrap().period,
        );
        assert!(((p0 - p1) / p0).abs() < 1e-9, "{p0} against {p1}");
    }
}

#[test]
fn rotors_that_slip_have_no_orbit_and_say_so() {
    // Motor 2 fed at 35 Hz beside motor 1 at 45 Hz: the rotors do not synchronize.
    let m = paper_fig9()
        .variant("motor 2 at 35 Hz", |s| s.motors[1].frequency = Some(35.0))
        .unwrap();
    let c = configuration_stability(&m, &[true, true], [3.0, 30.0], &StabilityOptions::default())
        .unwrap();
    assert!(c.orbit.is_none() && c.verdict.is_none());
    let why = c.no_orbit.unwrap();
    assert!(
        why.starts_with("no periodic orbit found from this start: the rotors slip at"),
        "{why}"
    );
}

/// paper-fig9 with the rotors at z = +-r_psi l_psi.
fn at_r_psi(v: f64) -> vibrosync::Result<vibrosync::Model> {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.rotors[0].axial_r_psi = Some(v);
    spec.rotors[1].axial_r_psi = Some(-v);
    spec.validate()
}

#[test]
fn the_continuation_brackets_where_the_anti_phase_state_loses_stability() {
    let values: Vec<f64> = (0..9).map(|k| 0.96 + 0.005 * k as f64).collect();
    let c = vibrosync::stability::continuation(
        &at_r_psi,
        &[true, true],
        [3.0, 30.0],
        &values,
        1e-5,
        &StabilityOptions::default(),
    )
    .unwrap();
    // Every point has its orbit (each the start of the next), at 180 deg.
    assert!(c.points.iter().all(|p| p
        .stability
        .orbit
        .as_ref()
        .is_some_and(|o| (o.phases_deg[0] - 180.0).abs() < 1e-3)));
    let exact = c.changes.iter().find(|ch| ch.which == "exact").unwrap();
    let averaged = c.changes.iter().find(|ch| ch.which == "averaged").unwrap();
    println!("exact {exact:?}\naveraged {averaged:?}");
    assert_eq!(
        (exact.from.as_str(), exact.to.as_str()),
        ("stable", "unstable")
    );
    assert!(exact.bracket[1] - exact.bracket[0] <= 1e-5);
    // Near r_psi = 1 (the paper's switch of the stable phase), the two within 1e-4.
    assert!((exact.bracket[0] - 0.99964).abs() < 1e-4, "{exact:?}");
    assert!(
        (averaged.bracket[0] - exact.bracket[0]).abs() < 1e-4,
        "{averaged:?}"
    );
}

/// With motor 2 switched off, rotor 2 is carried by the vibration only outside a gap of r_psi.
/// The full model's edge of the gap (where its orbit is lost) and the averaged theory's (where
/// |T_D| <= T_C stops holding) coincide near r_psi = 1.0514. Just above it (1.057) the carried
/// state exists and is stable in both, but it is not reached from every start: switched off
/// after both motors ran, rotor 2 runs down (the stopped rotor is a second attractor), while a
/// run started in the averaged theory's state keeps rotor 2 carried at the orbit's phase.
#[test]
fn the_carried_rotors_window_edge_is_the_same_in_both_and_the_state_coexists_with_a_stopped_rotor()
{
    let values = [1.045, 1.057, 1.07];
    let c = vibrosync::stability::continuation(
        &at_r_psi,
        &[true, false],
        [30.0, 40.0],
        &values,
        1e-4,
        &StabilityOptions::default(),
    )
    .unwrap();
    let at = |v: f64| {
        c.points
            .iter()
            .find(|p| (p.value - v).abs() < 1e-12)
            .unwrap()
    };
    assert!(at(1.045).stability.orbit.is_none());
    let inside = &at(1.057).stability;
    assert_eq!(inside.verdict.as_ref().unwrap().class, "stable");
    assert_eq!(inside.averaged_class, "stable");
    assert!(at(1.07).stability.orbit.is_some());
    let exact = c.changes.iter().find(|ch| ch.which == "exact").unwrap();
    let averaged = c.changes.iter().find(|ch| ch.which == "averaged").unwrap();
    println!("exact {exact:?}\naveraged {averaged:?}");
    assert!((averaged.bracket[0] - 1.0514).abs() < 1e-3, "{averaged:?}");
    assert!(
        (exact.bracket[0] - averaged.bracket[0]).abs() < 1e-4,
        "{exact:?} {averaged:?}"
    );
    // The schedule: both motors on, motor 2 off at 30 s, 60 s more: rotor 2 stops.
    let m = at_r_psi(1.057).unwrap();
    let long = m
        .variant("60 s after motor 2 is switched off", |s| s.duration = 90.0)
        .unwrap();
    let r = vibrosync::simulate::simulate(&long).unwrap();
    let w = vibrosync::analysis::analyze_windows(&long, &r.trajectory)
        .pop()
        .unwrap();
    println!(
        "after the switch-off: {:?} r/min, running {:?}",
        w.speed_rpm, w.running
    );
    assert_eq!(w.running, vec![true, false], "{:?}", w.speed_rpm);
    // Started in the orbit's phase and speed (motor 1 alone from t = 0): rotor 2 stays carried
    // for 60 s, locked at the orbit's phase.
    let o = inside.orbit.as_ref().unwrap();
    let carried = m
        .variant(
            "motor 1 alone, started at the carried orbit's phase and speed",
            |s| {
                s.duration = 60.0;
                s.schedule.retain(|e| e.motor == "motor1" && e.t == 0.0);
                s.rotors[0].initial_angle = Some(0.0);
                s.rotors[1].initial_angle = Some(-o.phases_deg[0].to_radians());
                for r in &mut s.rotors {
                    r.initial_speed = Some(o.omega);
                }
            },
        )
        .unwrap();
    let r = vibrosync::simulate::simulate(&carried).unwrap();
    let w = vibrosync::analysis::analyze_windows(&carried, &r.trajectory)
        .pop()
        .unwrap();
    println!(
        "started on the orbit: {:?} r/min, phase {:?} deg (orbit {:.3} deg)",
        w.speed_rpm, w.phase_deg, o.phases_deg[0]
    );
    assert_eq!(w.running, vec![true, true]);
    assert_eq!(w.synchronized, Some(true));
    let d = (w.phase_deg[0] - o.phases_deg[0] + 180.0).rem_euclid(360.0) - 180.0;
    assert!(
        d.abs() < 1.0,
        "phase {} against the orbit's {}",
        w.phase_deg[0],
        o.phases_deg[0]
    );
}

/// With quasi-static motors (no flux states, eq. 18) the full model's rotor modes are the
/// averaged theory's to within 1 %: the 20-30 % gap of the speed modes with dynamic motors is
/// the motors' flux dynamics, which the quasi-static torque leaves out.
#[test]
fn with_quasi_static_motors_the_rotor_modes_are_the_averaged_theorys() {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    for m in &mut spec.motors {
        m.model = Some("quasi-static".into());
    }
    let m = spec.validate().unwrap();
    let c = configuration_stability(&m, &[true, true], [3.0, 30.0], &StabilityOptions::default())
        .unwrap();
    assert!(c.orbit.as_ref().unwrap().left_out.is_empty());
    assert_eq!(c.verdict.as_ref().unwrap().class, "stable");
    assert!(c.multipliers.iter().all(|m| m.kind != ModeKind::Electrical));
    let rotor: Vec<_> = c
        .multipliers
        .iter()
        .filter(|m| m.kind == ModeKind::Rotors)
        .collect();
    assert_eq!(rotor.len(), 3, "2N - 1 rotor modes");
    for mu in rotor {
        let e = mu.averaged.unwrap();
        println!("Floquet {:.4}/s, averaged {:.4}/s", mu.rate, e[0]);
        assert!(
            ((mu.rate - e[0]) / e[0]).abs() < 0.01,
            "{} against {}",
            mu.rate,
            e[0]
        );
    }
}
