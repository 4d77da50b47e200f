//! The `vibrosync` command line.

mod output;
mod plot;
mod plot_sim;
mod scenario_arg;
mod simulate_cmd;
mod sweep_cmd;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "vibrosync", version, about = "Self-synchronization of eccentric rotors on a vibrating body")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Time-domain simulation of the full electromechanical model.
    Simulate {
        /// Built-in scenario name or path to a scenario TOML file.
        #[arg(default_value = vibrosync::scenarios::DEFAULT)]
        scenario: String,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Write only summary.json (no trajectory, no pictures).
        #[arg(long)]
        summary_only: bool,
        /// Relative tolerance of the integrator (overrides the scenario).
        #[arg(long)]
        rtol: Option<f64>,
        /// Do not draw pictures.
        #[arg(long)]
        no_plots: bool,
    },
    /// Sweep a grid of machines (theory and/or simulation) in parallel; DIR/points.csv and maps.
    Sweep {
        /// Built-in sweep name (paper-regions, paper-transmission) or path to a sweep TOML file.
        sweep: String,
        /// Output directory (default out/sweep-<name>); rerunning on it resumes the sweep.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Do not draw maps.
        #[arg(long)]
        no_plots: bool,
    },
    /// List the built-in scenarios, or print one as TOML.
    Scenarios {
        /// Name of a built-in scenario to print.
        name: Option<String>,
    },
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate { scenario, out, summary_only, rtol, no_plots } => {
            if let Some(r) = rtol {
                anyhow::ensure!(r.is_finite() && (1e-14..=1e-2).contains(&r), "--rtol: must lie within [1e-14, 1e-2], got {r}");
            }
            simulate_cmd::run(&simulate_cmd::SimulateArgs { scenario: &scenario, out: &out, summary_only, rtol, no_plots })
        }
        Command::Sweep {
            sweep,
            out,
            threads,
            no_plots,
        } => sweep_cmd::run(&sweep_cmd::SweepArgs {
            sweep: &sweep,
            out: out.as_deref(),
            threads,
            no_plots,
        }),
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
    }
}
