//! Solver statistics pinned in a snapshot (`tests/snapshots/solver_stats.json`): a change that
//! makes the integrators work harder (more evaluations, steps or rejections) fails here and
//! shows in review as a diff of that file. After an intended change, regenerate it with
//! `UPDATE_SNAPSHOTS=1 cargo test --release -p vibrosync --test solver_stats` and commit the
//! diff with the reason.

use std::collections::BTreeMap;
use vibrosync::bench::{self, FAST_MAX_STEP, FAST_METHOD, FAST_RTOL};
use vibrosync::dynamics::Dynamics;
use vibrosync::integrator::Stats;
use vibrosync::model::{Method, SolverOptions};
use vibrosync::scenarios::builtin;
use vibrosync::simulate::{simulate, StateRecord};

const SNAPSHOT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/snapshots/solver_stats.json"
);

fn physical(name: &str, method: Method, rtol: f64, max_step: f64) -> Stats {
    stats_of(
        &builtin(name).unwrap().validate().unwrap(),
        method,
        rtol,
        max_step,
    )
}

fn stats_of(model: &vibrosync::Model, method: Method, rtol: f64, max_step: f64) -> Stats {
    let d = Dynamics::with_energy(model, false);
    let solver = SolverOptions {
        method,
        rtol,
        max_step,
        ..*model.run().solver()
    };
    bench::run_once(&d, &solver, &mut StateRecord::default()).unwrap()
}

fn measured() -> BTreeMap<String, Stats> {
    let mut m = BTreeMap::new();
    for name in ["paper-fig9", "paper-fig10"] {
        let model = builtin(name).unwrap().validate().unwrap();
        m.insert(
            format!("simulate {name} (scenario default: dop853 rtol 1e-10, energy accumulators)"),
            simulate(&model).unwrap().stats,
        );
        m.insert(
            format!("bench {name} (dop853 rtol 1e-8 max_step 0.01)"),
            physical(name, Method::Dop853, 1e-8, 0.01),
        );
        m.insert(
            format!("bench {name} (ark436 rtol 3e-4 max_step 0.05)"),
            physical(name, Method::Ark436, 3e-4, 0.05),
        );
        m.insert(
            format!("bench {name} (the fast setting)"),
            physical(name, FAST_METHOD, FAST_RTOL, FAST_MAX_STEP),
        );
    }
    // The kernel benchmark's other runs: quasi-static motors, and 80 s (which crosses the
    // flux floor of the switched-off motor).
    let mut qs = builtin("paper-fig9").unwrap();
    for mt in &mut qs.motors {
        mt.model = Some("quasi-static".into());
    }
    let qs = qs.validate().unwrap();
    m.insert(
        "bench paper-fig9 quasi-static motors (the fast setting)".into(),
        stats_of(&qs, FAST_METHOD, FAST_RTOL, FAST_MAX_STEP),
    );
    let mut long = builtin("paper-fig9").unwrap();
    long.duration = 80.0;
    m.insert(
        "bench paper-fig9 for 80 s (the fast setting)".into(),
        stats_of(
            &long.validate().unwrap(),
            FAST_METHOD,
            FAST_RTOL,
            FAST_MAX_STEP,
        ),
    );
    m
}

#[test]
fn solver_work_matches_the_snapshot() {
    let now = measured();
    let text = serde_json::to_string_pretty(&now).unwrap() + "\n";
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(SNAPSHOT, &text).unwrap();
        println!("wrote {SNAPSHOT}");
        return;
    }
    let pinned: BTreeMap<String, serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(SNAPSHOT).expect("snapshot file exists"))
            .expect("snapshot parses");
    let mut diffs = Vec::new();
    for (k, v) in &now {
        let v = serde_json::to_value(v).unwrap();
        match pinned.get(k) {
            Some(p) if *p == v => {}
            Some(p) => diffs.push(format!("{k}: pinned {p}, now {v}")),
            None => diffs.push(format!("{k}: not in the snapshot, now {v}")),
        }
    }
    for k in pinned.keys().filter(|k| !now.contains_key(*k)) {
        diffs.push(format!("{k}: in the snapshot, no longer measured"));
    }
    assert!(
        diffs.is_empty(),
        "solver statistics changed (regenerate with UPDATE_SNAPSHOTS=1 if intended):\n{}",
        diffs.join("\n")
    );
}
