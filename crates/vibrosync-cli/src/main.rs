//! The `vibrosync` command line.

mod analyze_cmd;
mod arrow_out;
mod bench_cmd;
mod check_cmd;
mod figures_cmd;
mod figures_vs_cmd;
mod motor_cmd;
mod output;
mod plot;
mod scaling_cmd;
mod scenario_arg;
mod simulate_cmd;
mod stability_cmd;
mod sweep_cmd;
mod terminal;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "vibrosync",
    version,
    about = "Self-synchronization of eccentric rotors on a vibrating body",
    after_help = "Examples:\n  vibrosync simulate paper-fig9 --out out/paper-fig9\n  vibrosync check paper-fig9 --out out/check-fig9\n  vibrosync scenarios paper-fig9 > my-machine.toml\n\n`vibrosync COMMAND --help` shows each command's options and an example."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `--quiet`: for the commands that write files.
#[derive(clap::Args)]
struct Quiet {
    /// Print nothing on success (errors still go to stderr); the exit status tells the outcome.
    #[arg(long, short)]
    quiet: bool,
}

/// `--quiet` and `--verbose`: for the commands whose summary lists the parameters not taken
/// from the scenario.
#[derive(clap::Args)]
struct Talk {
    /// Print nothing on success (errors still go to stderr; `check` prints its one-line overall
    /// verdict); the exit status tells the outcome.
    #[arg(long, short, conflicts_with = "verbose")]
    quiet: bool,
    /// List every parameter not taken from the scenario (defaults, derived values) as a table
    /// with its value, unit, source and note, instead of their count.
    #[arg(long, short)]
    verbose: bool,
}

/// The `after_help` of `check`: its example and exit status.
const CHECK_HELP: &str = "Example:\n  vibrosync check paper-fig9 --out out/check-fig9\n\nExit status: 0 every verdict passes, 3 warnings (no failure), 4 a failure, 2 an error (bad input, a folder that cannot be written). With --quiet, only the line `check NAME: exit status N: WORDS` is printed.";

#[derive(Subcommand)]
enum Command {
    /// Time-domain simulation of the full electromechanical model.
    #[command(after_help = "Example:\n  vibrosync simulate paper-fig9 --out out/paper-fig9")]
    Simulate {
        /// Built-in scenario name or path to a scenario TOML file.
        #[arg(default_value = vibrosync::scenarios::DEFAULT)]
        scenario: String,
        /// Output directory (default out/simulate-SCENARIO); replaced whole by each run
        /// (docs/outputs.md).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write only summary.json (no trajectory, no pictures).
        #[arg(long)]
        summary_only: bool,
        /// Relative tolerance of the integrator (overrides the scenario).
        #[arg(long)]
        rtol: Option<f64>,
        /// Do not draw pictures.
        #[arg(long)]
        no_plots: bool,
        /// Extra trajectory.csv columns, comma-separated: velocity, acceleration, power, forces
        /// (docs/measured.md); the default table is unchanged without them.
        #[arg(long, value_delimiter = ',')]
        columns: Vec<String>,
        /// Keep every N-th sample in trajectory.csv (1: all).
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// Files of the trajectory, comma-separated: csv (trajectory.csv), arrow
        /// (trajectory.arrow, Arrow IPC / Feather v2 for pandas.read_feather); both are written
        /// as the run goes (docs/outputs.md).
        #[arg(long, value_delimiter = ',', default_value = "csv")]
        format: Vec<String>,
        #[command(flatten)]
        talk: Talk,
        /// Run even when the run's estimated computing time or memory exceeds the budget
        /// (docs/limits.md); the step budget solver.max_steps still applies.
        #[arg(long)]
        allow_long: bool,
    },
    /// Design check: will it synchronize, in which state, how robustly, what if a motor fails,
    /// what to change; terminal output and DIR/report.html.
    #[command(after_help = CHECK_HELP)]
    Check {
        /// Built-in scenario name or path to a scenario TOML file.
        #[arg(default_value = vibrosync::scenarios::DEFAULT)]
        scenario: String,
        /// Output directory of the report.
        #[arg(long, default_value = "out/check")]
        out: PathBuf,
        /// One line per question (for CI logs).
        #[arg(long)]
        compact: bool,
        /// A scenario parameter to look for the nearest change of the stable state along (the
        /// sweep's path syntax: rotor[1].position[0], support[0].stiffness[1], spacing, ...);
        /// repeatable. Scanned +-100 % of its value with the general theory.
        #[arg(long = "along", value_name = "PATH")]
        along: Vec<String>,
        #[command(flatten)]
        talk: Talk,
        /// Run even when the run's estimated computing time or memory exceeds the budget
        /// (docs/limits.md); the step budget solver.max_steps still applies.
        #[arg(long)]
        allow_long: bool,
    },
    /// Sweep a grid of machines (theory and/or simulation) in parallel; DIR/points.csv and maps.
    /// `vibrosync sweep merge DIR... --out DIR` joins the directories of shares (--shard) into
    /// the table of the whole sweep.
    #[command(
        after_help = "Examples:\n  vibrosync sweep paper-transmission --out out/sweep-paper-transmission\n  vibrosync sweep paper-regions --shard 1/2 --out out/regions-1\n  vibrosync sweep paper-regions --shard 2/2 --out out/regions-2\n  vibrosync sweep merge out/regions-1 out/regions-2 --out out/regions\n\n`vibrosync sweeps` lists the built-in sweeps, `vibrosync sweeps NAME` prints one as TOML."
    )]
    Sweep {
        /// Built-in sweep name (paper-regions, paper-transmission) or path to a sweep TOML file;
        /// or `merge` followed by the directories to merge (a sweep file named `merge`: `./merge`).
        sweep: String,
        /// With `merge`: the sweep directories to join.
        dirs: Vec<PathBuf>,
        /// Output directory (default `out/sweep-NAME`); rerunning on it resumes the sweep.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Compute only share K of N (K = 1..N; point i is in share i mod N + 1) into its own
        /// directory, for a batch scheduler's array tasks; join them with `sweep merge`.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Worker threads, 1 to 256 (default: one per core, at most one per point).
        #[arg(long)]
        threads: Option<usize>,
        /// Do not draw maps.
        #[arg(long)]
        no_plots: bool,
        /// Print nothing on success, no progress bar (errors still go to stderr).
        #[arg(long, short)]
        quiet: bool,
        /// Run even when the run's estimated computing time or memory exceeds the budget
        /// (docs/limits.md); the step budget solver.max_steps still applies.
        #[arg(long)]
        allow_long: bool,
    },
    /// Averaged theory (docs/theory.md): synchronization condition, stable phase, speed and
    /// stability for each motor configuration of the scenario's schedule.
    #[command(
        after_help = "Example:\n  vibrosync analyze paper-fig10 --json out/analyze-fig10.json"
    )]
    Analyze {
        /// Built-in scenario name or path to a scenario TOML file.
        #[arg(default_value = vibrosync::scenarios::DEFAULT)]
        scenario: String,
        /// Also write the results as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Use the formulas as printed in the paper (for comparison only).
        #[arg(long)]
        as_printed: bool,
        /// Use the general theory (any machine, docs/theory.md §14) even where the paper's
        /// applies; machines beyond the paper's geometry always get it.
        #[arg(long)]
        general: bool,
        /// Also the exact stability of each configuration (the full model's Floquet
        /// multipliers, docs/stability.md) beside the averaged verdict.
        #[arg(long)]
        exact: bool,
        #[command(flatten)]
        quiet: Quiet,
        /// Run even when the run's estimated computing time or memory exceeds the budget
        /// (docs/limits.md); the step budget solver.max_steps still applies.
        #[arg(long)]
        allow_long: bool,
    },
    /// Exact stability of the synchronous motion (docs/stability.md): the periodic orbit of the
    /// full model by Newton shooting and its Floquet multipliers, for each motor configuration
    /// of the schedule, beside the averaged theory's eigenvalues.
    #[command(
        after_help = "Examples:\n  vibrosync stability paper-fig9 --json out/stability-fig9.json\n  vibrosync stability paper-fig9 --vary r_psi 0.8 1.2 --steps 5 --out out/stability-r_psi"
    )]
    Stability {
        /// Built-in scenario name or path to a scenario TOML file.
        #[arg(default_value = vibrosync::scenarios::DEFAULT)]
        scenario: String,
        /// Also write the results as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Follow the orbits along a parameter (a sweep path, e.g. r_psi or
        /// body.stiffness.x) from FROM to TO: each orbit the start of the next, every change of
        /// stability bracketed by bisection; writes DIR/continuation.csv, .png, .svg.
        #[arg(long, num_args = 3, value_names = ["PATH", "FROM", "TO"], allow_negative_numbers = true)]
        vary: Option<Vec<String>>,
        /// Parameter values of the continuation (evenly spaced, ends included).
        #[arg(long, default_value_t = 21)]
        steps: usize,
        /// Output directory of the continuation (default out/stability-SCENARIO).
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        quiet: Quiet,
        /// Run even when the run's estimated computing time or memory exceeds the budget
        /// (docs/limits.md); the step budget solver.max_steps still applies.
        #[arg(long)]
        allow_long: bool,
    },
    /// Data (CSV) and pictures (PNG, SVG) of the paper's Figs. 2-7 from the averaged theory;
    /// with SCENARIO --vs PATH, the same kind of curves for that machine against one parameter
    /// from the general theory (DIR/vs-PATH.csv, .png, .svg).
    #[command(
        after_help = "Examples:\n  vibrosync figures --out out/figures\n  vibrosync figures paper-fig9 --vs r_psi --from 0.2 --to 2 --out out/figures-r_psi"
    )]
    Figures {
        /// Built-in scenario name or path to a scenario TOML file (with --vs).
        scenario: Option<String>,
        /// Parameter path to vary, as in sweeps: rotor[1].mass, body.stiffness.x, r_psi, eta,
        /// radius, spacing (with SCENARIO).
        #[arg(long)]
        vs: Option<String>,
        /// First value of the parameter (with --vs).
        #[arg(long, allow_negative_numbers = true)]
        from: Option<f64>,
        /// Last value of the parameter, > --from (with --vs).
        #[arg(long, allow_negative_numbers = true)]
        to: Option<f64>,
        /// Number of evenly spaced values, 2 to 2000 (with --vs; default 101).
        #[arg(long)]
        count: Option<usize>,
        /// Output directory.
        #[arg(long, default_value = "out/figures")]
        out: PathBuf,
        /// Use the formulas as printed in the paper where they differ from the corrected ones
        /// (the paper's figures only).
        #[arg(long)]
        as_printed: bool,
        #[command(flatten)]
        quiet: Quiet,
    },
    /// Wall time, solver work and measured accuracy of a run (all states at the sample rate
    /// into memory, no files), or the work-precision diagram of every method.
    #[command(
        after_help = "Examples:\n  vibrosync bench paper-fig9 --repeat 5\n  vibrosync bench paper-fig9 --work-precision --out out/bench\n  vibrosync bench --scaling --out out/scaling"
    )]
    Bench {
        /// Built-in scenario name or path to a scenario TOML file [default: paper-fig9].
        scenario: Option<String>,
        /// Timed repetitions in this process [default: 20; 3 with --scaling].
        #[arg(long, allow_negative_numbers = true, value_parser = parse_repeat)]
        repeat: Option<usize>,
        /// Also write the results as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Method: dp54, dop853, rk4 or ark436 (default: the fast setting, docs/performance.md).
        #[arg(long)]
        method: Option<String>,
        /// Relative tolerance (default: the fast setting).
        #[arg(long)]
        rtol: Option<f64>,
        /// Largest step, s (default: the fast setting).
        #[arg(long)]
        max_step: Option<f64>,
        /// Accuracy against wall time for every method over a range of tolerances: table and
        /// log-log picture in --out.
        #[arg(long)]
        work_precision: bool,
        /// How the cost grows: wall time against simulated duration (10 s .. 1 h) and rotors
        /// (1 .. 16), sweep time against points (theory only and with simulation); table,
        /// fitted log-log slopes and pictures in --out (docs/performance.md §11).
        #[arg(long)]
        scaling: bool,
        /// With --scaling: every grid shrunk (seconds, for a test of the measurement).
        #[arg(long)]
        quick: bool,
        /// Output directory of the work-precision or scaling table and picture.
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
    },
    /// Each motor as the simulation uses it: its circuit (fitted to its nameplate or given),
    /// supply, rating, and the nameplate's figures against the model (docs/motors.md).
    #[command(after_help = "Example:\n  vibrosync motor paper-fig9 --json out/motors-fig9.json")]
    Motor {
        /// Built-in scenario name or path to a scenario TOML file.
        #[arg(default_value = vibrosync::scenarios::DEFAULT)]
        scenario: String,
        /// Also write the motors as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// List the built-in scenarios, or print one as TOML.
    #[command(
        after_help = "Examples:\n  vibrosync scenarios\n  vibrosync scenarios paper-fig9 > my-machine.toml"
    )]
    Scenarios {
        /// Name of a built-in scenario to print.
        name: Option<String>,
    },
    /// List the built-in sweeps, or print one as TOML (a start for a sweep file of one's own,
    /// docs/sweeps.md).
    #[command(
        after_help = "Examples:\n  vibrosync sweeps\n  vibrosync sweeps paper-regions > my-sweep.toml"
    )]
    Sweeps {
        /// Name of a built-in sweep to print.
        name: Option<String>,
    },
}

impl Command {
    /// Whether `--allow-long` was given (commands without the option: never).
    fn allow_long(&self) -> bool {
        match self {
            Command::Simulate { allow_long, .. }
            | Command::Check { allow_long, .. }
            | Command::Sweep { allow_long, .. }
            | Command::Analyze { allow_long, .. }
            | Command::Stability { allow_long, .. } => *allow_long,
            _ => false,
        }
    }

    /// Whether `--quiet` was given (commands without the option: never).
    fn quiet(&self) -> bool {
        match self {
            Command::Simulate { talk, .. } | Command::Check { talk, .. } => talk.quiet,
            Command::Sweep { quiet, .. } => *quiet,
            Command::Analyze { quiet, .. }
            | Command::Stability { quiet, .. }
            | Command::Figures { quiet, .. } => quiet.quiet,
            Command::Bench { .. }
            | Command::Motor { .. }
            | Command::Scenarios { .. }
            | Command::Sweeps { .. } => false,
        }
    }
}

/// `--repeat`: a whole number; a negative one is read as a value, not as an unknown option, and
/// refused with the rule that the bench command applies to every value ([1, MAX_REPEAT]).
fn parse_repeat(s: &str) -> Result<usize, String> {
    let rule = format!("must lie within [1, {}]", vibrosync::bench::MAX_REPEAT);
    match s.trim().parse::<i128>() {
        Ok(v) if v >= 0 => usize::try_from(v).map_err(|_| format!("{rule}, got {v}")),
        Ok(v) => Err(format!("{rule}, got {v}")),
        Err(_) => Err(format!("{rule}, got '{s}'")),
    }
}

/// `vibrosync sweeps [NAME]`: the built-in sweeps, one line each (name and description), or the
/// TOML text of one.
fn sweeps(name: Option<&str>) -> Result<()> {
    match name {
        Some(n) => match vibrosync::sweep::builtin_text(n) {
            Some(text) => print!("{text}"),
            None => anyhow::bail!(
                "NAME: \"{n}\" must be a built-in sweep ({})",
                vibrosync::sweep::builtin_names().join(", ")
            ),
        },
        None => {
            for (n, text) in vibrosync::sweep::BUILTIN {
                let spec = vibrosync::sweep::SweepSpec::from_toml(text)?;
                println!("{n:<19} {}", spec.description.unwrap_or_default());
            }
        }
    }
    Ok(())
}

fn main() {
    // Behave like other Unix tools when the reader of stdout goes away (`vibrosync ... | head`):
    // end quietly instead of panicking on a broken pipe.
    #[cfg(unix)]
    // SAFETY: restoring the default action of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // SIGINT and SIGTERM: clean up, say what is left, exit 130 / 143 (docs/outputs.md).
    output::on_signal();
    // A panic after an interruption (a write into a folder the cleanup removed) waits for the
    // process to end instead of ending it with another status.
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        vibrosync::interrupt::critical(|| ());
        report(info);
    }));
    let r = run();
    // The end is a critical section: after an interruption the signal's thread ends the
    // process (its status, not this one's); an error caused by its cleanup is never printed.
    vibrosync::interrupt::critical(|| {
        let code = match r {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e:#}");
                2
            }
        };
        // Ended here, inside the section: a signal from now on changes nothing.
        let _ = std::io::Write::flush(&mut std::io::stdout());
        std::process::exit(code)
    });
}

/// Runs the command; `Ok` carries the exit status (`check`'s verdicts; 0 for every other
/// command).
fn run() -> Result<i32> {
    let cli = Cli::parse();
    terminal::set_quiet(cli.command.quiet());
    vibrosync::simulate::set_allow_long(cli.command.allow_long());
    let done: Result<()> = match cli.command {
        Command::Simulate {
            scenario,
            out,
            summary_only,
            rtol,
            no_plots,
            columns,
            every,
            format,
            talk,
            ..
        } => {
            let mut formats = Vec::new();
            for f in &format {
                let t = simulate_cmd::TableFormat::parse(f.trim()).ok_or_else(|| {
                    anyhow::anyhow!("--format: \"{f}\" is not a trajectory format (csv, arrow)")
                })?;
                if !formats.contains(&t) {
                    formats.push(t);
                }
            }
            anyhow::ensure!(
                !formats.is_empty(),
                "--format: must name at least one format (csv, arrow)"
            );
            let columns = columns
                .iter()
                .map(|c| {
                    vibrosync::trajectory_table::ExtraColumns::parse(c.trim()).ok_or_else(|| {
                        anyhow::anyhow!(
                            "--columns: \"{c}\" is not a column group (velocity, acceleration, power, forces)"
                        )
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            anyhow::ensure!(every >= 1, "--every: must be at least 1, got {every}");
            if let Some(r) = rtol {
                anyhow::ensure!(
                    r.is_finite() && (1e-14..=1e-2).contains(&r),
                    "--rtol: must lie within [1e-14, 1e-2], got {r}"
                );
            }
            let out = out.unwrap_or_else(|| {
                let stem = std::path::Path::new(&scenario)
                    .file_stem()
                    .map_or("scenario".into(), |s| s.to_string_lossy().to_string());
                PathBuf::from("out").join(format!("simulate-{}", output::safe_name(&stem)))
            });
            simulate_cmd::run(&simulate_cmd::SimulateArgs {
                scenario: &scenario,
                out: &out,
                summary_only,
                rtol,
                no_plots,
                columns: &columns,
                every,
                verbose: talk.verbose,
                formats: &formats,
            })
        }
        Command::Check {
            scenario,
            out,
            compact,
            along,
            talk,
            ..
        } => {
            return check_cmd::run(&check_cmd::CheckArgs {
                scenario: &scenario,
                out: &out,
                compact,
                along: &along,
                verbose: talk.verbose,
                quiet: talk.quiet,
            })
        }
        Command::Sweep {
            sweep,
            dirs,
            out,
            shard,
            threads,
            no_plots,
            quiet: _,
            ..
        } if sweep == "merge" => sweep_cmd::merge(&sweep_cmd::MergeArgs {
            dirs: &dirs,
            out: out.as_deref(),
            shard: shard.as_deref(),
            threads,
            no_plots,
        }),
        Command::Sweep {
            sweep,
            dirs,
            out,
            shard,
            threads,
            no_plots,
            quiet: _,
            ..
        } => {
            if let Some(d) = dirs.first() {
                anyhow::bail!(
                    "unexpected argument '{}': `vibrosync sweep SWEEP` takes one sweep (to join directories: `vibrosync sweep merge DIR... --out DIR`)",
                    d.display()
                );
            }
            sweep_cmd::run(&sweep_cmd::SweepArgs {
                sweep: &sweep,
                out: out.as_deref(),
                shard: shard.as_deref(),
                threads,
                no_plots,
            })
        }
        Command::Stability {
            scenario,
            json,
            vary,
            steps,
            out,
            quiet: _,
            ..
        } => match vary {
            None => stability_cmd::run(&scenario, json.as_deref()),
            Some(v) => stability_cmd::vary(&stability_cmd::VaryArgs {
                scenario: &scenario,
                path: &v[0],
                from: &v[1],
                to: &v[2],
                steps,
                out: out.as_deref(),
                json: json.as_deref(),
            }),
        },
        Command::Analyze {
            scenario,
            json,
            as_printed,
            general,
            exact,
            quiet: _,
            ..
        } => analyze_cmd::run(&analyze_cmd::AnalyzeArgs {
            scenario: &scenario,
            json: json.as_deref(),
            as_printed,
            general,
            exact,
        }),
        Command::Bench {
            scenario,
            repeat,
            json,
            method,
            rtol,
            max_step,
            work_precision,
            scaling,
            quick,
            out,
        } => bench_cmd::run(&bench_cmd::BenchArgs {
            scenario: scenario.as_deref(),
            repeat,
            json: json.as_deref(),
            method: method.as_deref(),
            rtol,
            max_step,
            work_precision,
            scaling,
            quick,
            out: &out,
        }),
        Command::Figures {
            scenario,
            vs,
            from,
            to,
            count,
            out,
            as_printed,
            quiet: _,
        } => match (scenario, vs) {
            (None, None) => {
                let given = [
                    (from.is_some(), "--from"),
                    (to.is_some(), "--to"),
                    (count.is_some(), "--count"),
                ];
                if let Some((_, o)) = given.iter().find(|g| g.0) {
                    anyhow::bail!("{o}: needs SCENARIO and --vs PATH (curves against a parameter)");
                }
                figures_cmd::run(&figures_cmd::FiguresArgs {
                    out: &out,
                    as_printed,
                })
            }
            (Some(scenario), Some(path)) => {
                anyhow::ensure!(
                    !as_printed,
                    "--as-printed: applies to the paper's figures only, not to the general theory of --vs"
                );
                let from = from.ok_or_else(|| {
                    anyhow::anyhow!("--from: the first value of {path} is needed with --vs")
                })?;
                let to = to.ok_or_else(|| {
                    anyhow::anyhow!("--to: the last value of {path} is needed with --vs")
                })?;
                figures_vs_cmd::run(&figures_vs_cmd::VsArgs {
                    scenario: &scenario,
                    path: &path,
                    from,
                    to,
                    count: count.unwrap_or(figures_vs_cmd::DEFAULT_COUNT),
                    out: &out,
                })
            }
            (Some(scenario), None) => anyhow::bail!(
                "--vs: needed with SCENARIO '{scenario}' (the parameter path to vary, e.g. --vs r_psi); without SCENARIO, figures draws the paper's Figs. 2-7"
            ),
            (None, Some(path)) => anyhow::bail!(
                "SCENARIO: needed with --vs {path} (a built-in scenario name or a scenario file)"
            ),
        },
        Command::Motor { scenario, json } => motor_cmd::run(&scenario, json.as_deref()),
        Command::Scenarios { name } => {
            match name {
                Some(n) => print!("{}", vibrosync::scenarios::builtin_text(&n)?),
                None => {
                    for (n, text) in vibrosync::scenarios::BUILTIN {
                        let spec = vibrosync::Spec::from_toml(text)?;
                        println!("{n:<14} {}", spec.description.unwrap_or_default());
                    }
                }
            }
            Ok(())
        }
        Command::Sweeps { name } => sweeps(name.as_deref()),
    };
    done.map(|()| 0)
}
