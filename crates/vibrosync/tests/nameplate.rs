//! Motors given by nameplate or catalogue data (`[motor.nameplate]`, docs/motors.md): the
//! circuit fitted to the paper's motor's own nameplate and to two IEC catalogue motors meets
//! their rated speed, current, power factor and efficiency within the stated tolerances;
//! inconsistent nameplates are refused naming field, value and rule; the rating is exposed.

use vibrosync::motor::nameplate::{self, Figure, NameplateReport, EXACT_TOLERANCE};
use vibrosync::motor::{InductionParams, MotorParams};
use vibrosync::spec::NameplateSpec;
use vibrosync::{Error, Model, Spec};

/// The paper's motor (Section 4) with the voltage and pole pairs of model-notes §3.
fn paper_circuit() -> InductionParams {
    InductionParams {
        rs: 22.89,
        rr: 13.34,
        ls: 0.873,
        lr: 0.875,
        lm: 0.830,
        pole_pairs: 3.0,
        voltage_rms: 198.0,
        omega_s: 2.0 * std::f64::consts::PI * 45.0,
    }
}

/// paper-fig9 with both motors given by the nameplate `np` (no circuit fields).
fn fig9_with(np: &NameplateSpec) -> Spec {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    for m in &mut spec.motors {
        m.rs = None;
        m.rr = None;
        m.ls = None;
        m.lr = None;
        m.lm = None;
        m.pole_pairs = None;
        m.voltage_rms = None;
        m.frequency = None;
        m.nameplate = Some(np.clone());
    }
    spec
}

fn report(model: &Model, k: usize) -> &NameplateReport {
    model.machine().motors()[k]
        .nameplate
        .as_ref()
        .expect("a nameplate report")
}

fn figure<'a>(r: &'a NameplateReport, name: &str) -> &'a Figure {
    r.figures.iter().find(|f| f.name == name).unwrap()
}

fn circuit(model: &Model, k: usize) -> InductionParams {
    match model.machine().motors()[k].params {
        MotorParams::Induction(p) => p,
        other => panic!("not an induction motor: {other:?}"),
    }
}

/// A 0.75 kW 4-pole 400 V 50 Hz IE3 motor: efficiency 82.5 % is the IE3 minimum of IEC
/// 60034-30-1 for 0.75 kW, 4 poles, 50 Hz; speed, current, power factor and the three ratios are
/// round values typical of manufacturers' catalogues for this frame size (not one maker's).
fn catalogue_0p75kw() -> NameplateSpec {
    NameplateSpec {
        rated_power: Some(750.0),
        voltage: Some(400.0),
        frequency: Some(50.0),
        rated_speed_rpm: Some(1440.0),
        rated_current: Some(1.73),
        power_factor: Some(0.76),
        efficiency: Some(0.825),
        starting_torque_ratio: Some(2.3),
        starting_current_ratio: Some(6.0),
        breakdown_torque_ratio: Some(2.7),
        ..Default::default()
    }
}

/// A 7.5 kW 4-pole 400 V 50 Hz IE3 motor: efficiency 90.4 % is the IE3 minimum of IEC
/// 60034-30-1 for 7.5 kW, 4 poles, 50 Hz; the other figures are typical catalogue values.
fn catalogue_7p5kw() -> NameplateSpec {
    NameplateSpec {
        rated_power: Some(7500.0),
        voltage: Some(400.0),
        frequency: Some(50.0),
        rated_speed_rpm: Some(1465.0),
        rated_current: Some(14.5),
        power_factor: Some(0.83),
        efficiency: Some(0.904),
        starting_torque_ratio: Some(2.2),
        starting_current_ratio: Some(7.0),
        breakdown_torque_ratio: Some(2.9),
        ..Default::default()
    }
}

/// The rated figures met by construction within [`EXACT_TOLERANCE`]; the current within the
/// nameplate's own inconsistency |P / (sqrt(3) U I pf eta) - 1| (and that within `current_tol`).
fn assert_rated_point(r: &NameplateReport, np: &NameplateSpec, current_tol: f64) {
    for name in [
        "rated_speed_rpm",
        "rated_power",
        "power_factor",
        "efficiency",
    ] {
        let f = figure(r, name);
        let e = f.relative_error.unwrap();
        assert!(
            e.abs() < EXACT_TOLERANCE,
            "{name}: given {:?}, model {}, error {e}",
            f.given,
            f.model
        );
    }
    let own = np.rated_power.unwrap()
        / (3f64.sqrt()
            * np.voltage.unwrap()
            * np.rated_current.unwrap()
            * np.power_factor.unwrap()
            * np.efficiency.unwrap())
        - 1.0;
    let f = figure(r, "rated_current");
    let e = f.relative_error.unwrap();
    assert!(
        (e - own).abs() < 1e-6 && e.abs() < current_tol,
        "current: model {} vs given {:?}: {e} (nameplate's own inconsistency {own})",
        f.model,
        f.given
    );
}

#[test]
fn the_paper_motors_own_nameplate_fitted_back_gives_its_circuit() {
    let c = paper_circuit();
    let rated = 850.0 * std::f64::consts::PI / 30.0;
    let np = nameplate::nameplate_of(&c, rated);
    // The circuit's rated point at 850 r/min (slip 5.6 %): a 0.35 kW motor.
    assert!((np.rated_power.unwrap() - 348.37).abs() < 0.01, "{np:?}");
    assert!((np.power_factor.unwrap() - 0.7122).abs() < 1e-4);
    assert!((np.efficiency.unwrap() - 0.7833).abs() < 1e-4);
    let model = fig9_with(&np).validate().unwrap();
    let r = report(&model, 0);
    assert!(r.fitted);
    assert_rated_point(r, &np, 1e-9);
    // The ratios of the paper's circuit are met within 0.2 % (its leakages differ by 5 %:
    // 43 and 45 mH, the fit assumes them equal).
    for name in [
        "starting_torque_ratio",
        "starting_current_ratio",
        "breakdown_torque_ratio",
    ] {
        let e = figure(r, name).relative_error.unwrap();
        assert!(e.abs() < 2e-3, "{name}: {e}");
    }
    // The circuit itself comes back: R_s exactly (the circuit has only copper losses), the
    // rest within 0.5 %; the supply is the nameplate's.
    let f = circuit(&model, 0);
    assert!((f.rs / c.rs - 1.0).abs() < 1e-9, "rs {}", f.rs);
    for (name, a, b) in [
        ("rr", f.rr, c.rr),
        ("lm", f.lm, c.lm),
        ("ls", f.ls, c.ls),
        ("lr", f.lr, c.lr),
    ] {
        assert!((a / b - 1.0).abs() < 5e-3, "{name}: {a} vs {b}");
    }
    assert_eq!(f.pole_pairs, 3.0);
    assert!((f.voltage_rms - 198.0).abs() < 1e-9 && (f.omega_s - c.omega_s).abs() < 1e-9);
    // Its torque-speed curve is the paper's motor's within 1 % of the rated torque everywhere.
    let tn = np.rated_power.unwrap() / rated;
    for k in 0..=60 {
        let w = c.synchronous_speed() * k as f64 / 60.0;
        let d = (f.steady_state(w).torque - c.steady_state(w).torque).abs();
        assert!(d < 0.01 * tn, "omega {w}: {d} N m");
    }
}

#[test]
fn two_catalogue_motors_meet_their_rated_point() {
    for (np, size) in [(catalogue_0p75kw(), 0.75), (catalogue_7p5kw(), 7.5)] {
        let model = fig9_with(&np).validate().unwrap();
        let r = report(&model, 0);
        assert!(r.fitted);
        assert_rated_point(r, &np, 0.01);
        let c = circuit(&model, 0);
        assert_eq!(
            c.pole_pairs, 2.0,
            "{size} kW: 4 poles from 1440/1465 r/min at 50 Hz"
        );
        assert!((c.voltage_rms - 400.0 / 3f64.sqrt()).abs() < 1e-9);
        // The rating: torque P / omega_n.
        let rating = model.machine().motors()[0].rating().unwrap();
        let wn = np.rated_speed_rpm.unwrap() * std::f64::consts::PI / 30.0;
        assert_eq!(rating.power, size * 1000.0);
        assert!((rating.torque - size * 1000.0 / wn).abs() < 1e-12);
        assert_eq!(rating.current, np.rated_current.unwrap());
        // A single-cage circuit meets the breakdown ratio and starting current roughly and
        // the starting torque less well (no deep-bar effect): what the report shows.
        for (name, tol) in [
            ("breakdown_torque_ratio", 0.25),
            ("starting_current_ratio", 0.25),
            ("starting_torque_ratio", 0.25),
        ] {
            let e = figure(r, name).relative_error.unwrap();
            assert!(e.abs() < tol, "{size} kW {name}: {e}");
        }
    }
    // The larger motor has the smaller resistances and the larger magnetizing current.
    let small = circuit(&fig9_with(&catalogue_0p75kw()).validate().unwrap(), 0);
    let large = circuit(&fig9_with(&catalogue_7p5kw()).validate().unwrap(), 0);
    assert!(large.rs < small.rs / 5.0 && large.lm < small.lm);
}

#[test]
fn without_ratios_the_assumed_breakdown_ratio_is_met_and_said() {
    let mut np = catalogue_7p5kw();
    np.starting_torque_ratio = None;
    np.starting_current_ratio = None;
    np.breakdown_torque_ratio = None;
    let model = fig9_with(&np).validate().unwrap();
    let r = report(&model, 0);
    assert!(
        r.method.contains("assumed breakdown_torque_ratio = 2.5"),
        "{}",
        r.method
    );
    assert_rated_point(r, &np, 0.01);
    let tb = figure(r, "breakdown_torque_ratio");
    assert!(
        tb.given.is_none() && (tb.model - 2.5).abs() < 1e-3,
        "{}",
        tb.model
    );
    // The summary's list says where the circuit came from.
    let rs = model
        .resolved()
        .iter()
        .find(|p| p.name == "motor[0].rs")
        .unwrap();
    assert_eq!(rs.source, vibrosync::model::Source::Derived);
    assert!(rs.note.contains("fitted from the nameplate"), "{}", rs.note);
}

fn messages(spec: &Spec) -> Vec<String> {
    match spec.validate() {
        Err(Error::Invalid(e)) => e.iter().map(|e| e.to_string()).collect(),
        other => panic!("expected validation errors, got {other:?}"),
    }
}

fn assert_refused(np: NameplateSpec, expected: &str) {
    let lines = messages(&fig9_with(&np));
    assert!(
        lines.iter().any(|l| l.starts_with(expected)),
        "expected `{expected}...` among {lines:#?}"
    );
}

#[test]
fn inconsistent_nameplates_are_refused_naming_field_value_and_rule() {
    let base = catalogue_0p75kw;
    assert_refused(
        NameplateSpec {
            efficiency: Some(1.02),
            ..base()
        },
        "motor[0].nameplate.efficiency: must be < 1 (a fraction: shaft output / electrical input), got 1.02",
    );
    assert_refused(
        NameplateSpec {
            rated_speed_rpm: None,
            rated_slip: Some(-0.02),
            pole_pairs: Some(2),
            ..base()
        },
        "motor[0].nameplate.rated_slip: must lie within (0, 1), got -0.02",
    );
    assert_refused(
        NameplateSpec {
            rated_speed_rpm: Some(1510.0),
            pole_pairs: Some(2),
            ..base()
        },
        "motor[0].nameplate.rated_speed_rpm: must be < the synchronous speed 60 frequency / pole_pairs = 1500 r/min (the rated slip must be > 0), got 1510",
    );
    assert_refused(
        NameplateSpec {
            power_factor: Some(1.05),
            ..base()
        },
        "motor[0].nameplate.power_factor: must be < 1 (cos phi; an induction motor draws magnetizing current), got 1.05",
    );
    // P_out > sqrt(3) U I pf: more output than electrical input.
    assert_refused(
        NameplateSpec {
            rated_current: Some(1.2),
            ..base()
        },
        "motor[0].nameplate.rated_power: must be <= sqrt(3) voltage rated_current power_factor = 631.",
    );
    // Figures of different operating points (current 10 % above the rest).
    assert_refused(
        NameplateSpec {
            rated_current: Some(1.9),
            ..base()
        },
        "motor[0].nameplate.rated_current: must lie within 5 % of rated_power / (sqrt(3) voltage power_factor efficiency) = 1.72",
    );
    // An efficiency above 1 - s: the rotor copper loss alone exceeds the losses.
    assert_refused(
        NameplateSpec {
            rated_speed_rpm: Some(1200.0),
            rated_current: Some(1.52),
            power_factor: Some(0.75),
            efficiency: Some(0.95),
            ..base()
        },
        "motor[0].nameplate.efficiency: must be < 1 - rated slip = 0.8",
    );
    assert_refused(
        NameplateSpec {
            breakdown_torque_ratio: Some(2.0),
            ..base()
        },
        "motor[0].nameplate.breakdown_torque_ratio: must be >= starting_torque_ratio = 2.3",
    );
    assert_refused(
        NameplateSpec {
            power_factor: None,
            ..base()
        },
        "motor[0].nameplate.power_factor: is required to fit the circuit",
    );
    // A circuit given in part.
    let mut spec = fig9_with(&base());
    spec.motors[0].rs = Some(3.0);
    let lines = messages(&spec);
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("motor[0].rr: is required: the circuit is given in part")),
        "{lines:#?}"
    );
}

#[test]
fn a_given_circuit_keeps_its_values_and_the_nameplate_is_its_rating() {
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    let plain = spec.validate().unwrap();
    spec.motors[0].nameplate = Some(NameplateSpec {
        rated_power: Some(350.0),
        rated_speed_rpm: Some(850.0),
        rated_current: Some(1.05),
        ..Default::default()
    });
    let model = spec.validate().unwrap();
    assert_eq!(
        model.machine().motors()[0].params,
        plain.machine().motors()[0].params
    );
    let r = report(&model, 0);
    assert!(!r.fitted);
    let rating = model.machine().motors()[0].rating().unwrap();
    assert_eq!((rating.power, rating.current), (350.0, 1.05));
    assert!((rating.speed_rpm() - 850.0).abs() < 1e-9);
    // The voltage and frequency default to the motor's supply: sqrt(3) 198 V, 45 Hz.
    assert!((rating.voltage - 198.0 * 3f64.sqrt()).abs() < 1e-9 && rating.frequency == 45.0);
    // The circuit meets the rating as its own nameplate says: 348.4 W at 850 r/min.
    let p = figure(r, "rated_power");
    assert!((p.model - 348.37).abs() < 0.01, "{}", p.model);
    assert!(model.machine().motors()[1].rating().is_none());
}
