//! The general averaged theory (docs/theory.md §14) against the paper's theory, the
//! simulator, textbook results and its own symmetries.

mod common;
use common::Lcg;
use vibrosync::motion::MotionClass;
use vibrosync::theory::general::{analyze_general, residuals, GeneralOptions};
use vibrosync::theory::{self, Options};
use vibrosync::units::wrap_pm180;

/// The paper's rig with m_2 = eta m_1 and the rotors at z = +-r_psi l_psi.
fn paper(eta: f64, r_psi: f64) -> vibrosync::Model {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.rotors[1].mass = eta * spec.rotors[0].mass;
    spec.rotors[0].axial_r_psi = Some(r_psi);
    spec.rotors[1].axial_r_psi = Some(-r_psi);
    spec.validate().unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn the_general_theory_reproduces_the_papers_for_its_geometry() {
    let mut worst = 0.0f64;
    let mut motions = vec![];
    for r_psi in [0.3, 0.6, 0.9, 1.1, 1.5] {
        let model = paper(1.0, r_psi);
        let th = theory::analyze(&model, &Options::default()).unwrap();
        let ge = analyze_general(&model, &GeneralOptions::default()).unwrap();
        for pc in &th.configurations {
            let gc = ge
                .configurations
                .iter()
                .find(|c| c.motors_on == pc.motors_on.to_vec())
                .unwrap();
            assert_eq!(
                gc.steady_states.len(),
                pc.steady_states.len(),
                "r_psi {r_psi} {:?}: {} vs {} states",
                pc.motors_on,
                gc.steady_states.len(),
                pc.steady_states.len()
            );
            for (ps, gs) in pc.steady_states.iter().zip(&gc.steady_states) {
                let q = &ps.quantities;
                let pair = gs.pair.as_ref().unwrap();
                let d_phase = wrap_pm180(gs.phases_deg[0] - q.two_alpha_deg).abs() / 180.0;
                let errs = [
                    rel(gs.omega, q.omega_m0),
                    d_phase,
                    rel(pair.T_C, q.T_C),
                    rel(pair.T_D, q.T_D),
                    rel(pair.T_L, q.T_L),
                    rel(pair.zeta, q.zeta),
                ];
                assert!(pair.T_C_shift_deg.abs() < 1e-9);
                // Eigenvalues: the same set (both sorted by decreasing real part, then imaginary).
                let scale = q
                    .eigenvalues
                    .iter()
                    .fold(0.0f64, |a, z| a.max(z[0].hypot(z[1])));
                let mut pe = q.eigenvalues.clone();
                pe.sort_by(|a, b| b[0].total_cmp(&a[0]).then(b[1].total_cmp(&a[1])));
                assert_eq!(gs.eigenvalues.len(), 3);
                let mut e_err = 0.0f64;
                for (a, b) in pe.iter().zip(&gs.eigenvalues) {
                    e_err = e_err.max((a[0] - b[0]).hypot(a[1] - b[1]) / scale);
                }
                println!(
                    "r_psi {r_psi} {:?}: {:.6} r/min {:.6} deg, errors {:.1e}, eig {e_err:.1e}; eig paper {:?} general {:?}",
                    pc.motors_on, q.speed_rpm, q.two_alpha_deg, errs.iter().fold(0.0f64, |a, e| a.max(*e)), pe, gs.eigenvalues
                );
                for e in errs.iter().chain([&e_err]) {
                    worst = worst.max(*e);
                }
                assert!(errs.iter().all(|e| *e < 1e-9), "r_psi {r_psi}: {errs:?}");
                assert!(
                    e_err < 1e-9,
                    "r_psi {r_psi}: eigenvalues {pe:?} vs {:?}",
                    gs.eigenvalues
                );
                assert_eq!(gs.stable, q.stable);
            }
            if pc.motors_on == [true, true] {
                let s = gc.stable().unwrap();
                motions.push((r_psi, s.phases_deg_pm180[0]));
            }
        }
    }
    println!("largest relative difference to the paper's theory: {worst:.2e}");
    // Both sides of r_psi = 1 are covered: cone (180 deg) below, circle (0 deg) above.
    assert!(motions
        .iter()
        .any(|&(r, a)| r < 1.0 && (a.abs() - 180.0).abs() < 1.0));
    assert!(motions.iter().any(|&(r, a)| r > 1.0 && a.abs() < 1.0));
}

#[test]
fn with_unequal_rotors_the_general_theory_closes_the_gap_to_the_simulator() {
    // eta = 0.8, r_psi = 1.1: the (m1 - m2) l0 coupling of M_b that eq. (9) omits shifts the
    // simulated phase by ~0.13 deg from the paper's theory (theory_simulation.rs); the general
    // theory has M_b in its receptance.
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.rotors[1].mass = 0.8 * spec.rotors[0].mass;
    spec.rotors[0].axial_r_psi = Some(1.1);
    spec.rotors[1].axial_r_psi = Some(-1.1);
    spec.schedule[2].t = 40.0;
    spec.duration = 70.0;
    let model = spec.validate().unwrap();
    let paper = theory::analyze(&model, &Options::default()).unwrap();
    let paper = paper
        .configurations
        .iter()
        .find(|c| c.motors_on == [true, true])
        .and_then(|c| c.stable())
        .unwrap()
        .quantities
        .two_alpha_deg;
    let ge = analyze_general(&model, &GeneralOptions::default()).unwrap();
    let general = ge
        .configurations
        .iter()
        .find(|c| c.motors_on == [true, true])
        .and_then(|c| c.stable())
        .unwrap()
        .phases_deg[0];
    let run = vibrosync::simulate::simulate(&model).unwrap();
    let w = vibrosync::analysis::analyze_windows(&model, &run.trajectory);
    let sim = w[1].phase_deg[0];
    let (gap_paper, gap_general) = (
        wrap_pm180(sim - paper).abs(),
        wrap_pm180(sim - general).abs(),
    );
    println!(
        "phi_1 - phi_2: simulator {sim:.5} deg, paper's theory {paper:.5} deg (gap {gap_paper:.5}), general theory {general:.5} deg (gap {gap_general:.5})"
    );
    assert!(gap_paper > 0.1, "paper's gap {gap_paper}");
    assert!(
        gap_general < 0.25 * gap_paper && gap_general < 0.02,
        "general gap {gap_general} vs paper's {gap_paper}"
    );
}

/// The paper's induction motor as a TOML table named `name`.
fn motor_toml(name: &str) -> String {
    format!(
        "[[motor]]\nname = \"{name}\"\nmodel = \"dynamic\"\nrs = 22.89\nrr = 13.34\nls = 0.873\nlr = 0.875\nlm = 0.830\npole_pairs = 3\nvoltage_rms = 198.0\nfrequency = 45.0\n\n[[schedule]]\nt = 0.0\nmotor = \"{name}\"\naction = \"on\"\n\n"
    )
}

fn model_of(toml: &str) -> vibrosync::Model {
    vibrosync::Spec::from_toml(toml)
        .unwrap()
        .validate()
        .unwrap()
}

#[test]
fn a_single_rotor_on_a_free_body_moves_it_by_m_r_over_m() {
    let (m, r, big_m) = (2.0, 0.05, 100.0);
    let toml = format!(
        "name = \"free\"\ndescription = \"one rotor at G of a free body\"\nduration = 5.0\n\n[body]\nmass = {big_m}\ndofs = [\"x\", \"y\"]\n[body.stiffness]\nx = 0.0\ny = 0.0\n\n[[rotor]]\nmass = {m}\nradius = {r}\ninertia = 0.005\nshaft_damping = 0.003\nmotor = \"m1\"\n\n{}[[point]]\nname = \"G\"\nposition = [0.0, 0.0, 0.0]\n",
        motor_toml("m1")
    );
    let model = model_of(&toml);
    let ge = analyze_general(&model, &GeneralOptions::default()).unwrap();
    let c = &ge.configurations[0];
    assert_eq!(c.steady_states.len(), 1, "{}", c.verdict);
    let s = c.stable().expect("stable running");
    // K = 0, C = 0: |Q| = omega^2 m r / (omega^2 M) exactly; no vibration load.
    for d in &s.response {
        assert!(
            rel(d.magnitude, m * r / big_m) < 1e-12,
            "{}: {}",
            d.dof,
            d.magnitude
        );
    }
    assert!(s.rotors[0].vibration_load.abs() < 1e-12);
    let g = s.points.iter().find(|p| p.name == "G").unwrap();
    assert_eq!(g.path.class, MotionClass::Circular);
    assert!(
        rel(g.path.semi_axes_m[0], m * r / big_m) < 1e-12
            && rel(g.path.semi_axes_m[1], m * r / big_m) < 1e-12
    );
    // The speed balances the motor against the shaft damping alone.
    let te = s.rotors[0].motor_torque;
    assert!(rel(te, 0.003 * s.omega) < 1e-9, "{te}");
}

/// A planar body (x, y, rz) on four corner supports rotated by `angle` about z, with rotors at
/// `rotors` = (x, y, direction, mass) rotated by the same angle.
fn planar(angle: f64, rotors: &[(f64, f64, i32, f64)]) -> vibrosync::Model {
    let (c, s) = (angle.cos(), angle.sin());
    let rot = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
    let mut t = String::from(
        "name = \"planar\"\ndescription = \"planar body on corner springs\"\nduration = 5.0\n\n[body]\nmass = 300.0\ndofs = [\"x\", \"y\", \"rz\"]\n[body.inertia]\nrz = 40.0\n\n",
    );
    for (k, (x, y)) in [(0.5, 0.3), (-0.5, 0.3), (-0.5, -0.3), (0.5, -0.3)]
        .into_iter()
        .enumerate()
    {
        let (a, b) = rot(x, y);
        t.push_str(&format!(
            "[[support]]\nname = \"s{k}\"\nposition = [{a:e}, {b:e}, 0.0]\nstiffness = [40e3, 40e3, 0.0]\ndamping = [150.0, 150.0, 0.0]\n\n"
        ));
    }
    for (i, &(x, y, dir, m)) in rotors.iter().enumerate() {
        let (a, b) = rot(x, y);
        t.push_str(&format!(
            "[[rotor]]\nmass = {m}\nradius = 0.042\nposition = [{a:e}, {b:e}, 0.0]\ndirection = {dir}\ninertia = 0.005\nshaft_damping = 0.003473\nmotor = \"m{i}\"\n\n"
        ));
    }
    for i in 0..rotors.len() {
        t.push_str(&motor_toml(&format!("m{i}")));
    }
    t.push_str("[[point]]\nname = \"G\"\nposition = [0.0, 0.0, 0.0]\n");
    model_of(&t)
}

#[test]
fn counter_rotating_twins_about_g_shake_it_along_a_straight_line() {
    let model = planar(0.0, &[(0.3, 0.0, 1, 6.0), (-0.3, 0.0, -1, 6.0)]);
    let ge = analyze_general(&model, &GeneralOptions::default()).unwrap();
    let c = &ge.configurations[0];
    let s = c.stable().unwrap_or_else(|| panic!("{}", c.verdict));
    let g = s.points.iter().find(|p| p.name == "G").unwrap();
    println!(
        "{}: G moves along {:.3} deg, semi-axes {:.3e} / {:.3e} m",
        c.verdict, g.path.direction_deg, g.path.semi_axes_m[0], g.path.semi_axes_m[1]
    );
    assert_eq!(g.path.class, MotionClass::StraightLine);
    assert!(g.path.semi_axes_m[1] < 1e-6 * g.path.semi_axes_m[0]);
    assert!(g.path.semi_axes_m[0] > 0.0);
}

fn states(model: &vibrosync::Model) -> Vec<(f64, Vec<f64>)> {
    let ge = analyze_general(model, &GeneralOptions::default()).unwrap();
    ge.configurations[0]
        .steady_states
        .iter()
        .map(|s| (s.omega, s.phases_deg.clone()))
        .collect()
}

#[test]
fn rotating_the_machine_or_swapping_its_rotors_changes_nothing_but_the_sign() {
    let rotors = [(0.3, 0.1, 1, 6.0), (-0.2, -0.15, 1, 5.0)];
    let base = states(&planar(0.0, &rotors));
    assert!(!base.is_empty());
    let turned = states(&planar(0.65, &rotors));
    assert_eq!(base.len(), turned.len());
    for ((w0, p0), (w1, p1)) in base.iter().zip(&turned) {
        assert!(rel(*w0, *w1) < 1e-9, "{w0} vs {w1}");
        assert!(wrap_pm180(p0[0] - p1[0]).abs() < 1e-7, "{p0:?} vs {p1:?}");
    }
    let swapped = states(&planar(0.0, &[rotors[1], rotors[0]]));
    assert_eq!(base.len(), swapped.len());
    for (w0, p0) in &base {
        assert!(
            swapped
                .iter()
                .any(|(w1, p1)| rel(*w0, *w1) < 1e-9 && wrap_pm180(p0[0] + p1[0]).abs() < 1e-7),
            "({w0}, {p0:?}) has no swapped twin in {swapped:?}"
        );
    }
}

#[test]
fn three_exciters_steady_states_solve_the_averaged_equations_deterministically() {
    let r = 0.3;
    let pos: Vec<(f64, f64, i32, f64)> = (0..3)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / 3.0 + 0.2;
            (r * a.cos(), r * a.sin(), 1, 6.0)
        })
        .collect();
    let model = planar(0.0, &pos);
    let a1 = analyze_general(&model, &GeneralOptions::default()).unwrap();
    let a2 = analyze_general(&model, &GeneralOptions::default()).unwrap();
    assert_eq!(format!("{a1:?}"), format!("{a2:?}"), "not deterministic");
    let c = &a1.configurations[0];
    println!(
        "{} ({} states; {})",
        c.verdict,
        c.steady_states.len(),
        c.search.note
    );
    assert!(!c.steady_states.is_empty());
    assert!(c.search.note.contains("not guaranteed"));
    let on = vec![true; 3];
    for s in &c.steady_states {
        let alpha: Vec<f64> = std::iter::once(0.0)
            .chain(s.phases_deg.iter().map(|p| -p.to_radians()))
            .collect();
        let res = residuals(&model, &on, s.omega, &alpha);
        let scale = s
            .rotors
            .iter()
            .map(|r| r.motor_torque.abs() + r.vibration_load.abs() + r.sync_torque_amplitude)
            .fold(0.0, f64::max);
        println!(
            "  {:.4} r/min {:?} deg stable {} residuals {res:?}",
            s.speed_rpm, s.phases_deg, s.stable
        );
        assert!(
            res.iter().all(|v| v.abs() < 1e-9 * scale),
            "{res:?} vs {scale}"
        );
        assert_eq!(s.eigenvalues.len(), 5);
    }
}

/// The two-rotor speed search with its default grid (16 uniform speeds and 16 clustered in slip
/// below each no-load speed) finds exactly the steady states that a dense grid of 2000 uniform
/// speeds finds: on the paper's rig over a grid of eta and r_psi, and on seeded random planar
/// machines (positions, directions, masses, springs, motors' voltages) — each both in the
/// default operating range (above 1.2 times the highest natural frequency) and from 1 % of the
/// no-load speed, through the body's resonances.
#[test]
fn the_default_speed_search_finds_every_state_of_a_dense_one() {
    let mut rng = Lcg(77);
    let mut machines: Vec<(String, vibrosync::Model)> = vec![];
    for eta in [0.5, 0.8, 1.0] {
        for r_psi in [0.3, 0.6, 0.9, 1.1, 1.4] {
            machines.push((format!("paper eta {eta} r_psi {r_psi}"), paper(eta, r_psi)));
        }
    }
    for k in 0..24 {
        let mut t = String::from(
            "name = \"random\"\nduration = 5.0\n\n[body]\nmass = 300.0\ndofs = [\"x\", \"y\", \"rz\"]\n[body.inertia]\nrz = 40.0\n\n",
        );
        for (x, y) in [(0.5, 0.3), (-0.5, 0.3), (-0.5, -0.3), (0.5, -0.3)] {
            let kv = 40e3 * (1.0 + 0.5 * rng.next());
            t.push_str(&format!(
                "[[support]]\nposition = [{x}, {y}, 0.0]\nstiffness = [{kv}, {}, 0.0]\ndamping = [{}, {}, 0.0]\n\n",
                kv * (1.0 + 0.3 * rng.next()),
                150.0 * (1.0 + 0.8 * rng.next()),
                150.0 * (1.0 + 0.8 * rng.next()),
            ));
        }
        for i in 0..2 {
            t.push_str(&format!(
                "[[rotor]]\nmass = {}\nradius = 0.042\nposition = [{}, {}, 0.0]\ndirection = {}\ninertia = 0.005\nshaft_damping = 0.003473\nmotor = \"m{i}\"\n\n",
                6.0 + 3.0 * rng.next(),
                0.5 * rng.next(),
                0.4 * rng.next(),
                if rng.next() < 0.0 { -1 } else { 1 },
            ));
            let volts = 198.0 * (1.0 + 0.05 * rng.next());
            t.push_str(&motor_toml(&format!("m{i}")).replace("198.0", &format!("{volts}")));
        }
        machines.push((format!("random {k}"), model_of(&t)));
    }
    let mut compared = 0;
    for (what, m) in &machines {
        for min_speed_ratio in [1.2, 0.0] {
            let opts = GeneralOptions {
                min_speed_ratio,
                ..GeneralOptions::default()
            };
            let dense = GeneralOptions {
                grid_points: 2000,
                ..opts
            };
            let found = |o: &GeneralOptions| -> Vec<(f64, f64)> {
                analyze_general(m, o).unwrap().configurations[0]
                    .steady_states
                    .iter()
                    .map(|s| (s.omega, s.phases_deg[0]))
                    .collect()
            };
            let (a, b) = (found(&opts), found(&dense));
            assert_eq!(
                a.len(),
                b.len(),
                "{what}, min_speed_ratio {min_speed_ratio}: {a:?} against the dense {b:?}"
            );
            for ((w0, p0), (w1, p1)) in a.iter().zip(&b) {
                assert!(
                    rel(*w0, *w1) < 1e-9 && wrap_pm180(p0 - p1).abs() < 1e-6,
                    "{what}: {a:?} against the dense {b:?}"
                );
            }
            compared += a.len();
        }
    }
    println!("{compared} steady states found alike by both searches");
    assert!(compared > 60, "only {compared} steady states compared");
}

/// A sweep's theory point leaves the point paths out (`details: false`) and nothing else: on
/// every built-in machine, with every motor on and with each motor off, the same states with
/// bit-identical speeds, phases, eigenvalues, pair quantities and body motion, and empty
/// `response` and `points` (which the full answer fills).
#[test]
fn a_sweep_point_without_details_finds_the_same_states_bit_for_bit() {
    let mut states = 0;
    for name in vibrosync::scenarios::names() {
        let m = vibrosync::scenarios::builtin(name)
            .unwrap()
            .validate()
            .unwrap();
        let machine = vibrosync::theory::general::GeneralMachine::new(&m);
        let nm = m.machine().motors().len();
        let mut configs = vec![vec![true; nm]];
        configs.extend((0..nm).map(|k| (0..nm).map(|j| j != k).collect()));
        let lean = GeneralOptions {
            details: false,
            ..GeneralOptions::default()
        };
        for on in &configs {
            let full = machine.configuration(on, &GeneralOptions::default());
            let part = machine.configuration(on, &lean);
            assert_eq!(
                full.steady_states.len(),
                part.steady_states.len(),
                "{name} {on:?}"
            );
            assert_eq!(full.stable_index, part.stable_index, "{name} {on:?}");
            for (a, b) in full.steady_states.iter().zip(&part.steady_states) {
                assert_eq!(a.omega.to_bits(), b.omega.to_bits(), "{name} {on:?}");
                assert_eq!(a.phases_deg, b.phases_deg, "{name} {on:?}");
                assert_eq!(a.eigenvalues, b.eigenvalues, "{name} {on:?}");
                assert_eq!(a.stable, b.stable);
                assert_eq!(
                    a.pair.as_ref().map(|p| (p.T_C, p.T_D, p.zeta)),
                    b.pair.as_ref().map(|p| (p.T_C, p.T_D, p.zeta))
                );
                assert_eq!(a.body.describe(), b.body.describe(), "{name} {on:?}");
                assert!(!a.points.is_empty() && !a.response.is_empty());
                assert!(b.points.is_empty() && b.response.is_empty());
                states += 1;
            }
        }
    }
    assert!(states > 10, "only {states} states compared");
}
