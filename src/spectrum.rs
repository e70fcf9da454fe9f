//! `discdiag spectrum`: power spectra of the velocity fluctuations along a
//! ring (Eq. 24, App. A3, Figs. 20-22), time-averaged over the snapshots.

use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::spectrum::{self, COMPONENTS};
use discdiag_analysis::plot;

use crate::ranks::Ranks;
use crate::ring_args::RingArgs;
use crate::scatter;

/// Arguments of `discdiag spectrum`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    ring: RingArgs,
    /// Fit the slope a_2 of P = P_0 k^a between this k_1 and k_W, where the
    /// kernel's transfer |W~(2 pi k h)|^2 falls to 0.9 (k_W = 0.094/h, k_2 = 1/h);
    /// without a value k_1 = k_W/4.
    #[arg(long = "fit-slope", value_name = "K1", num_args = 0..=1)]
    fit_slope: Option<Option<f64>>,
}

/// Runs `discdiag spectrum` (each snapshot split between the ranks of an
/// MPI job when started by an MPI launcher, with the feature `mpi`).
///
/// Measures the spectra and, on rank 0, prints and writes them.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let ring = a.ring.ring();
    let per = a.ring.each(ranks, &["vx"], |parts, s| {
        spectrum::snapshot_spectrum_in(parts, s, &ring)
    })?;
    let fit_k1 = match a.fit_slope {
        Some(None) => Some(spectrum::default_k1(&per).map_err(|e| anyhow!(e))?),
        Some(k1) => k1,
        None => None,
    };
    let params = spectrum::Params { ring, fit_k1 };
    let s = spectrum::average(&per, &params).map_err(|e| anyhow!(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    let n = s.times.len();
    println!(
        "ring R = {}, z = {}, {} points, {n} snapshot(s): h = {}, k_2 = 1/h = {}{}",
        s.R,
        s.z,
        s.points,
        scatter::pm(format!("{:.4e}", s.h.mean), format!("{:.1e}", s.h.std), n),
        scatter::pm(format!("{:.4}", s.k2.mean), format!("{:.1e}", s.k2.std), n),
        scatter::note(n)
    );
    for (c, name) in COMPONENTS.iter().enumerate() {
        let slope = match s.slopes.as_ref().map(|v| v[c].as_ref()) {
            None => String::new(),
            Some(None) => ", a_2: no power between k_1 and k_W".into(),
            Some(Some(f)) => format!(
                ", a_2 = {:.3} ± {:.3} (k = {:.4} .. {:.4}, {} points, chi2_red {:.2})",
                f.slope,
                f.slope_err,
                s.fit_k1.unwrap_or_default(),
                s.fit_k_max.unwrap_or_default(),
                f.n,
                f.chi2_red
            ),
        };
        let v = &s.variance[c];
        println!(
            "  u_{name}: variance {}{slope}",
            scatter::pm(format!("{:.4e}", v.mean), format!("{:.1e}", v.std), n)
        );
    }
    if let Some(method) = s.fit_method {
        println!("  {method}");
    }
    let c = &a.ring.common;
    c.emit(None, &s, |_| plot::fluct::spectrum(&s))
}
