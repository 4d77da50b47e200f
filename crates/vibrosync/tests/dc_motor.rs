//! The DC motor kind (`kind = "dc"`): its steady speed against shaft damping and its steady
//! torque-speed curve against the time domain, switch-off (armature opened, rotor coasting),
//! the energy balance of a whole run, the averaged theory against the simulation, and the
//! scenario fields with their errors. The machine is `tests/data/dc-motors.toml`: paper-fig9's
//! rig with two DC motors.

use vibrosync::analysis::analyze_windows;
use vibrosync::motor::{DcParams, Kind, MotorModel, MotorParams};
use vibrosync::simulate::simulate;
use vibrosync::theory::{self, Options};
use vibrosync::units::wrap_pm180;
use vibrosync::{Error, Model, Spec};

const DC_RIG: &str = include_str!("data/dc-motors.toml");

fn rig() -> Spec {
    Spec::from_toml(DC_RIG).expect("the DC scenario parses")
}

fn dc(model: &Model, k: usize) -> DcParams {
    match model.machine().motors()[k].params {
        MotorParams::Dc(p) => p,
        other => panic!("motor {k} is not a DC motor: {other:?}"),
    }
}

/// One rotor of the rig on a fixed body (no body DOFs, so no vibration load), its DC motor on
/// from t = 0, shaft damping `f`, friction torque `tf`.
fn single_rotor(f: f64, tf: f64, duration: f64) -> Spec {
    let mut spec = rig();
    spec.body.dofs = Some(vec![]);
    spec.rotors.truncate(1);
    spec.motors.truncate(1);
    spec.schedule.truncate(1);
    spec.points.clear();
    spec.rotors[0].shaft_damping = Some(f);
    spec.rotors[0].friction_torque = Some(tf);
    spec.duration = duration;
    spec
}

#[test]
fn steady_speed_against_shaft_damping_is_the_closed_form() {
    // k i = f omega and L di/dt = U - R i - k omega = 0 give omega = k U / (k^2 + R f).
    for model_name in ["dynamic", "quasi-static"] {
        for f in [0.003473, 0.05, 0.5] {
            let mut spec = single_rotor(f, 0.0, 3.0);
            spec.motors[0].model = Some(model_name.into());
            let model = spec.validate().unwrap();
            let p = dc(&model, 0);
            let exact = p.torque_constant * p.voltage
                / (p.torque_constant.powi(2) + p.armature_resistance * f);
            assert_eq!(p.steady_speed_with_damping(f), exact);
            let r = simulate(&model).unwrap();
            let tr = &r.trajectory;
            let last = tr.len() - 1;
            let w = tr.omega(last, 0);
            assert!(
                (w - exact).abs() < 1e-9 * exact,
                "{model_name}, f = {f}: {w} vs closed form {exact}"
            );
            // The torque balances the damping, the current is f omega / k.
            assert!((tr.torque(last, 0) - f * w).abs() < 1e-9 * f * w);
            let i = f * w / p.torque_constant;
            assert!((tr.current(last, 0) - i).abs() < 1e-9 * i);
        }
    }
}

#[test]
fn the_steady_curve_is_the_time_domain_steady_state() {
    // Loads from shaft damping and friction move the operating point along the curve: the
    // settled (omega, T_e) of each run lies on T(omega) = k (U - k omega) / R, and the kind's
    // steady state (the quasi-static model) gives the settled current and powers.
    let mut points = vec![];
    for (f, tf) in [(0.0, 0.2), (0.01, 0.5), (0.05, 1.0), (0.2, 2.0)] {
        let model = single_rotor(f, tf, 3.0).validate().unwrap();
        let params = model.machine().motors()[0].params;
        let r = simulate(&model).unwrap();
        let tr = &r.trajectory;
        let last = tr.len() - 1;
        let (w, t) = (tr.omega(last, 0), tr.torque(last, 0));
        let load = f * w + model.machine().rotors()[0].friction(w);
        assert!(
            (t - load).abs() < 1e-9 * load,
            "settled: T_e {t} vs load {load}"
        );
        let ss = params.steady_state(w);
        assert!(
            (t - params.steady_torque(w)).abs() < 1e-9 * t,
            "{t} vs {}",
            ss.torque
        );
        assert!((tr.current(last, 0) - ss.current_rms).abs() < 1e-9 * ss.current_rms);
        points.push(w);
    }
    // More load, lower speed, all below the no-load speed U / k.
    let p = dc(&single_rotor(0.0, 0.0, 1.0).validate().unwrap(), 0);
    assert!(points.windows(2).all(|w| w[1] < w[0]));
    assert!(points[0] < p.no_load_speed());
}

#[test]
fn switching_off_opens_the_armature_and_the_rotor_coasts() {
    // On at 0 s, off at 2 s: the current drops to zero at once, the magnetic energy L i^2 / 2
    // is the switching loss, and the rotor coasts, J_0 dw/dt = -f w.
    let f = 0.05;
    let mut spec = single_rotor(f, 0.0, 4.0);
    spec.schedule.push(vibrosync::spec::SwitchSpec {
        t: 2.0,
        motor: "motor1".into(),
        action: "off".into(),
    });
    let model = spec.validate().unwrap();
    let p = dc(&model, 0);
    let r = simulate(&model).unwrap();
    let tr = &r.trajectory;
    let s_off = tr.t.iter().position(|&t| t >= 2.0).unwrap();
    assert_eq!(tr.t[s_off], 2.0);
    let w_off = tr.omega(s_off, 0);
    let i_off = tr.current(s_off - 1, 0);
    let i_settled = f * p.steady_speed_with_damping(f) / p.torque_constant;
    assert!((i_off - i_settled).abs() < 1e-9 * i_settled);
    let released = 0.5 * p.armature_inductance * i_settled * i_settled;
    assert!(
        (r.energy.switching_loss_j - released).abs() < 1e-9 * released,
        "switching loss {} vs L i^2 / 2 = {released}",
        r.energy.switching_loss_j
    );
    let j0 = model.machine().rotors()[0].total_inertia();
    for s in s_off..tr.len() {
        assert_eq!((tr.current(s, 0), tr.torque(s, 0)), (0.0, 0.0));
        let exact = w_off * (-f * (tr.t[s] - 2.0) / j0).exp();
        assert!(
            (tr.omega(s, 0) - exact).abs() < 1e-7 * w_off,
            "t {}: {} vs {exact}",
            tr.t[s],
            tr.omega(s, 0)
        );
    }
    assert!(r.energy.relative_closure_error < 1e-9);
}

#[test]
fn energy_balance_of_a_run_with_dc_motors_closes() {
    // The whole rig: run-up, both motors on, motor 2 off at 30 s (as paper-fig9, whose
    // induction motors close to ~4e-11 of the input; energy_balance_of_paper_fig9_closes).
    let model = rig().validate().unwrap();
    let r = simulate(&model).unwrap();
    let e = r.energy;
    assert!(e.electrical_input_j > 1000.0);
    assert!(
        e.relative_closure_error < 1e-9,
        "closure {:e}",
        e.relative_closure_error
    );
    eprintln!("relative closure error {:e}", e.relative_closure_error);
    assert!(e.mechanical_closure_error_j.abs() < 1e-6 * e.motor_shaft_work_j);
    // Switching motor 2 off releases L i^2 / 2 of its armature current just before.
    let tr = &r.trajectory;
    let s = tr.t.iter().position(|&t| t >= 30.0).unwrap() - 1;
    let p = dc(&model, 1);
    let i = tr.current(s, 1);
    let released = 0.5 * p.armature_inductance * i * i;
    assert!(
        (e.switching_loss_j - released).abs() < 2e-3 * released,
        "{} vs {released} (current sampled 1 ms before the switch-off)",
        e.switching_loss_j
    );
    for v in [e.copper_loss_j, e.shaft_damping_j, e.support_damping_j] {
        assert!(v > 0.0);
    }
}

#[test]
fn dynamic_and_quasi_static_dc_motors_reach_the_same_synchronous_state() {
    let dynamic = rig().validate().unwrap();
    let mut spec = rig();
    for m in &mut spec.motors {
        m.armature_inductance = Some(0.0);
    }
    let quasi = spec.validate().unwrap();
    assert!(quasi
        .machine()
        .motors()
        .iter()
        .all(|m| m.model == MotorModel::QuasiStatic));
    let wd = analyze_windows(&dynamic, &simulate(&dynamic).unwrap().trajectory);
    let wq = analyze_windows(&quasi, &simulate(&quasi).unwrap().trajectory);
    for k in [1, 2] {
        assert_eq!(
            (wd[k].synchronized, wq[k].synchronized),
            (Some(true), Some(true))
        );
        assert!((wd[k].speed_rpm[0] - wq[k].speed_rpm[0]).abs() < 0.05);
        assert!(wrap_pm180(wd[k].phase_deg[0] - wq[k].phase_deg[0]).abs() < 0.5);
    }
}

#[test]
fn theory_matches_simulation_with_dc_motors() {
    // As tests/theory_simulation.rs for the induction motors: both motors on, then motor 2
    // off; the theory uses the DC motor's steady curve T = k (U - k omega) / R. Same bounds:
    // 0.05 r/min and 0.1 deg (0.2 deg at eta = 0.8, r_psi = 1.1, where the (m1 - m2) l0
    // coupling that eq. (9) omits matters; docs/theory.md).
    let mut table = String::new();
    let mut compared = 0;
    for (eta, r_psi) in [(1.0, 0.6), (1.0, 1.1), (1.0, 1.5), (0.8, 0.6), (0.8, 1.1)] {
        let mut spec = rig();
        spec.rotors[1].mass = eta * spec.rotors[0].mass;
        spec.rotors[0].axial_r_psi = Some(r_psi);
        spec.rotors[1].axial_r_psi = Some(-r_psi);
        spec.schedule[2].t = 40.0;
        spec.duration = 70.0;
        let model = spec.validate().unwrap();
        let th = theory::analyze(&model, &Options::default()).unwrap();
        let run = simulate(&model).unwrap();
        let windows = analyze_windows(&model, &run.trajectory);
        for w in &windows[1..] {
            let cfg = th
                .configurations
                .iter()
                .find(|c| c.intervals.iter().any(|iv| iv[0] == w.interval[0]))
                .unwrap();
            let case = format!("eta {eta} r_psi {r_psi} {}", w.motors_on.join("+"));
            let Some(s) = cfg.stable() else {
                assert_eq!(w.synchronized, Some(false), "{case}");
                table += &format!("{case}: not synchronized (theory and simulation)\n");
                continue;
            };
            assert_eq!(w.synchronized, Some(true), "{case}");
            let q = &s.quantities;
            let d_speed = w.speed_rpm[0] - q.speed_rpm;
            let d_phase = wrap_pm180(w.phase_deg[0] - q.two_alpha_deg);
            table += &format!("{case}: d speed {d_speed:.1e} r/min, d 2alpha {d_phase:.1e} deg\n");
            compared += 1;
            let phase_bound = if eta != 1.0 && r_psi == 1.1 { 0.2 } else { 0.1 };
            assert!(
                d_speed.abs() < 0.05 && d_phase.abs() < phase_bound,
                "{case}: simulation {} r/min {} deg, theory {} r/min {} deg",
                w.speed_rpm[0],
                w.phase_deg[0],
                q.speed_rpm,
                q.two_alpha_deg
            );
            // The motor torque of the theory is the DC curve at the synchronous speed.
            let p = dc(&model, model.machine().rotors()[0].motor);
            assert_eq!(q.T_e0[0], p.steady_torque(q.omega_m0));
        }
    }
    eprintln!("{table}");
    assert!(
        compared >= 8,
        "synchronized states compared: {compared}\n{table}"
    );
}

/// The validation errors of a spec as (path, value, rule).
fn errors(spec: &Spec) -> Vec<(String, String, String)> {
    match spec.validate() {
        Err(Error::Invalid(errs)) => errs
            .into_iter()
            .map(|e| (e.path, e.value, e.rule))
            .collect(),
        other => panic!("expected validation errors, got {other:?}"),
    }
}

fn e(path: &str, value: &str, rule: &str) -> (String, String, String) {
    (path.into(), value.into(), rule.into())
}

#[test]
fn the_dc_scenario_resolves_its_fields_and_model() {
    let model = rig().validate().unwrap();
    let p = dc(&model, 0);
    assert_eq!(
        p,
        DcParams {
            armature_resistance: 8.0,
            armature_inductance: 0.08,
            torque_constant: 2.0,
            voltage: 196.0,
        }
    );
    assert_eq!(model.machine().motors()[0].model, MotorModel::Dynamic);
    assert_eq!(model.machine().motors()[0].params.kind_name(), "dc");
    assert_eq!(
        model.machine().motors()[0]
            .params
            .states(MotorModel::Dynamic)
            .len(),
        1
    );
    let names: Vec<&str> = model.resolved().iter().map(|r| r.name.as_str()).collect();
    for f in ["kind", "model"].iter().chain(DcParams::SPEC_FIELDS) {
        assert!(names.contains(&format!("motor[1].{f}").as_str()), "{f}");
    }
    // Induction-motor notes are not made up for a DC motor.
    assert!(!names.iter().any(|n| n.starts_with("motor[0].rs")));
}

#[test]
fn fields_of_the_other_kind_are_refused_by_name() {
    let mut spec = rig();
    spec.motors[0].rr = Some(13.34);
    spec.motors[0].pole_pairs = Some(3);
    assert_eq!(
        errors(&spec),
        vec![
            e(
                "motor[0].rr",
                "13.34",
                "is an induction-motor field, not allowed for kind = \"dc\""
            ),
            e(
                "motor[0].pole_pairs",
                "3",
                "is an induction-motor field, not allowed for kind = \"dc\""
            ),
        ]
    );
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.motors[1].voltage = Some(220.0);
    assert_eq!(
        errors(&spec),
        vec![e(
            "motor[1].voltage",
            "220",
            "is a DC-motor field, not allowed for kind = \"induction\" (the default)"
        )]
    );
}

#[test]
fn bad_dc_values_name_field_value_and_rule() {
    let mut spec = rig();
    spec.motors[0].armature_resistance = Some(0.0);
    spec.motors[0].torque_constant = Some(-2.0);
    spec.motors[1].armature_inductance = Some(-1e-3);
    spec.motors[1].voltage = Some(f64::INFINITY);
    assert_eq!(
        errors(&spec),
        vec![
            e("motor[0].armature_resistance", "0", "must be > 0"),
            e("motor[0].torque_constant", "-2", "must be > 0"),
            e("motor[1].armature_inductance", "-0.001", "must be >= 0"),
            e("motor[1].voltage", "inf", "must be a finite number"),
        ]
    );
    let mut spec = rig();
    spec.motors[0].kind = Some("stepper".into());
    assert_eq!(
        errors(&spec),
        vec![e(
            "motor[0].kind",
            "\"stepper\"",
            "must be \"induction\" or \"dc\""
        )]
    );
    // A spec built in code can lack a field (a file cannot: see the parse test below).
    let mut spec = rig();
    spec.motors[1].torque_constant = None;
    assert_eq!(
        errors(&spec),
        vec![e(
            "motor[1].torque_constant",
            "missing",
            "is required for kind = \"dc\""
        )]
    );
}

#[test]
fn zero_armature_inductance_means_the_quasi_static_model() {
    let mut spec = rig();
    spec.motors[0].armature_inductance = Some(0.0);
    let model = spec.validate().unwrap();
    assert_eq!(model.machine().motors()[0].model, MotorModel::QuasiStatic);
    assert_eq!(model.machine().motors()[1].model, MotorModel::Dynamic);
    let d = vibrosync::dynamics::Dynamics::new(&model);
    assert_eq!(d.layout.motor_states[0].len(), 0);
    assert_eq!(d.layout.motor_states[1].len(), 1);
    spec.motors[0].model = Some("dynamic".into());
    let errs = errors(&spec);
    assert_eq!(errs.len(), 1);
    assert_eq!(
        (errs[0].0.as_str(), errs[0].1.as_str()),
        ("motor[0].armature_inductance", "0")
    );
    assert!(
        errs[0].2.starts_with("must be > 0 for model = \"dynamic\""),
        "{}",
        errs[0].2
    );
}

#[test]
fn a_dc_table_without_one_of_its_fields_is_a_parse_error_at_the_table() {
    let text = DC_RIG.replacen("torque_constant = 2.0\n", "", 1);
    let msg = Spec::from_toml(&text).unwrap_err().to_string();
    let line = DC_RIG[..DC_RIG.find("[[motor]]").unwrap()].lines().count() + 1;
    assert!(msg.contains("missing field `torque_constant`"), "{msg}");
    assert!(msg.contains(&format!("line {line},")), "{msg}");
    // An induction table that misses a DC field is fine; one that misses its own is not.
    let fig9 = vibrosync::scenarios::builtin_text("paper-fig9").unwrap();
    let msg = Spec::from_toml(&fig9.replacen("lm = 0.830\n", "", 1))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("missing field `lm`"), "{msg}");
}

#[test]
fn the_dc_scenario_round_trips_through_toml() {
    let spec = rig();
    let text = spec.to_toml();
    assert!(
        !text.contains("rs ="),
        "no induction fields written for a DC motor"
    );
    assert_eq!(Spec::from_toml(&text).unwrap(), spec);
}

#[test]
fn the_documented_dc_motor_tables_are_the_dc_scenario_s() {
    // docs/scenario-format.md shows the [[motor]] tables of tests/data/dc-motors.toml.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scenario-format.md");
    let doc = std::fs::read_to_string(path).expect("docs/scenario-format.md");
    let block = doc
        .split("```toml\n")
        .skip(1)
        .map(|b| &b[..b.find("```").expect("end of a toml block")])
        .find(|b| b.contains("kind = \"dc\""))
        .expect("a toml block with a DC motor");
    #[derive(serde::Deserialize)]
    struct Tables {
        motor: Vec<vibrosync::spec::MotorSpec>,
    }
    let tables: Tables = toml::from_str(block).expect("the documented tables parse");
    assert_eq!(tables.motor, rig().motors);
}

#[test]
fn ark436_with_the_armature_currents_implicit_reproduces_the_dop853_run() {
    // The implicit part of ark436 is the motors' state equations (for a DC motor the armature
    // current, solved in closed form); its default tolerance keeps the induction rigs' window
    // speeds and phases within 1e-3 of dop853, and so it must here.
    let reference = rig().validate().unwrap();
    let mut spec = rig();
    spec.solver = Some(vibrosync::spec::SolverSpec {
        method: Some("ark436".into()),
        ..Default::default()
    });
    let model = spec.validate().unwrap();
    let a = analyze_windows(&reference, &simulate(&reference).unwrap().trajectory);
    let run = simulate(&model).unwrap();
    assert!(run.method.starts_with("ark436"), "{}", run.method);
    let b = analyze_windows(&model, &run.trajectory);
    for k in [1, 2] {
        assert!(
            (a[k].speed_rpm[0] - b[k].speed_rpm[0]).abs() < 1e-3,
            "window {k}"
        );
        assert!(
            wrap_pm180(a[k].phase_deg[0] - b[k].phase_deg[0]).abs() < 1e-3,
            "window {k}"
        );
    }
    // At ark436's rtol 2e-5 the balance closes to its accuracy: about 0.03 J here as for
    // paper-fig9 with ark436 (1.0e-5 and 5.8e-6 of the inputs).
    assert!(
        run.energy.relative_closure_error < 3e-5,
        "{:e}",
        run.energy.relative_closure_error
    );
}
