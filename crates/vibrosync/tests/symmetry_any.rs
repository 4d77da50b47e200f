//! Closed forms and symmetries beyond the paper's machine: the planar co-rotating pair's switch
//! point against its far-supercritical closed form sqrt(2 J_rz / M), and the simulator's answer
//! unchanged when the whole machine is rotated about z or mirrored.

use vibrosync::analysis::analyze_windows;
use vibrosync::scenarios::builtin;
use vibrosync::simulate::simulate;
use vibrosync::theory::general::{general_configuration, GeneralOptions};
use vibrosync::units::wrap_pm180;
use vibrosync::Model;

/// The planar pair at x = -l and +l on springs `soft` times as stiff as the built-in's.
fn planar(l: f64, soft: f64) -> Model {
    builtin("planar-corotating")
        .unwrap()
        .validate()
        .unwrap()
        .variant(&format!("l = {l} m, springs x {soft}"), |s| {
            s.rotors[0].position = Some([-l, 0.0, 0.0]);
            s.rotors[1].position = Some([l, 0.0, 0.0]);
            for sp in &mut s.supports {
                sp.stiffness = sp.stiffness.map(|k| k * soft);
                sp.damping = sp.damping.map(|d| d.map(|c| c * soft.sqrt()));
            }
        })
        .unwrap()
}

#[test]
fn the_planar_switch_is_at_sqrt2_times_the_radius_of_gyration_far_above_resonance() {
    // Springs 1e-4 as stiff: the speed is ~190 times the highest mode. T_C changes sign where
    // the translations' 2 / M equals the rotation's l^2 / J_rz (docs/theory.md §14).
    let base = planar(0.25, 1e-4);
    let (mass, j) = (base.machine().body().mass, base.machine().body().inertia[2]);
    let closed = (2.0 * j / mass).sqrt();
    let tc = |l: f64| {
        let m = planar(l, 1e-4);
        let c = general_configuration(&m, &[true, true], &GeneralOptions::default());
        c.steady_states[0].pair.as_ref().unwrap().T_C
    };
    let (mut a, mut b) = (0.8 * closed, 1.2 * closed);
    let (ta, tb) = (tc(a), tc(b));
    assert!(ta * tb < 0.0, "T_C keeps its sign: {ta} {tb}");
    for _ in 0..40 {
        let mid = 0.5 * (a + b);
        if tc(mid) * ta > 0.0 {
            a = mid;
        } else {
            b = mid;
        }
    }
    let switch = 0.5 * (a + b);
    assert!(
        (switch - closed).abs() < 1e-3 * closed,
        "switch at {switch} m, closed form {closed} m"
    );
}

/// The machine turned by `gamma` about z (after mirroring x -> -x when `mirror`): rotor and
/// support positions mapped, each rotor's initial angle moved so that its eccentric mass starts
/// at the mapped geometric angle (turned: beta + gamma; mirrored: pi - beta, with the direction
/// reversed). The supports of planar-corotating have k_x != k_y, so they are made isotropic in
/// the plane first.
fn turned(gamma: f64, mirror: bool) -> Model {
    let (s, c) = gamma.sin_cos();
    let rot = |p: [f64; 3]| {
        let x = if mirror { -p[0] } else { p[0] };
        [c * x - s * p[1], s * x + c * p[1], p[2]]
    };
    builtin("planar-corotating")
        .unwrap()
        .validate()
        .unwrap()
        .variant(&format!("turned by {gamma} rad, mirrored {mirror}"), |sp| {
            sp.duration = 12.0;
            for r in &mut sp.rotors {
                r.position = Some(rot(r.position.unwrap()));
                let old = r.direction.unwrap_or(1) as f64;
                let beta = old * r.initial_angle.unwrap_or(0.0);
                let beta = if mirror {
                    std::f64::consts::PI - beta
                } else {
                    beta
                } + gamma;
                let dir = if mirror { -old } else { old };
                r.direction = Some(dir as i32);
                r.initial_angle = Some(dir * beta);
            }
            for su in &mut sp.supports {
                su.position = rot(su.position);
                su.stiffness = [6e4, 6e4, 0.0];
                su.damping = Some([240.0, 240.0, 0.0]);
            }
        })
        .unwrap()
}

#[test]
fn turning_or_mirroring_the_whole_machine_leaves_its_motion_unchanged() {
    let run = |m: &Model| {
        let r = simulate(m).unwrap();
        analyze_windows(m, &r.trajectory).pop().unwrap()
    };
    let base = run(&turned(0.0, false));
    assert_eq!(base.synchronized, Some(true));
    for (gamma, mirror) in [(0.7, false), (-2.1, false), (0.0, true), (0.4, true)] {
        let w = run(&turned(gamma, mirror));
        assert_eq!(w.synchronized, Some(true));
        assert!(
            (w.speed_rpm[0] - base.speed_rpm[0]).abs() < 1e-6,
            "turned {gamma}, mirrored {mirror}: {} vs {} r/min",
            w.speed_rpm[0],
            base.speed_rpm[0]
        );
        // Mirroring reverses both directions: phi_1 - phi_2 keeps its value.
        assert!(
            wrap_pm180(w.phase_deg[0] - base.phase_deg[0]).abs() < 1e-6,
            "turned {gamma}, mirrored {mirror}: {} vs {} deg",
            w.phase_deg[0],
            base.phase_deg[0]
        );
        // The rotation about z does not change the amplitudes of the rotation DOF.
        let rz = |w: &vibrosync::analysis::WindowSummary| w.amplitudes["rz_rad"];
        assert!((rz(&w) - rz(&base)).abs() < 1e-6 * rz(&base));
    }
}
