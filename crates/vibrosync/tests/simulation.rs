//! Physics and behaviour of the simulator: the general equations against eq. (9), closed-form
//! responses, the energy balance, symmetry, the integrator against its oracle, determinism,
//! convergence, and the paper's experiments (Figs. 9 and 10).

use vibrosync::analysis::{analyze_windows, running_threshold_rpm, WindowSummary};
use vibrosync::dynamics::Dynamics;
use vibrosync::scenarios::builtin;
use vibrosync::simulate::simulate;
use vibrosync::spec::{SolverSpec, Spec};

mod common;
use common::{zip_eq, Lcg};

/// Gaussian elimination with partial pivoting (test-side reference solver).
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            let pivot_row = a[c].clone();
            for (ark, ack) in a[r][c..].iter_mut().zip(&pivot_row[c..]) {
                *ark -= f * ack;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// Accelerations of eq. (9) as printed, plus (optionally) the (m1 - m2) l0 inertial couplings
/// that the Lagrangian adds for unequal masses (model-notes §1).
#[allow(clippy::too_many_arguments)]
fn eq9_accelerations(
    m: &vibrosync::Model,
    q: [f64; 4],
    qd: [f64; 4],
    phi: [f64; 2],
    w: [f64; 2],
    te: [f64; 2],
    with_coupling: bool,
) -> Vec<f64> {
    let b = &m.machine().body();
    let (mm, jp, jt) = (b.mass, b.inertia[0], b.inertia[1]);
    let l0 = m.machine().rotors()[0].position[2];
    let r = m.machine().rotors()[0].radius;
    let ms = [m.machine().rotors()[0].mass, m.machine().rotors()[1].mass];
    let j0 = [
        m.machine().rotors()[0].total_inertia(),
        m.machine().rotors()[1].total_inertia(),
    ];
    let f = [
        m.machine().rotors()[0].shaft_damping,
        m.machine().rotors()[1].shaft_damping,
    ];
    let sgn = |i: usize| if i == 0 { -1.0 } else { 1.0 }; // (-1)^i for i = 1, 2
    let mut a = vec![vec![0.0; 6]; 6];
    let mut rhs = vec![0.0; 6];
    a[0][0] = mm;
    a[1][1] = mm;
    a[2][2] = jp;
    a[3][3] = jt;
    // Paper coordinates (x, y, psi, theta) are full coordinates 0, 1, 3, 4 of (x, y, z, psi,
    // theta, rz).
    for (j, full) in [0, 1, 3, 4].into_iter().enumerate() {
        rhs[j] = -b.damping[full] * qd[j] - b.stiffness[full] * q[j];
    }
    for i in 0..2 {
        let (s, c) = phi[i].sin_cos();
        let mr = ms[i] * r;
        // x: + m r (phidd sin + phid^2 cos) on the right
        a[0][4 + i] = -mr * s;
        rhs[0] += mr * w[i] * w[i] * c;
        // y: + m r (phid^2 sin - phidd cos)
        a[1][4 + i] = mr * c;
        rhs[1] += mr * w[i] * w[i] * s;
        // psi: (-1)^i m r l0 (phid^2 sin - phidd cos)
        a[2][4 + i] = sgn(i) * mr * l0 * c;
        rhs[2] += sgn(i) * mr * l0 * w[i] * w[i] * s;
        // theta: (-1)^(i+1) m r l0 (phid^2 cos + phidd sin)
        a[3][4 + i] = sgn(i) * mr * l0 * s;
        rhs[3] += -sgn(i) * mr * l0 * w[i] * w[i] * c;
        // rotors
        a[4 + i][4 + i] = j0[i];
        let lz = if i == 0 { l0 } else { -l0 };
        a[4 + i][0] = -mr * s;
        a[4 + i][1] = mr * c;
        a[4 + i][2] = -mr * c * lz;
        a[4 + i][3] = -mr * s * lz;
        rhs[4 + i] = te[i] - f[i] * w[i];
    }
    if with_coupling {
        let d = (ms[0] - ms[1]) * l0;
        a[0][3] += d;
        a[1][2] -= d;
        a[2][1] -= d;
        a[3][0] += d;
    }
    solve(a, rhs)
}

fn check_against_eq9(eta: f64) {
    let mut spec = builtin("paper-fig9").unwrap();
    spec.rotors[1].mass = eta * spec.rotors[0].mass;
    let model = spec.validate().unwrap();
    let dynamics = Dynamics::new(&model);
    let mut ws = dynamics.workspace();
    let l = &dynamics.layout;
    let mut rng = Lcg(42);
    let on = vec![true, true];
    for _ in 0..50 {
        let mut y = dynamics.initial_state();
        let q = [
            rng.next() * 2e-3,
            rng.next() * 2e-3,
            rng.next() * 2e-3,
            rng.next() * 2e-3,
        ];
        let qd = [
            rng.next() * 0.2,
            rng.next() * 0.2,
            rng.next() * 0.2,
            rng.next() * 0.2,
        ];
        let phi = [rng.next() * 10.0, rng.next() * 10.0];
        let w = [90.0 + 5.0 * rng.next(), 90.0 + 5.0 * rng.next()];
        for j in 0..4 {
            y[l.q(j)] = q[j];
            y[l.qd(j)] = qd[j];
        }
        for i in 0..2 {
            y[l.phi(i)] = phi[i];
            y[l.omega(i)] = w[i];
            for slot in l.motor_states[i].clone() {
                y[slot] = rng.next();
            }
        }
        let mut dy = vec![0.0; y.len()];
        dynamics.rhs(&on, &y, &mut dy, &mut ws);
        dynamics.motor_outputs(&on, &y, &mut ws);
        let te = [ws.motor_out[0].torque, ws.motor_out[1].torque];
        let ours: Vec<f64> = (0..4)
            .map(|j| dy[l.qd(j)])
            .chain((0..2).map(|i| dy[l.omega(i)]))
            .collect();
        let paper = eq9_accelerations(&model, q, qd, phi, w, te, true);
        for k in 0..6 {
            let scale = paper[k].abs().max(1e-3);
            assert!(
                (ours[k] - paper[k]).abs() < 1e-9 * scale,
                "eta {eta}, component {k}: {} vs eq.(9) {}",
                ours[k],
                paper[k]
            );
        }
        // The printed (9) without the coupling terms is exact only for equal masses.
        let printed = eq9_accelerations(&model, q, qd, phi, w, te, false);
        let diff: f64 = (0..6)
            .map(|k| (printed[k] - paper[k]).abs())
            .fold(0.0, f64::max);
        if eta == 1.0 {
            assert!(
                diff < 1e-12,
                "eta = 1: coupling terms must vanish, diff {diff}"
            );
        } else {
            assert!(
                diff > 1e-6,
                "eta != 1: coupling terms must matter, diff {diff}"
            );
        }
    }
}

#[test]
fn general_equations_reduce_to_eq9_for_equal_masses() {
    check_against_eq9(1.0);
}

#[test]
fn general_equations_contain_the_unequal_mass_couplings() {
    check_against_eq9(0.8);
}

fn windows(spec: &Spec) -> Vec<WindowSummary> {
    let model = spec.validate().unwrap();
    let r = simulate(&model).unwrap();
    analyze_windows(&model, &r.trajectory)
}

#[test]
fn free_rotor_on_a_fixed_body_decays_exponentially() {
    // No body DOFs, no supply: J_0 phidd = -f phid, so phid = w0 exp(-f t / J_0).
    let mut spec = builtin("paper-fig9").unwrap();
    spec.body.dofs = Some(vec![]);
    spec.rotors.truncate(1);
    spec.motors.truncate(1);
    spec.schedule.clear();
    spec.rotors[0].initial_speed = Some(100.0);
    spec.rotors[0].shaft_damping = Some(0.05);
    spec.duration = 2.0;
    spec.points.clear();
    let model = spec.validate().unwrap();
    let r = simulate(&model).unwrap();
    let j0 = model.machine().rotors()[0].total_inertia();
    let tr = &r.trajectory;
    for s in (0..tr.len()).step_by(97) {
        let exact = 100.0 * (-0.05 * tr.t[s] / j0).exp();
        assert!(
            (tr.omega(s, 0) - exact).abs() < 1e-7 * 100.0,
            "t {}: {} vs {exact}",
            tr.t[s],
            tr.omega(s, 0)
        );
    }
}

#[test]
fn forced_response_matches_the_closed_form_amplitude() {
    // One rotor with a huge flywheel keeps its speed; body in x and y only. Steady amplitude
    // = m r w^2 / sqrt((k - M w^2)^2 + (f w)^2).
    let mut spec = builtin("paper-fig9").unwrap();
    spec.body.dofs = Some(vec!["x".into(), "y".into()]);
    spec.rotors.truncate(1);
    spec.motors.truncate(1);
    spec.schedule.clear();
    spec.rotors[0].axial_r_psi = None;
    spec.rotors[0].inertia = 1e4;
    spec.rotors[0].shaft_damping = Some(0.0);
    spec.rotors[0].initial_speed = Some(60.0);
    // Long enough for the free transient (damping ratio 0.022) to decay below 1e-8.
    spec.duration = 40.0;
    spec.points.clear();
    let model = spec.validate().unwrap();
    let r = simulate(&model).unwrap();
    let w = analyze_windows(&model, &r.trajectory);
    let omega = w[0].speed_rpm[0] * 2.0 * std::f64::consts::PI / 60.0;
    let (m, rr) = (
        model.machine().rotors()[0].mass,
        model.machine().rotors()[0].radius,
    );
    let (mm, k, f) = (
        model.machine().body().mass,
        model.machine().body().stiffness[0],
        model.machine().body().damping[0],
    );
    let amp =
        m * rr * omega * omega / ((k - mm * omega * omega).powi(2) + (f * omega).powi(2)).sqrt();
    for key in ["x_m", "y_m"] {
        let a = w[0].amplitudes[key];
        assert!(
            (a - amp).abs() < 1e-4 * amp,
            "{key}: {a} vs closed form {amp}"
        );
    }
}

#[test]
fn energy_balance_of_paper_fig9_closes() {
    let model = builtin("paper-fig9").unwrap().validate().unwrap();
    let r = simulate(&model).unwrap();
    let e = r.energy;
    assert!(e.electrical_input_j > 1000.0);
    assert!(
        e.relative_closure_error < 1e-6,
        "closure {:e}",
        e.relative_closure_error
    );
    assert!(e.mechanical_closure_error_j.abs() < 1e-6 * e.motor_shaft_work_j);
    // Switching motor 2 off releases magnetic energy; it is booked, not lost.
    assert!(e.switching_loss_j > 0.0);
    // Every loss is positive.
    for v in [e.copper_loss_j, e.shaft_damping_j, e.support_damping_j] {
        assert!(v > 0.0);
    }
}

#[test]
fn swapping_the_rotors_mirrors_the_phase_difference() {
    let spec = builtin("paper-fig9").unwrap();
    let a = windows(&spec);
    let mut swapped = spec.clone();
    swapped.rotors.swap(0, 1);
    let b = windows(&swapped);
    for (wa, wb) in zip_eq(&a, &b) {
        let pa = wa.phase_deg_pm180[0];
        let pb = wb.phase_deg_pm180[0];
        let mirrored = if pa.abs() > 179.999 {
            pa.abs() - pb.abs()
        } else {
            pa + pb
        };
        assert!(mirrored.abs() < 1e-6, "{pa} vs {pb}");
        assert!((wa.speed_rpm[0] - wb.speed_rpm[1]).abs() < 1e-6);
        assert_eq!(wa.synchronized, wb.synchronized);
    }
}

#[test]
fn mirroring_the_machine_about_its_midplane_keeps_the_motion() {
    // z -> -z with psi -> -psi, theta -> -theta: the body is symmetric (J_psi = J_theta,
    // k_psi = k_theta), so the rotor motion is the same.
    let spec = builtin("paper-fig10").unwrap();
    let a = windows(&spec);
    let mut mirrored = spec.clone();
    for r in &mut mirrored.rotors {
        r.axial_r_psi = r.axial_r_psi.map(|v| -v);
    }
    let b = windows(&mirrored);
    for (wa, wb) in zip_eq(&a, &b) {
        assert!((wa.phase_deg_pm180[0] - wb.phase_deg_pm180[0]).abs() < 1e-6);
        assert!((wa.speed_rpm[0] - wb.speed_rpm[0]).abs() < 1e-6);
        assert!((wa.amplitudes["psi_rad"] - wb.amplitudes["psi_rad"]).abs() < 1e-9);
    }
}

#[test]
fn adaptive_integrator_agrees_with_the_rk4_oracle() {
    let mut spec = builtin("paper-fig9").unwrap();
    spec.duration = 4.0;
    spec.schedule.retain(|e| e.t < 4.0);
    let model = spec.validate().unwrap();
    let a = simulate(&model.with_rtol(1e-11, "reference").unwrap()).unwrap();
    spec.solver = Some(SolverSpec {
        method: Some("rk4".into()),
        step: Some(2e-5),
        ..Default::default()
    });
    let oracle = spec.validate().unwrap();
    let b = simulate(&oracle).unwrap();
    let (ya, yb) = (&a.final_state, &b.final_state);
    let d = Dynamics::new(&model);
    for i in 0..2 {
        let (pa, pb) = (ya[d.layout.phi(i)], yb[d.layout.phi(i)]);
        assert!((pa - pb).abs() < 1e-6, "phi{i}: {pa} vs {pb}");
        let (wa, wb) = (ya[d.layout.omega(i)], yb[d.layout.omega(i)]);
        assert!((wa - wb).abs() < 1e-6, "omega{i}: {wa} vs {wb}");
    }
    for j in 0..4 {
        assert!((ya[d.layout.q(j)] - yb[d.layout.q(j)]).abs() < 1e-9);
    }
    // The adaptive method is much cheaper than the oracle.
    assert!(a.stats.rhs_evaluations * 3 < b.stats.rhs_evaluations);
}

#[test]
fn dop853_reproduces_the_dp54_run_of_paper_fig9() {
    let spec = builtin("paper-fig9").unwrap();
    let mut dp54 = spec.clone();
    dp54.solver = Some(SolverSpec {
        method: Some("dp54".into()),
        ..Default::default()
    });
    let mut dop853 = spec.clone();
    dop853.solver = Some(SolverSpec {
        method: Some("dop853".into()),
        ..Default::default()
    });
    let model = dop853.validate().unwrap();
    let r = simulate(&model).unwrap();
    assert!(r.method.starts_with("dop853"), "{}", r.method);
    let e = r.energy;
    assert!(
        e.relative_closure_error < 1e-6,
        "closure {:e}",
        e.relative_closure_error
    );
    assert!(e.mechanical_closure_error_j.abs() < 1e-6 * e.motor_shaft_work_j);
    let a = windows(&dp54);
    let b = analyze_windows(&model, &r.trajectory);
    assert_eq!(a.len(), b.len());
    for (wa, wb) in zip_eq(&a, &b) {
        for i in 0..2 {
            assert!(
                (wa.speed_rpm[i] - wb.speed_rpm[i]).abs() < 0.01,
                "speed {} vs {}",
                wa.speed_rpm[i],
                wb.speed_rpm[i]
            );
        }
        let d = vibrosync::units::wrap_pm180(wa.phase_deg[0] - wb.phase_deg[0]);
        assert!(
            d.abs() < 0.01,
            "phase {} vs {}",
            wa.phase_deg[0],
            wb.phase_deg[0]
        );
    }
}

#[test]
fn summary_numbers_are_bit_identical_between_runs() {
    let model = builtin("paper-fig10").unwrap().validate().unwrap();
    let run = || {
        let r = simulate(&model).unwrap();
        let mut s = vibrosync::analysis::analyze_run(&model, &r, 0.0);
        s.solver.wall_seconds = 0.0;
        serde_json::to_string(&s).unwrap()
    };
    assert_eq!(run(), run());
}

fn converged(name: &str) {
    let model = builtin(name).unwrap().validate().unwrap();
    let a = analyze_windows(&model, &simulate(&model).unwrap().trajectory);
    let b = analyze_windows(
        &model,
        &simulate(
            &model
                .with_rtol(model.run().solver().rtol / 100.0, "100x tighter")
                .unwrap(),
        )
        .unwrap()
        .trajectory,
    );
    for (wa, wb) in zip_eq(&a, &b) {
        for i in 0..2 {
            assert!(
                (wa.speed_rpm[i] - wb.speed_rpm[i]).abs() < 0.01,
                "{name} speed {} vs {}",
                wa.speed_rpm[i],
                wb.speed_rpm[i]
            );
        }
        let d = vibrosync::units::wrap_pm180(wa.phase_deg[0] - wb.phase_deg[0]);
        assert!(
            d.abs() < 0.01,
            "{name} phase {} vs {}",
            wa.phase_deg[0],
            wb.phase_deg[0]
        );
    }
}

#[test]
fn paper_fig9_is_converged_in_the_tolerance() {
    converged("paper-fig9");
}

#[test]
fn paper_fig10_is_converged_in_the_tolerance() {
    converged("paper-fig10");
}

#[test]
fn paper_fig9_reproduces_the_experiment() {
    let w = windows(&builtin("paper-fig9").unwrap());
    assert_eq!(w.len(), 3);
    // Both motors on: ~896 r/min, 2alpha ~ 180 deg (cone motion).
    let both = &w[1];
    assert_eq!(both.synchronized, Some(true));
    assert_eq!(both.running, vec![true, true]);
    assert!(
        (both.speed_rpm[0] - 896.0).abs() < 1.0
            && (both.speed_rpm[1] - both.speed_rpm[0]).abs() < 1e-3
    );
    assert!(
        (both.phase_deg[0] - 180.0).abs() < 1.0,
        "{}",
        both.phase_deg[0]
    );
    // Cone motion: the centre of mass barely moves, the end of the body does.
    assert!(both.amplitudes["p6.x_m"] < 0.1 * both.amplitudes["p5.x_m"]);
    // Motor 2 off: vibratory synchronization transmission, ~892 r/min, 2alpha ~8 deg off 180.
    let off = &w[2];
    assert_eq!(off.synchronized, Some(true));
    assert_eq!(off.running, vec![true, true]);
    assert!((off.speed_rpm[0] - 892.0).abs() < 1.0);
    let dev = (off.phase_deg[0] - 180.0).abs();
    assert!((4.0..12.0).contains(&dev), "2alpha = {}", off.phase_deg[0]);
    // The driving motor carries both rotors now: more current than with both motors on.
    assert!(off.current_rms_a[0] > both.current_rms_a[0]);
}

#[test]
fn paper_fig10_reproduces_the_circle_motion_and_its_return() {
    let w = windows(&builtin("paper-fig10").unwrap());
    assert_eq!(w.len(), 4);
    for k in [1, 3] {
        assert_eq!(w[k].synchronized, Some(true));
        assert!(
            w[k].phase_deg_pm180[0].abs() < 1.0,
            "window {k}: {}",
            w[k].phase_deg_pm180[0]
        );
        // Circle motion: the centre of mass moves as much as the end of the body.
        assert!(w[k].amplitudes["p6.x_m"] > 0.5 * w[k].amplitudes["p5.x_m"]);
    }
    // After switch-on the same state returns.
    assert!((w[1].speed_rpm[0] - w[3].speed_rpm[0]).abs() < 0.01);
    assert!((w[1].phase_deg_pm180[0] - w[3].phase_deg_pm180[0]).abs() < 0.01);
}

#[test]
fn quasi_static_motors_reach_the_same_steady_state() {
    // The dq model's steady state is eq. (18), so the synchronous state must agree closely;
    // only the electrical lag under the small speed ripple differs.
    let spec = builtin("paper-fig9").unwrap();
    let dynamic = windows(&spec);
    let mut qs = spec.clone();
    for m in &mut qs.motors {
        m.model = Some("quasi-static".into());
    }
    let quasi = windows(&qs);
    for k in [1, 2] {
        assert_eq!(quasi[k].synchronized, Some(true));
        assert!(
            (quasi[k].speed_rpm[0] - dynamic[k].speed_rpm[0]).abs() < 0.05,
            "window {k}: {} vs {}",
            quasi[k].speed_rpm[0],
            dynamic[k].speed_rpm[0]
        );
        assert!(
            (quasi[k].phase_deg[0] - dynamic[k].phase_deg[0]).abs() < 0.5,
            "window {k}: {} vs {}",
            quasi[k].phase_deg[0],
            dynamic[k].phase_deg[0]
        );
        assert!((quasi[k].current_rms_a[0] - dynamic[k].current_rms_a[0]).abs() < 1e-3);
    }
}

#[test]
fn gravity_averages_out_and_the_energy_still_closes() {
    let spec = builtin("paper-fig9").unwrap();
    let without = windows(&spec);
    let mut g = spec.clone();
    g.gravity = Some(9.81);
    let model = g.validate().unwrap();
    let r = simulate(&model).unwrap();
    assert!(r.energy.relative_closure_error < 1e-6);
    let with = analyze_windows(&model, &r.trajectory);
    // The weight's torque m g r cos(phi) does no work over a revolution, but with the paper's
    // light rotors (J_0 = 0.018 kg m^2) it makes a speed ripple of ~2 % whose second-order
    // effects lower the mean speed by about 1.3 r/min; the phase barely moves.
    for k in [1, 2] {
        assert_eq!(with[k].synchronized, Some(true));
        let dn = with[k].speed_rpm[0] - without[k].speed_rpm[0];
        assert!((-2.0..0.0).contains(&dn), "window {k}: speed change {dn}");
        assert!((with[k].phase_deg[0] - without[k].phase_deg[0]).abs() < 2.0);
    }
}

/// 0 V on every motor: the rotors never turn, so their phase difference stays constant; no
/// window may call that synchronized, and each says its rotors are not running.
#[test]
fn rotors_that_do_not_run_are_never_synchronized() {
    let mut spec = builtin("paper-fig9").unwrap();
    for m in &mut spec.motors {
        m.voltage_rms = Some(0.0);
    }
    spec.duration = 6.0;
    spec.schedule.truncate(2);
    let model = spec.validate().expect("0 V is accepted: the motors idle");
    // 1 % of the synchronous speed 60 * 45 / 3 = 900 r/min.
    assert!((running_threshold_rpm(&model) - 9.0).abs() < 1e-9);
    let w = windows(&spec);
    assert_eq!(w.len(), 2);
    for (k, w) in w.iter().enumerate() {
        assert!(
            w.speed_rpm.iter().all(|v| v.abs() < 1.0),
            "window {k}: {:?}",
            w.speed_rpm
        );
        assert_eq!(w.running, vec![false, false], "window {k}");
        assert_eq!(w.synchronized, Some(false), "window {k}");
        assert_eq!(w.settled, Some(false), "window {k}");
    }
}
