//! The quantities behind the design verdicts ([`vibrosync::design::verdict`]) and the run remarks
//! ([`vibrosync::analysis::run_remarks`]) against what they claim: the free speed balances the
//! motor's torque with the rotor's losses, the breakdown is the top of the torque curve, the
//! excited modes are the ones a rotor's force reaches, and a simulation started on the symmetric
//! manifold says so.

use vibrosync::model::Model;
use vibrosync::spec::SwitchSpec;

fn fig9() -> Model {
    vibrosync::scenarios::builtin("paper-fig9")
        .unwrap()
        .validate()
        .unwrap()
}

#[test]
fn the_free_speed_balances_the_motor_torque_with_the_rotor_losses() {
    let m = fig9();
    let w = vibrosync::design::verdict::free_speed(&m, 0).unwrap();
    let motor = &m.machine().motors()[0].params;
    let rotor = &m.machine().rotors()[0];
    let residual = motor.steady_torque(w) - rotor.shaft_damping * w - rotor.friction(w);
    assert!(residual.abs() < 1e-9, "{residual}");
    // Just below the no-load speed (900 r/min): the paper's rig runs at 896 r/min with the
    // vibration, the free rotor a little faster.
    let rpm = vibrosync::units::rpm(w);
    assert!(rpm > 896.0 && rpm < 900.0, "{rpm}");
}

#[test]
fn the_breakdown_is_the_top_of_the_torque_curve() {
    let m = fig9();
    let (wb, tb) = vibrosync::design::verdict::breakdown(&m, 0).unwrap();
    let motor = &m.machine().motors()[0].params;
    let slope = motor.steady_torque_slope(wb);
    // Zero slope at the top, relative to the torque over the speed range.
    assert!(
        slope.abs() * motor.no_load_speed() < 1e-4 * tb,
        "{slope} at {wb}"
    );
    for f in [0.9, 0.99, 1.01, 1.1] {
        assert!(motor.steady_torque(wb * f) < tb);
    }
}

#[test]
fn rotors_on_the_shaft_axis_do_not_excite_a_pure_rotation_about_it() {
    // paper-fig9 with the rotation about z active and its own spring: the rotors sit on the z
    // axis, so their in-plane forces cannot reach that mode.
    let m = fig9()
        .variant("rz added", |s| {
            s.body.dofs = Some(
                ["x", "y", "psi", "theta", "rz"]
                    .iter()
                    .map(|d| d.to_string())
                    .collect(),
            );
            s.body.stiffness.rz = Some(3e4);
            s.body.inertia.rz = Some(20.0);
        })
        .unwrap();
    let all = m.machine().modes().len();
    let excited = vibrosync::design::verdict::excited_modes(&m);
    assert_eq!(all, 5);
    assert_eq!(excited.len(), 4, "{excited:?}");
    assert!(
        excited.iter().all(|(_, shape)| !shape.starts_with("rz")),
        "{excited:?}"
    );
}

#[test]
fn a_run_started_on_the_symmetric_manifold_says_so_and_an_offset_start_does_not() {
    let on_manifold = fig9()
        .variant("both on at 0, same angles, 6 s", |s| {
            s.duration = 6.0;
            s.schedule = ["motor1", "motor2"]
                .iter()
                .map(|m| SwitchSpec {
                    t: 0.0,
                    motor: m.to_string(),
                    action: "on".into(),
                })
                .collect();
        })
        .unwrap();
    let r = vibrosync::simulate::simulate(&on_manifold).unwrap();
    let s = vibrosync::analysis::analyze_run(&on_manifold, &r, 0.0);
    assert!(
        s.remarks.iter().any(|m| m.contains("invariant manifold")),
        "{:?}",
        s.remarks
    );
    // It stays in phase although that state (circle motion at r_psi = 0.6) is unstable.
    assert!(
        s.windows[0].phase_deg[0].abs() < 1e-6 || (s.windows[0].phase_deg[0] - 360.0).abs() < 1e-6
    );
    let offset = on_manifold
        .variant("rotor 2 one degree ahead", |s| {
            s.rotors[1].initial_angle = Some(1f64.to_radians());
        })
        .unwrap();
    let r = vibrosync::simulate::simulate(&offset).unwrap();
    let s = vibrosync::analysis::analyze_run(&offset, &r, 0.0);
    assert!(
        !s.remarks.iter().any(|m| m.contains("invariant manifold")),
        "{:?}",
        s.remarks
    );
}
