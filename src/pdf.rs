//! `discdiag pdf`: PDFs on the ring of App. A3 of ln(rho/⟨rho⟩) or
//! a_theta/<|a_theta|>, skewness and kurtosis, and the log-normal model of
//! Eqs. 25-27 (Figs. 23-25), time-averaged over the snapshots.

use crate::global_args::AvArgs;
use crate::ranks::Ranks;
use crate::ring_args::RingArgs;
use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::pdf::{self, Quantity};
use discdiag_analysis::plot;

/// The sampled quantity.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum QuantityArg {
    /// ln(rho / ⟨rho⟩), rho from Eq. A8 at the ring points.
    Lnrho,
    /// a_theta / <|a_theta|>, from the snapshot's ax ay az columns (or
    /// computed by the simulator's force routine when it has none).
    #[value(name = "a_theta")]
    ATheta,
}

/// Arguments of `discdiag pdf`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    ring: RingArgs,
    /// The quantity: lnrho or a_theta.
    #[arg(long, value_enum, default_value = "lnrho")]
    quantity: QuantityArg,
    /// Number of bins of the PDF.
    #[arg(long, default_value_t = 40)]
    bins: usize,
    /// b of Eq. 26, sigma_p^2 = ln(1 + b^2 Ma^2).
    #[arg(long, default_value_t = pdf::B)]
    b: f64,
    #[command(flatten)]
    av: AvArgs,
}

/// Runs `discdiag pdf`.
pub fn run(a: Args) -> Result<()> {
    let c = &a.ring.common;
    let av = a.av.replacing_headers()?;
    let params = pdf::Params {
        ring: a.ring.ring(),
        quantity: match a.quantity {
            QuantityArg::Lnrho => Quantity::LnRho,
            QuantityArg::ATheta => Quantity::ATheta,
        },
        bins: a.bins,
        b: a.b,
        eos: c.eos()?,
        av,
    };
    let columns: &[&str] = match params.quantity {
        Quantity::LnRho => &["vx"],
        Quantity::ATheta => &["ax", "vx"],
    };
    let samples = a
        .ring
        .each(&Ranks::One, columns, |_, s| pdf::sample(s, &params))?;
    let p = pdf::pdf(&samples, &params).map_err(|e| anyhow!(e))?;
    println!(
        "PDF of {} on the ring R = {}, z = {} ({} points, {} snapshot(s)): S = {:.4} ± {:.4}, K = {:.4} ± {:.4} (Gaussian: 0, 3)",
        params.quantity.name(),
        p.R,
        p.z,
        p.points,
        p.times.len(),
        p.S.mean,
        p.S.std,
        p.K.mean,
        p.K.std
    );
    if let Some(l) = &p.lognormal {
        println!(
            "  log-normal (Eqs. 25-27, b = {}): Ma = {:.4} ± {:.1e}, sigma_p^2 = {:.4e} (measured var ln rho {:.4e}); \
             rho/<rho>: S = {:.4} ± {:.4}, K = {:.4} ± {:.4}; Eq. 27 predicts S = {:.4}, K = {:.4}",
            l.b,
            l.mach.mean,
            l.mach.std,
            l.sigma_p2,
            l.sigma2_measured.mean,
            l.s_rho.mean,
            l.s_rho.std,
            l.k_rho.mean,
            l.k_rho.std,
            l.predicted.s,
            l.predicted.k
        );
        println!(
            "  Eq. 25 against the samples (Kolmogorov-Smirnov): D = {:.4}, p = {:.3e} over {:.0} independent ring values",
            l.fit.distance, l.fit.p, l.fit.n_eff
        );
    }
    if let Some(how) = &p.accelerations {
        println!("  {how}");
    }
    if let Some(note) = &p.lognormal_note {
        println!("  {note}");
    }
    c.emit(None, &p, |_| plot::fluct::pdf(&p))
}
