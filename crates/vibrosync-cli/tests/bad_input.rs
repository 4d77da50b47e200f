//! Bad input: every malformed or non-physical scenario under `tests/data/bad/` is run through
//! the real binary. Each must exit with code 2, name the field path, the offending value and the
//! rule on stderr, print nothing on stdout, and write no output files.
//!
//! Each file is a copy of `tests/data/good/small.toml` with one defect (or, for
//! `many-errors.toml`, several); `good_scenario_writes_its_outputs` shows that the same command
//! on the unchanged file succeeds and writes files, so the checks below can fail.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// What a bad file must produce.
enum Expect {
    /// Validation errors, exactly these and in this order: (field path, value as printed, rule).
    Invalid(&'static [(&'static str, &'static str, &'static str)]),
    /// A TOML parse or format error whose message contains every one of these pieces (the
    /// location, the offending text and the reason).
    Parse(&'static [&'static str]),
}

mod common;
use common::data;

/// A fresh, empty directory for one test.
fn fresh_dir(tag: &str) -> PathBuf {
    common::fresh_dir("bad_input", tag)
}

fn simulate(scenario: &Path, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vibrosync"))
        .arg("simulate")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run the vibrosync binary")
}

/// Files under `dir`, recursively (hidden temporaries included).
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                found.extend(files_under(&p));
            }
            found.push(p);
        }
    }
    found
}

/// Runs a scenario that must be refused and returns its stderr after the common checks: exit
/// code 2, `error:` first, nothing on stdout, nothing written.
fn run_refused(scenario: &Path, tag: &str) -> String {
    let dir = fresh_dir(tag);
    let out = dir.join("out");
    let o = simulate(scenario, &out);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{tag}: expected exit code 2\nstderr:\n{stderr}\nstdout:\n{stdout}"
    );
    assert!(
        stderr.starts_with("error: "),
        "{tag}: stderr must start with 'error: ':\n{stderr}"
    );
    assert!(
        stdout.is_empty(),
        "{tag}: nothing may be printed on stdout:\n{stdout}"
    );
    assert!(
        !out.exists() || files_under(&out).is_empty(),
        "{tag}: output written: {:?}",
        files_under(&out)
    );
    let beside: Vec<PathBuf> = files_under(&dir)
        .into_iter()
        .filter(|p| *p != out)
        .collect();
    assert!(
        beside.is_empty(),
        "{tag}: written next to the output directory: {beside:?}"
    );
    stderr
}

/// The `  - path: rule, got value` lines of a validation error.
fn violations(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .filter_map(|l| l.strip_prefix("  - "))
        .map(str::to_string)
        .collect()
}

fn check(file: &str, expect: Expect) {
    let path = data(&format!("bad/{file}.toml"));
    assert!(path.is_file(), "missing test file {}", path.display());
    let stderr = run_refused(&path, file);
    assert!(
        stderr.contains(&format!("bad/{file}.toml")),
        "{file}: the error must name the file:\n{stderr}"
    );
    match expect {
        Expect::Invalid(expected) => {
            assert!(
                stderr.contains("scenario is invalid"),
                "{file}: expected a validation error:\n{stderr}"
            );
            let want: Vec<String> = expected
                .iter()
                .map(|(path, value, rule)| format!("{path}: {rule}, got {value}"))
                .collect();
            assert_eq!(
                violations(&stderr),
                want,
                "{file}: wrong violations; stderr:\n{stderr}"
            );
        }
        Expect::Parse(pieces) => {
            assert!(
                stderr.contains("scenario could not be read"),
                "{file}: expected a parse error:\n{stderr}"
            );
            for p in pieces {
                assert!(
                    stderr.contains(p),
                    "{file}: the error must contain {p:?}:\n{stderr}"
                );
            }
        }
    }
}

macro_rules! bad_inputs {
    ($($test:ident: $file:literal => $expect:expr;)*) => {
        $(
            #[test]
            fn $test() {
                check($file, $expect);
            }
        )*
        /// Every bad file that has a test.
        const TESTED: &[&str] = &[$($file),*];
    };
}

use Expect::{Invalid, Parse};

bad_inputs! {
    unknown_field: "unknown-field" => Parse(&["line 23,", "speed_rpm = 900.0", "unknown field `speed_rpm`", "expected one of `mass`"]);
    unit_less_typo_in_a_key: "typo-key" => Parse(&["line 9,", "mas = 230.0", "unknown field `mas`", "expected one of `mass`"]);
    missing_required_field: "missing-required-field" => Parse(&["line 45,", "[[motor]]", "missing field `rs`"]);
    wrong_type: "wrong-type" => Parse(&["line 9, column 8", "mass = \"230\"", "invalid type: string \"230\", expected f64"]);
    negative_pole_pairs: "negative-pole-pairs" => Parse(&["line 41,", "pole_pairs = -3", "invalid value: integer `-3`, expected u32"]);
    not_toml: "not-toml" => Parse(&["line 4,", "name = \"small", "invalid basic string"]);
    nan: "nan-mass" => Invalid(&[("rotor[1].mass", "NaN", "must be a finite number")]);
    sample_rate_too_low: "sample-rate-too-low" => Invalid(&[("sample_rate", "100", "must be >= 20 samples per revolution at the fastest synchronous speed (300.0 Hz for motor \"motor2\" at 900 r/min)")]);
    infinity: "infinite-radius" => Invalid(&[("rotor[0].radius", "inf", "must be a finite number")]);
    negative_mass: "negative-mass" => Invalid(&[("rotor[1].mass", "-7.6", "must be > 0")]);
    empty_rotor_list: "empty-rotor-list" => Invalid(&[("rotor", "[]", "at least one [[rotor]] is required")]);
    schedule_names_a_missing_motor: "schedule-missing-motor" => Invalid(&[("schedule[1].motor", "\"motor3\"", "must name a [[motor]] of the scenario")]);
    rotor_names_a_missing_motor: "rotor-missing-motor" => Invalid(&[("rotor[1].motor", "\"motor3\"", "must name a [[motor]] of the scenario")]);
    mutual_inductance_not_below_self_inductances: "lm-not-below-ls" => Invalid(&[("motor[0].lm", "0.873", "must be < min(ls, lr) = 0.873")]);
    zero_resistance: "zero-resistance" => Invalid(&[("motor[1].rr", "0", "must be > 0")]);
    negative_stiffness: "negative-stiffness" => Invalid(&[("body.stiffness.psi", "-47000", "must be >= 0")]);
    negative_damping: "negative-damping" => Invalid(&[("body.damping.y", "-270", "must be >= 0")]);
    negative_damping_ratio: "negative-damping-ratio" => Invalid(&[("body.damping_ratio.psi", "-0.02", "must be >= 0")]);
    schedule_after_the_duration: "schedule-after-duration" => Invalid(&[("schedule[1].t", "0.6", "must lie within [0, duration = 0.5]")]);
    schedule_before_zero: "schedule-negative-time" => Invalid(&[("schedule[0].t", "-0.1", "must lie within [0, duration = 0.5]")]);
    unsupported_degree_of_freedom: "unsupported-dof" => Invalid(&[(
        "body.dofs[2]",
        "\"phi\"",
        "is not a body DOF name: the rotation about z is 'rz' (phi is the rotors' angle)",
    )]);
    unknown_degree_of_freedom: "unknown-dof" => Invalid(&[("body.dofs[3]", "\"tehta\"", "must be one of x, y, z, psi, theta, rz")]);
    degree_of_freedom_listed_twice: "duplicate-dof" => Invalid(&[("body.dofs[4]", "\"x\"", "is listed twice")]);
    direction_two: "direction-two" => Invalid(&[("rotor[0].direction", "2", "must be +1 or -1")]);
    damping_and_damping_ratio_both_given: "damping-and-ratio" => Invalid(&[(
        "body.damping_ratio.x",
        "0.02 (and body.damping.x = 270)",
        "give either body.damping.x or body.damping_ratio.x, not both",
    )]);
    rotors_too_far_from_g_for_the_tilt_inertias: "rotor-too-far-from-g" => Invalid(&[
        (
            "body.inertia.psi",
            "67",
            "must exceed sum m_i (y_i^2 + z_i^2) = 70.845217 kg m^2, the share of the eccentric masses it includes (the rotors sit too far from G)",
        ),
        (
            "body.inertia.theta",
            "67",
            "must exceed sum m_i (x_i^2 + z_i^2) = 70.845217 kg m^2, the share of the eccentric masses it includes (the rotors sit too far from G)",
        ),
    ]);
    body_lighter_than_its_eccentric_masses: "body-lighter-than-rotors" => Invalid(&[(
        "body.mass",
        "15",
        "must exceed the sum of eccentric masses 15.2 (M includes them)",
    )]);
    tilt_inertia_missing: "missing-tilt-inertia" => Invalid(&[
        ("body.inertia.psi", "missing", "is required when 'psi' is an active degree of freedom"),
        ("body.inertia.theta", "missing", "is required when 'theta' is an active degree of freedom"),
        ("rotor[0].axial_r_psi", "0.6", "needs body.mass > 0 and body.inertia.psi > 0 (l_psi = sqrt(J_psi / M))"),
        ("rotor[1].axial_r_psi", "-0.6", "needs body.mass > 0 and body.inertia.psi > 0 (l_psi = sqrt(J_psi / M))"),
    ]);
    zero_duration: "zero-duration" => Invalid(&[
        ("duration", "0", "must be > 0"),
        ("schedule[1].t", "0.2", "must lie within [0, duration = 0]"),
    ]);
    zero_pole_pairs: "zero-pole-pairs" => Invalid(&[("motor[0].pole_pairs", "0", "must be >= 1")]);
    unknown_motor_model: "unknown-motor-model" => Invalid(&[("motor[1].model", "\"steady-state\"", "must be \"dynamic\" or \"quasi-static\"")]);
    unknown_switch_action: "unknown-action" => Invalid(&[("schedule[1].action", "\"start\"", "must be \"on\" or \"off\"")]);
    duplicate_motor_name: "duplicate-motor-name" => Invalid(&[
        ("motor[1].name", "\"motor1\"", "must be unique among motors"),
        ("rotor[1].motor", "\"motor1\"", "motor already drives rotor[0]; each motor drives one rotor"),
    ]);
    motor_driving_two_rotors: "motor-drives-two-rotors" => Invalid(&[("rotor[1].motor", "\"motor1\"", "motor already drives rotor[0]; each motor drives one rotor")]);
    motor_driving_no_rotor: "unused-motor" => Invalid(&[("motor[2].name", "\"spare\"", "drives no rotor; every motor must drive one rotor")]);
    axial_r_psi_and_position_z_both_given: "axial-r-psi-and-z" => Invalid(&[("rotor[0].axial_r_psi", "0.6", "give either axial_r_psi or a nonzero position[2], not both")]);
    tolerance_out_of_range: "rtol-out-of-range" => Invalid(&[("solver.rtol", "0.5", "must lie within [1e-14, 1e-2]")]);
    no_motor_ever_switched_on: "no-motor-switched-on" => Invalid(&[(
        "schedule",
        "no \"on\" event",
        "at least one motor must be switched on, or a rotor given an initial_speed",
    )]);
    point_name_with_a_comma: "bad-point-name" => Invalid(&[("point[0].name", "\"p5,top\"", "must be non-empty without spaces, commas or quotes")]);
    motor_name_with_a_comma: "bad-motor-name" => Invalid(&[(
        "motor[1].name",
        "\"motor,2\"",
        "must not contain spaces, commas or quotes (it names output columns)",
    )]);
    tab_and_newline_in_names: "control-in-names" => Invalid(&[
        (
            "motor[1].name",
            "\"motor\\t2\"",
            "must not contain whitespace or control characters (it names output columns)",
        ),
        (
            "point[0].name",
            "\"p5\\ntop\"",
            "must not contain whitespace or control characters (it names output columns)",
        ),
    ]);
    conflicting_switch_events_at_one_instant: "conflicting-events" => Invalid(&[(
        "schedule[2].t",
        "0.2",
        "must differ from schedule[1].t, which switches motor \"motor2\" on at the same instant (the order would be ambiguous)",
    )]);
    negative_gravity: "negative-gravity" => Invalid(&[("gravity", "-9.81", "must be >= 0")]);
    gravity_far_from_earths: "gravity-1e12" => Invalid(&[
        ("gravity", "1000000000000", "must be <= 19.62 m/s^2 (twice Earth's); set limits.any_gravity = true for a machine under another gravity"),
        ("motor[0]", "\"motor1\"", "cannot start rotor[0]: its locked-rotor torque 8.1447 N m is below the rotor's load at rest 3.1920e11 N m (friction_torque 0.0000 N m + m g r 3.1920e11 N m); raise the motor's voltage or lower the load"),
        ("motor[1]", "\"motor2\"", "cannot start rotor[1]: its locked-rotor torque 8.1447 N m is below the rotor's load at rest 3.1920e11 N m (friction_torque 0.0000 N m + m g r 3.1920e11 N m); raise the motor's voltage or lower the load"),
    ]);
    rotor_resistance_of_a_gigaohm: "rr-1e9" => Invalid(&[("motor[0].rr", "1000000000", "must lie within [1e-4, 1e4] ohm, the range of any real motor")]);
    eccentric_radius_of_a_megametre: "radius-1e6" => Invalid(&[("rotor[0].radius", "1000000", "must be <= 1 m (an eccentric radius, not a body size)")]);
    motor_that_cannot_start_its_rotor: "locked-rotor" => Invalid(&[("motor[1]", "\"motor2\"", "cannot start rotor[1]: its locked-rotor torque 8.1447 N m is below the rotor's load at rest 12.0000 N m (friction_torque 12.0000 N m + m g r 0.0000 N m); raise the motor's voltage or lower the load")]);
    all_violations_of_a_multi_error_file_are_listed: "many-errors" => Invalid(&[
        ("sample_rate", "NaN", "must be a finite number"),
        ("motor[1].rr", "0", "must be > 0"),
        ("rotor[0].mass", "-7.6", "must be > 0"),
        ("rotor[1].direction", "2", "must be +1 or -1"),
        ("schedule[1].t", "0.9", "must lie within [0, duration = 0.5]"),
    ]);
}

#[test]
fn every_bad_file_has_a_test() {
    let mut files: Vec<String> = std::fs::read_dir(data("bad"))
        .expect("tests/data/bad")
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".toml"))
                .map(str::to_string)
        })
        .collect();
    files.sort();
    let mut tested: Vec<String> = TESTED.iter().map(|s| s.to_string()).collect();
    tested.sort();
    assert_eq!(files, tested);
    assert!(files.len() >= 15, "only {} bad files", files.len());
}

#[test]
fn nonexistent_scenario_path_is_a_clear_error() {
    let path = data("bad/no-such-scenario.toml");
    let stderr = run_refused(&path, "no-such-scenario");
    assert!(
        stderr.contains("no-such-scenario.toml"),
        "the error must name the path:\n{stderr}"
    );
    assert!(
        stderr.contains("is neither a built-in scenario"),
        "{stderr}"
    );
    assert!(stderr.contains("nor an existing file"), "{stderr}");
    assert!(
        stderr.contains("paper-fig9"),
        "the error must list the built-ins:\n{stderr}"
    );
}

/// The unchanged base file runs and writes its outputs: the refusals above are caused by the
/// defects, and the no-output check sees files when there are some.
#[test]
fn good_scenario_writes_its_outputs() {
    let dir = fresh_dir("good-small");
    let out = dir.join("out");
    let o = simulate(&data("good/small.toml"), &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "the base scenario must run:\n{stderr}");
    assert!(out.join("summary.json").is_file());
    assert!(out.join("trajectory.csv").is_file());
    assert!(!files_under(&out).is_empty());
}

/// A valid scenario whose rk4 step is far too small for the step budget (`method = "rk4"`,
/// `step = 1e-12` over 40 s: 4e13 steps, days of work) is refused at once with the budget
/// error, which names both settings, instead of running until the budget is spent.
#[test]
fn rk4_step_beyond_the_step_budget_fails_at_once() {
    let base = std::fs::read_to_string(data("good/small.toml")).expect("good/small.toml");
    assert!(base.contains("\nduration = 0.5\n"));
    let text = base.replace("\nduration = 0.5\n", "\nduration = 40.0\n")
        + "\n[solver]\nmethod = \"rk4\"\nstep = 1e-12\n";
    let dir = fresh_dir("rk4-step-budget-scenario");
    let scenario = dir.join("rk4-step-budget.toml");
    std::fs::write(&scenario, text).expect("write the scenario");
    let start = std::time::Instant::now();
    let stderr = run_refused(&scenario, "rk4-step-budget");
    assert!(
        start.elapsed().as_secs_f64() < 10.0,
        "took {:?}",
        start.elapsed()
    );
    for piece in [
        "run refused before it starts: estimated 4.000e13 steps over 40 s",
        "set by rk4 with solver.step = 1e-12 s",
        "more than the step budget solver.max_steps = 50000000",
        "raise solver.max_step (adaptive methods) or solver.step (rk4)",
    ] {
        assert!(stderr.contains(piece), "{piece:?} missing from:\n{stderr}");
    }
}

/// A scenario that is `good/small.toml` with `edit` applied to its text.
fn small_with(tag: &str, edit: impl FnOnce(String) -> String) -> PathBuf {
    let base = std::fs::read_to_string(data("good/small.toml")).expect("good/small.toml");
    let dir = fresh_dir(&format!("{tag}-scenario"));
    let scenario = dir.join(format!("{tag}.toml"));
    std::fs::write(&scenario, edit(base)).expect("write the scenario");
    scenario
}

#[test]
fn extreme_shaft_damping_and_max_step_are_refused_before_the_run() {
    // Before the work estimate both ran for minutes until the 5e7-step budget was spent. (The
    // 0.5 s of the small machine at this damping fit the budget: 4.7e6 steps estimated, 4.46e6
    // taken in 46 s; its 40 s need 3.7e8.)
    let damped = small_with("shaft-damping-1e6", |t| {
        t.replacen("shaft_damping = 0.003473", "shaft_damping = 1e6", 1)
            .replacen("\nduration = 0.5\n", "\nduration = 40.0\n", 1)
    });
    let stderr = run_refused(&damped, "shaft-damping-1e6");
    for piece in [
        "run refused before it starts: estimated",
        "set by the fastest eigenvalue",
        "rotor[0].shaft_damping / J_0 (1e6 / 1.84064e-2)",
        "estimated 3.7",
        "steps over 40 s",
        "more than the step budget solver.max_steps = 50000000",
    ] {
        assert!(stderr.contains(piece), "{piece:?} missing from:\n{stderr}");
    }
    let tiny = small_with("max-step-1e-300", |t| t + "\n[solver]\nmax_step = 1e-300\n");
    let stderr = run_refused(&tiny, "max-step-1e-300");
    assert!(
        stderr.contains("steps over 0.5 s, set by solver.max_step = 1e-300 s"),
        "{stderr}"
    );
}

#[test]
fn a_run_over_its_time_budget_is_refused_unless_allow_long() {
    let long = small_with("time-budget", |t| t + "\n[limits]\nmax_seconds = 1e-6\n");
    let stderr = run_refused(&long, "time-budget");
    assert!(
        stderr.contains("over the time budget limits.max_seconds = 0.000001 s")
            && stderr.contains("--allow-long"),
        "{stderr}"
    );
    let out = fresh_dir("time-budget-allowed").join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_vibrosync"))
        .args(["simulate", "--allow-long", "--summary-only", "--quiet"])
        .arg(&long)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run the vibrosync binary");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("summary.json").exists());
}

#[test]
fn allow_long_is_offered_by_every_command_that_simulates() {
    for cmd in ["simulate", "check", "sweep", "analyze", "stability"] {
        let o = Command::new(env!("CARGO_BIN_EXE_vibrosync"))
            .args([cmd, "--help"])
            .output()
            .expect("run the vibrosync binary");
        let help = String::from_utf8_lossy(&o.stdout);
        assert!(help.contains("--allow-long"), "{cmd} --help:\n{help}");
    }
}
