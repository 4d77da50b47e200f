//! The built-in machines beyond the paper, each against its known behaviour in the time
//! domain: the linear-motion screen moves on a straight line along its line of symmetry, the
//! planar co-rotating pair switches from anti-phase to in-phase as the exciter spacing grows
//! past sqrt(2) times the body's radius of gyration, and the four-exciter machine cancels its
//! resultant force. (The averaged theory on the same machines: tests/general_theory.rs.)

use vibrosync::analysis::{analyze_windows, WindowSummary};
use vibrosync::scenarios::builtin;
use vibrosync::simulate::simulate;
use vibrosync::units::wrap_pm180;
use vibrosync::Model;

fn last_window(model: &Model) -> WindowSummary {
    let r = simulate(model).unwrap();
    let e = r.energy.relative_closure_error;
    assert!(e < 1e-8, "{}: energy closure {e:e}", model.name());
    analyze_windows(model, &r.trajectory).pop().unwrap()
}

fn model(name: &str) -> Model {
    builtin(name).unwrap().validate().unwrap()
}

#[test]
fn the_linear_screen_moves_on_a_straight_line_along_its_axis_of_symmetry() {
    let m = model("linear-screen");
    let w = last_window(&m);
    assert_eq!(w.synchronized, Some(true));
    // Counter-rotating, phi_1 - phi_2 = 180 deg: beta_2 = pi - beta_1, the x forces cancel.
    assert!(
        wrap_pm180(w.phase_deg[0] - 180.0).abs() < 0.01,
        "{:?}",
        w.phase_deg
    );
    let (x, y) = (w.amplitudes["G.x_m"], w.amplitudes["G.y_m"]);
    // Far above resonance G moves by about 2 m r / M along y.
    let expected = 2.0 * 5.0 * 0.05 / 500.0;
    assert!(
        (y - expected).abs() < 0.15 * expected,
        "y amplitude {y} vs {expected}"
    );
    assert!(
        x < 2e-3 * y,
        "x amplitude {x} against y {y}: not a straight line"
    );
    assert!(w.amplitudes["rz_rad"] * 0.7 < 2e-3 * y, "the body rocks");
}

#[test]
fn the_planar_corotating_pair_switches_phase_past_sqrt2_times_the_radius_of_gyration() {
    let base = model("planar-corotating");
    let l_rz = (base.machine().body().inertia[2] / base.machine().body().mass).sqrt();
    let at = |l: f64| {
        let m = base
            .variant(&format!("exciters at x = +-{l} m"), |s| {
                s.rotors[0].position = Some([-l, 0.0, 0.0]);
                s.rotors[1].position = Some([l, 0.0, 0.0]);
            })
            .unwrap();
        let w = last_window(&m);
        assert_eq!(w.synchronized, Some(true), "l = {l}");
        wrap_pm180(w.phase_deg[0])
    };
    // Well inside and well outside sqrt(2) l_rz = 0.57 m.
    for f in [0.6, 0.8] {
        let p = at(f * 2f64.sqrt() * l_rz);
        assert!((p.abs() - 180.0).abs() < 0.5, "l = {f} sqrt2 l_rz: {p} deg");
    }
    for f in [1.25, 1.6] {
        let p = at(f * 2f64.sqrt() * l_rz);
        assert!(p.abs() < 0.5, "l = {f} sqrt2 l_rz: {p} deg");
    }
    // The built-in itself (l = 0.25 m): anti-phase, the body rocks about z and G stays still.
    let w = last_window(&base);
    assert!((wrap_pm180(w.phase_deg[0]).abs() - 180.0).abs() < 0.01);
    assert!(w.amplitudes["G.x_m"] < 1e-3 * w.amplitudes["end.y_m"]);
}

#[test]
fn the_four_exciter_machine_cancels_its_resultant_force() {
    let m = model("four-exciter");
    let w = last_window(&m);
    assert_eq!(w.synchronized, Some(true));
    assert_eq!(w.phase_deg.len(), 3);
    // phi_1 - phi_2 ~ 0 (each pair in phase), phi_1 - phi_3 ~ 180 (the pairs opposed).
    assert!(wrap_pm180(w.phase_deg[0]).abs() < 1.0, "{:?}", w.phase_deg);
    assert!((wrap_pm180(w.phase_deg[1]).abs() - 180.0).abs() < 1.0);
    assert!((wrap_pm180(w.phase_deg[2]).abs() - 180.0).abs() < 1.0);
    // G nearly still, the body rocking about y.
    let g = w.amplitudes["G.x_m"].max(w.amplitudes["G.y_m"]);
    let corner = w.amplitudes["corner.x_m"];
    assert!(g < 1e-2 * corner, "G {g} m against corner {corner} m");
    assert!(w.amplitudes["theta_rad"] > 10.0 * w.amplitudes["psi_rad"]);
}

#[test]
fn motion_types_come_from_the_response() {
    use vibrosync::motion::MotionClass;
    // Linear screen: G on a straight line at 90 deg (along y).
    let w = last_window(&model("linear-screen"));
    let g = &w.motion["G"];
    assert_eq!(g.class, MotionClass::StraightLine);
    assert!((g.direction_deg - 90.0).abs() < 0.1, "{}", g.direction_deg);
    assert!(w.body_motion.as_ref().unwrap().rocking_about.is_empty());
    // The paper's rig: the cone of Fig. 9 (both motors on: rocking about psi and theta, a
    // circle at the body end) and the circle of Fig. 10 (G translating on a circle).
    let m9 = model("paper-fig9");
    let r = simulate(&m9).unwrap();
    let w9 = &analyze_windows(&m9, &r.trajectory)[1];
    let b9 = w9.body_motion.as_ref().unwrap();
    assert_eq!(b9.rocking_about, ["psi", "theta"], "{}", b9.describe());
    assert_eq!(w9.motion["p5"].class, MotionClass::Circular);
    let m10 = model("paper-fig10");
    let r = simulate(&m10).unwrap();
    let w10 = &analyze_windows(&m10, &r.trajectory)[1];
    let b10 = w10.body_motion.as_ref().unwrap();
    assert!(b10.rocking_about.is_empty(), "{}", b10.describe());
    assert_eq!(b10.centre.class, MotionClass::Circular);
}
