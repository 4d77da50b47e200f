//! The fast path of the right-hand side and of `bench`: the block-eliminated mass-matrix solve
//! against a Cholesky solve of the assembled matrix, machines of 1..10 rotors (compile-time and
//! run-time scratch), the fast setting's accuracy against a tight reference, and the
//! benchmark's determinism. (The folded motor kernel against the reference dq equations is
//! tested with the motor, in `motor::induction`.)

use vibrosync::bench::{self, BenchSettings, FAST_MAX_STEP, FAST_METHOD, FAST_RTOL};
use vibrosync::dynamics::{cholesky_solve, Dynamics};
use vibrosync::model::SolverOptions;
use vibrosync::scenarios::builtin;
use vibrosync::simulate::StateRecord;
use vibrosync::Model;

mod common;
use common::Lcg;

/// paper-fig9 with `n` rotors, each with its own motor, spread along the axis (and off the
/// axis, so that every coupling term of the body mass matrix is present), unequal masses.
fn machine(n: usize, dofs: &str) -> Model {
    let mut text = String::from(
        "name = \"n-rotors\"\nduration = 2.0\nsample_rate = 1000.0\n[body]\nmass = 230.0\n",
    );
    text += &format!("dofs = {dofs}\n");
    text += "[body.inertia]\npsi = 67.0\ntheta = 60.0\n[body.stiffness]\nx = 160e3\ny = 150e3\npsi = 47e3\ntheta = 45e3\n";
    text += "[body.damping]\nx = 270.0\ny = 260.0\npsi = 79.0\ntheta = 75.0\n";
    for i in 0..n {
        let z = if n == 1 {
            0.3
        } else {
            -0.6 + 1.2 * i as f64 / (n - 1) as f64
        };
        let dir = if i % 3 == 2 { -1 } else { 1 };
        text += &format!(
            "[[rotor]]\nmass = {}\nradius = 0.042\nposition = [{}, {}, {z}]\ndirection = {dir}\ninertia = 0.005\nshaft_damping = 0.003473\nfriction_torque = {}\nmotor = \"m{i}\"\n",
            7.6 * (1.0 + 0.05 * i as f64),
            0.01 * i as f64,
            -0.02 * i as f64,
            if i == 1 { 0.3 } else { 0.0 },
        );
    }
    for i in 0..n {
        text += &format!(
            "[[motor]]\nname = \"m{i}\"\nmodel = \"{}\"\nrs = 22.89\nrr = 13.34\nls = 0.873\nlr = 0.875\nlm = 0.830\npole_pairs = 3\nvoltage_rms = 198.0\nfrequency = 45.0\n",
            if i == 2 { "quasi-static" } else { "dynamic" }
        );
        text += &format!("[[schedule]]\nt = 0.0\nmotor = \"m{i}\"\naction = \"on\"\n");
    }
    vibrosync::Spec::from_toml(&text)
        .unwrap()
        .validate()
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn block_elimination_equals_the_cholesky_solve_of_the_assembled_matrix() {
    let mut rng = Lcg(7);
    for n in [1, 2, 3, 5, 8, 9, 10] {
        for dofs in [
            "[\"x\", \"y\", \"psi\", \"theta\"]",
            "[\"y\", \"theta\"]",
            "[\"psi\"]",
        ] {
            let model = machine(n, dofs);
            let d = Dynamics::with_energy(&model, false);
            let l = &d.layout;
            let mut ws = d.workspace();
            let on: Vec<bool> = (0..n).map(|k| k % 4 != 3).collect();
            for _ in 0..20 {
                let mut y: Vec<f64> = (0..l.len).map(|_| rng.next()).collect();
                for i in 0..n {
                    y[l.phi(i)] = 50.0 * rng.next();
                    y[l.omega(i)] = 90.0 + 10.0 * rng.next();
                }
                let mut dy = vec![0.0; l.len];
                d.rhs(&on, &y, &mut dy, &mut ws);
                // Reference: the generalized forces F computed here independently of the fast
                // path (checked against M a_fast, which must reproduce them), then M a = F
                // solved by Cholesky with M assembled; compare a.
                let m = d.mass_matrix(&y);
                let nn = l.nb + n;
                let a_fast: Vec<f64> = (0..l.nb)
                    .map(|j| dy[l.qd(j)])
                    .chain((0..n).map(|i| dy[l.omega(i)]))
                    .collect();
                let mut f: Vec<f64> = (0..nn)
                    .map(|r| (0..nn).map(|c| m[r * nn + c] * a_fast[c]).sum())
                    .collect();
                // The forces themselves, independently: F_q = -C qd - K q + centrifugal,
                // F_phi = T - f w - friction (gravity is off).
                for (j, &dof) in l.dof_index.iter().enumerate() {
                    let mut fq = -model.machine().body().damping[dof] * y[l.qd(j)]
                        - model.machine().body().stiffness[dof] * y[l.q(j)];
                    for (i, r) in model.machine().rotors().iter().enumerate() {
                        let beta = r.direction * y[l.phi(i)];
                        let w = y[l.omega(i)];
                        let c = r.mass * r.radius * w * w;
                        let [ax, by, cz] = r.position;
                        // (x, y, z, psi, theta, rz): the force c (cos, sin, 0) at the rotor
                        // centre and its moment p x F about G.
                        fq += [
                            c * beta.cos(),
                            c * beta.sin(),
                            0.0,
                            -c * cz * beta.sin(),
                            c * cz * beta.cos(),
                            c * (ax * beta.sin() - by * beta.cos()),
                        ][dof];
                    }
                    assert!(
                        (fq - f[j]).abs() <= 1e-9 * fq.abs().max(1.0),
                        "{n} rotors {dofs}: body force {j}: {fq} vs {}",
                        f[j]
                    );
                    f[j] = fq;
                }
                // Rotor rows, independently: T_e (reference motor equations) - f w - friction.
                d.motor_outputs(&on, &y, &mut ws);
                for (i, r) in model.machine().rotors().iter().enumerate() {
                    let w = y[l.omega(i)];
                    let fr = ws.motor_out[r.motor].torque - r.shaft_damping * w - r.friction(w);
                    assert!(
                        (fr - f[l.nb + i]).abs() <= 1e-9 * fr.abs().max(1.0),
                        "{n} rotors {dofs}: rotor force {i}: {fr} vs {}",
                        f[l.nb + i]
                    );
                    f[l.nb + i] = fr;
                }
                let mut mm = m.clone();
                cholesky_solve(&mut mm, &mut f, nn);
                for k in 0..nn {
                    assert!(
                        (f[k] - a_fast[k]).abs() <= 1e-10 * a_fast[k].abs().max(1.0),
                        "{n} rotors {dofs}: acceleration {k}: {} vs {}",
                        f[k],
                        a_fast[k]
                    );
                }
            }
        }
    }
}

#[test]
fn the_physical_state_runs_exactly_like_the_state_with_energy_accumulators() {
    // The accumulators do not feed back; without them the error norm changes slightly (fewer
    // components), so the comparison is at the tolerance, not bitwise.
    let model = builtin("paper-fig9").unwrap().validate().unwrap();
    let lean = Dynamics::with_energy(&model, false);
    let full = Dynamics::new(&model);
    let solver = SolverOptions {
        method: FAST_METHOD,
        rtol: 1e-8,
        max_step: FAST_MAX_STEP,
        ..*model.run().solver()
    };
    let (mut a, mut b) = (StateRecord::default(), StateRecord::default());
    bench::run_once(&lean, &solver, &mut a).unwrap();
    bench::run_once(&full, &solver, &mut b).unwrap();
    assert_eq!(a.t, b.t);
    let (wa, wb) = (bench::windows_of(&lean, &a), bench::windows_of(&full, &b));
    let (ds, dp) = bench::deviation(&wa, &wb);
    assert!(ds < 1e-5 && dp < 1e-5, "speed {ds} r/min, phase {dp} deg");
}

#[test]
fn the_fast_setting_meets_the_accuracy_goal_on_both_paper_scenarios() {
    for name in ["paper-fig9", "paper-fig10"] {
        let model = builtin(name).unwrap().validate().unwrap();
        let r = bench::bench(
            name,
            &model,
            &BenchSettings {
                repeat: 1,
                ..BenchSettings::default()
            },
        )
        .unwrap();
        assert_eq!(r.rtol, FAST_RTOL);
        assert_eq!(r.states, 20);
        assert_eq!(r.samples, 40_001);
        assert_eq!(r.accuracy.reference_rtol, FAST_RTOL / 1000.0);
        println!(
            "{name}: {} RHS, {} steps, {} rejected; speeds {:.2e} r/min, phases {:.2e} deg",
            r.rhs_evaluations, r.steps, r.rejected, r.accuracy.speed_rpm, r.accuracy.phase_deg
        );
        assert!(
            r.accuracy.speed_rpm <= 1e-3 && r.accuracy.phase_deg <= 1e-3,
            "{name}: {:?}",
            r.accuracy
        );
        // The phases that count are those of synchronized windows, and there are some.
        assert!(r
            .reference_windows
            .iter()
            .any(|w| w.synchronized == Some(true)));
        // The accuracy is measured, not assumed: a loose setting is caught.
        let loose = bench::measure(
            name,
            &model,
            &BenchSettings {
                rtol: 1e-2,
                repeat: 1,
                ..BenchSettings::default()
            },
            &r.reference_windows,
            r.accuracy.reference_rtol,
        )
        .unwrap();
        assert!(
            loose.accuracy.max > 1e-3,
            "{name}: rtol 1e-2 is not within 1e-3 ({:?})",
            loose.accuracy
        );
    }
}

#[test]
fn benchmark_runs_are_deterministic() {
    let model = builtin("paper-fig10").unwrap().validate().unwrap();
    let s = BenchSettings {
        repeat: 2,
        ..BenchSettings::default()
    };
    let a = bench::bench("paper-fig10", &model, &s).unwrap();
    let b = bench::bench("paper-fig10", &model, &s).unwrap();
    assert_eq!(a.windows, b.windows);
    assert_eq!(
        (a.rhs_evaluations, a.steps, a.rejected),
        (b.rhs_evaluations, b.steps, b.rejected)
    );
}

#[test]
fn bad_benchmark_settings_are_errors_that_name_the_setting() {
    let model = builtin("paper-fig9").unwrap().validate().unwrap();
    let bad = BenchSettings {
        repeat: 0,
        rtol: -1.0,
        max_step: f64::NAN,
        ..BenchSettings::default()
    };
    let e = bench::bench("paper-fig9", &model, &bad)
        .unwrap_err()
        .to_string();
    for needle in [
        "repeat: must lie within [1, 100000], got 0",
        "rtol: must lie within [1e-14, 1e-2], got -1",
        "max_step: must be >= 1e-5 s, got NaN",
    ] {
        assert!(e.contains(needle), "{needle:?} not in {e:?}");
    }
}

#[test]
fn a_replaced_body_mass_matrix_must_fit_and_be_positive_definite() {
    let model = machine(2, "[\"x\", \"y\", \"psi\", \"theta\"]");
    let mut d = Dynamics::new(&model);
    let before = d.body_mass().to_vec();
    assert!(d.set_body_mass(vec![1.0; 3]).is_err());
    // Symmetric but indefinite (a negative mass on the diagonal).
    let mut m = before.clone();
    m[0] = -m[0];
    assert!(d.set_body_mass(m).is_err());
    // Not symmetric.
    let mut m = before.clone();
    m[1] += 1.0;
    assert!(d.set_body_mass(m).is_err());
    assert_eq!(
        d.body_mass(),
        &before[..],
        "a refused matrix changes nothing"
    );
    // The diagonal part alone is accepted.
    let nb = d.layout.nb;
    let diag: Vec<f64> = (0..nb * nb)
        .map(|k| if k / nb == k % nb { before[k] } else { 0.0 })
        .collect();
    d.set_body_mass(diag.clone()).unwrap();
    assert_eq!(d.body_mass(), &diag[..]);
}

#[test]
fn the_kernel_of_the_papers_shape_gives_the_general_kernels_bits() {
    let mut rng = Lcg(11);
    let fig9 = builtin("paper-fig9").unwrap().validate().unwrap();
    // Unequal rotors with gravity: every term the kernel has.
    let mut spec = builtin("paper-fig9").unwrap();
    spec.gravity = Some(9.81);
    spec.rotors[1].mass = 5.0;
    let unequal = spec.validate().unwrap();
    for (model, energy) in [
        (&fig9, false),
        (&unequal, false),
        (&fig9, true),
        (&unequal, true),
    ] {
        let fast = Dynamics::with_energy(model, energy);
        assert!(fast.specialized(), "{}", model.name());
        let general = Dynamics::with_energy(model, energy).without_specialized_kernels();
        assert!(!general.specialized());
        let l = &fast.layout;
        let (mut wa, mut wb) = (fast.workspace(), general.workspace());
        for on in [[true, true], [true, false], [false, true]] {
            for _ in 0..50 {
                let mut y: Vec<f64> = (0..l.len).map(|_| rng.next() - 0.5).collect();
                for i in 0..2 {
                    y[l.phi(i)] = 200.0 * rng.next();
                    y[l.omega(i)] = 100.0 * rng.next();
                }
                let (mut a, mut b) = (vec![0.0; l.len], vec![0.0; l.len]);
                fast.rhs(&on, &y, &mut a, &mut wa);
                general.rhs(&on, &y, &mut b, &mut wb);
                let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "{}: {a:?} against {b:?}", model.name());
            }
        }
        // A whole run: the same samples.
        let solver = SolverOptions {
            method: FAST_METHOD,
            rtol: FAST_RTOL,
            max_step: FAST_MAX_STEP,
            ..*model.run().solver()
        };
        let (mut ra, mut rb) = (StateRecord::default(), StateRecord::default());
        bench::run_once(&fast, &solver, &mut ra).unwrap();
        bench::run_once(&general, &solver, &mut rb).unwrap();
        assert!(ra
            .y
            .iter()
            .zip(&rb.y)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    // Not for a machine with friction.
    assert!(
        !Dynamics::with_energy(&machine(2, "[\"x\", \"y\", \"psi\", \"theta\"]"), false)
            .specialized()
    );
}
