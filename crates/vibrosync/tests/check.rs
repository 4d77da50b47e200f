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
    assert_eq!(t.motion, Motion::Cone);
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
    assert_eq!(t.motion, Motion::Circle);
    assert_eq!(f.simulated.startup.motion, Some(Motion::Circle));
    assert!(f.theory.change_text.contains("cone"));
}

#[test]
fn a_machine_outside_the_theory_gets_time_domain_answers_only() {
    // One rotor: the averaged theory of the paper needs two.
    let mut spec = builtin("paper-fig9").unwrap();
    spec.rotors.truncate(1);
    spec.motors.truncate(1);
    spec.schedule.retain(|e| e.motor == "motor1");
    let model = spec.validate().unwrap();
    let (sim, _) = simulated_check(&model).unwrap();
    let f = design_findings(&model, sim);
    assert!(!f.theory.applies);
    assert!(f.theory.synchronize_text.contains("does not apply"));
    assert_eq!(f.simulated.startup.result.synchronized, None);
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
