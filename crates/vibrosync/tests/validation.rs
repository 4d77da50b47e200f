//! `Spec::validate`: the rules by field path, their boundaries, that all violations are
//! collected, and what the convenience inputs and defaults resolve to.

use vibrosync::model::{Model, Source};
use vibrosync::scenarios::builtin;
use vibrosync::spec::{PerDof, PointSpec, SwitchSpec};
use vibrosync::{Error, FieldError, Spec};

fn fig9() -> Spec {
    builtin("paper-fig9").expect("built-in paper-fig9")
}

/// The violations of a spec that must be refused.
fn errors(spec: &Spec) -> Vec<FieldError> {
    match spec.validate() {
        Err(Error::Invalid(e)) => e,
        Err(other) => panic!("expected Error::Invalid, got {other}"),
        Ok(_) => panic!("the spec was accepted"),
    }
}

/// The single violation of a spec, as (path, value, rule).
fn single(spec: &Spec) -> (String, String, String) {
    let e = errors(spec);
    assert_eq!(e.len(), 1, "expected one violation, got {e:?}");
    (e[0].path.clone(), e[0].value.clone(), e[0].rule.clone())
}

fn resolved(m: &Model, name: &str) -> (f64, Source, String) {
    let p = m
        .resolved()
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("{name} not in parameters"));
    (p.value, p.source, p.note.clone())
}

#[test]
fn field_error_displays_path_rule_and_value() {
    let mut s = fig9();
    s.rotors[1].mass = -7.6;
    let e = errors(&s);
    assert_eq!(e.len(), 1);
    assert_eq!(e[0].to_string(), "rotor[1].mass: must be > 0, got -7.6");
    let msg = Error::Invalid(e).to_string();
    assert_eq!(
        msg,
        "scenario is invalid:\n  - rotor[1].mass: must be > 0, got -7.6"
    );
}

#[test]
fn every_violation_is_collected() {
    let mut s = fig9();
    s.duration = f64::NAN;
    s.body.stiffness.theta = Some(-1.0);
    s.motors[0].ls = Some(0.0);
    s.rotors[0].direction = Some(0);
    s.schedule[2].motor = "motor9".into();
    let paths: Vec<String> = errors(&s).into_iter().map(|e| e.path).collect();
    assert_eq!(
        paths,
        [
            "duration",
            "body.stiffness.theta",
            "motor[0].ls",
            "rotor[0].direction",
            "schedule[2].motor"
        ]
    );
}

#[test]
fn non_finite_numbers_are_refused_wherever_they_are() {
    let mut s = fig9();
    s.rotors[0].position = Some([f64::NAN, 0.0, 0.0]);
    assert_eq!(
        single(&s),
        (
            "rotor[0].position[0]".into(),
            "NaN".into(),
            "must be a finite number".into()
        )
    );

    let mut s = fig9();
    s.points[0].position[2] = f64::INFINITY;
    assert_eq!(
        single(&s),
        (
            "point[0].position[2]".into(),
            "inf".into(),
            "must be a finite number".into()
        )
    );

    let mut s = fig9();
    s.rotors[1].initial_speed = Some(f64::NEG_INFINITY);
    assert_eq!(
        single(&s),
        (
            "rotor[1].initial_speed".into(),
            "-inf".into(),
            "must be a finite number".into()
        )
    );

    let mut s = fig9();
    s.body.damping.as_mut().unwrap().psi = Some(f64::NAN);
    assert_eq!(
        single(&s),
        (
            "body.damping.psi".into(),
            "NaN".into(),
            "must be a finite number".into()
        )
    );
}

#[test]
fn mutual_inductance_must_stay_below_the_smaller_self_inductance() {
    let mut s = fig9();
    s.motors[1].ls = Some(0.9);
    s.motors[1].lr = Some(0.85);
    s.motors[1].lm = Some(0.86);
    assert_eq!(
        single(&s),
        (
            "motor[1].lm".into(),
            "0.86".into(),
            "must be < min(ls, lr) = 0.85".into()
        )
    );
    s.motors[1].lm = Some(0.849);
    assert!(s.validate().is_ok());
}

#[test]
fn zero_stiffness_and_zero_damping_are_allowed_negative_ones_are_not() {
    let mut s = fig9();
    s.body.stiffness.x = Some(0.0);
    s.body.damping.as_mut().unwrap().x = Some(0.0);
    let m = s.validate().expect("k = 0 and f = 0 are physical");
    assert_eq!(m.machine().body().stiffness[0], 0.0);
    assert_eq!(m.machine().body().damping[0], 0.0);
    s.body.stiffness.x = Some(-1e-9);
    assert_eq!(
        single(&s),
        (
            "body.stiffness.x".into(),
            "-0.000000001".into(),
            "must be >= 0".into()
        )
    );
}

#[test]
fn inactive_degrees_of_freedom_need_no_stiffness_or_inertia() {
    let mut s = fig9();
    s.body.dofs = Some(vec!["y".into(), "x".into()]);
    s.body.inertia.psi = None;
    s.body.inertia.theta = None;
    s.body.stiffness = PerDof {
        x: Some(160e3),
        y: Some(160e3),
        ..PerDof::default()
    };
    s.body.damping = None;
    for (r, z) in s.rotors.iter_mut().zip([0.3, -0.3]) {
        r.axial_r_psi = None;
        r.position = Some([0.0, 0.0, z]);
    }
    let m = s.validate().expect("a planar (x, y) model");
    assert_eq!(m.machine().body().dofs.len(), 2);
    assert_eq!(
        m.machine().body().dofs[0].name(),
        "x",
        "dofs are kept in state order"
    );
    assert!(m
        .resolved()
        .iter()
        .all(|p| !p.name.contains("psi") && !p.name.contains("theta")));
    // ... but axial_r_psi needs J_psi.
    s.rotors[0].position = None;
    s.rotors[0].axial_r_psi = Some(0.6);
    let (path, value, rule) = single(&s);
    assert_eq!(
        (path.as_str(), value.as_str()),
        ("rotor[0].axial_r_psi", "0.6")
    );
    assert!(rule.contains("body.inertia.psi > 0"), "{rule}");
}

#[test]
fn tilt_inertias_must_exceed_the_share_of_the_eccentric_masses() {
    // J_psi = 67 includes 2 m z^2; with z^2 = 67 / (2 m) the body itself would have J = 0.
    let z = (67.0_f64 / (2.0 * 7.6)).sqrt();
    let mut s = fig9();
    for (r, sign) in s.rotors.iter_mut().zip([1.0, -1.0]) {
        r.axial_r_psi = None;
        r.position = Some([0.0, 0.0, sign * z * 1.000001]);
    }
    let e = errors(&s);
    let paths: Vec<&str> = e.iter().map(|e| e.path.as_str()).collect();
    assert_eq!(paths, ["body.inertia.psi", "body.inertia.theta"]);
    assert_eq!(e[0].value, "67");
    assert!(
        e[0].rule.contains("y_i^2 + z_i^2") && e[1].rule.contains("x_i^2 + z_i^2"),
        "{e:?}"
    );
    for r in s.rotors.iter_mut() {
        let p = r.position.as_mut().unwrap();
        p[2] *= 0.999998 / 1.000001;
    }
    assert!(s.validate().is_ok(), "just inside the limit");
    // An off-axis x position counts for J_theta only.
    s.rotors[0].position.as_mut().unwrap()[0] = 0.5;
    let (path, _, _) = single(&s);
    assert_eq!(path, "body.inertia.theta");
}

#[test]
fn schedule_is_sorted_and_its_bounds_are_inclusive() {
    let mut s = fig9();
    s.schedule.reverse();
    s.schedule.push(SwitchSpec {
        t: s.duration,
        motor: "motor1".into(),
        action: "off".into(),
    });
    let m = s
        .validate()
        .expect("an unsorted schedule is sortable; t = duration is within it");
    let ts: Vec<f64> = m.run().schedule().iter().map(|e| e.t).collect();
    assert_eq!(ts, [0.0, 3.0, 30.0, 40.0]);
    assert_eq!(m.run().schedule()[0].motor, 0);
    assert!(m.run().schedule()[0].on);
}

#[test]
fn simultaneous_events_are_refused_only_when_they_contradict_each_other() {
    let mut s = fig9();
    // Two motors at the same instant, and the same event twice: unambiguous.
    s.schedule.push(SwitchSpec {
        t: 3.0,
        motor: "motor1".into(),
        action: "on".into(),
    });
    s.schedule.push(SwitchSpec {
        t: 3.0,
        motor: "motor2".into(),
        action: "on".into(),
    });
    assert!(s.validate().is_ok());
    s.schedule.push(SwitchSpec {
        t: 3.0,
        motor: "motor2".into(),
        action: "off".into(),
    });
    let (path, value, rule) = single(&s);
    assert_eq!((path.as_str(), value.as_str()), ("schedule[5].t", "3"));
    assert!(rule.starts_with("must differ from schedule[1].t"), "{rule}");
}

#[test]
fn names_must_be_usable_as_output_columns() {
    let mut s = fig9();
    s.motors[0].name = "motor 1".into();
    s.rotors[0].motor = "motor 1".into();
    s.schedule[0].motor = "motor 1".into();
    let (path, value, _) = single(&s);
    assert_eq!(
        (path.as_str(), value.as_str()),
        ("motor[0].name", "\"motor 1\"")
    );

    let mut s = fig9();
    s.points.push(PointSpec {
        name: "p5".into(),
        position: [0.0; 3],
    });
    assert_eq!(
        single(&s),
        (
            "point[2].name".into(),
            "\"p5\"".into(),
            "must be unique among points".into()
        )
    );
}

/// A tab, a newline, a no-break space or a bell in a name would break the CSV header (or
/// the one-line listing of errors): each is refused, named escaped, for motors and points.
#[test]
fn names_with_whitespace_or_control_characters_are_refused() {
    for (name, shown) in [
        ("motor\t1", "\"motor\\t1\""),
        ("motor\n1", "\"motor\\n1\""),
        ("motor\u{a0}1", "\"motor\\u{a0}1\""),
        ("motor\u{7}1", "\"motor\\u{7}1\""),
    ] {
        let mut s = fig9();
        s.motors[0].name = name.into();
        s.rotors[0].motor = name.into();
        s.schedule[0].motor = name.into();
        assert_eq!(
            single(&s),
            (
                "motor[0].name".into(),
                shown.into(),
                "must not contain whitespace or control characters (it names output columns)"
                    .into()
            ),
            "motor name {name:?}"
        );

        let mut s = fig9();
        s.points.push(PointSpec {
            name: name.replace("motor", "p"),
            position: [0.0; 3],
        });
        assert_eq!(
            single(&s),
            (
                "point[2].name".into(),
                shown.replace("motor", "p"),
                "must not contain whitespace or control characters (it names output columns)"
                    .into()
            ),
            "point name {name:?}"
        );
    }
    // The boundary: letters, digits, '_', '-', '.' and non-ASCII letters remain column-safe.
    let mut s = fig9();
    s.motors[0].name = "motör_1-a.b".into();
    s.rotors[0].motor = "motör_1-a.b".into();
    s.schedule[0].motor = "motör_1-a.b".into();
    s.validate()
        .expect("a name without whitespace or control characters");
}

/// The sample-rate rule (20 samples per revolution at the fastest no-load speed) holds for
/// huge finite supply frequencies: neither 20 f_rev nor the synchronous speed itself may
/// overflow to infinity and let the run through. paper-fig9 samples at 1000 Hz with p = 3, so
/// the boundary is f = 3 * 1000 / 20 = 150 Hz.
#[test]
fn a_huge_supply_frequency_fails_the_sample_rate_rule_instead_of_overflowing() {
    for f in [151.0, 1e300, 1e307, 1e308, f64::MAX] {
        let mut s = fig9();
        s.motors[1].frequency = Some(f);
        let (path, value, rule) = single(&s);
        assert_eq!(
            (path.as_str(), value.as_str()),
            ("sample_rate", "1000"),
            "f = {f}"
        );
        assert!(
            rule.starts_with(
                "must be >= 20 samples per revolution at the fastest synchronous speed ("
            ) && rule.contains("Hz for motor \"motor2\" at "),
            "f = {f}: {rule}"
        );
    }
    let mut s = fig9();
    s.motors[1].frequency = Some(149.0);
    s.validate()
        .expect("149 Hz: 994 samples per second needed, 1000 given");
}

#[test]
fn convenience_inputs_resolve_and_say_so() {
    let mut s = fig9();
    s.body.damping = Some(PerDof {
        x: None,
        y: Some(270.0),
        psi: Some(79.0),
        theta: Some(79.0),
        ..PerDof::default()
    });
    s.body.damping_ratio = Some(PerDof {
        x: Some(0.022),
        ..PerDof::default()
    });
    let m = s.validate().unwrap();

    // damping_ratio -> f = 2 xi sqrt(M k).
    let f = 2.0 * 0.022 * (230.0_f64 * 160e3).sqrt();
    let (v, src, note) = resolved(&m, "body.damping.x");
    assert!((v - f).abs() < 1e-12 * f, "{v} vs {f}");
    assert_eq!(src, Source::Derived);
    assert!(note.contains("damping_ratio 0.022"), "{note}");
    assert_eq!(m.machine().body().damping[0], v);
    assert_eq!(resolved(&m, "body.damping.y").1, Source::Scenario);

    // axial_r_psi -> z = r_psi sqrt(J_psi / M).
    let l0 = 0.6 * (67.0_f64 / 230.0).sqrt();
    let (z, src, _) = resolved(&m, "rotor[1].position[2]");
    assert!((z + l0).abs() < 1e-15, "{z}");
    assert_eq!(src, Source::Derived);
    assert_eq!(m.machine().rotors()[1].position, [0.0, 0.0, z]);

    // Defaults are marked as such.
    assert_eq!(resolved(&m, "gravity").0, 0.0);
    assert_eq!(resolved(&m, "gravity").1, Source::Default);
    // The default method is dop853 with its default rtol 1e-10; dp54 defaults to 1e-9.
    assert_eq!(resolved(&m, "solver.rtol").0, 1e-10);
    assert_eq!(resolved(&m, "solver.rtol").1, Source::Default);
    assert_eq!(m.run().solver().method, vibrosync::model::Method::Dop853);
    let mut s54 = s.clone();
    s54.solver = Some(vibrosync::spec::SolverSpec {
        method: Some("dp54".into()),
        ..Default::default()
    });
    assert_eq!(resolved(&s54.validate().unwrap(), "solver.rtol").0, 1e-9);
    assert_eq!(resolved(&m, "sample_rate").1, Source::Scenario);
    assert_eq!(resolved(&m, "body.mass").1, Source::Scenario);
}

#[test]
fn damping_and_damping_ratio_are_exclusive_per_dof() {
    let mut s = fig9();
    s.body.damping_ratio = Some(PerDof {
        theta: Some(0.02),
        ..PerDof::default()
    });
    assert_eq!(
        single(&s),
        (
            "body.damping_ratio.theta".into(),
            "0.02 (and body.damping.theta = 79)".into(),
            "give either body.damping.theta or body.damping_ratio.theta, not both".into()
        )
    );
}

#[test]
fn parse_errors_name_the_key_and_its_line() {
    let text = builtin_text_with("mass = 230.0", "mas = 230.0");
    let msg = Spec::from_toml(&text).unwrap_err().to_string();
    assert!(
        msg.starts_with("scenario could not be read: TOML parse error at line "),
        "{msg}"
    );
    assert!(msg.contains("unknown field `mas`"), "{msg}");
    assert!(
        msg.contains("mas = 230.0"),
        "the offending line is shown:\n{msg}"
    );

    let text = builtin_text_with("pole_pairs = 3", "pole_pairs = 3.5");
    let msg = Spec::from_toml(&text).unwrap_err().to_string();
    assert!(
        msg.contains("pole_pairs = 3.5") && msg.contains("expected u32"),
        "{msg}"
    );
}

fn builtin_text_with(old: &str, new: &str) -> String {
    let text = vibrosync::scenarios::builtin_text("paper-fig9").unwrap();
    assert!(text.contains(old));
    text.replacen(old, new, 1)
}

/// The annotated example of docs/scenario-format.md.
fn doc_example() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scenario-format.md");
    let doc = std::fs::read_to_string(path).expect("docs/scenario-format.md");
    let start = doc
        .find("```toml\n")
        .expect("a toml block in the format document")
        + 8;
    let len = doc[start..].find("```").expect("end of the toml block");
    doc[start..start + len].to_string()
}

/// Leaf paths of a JSON value, array indices dropped, split by whether any value is non-null.
fn leaves(v: &serde_json::Value, path: &str, all: &mut Vec<String>, set: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                leaves(x, &p, all, set);
            }
        }
        serde_json::Value::Array(a) if a.iter().all(|x| x.is_object()) && !a.is_empty() => {
            for x in a {
                leaves(x, path, all, set);
            }
        }
        x => {
            all.push(path.to_string());
            if !x.is_null() {
                set.push(path.to_string());
            }
        }
    }
}

#[test]
fn the_documented_example_is_valid_and_uses_every_field() {
    let spec = Spec::from_toml(&doc_example()).expect("the documented example parses");
    let m = spec.validate().expect("the documented example validates");
    assert_eq!(m.machine().rotors().len(), 2);
    assert_eq!(resolved(&m, "rotor[0].position[2]").1, Source::Derived);
    assert!(
        (m.machine().rotors()[0].position[2] + m.machine().rotors()[1].position[2]).abs() < 1e-6
    );
    assert_eq!(resolved(&m, "body.damping.psi").1, Source::Derived);
    assert_eq!(resolved(&m, "body.damping.x").1, Source::Scenario);

    let (mut all, mut set) = (Vec::new(), Vec::new());
    leaves(
        &serde_json::to_value(&spec).unwrap(),
        "",
        &mut all,
        &mut set,
    );
    let mut missing: Vec<String> = all.into_iter().filter(|p| !set.contains(p)).collect();
    missing.sort();
    missing.dedup();
    // Per DOF, damping and damping_ratio are exclusive: the example gives each DOF one of them.
    let exclusive = [
        "body.damping.psi",
        "body.damping.theta",
        "body.damping_ratio.x",
        "body.damping_ratio.y",
    ];
    missing.retain(|p| !exclusive.contains(&p.as_str()));
    assert!(
        missing.is_empty(),
        "fields the example does not show: {missing:?}"
    );
}

#[test]
fn integers_are_accepted_where_numbers_are_expected() {
    let text = builtin_text_with("mass = 230.0", "mass = 230");
    let m = Spec::from_toml(&text).unwrap().validate().unwrap();
    assert_eq!(m.machine().body().mass, 230.0);
}

#[test]
fn a_variant_is_validated_again_and_records_what_changed() {
    let model = fig9().validate().unwrap();
    let v = model
        .variant("motor2 weaker", |s| s.motors[1].voltage_rms = Some(150.0))
        .unwrap();
    // The change is in the new model, with its provenance; the original is untouched.
    let voltage = |m: &Model| match m.machine().motors()[1].params {
        vibrosync::motor::MotorParams::Induction(p) => p.voltage_rms,
        other => panic!("not an induction motor: {other:?}"),
    };
    assert_eq!(voltage(&v), 150.0);
    assert_eq!(voltage(&model), 198.0);
    assert_eq!(
        resolved(&v, "motor[1].voltage_rms"),
        (150.0, Source::Override, "motor2 weaker".to_string())
    );
    assert_eq!(resolved(&model, "motor[1].voltage_rms").1, Source::Scenario);
    // Everything else keeps its value and its source.
    assert_eq!(v.resolved().len(), model.resolved().len());
    for (a, b) in v.resolved().iter().zip(model.resolved()) {
        assert_eq!(a.name, b.name);
        if a.name != "motor[1].voltage_rms" {
            assert_eq!((a.value.to_bits(), a.source), (b.value.to_bits(), b.source));
        }
    }
    assert_eq!(v.variants(), ["motor2 weaker"]);
    // A second variant keeps the first one's record.
    let w = v.with_rtol(1e-8, "set by --rtol").unwrap();
    assert_eq!(w.variants(), ["motor2 weaker", "set by --rtol"]);
    assert_eq!(resolved(&w, "motor[1].voltage_rms").2, "motor2 weaker");
    assert_eq!(
        resolved(&w, "solver.rtol"),
        (1e-8, Source::Override, "set by --rtol".into())
    );
    assert_eq!(w.run().solver().rtol, 1e-8);
}

#[test]
fn an_invalid_variant_is_refused_with_the_field_rule_and_value() {
    let model = fig9().validate().unwrap();
    match model.with_rtol(1.0, "set by --rtol") {
        Err(Error::Invalid(e)) => {
            assert_eq!(e.len(), 1);
            assert_eq!(e[0].path, "solver.rtol");
            assert_eq!(e[0].rule, "must lie within [1e-14, 1e-2]");
        }
        other => panic!("expected the rtol rule, got {other:?}"),
    }
    // Shortening the run below a switching time must be refused, not silently ignored.
    let e = model.variant("shorter", |s| s.duration = 10.0).unwrap_err();
    assert!(e.to_string().contains("schedule[2].t"), "{e}");
}

#[test]
fn the_run_reads_its_intervals_from_the_schedule() {
    let model = fig9().validate().unwrap();
    let run = model.run();
    assert_eq!(run.event_times(), vec![3.0, 30.0]);
    assert_eq!(run.motors_on_at(0.0), vec![true, false]);
    assert_eq!(run.motors_on_at(3.0), vec![true, true]);
    assert_eq!(run.motors_on_at(30.0), vec![true, false]);
    assert_eq!(run.n_samples(), 40_001);
}

#[test]
fn a_variant_of_a_text_setting_keeps_its_text() {
    let model = fig9().validate().unwrap();
    let v = model
        .variant("faster method", |s| {
            s.solver.get_or_insert_with(Default::default).method = Some("dp54".into());
        })
        .unwrap();
    let (value, source, note) = resolved(&v, "solver.method");
    assert!(value.is_nan());
    assert_eq!(source, Source::Override);
    assert_eq!(note, "dp54 (faster method)");
    // The method's default tolerance follows it and is recorded as changed by the variant.
    assert_eq!(
        resolved(&v, "solver.rtol"),
        (1e-9, Source::Override, "faster method".to_string())
    );
}

#[test]
fn more_samples_than_a_run_can_count_are_refused_naming_the_product() {
    // A fuzz finding: 40 s at 1.2e58 Hz counted its samples past what f64 and usize hold.
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.sample_rate = Some(1e14);
    let e = spec.validate().unwrap_err().to_string();
    assert!(
        e.contains("sample_rate") && e.contains("at most 1e15 samples") && e.contains("4.0000e15"),
        "{e}"
    );
    // 1e15 samples itself is accepted (a streamed run has no memory limit).
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.sample_rate = Some(2.5e13);
    assert!(spec.validate().is_ok());
}
