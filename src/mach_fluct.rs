//! `discdiag mach-fluct`: the Mach number of the velocity fluctuations
//! Ma_f = <|u|> / c_s (Eq. 22) and its components, Figs. 17-18, or their rms
//! with `--ma-f rms`.

use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::turbulence::{self, MEAN_RANGE, MachKind};
use discdiag_analysis::plot;

use crate::ranks::Ranks;
use crate::scatter;
use crate::turbulence_args::TurbulenceArgs;

/// Arguments of `discdiag mach-fluct`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    grid: TurbulenceArgs,
    /// The average of the fluctuations: `modulus`, Ma_f = <|u|> / c_s (the
    /// paper's Eq. 22), or `rms`, sqrt(<u_R^2> + <u_theta^2> + <u_z^2>) / c_s
    /// (8.5 % higher for isotropic Gaussian fluctuations; columns `*_rms`).
    #[arg(long = "ma-f", value_parser = parse_kind, default_value = "modulus")]
    ma_f: MachKind,
}

fn parse_kind(s: &str) -> Result<MachKind, String> {
    s.parse()
        .map_err(|e: discdiag_analysis::Error| e.to_string())
}

/// Runs `discdiag mach-fluct` (each snapshot split between the ranks of an MPI
/// job when started by an MPI launcher, with the feature `mpi`).
///
/// Measures the mean fields and, on rank 0, prints and writes the result.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let p = a.grid.params((None, None))?;
    let fields = a.grid.fields(&p, ranks)?;
    let m = turbulence::mach_fluct(&fields, a.ma_f).map_err(|e| anyhow!(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    let n = fields.len();
    println!(
        "{} ({} mean field) over {} cells, {n} snapshot(s); mean over R in [{}, {}]: {}; whole grid: {} {:.4}, {} {:.4}, {} {:.4}, {} {:.4}{}",
        m.ma_f.quantity,
        m.mean_field,
        m.ma_f.cells.len(),
        MEAN_RANGE.0,
        MEAN_RANGE.1,
        scatter::pm(
            format!("{:.4}", m.ma_f_mean.mean),
            format!("{:.1e}", m.ma_f_mean.std),
            n
        ),
        m.ma_f.quantity,
        m.ma_f.mean.mean,
        m.ma_r.quantity,
        m.ma_r.mean.mean,
        m.ma_theta.quantity,
        m.ma_theta.mean.mean,
        m.ma_z.quantity,
        m.ma_z.mean.mean,
        scatter::note(n)
    );
    a.grid
        .common
        .emit(None, &m, |_| plot::turbulence::mach_fluct(&m))
}
