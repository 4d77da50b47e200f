//! The design check's answers for the paper's two experiments, and its behaviour for a machine
//! the averaged theory does not cover.

use vibrosync::check::{lock_time, simulated_check};
use vibrosync::design::design_findings;
use vibrosync::scenarios::builtin;
use vibrosync::theory::Motion;

mod common;
use common::zip_eq;

fn findings(name: &str) -> vibrosync::design::DesignFindings {
    let model = builtin(name).unwrap().validate().unwrap();
    let (sim, _) = simulated_check(&model).unwrap();
    design_findings(&model, sim)
}

#[test]
fn paper_fig9_is_cone_motion_and_survives_a_motor_failure() {
    let f = findings("paper-fig9");
    let t = f.theory.stable.as_ref().expect("theory: stable state");
    assert_eq!(t.motion, Some(Motion::Cone));
    assert_eq!(f.simulated.startup.motion, Some(Motion::Cone));
    assert_eq!(f.simulated.startup.result.synchronized, Some(true));
    // Theory and simulation agree on the state.
    assert!((t.speed_rpm - f.simulated.startup.result.speed_rpm[0]).abs() < 0.05);
    assert!((t.two_alpha_deg - f.simulated.startup.result.phase_deg[0]).abs() < 0.1);
    // Symmetric machine: T_D = 0, infinite margin.
    assert_eq!(f.theory.margin, Some(f64::INFINITY));
    // Locks within a few seconds.
    let lock = f.simulated.time_to_lock_s.expect("locks");
    assert!(lock > 0.0 && lock < 5.0, "lock {lock}");
    // Stable: every eigenvalue of C in the left half plane, Routh–Hurwitz terms positive.
    assert!(f.theory.eigenvalues.iter().all(|e| e[0] < 0.0));
    assert!(f.theory.routh_hurwitz.iter().all(|(_, v)| *v > 0.0));
    // The nearest boundary in r_psi is the W_c = 0 crossing near r_psi = 1.
    let b = &f.theory.boundaries[0];
    let at = b.nearest.expect("boundary in r_psi");
    assert!((0.9..1.1).contains(&at), "boundary at {at}");
    // Either motor failing: vibratory synchronization transmission, in theory and simulation.
    assert_eq!(f.simulated.motor_failure.len(), 2);
    for (e, th) in zip_eq(&f.simulated.motor_failure, &f.theory.failure_states) {
        assert_eq!(e.result.synchronized, Some(true));
        let th = th.as_ref().expect("theory: transmission state");
        assert!((th.two_alpha_deg - e.result.phase_deg[0]).abs() < 0.1);
        let dev = (e.result.phase_deg[0] - 180.0).abs();
        assert!((4.0..12.0).contains(&dev));
    }
    assert!(f.theory.change_text.contains("circle"));
}

#[test]
fn paper_fig10_is_circle_motion() {
    let f = findings("paper-fig10");
    let t = f.theory.stable.as_ref().expect("theory: stable state");
    assert_eq!(t.motion, Some(Motion::Circle));
    assert_eq!(f.simulated.startup.motion, Some(Motion::Circle));
    assert!(f.theory.change_text.contains("cone"));
}

#[test]
fn a_machine_outside_the_papers_theory_gets_the_general_theory() {
    // One rotor: the paper's theory needs two; the general theory gives the speed.
    let mut spec = builtin("paper-fig9").unwrap();
    spec.rotors.truncate(1);
    spec.motors.truncate(1);
    spec.schedule.retain(|e| e.motor == "motor1");
    let model = spec.validate().unwrap();
    let (sim, _) = simulated_check(&model).unwrap();
    let f = design_findings(&model, sim);
    assert!(!f.theory.applies);
    assert_eq!(f.theory.which, "general");
    assert!(f
        .theory
        .synchronize_text
        .contains("the paper's does not apply"));
    assert_eq!(f.simulated.startup.result.synchronized, None);
    let t = f
        .theory
        .stable
        .as_ref()
        .expect("the single rotor's running state");
    assert!(t.phases_deg.is_empty());
    assert!((t.speed_rpm - f.simulated.startup.result.speed_rpm[0]).abs() < 0.05);
}

#[test]
fn the_linear_screen_is_checked_with_the_general_theory() {
    let f = findings("linear-screen");
    assert_eq!(f.theory.which, "general");
    let t = f.theory.stable.as_ref().expect("theory: stable state");
    let w = &f.simulated.startup.result;
    assert_eq!(w.synchronized, Some(true));
    assert!((t.speed_rpm - w.speed_rpm[0]).abs() < 0.05);
    assert!(vibrosync::units::wrap_pm180(t.phases_deg[0] - w.phase_deg[0]).abs() < 0.1);
    assert!(t
        .body_motion
        .as_deref()
        .unwrap()
        .contains("straight-line at 90.0 deg"));
    // Identical motors: T_D = 0, infinite margin; the state text names both sides.
    assert_eq!(f.theory.margin, Some(f64::INFINITY));
    assert!(f
        .theory
        .state_text
        .contains("Simulation: 2alpha = phi_1 - phi_2 = 180.00 deg"));
    // One motor off: the theory's answer for each failure, beside the simulated one.
    assert_eq!(f.theory.failure_states.len(), 2);
    assert!(f
        .assumptions
        .iter()
        .any(|a| a.starts_with("Theory (general) against simulation")));
}

#[test]
fn lock_time_is_when_the_phase_stays_near_its_final_value() {
    let model = builtin("paper-fig10").unwrap().validate().unwrap();
    let r = vibrosync::simulate::simulate(&model).unwrap();
    // The scenario switches motor 2 off at 27 s and on at 30 s: the phase leaves its final
    // value and comes back, so the lock time lies after 30 s.
    let t = lock_time(&r, 5.0).unwrap();
    assert!(t > 30.0 && t < 36.0, "{t}");
}

#[test]
fn the_nearest_change_along_any_parameter_is_found_with_the_general_theory() {
    // paper-fig9 (r_psi = 0.6) along r_psi: the cone state gives way to the circle near 1.
    let model = builtin("paper-fig9").unwrap().validate().unwrap();
    let b = vibrosync::design::nearest_change_along(&model, "r_psi").unwrap();
    assert!((b.design_value - 0.6).abs() < 1e-12);
    let at = b.nearest.expect("a change within +-100 %");
    assert!((at - 1.0).abs() < 0.02, "{at}: {}", b.what);
    assert!(
        b.what.contains("180.00 deg") && b.what.contains("0.00 deg"),
        "{}",
        b.what
    );
    // Along a spring position of the planar machine: a plain path, read from the scenario.
    let planar = builtin("planar-corotating").unwrap().validate().unwrap();
    let s = vibrosync::design::nearest_change_along(&planar, "support[0].position[0]").unwrap();
    assert_eq!(s.design_value, -0.7);
    // A path the scenario does not give, or that does not exist, is an error naming it.
    let e = vibrosync::design::nearest_change_along(&model, "rotor[0].position[0]")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--along") && e.contains("rotor[0].position[0]"),
        "{e}"
    );
}
