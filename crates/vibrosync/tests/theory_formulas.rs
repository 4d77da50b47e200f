//! Independent checks of the averaged theory's formulas (eqs. 13-35, Appendix B), each against
//! a computation that does not use the formula it checks.

use std::f64::consts::PI;
use vibrosync::theory::{self, Branch, Formulas, Options, TwoRotorMachine};

fn paper_model(r_psi: f64, eta: f64) -> vibrosync::Model {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.rotors[0].axial_r_psi = Some(r_psi);
    spec.rotors[1].axial_r_psi = Some(-r_psi);
    spec.rotors[1].mass = eta * spec.rotors[0].mass;
    spec.validate().unwrap()
}

fn paper_machine(r_psi: f64, eta: f64) -> TwoRotorMachine {
    TwoRotorMachine::from_model(&paper_model(r_psi, eta)).unwrap()
}

/// A machine with every parameter different, so that no symmetry hides an error.
fn odd_machine() -> TwoRotorMachine {
    let mut m = paper_machine(0.7, 0.7);
    m.stiffness = [150e3, 175e3, 41e3, 52e3];
    m.damping = [300.0, 240.0, 95.0, 60.0];
    m.inertia = [61.0, 73.0];
    m.rotor_inertia = [0.004, 0.007];
    m.shaft_damping = [0.004, 0.009];
    m
}

type C = (f64, f64);
fn cmul(a: C, b: C) -> C {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}
fn cdiv(a: C, b: C) -> C {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}
fn cexp(t: f64) -> C {
    (t.cos(), t.sin())
}

/// The averaged load torques (T_L1, T_L2) of eq. (9) at mean speed omega, 2alpha, speed
/// deviations (eps1, eps2) and accelerations (deps1, deps2) of eq. (12): the body's steady
/// response to the forcing terms of the first four lines of (9) (exact linear response at
/// frequency omega), put into the load terms of the last two lines and averaged numerically
/// over one period of phi.
fn averaged_load(
    m: &TwoRotorMachine,
    omega: f64,
    two_alpha: f64,
    eps: [f64; 2],
    deps: [f64; 2],
) -> [f64; 2] {
    let mass = [m.m0, m.eta * m.m0];
    let c = [m.l0, -m.l0];
    let al = [0.5 * two_alpha, -0.5 * two_alpha];
    let w = [
        omega * (1.0 + eps[0] + eps[1]),
        omega * (1.0 + eps[0] - eps[1]),
    ];
    let a = [omega * (deps[0] + deps[1]), omega * (deps[0] - deps[1])];
    let r = m.radius;
    // Forcing phasors (coefficient of e^{i phi}) for x, y, psi, theta.
    let mut f = [(0.0, 0.0); 4];
    for k in 0..2 {
        let e = cexp(al[k]);
        let fx = cmul(e, (mass[k] * r * w[k] * w[k], -mass[k] * r * a[k]));
        let fy = cmul(e, (-mass[k] * r * a[k], -mass[k] * r * w[k] * w[k]));
        let sgn = if k == 0 { -1.0 } else { 1.0 }; // (-1)^i with i = k + 1
        f[0] = (f[0].0 + fx.0, f[0].1 + fx.1);
        f[1] = (f[1].0 + fy.0, f[1].1 + fy.1);
        f[2] = (f[2].0 + sgn * m.l0 * fy.0, f[2].1 + sgn * m.l0 * fy.1);
        f[3] = (f[3].0 - sgn * m.l0 * fx.0, f[3].1 - sgn * m.l0 * fx.1);
    }
    // Response phasors and accelerations -omega^2 Q.
    let mut acc = [(0.0, 0.0); 4];
    for j in 0..4 {
        let den = (
            m.stiffness[j] - m.dof_inertia(j) * omega * omega,
            m.damping[j] * omega,
        );
        let q = cdiv(f[j], den);
        acc[j] = (-omega * omega * q.0, -omega * omega * q.1);
    }
    let n = 720;
    let mut out = [0.0; 2];
    for s in 0..n {
        let phi = 2.0 * PI * s as f64 / n as f64;
        let e = cexp(phi);
        let v: Vec<f64> = acc.iter().map(|z| cmul(*z, e).0).collect();
        for k in 0..2 {
            let pk = phi + al[k];
            out[k] +=
                mass[k] * r * (pk.cos() * (v[1] - c[k] * v[2]) - pk.sin() * (v[0] + c[k] * v[3]));
        }
    }
    [out[0] / n as f64, out[1] / n as f64]
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs().max(a.abs()).max(1e-300),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn load_torques_and_chi_coefficients_match_numerical_averaging_of_eq9() {
    let m = odd_machine();
    let omega = 93.0;
    let co = theory::coefficients(&m, omega, Formulas::Corrected);
    let (wc, ws, wc0, ws0, eta) = (co.w_c, co.w_s, co.w_c0, co.w_s0, m.eta);
    let t0 = m.m0 * m.radius * m.radius * omega * omega;
    let t1 = m.m0 * m.radius * m.radius * omega;
    for two_alpha in [0.3_f64, 2.0, 4.0] {
        let (c2, s2) = (two_alpha.cos(), two_alpha.sin());
        let base = averaged_load(&m, omega, two_alpha, [0.0; 2], [0.0; 2]);
        // chi_a + chi_f1 and -chi_a + chi_f2 (Appendix B, chi_f2 with eta^2 W_s0).
        let chi_a = 0.5 * t0 * wc * s2;
        let chi_f1 = 0.5 * t0 * (ws0 + ws * c2);
        let chi_f2 = 0.5 * t0 * (eta * eta * ws0 + ws * c2);
        close(base[0], chi_a + chi_f1, 1e-9, "T_L1");
        close(base[1], -chi_a + chi_f2, 1e-9, "T_L2");
        // The printed chi_f2 (eta W_s0) is wrong for eta != 1.
        let printed = -chi_a + 0.5 * t0 * (eta * ws0 + ws * c2);
        assert!(
            (base[1] - printed).abs() > 1e-3 * base[1].abs(),
            "printed chi_f2 would pass"
        );
        // Derivatives: central differences (exact for the quadratic dependence on eps).
        let h = 1e-4;
        // d(row, which, k): derivative of T_L(row) by eps_k (which = 0) or deps_k (which = 1).
        let d = |row: usize, which: usize, k: usize| -> f64 {
            let (mut p, mut q) = ([[0.0; 2]; 2], [[0.0; 2]; 2]);
            p[which][k] = h;
            q[which][k] = -h;
            let a = averaged_load(&m, omega, two_alpha, p[0], p[1]);
            let b = averaged_load(&m, omega, two_alpha, q[0], q[1]);
            (a[row] - b[row]) / (2.0 * h)
        };
        // chi_ij (coefficients of eps_j in T_Li).
        close(d(0, 0, 0), t0 * (ws0 + ws * c2 + wc * s2), 1e-6, "chi_11");
        close(d(0, 0, 1), t0 * (ws0 - ws * c2 - wc * s2), 1e-6, "chi_12");
        close(
            d(1, 0, 0),
            t0 * (eta * eta * ws0 + ws * c2 - wc * s2),
            1e-6,
            "chi_21",
        );
        close(
            d(1, 0, 1),
            t0 * (-eta * eta * ws0 + ws * c2 - wc * s2),
            1e-6,
            "chi_22",
        );
        // chi'_ij (coefficients of deps_j).
        close(
            d(0, 1, 0),
            0.5 * t1 * (wc0 - ws * s2 + wc * c2),
            1e-6,
            "chi'_11",
        );
        close(
            d(0, 1, 1),
            0.5 * t1 * (wc0 + ws * s2 - wc * c2),
            1e-6,
            "chi'_12",
        );
        close(
            d(1, 1, 0),
            0.5 * t1 * (eta * eta * wc0 + ws * s2 + wc * c2),
            1e-6,
            "chi'_21",
        );
        close(
            d(1, 1, 1),
            0.5 * t1 * (-eta * eta * wc0 + ws * s2 + wc * c2),
            1e-6,
            "chi'_22",
        );
    }
}

#[test]
fn responses_of_eq13_solve_the_body_equations_of_eq9() {
    // Corrected (13): psi line restored, -eta in the theta line; amplitude e^{i gamma}/|D|.
    let m = odd_machine();
    let omega = 91.0;
    let co = theory::coefficients(&m, omega, Formulas::Corrected);
    let alpha = 0.4;
    let (r, rm, eta) = (m.radius, m.r_m(), m.eta);
    let resp = |j: usize| -> (f64, f64) {
        let d = &co.dofs[j];
        let amp = 1.0 / (d.mu * d.mu + (m.damping[j] / (m.dof_inertia(j) * omega)).powi(2)).sqrt();
        (amp, d.gamma)
    };
    for t in [0.0, 0.013, 0.031, 0.05] {
        let phi = omega * t;
        let f = |j: usize, deriv: u32| -> f64 {
            // d^n/dt^n of the response of DOF j per (13).
            let (amp, g) = resp(j);
            let dn = |th: f64, base: fn(f64) -> f64, shift: f64| -> f64 {
                omega.powi(deriv as i32) * base(th + shift + deriv as f64 * PI / 2.0)
            };
            let (p1, p2) = (phi + alpha + g, phi - alpha + g);
            match j {
                0 => -r * rm * amp * (dn(p1, f64::cos, 0.0) + eta * dn(p2, f64::cos, 0.0)),
                1 => -r * rm * amp * (dn(p1, f64::sin, 0.0) + eta * dn(p2, f64::sin, 0.0)),
                2 => {
                    r * rm * co.r_psi / co.l_psi
                        * amp
                        * (dn(p1, f64::sin, 0.0) - eta * dn(p2, f64::sin, 0.0))
                }
                _ => {
                    -r * rm * co.r_theta / co.l_theta
                        * amp
                        * (dn(p1, f64::cos, 0.0) - eta * dn(p2, f64::cos, 0.0))
                }
            }
        };
        let (ph1, ph2) = (phi + alpha, phi - alpha);
        let (m1, m2) = (m.m0, m.eta * m.m0);
        let w2 = omega * omega;
        let forcing = [
            r * w2 * (m1 * ph1.cos() + m2 * ph2.cos()),
            r * w2 * (m1 * ph1.sin() + m2 * ph2.sin()),
            r * m.l0 * w2 * (-m1 * ph1.sin() + m2 * ph2.sin()),
            r * m.l0 * w2 * (m1 * ph1.cos() - m2 * ph2.cos()),
        ];
        for (j, &force) in forcing.iter().enumerate() {
            let lhs =
                m.dof_inertia(j) * f(j, 2) + m.damping[j] * f(j, 1) + m.stiffness[j] * f(j, 0);
            close(lhs, force, 1e-9, &format!("dof {j} at t = {t}"));
        }
    }
}

#[test]
fn rho_is_the_effective_inertia_of_a_rotor_on_a_free_body() {
    // Free body: no springs, no dampers (mu = 1, gamma = 0). The effective inertia of rotor i
    // is the Schur complement J_0i - b^T M_b^-1 b of the mass matrix of eq. (9), averaged
    // over the rotor angle; rho_i m0 r^2 must equal it.
    let mut m = odd_machine();
    m.stiffness = [0.0; 4];
    m.damping = [0.0; 4];
    let q = theory::quantities(&m, [true, true], 90.0, 0.0, Formulas::Corrected);
    let qp = theory::quantities(&m, [true, true], 90.0, 0.0, Formulas::AsPrinted);
    let mr2 = m.m0 * m.radius * m.radius;
    for i in 0..2 {
        let mi = if i == 0 { m.m0 } else { m.eta * m.m0 };
        let l = if i == 0 { m.l0 } else { -m.l0 };
        let n = 360;
        let mut avg = 0.0;
        for s in 0..n {
            let b = 2.0 * PI * s as f64 / n as f64;
            let v = [-b.sin(), b.cos(), -l * b.cos(), -l * b.sin()];
            let schur: f64 = m.rotor_total_inertia(i)
                - (0..4)
                    .map(|j| (mi * m.radius * v[j]).powi(2) / m.dof_inertia(j))
                    .sum::<f64>();
            avg += schur / n as f64;
        }
        let rho = if i == 0 { q.rho1 } else { q.rho2 };
        let rho_printed = if i == 0 { qp.rho1 } else { qp.rho2 };
        close(rho * mr2, avg, 1e-12, &format!("rho{}", i + 1));
        assert!(
            (rho_printed * mr2 - avg).abs() > 0.05 * avg,
            "printed rho{} would pass",
            i + 1
        );
    }
}

#[test]
fn characteristic_polynomial_27_matches_the_matrix_c_of_eq25() {
    let opts = Options::default();
    let mut n = 0;
    for (rp, eta) in [(0.6, 1.0), (1.1, 1.0), (0.6, 0.8), (1.5, 0.8), (0.3, 0.9)] {
        let m = paper_machine(rp, eta);
        for on in [[true, true], [true, false]] {
            let cfg = theory::configuration(&m, on, &opts);
            for s in &cfg.steady_states {
                let q = &s.quantities;
                let inv = theory::poly::char_poly3(&q.C);
                for (k, &ck) in inv.iter().enumerate() {
                    close(
                        q.c[k],
                        ck,
                        1e-8,
                        &format!("c{} at r_psi {rp} eta {eta}", k + 1),
                    );
                }
                // Each eigenvalue of C is a root of det(C - lambda I) (complex determinant).
                for e in &q.eigenvalues {
                    let l = (e[0], e[1]);
                    let p = |z: (f64, f64)| {
                        let z2 = cmul(z, z);
                        let z3 = cmul(z2, z);
                        (
                            z3.0 + q.c[0] * z2.0 + q.c[1] * z.0 + q.c[2],
                            z3.1 + q.c[0] * z2.1 + q.c[1] * z.1,
                        )
                    };
                    let v = p(l);
                    let scale = (e[0].hypot(e[1])).powi(3) + q.c[2].abs();
                    assert!(
                        v.0.hypot(v.1) < 1e-9 * scale,
                        "eigenvalue {l:?} is not a root"
                    );
                }
                // Routh-Hurwitz (29) agrees with the eigenvalues.
                assert_eq!(q.routh_hurwitz, q.stable);
                // The W_s W_c cos(4 alpha0) variant of H1, H3 is not what C gives (when W_s != 0).
                let h1_alt = q.H1
                    + q.coefficients.w_s
                        * q.coefficients.w_c
                        * (1.0 + (2.0 * q.two_alpha_deg.to_radians()).cos());
                let c1_alt = 4.0 * q.omega_m0 * h1_alt / q.H0;
                assert!(
                    (c1_alt - inv[0]).abs() > 1e-9 * inv[0].abs(),
                    "cos 4alpha variant would pass"
                );
                n += 1;
            }
        }
    }
    assert!(n >= 15, "only {n} steady states checked");
}

#[test]
fn w_c_changes_sign_near_r_psi_1_and_the_stable_branch_flips() {
    let opts = Options::default();
    let mut last = None;
    let mut crossing = f64::NAN;
    for k in 0..=60 {
        let rp = 0.4 + 0.02 * k as f64;
        let m = paper_machine(rp, 1.0);
        let wc = theory::coefficients(&m, 93.8, Formulas::Corrected).w_c;
        if let Some(prev) = last {
            if prev < 0.0 && wc >= 0.0 {
                crossing = rp;
            }
        }
        last = Some(wc);
    }
    assert!(
        (crossing - 1.0).abs() < 0.1,
        "W_c crosses zero at r_psi = {crossing}"
    );
    for (rp, want) in [
        (0.3, 180.0),
        (0.6, 180.0),
        (0.9, 180.0),
        (1.1, 0.0),
        (1.5, 0.0),
        (3.0, 0.0),
    ] {
        let m = paper_machine(rp, 1.0);
        let cfg = theory::configuration(&m, [true, true], &opts);
        let s = cfg
            .stable()
            .unwrap_or_else(|| panic!("no stable state at r_psi {rp}"));
        assert_eq!(s.quantities.two_alpha_deg, want, "r_psi {rp}");
        assert!(s.quantities.stability_33 && s.quantities.routh_hurwitz_simplified);
        // Exactly one stable state among the two branches.
        assert_eq!(
            cfg.steady_states
                .iter()
                .filter(|s| s.quantities.stable)
                .count(),
            1
        );
        let wc = s.quantities.coefficients.w_c;
        assert_eq!(wc < 0.0, rp < 1.0);
        assert_eq!(
            s.branch,
            if rp < 1.0 {
                Branch::Supplementary
            } else {
                Branch::Principal
            }
        );
    }
}

#[test]
fn symmetric_machine_has_zero_torque_difference_and_exact_phase() {
    let opts = Options::default();
    for rp in [0.3, 0.8, 1.3, 2.5] {
        let m = paper_machine(rp, 1.0);
        let cfg = theory::configuration(&m, [true, true], &opts);
        assert!(!cfg.steady_states.is_empty());
        for s in &cfg.steady_states {
            assert_eq!(s.quantities.T_D, 0.0, "r_psi {rp}");
            let a = s.quantities.two_alpha_deg;
            assert!(a == 0.0 || a == 180.0, "r_psi {rp}: 2alpha {a}");
        }
    }
}

#[test]
fn unequal_masses_give_the_synchronization_condition_36() {
    // With identical motors at a common speed, T_D = -m0 r^2 w^2 W_s0 (1 - eta^2) / 2, so
    // sin 2alpha0 = -W_s0 (1 - eta^2) / (2 W_c) (eqs. 21, 36).
    let m = paper_machine(0.6, 0.8);
    let cfg = theory::configuration(&m, [true, true], &Options::default());
    let s = cfg.stable().unwrap();
    let q = &s.quantities;
    let want = -q.coefficients.w_s0 * (1.0 - 0.64) / (2.0 * q.coefficients.w_c);
    let got = q.two_alpha_deg.to_radians().sin();
    // The shaft damping is equal, so only the load term remains.
    close(got, want, 1e-9, "sin 2alpha0");
    assert!(q.u[0].abs() < 1e-8 && q.u[1].abs() < 1e-8, "u = {:?}", q.u);
}

#[test]
fn r_psi_max_is_where_the_bare_body_loses_its_tilt_inertia() {
    // Corrected (35): r_psi_max^2 = 1 / (r_m (1 + eta)): J_psi = (m1 + m2) l0^2 there.
    for eta in [0.4, 1.0] {
        let m = paper_machine(0.6, eta);
        let rmax = theory::r_psi_max(m.r_m(), eta, Formulas::Corrected);
        assert!(m.with_dimensionless(m.r_m(), eta, 0.999 * rmax).buildable());
        assert!(!m.with_dimensionless(m.r_m(), eta, 1.001 * rmax).buildable());
        // The scenario validation agrees.
        let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
        spec.rotors[1].mass = eta * spec.rotors[0].mass;
        for (f, ok) in [(0.999, true), (1.001, false)] {
            spec.rotors[0].axial_r_psi = Some(f * rmax);
            spec.rotors[1].axial_r_psi = Some(-f * rmax);
            assert_eq!(spec.validate().is_ok(), ok, "eta {eta}, {f} r_psi_max");
        }
    }
    // As printed, r_psi_max ~ 7 for eta = 1 needs r_m ~ 0.01; at r_m = 0.03 it is ~4.1.
    assert!((theory::r_psi_max(0.01, 1.0, Formulas::AsPrinted) - 7.14).abs() < 0.01);
    assert!((theory::r_psi_max(0.03, 1.0, Formulas::Corrected) - 4.08).abs() < 0.01);
}

#[test]
fn models_not_of_the_papers_geometry_are_refused() {
    let base = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    let refused = |spec: vibrosync::Spec, what: &str| {
        let model = spec.validate().unwrap();
        match theory::analyze(&model, &Options::default()) {
            Err(vibrosync::Error::TheoryNotApplicable(reason)) => assert!(!reason.is_empty()),
            other => panic!(
                "{what}: expected TheoryNotApplicable, got {:?}",
                other.map(|_| ())
            ),
        }
    };
    let mut s = base.clone();
    s.rotors[0].position = Some([0.1, 0.0, 0.0]);
    refused(s, "rotor off the axis");
    let mut s = base.clone();
    s.rotors[1].axial_r_psi = Some(-0.4);
    refused(s, "asymmetric about G");
    let mut s = base.clone();
    s.rotors[1].direction = Some(-1);
    refused(s, "counter-rotating");
    let mut s = base.clone();
    s.body.dofs = Some(vec!["x".into(), "y".into(), "psi".into()]);
    s.body.inertia.theta = None;
    refused(s, "three DOFs");
    let mut s = base.clone();
    s.rotors[1].radius = 0.05;
    refused(s, "unequal radius");
}

#[test]
fn both_motors_off_has_no_state_and_motor_off_can_lose_synchronization() {
    let m = paper_machine(0.6, 1.0);
    let cfg = theory::configuration(&m, [false, false], &Options::default());
    assert!(cfg.steady_states.is_empty() && cfg.stable_index.is_none());
    // Close to W_c = 0 with unequal rotors, the driven rotor cannot carry the other one.
    let m = paper_machine(1.0, 0.8);
    let cfg = theory::configuration(&m, [true, false], &Options::default());
    assert!(cfg.stable_index.is_none());
    assert!(cfg.sync_ratio > 1.0, "|T_D/T_C| = {}", cfg.sync_ratio);
    // Away from W_c = 0 the same configuration synchronizes ("vibratory synchronization
    // transmission") with |T_D/T_C| < 1.
    let m = paper_machine(0.6, 0.8);
    let cfg = theory::configuration(&m, [true, false], &Options::default());
    assert!(
        cfg.stable_index.is_some() && cfg.sync_ratio < 1.0,
        "{}",
        cfg.verdict
    );
}
