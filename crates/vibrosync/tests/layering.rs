//! The library's module layering (crate docs, "Layers"): every module may use only the modules
//! of the layers below it and its own. The test reads the sources and fails on any `crate::`
//! path outside a module's allowed set, or on a module missing from the table.

use std::collections::BTreeSet;
use std::path::Path;

/// Each top-level module and the modules it may use (besides itself).
const ALLOWED: &[(&str, &[&str])] = &[
    // Bottom: no dependencies.
    ("units", &[]),
    ("error", &[]),
    ("fastmath", &[]),
    ("linalg", &[]),
    // What an interrupted process leaves on disk (a process-wide registry).
    ("interrupt", &[]),
    // Motion types from the response (shared by the simulator's analysis and the theory).
    ("motion", &["linalg"]),
    // Where each resolved parameter came from (plain data).
    ("provenance", &["units"]),
    // Collecting violations and resolved parameters.
    ("field_check", &["error", "provenance"]),
    // The scenario format.
    ("spec", &["error"]),
    // The motor kinds: their parameters, equations and validation.
    ("motor", &["provenance", "field_check", "spec"]),
    // The validated machine and run.
    (
        "model",
        &[
            "units",
            "error",
            "linalg",
            "provenance",
            "field_check",
            "spec",
            "motor",
        ],
    ),
    ("scenarios", &["error", "spec", "model"]),
    // Numerical integration knows nothing of the machine.
    ("integrator", &["error"]),
    // Equations of motion.
    (
        "dynamics",
        &["error", "fastmath", "linalg", "model", "motor"],
    ),
    // The averaged theory: the machine, never the simulator.
    (
        "theory",
        &[
            "units",
            "error",
            "linalg",
            "motion",
            "model",
            "motor",
            "scenarios",
        ],
    ),
    // Time-domain simulation and its analysis.
    ("simulate", &["error", "model", "integrator", "dynamics"]),
    // Vibration as it is measured, and the passage through the resonances.
    (
        "measure",
        &[
            "units", "linalg", "motion", "model", "motor", "dynamics", "simulate",
        ],
    ),
    (
        "resonance",
        &["units", "error", "model", "dynamics", "simulate"],
    ),
    (
        "analysis",
        &[
            "units",
            "motion",
            "model",
            "dynamics",
            "simulate",
            "measure",
            "resonance",
        ],
    ),
    // The sampled run as a table of named columns with units (CSV); its support-force
    // columns are measure's.
    (
        "trajectory_table",
        &["units", "model", "dynamics", "simulate", "measure"],
    ),
    // Runs streamed to disk, their summary built on the fly.
    (
        "stream",
        &[
            "error",
            "model",
            "simulate",
            "resonance",
            "analysis",
            "trajectory_table",
        ],
    ),
    // Applications on top.
    (
        "bench",
        &[
            "units",
            "error",
            "model",
            "integrator",
            "dynamics",
            "simulate",
            "analysis",
        ],
    ),
    (
        "stability",
        &[
            "units",
            "error",
            "linalg",
            "spec",
            "model",
            "integrator",
            "dynamics",
            "simulate",
            "analysis",
            "theory",
        ],
    ),
    (
        "check",
        &[
            "units",
            "error",
            "spec",
            "model",
            "simulate",
            "analysis",
            "theory",
            "resonance",
        ],
    ),
    (
        "sweep",
        &[
            "units",
            "error",
            "interrupt",
            "spec",
            "model",
            "scenarios",
            "dynamics",
            "simulate",
            "measure",
            "analysis",
            "theory",
            "stability",
        ],
    ),
    // How the cost grows with the duration, the rotors and the sweep's points.
    (
        "scaling",
        &[
            "error",
            "spec",
            "model",
            "scenarios",
            "integrator",
            "dynamics",
            "simulate",
            "bench",
            "sweep",
        ],
    ),
    (
        "design",
        &[
            "units",
            "error",
            "model",
            "analysis",
            "resonance",
            "theory",
            "stability",
            "check",
            "sweep",
        ],
    ),
];

/// `crate::name` paths used in code (comments and doc comments are skipped: doc links may
/// point anywhere; so is everything from a `#[cfg(test)]` on: unit tests may use any module
/// to build their cases).
fn crate_uses(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(k) = rest.find("crate::") {
            let after = &rest[k + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if name.is_empty() {
                // `use crate::{a, b}` would hide its modules from this test.
                out.insert("{".to_string());
            } else {
                out.insert(name);
            }
            rest = after;
        }
    }
    out
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).expect("source directory") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_module_uses_only_the_layers_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    assert!(files.len() > 10, "found only {} source files", files.len());
    let mut violations = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" {
            continue;
        }
        let Some((_, allowed)) = ALLOWED.iter().find(|(m, _)| *m == module) else {
            violations.push(format!(
                "{}: module `{module}` is not in the layering table",
                rel.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(f).unwrap();
        for used in crate_uses(&text) {
            if used == "{" {
                violations.push(format!(
                    "{}: `use crate::{{...}}` hides which modules it uses: name each path",
                    rel.display()
                ));
                continue;
            }
            let is_root_reexport =
                ["Error", "Result", "FieldError", "Model", "Spec"].contains(&used.as_str());
            let target = match used.as_str() {
                "Error" | "Result" | "FieldError" => "error",
                "Model" => "model",
                "Spec" => "spec",
                m => m,
            };
            if target != module && !allowed.contains(&target) {
                violations.push(format!(
                    "{}: `{module}` uses `crate::{used}`{}, which is not below it",
                    rel.display(),
                    if is_root_reexport { " (re-export)" } else { "" }
                ));
            }
        }
    }
    assert!(
        violations.is_empty(),
        "layering violated:\n{}",
        violations.join("\n")
    );
}

#[test]
fn the_checker_sees_uses_and_skips_comments() {
    let text = "use crate::model::Model;\n/// [`crate::simulate::simulate`]\nlet x = crate::units::rpm(1.0); // crate::theory\n#[cfg(test)]\nuse crate::sweep;\n";
    let got: Vec<String> = crate_uses(text).into_iter().collect();
    assert_eq!(got, ["model", "units"]);
    assert!(crate_uses("use crate::{model, spec};").contains("{"));
}

#[test]
fn the_table_is_acyclic_and_names_only_known_modules() {
    let known: BTreeSet<&str> = ALLOWED.iter().map(|(m, _)| *m).collect();
    // Each module may use only modules listed before it: the table is in layer order.
    for (i, (m, deps)) in ALLOWED.iter().enumerate() {
        for d in *deps {
            assert!(known.contains(d), "{m} lists unknown module {d}");
            let j = ALLOWED.iter().position(|(n, _)| n == d).unwrap();
            assert!(j < i, "{m} may use {d}, which is not listed before it");
        }
    }
}

#[test]
fn the_crate_docs_show_the_same_layers() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let rows: Vec<&str> = lib
        .lines()
        .skip_while(|l| !l.starts_with("//! | layer | module | may use |"))
        .skip(2)
        .take_while(|l| l.starts_with("//! |"))
        .collect();
    assert!(rows.len() > 10, "the layer table of lib.rs was not found");
    let mut documented: Vec<(String, BTreeSet<String>)> = Vec::new();
    for row in rows {
        let cells: Vec<&str> = row.trim_start_matches("//! ").split('|').collect();
        // | layer | modules | may use |: the module names are the backticked words.
        let modules: Vec<String> = cells[2]
            .split('`')
            .skip(1)
            .step_by(2)
            .map(|m| m.to_string())
            .collect();
        let uses: BTreeSet<String> = cells[3]
            .split(':')
            .next()
            .unwrap()
            .split(',')
            .map(|u| u.trim().to_string())
            .filter(|u| !u.is_empty() && u != "nothing")
            .collect();
        for m in modules {
            documented.push((m, uses.clone()));
        }
    }
    for (m, allowed) in ALLOWED {
        let doc = documented
            .iter()
            .find(|(d, _)| d == m)
            .unwrap_or_else(|| panic!("lib.rs's layer table lacks `{m}`"));
        let allowed: BTreeSet<String> = allowed.iter().map(|a| a.to_string()).collect();
        assert_eq!(doc.1, allowed, "lib.rs's layer table for `{m}`");
    }
    assert_eq!(documented.len(), ALLOWED.len(), "{documented:?}");
}
