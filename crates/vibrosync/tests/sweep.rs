//! Sweeps: parameter paths, grid expansion, failing points, resume, thread independence.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use vibrosync::sweep::{
    self, Observer, Plan, PointRecord, RunOptions, Silent, SweepError, SweepSpec,
};

fn plan(text: &str) -> Plan {
    let spec = SweepSpec::from_toml(text).expect("description parses");
    Plan::new(&spec, None).expect("description is valid")
}

fn plan_err(text: &str) -> String {
    let spec = match SweepSpec::from_toml(text) {
        Ok(s) => s,
        Err(e) => return e.to_string(),
    };
    match Plan::new(&spec, None) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// A fresh, empty directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrosync-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const SHORT: &str = r#"
base = "paper-fig9"
compute = "simulation"
[overrides]
duration = 1.5
sample_rate = 500.0
schedule = [
    { t = 0.0, motor = "motor1", action = "on" },
    { t = 0.0, motor = "motor2", action = "on" },
]
"#;

fn short_with_axes(axes: &str) -> String {
    format!("{SHORT}\n{axes}")
}

#[test]
fn plain_and_derived_paths_reach_the_model() {
    let p = plan(&short_with_axes(
        r#"
[[axis]]
path = "body.stiffness.x"
values = [1.5e5]
[[axis]]
path = "motor.motor2.voltage_rms"
values = [180.0]
[[axis]]
path = "rotor[0].mass"
values = [8.0]
[[axis]]
path = "eta"
values = [0.75]
[[axis]]
path = "r_psi"
values = [0.8]
[[axis]]
path = "radius"
values = [0.05]
[[axis]]
path = "motor[0].pole_pairs"
values = [2.0]
"#,
    ));
    assert_eq!(p.len(), 1);
    let m = p.model(&p.values(0)).expect("valid machine");
    assert_eq!(m.body.stiffness[0], 1.5e5);
    let induction = |k: usize| match m.motors[k].params {
        vibrosync::motor::MotorParams::Induction(p) => p,
        other => panic!("motor {k} is not an induction motor: {other:?}"),
    };
    assert_eq!(induction(1).voltage_rms, 180.0);
    assert_eq!(induction(0).voltage_rms, 198.0);
    assert_eq!(induction(0).pole_pairs, 2.0);
    assert_eq!(m.rotors[0].mass, 8.0);
    // eta is applied after the plain paths: m2 = eta * the point's m1.
    assert_eq!(m.rotors[1].mass, 0.75 * 8.0);
    let l = m.l_psi();
    assert!((m.rotors[0].position[2] - 0.8 * l).abs() < 1e-12);
    assert!((m.rotors[1].position[2] + 0.8 * l).abs() < 1e-12);
    assert!(m.rotors.iter().all(|r| r.radius == 0.05));
    // The overrides apply too.
    assert_eq!(m.duration, 1.5);
    assert_eq!(m.schedule.len(), 2);
}

#[test]
fn overrides_create_optional_sections_and_set_integers() {
    let p = plan(&short_with_axes(
        r#"
[overrides.solver]
max_steps = 1234
[[axis]]
path = "solver.rtol"
values = [1e-7]
"#,
    ));
    let m = p.model(&p.values(0)).expect("valid");
    assert_eq!(m.solver.max_steps, 1234);
    assert_eq!(m.solver.rtol, 1e-7);
}

#[test]
fn unknown_paths_are_errors_that_name_the_path() {
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"body.stifness.x\"\nvalues = [1.0]\n",
    ));
    assert!(e.contains("axis[0].path"), "{e}");
    assert!(e.contains("body.stifness.x"), "{e}");
    assert!(e.contains("stifness"), "{e}");

    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"rotor[5].mass\"\nvalues = [1.0]\n",
    ));
    assert!(
        e.contains("rotor[5].mass") && e.contains("out of range"),
        "{e}"
    );

    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"motor.nosuch.voltage_rms\"\nvalues = [1.0]\n",
    ));
    assert!(e.contains("no motor named 'nosuch'"), "{e}");

    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"motor[0].pole_pairs\"\nvalues = [2.5]\n",
    ));
    assert!(e.contains("whole number") && e.contains("2.5"), "{e}");

    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"rotor[.mass\"\nvalues = [1.0]\n",
    ));
    assert!(e.contains("rotor[.mass"), "{e}");

    let e = plan_err(&format!(
        "{SHORT}\n\"rotor[1].colour\" = 3.0\n[[axis]]\npath = \"eta\"\nvalues = [1.0]\n"
    ));
    // `"rotor[1].colour"` sits in [overrides] (the last table before it).
    assert!(e.contains("overrides") && e.contains("colour"), "{e}");
}

#[test]
fn description_rules_name_field_value_and_rule() {
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nfrom = 0.5\nto = 1.0\ncount = 0\n",
    ));
    assert!(
        e.contains("axis[0].count") && e.contains("must be >= 1"),
        "{e}"
    );
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nfrom = 0.0\nto = 1.0\ncount = 3\nscale = \"log\"\n",
    ));
    assert!(e.contains("axis[0].from") && e.contains("log range"), "{e}");
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nfrom = 0.5\nto = 1.0\ncount = 3\nvalues = [1.0]\n",
    ));
    assert!(
        e.contains("axis[0].values") && e.contains("not both"),
        "{e}"
    );
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nfrom = 0.5\ncount = 3\n",
    ));
    assert!(e.contains("axis[0].to") && e.contains("missing"), "{e}");
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nfrom = 0.5\nto = 1.0\ncount = 3\nscale = \"cubic\"\n",
    ));
    assert!(e.contains("axis[0].scale") && e.contains("cubic"), "{e}");
    let e = plan_err(&SHORT.replace("\"simulation\"", "\"everything\""));
    assert!(e.contains("compute") && e.contains("everything"), "{e}");
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nvalues = [1.0]\n[[axis]]\npath = \"eta\"\nvalues = [0.5]\n",
    ));
    assert!(e.contains("axis[1].path") && e.contains("two axes"), "{e}");
    let e = plan_err(&format!(
        "bogus = 1\n{SHORT}\n[[axis]]\npath = \"eta\"\nvalues = [1.0]\n"
    ));
    assert!(e.contains("bogus"), "{e}");
    let e = plan_err(&SHORT.replace("paper-fig9", "no-such-scenario"));
    assert!(e.contains("base") && e.contains("no-such-scenario"), "{e}");
}

#[test]
fn grid_is_the_product_with_the_last_axis_fastest() {
    let p = plan(&short_with_axes(
        r#"
[[axis]]
path = "r_psi"
from = 0.2
to = 2.0
count = 4
[[axis]]
path = "body.stiffness.x"
from = 1e4
to = 1e6
count = 5
scale = "log"
[[axis]]
path = "eta"
values = [0.5, 1.0]
"#,
    ));
    assert_eq!(p.len(), 4 * 5 * 2);
    let r = &p.axes[0].values;
    assert_eq!(r.len(), 4);
    assert_eq!((r[0], r[3]), (0.2, 2.0));
    assert!(
        (r[1] - 0.8).abs() < 1e-12 && (r[2] - 1.4).abs() < 1e-12,
        "{r:?}"
    );
    let k = &p.axes[1].values;
    assert_eq!((k[0], k[4]), (1e4, 1e6));
    for w in k.windows(2) {
        assert!((w[1] / w[0] - 10f64.sqrt()).abs() < 1e-12, "{k:?}");
    }
    assert_eq!(p.values(0), vec![0.2, 1e4, 0.5]);
    assert_eq!(p.values(1), vec![0.2, 1e4, 1.0]);
    assert_eq!(p.values(2), vec![0.2, k[1], 0.5]);
    assert_eq!(p.values(39), vec![2.0, 1e6, 1.0]);
    assert_eq!(p.indices(13), vec![1, 1, 1]);
    assert_eq!(sweep::description::range(3.0, 3.0, 1, false), vec![3.0]);
}

const FAILING: &str = r#"
[[axis]]
path = "rotor[1].mass"
values = [7.6, -1.0, 5.0]
[[axis]]
path = "solver.max_steps"
values = [1000000, 20]
"#;

#[test]
fn a_failing_point_is_recorded_and_the_sweep_goes_on() {
    let p = plan(&short_with_axes(FAILING));
    let rep = sweep::run(&p, &RunOptions::default(), &Silent).expect("sweep runs");
    let t = &rep.table;
    assert_eq!(t.rows.len(), 6);
    let status = t.column("status").expect("status column");
    // (7.6, 1e6) fine; (7.6, 20) runs out of steps; (-1, *) is no machine; (5.0, 1e6) fine.
    assert_eq!(status[0], "ok");
    assert!(
        status[1].starts_with("simulation:") && status[1].contains("step"),
        "{}",
        status[1]
    );
    for s in [status[2], status[3]] {
        assert!(s.starts_with("invalid machine:"), "{s}");
        assert!(
            s.contains("rotor[1].mass") && s.contains("must be > 0") && s.contains("-1"),
            "{s}"
        );
    }
    assert_eq!(status[4], "ok");
    let sync = t.column("w1_speed_rpm_1").expect("speed column");
    assert!(sync[0].parse::<f64>().expect("a number") > 100.0);
    assert_eq!(sync[2], "");
    assert_eq!(t.column("rotor[1].mass").expect("axis column")[2], "-1");
    assert!(t.to_csv().lines().count() == 7);
}

struct Counter(AtomicUsize, AtomicUsize);
impl Observer for Counter {
    fn started(&self, _total: usize, already_done: usize) {
        self.1.store(already_done, Ordering::SeqCst);
    }
    fn point_finished(&self, _r: &PointRecord) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }
}

const GRID: &str = r#"
[[axis]]
path = "r_psi"
values = [0.6, 1.1, 1.6]
[[axis]]
path = "eta"
values = [0.8, 1.0]
"#;

#[test]
fn resume_skips_finished_points_and_gives_the_same_table() {
    let p = plan(&short_with_axes(GRID));
    let full = scratch("full");
    let rep = sweep::run(
        &p,
        &RunOptions {
            threads: Some(2),
            dir: Some(&full),
        },
        &Silent,
    )
    .expect("runs");
    assert_eq!((rep.computed, rep.skipped), (6, 0));
    let table = std::fs::read_to_string(full.join("points.csv")).expect("table");
    let journal = std::fs::read_to_string(full.join("points.jsonl")).expect("journal");
    assert_eq!(journal.lines().count(), 6);

    // An interrupted run: two finished points and a line cut short.
    let part = scratch("part");
    std::fs::create_dir_all(&part).expect("dir");
    std::fs::copy(full.join("sweep.json"), part.join("sweep.json")).expect("header");
    let lines: Vec<&str> = journal.lines().collect();
    let cut = format!(
        "{}\n{}\n{}",
        lines[3],
        lines[1],
        &lines[4][..lines[4].len() / 2]
    );
    std::fs::write(part.join("points.jsonl"), cut).expect("journal");
    let c = Counter(AtomicUsize::new(0), AtomicUsize::new(99));
    let rep = sweep::run(
        &p,
        &RunOptions {
            threads: Some(1),
            dir: Some(&part),
        },
        &c,
    )
    .expect("resumes");
    assert_eq!((rep.computed, rep.skipped), (4, 2));
    assert_eq!(c.0.load(Ordering::SeqCst), 4);
    assert_eq!(c.1.load(Ordering::SeqCst), 2);
    assert_eq!(
        std::fs::read_to_string(part.join("points.csv")).expect("table"),
        table
    );
    assert_eq!(
        std::fs::read_to_string(part.join("points.jsonl"))
            .expect("journal")
            .lines()
            .count(),
        6
    );

    // A finished sweep run again computes nothing and rewrites the same table.
    let rep = sweep::run(
        &p,
        &RunOptions {
            threads: Some(2),
            dir: Some(&full),
        },
        &Silent,
    )
    .expect("runs");
    assert_eq!((rep.computed, rep.skipped), (0, 6));
    assert_eq!(
        std::fs::read_to_string(full.join("points.csv")).expect("table"),
        table
    );
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&part);
}

#[test]
fn another_sweep_is_not_resumed_into_the_same_directory() {
    let d = scratch("other");
    let a = plan(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nvalues = [1.0]\n",
    ));
    sweep::run(
        &a,
        &RunOptions {
            threads: Some(1),
            dir: Some(&d),
        },
        &Silent,
    )
    .expect("runs");
    let b = plan(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nvalues = [0.9]\n",
    ));
    assert_ne!(a.fingerprint, b.fingerprint);
    match sweep::run(
        &b,
        &RunOptions {
            threads: Some(1),
            dir: Some(&d),
        },
        &Silent,
    ) {
        Err(SweepError::Mismatch { .. }) => {}
        other => panic!("expected a mismatch, got {other:?}"),
    }
    // The first sweep's results are untouched.
    let t = std::fs::read_to_string(d.join("points.csv")).expect("table");
    assert_eq!(t.lines().count(), 2);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_table_does_not_depend_on_the_thread_count() {
    let p = plan(&short_with_axes(GRID).replace("\"simulation\"", "\"both\""));
    let one = sweep::run(
        &p,
        &RunOptions {
            threads: Some(1),
            dir: None,
        },
        &Silent,
    )
    .expect("runs");
    let two = sweep::run(
        &p,
        &RunOptions {
            threads: Some(2),
            dir: None,
        },
        &Silent,
    )
    .expect("runs");
    assert_eq!(one.table, two.table);
    assert_eq!(one.table.to_csv(), two.table.to_csv());
    assert_eq!(one.table.rows.len(), 6);
    let idx = one.table.column("index").expect("index");
    assert_eq!(idx, vec!["0", "1", "2", "3", "4", "5"]);
}

#[test]
fn theory_columns_follow_the_paper_at_its_two_experiments() {
    // Fig. 9 (r_psi 0.6): cone motion, 2alpha ~ 180 deg, Region II; Fig. 10 (r_psi 1.1): circle
    // motion, 2alpha ~ 0 deg, Region I.
    let p = plan(
        &short_with_axes("[[axis]]\npath = \"r_psi\"\nvalues = [0.6, 1.1]\n")
            .replace("\"simulation\"", "\"theory\""),
    );
    let t = sweep::run(&p, &RunOptions::default(), &Silent)
        .expect("runs")
        .table;
    assert_eq!(t.column("status").expect("status"), vec!["ok", "ok"]);
    assert_eq!(
        t.column("w1_theory_region").expect("region"),
        vec!["II", "I"]
    );
    let a = t.numbers("w1_theory_2alpha_deg").expect("2alpha");
    assert!((a[0] - 180.0).abs() < 10.0, "{a:?}");
    assert!(vibrosync::analysis::wrap_pm180(a[1]).abs() < 10.0, "{a:?}");
    assert!(t.column("w1_synchronized").is_none());
}

#[test]
fn builtin_sweeps_resolve() {
    for name in sweep::builtin_names() {
        let p = Plan::load(name).expect("built-in sweep loads");
        assert_eq!(p.name, name);
        assert!(p.model(&p.values(0)).is_ok());
        assert!(p.model(&p.values(p.len() - 1)).is_ok());
    }
    assert_eq!(Plan::load("paper-regions").expect("loads").len(), 400);
    let e = Plan::load("no-such-sweep").expect_err("unknown");
    assert!(e.to_string().contains("no-such-sweep"), "{e}");
}
