//! Sweeps: parameter paths, grid expansion, failing points, resume, thread independence.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use vibrosync::sweep::{
    self, Cell, CellKind, Observer, Plan, PointRecord, RunOptions, Silent, SweepError, SweepSpec,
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
    assert_eq!(m.machine().body().stiffness[0], 1.5e5);
    let induction = |k: usize| match m.machine().motors()[k].params {
        vibrosync::motor::MotorParams::Induction(p) => p,
        other => panic!("motor {k} is not an induction motor: {other:?}"),
    };
    assert_eq!(induction(1).voltage_rms, 180.0);
    assert_eq!(induction(0).voltage_rms, 198.0);
    assert_eq!(induction(0).pole_pairs, 2.0);
    assert_eq!(m.machine().rotors()[0].mass, 8.0);
    // eta is applied after the plain paths: m2 = eta * the point's m1.
    assert_eq!(m.machine().rotors()[1].mass, 0.75 * 8.0);
    let l = m.machine().l_psi();
    assert!((m.machine().rotors()[0].position[2] - 0.8 * l).abs() < 1e-12);
    assert!((m.machine().rotors()[1].position[2] + 0.8 * l).abs() < 1e-12);
    assert!(m.machine().rotors().iter().all(|r| r.radius == 0.05));
    // The overrides apply too.
    assert_eq!(m.run().duration(), 1.5);
    assert_eq!(m.run().schedule().len(), 2);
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
    assert_eq!(m.run().solver().max_steps, 1234);
    assert_eq!(m.run().solver().rtol, 1e-7);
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
values = [1000000, 200]
"#;

#[test]
fn a_failing_point_is_recorded_and_the_sweep_goes_on() {
    // The scenario's own solver (dop853), which a solver field in the overrides keeps: its
    // estimate is below the budget of 200 steps and its run above it.
    let text = short_with_axes(FAILING)
        .replace("duration = 1.5", "duration = 1.5\n\"solver.rtol\" = 1e-10");
    let p = plan(&text);
    assert!(p.solver.starts_with("the scenario's"), "{}", p.solver);
    let rep = sweep::run(&p, &RunOptions::default(), &Silent).expect("sweep runs");
    let t = &rep.table;
    assert_eq!(t.rows.len(), 6);
    let status = t.texts("status").expect("status column");
    // (7.6, 1e6) fine; (7.6, 200) runs out of steps (the estimate, a lower bound, is 151
    // steps: within the budget, so the sweep is not refused); (-1, *) is no machine;
    // (5.0, 1e6) fine.
    assert_eq!(status[0], "ok");
    assert!(
        status[1].starts_with("simulation:") && status[1].contains("step"),
        "{}",
        status[1]
    );
    for s in [&status[2], &status[3]] {
        assert!(s.starts_with("invalid machine:"), "{s}");
        assert!(
            s.contains("rotor[1].mass") && s.contains("must be > 0") && s.contains("-1"),
            "{s}"
        );
    }
    assert_eq!(status[4], "ok");
    let sync = t.texts("w1_speed_rpm_1").expect("speed column");
    assert!(sync[0].parse::<f64>().expect("a number") > 100.0);
    assert_eq!(sync[2], "");
    assert_eq!(t.texts("rotor[1].mass").expect("axis column")[2], "-1");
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
            shard: None,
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
            shard: None,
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
            shard: None,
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
            shard: None,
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
            shard: None,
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
            shard: None,
        },
        &Silent,
    )
    .expect("runs");
    let two = sweep::run(
        &p,
        &RunOptions {
            threads: Some(2),
            dir: None,
            shard: None,
        },
        &Silent,
    )
    .expect("runs");
    assert_eq!(one.table, two.table);
    assert_eq!(one.table.to_csv(), two.table.to_csv());
    assert_eq!(one.table.rows.len(), 6);
    let idx = one.table.texts("index").expect("index");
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
    assert_eq!(t.texts("status").expect("status"), vec!["ok", "ok"]);
    assert_eq!(
        t.column("w1_theory_region").expect("region"),
        vec![&Cell::Text("II".into()), &Cell::Text("I".into())]
    );
    let a = t.numbers("w1_theory_2alpha_deg").expect("2alpha");
    assert!((a[0] - 180.0).abs() < 10.0, "{a:?}");
    assert!(vibrosync::units::wrap_pm180(a[1]).abs() < 10.0, "{a:?}");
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

/// A file of the sweep directory written by the version before the cells were typed
/// (`tests/data/sweep-old-format/`: theory and simulation, points that pass, points whose
/// simulation runs out of steps, points that are no machine).
fn old_format(file: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/sweep-old-format")
        .join(file);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn old_format_plan() -> Plan {
    let spec = SweepSpec::from_toml(&old_format("sweep.toml")).expect("description parses");
    Plan::new(&spec, None).expect("description is valid")
}

/// The old header with this version's fingerprint: the fingerprint covers the crate version and
/// the serialized base scenario, which may change without changing the journal's format.
fn old_format_header(plan: &Plan) -> String {
    let text = old_format("sweep.json");
    let old: serde_json::Value = serde_json::from_str(&text).expect("header");
    let fp = old["fingerprint"].as_str().expect("fingerprint");
    text.replace(fp, &plan.fingerprint)
}

fn index_of(journal_line: &str) -> usize {
    let v: serde_json::Value = serde_json::from_str(journal_line).expect("journal line");
    v["index"].as_u64().expect("index") as usize
}

#[test]
fn a_finished_sweep_of_the_previous_version_is_read_and_rewritten_byte_for_byte() {
    let p = old_format_plan();
    let d = scratch("old-full");
    std::fs::create_dir_all(&d).expect("dir");
    std::fs::write(d.join("sweep.json"), old_format_header(&p)).expect("header");
    std::fs::write(d.join("points.jsonl"), old_format("points.jsonl")).expect("journal");
    let rep = sweep::run(
        &p,
        &RunOptions {
            threads: Some(1),
            dir: Some(&d),
            shard: None,
        },
        &Silent,
    )
    .expect("resumes");
    assert_eq!((rep.computed, rep.skipped), (0, 8));
    let csv = std::fs::read_to_string(d.join("points.csv")).expect("table");
    assert_eq!(csv, old_format("points.csv"));
    assert_eq!(
        std::fs::read_to_string(d.join("points.jsonl")).expect("journal"),
        old_format("points.jsonl")
    );
    // The cells read back typed.
    let t = &rep.table;
    assert_eq!(t.column("index").expect("index")[3], &Cell::Integer(3));
    assert_eq!(
        t.bools("w1_synchronized").expect("synchronized")[..4],
        [Some(true), None, Some(true), None]
    );
    assert_eq!(
        t.numbers("w1_theory_margin").expect("margin")[0],
        f64::INFINITY
    );
    assert!(t.column("w2_theory_region").expect("region")[4].is_missing());
    assert_eq!(t.rows[0].last(), Some(&Cell::Text("ok".into())));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_interrupted_sweep_of_the_previous_version_resumes_with_its_cells_as_written() {
    let p = old_format_plan();
    let journal = old_format("points.jsonl");
    let lines: Vec<&str> = journal.lines().collect();
    let line = |i: usize| {
        *lines
            .iter()
            .find(|l| index_of(l) == i)
            .expect("point in journal")
    };
    // An invalid machine, a synchronized point, the simulations out of steps (solver.max_steps
    // = 20: a point to compute with it would refuse the sweep on its budget), and a line cut
    // short.
    let kept = [4, 0, 3, 1];
    let mut part: String = kept.iter().map(|&i| format!("{}\n", line(i))).collect();
    let cut = line(2);
    part.push_str(&cut[..cut.len() / 2]);
    let d = scratch("old-part");
    std::fs::create_dir_all(&d).expect("dir");
    std::fs::write(d.join("sweep.json"), old_format_header(&p)).expect("header");
    std::fs::write(d.join("points.jsonl"), &part).expect("journal");
    let rep = sweep::run(
        &p,
        &RunOptions {
            threads: Some(2),
            dir: Some(&d),
            shard: None,
        },
        &Silent,
    )
    .expect("resumes");
    assert_eq!((rep.computed, rep.skipped), (4, 4));
    // The old lines stay as they were; the cut line is dropped and its point computed again.
    let new_journal = std::fs::read_to_string(d.join("points.jsonl")).expect("journal");
    let new_lines: Vec<&str> = new_journal.lines().collect();
    assert_eq!(new_lines.len(), 8);
    for (k, &i) in kept.iter().enumerate() {
        assert_eq!(new_lines[k], line(i));
    }
    // The resumed rows are the old rows byte for byte, the others those of a fresh run.
    // (Point by point: a whole run of this sweep is refused on the step budget of its points
    // with solver.max_steps = 20.)
    let fresh = sweep::Table::from_records((0..p.len()).map(|i| sweep::evaluate(&p, i))).to_csv();
    let old_csv = old_format("points.csv");
    let (old_rows, fresh_rows): (Vec<&str>, Vec<&str>) =
        (old_csv.lines().collect(), fresh.lines().collect());
    let csv = std::fs::read_to_string(d.join("points.csv")).expect("table");
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 9);
    // The header is the old one with the columns this version adds (the best margin where
    // the theory has no state) before `status`.
    assert_eq!(
        rows[0],
        old_rows[0].replace(
            ",status",
            ",w1_theory_best_margin,w2_theory_best_margin,status"
        )
    );
    // Cell by cell, by column name (a fresh run places the new columns beside their
    // neighbours, the resumed table after the old ones): the resumed points keep their old
    // cells (empty in the new columns), the others are those of a fresh run.
    let cells = |header: &str, row: &str| -> std::collections::BTreeMap<String, String> {
        header
            .split(',')
            .map(str::to_string)
            .zip(row.split(',').map(str::to_string))
            .collect()
    };
    for i in 0..8 {
        let got = cells(rows[0], rows[i + 1]);
        let want = if kept.contains(&i) {
            let mut w = cells(old_rows[0], old_rows[i + 1]);
            w.insert("w1_theory_best_margin".into(), String::new());
            w.insert("w2_theory_best_margin".into(), String::new());
            w
        } else {
            cells(fresh_rows[0], fresh_rows[i + 1])
        };
        assert_eq!(got, want, "row of point {i}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn cells_are_typed_and_read_back_from_their_text_form_unchanged() {
    let p = old_format_plan();
    let mut kinds_seen = Vec::new();
    for i in 0..p.len() {
        let r = sweep::evaluate(&p, i);
        for (c, v) in &r.cells {
            let kind = CellKind::of(c);
            let fits = matches!(
                (kind, v),
                (CellKind::Integer, Cell::Integer(_))
                    | (CellKind::Number, Cell::Number(_) | Cell::Missing)
                    | (CellKind::Bool, Cell::Bool(_) | Cell::Missing)
                    | (CellKind::Label, Cell::Text(_) | Cell::Missing)
                    | (CellKind::Text, Cell::Text(_))
            );
            assert!(fits, "point {i}: column {c} of kind {kind:?} holds {v:?}");
            if !kinds_seen.contains(&kind) {
                kinds_seen.push(kind);
            }
        }
        let back = PointRecord::from_text(i, r.text_cells());
        assert_eq!(back, r, "point {i}");
        assert_eq!(back.text_cells(), r.text_cells());
    }
    assert_eq!(kinds_seen.len(), 5, "{kinds_seen:?}");
    // Text that a kind would not write stays text and is written back as found.
    for (kind, s) in [
        (CellKind::Number, "1e5"),
        (CellKind::Number, "fast"),
        (CellKind::Bool, "yes"),
        (CellKind::Integer, "07"),
    ] {
        let c = Cell::parse(kind, s);
        assert_eq!(c, Cell::Text(s.into()));
        assert_eq!(c.to_string(), s);
    }
    for s in [
        "NaN",
        "inf",
        "-inf",
        "-0",
        "0.000012259903456879329",
        "896.3498814493154",
    ] {
        let c = Cell::parse(CellKind::Number, s);
        assert!(matches!(c, Cell::Number(_)), "{s}: {c:?}");
        assert_eq!(c.to_string(), s);
    }
    assert_eq!(Cell::parse(CellKind::Text, ""), Cell::Text(String::new()));
    assert_eq!(Cell::parse(CellKind::Label, ""), Cell::Missing);
    assert_eq!(CellKind::of("w12_agree"), CellKind::Bool);
    assert_eq!(CellKind::of("w1_amp_p5.x_m"), CellKind::Number);
    assert_eq!(CellKind::of("wx_agree"), CellKind::Number);
    assert_eq!(CellKind::of("w2_motors_on"), CellKind::Text);
}

#[test]
fn a_base_scenario_file_is_found_next_to_the_sweep_file_and_a_broken_one_is_named() {
    let d = scratch("base-file");
    std::fs::create_dir_all(&d).expect("dir");
    let rig = vibrosync::scenarios::builtin("paper-fig9").expect("built-in");
    std::fs::write(d.join("rig.toml"), rig.to_toml()).expect("scenario");
    let sweep_file = d.join("s.toml");
    std::fs::write(
        &sweep_file,
        short_with_axes("[[axis]]\npath = \"eta\"\nvalues = [1.0]\n")
            .replace("base = \"paper-fig9\"", "base = \"rig.toml\""),
    )
    .expect("sweep");
    let p = Plan::load(sweep_file.to_str().expect("utf-8 path")).expect("loads");
    assert_eq!(p.name, "s");
    // The base is the file's machine with the overrides.
    assert_eq!(p.spec(&[1.0]).expect("point").duration, 1.5);

    std::fs::write(d.join("rig.toml"), "duration = [\n").expect("scenario");
    let e = Plan::load(sweep_file.to_str().expect("utf-8 path"))
        .expect_err("broken base")
        .to_string();
    let shown = d.join("rig.toml").display().to_string();
    assert!(
        e.starts_with(&format!(
            "base scenario: in {shown}: scenario could not be read"
        )),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_grid_over_the_limit_is_refused_before_its_values_are_made() {
    let range = |path: &str, count: u64| {
        format!("[[axis]]\npath = \"{path}\"\nfrom = 0.5\nto = 1.0\ncount = {count}\n")
    };
    // One axis of 4e9 values (32 GB of values if they were made).
    let e = plan_err(&short_with_axes(&range("eta", 4_000_000_000)));
    assert!(
        e.contains("axis: the grid must have at most 1000000 points, got 4000000000"),
        "{e}"
    );
    // Three such axes: the product overflows 64 bits and is still a plain refusal.
    let axes = [
        range("eta", 4_000_000_000),
        range("r_psi", 4_000_000_000),
        range("duration", 4_000_000_000),
    ]
    .concat();
    let e = plan_err(&short_with_axes(&axes));
    assert!(
        e.contains("got 4000000000 x 4000000000 x 4000000000") && e.contains("at most 1000000"),
        "{e}"
    );
    // A list counts by its length: 1001 x 1000 is one point too many, 1000 x 1000 is allowed.
    let list = format!(
        "[[axis]]\npath = \"duration\"\nvalues = [{}]\n",
        vec!["1.0"; 1001].join(", ")
    );
    let e = plan_err(&short_with_axes(&format!("{list}{}", range("eta", 1000))));
    assert!(e.contains("got 1001 x 1000"), "{e}");
    let p = plan(&short_with_axes(&format!(
        "{}{}",
        range("r_psi", 1000),
        range("eta", 1000)
    )));
    assert_eq!(p.len(), 1_000_000);
}

#[test]
fn thread_counts_out_of_bounds_are_refused_before_the_directory_is_made() {
    let p = plan(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nvalues = [0.8, 1.0]\n",
    ));
    for n in [0, 257, 10_000] {
        let d = scratch(&format!("threads-{n}"));
        let e = sweep::run(
            &p,
            &RunOptions {
                threads: Some(n),
                dir: Some(&d),
                shard: None,
            },
            &Silent,
        )
        .expect_err("refused")
        .to_string();
        assert_eq!(
            e,
            format!("threads: must be between 1 and 256, got {n}"),
            "{e}"
        );
        assert!(!d.exists(), "{} was made", d.display());
    }
    // More threads than points is allowed (the pool is no larger than the points).
    let one = sweep::run(&p, &RunOptions::default(), &Silent).expect("runs");
    let many = sweep::run(
        &p,
        &RunOptions {
            threads: Some(256),
            dir: None,
            shard: None,
        },
        &Silent,
    )
    .expect("runs");
    assert_eq!(one.table, many.table);
}

#[test]
fn a_name_that_is_not_a_plain_file_name_is_refused() {
    let text = short_with_axes("[[axis]]\npath = \"eta\"\nvalues = [1.0]\n");
    let mut spec = SweepSpec::from_toml(&text).expect("parses");
    for bad in [
        "../../../../x",
        "a/b",
        "a\\b",
        "..",
        "x..",
        "",
        "a\u{7}b",
        "a\nb",
    ] {
        spec.name = Some(bad.to_string());
        let e = Plan::new(&spec, None).expect_err(bad).to_string();
        assert!(
            e.contains(&format!(
                "name: must be a plain file name (not empty; no '/', '\\', '..' or control characters), got {bad:?}"
            )),
            "{e}"
        );
    }
    for good in ["my-sweep", "near one", "paper-regions.v2", "é"] {
        spec.name = Some(good.to_string());
        assert_eq!(Plan::new(&spec, None).expect(good).name, good);
    }
}

#[test]
fn an_invalid_base_or_override_is_refused_before_the_first_point_with_the_scenario_messages() {
    let axes = "[[axis]]\npath = \"eta\"\nvalues = [1.0]\n";
    let text = format!(
        "base = \"paper-fig9\"\ncompute = \"theory\"\n{axes}[overrides]\nduration = -1.5\n\"rotor[1].mass\" = -1.0\n"
    );
    let e = plan_err(&text);
    // The same rules, in the same words, as `simulate` on that scenario.
    let mut s = vibrosync::scenarios::builtin("paper-fig9").expect("built-in");
    s.duration = -1.5;
    let mut v = toml::Value::try_from(&s).expect("value");
    sweep::path::set_number(&mut v, "rotor[1].mass", -1.0).expect("path");
    let s: vibrosync::Spec = v.try_into().expect("spec");
    let vibrosync::Error::Invalid(rules) = s.validate().expect_err("invalid") else {
        panic!("not a list of rules")
    };
    assert!(rules.len() >= 2, "{rules:?}");
    for r in &rules {
        assert!(e.contains(&format!("  - {r}")), "{r} not in {e}");
    }
    assert!(e.contains("rotor[1].mass: must be > 0, got -1"), "{e}");
    // An invalid base scenario file is refused the same way.
    let d = scratch("invalid-base");
    std::fs::create_dir_all(&d).expect("dir");
    let mut rig = vibrosync::scenarios::builtin("paper-fig9").expect("built-in");
    rig.duration = -2.0;
    std::fs::write(d.join("rig.toml"), rig.to_toml()).expect("scenario");
    let sweep_file = d.join("s.toml");
    std::fs::write(
        &sweep_file,
        format!("base = \"rig.toml\"\ncompute = \"theory\"\n{axes}"),
    )
    .expect("sweep");
    let e = Plan::load(sweep_file.to_str().expect("utf-8 path"))
        .expect_err("invalid base")
        .to_string();
    assert!(e.contains("duration") && e.contains("-2"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn rotor_and_support_positions_are_sweepable_and_the_general_theory_answers() {
    // The planar co-rotating pair with one exciter moved outwards (anti-phase while symmetric,
    // 190 deg once asymmetric), and a support moved up: positions are parameters like any
    // other, and the general theory answers where the paper's does not apply.
    let text = r#"
base = "planar-corotating"
compute = "both"
[overrides]
duration = 20.0
[[axis]]
path = "rotor[1].position[0]"
values = [0.25, 0.6]
[[axis]]
path = "support[0].position[1]"
values = [0.0, 0.1]
"#;
    let p = plan(text);
    assert_eq!(p.len(), 4);
    let m = p.model(&p.values(3)).expect("valid machine");
    assert_eq!(m.machine().rotors()[1].position[0], 0.6);
    assert_eq!(m.machine().body().supports[0].position[1], 0.1);
    let rep = sweep::run(&p, &RunOptions::default(), &Silent).expect("sweep runs");
    let t = &rep.table;
    let status = t.texts("status").unwrap();
    assert!(status.iter().all(|s| s == "ok"), "{status:?}");
    let theory = t.texts("w1_theory_2alpha_deg").unwrap();
    let sim = t.texts("w1_2alpha_deg").unwrap();
    for (k, expected) in [(0, 180.0), (1, 180.0), (2, 190.0), (3, 190.0)] {
        let th: f64 = theory[k].parse().unwrap();
        let si: f64 = sim[k].parse().unwrap();
        assert!(
            vibrosync::units::wrap_pm180(th - expected).abs() < 2.0,
            "point {k}: theory {th}"
        );
        assert!(
            vibrosync::units::wrap_pm180(si - th).abs() < 0.5,
            "point {k}: simulation {si} vs theory {th}"
        );
    }
}

#[test]
fn fractional_values_of_an_integer_parameter_are_refused_at_their_place() {
    let e = plan_err(&short_with_axes(
        "[[axis]]\npath = \"motor[0].pole_pairs\"\nvalues = [2.0, 2.5, 3.0]\n",
    ));
    assert_eq!(
        e,
        "sweep description is invalid:\n  - axis[0].values[1]: must be a whole number (motor[0].pole_pairs is an integer parameter), got 2.5"
    );
}

#[test]
fn a_base_that_is_a_directory_is_named_as_such() {
    let dir = scratch("base-dir");
    std::fs::create_dir_all(&dir).unwrap();
    let text = format!(
        "base = \"{}\"\ncompute = \"theory\"\n[[axis]]\npath = \"eta\"\nvalues = [1.0]\n",
        dir.display()
    );
    let e = plan_err(&text);
    assert!(
        e.contains("base: cannot be read: is a directory, not a scenario file"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shares_cover_the_grid_once_and_merge_into_the_unsharded_table() {
    let p = plan(&short_with_axes(GRID));
    let full = scratch("shard-full");
    sweep::run(
        &p,
        &RunOptions {
            threads: Some(2),
            dir: Some(&full),
            shard: None,
        },
        &Silent,
    )
    .expect("runs");
    let mut dirs = Vec::new();
    let mut seen = Vec::new();
    for k in 1..=4 {
        // Four shares of six points: shares 1 and 2 hold two points, 3 and 4 one.
        let d = scratch(&format!("shard-{k}"));
        let shard = sweep::Shard { k, n: 4 };
        let rep = sweep::run(
            &p,
            &RunOptions {
                threads: Some(1),
                dir: Some(&d),
                shard: Some(shard),
            },
            &Silent,
        )
        .expect("share runs");
        let idx: Vec<usize> = rep
            .table
            .numbers("index")
            .expect("index")
            .iter()
            .map(|&i| i as usize)
            .collect();
        assert_eq!(idx, (0..6).filter(|i| i % 4 == k - 1).collect::<Vec<_>>());
        seen.extend(idx);
        dirs.push(d);
    }
    seen.sort();
    assert_eq!(seen, (0..6).collect::<Vec<_>>());
    let merged = scratch("shard-merged");
    let rep = sweep::merge(&dirs, &merged).expect("merges");
    assert!(rep.missing.is_empty());
    assert_eq!(
        std::fs::read_to_string(merged.join("points.csv")).expect("merged table"),
        std::fs::read_to_string(full.join("points.csv")).expect("full table")
    );
    // The merged header is the unsharded one: a run on it computes nothing.
    assert_eq!(
        std::fs::read_to_string(merged.join("sweep.json")).expect("header"),
        std::fs::read_to_string(full.join("sweep.json")).expect("header")
    );
    // Without the third share: its point (index 2) is missing, named by its parameters.
    let part = scratch("shard-part");
    let rep = sweep::merge(&[dirs[0].clone(), dirs[1].clone(), dirs[3].clone()], &part)
        .expect("merges what there is");
    assert_eq!(rep.missing.len(), 1);
    assert_eq!(rep.missing[0].index, 2);
    assert_eq!(
        rep.missing[0].to_string(),
        "point 2 (r_psi = 1.1, eta = 0.8) of share 3/4"
    );
    assert!(rep.table.is_none() && !part.join("points.csv").exists());
}

/// Stops the sweep once `after` points have finished.
struct StopAfter(AtomicUsize, usize);

impl Observer for StopAfter {
    fn point_finished(&self, _r: &PointRecord) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }
    fn cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst) >= self.1
    }
}

#[test]
fn a_cancelled_sweep_keeps_its_finished_points_and_resumes_to_the_same_table() {
    let p = plan(&short_with_axes(GRID));
    let full = scratch("cancel-full");
    let opts = |d| RunOptions {
        threads: Some(1),
        dir: Some(d),
        shard: None,
    };
    sweep::run(&p, &opts(&full), &Silent).expect("runs");
    let d = scratch("cancel");
    let e = sweep::run(&p, &opts(&d), &StopAfter(AtomicUsize::new(0), 2)).unwrap_err();
    // One thread: the third point is never started.
    assert!(
        matches!(e, SweepError::Cancelled { done: 2, total: 6 }),
        "{e}"
    );
    assert!(!d.join("points.csv").exists());
    let journal = std::fs::read_to_string(d.join("points.jsonl")).expect("journal");
    assert_eq!(journal.lines().count(), 2);
    let rep = sweep::run(&p, &opts(&d), &Silent).expect("resumes");
    assert_eq!((rep.computed, rep.skipped), (4, 2));
    assert_eq!(
        std::fs::read_to_string(d.join("points.csv")).expect("table"),
        std::fs::read_to_string(full.join("points.csv")).expect("table")
    );
}

#[test]
fn the_directory_lock_is_released_empty_and_a_killed_runs_pid_is_taken_over() {
    use vibrosync::sweep::store::{Store, LOCK};
    let d = scratch("lock");
    let p = plan(&short_with_axes(
        "[[axis]]\npath = \"eta\"\nvalues = [1.0]\n",
    ));
    {
        let (s, _) = Store::open(&d, &p).expect("opens");
        assert_eq!(
            std::fs::read_to_string(d.join(LOCK)).unwrap(),
            format!("{}\n", std::process::id())
        );
        assert_eq!(s.lock_taken_over(), None);
        // A second store of the same process on the same directory (Python's resume after a
        // KeyboardInterrupt, with the first still referenced) is not refused.
        let (again, _) = Store::open(&d, &p).expect("same process: not refused");
        drop(again);
        assert!(!std::fs::read_to_string(d.join(LOCK)).unwrap().is_empty());
    }
    // Released cleanly: empty, and the next open takes over nothing.
    assert_eq!(std::fs::read_to_string(d.join(LOCK)).unwrap(), "");
    // A pid without a holder: a run that was killed. Taken over, and said so.
    std::fs::write(d.join(LOCK), "4000000\n").unwrap();
    let (s, _) = Store::open(&d, &p).expect("opens");
    assert_eq!(s.lock_taken_over(), Some(4_000_000));
    drop(s);
    // A sweep file that is a directory is named with the reason.
    let e = match Plan::load(d.to_str().unwrap()) {
        Ok(_) => panic!("a directory loaded as a sweep file"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("is a directory, not a sweep file"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

/// `exact = true`: the exact stability's columns for each window. On the paper's rig with a
/// lightly damped body in x (f_x = 5 N s/m) the full model's body x mode grows while the
/// averaged theory keeps the anti-phase state stable (`averaged_only`); with the paper's
/// damping both are stable, and the slowest rotor mode's rate is the averaged theory's within
/// 10 % (docs/stability.md). Without `exact` the columns are absent and the fingerprint is
/// another.
#[test]
fn exact_columns_show_where_the_averaged_theory_and_the_full_model_disagree() {
    let text = r#"
base = "paper-fig9"
compute = "theory"
exact = true
[overrides]
duration = 25.0
"rotor[1].initial_angle" = 0.3
schedule = [
    { t = 0.0, motor = "motor1", action = "on" },
    { t = 0.0, motor = "motor2", action = "on" },
]
[[axis]]
path = "body.damping.x"
values = [5.0, 270.0]
"#;
    let p = plan(text);
    let light = sweep::evaluate(&p, 0);
    let paper = sweep::evaluate(&p, 1);
    assert_eq!(light.status(), "ok");
    assert_eq!(paper.status(), "ok");
    let text_of = |r: &PointRecord, c: &str| r.get(c).and_then(Cell::as_text).unwrap().to_string();
    let num = |r: &PointRecord, c: &str| r.get(c).and_then(Cell::as_f64).unwrap();
    assert_eq!(text_of(&light, "w1_exact_verdict"), "unstable");
    assert_eq!(text_of(&light, "w1_exact_mode"), "body (x)");
    assert_eq!(text_of(&light, "w1_averaged_class"), "stable");
    assert_eq!(text_of(&light, "w1_exact_agreement"), "averaged_only");
    assert_eq!(
        light.get("w1_exact_agree").and_then(Cell::as_bool),
        Some(false)
    );
    assert!(num(&light, "w1_exact_rate_per_s") > 0.0);
    assert!(num(&light, "w1_exact_modulus") > 1.0);
    assert!((num(&light, "w1_exact_2alpha_deg") - 180.0).abs() < 1e-3);
    assert!(light.get("w1_exact_no_orbit").unwrap().is_missing());

    assert_eq!(text_of(&paper, "w1_exact_verdict"), "stable");
    assert_eq!(text_of(&paper, "w1_exact_agreement"), "both_stable");
    assert_eq!(
        paper.get("w1_exact_agree").and_then(Cell::as_bool),
        Some(true)
    );
    let (e, a) = (
        num(&paper, "w1_exact_rotor_rate_per_s"),
        num(&paper, "w1_averaged_rate_per_s"),
    );
    println!("slowest rotor mode: Floquet {e}/s, averaged {a}/s");
    assert!(e < 0.0 && ((e - a) / a).abs() < 0.1, "{e} {a}");
    // The journal's text form reads back to the same cells (the label and bool kinds).
    let back = PointRecord::from_text(light.index, light.text_cells());
    assert_eq!(back, light);
    assert_eq!(CellKind::of("w1_exact_agree"), CellKind::Bool);
    assert_eq!(CellKind::of("w1_exact_mode"), CellKind::Label);

    let without = plan(&text.replace("exact = true\n", ""));
    let r = sweep::evaluate(&without, 0);
    assert!(r.cells.iter().all(|(c, _)| !c.contains("exact")));
    assert_ne!(without.fingerprint, p.fingerprint);
}

#[test]
fn a_large_grid_is_estimated_at_its_corners_axis_ends_and_an_even_sample() {
    // 40 x 30 = 1200 points (beyond sweep::ESTIMATE_ALL_UP_TO), r_psi listed high to low.
    let p = plan(&short_with_axes(
        "[[axis]]\npath = \"r_psi\"\nfrom = 1.2\nto = 0.4\ncount = 40\n\
         [[axis]]\npath = \"eta\"\nfrom = 0.5\nto = 1.0\ncount = 30\n",
    ));
    assert!(p.len() > sweep::ESTIMATE_ALL_UP_TO);
    let (sample, how) = sweep::estimate_sample(&p, None);
    assert!(how.contains("corners"), "{how}");
    // The four corners, and each axis's ends with the other at its middle value (the 21st
    // lowest of r_psi's 40 values, listed high to low, is its 20th: index 19).
    for i in [
        0,
        29,
        39 * 30,
        39 * 30 + 29,
        19 * 30,
        19 * 30 + 29,
        15,
        39 * 30 + 15,
    ] {
        assert!(sample.contains(&i), "point {i} not in {sample:?}");
    }
    assert!(sample.len() <= 4 + 4 + 64, "{}", sample.len());
    assert!(sample.windows(2).all(|w| w[0] < w[1]), "sorted, no repeats");
    // A share's sample lies in the share, next to the points of the whole grid's.
    let share = sweep::Shard { k: 3, n: 7 };
    let (in_share, _) = sweep::estimate_sample(&p, Some(share));
    assert!(!in_share.is_empty() && in_share.iter().all(|&i| share.contains(i)));
    for i in [0, 39 * 30 + 29] {
        assert!(
            in_share.iter().any(|&j| j.abs_diff(i) < share.n),
            "no point of the share next to {i}: {in_share:?}"
        );
    }
    // A small grid is estimated at every point; the estimate sums them.
    let small = plan(&short_with_axes(
        "[[axis]]\npath = \"duration\"\nvalues = [0.5, 1.0, 2.0]\n",
    ));
    assert_eq!(sweep::estimate_sample(&small, None).0, vec![0, 1, 2]);
    let e = sweep::estimate(&small, None).expect("within the budget");
    assert_eq!((e.points, e.estimated), (3, 3));
    assert!(e.seconds > 0.0 && (e.seconds - 3.0 * e.mean_seconds).abs() < 1e-12 * e.seconds);
    // All the points: the sum; fewer: the mean per point.
    assert!(e.seconds_for(3) == e.seconds && e.seconds_for(1) == e.mean_seconds);
}

#[test]
fn a_sweep_whose_point_exceeds_the_budget_is_refused_before_anything_is_written() {
    let p = plan(&short_with_axes(
        "[[axis]]\npath = \"rotor[0].mass\"\nvalues = [7.6, 8.0]\n\
         [[axis]]\npath = \"solver.max_step\"\nvalues = [1e-3, 1e-8]\n",
    ));
    let dir = scratch("budget");
    let e = sweep::run(
        &p,
        &RunOptions {
            threads: Some(1),
            dir: Some(&dir),
            shard: None,
        },
        &Silent,
    )
    .expect_err("refused");
    let text = e.to_string();
    assert!(matches!(e, SweepError::Budget { index: 1, .. }), "{text}");
    assert!(
        text.starts_with(
            "point 1 (rotor[0].mass = 7.6, solver.max_step = 1e-8): run refused before it starts: estimated 1.500e8 steps"
        ),
        "{text}"
    );
    assert!(text.contains("solver.max_steps = 50000000"), "{text}");
    assert!(!dir.exists(), "nothing written");
    // A theory-only sweep simulates nothing: nothing to refuse.
    let mut theory = p.clone();
    theory.compute = sweep::Compute::Theory;
    assert_eq!(sweep::estimate(&theory, None).unwrap().estimated, 0);
}

const ANSWER_GRID: &str = r#"
base = "paper-fig9"
compute = "simulation"
[overrides]
duration = 10.0
"rotor[1].initial_angle" = 0.3
schedule = [
    { t = 0.0, motor = "motor1", action = "on" },
    { t = 0.0, motor = "motor2", action = "on" },
]
[[axis]]
path = "r_psi"
values = [0.6, 1.6]
[[axis]]
path = "eta"
values = [0.8, 1.0]
"#;

#[test]
fn the_answer_setting_is_used_unless_a_solver_field_is_set_and_is_said() {
    let p = plan(ANSWER_GRID);
    let m = p.model(&p.values(0)).expect("a machine");
    let s = m.run().solver();
    assert_eq!(s.method, vibrosync::model::Method::Dp54);
    assert_eq!(s.rtol, sweep::ANSWER_RTOL);
    assert_eq!(s.max_step, sweep::ANSWER_MAX_STEP);
    assert!(p.solver.contains("answer setting"), "{}", p.solver);
    // The scenario's own solver on request, and where the overrides set a solver field.
    let own = plan(&format!("solver = \"scenario\"\n{ANSWER_GRID}"));
    let s = *own.model(&own.values(0)).expect("a machine").run().solver();
    assert_eq!(
        (s.method, s.rtol),
        (vibrosync::model::Method::Dop853, 1e-10)
    );
    assert!(
        own.solver.contains("solver = \"scenario\""),
        "{}",
        own.solver
    );
    let set = plan(&ANSWER_GRID.replace(
        "duration = 10.0",
        "duration = 10.0\n\"solver.max_step\" = 0.005",
    ));
    let s = *set.model(&set.values(0)).expect("a machine").run().solver();
    assert_eq!(
        (s.method, s.max_step),
        (vibrosync::model::Method::Dop853, 0.005)
    );
    assert!(set.solver.contains("set it"), "{}", set.solver);
    // Another mode is refused with the field, the value and the rule; the fingerprints differ.
    let e = plan_err(&format!("solver = \"fast\"\n{ANSWER_GRID}"));
    assert!(
        e.contains("solver") && e.contains("\"fast\"") && e.contains("\"answer\""),
        "{e}"
    );
    assert_ne!(p.fingerprint, own.fingerprint);
}

#[test]
fn the_answer_setting_gives_the_scenario_settings_answers_within_1e_3() {
    // Region I (r_psi = 1.6) and II (0.6), equal and unequal rotors: every window's speeds
    // and phase difference against dop853 at rtol 1e-10 (docs/sweeps.md).
    let fast = sweep::run(&plan(ANSWER_GRID), &RunOptions::default(), &Silent).expect("runs");
    let own = plan(&format!("solver = \"scenario\"\n{ANSWER_GRID}"));
    let tight = sweep::run(&own, &RunOptions::default(), &Silent).expect("runs");
    let (f, t) = (&fast.table, &tight.table);
    assert_eq!(f.texts("status"), t.texts("status"));
    assert_eq!(f.texts("w1_synchronized"), t.texts("w1_synchronized"));
    for c in ["w1_speed_rpm_1", "w1_speed_rpm_2", "w1_2alpha_deg"] {
        let (a, b) = (f.numbers(c).expect("column"), t.numbers(c).expect("column"));
        for (x, y) in a.iter().zip(&b) {
            let d = if c.ends_with("deg") {
                ((x - y + 180.0).rem_euclid(360.0) - 180.0).abs()
            } else {
                (x - y).abs()
            };
            assert!(d < 1e-3, "{c}: {x} against {y}");
        }
    }
}

#[test]
fn the_windows_samples_alone_give_the_whole_trajectorys_windows_bit_for_bit() {
    // paper-fig9's three intervals, and a general machine.
    for name in ["paper-fig9", "linear-screen"] {
        let model = vibrosync::scenarios::builtin(name)
            .expect("built-in")
            .validate()
            .expect("valid");
        let d = vibrosync::dynamics::Dynamics::with_energy(&model, false);
        let whole = vibrosync::simulate::simulate_dynamics(&d).expect("runs");
        let windows = vibrosync::analysis::steady_windows(&model);
        let part = vibrosync::simulate::simulate_spans(&d, true, &windows).expect("runs");
        assert!(
            part.trajectory.t.len() < whole.trajectory.t.len() / 2,
            "{name}"
        );
        let a = vibrosync::analysis::analyze_windows(&model, &whole.trajectory);
        let b = vibrosync::analysis::analyze_windows(&model, &part.trajectory);
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "{name}");
        assert_eq!(whole.stats.rhs_evaluations, part.stats.rhs_evaluations);
        assert_eq!(whole.final_state, part.final_state);
    }
}
