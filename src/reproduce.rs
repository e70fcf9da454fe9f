//! `discdiag reproduce`: one simulation set of the paper (Table 2, or the
//! runs of Table 3) end to end, every run of the set (Table 1) simulated,
//! reported on, and the reports compared
//! (`discdiag_report::run::reproduce`).

use std::path::PathBuf;

use anyhow::Result;
use discdiag_report::compare;
use discdiag_report::run::reproduce::{SetRequest, reproduce};
use discdiag_report::table1::{Scale, SetName};

use crate::progress::Bars;
use crate::summary::print;

/// Arguments of `discdiag reproduce`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation set of the paper's Table 2 (A, B, C, D or E), or
    /// `table3`: the six N = 2e5 runs of Table 3 (S6, S10, S13, S17, S18,
    /// S27), compared with the paper's Table 3 and Fig. 11.
    #[arg(long)]
    set: String,
    /// small: Table 1's N / 10 for 3 orbits at R = 1 (minutes per set of
    /// 2e5-particle runs); medium: N / 10 to t = 30; paper: Table 1's N
    /// to t = 100 (15.9 orbits); ci: N / 100 for half an orbit (a test).
    #[arg(long, default_value = "small", value_parser = parse_scale)]
    scale: Scale,
    /// Output directory [default: out/reproduce/set_A for `--set A`, or out/reproduce/table3].
    #[arg(short, long, value_name = "DIR")]
    output: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Divide every run's N by K instead of by the scale's divisor (the
    /// ratios between runs are kept).
    #[arg(long = "n-divisor", value_name = "K")]
    n_divisor: Option<usize>,
    /// Length of every run in orbits at R = 1, instead of the scale's.
    #[arg(long)]
    orbits: Option<f64>,
    /// Simulate only these runs of the set (comma-separated names, e.g.
    /// `S6,S27`); the set's other runs are compared only if an earlier
    /// call left their reports in the output directory.
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    runs: Option<Vec<String>>,
}

fn parse_scale(s: &str) -> Result<Scale, String> {
    s.parse().map_err(|e: discdiag_report::Error| e.to_string())
}

/// Runs `discdiag reproduce`.
pub fn run(a: Args) -> Result<()> {
    let request = SetRequest {
        set: a.set.parse::<SetName>()?,
        scale: a.scale,
        output: a.output,
        threads: a.threads,
        n_divisor: a.n_divisor,
        orbits: a.orbits,
        only: a.runs,
    };
    let bars = Bars::default();
    let done = reproduce(&request, &bars, &mut |s, dir| {
        bars.suspend(|| print(s, dir));
    })?;
    drop(bars);
    let c = &done.comparison;
    for note in &c.notes {
        eprintln!("note: {note}");
    }
    let listed = |kind: &str, ext: &str| -> Vec<&str> {
        c.outputs
            .iter()
            .filter(|o| o.kind == kind && o.path.ends_with(ext))
            .map(|o| o.path.as_str())
            .collect()
    };
    let cmp = &done.compare_dir;
    println!(
        "set {}: {} runs compared in {}",
        done.set,
        done.runs,
        cmp.display()
    );
    println!(
        "  figures (PNG and SVG): {}",
        listed("figure", ".png").join(", ")
    );
    for t in listed("table", ".csv") {
        println!("  table: {}", cmp.join(t).display());
    }
    for t in listed("table", ".md") {
        println!("  against the paper: {}", cmp.join(t).display());
    }
    println!("  listing: {}", cmp.join(compare::FILE).display());
    println!("wall time per run:");
    for w in &done.walls {
        println!("  {w}");
    }
    println!("  total: {:.1} s", done.total_s);
    Ok(())
}
