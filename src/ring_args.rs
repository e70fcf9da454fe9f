//! The snapshots and the ring of App. A3, shared by `discdiag spectrum`
//! and `discdiag pdf`.

use std::path::PathBuf;

use anyhow::{Result, bail};
use discdiag_analysis::Snapshot;
use discdiag_analysis::fluct::ring::RingParams;
use discdiag_analysis::grid::Particles;
use discdiag_analysis::snapshot::OneRun;

use crate::global_args::Common;
use crate::ranks::Ranks;

/// The snapshots and the ring of App. A3.
#[derive(clap::Args, Clone, Debug)]
pub struct RingArgs {
    #[command(flatten)]
    pub common: Common,
    /// More snapshots: the result is the time average over all of them,
    /// with the standard deviation over time.
    pub more: Vec<PathBuf>,
    /// Ring radius R_s.
    #[arg(long = "R", default_value_t = 2.0)]
    pub r: f64,
    /// Ring height z_s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub z: f64,
    /// Number of ring points N_g.
    #[arg(long, default_value_t = 1024)]
    pub points: usize,
    /// eta of h = eta (m/rho)^(1/3) (Eq. A8; default: the file's hfact, else 1.14).
    #[arg(long)]
    pub eta: Option<f64>,
}

impl RingArgs {
    /// The ring parameters.
    pub fn ring(&self) -> RingParams {
        RingParams {
            centre: self.common.frame.centre,
            r: self.r,
            z: self.z,
            points: self.points,
            eta: self.eta,
        }
    }

    /// Reads each snapshot in turn (with `columns` besides x y z m h and
    /// `rho` when the file has it) and applies `f`, one snapshot in memory
    /// at a time; errors name the file.
    pub fn each<T>(
        &self,
        ranks: &Ranks,
        columns: &[&str],
        mut f: impl FnMut(&dyn Particles, &Snapshot) -> discdiag_analysis::Result<T>,
    ) -> Result<Vec<T>> {
        let files = self.common.series(&self.more)?;
        if self.common.physical {
            bail!("--physical: the figures of the ring diagnostics are in code units");
        }
        let mut want = columns.to_vec();
        want.push("rho");
        let bar = crate::progress::bar(files.len() as u64, "snapshots");
        let mut out = Vec::with_capacity(files.len());
        let mut run = OneRun::default();
        for path in files {
            let snap = ranks.read_in(&self.common.input, path, &want, &mut run)?;
            out.push(f(ranks.particles(), &snap).map_err(|e| crate::flags::in_file(path, e))?);
            bar.inc(1);
        }
        bar.finish_and_clear();
        Ok(out)
    }
}
