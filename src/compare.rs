//! `discdiag compare`: the paper's comparison figures (Figs. 5, 9, 10, 11,
//! 16, 18, 19, 25) and Table 3 from the `summary.json` of several reports.

use std::path::PathBuf;

use anyhow::Result;
use discdiag_report::compare::{self, Options, Report};

/// Arguments of `discdiag compare`.
#[derive(clap::Args)]
pub struct Args {
    /// Report directories written by `discdiag report` (or their summary.json files).
    #[arg(value_name = "RUN_DIR", required = true)]
    runs: Vec<PathBuf>,
    /// Directory for the figures, tables and comparison.json (created when missing).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Fit radius of Table 3 and Fig. 11 [default: R = 1, or the first radius every run has].
    #[arg(long, value_name = "R")]
    radius: Option<f64>,
}

/// Runs `discdiag compare`.
pub fn run(a: Args) -> Result<()> {
    let reports = a
        .runs
        .iter()
        .map(|d| Report::read(d))
        .collect::<discdiag_report::Result<Vec<_>>>()?;
    let c = compare::compare(&reports, &a.output, &Options { radius: a.radius })?;
    for note in &c.notes {
        eprintln!("note: {note}");
    }
    for o in &c.outputs {
        println!("{}", a.output.join(&o.path).display());
    }
    println!("{}", a.output.join(compare::FILE).display());
    Ok(())
}
