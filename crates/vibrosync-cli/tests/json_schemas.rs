//! Every JSON file the tool writes for the built-in scenarios and the user example against its
//! published JSON Schema (docs/schemas/*.schema.json), and docs/outputs.md against the schemas.
//!
//! The validator is the small subset of JSON Schema (draft 2020-12) that the schemas use:
//! `type`, `properties`, `required`, `additionalProperties`, `items`, `anyOf`, `oneOf`, `enum`,
//! `const` and `$ref` to `#/$defs/...`; any other keyword fails the test, so a schema cannot
//! rely on a rule that is not checked. On top of the schema: a `null` is accepted only where the
//! schema allows it *and* its description says when it is null (a number absent with a
//! documented reason), so that a NaN written as `null` fails.

mod common;

use common::{fresh_dir, vibrosync};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn schema(name: &str) -> Value {
    let p = repo().join(format!("docs/schemas/{name}.schema.json"));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const KNOWN: &[&str] = &[
    "$schema",
    "title",
    "description",
    "$defs",
    "type",
    "properties",
    "required",
    "additionalProperties",
    "items",
    "anyOf",
    "oneOf",
    "enum",
    "const",
    "$ref",
];

fn type_ok(t: &str, v: &Value) -> bool {
    match t {
        "null" => v.is_null(),
        "boolean" => v.is_boolean(),
        "integer" => v.is_i64() || v.is_u64(),
        "number" => v.is_number(),
        "string" => v.is_string(),
        "array" => v.is_array(),
        "object" => v.is_object(),
        other => panic!("unknown type {other}"),
    }
}

/// Validates `v` against `s` (root `root` for `$ref`); pushes every violation with its path.
fn validate(root: &Value, s: &Value, v: &Value, path: &str, errs: &mut Vec<String>) {
    validate_in(root, s, v, path, errs, "");
}

/// [`validate`] inside a schema whose description is `outer` (an `anyOf` alternative or a
/// `$ref` inherits the description of the field that holds it).
fn validate_in(
    root: &Value,
    s: &Value,
    v: &Value,
    path: &str,
    errs: &mut Vec<String>,
    outer: &str,
) {
    let Some(obj) = s.as_object() else {
        panic!("{path}: schema is not an object")
    };
    for k in obj.keys() {
        assert!(
            KNOWN.contains(&k.as_str()),
            "{path}: keyword {k} is not checked by this validator"
        );
    }
    let desc = obj
        .get("description")
        .and_then(Value::as_str)
        .unwrap_or(outer);
    if let Some(r) = obj.get("$ref").and_then(Value::as_str) {
        let name = r.strip_prefix("#/$defs/").expect("local $ref");
        validate_in(root, &root["$defs"][name], v, path, errs, desc);
    }
    if let Some(t) = obj.get("type") {
        let types: Vec<&str> = match t {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().map(|x| x.as_str().unwrap()).collect(),
            _ => panic!("{path}: bad type"),
        };
        if !types.iter().any(|t| type_ok(t, v)) {
            errs.push(format!("{path}: {v} is not of type {types:?}"));
            return;
        }
        if v.is_null() && !desc.contains("null") {
            errs.push(format!(
                "{path}: null allowed by the schema without a documented reason"
            ));
        }
    }
    if let Some(e) = obj.get("enum").and_then(Value::as_array) {
        if !e.contains(v) {
            errs.push(format!("{path}: {v} not in {e:?}"));
        }
    }
    if let Some(c) = obj.get("const") {
        if c != v {
            errs.push(format!("{path}: {v} is not {c}"));
        }
    }
    for (kw, one) in [("anyOf", false), ("oneOf", true)] {
        if let Some(alts) = obj.get(kw).and_then(Value::as_array) {
            let mut inner = Vec::new();
            let ok = alts
                .iter()
                .filter(|a| {
                    let mut e = Vec::new();
                    validate_in(root, a, v, path, &mut e, desc);
                    let good = e.is_empty();
                    inner.extend(e);
                    good
                })
                .count();
            if ok == 0 || (one && ok > 1) {
                errs.push(format!(
                    "{path}: {ok} of the {kw} alternatives match ({})",
                    inner.into_iter().take(3).collect::<Vec<_>>().join("; ")
                ));
            }
        }
    }
    if let Value::Object(m) = v {
        let props = obj.get("properties").and_then(Value::as_object);
        if let Some(req) = obj.get("required").and_then(Value::as_array) {
            for r in req {
                let r = r.as_str().unwrap();
                if !m.contains_key(r) {
                    errs.push(format!("{path}: required field {r} missing"));
                }
            }
        }
        for (k, x) in m {
            let p = format!("{path}.{k}");
            match props.and_then(|p| p.get(k)) {
                Some(ps) => validate(root, ps, x, &p, errs),
                None => match obj.get("additionalProperties") {
                    Some(Value::Bool(false)) => errs.push(format!("{p}: not in the schema")),
                    Some(a @ Value::Object(_)) => validate(root, a, x, &p, errs),
                    _ => {}
                },
            }
        }
    }
    if let (Value::Array(a), Some(items)) = (v, obj.get("items")) {
        for (i, x) in a.iter().enumerate() {
            validate(root, items, x, &format!("{path}[{i}]"), errs);
        }
    }
}

fn check_file(schema_name: &str, file: &Path) {
    let s = schema(schema_name);
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let v: Value = serde_json::from_str(&text).unwrap();
    let mut errs = Vec::new();
    validate(&s, &s, &v, "", &mut errs);
    assert!(
        errs.is_empty(),
        "{} against {schema_name}.schema.json:\n  {}",
        file.display(),
        errs.iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n  ")
    );
}

fn run(args: &[&str]) {
    let out = vibrosync().args(args).arg("--quiet").output().unwrap();
    // `check` exits 3 (warnings) or 4 (a failure) for its verdicts (docs/check.md); anything
    // else but 0 is an error.
    let code = out.status.code().unwrap_or(-1);
    assert!(
        [0, 3, 4].contains(&code),
        "vibrosync {args:?}: {code}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every JSON of one scenario: analyze (paper or general, and general), summary.json,
/// check.json, stability.
fn all_outputs(scenario: &str, tag: &str) {
    let d = fresh_dir("json_schemas", tag);
    let p = |f: &str| d.join(f);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    run(&["analyze", scenario, "--json", &s(&p("analyze.json"))]);
    check_file("analyze", &p("analyze.json"));
    run(&[
        "analyze",
        scenario,
        "--general",
        "--json",
        &s(&p("general.json")),
    ]);
    check_file("analyze", &p("general.json"));
    run(&[
        "simulate",
        scenario,
        "--summary-only",
        "--out",
        &s(&p("sim")),
    ]);
    check_file("summary", &p("sim/summary.json"));
    run(&["check", scenario, "--out", &s(&p("check"))]);
    check_file("check", &p("check/check.json"));
    run(&["stability", scenario, "--json", &s(&p("stability.json"))]);
    check_file("stability", &p("stability.json"));
}

#[test]
fn paper_fig9_outputs_match_their_schemas() {
    all_outputs("paper-fig9", "paper-fig9");
}

#[test]
fn analyze_exact_writes_the_stability_object_inside_the_analysis() {
    let d = fresh_dir("json_schemas", "exact");
    let f = d.join("exact.json");
    run(&[
        "analyze",
        "paper-fig10",
        "--exact",
        "--json",
        f.to_str().unwrap(),
    ]);
    check_file("analyze", &f);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    let st = schema("stability");
    let mut errs = Vec::new();
    validate(
        &st,
        &st,
        &v["exact_stability"],
        ".exact_stability",
        &mut errs,
    );
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(v["theory"], "paper");
}

#[test]
fn paper_fig10_outputs_match_their_schemas() {
    all_outputs("paper-fig10", "paper-fig10");
}

#[test]
fn linear_screen_outputs_match_their_schemas() {
    all_outputs("linear-screen", "linear-screen");
}

#[test]
fn planar_corotating_outputs_match_their_schemas() {
    all_outputs("planar-corotating", "planar-corotating");
}

#[test]
fn four_exciter_outputs_match_their_schemas() {
    all_outputs("four-exciter", "four-exciter");
}

#[test]
fn the_user_example_outputs_match_their_schemas() {
    let ex = repo().join("examples/nameplate-vf-start.toml");
    all_outputs(ex.to_str().unwrap(), "example");
}

#[test]
fn every_built_in_scenario_is_covered() {
    let out = vibrosync().arg("scenarios").output().unwrap();
    let names: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect();
    assert_eq!(
        names,
        [
            "paper-fig9",
            "paper-fig10",
            "linear-screen",
            "planar-corotating",
            "four-exciter"
        ],
        "a new built-in scenario needs its test here"
    );
}

#[test]
fn the_validator_rejects_what_the_schemas_rule_out() {
    let s = schema("summary");
    let text = std::fs::read_to_string(repo().join("docs/schemas/summary.schema.json")).unwrap();
    assert!(text.contains("\"additionalProperties\": false"));
    let mut good = serde_json::json!({});
    let mut errs = Vec::new();
    validate(&s, &s, &good, "", &mut errs);
    assert!(
        errs.iter()
            .any(|e| e.contains("required field scenario missing")),
        "{errs:?}"
    );
    // A NaN written as null where a number is required.
    good = serde_json::json!({"energy": {"closure_error_j": null}});
    errs.clear();
    validate(&s, &s, &good, "", &mut errs);
    assert!(
        errs.iter()
            .any(|e| e.starts_with(".energy.closure_error_j: null is not of type")),
        "{errs:?}"
    );
    // A field the schema does not know.
    good = serde_json::json!({"energy": {"closure_error": 1.0}});
    errs.clear();
    validate(&s, &s, &good, "", &mut errs);
    assert!(
        errs.iter()
            .any(|e| e.contains(".energy.closure_error: not in the schema")),
        "{errs:?}"
    );
    // "inf" only where the schema allows an infinite number.
    let c = schema("check");
    let mut errs = Vec::new();
    validate(
        &c,
        &c["properties"]["theory"]["properties"]["margin"],
        &serde_json::json!("inf"),
        ".theory.margin",
        &mut errs,
    );
    assert!(errs.is_empty(), "{errs:?}");
    validate(
        &c,
        &c["properties"]["theory"]["properties"]["zeta"],
        &serde_json::json!("lots"),
        ".theory.zeta",
        &mut errs,
    );
    assert!(!errs.is_empty());
    // The analyze schema: no null anywhere.
    let a = schema("analyze");
    assert!(!serde_json::to_string(&a).unwrap().contains("\"null\""));
}

/// The field paths of a schema: `a.b`, `a[].b` for arrays of objects, `a.*` for maps.
fn schema_paths(root: &Value, s: &Value, path: &str, out: &mut Vec<String>) {
    if let Some(r) = s.get("$ref").and_then(Value::as_str) {
        let name = r.strip_prefix("#/$defs/").unwrap();
        return schema_paths(root, &root["$defs"][name], path, out);
    }
    if let Some(p) = s.get("properties").and_then(Value::as_object) {
        for (k, x) in p {
            let q = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            out.push(q.clone());
            schema_paths(root, x, &q, out);
        }
    }
    if let Some(a @ Value::Object(_)) = s.get("additionalProperties") {
        let q = format!("{path}.*");
        out.push(q.clone());
        schema_paths(root, a, &q, out);
    }
    if let Some(i) = s.get("items") {
        schema_paths(root, i, &format!("{path}[]"), out);
    }
}

/// The `| `field` | type | meaning |` rows of the table under the docs/outputs.md heading
/// `marker`: (field, meaning).
fn doc_rows(marker: &str) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(repo().join("docs/outputs.md")).unwrap();
    let start = text
        .find(marker)
        .unwrap_or_else(|| panic!("docs/outputs.md has no section {marker}"));
    let rest = &text[start + marker.len()..];
    let end = rest.find("\n#").unwrap_or(rest.len());
    rest[..end]
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| {
            let (field, rest) = l.split_once('`')?;
            Some((field.to_string(), rest.rsplit('|').nth(1)?.to_string()))
        })
        .collect()
}

/// The sub-paths of `all` under `prefix` (`prefix.a`, `prefix[].b`), without the prefix.
fn under(all: &[String], prefix: &str) -> Vec<String> {
    all.iter()
        .filter_map(|p| p.strip_prefix(prefix))
        .filter(|r| r.starts_with('.') || r.starts_with('['))
        .map(str::to_string)
        .collect()
}

/// The docs' rows for a schema are exactly its field paths; a row "fields as `X` of
/// summary.json" stands for the fields of summary.json's `X`, which the schema must have
/// there.
fn docs_match(marker: &str, root: &Value, s: &Value) {
    let mut want = Vec::new();
    schema_paths(root, s, "", &mut want);
    let summary = schema("summary");
    let mut summary_paths = Vec::new();
    schema_paths(&summary, &summary, "", &mut summary_paths);
    let rows = doc_rows(marker);
    let mut got: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    for (field, meaning) in &rows {
        let Some(rest) = meaning.split("fields as `").nth(1) else {
            continue;
        };
        let as_of = rest.split('`').next().unwrap();
        let theirs = under(&summary_paths, as_of);
        let ours = under(&want, field);
        assert!(
            !theirs.is_empty() && theirs == ours,
            "{marker}: {field} is documented as summary.json's {as_of}, but its fields differ"
        );
        got.extend(ours.iter().map(|p| format!("{field}{p}")));
    }
    let missing: Vec<&String> = want.iter().filter(|p| !got.contains(p)).collect();
    // A row for an array's items (`a[]`) stands beside the array's own row (`a`).
    let extra: Vec<&String> = got
        .iter()
        .filter(|p| !want.contains(p))
        .filter(|p| {
            !p.strip_suffix("[]")
                .is_some_and(|a| want.iter().any(|w| w == a))
        })
        .collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "docs/outputs.md {marker}: not documented {missing:?}; documented but not written {extra:?}"
    );
}

#[test]
fn docs_list_exactly_the_fields_the_tool_writes() {
    let a = schema("analyze");
    docs_match(
        "### `analyze --json` (paper's theory)",
        &a,
        &a["$defs"]["paper"],
    );
    docs_match(
        "### `analyze --json` (general theory)",
        &a,
        &a["$defs"]["general"],
    );
    let s = schema("summary");
    docs_match("### `summary.json`", &s, &s);
    let c = schema("check");
    docs_match("### `check.json`", &c, &c);
    let st = schema("stability");
    docs_match("### `stability --json`", &st, &st);
    let sw = schema("sweep");
    docs_match("#### `sweep.json`", &sw, &sw);
    docs_match(
        "#### `points.jsonl` (each line)",
        &sw,
        &sw["$defs"]["journal_line"],
    );
}

/// A small sweep, whole and as a share, writes a header and a journal that match
/// sweep.schema.json (the share's header has `shard` and `axis_values`).
#[test]
fn sweep_headers_and_journal_lines_match_their_schema() {
    let d = fresh_dir("json_schemas", "sweep");
    let desc = d.join("small.toml");
    std::fs::write(
        &desc,
        r#"
name = "small"
base = "paper-fig9"
compute = "both"
overrides = { duration = 4.0, schedule = [{ t = 0.0, motor = "motor1", action = "on" }, { t = 0.0, motor = "motor2", action = "on" }] }

[[axis]]
path = "r_psi"
values = [0.6, 1.1]
"#,
    )
    .unwrap();
    let s = schema("sweep");
    let line = &s["$defs"]["journal_line"];
    for (tag, shard) in [("whole", None), ("share", Some("1/2"))] {
        let out = d.join(tag);
        let mut args = vec![
            "sweep",
            desc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(k) = shard {
            args.extend(["--shard", k]);
        }
        run(&args);
        check_file("sweep", &out.join("sweep.json"));
        let header: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap())
                .unwrap();
        assert_eq!(header.get("shard").is_some(), shard.is_some(), "{header}");
        let journal = std::fs::read_to_string(out.join("points.jsonl")).unwrap();
        let lines: Vec<&str> = journal.lines().collect();
        assert_eq!(lines.len(), if shard.is_some() { 1 } else { 2 });
        for (i, l) in lines.iter().enumerate() {
            let v: Value = serde_json::from_str(l).unwrap();
            let mut errs = Vec::new();
            validate(&s, line, &v, &format!("points.jsonl:{}", i + 1), &mut errs);
            assert!(errs.is_empty(), "{errs:?}");
        }
    }
}

/// The fuzzer's seeds and findings (fuzz/seeds/scenario, fuzz/regressions/scenario;
/// docs/fuzzing.md): every one that is a valid scenario gets every JSON output checked against
/// its schema, so a NaN written as `null` or an infinity the schema does not allow fails here
/// (the findings hold the undamped body whose zeta is infinite and a machine without a steady
/// state).
#[test]
fn the_fuzzers_valid_seeds_and_findings_outputs_match_their_schemas() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut files: Vec<std::path::PathBuf> = ["fuzz/seeds/scenario", "fuzz/regressions/scenario"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut valid = 0;
    for f in &files {
        let probe = fresh_dir("json_schemas", "seed-probe");
        let out = vibrosync()
            .args([
                "simulate",
                f.to_str().unwrap(),
                "--summary-only",
                "--quiet",
                "--out",
            ])
            .arg(probe.join("sim"))
            .output()
            .unwrap();
        match out.status.code() {
            // Refused as a scenario (a fragment of the docs, an invalid seed): nothing written.
            Some(2) => continue,
            Some(0) => {}
            c => panic!("{}: simulate exited {c:?}", f.display()),
        }
        valid += 1;
        let tag = format!("seed-{}", f.file_stem().unwrap().to_string_lossy());
        all_outputs(f.to_str().unwrap(), &tag);
    }
    assert!(
        valid >= 3,
        "only {valid} of {} seeds are valid scenarios",
        files.len()
    );
}
