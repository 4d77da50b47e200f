//! The terminal output through the real binary: `--quiet` prints nothing on success and still
//! writes every file, `--verbose` lists every parameter not from the scenario, the default
//! output is short, every `--help` ends with an example that runs, and `vibrosync sweeps`
//! lists the built-in sweeps and prints each as a TOML file that loads back as the same sweep.

use std::path::Path;
use std::process::Output;

mod common;

fn run_in(cwd: &Path, args: &[&str]) -> Output {
    common::vibrosync()
        .current_dir(cwd)
        .args(args)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn assert_ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {:?}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The names of the parameters of a summary that did not come from the scenario.
fn not_from_scenario(summary: &Path) -> Vec<String> {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
    json["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["source"] != "scenario")
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect()
}

/// The subcommands named in the top-level help (without `help`).
fn subcommands() -> Vec<String> {
    let o = common::vibrosync().arg("--help").output().unwrap();
    assert_ok(&o, "--help");
    stdout(&o)
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect()
}

fn help_of(cmd: &[&str]) -> String {
    let o = common::vibrosync()
        .args(cmd)
        .arg("--help")
        .output()
        .unwrap();
    assert_ok(&o, &format!("{cmd:?} --help"));
    stdout(&o)
}

/// The example command lines of a help text: the lines `  vibrosync ...` after its `Example`
/// heading, without a shell redirection.
fn examples(help: &str) -> Vec<Vec<String>> {
    help.lines()
        .skip_while(|l| !l.starts_with("Example"))
        .filter_map(|l| l.strip_prefix("  vibrosync "))
        .map(|l| {
            let l = l.split('>').next().unwrap();
            l.split_whitespace().map(str::to_string).collect()
        })
        .collect()
}

#[test]
fn quiet_prints_nothing_on_success_and_still_writes_the_files() {
    let dir = common::fresh_dir("cli_polish", "quiet");
    let sweep = dir.join("small.toml");
    std::fs::write(
        &sweep,
        "name = \"small\"\nbase = \"paper-fig9\"\ncompute = \"theory\"\n\n[[axis]]\npath = \"r_psi\"\nvalues = [0.6, 1.1]\n",
    )
    .unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &[
                "simulate",
                "paper-fig9",
                "--out",
                "sim",
                "--no-plots",
                "--quiet",
            ],
            &[
                "sim/trajectory.csv",
                "sim/summary.json",
                "sim/manifest.json",
            ],
        ),
        (
            &["analyze", "paper-fig9", "--json", "analyze.json", "-q"],
            &["analyze.json"],
        ),
        (
            &["stability", "paper-fig9", "--json", "stability.json", "-q"],
            &["stability.json"],
        ),
        (
            &[
                "figures",
                "paper-fig9",
                "--vs",
                "r_psi",
                "--from",
                "0.5",
                "--to",
                "1.5",
                "--count",
                "5",
                "--out",
                "vs",
                "-q",
            ],
            &["vs/vs-r_psi.csv", "vs/vs-r_psi.png"],
        ),
        (
            &[
                "sweep",
                "small.toml",
                "--out",
                "sw",
                "--threads",
                "1",
                "--quiet",
            ],
            &["sw/points.csv"],
        ),
    ];
    for (args, files) in cases {
        let o = run_in(&dir, args);
        assert_ok(&o, &format!("{args:?}"));
        assert_eq!(stdout(&o), "", "{args:?} printed on stdout");
        assert_eq!(
            String::from_utf8_lossy(&o.stderr),
            "",
            "{args:?} printed on stderr"
        );
        for f in *files {
            assert!(dir.join(f).is_file(), "{args:?} did not write {f}");
        }
    }
    // The quiet output is the same run: the summary equals that of a run that talks.
    let o = run_in(
        &dir,
        &["simulate", "paper-fig9", "--out", "sim2", "--summary-only"],
    );
    assert_ok(&o, "simulate");
    assert!(stdout(&o).contains("synchronized"));
    let o = run_in(
        &dir,
        &[
            "simulate",
            "paper-fig9",
            "--out",
            "sim3",
            "--summary-only",
            "-q",
        ],
    );
    assert_ok(&o, "simulate -q");
    let strip_wall = |p: &str| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(p)).unwrap()).unwrap();
        v["solver"]["wall_seconds"] = serde_json::Value::Null;
        v
    };
    assert_eq!(
        strip_wall("sim2/summary.json"),
        strip_wall("sim3/summary.json")
    );
    // An error is still printed, with the error's exit status.
    let o = run_in(&dir, &["simulate", "no-such-scenario", "-q"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(stdout(&o), "");
    assert!(String::from_utf8_lossy(&o.stderr).starts_with("error: "));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_quiet_prints_only_its_overall_verdict_and_verbose_its_defaults() {
    let dir = common::fresh_dir("cli_polish", "check");
    let o = run_in(&dir, &["check", "paper-fig9", "--out", "c", "--quiet"]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(
        stdout(&o),
        "check paper-fig9: exit status 0: every verdict passes\n"
    );
    assert!(dir.join("c/report.html").is_file() && dir.join("c/check.json").is_file());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("c/check.json")).unwrap()).unwrap();
    let defaults = json["simulated"]["defaults"].as_array().unwrap().len();
    assert!(defaults > 5, "{defaults} defaults");
    // Default: the count line, no list.
    let o = run_in(&dir, &["check", "paper-fig9", "--out", "c"]);
    assert_ok(&o, "check");
    let text = stdout(&o);
    assert!(
        text.contains(&format!("{defaults} parameters not from the scenario")),
        "{text}"
    );
    assert!(!text.contains("solver.rtol"), "{text}");
    // The theory's assumptions are still said.
    assert!(text.contains("The averaged theory assumes operation far from resonance"));
    // --verbose: one row per default.
    let o = run_in(&dir, &["check", "paper-fig9", "--out", "c", "--verbose"]);
    assert_ok(&o, "check --verbose");
    let verbose = stdout(&o);
    for d in json["simulated"]["defaults"].as_array().unwrap() {
        let name = d.as_str().unwrap().split(" = ").next().unwrap();
        assert!(
            verbose.lines().any(|l| l.trim_start().starts_with(name)),
            "{name} missing in\n{verbose}"
        );
    }
    assert_eq!(
        verbose.lines().count(),
        text.lines().count() + defaults + 1,
        "the table adds its heading, its header and one row per default, for the count line"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_says_how_many_defaults_and_lists_every_one_with_verbose() {
    let dir = common::fresh_dir("cli_polish", "verbose");
    let o = run_in(
        &dir,
        &["simulate", "paper-fig9", "--out", "s", "--summary-only"],
    );
    assert_ok(&o, "simulate");
    let short = stdout(&o);
    let names = not_from_scenario(&dir.join("s/summary.json"));
    assert!(names.iter().any(|n| n == "solver.rtol"), "{names:?}");
    assert!(
        short.contains(&format!(
            "{} parameters not from the scenario (defaults/derived): see summary.json `parameters`, or --verbose",
            names.len()
        )),
        "{short}"
    );
    assert!(!short.contains("solver.rtol"), "{short}");
    // Short: the header, the count, the modes, four lines per window (speeds and phases,
    // motion, measured vibration, supports and motors), the passages, notes, energy, solver,
    // the folder; no line of the whole list.
    assert!(short.lines().count() <= 30, "{short}");
    assert!(short.lines().all(|l| l.len() < 400), "{short}");

    let o = run_in(
        &dir,
        &[
            "simulate",
            "paper-fig9",
            "--out",
            "s",
            "--summary-only",
            "-v",
        ],
    );
    assert_ok(&o, "simulate -v");
    let verbose = stdout(&o);
    let rows: Vec<&str> = verbose
        .lines()
        .skip_while(|l| !l.starts_with("not from the scenario"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .collect();
    assert_eq!(rows.len(), names.len() + 1, "{verbose}");
    let header = rows[0];
    let value_col = header.find("value").unwrap();
    let source_col = header.find("source").unwrap();
    for (row, name) in rows[1..].iter().zip(&names) {
        assert!(row.trim_start().starts_with(name.as_str()), "{row}");
        // Aligned: every source at the header's column.
        let src = &row[source_col..];
        assert!(
            ["default", "derived", "override"]
                .iter()
                .any(|s| src.starts_with(s)),
            "{row}"
        );
        assert_ne!(&row[value_col..value_col + 1], " ", "{row}");
    }
    let rtol = rows.iter().find(|r| r.contains("solver.rtol")).unwrap();
    assert!(rtol.contains("1e-10") && rtol.contains("default"), "{rtol}");
    // Everything else is the same (but the solver's wall time).
    let rest = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.contains("not from the scenario") && !rows.contains(l))
            .filter(|l| !l.starts_with("solver:"))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(rest(&short), rest(&verbose));
    assert_eq!(
        verbose.lines().count(),
        short.lines().count() + names.len() + 1
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_help_ends_with_an_example_of_its_own_command() {
    let cmds = subcommands();
    for c in [
        "simulate",
        "check",
        "sweep",
        "analyze",
        "stability",
        "figures",
        "bench",
        "motor",
        "scenarios",
        "sweeps",
    ] {
        assert!(cmds.iter().any(|x| x == c), "{c} missing from {cmds:?}");
    }
    for c in &cmds {
        let help = help_of(&[c]);
        let ex = examples(&help);
        assert!(!ex.is_empty(), "{c} --help has no example:\n{help}");
        assert!(ex.iter().all(|e| e[0] == *c), "{c}: {ex:?}");
    }
    assert!(!examples(&help_of(&[])).is_empty());
    assert!(help_of(&["check"]).contains("0 every verdict passes, 3 warnings"));
}

#[test]
fn the_examples_of_the_help_texts_run() {
    let dir = common::fresh_dir("cli_polish", "examples");
    let mut ran = 0;
    for c in subcommands() {
        for ex in examples(&help_of(&[&c])) {
            let line = ex.join(" ");
            // The built-in sweeps (84 and 400 points, with their shares and merge) and the
            // work-precision experiment take 5 to 10 s each on two cores; their options are
            // tested by sweep_cli.rs, sweep_shard_cli.rs and bench_cli.rs.
            if c == "sweep" || line.contains("--work-precision") {
                continue;
            }
            let args: Vec<&str> = ex.iter().map(String::as_str).collect();
            let o = run_in(&dir, &args);
            assert_ok(&o, &line);
            ran += 1;
        }
    }
    assert!(ran >= 10, "{ran} examples ran");
    assert!(dir.join("out/stability-r_psi/continuation.csv").is_file());
    assert!(dir.join("out/paper-fig9/trajectory.csv").is_file());
    assert!(dir.join("out/check-fig9/report.html").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweeps_lists_the_built_in_sweeps_and_prints_each_as_a_sweep_file() {
    let dir = common::fresh_dir("cli_polish", "sweeps");
    let o = run_in(&dir, &["sweeps"]);
    assert_ok(&o, "sweeps");
    let list = stdout(&o);
    let names = vibrosync::sweep::builtin_names();
    assert_eq!(list.lines().count(), names.len(), "{list}");
    for n in &names {
        assert!(
            list.lines().any(|l| l.starts_with(&format!("{n} "))),
            "{n} in {list}"
        );
        let o = run_in(&dir, &["sweeps", n]);
        assert_ok(&o, n);
        let file = dir.join(format!("{n}.toml"));
        std::fs::write(&file, &o.stdout).unwrap();
        // The printed file is the same sweep: same points, same fingerprint.
        let printed = vibrosync::sweep::Plan::load(file.to_str().unwrap()).unwrap();
        let builtin = vibrosync::sweep::Plan::load(n).unwrap();
        assert_eq!(printed.name, *n);
        assert_eq!(printed.fingerprint, builtin.fingerprint);
        assert!(!printed.axes.is_empty());
    }
    let o = run_in(&dir, &["sweeps", "no-such-sweep"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no-such-sweep") && names.iter().all(|n| err.contains(n)),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
