//! `discdiag pdf`: PDFs on the ring of App. A3 of ln(rho/⟨rho⟩) or
//! a_theta/<|a_theta|>, skewness and kurtosis, and the log-normal model of
//! Eqs. 25-27 (Figs. 23-25), time-averaged over the snapshots.

use crate::global_args::AvArgs;
use crate::ranks::Ranks;
use crate::ring_args::RingArgs;
use crate::scatter;
use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::TimeStat;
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
    let n = p.times.len();
    let pm4 = |t: &TimeStat| scatter::pm(format!("{:.4}", t.mean), format!("{:.4}", t.std), n);
    println!(
        "PDF of {} on the ring R = {}, z = {} ({} points, {n} snapshot(s)): S = {}, K = {} (Gaussian: 0, 3){}",
        params.quantity.name(),
        p.R,
        p.z,
        p.points,
        pm4(&p.S),
        pm4(&p.K),
        scatter::note(n)
    );
    if let Some(l) = &p.lognormal {
        println!(
            "  log-normal (Eqs. 25-27, b = {}): Ma = {}, sigma_p^2 = {:.4e} (measured var ln rho {:.4e}); \
             rho/<rho>: S = {}, K = {}; Eq. 27 predicts S = {:.4}, K = {:.4}",
            l.b,
            scatter::pm(
                format!("{:.4}", l.mach.mean),
                format!("{:.1e}", l.mach.std),
                n
            ),
            l.sigma_p2,
            l.sigma2_measured.mean,
            pm4(&l.s_rho),
            pm4(&l.k_rho),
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
