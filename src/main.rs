//! The `discdiag` command line: one file per subcommand, thin wiring only.

mod convert;
mod info;
mod input;
mod progress;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Diagnostics for 3D SPH simulations of protoplanetary discs
/// (Arena & Gonzalez 2013, MNRAS 433, 98).
#[derive(Parser)]
#[command(name = "discdiag", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe snapshot files: format, particle counts, time, columns, units.
    Info(info::Args),
    /// Convert a snapshot to native HDF5 (.h5), Parquet (.parquet) or Arrow IPC (.arrow).
    Convert(convert::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info(a) => info::run(a),
        Command::Convert(a) => convert::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
