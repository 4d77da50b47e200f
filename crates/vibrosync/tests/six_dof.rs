//! The general body: all six rigid-body DOFs, the full inertia tensor and support elements at
//! body points. The equations of motion against an independent derivation from the velocity
//! of each eccentric mass, the supports' matrices against closed forms, energy closure, the
//! textbook free-body amplitude, symmetry, and the validation rules.

use vibrosync::dynamics::{cholesky_solve, point_displacement, Dynamics};
use vibrosync::model::{point_map, Dof};
use vibrosync::simulate::simulate;
use vibrosync::{Error, Model, Spec};

mod common;
use common::Lcg;

const MOTOR: &str = "rs = 22.89\nrr = 13.34\nls = 0.873\nlr = 0.875\nlm = 0.830\npole_pairs = 3\nvoltage_rms = 198.0\nfrequency = 45.0\n";

/// A machine on four corner springs with `rotors` given as (x, y, z, direction) and the body
/// DOFs `dofs`; identical induction motors, all on at t = 0.
fn corner_machine(dofs: &str, rotors: &[(f64, f64, f64, i32)], extra_body: &str) -> String {
    let mut t = format!(
        "name = \"corner\"\nduration = 3.0\nsample_rate = 500.0\n[body]\nmass = 300.0\ndofs = {dofs}\n{extra_body}\
         [body.inertia]\npsi = 40.0\ntheta = 55.0\nrz = 45.0\nxy = 1.5\nxz = -0.8\nyz = 0.6\n"
    );
    for (k, (a, c)) in [(0.6, 0.4), (-0.6, 0.4), (0.6, -0.4), (-0.6, -0.4)]
        .into_iter()
        .enumerate()
    {
        t += &format!(
            "[[support]]\nname = \"corner{k}\"\nposition = [{a}, -0.3, {c}]\nstiffness = [{}, 9e4, 5e4]\ndamping = [60.0, 90.0, 50.0]\n",
            4e4 + 1e4 * k as f64
        );
    }
    for (i, (x, y, z, dir)) in rotors.iter().enumerate() {
        t += &format!(
            "[[rotor]]\nmass = {}\nradius = 0.04\nposition = [{x}, {y}, {z}]\ndirection = {dir}\ninertia = 0.005\nshaft_damping = 0.003\nmotor = \"m{i}\"\ninitial_angle = {}\n",
            6.0 + i as f64,
            0.7 * i as f64
        );
    }
    for i in 0..rotors.len() {
        t += &format!("[[motor]]\nname = \"m{i}\"\n{MOTOR}[[schedule]]\nt = 0.0\nmotor = \"m{i}\"\naction = \"on\"\n");
    }
    t
}

fn model(text: &str) -> Model {
    Spec::from_toml(text)
        .unwrap()
        .validate()
        .unwrap_or_else(|e| panic!("{e}"))
}

fn errors(text: &str) -> Vec<String> {
    match Spec::from_toml(text).unwrap().validate() {
        Err(Error::Invalid(e)) => e.iter().map(|e| e.to_string()).collect(),
        other => panic!("expected validation errors, got {other:?}"),
    }
}

const ALL: &str = "[\"x\", \"y\", \"z\", \"psi\", \"theta\", \"rz\"]";

/// The coupling between rotor i's speed and body velocity j, from the velocity of the eccentric
/// mass at p_m = p + r (cos b, sin b, 0): m (dv/dphid) . (dv/dqd_j) plus the rotor's own spin
/// inertia j_0 s on rz (its absolute rate is s phid + rzd).
fn coupling_from_velocity(m: &Model, i: usize, phi: f64) -> [f64; 6] {
    let r = &m.machine().rotors()[i];
    let (s, beta) = (r.direction, r.direction * phi);
    let pm = [
        r.position[0] + r.radius * beta.cos(),
        r.position[1] + r.radius * beta.sin(),
        r.position[2],
    ];
    let dv_dphi = [-s * r.radius * beta.sin(), s * r.radius * beta.cos(), 0.0];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let unit = |k: usize| {
        let mut e = [0.0; 3];
        e[k] = 1.0;
        e
    };
    let mut out = [0.0; 6];
    for (j, o) in out.iter_mut().enumerate() {
        let dv_dq = if j < 3 {
            unit(j)
        } else {
            cross(unit(j - 3), pm)
        };
        *o = r.mass * (0..3).map(|k| dv_dphi[k] * dv_dq[k]).sum::<f64>();
    }
    out[5] += s * r.inertia;
    out
}

#[test]
fn general_assembly_equals_the_velocity_derivation_and_the_cholesky_solve() {
    let rotors = [
        (0.3, 0.1, 0.25, 1),
        (-0.3, 0.05, -0.2, -1),
        (0.1, -0.2, 0.0, 1),
    ];
    let mut rng = Lcg(11);
    for dofs in [
        ALL,
        "[\"x\", \"y\", \"rz\"]",
        "[\"y\", \"z\", \"theta\"]",
        "[\"x\", \"y\", \"psi\", \"theta\"]",
    ] {
        for n in 1..=3 {
            let m = model(&corner_machine(dofs, &rotors[..n], ""));
            let d = Dynamics::with_energy(&m, false);
            let l = &d.layout;
            let mut ws = d.workspace();
            let on = vec![true; n];
            for _ in 0..10 {
                let mut y: Vec<f64> = (0..l.len).map(|_| 1e-3 * rng.next()).collect();
                for i in 0..n {
                    y[l.phi(i)] = 20.0 * rng.next();
                    y[l.omega(i)] = 90.0 + 5.0 * rng.next();
                }
                for states in &l.motor_states {
                    for k in states.clone() {
                        y[k] = rng.next();
                    }
                }
                // The assembled mass matrix: body block and couplings, independently.
                let mass = d.mass_matrix(&y);
                let nn = l.nb + n;
                let mb = m.machine().body_mass_matrix();
                for (r, &dr) in l.dof_index.iter().enumerate() {
                    for (c, &dc) in l.dof_index.iter().enumerate() {
                        assert_eq!(mass[r * nn + c], mb[dr][dc]);
                    }
                    for i in 0..n {
                        let b = coupling_from_velocity(&m, i, y[l.phi(i)]);
                        let got = mass[r * nn + l.nb + i];
                        assert!(
                            (got - b[dr]).abs() < 1e-12 * (1.0 + b[dr].abs()),
                            "{dofs}, rotor {i}, dof {dr}: {got} vs {}",
                            b[dr]
                        );
                    }
                }
                // The generalized forces, independently: -C qd - K q + the centrifugal forces
                // at the rotor centres mapped by T_p^T; then M a = F by Cholesky.
                let (k6, c6) = (
                    m.machine().body().stiffness_matrix(),
                    m.machine().body().damping_matrix(),
                );
                let mut f = vec![0.0; nn];
                for (r, &dr) in l.dof_index.iter().enumerate() {
                    for (c, &dc) in l.dof_index.iter().enumerate() {
                        f[r] -= k6[dr][dc] * y[l.q(c)] + c6[dr][dc] * y[l.qd(c)];
                    }
                    for (i, rot) in m.machine().rotors().iter().enumerate() {
                        let beta = rot.direction * y[l.phi(i)];
                        let w = y[l.omega(i)];
                        let force = [beta.cos(), beta.sin(), 0.0]
                            .map(|v| rot.mass * rot.radius * w * w * v);
                        let t = point_map(&rot.position);
                        f[r] += (0..3).map(|a| t[a][dr] * force[a]).sum::<f64>();
                    }
                }
                d.motor_outputs(&on, &y, &mut ws);
                for (i, rot) in m.machine().rotors().iter().enumerate() {
                    let w = y[l.omega(i)];
                    f[l.nb + i] = ws.motor_out[rot.motor].torque - rot.shaft_damping * w;
                }
                let mut mm = mass.clone();
                cholesky_solve(&mut mm, &mut f, nn);
                let mut dy = vec![0.0; l.len];
                d.rhs(&on, &y, &mut dy, &mut ws);
                let fast: Vec<f64> = (0..l.nb)
                    .map(|j| dy[l.qd(j)])
                    .chain((0..n).map(|i| dy[l.omega(i)]))
                    .collect();
                for k in 0..nn {
                    assert!(
                        (fast[k] - f[k]).abs() < 1e-9 * f[k].abs().max(1.0),
                        "{dofs}, {n} rotors, acceleration {k}: {} vs {}",
                        fast[k],
                        f[k]
                    );
                }
            }
        }
    }
}

#[test]
fn corner_springs_assemble_to_the_closed_form_stiffness() {
    // A single spring k = (kx, ky, kz) at p: K = T^T diag(k) T. Check entries by hand.
    let text = corner_machine(ALL, &[(0.0, 0.0, 0.0, 1)], "");
    let m = model(&text);
    let k = m.machine().body().stiffness_matrix();
    let springs = &m.machine().body().supports;
    let sum = |f: &dyn Fn(&vibrosync::model::Support) -> f64| springs.iter().map(f).sum::<f64>();
    // x row: kx (x + c theta - b rz).
    assert!((k[0][0] - sum(&|s| s.stiffness[0])).abs() < 1e-6);
    assert!((k[0][4] - sum(&|s| s.stiffness[0] * s.position[2])).abs() < 1e-6);
    assert!((k[0][5] + sum(&|s| s.stiffness[0] * s.position[1])).abs() < 1e-6);
    // rz about z: kx b^2 + ky a^2.
    let krz =
        sum(&|s| s.stiffness[0] * s.position[1].powi(2) + s.stiffness[1] * s.position[0].powi(2));
    assert!((k[5][5] - krz).abs() < 1e-6 * krz);
    // psi-theta: from z springs, -kz a b.
    let kpt = sum(&|s| -s.stiffness[2] * s.position[0] * s.position[1]);
    assert!((k[3][4] - kpt).abs() < 1e-6 * (1.0 + kpt.abs()));
    // Symmetric and positive definite on all six DOFs.
    for (r, row) in k.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            assert_eq!(*v, k[c][r]);
        }
    }
    assert!(vibrosync::linalg::cholesky(k.as_flattened(), 6, 1e-12).is_some());
}

#[test]
fn modes_of_a_symmetric_body_on_four_springs_are_the_closed_forms() {
    // Springs at the height of G, symmetric in x and z, identical; diagonal inertia; a small
    // rotor at G (no first moment): x, y, z, psi, theta, rz decouple.
    let (kx, ky, kz) = (3e4, 8e4, 2e4);
    let (a, c) = (0.5, 0.3);
    let mut t = "name = \"box\"\nduration = 1.0\n[body]\nmass = 200.0\ndofs = [\"x\", \"y\", \"z\", \"psi\", \"theta\", \"rz\"]\n[body.inertia]\npsi = 20.0\ntheta = 30.0\nrz = 25.0\n".to_string();
    for (sa, sc) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
        t += &format!(
            "[[support]]\nposition = [{}, 0.0, {}]\nstiffness = [{kx}, {ky}, {kz}]\n",
            sa * a,
            sc * c
        );
    }
    t += &format!("[[rotor]]\nmass = 1.0\nradius = 0.01\ninertia = 0.001\nmotor = \"m\"\n[[motor]]\nname = \"m\"\n{MOTOR}");
    t += "[[schedule]]\nt = 0.0\nmotor = \"m\"\naction = \"on\"\n";
    let m = model(&t);
    let modes = m.machine().modes();
    let hz = |k: f64, inertia: f64| (k / inertia).sqrt() / (2.0 * std::f64::consts::PI);
    let mut expected = [
        hz(4.0 * kx, 200.0),
        hz(4.0 * ky, 200.0),
        hz(4.0 * kz, 200.0),
        hz(4.0 * ky * c * c, 20.0),
        hz(4.0 * (kx * c * c + kz * a * a), 30.0),
        hz(4.0 * ky * a * a, 25.0),
    ];
    expected.sort_by(f64::total_cmp);
    assert_eq!(modes.len(), 6);
    for (mode, e) in modes.iter().zip(expected) {
        assert!(
            (mode.frequency_hz - e).abs() < 1e-9 * e,
            "{} Hz vs {e} Hz ({})",
            mode.frequency_hz,
            mode.describe()
        );
        // Each mode is one DOF alone.
        let big = mode.shape.iter().filter(|(_, v)| v.abs() > 1e-9).count();
        assert_eq!(big, 1, "{}", mode.describe());
    }
}

#[test]
fn energy_closes_on_a_six_dof_machine_with_corner_springs() {
    let text = corner_machine(ALL, &[(0.3, 0.1, 0.25, 1), (-0.3, 0.05, -0.2, -1)], "");
    let m = model(&text);
    let r = simulate(&m).unwrap();
    let e = r.energy;
    assert!(e.electrical_input_j > 100.0);
    assert!(
        e.relative_closure_error < 1e-6,
        "closure {:e}",
        e.relative_closure_error
    );
    assert!(e.mechanical_closure_error_j.abs() < 1e-6 * e.motor_shaft_work_j);
    assert!(e.support_damping_j > 0.0);
}

#[test]
fn a_rotor_on_a_free_body_moves_it_by_m_r_over_m() {
    // No springs, no damping, rotor at G: the centre of mass of body and eccentric mass stays
    // where it started, q + (m r / M)(cos b, sin b) = (m r / M)(1, 0), so the body circles with
    // amplitude m r / M (M includes m) at any speed; and the angular momentum about z,
    // J_rz rzd + s J_0 phid, stays zero: the body turns back as the rotor spins up.
    let text = format!(
        "name = \"free\"\nduration = 4.0\nsample_rate = 2000.0\n[body]\nmass = 50.0\ndofs = [\"x\", \"y\", \"rz\"]\n\
         [body.inertia]\nrz = 5.0\n[body.stiffness]\nx = 0.0\ny = 0.0\nrz = 0.0\n\
         [[rotor]]\nmass = 2.0\nradius = 0.05\ninertia = 0.002\nmotor = \"m\"\n[[motor]]\nname = \"m\"\n{MOTOR}\
         [[schedule]]\nt = 0.0\nmotor = \"m\"\naction = \"on\"\n[solver]\nrtol = 1e-11\n"
    );
    let m = model(&text);
    let r = simulate(&m).unwrap();
    let tr = &r.trajectory;
    let a = 2.0 * 0.05 / 50.0;
    let j0 = m.machine().rotors()[0].total_inertia();
    let mut max_speed = 0.0f64;
    for s in (0..tr.len()).step_by(37) {
        let radius = ((tr.q[s][0] - a).powi(2) + tr.q[s][1].powi(2)).sqrt();
        assert!(
            (radius - a).abs() < 1e-7 * a,
            "t {}: {radius} vs m r / M = {a}",
            tr.t[s]
        );
        let momentum = 5.0 * tr.q[s][5] + j0 * tr.phi(s, 0);
        assert!(
            momentum.abs() < 1e-7 * j0 * tr.phi(s, 0).abs().max(1.0),
            "t {}: J_rz rz + J_0 phi = {momentum}",
            tr.t[s]
        );
        max_speed = max_speed.max(tr.omega(s, 0));
    }
    assert!(max_speed > 80.0, "the rotor ran up to {max_speed} rad/s");
}

#[test]
fn point_displacement_is_the_linearized_rigid_rotation() {
    let q = [1e-3, -2e-3, 5e-4, 2e-6, -3e-6, 4e-6];
    let p = [0.4, -0.3, 0.7];
    let u = point_displacement(&q, &p);
    // R p - p for the rotation vector (psi, theta, rz), to first order: omega x p.
    let w = [q[3], q[4], q[5]];
    let wxp = [
        w[1] * p[2] - w[2] * p[1],
        w[2] * p[0] - w[0] * p[2],
        w[0] * p[1] - w[1] * p[0],
    ];
    let t = point_map(&p);
    for k in 0..3 {
        assert!((u[k] - (q[k] + wxp[k])).abs() < 1e-18);
        let via_map: f64 = (0..6).map(|j| t[k][j] * q[j]).sum();
        assert!((u[k] - via_map).abs() < 1e-18);
    }
}

#[test]
fn paper_dofs_keep_their_names_and_order() {
    let names: Vec<&str> = Dof::ALL.iter().map(|d| d.name()).collect();
    assert_eq!(names, ["x", "y", "z", "psi", "theta", "rz"]);
    let m = vibrosync::scenarios::builtin("paper-fig9")
        .unwrap()
        .validate()
        .unwrap();
    let dofs: Vec<&str> = m.machine().body().dofs.iter().map(|d| d.name()).collect();
    assert_eq!(dofs, ["x", "y", "psi", "theta"]);
}

#[test]
fn supports_that_leave_a_dof_free_are_refused_with_the_free_direction() {
    // All four springs vertical only: x, z and rz are free.
    let mut t = "name = \"loose\"\nduration = 1.0\n[body]\nmass = 200.0\ndofs = [\"x\", \"y\", \"rz\"]\n[body.inertia]\nrz = 25.0\n".to_string();
    for a in [0.5, -0.5] {
        t += &format!("[[support]]\nposition = [{a}, 0.0, 0.0]\nstiffness = [0.0, 8e4, 0.0]\n");
    }
    t += &format!("[[rotor]]\nmass = 1.0\nradius = 0.01\ninertia = 0.001\nmotor = \"m\"\n[[motor]]\nname = \"m\"\n{MOTOR}");
    let e = errors(&t);
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].starts_with("support: the supports leave the body free along x"),
        "{}",
        e[0]
    );
    assert!(e[0].contains("positive definite"), "{}", e[0]);
}

#[test]
fn an_indefinite_inertia_tensor_is_refused() {
    let text = corner_machine(ALL, &[(0.0, 0.0, 0.3, 1)], "").replace("xy = 1.5", "xy = 50.0");
    let e = errors(&text);
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].starts_with("body.inertia: the body mass matrix"),
        "{}",
        e[0]
    );
    assert!(e[0].contains("must be positive definite on the active DOFs"));
}

#[test]
fn rotors_on_top_of_each_other_are_refused() {
    let text = corner_machine(ALL, &[(0.2, 0.0, 0.1, 1), (0.2, 0.0, 0.1, -1)], "");
    let e = errors(&text);
    assert_eq!(
        e,
        ["rotor[1].position: lies on top of rotor[0] (centres 0.000e0 m apart, at least 0.001 m required), got [0.2, 0.0, 0.1]"]
    );
}

#[test]
fn more_rotors_than_supported_are_refused() {
    let many: Vec<(f64, f64, f64, i32)> = (0..65)
        .map(|i| (0.0, 0.0, -0.32 + 0.01 * i as f64, 1))
        .collect();
    let e = errors(&corner_machine(ALL, &many, ""));
    assert!(
        e.contains(&"rotor: at most 64 rotors are supported, got 65 [[rotor]] tables".to_string()),
        "{e:?}"
    );
}

#[test]
fn the_rz_inertia_must_hold_the_rotors_spin_and_offsets() {
    // J_rz = 0.5 kg m^2 with a 6 kg mass at 0.4 m from the z axis (share 0.96 + J_0).
    let text = corner_machine(ALL, &[(0.4, 0.0, 0.0, 1)], "").replace("rz = 45.0", "rz = 0.5");
    let e = errors(&text);
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].starts_with(
            "body.inertia.rz: must exceed sum [m_i (x_i^2 + y_i^2) + J_0i] = 0.974600 kg m^2"
        ),
        "{}",
        e[0]
    );
}
