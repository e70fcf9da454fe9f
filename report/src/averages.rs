//! Time averages over a series: the fluctuation diagnostics of Sects. 5-6
//! from the per-snapshot products, Mdot_0(t) (Sect. 4.3.1), D_T (Eqs.
//! 20-21), and the alpha_2D fit of the averaged snapshots (App. B).

use std::path::PathBuf;

use discdiag_analysis::fluct::diffusion::Diffusion;
use discdiag_analysis::fluct::pdf::{self, Pdf, Quantity};
use discdiag_analysis::fluct::spectrum::{self, SnapshotSpectrum, Spectrum};
use discdiag_analysis::fluct::turbulence::{self, MachKind, MeanField};
use discdiag_analysis::global::alpha::{AlphaFit, RadiusSample};
use discdiag_analysis::global::mdot;

use crate::params::Params;
use crate::series::{self, Global, Outcome, Series};

/// The time averages of the fluctuation diagnostics (Sects. 5-6).
#[derive(Default)]
pub(crate) struct Averages {
    pub(crate) alpha_rs: Option<turbulence::AlphaRs>,
    pub(crate) mach_f: Option<turbulence::MachFluct>,
    pub(crate) delta: Option<turbulence::Anisotropy>,
    pub(crate) spectrum: Option<Spectrum>,
    pub(crate) lnrho: Option<Pdf>,
    pub(crate) a_theta: Option<Pdf>,
}

/// The per-snapshot products to average (`None`: not measured, or missing
/// on some snapshot, noted).
#[derive(Default)]
pub(crate) struct Products {
    pub(crate) fields: Option<Vec<MeanField>>,
    pub(crate) ranges: Option<Vec<MeanField>>,
    pub(crate) spectra: Option<Vec<SnapshotSpectrum>>,
    pub(crate) lnrho: Option<Vec<pdf::Sample>>,
    pub(crate) a_theta: Option<Vec<pdf::Sample>>,
}

/// The time-averaged fluctuation diagnostics and the series quantities.
pub(crate) struct Fluct {
    pub(crate) avg: Averages,
    /// Mdot_0(t) over the whole series (the table and figure).
    pub(crate) central: Option<mdot::CentralProfile>,
    /// Mdot_0(t) over the averaged snapshots (the headline).
    pub(crate) central_avg: Option<mdot::CentralProfile>,
    /// Turbulent diffusion D_T(t) of the tracked particles.
    pub(crate) diffusion: Option<Diffusion>,
}

/// The value of `r`, or `None` with a note saying what failed.
fn ok<T>(what: &str, r: discdiag_analysis::Result<T>, notes: &mut Vec<String>) -> Option<T> {
    r.map_err(|e| notes.push(format!("{what}: {e}"))).ok()
}

/// Time averages of the products (the spectral slope between k_1 and k_W,
/// k_1 = k_W / 4 unless given).
pub(crate) fn averages(x: Products, p: &Params, notes: &mut Vec<String>) -> Averages {
    let spectrum = x.spectra.as_ref().and_then(|s| {
        let k1 = match p.k1 {
            Some(k1) => k1,
            None => ok("ring spectrum", spectrum::default_k1(s), notes)?,
        };
        ok(
            "ring spectrum",
            spectrum::average(s, &p.spectrum(Some(k1))),
            notes,
        )
    });
    let mut pdf_of = |q: Quantity, s: Option<Vec<pdf::Sample>>| {
        s.and_then(|s| ok(q.name(), pdf::pdf(&s, &p.pdf(q)), notes))
    };
    let lnrho = pdf_of(Quantity::LnRho, x.lnrho);
    let a_theta = pdf_of(Quantity::ATheta, x.a_theta);
    let alpha_rs = x
        .fields
        .as_ref()
        .and_then(|f| ok("alpha_RS", turbulence::alpha_rs(f), notes));
    if let Some(note) = alpha_rs.as_ref().and_then(|a| a.re_t_mean.note.as_ref()) {
        notes.push(format!("Re_T: {note}"));
    }
    Averages {
        alpha_rs,
        mach_f: x
            .fields
            .as_ref()
            .and_then(|f| ok("Ma_f", turbulence::mach_fluct(f, MachKind::Modulus), notes)),
        delta: x
            .ranges
            .as_ref()
            .and_then(|f| ok("anisotropy", turbulence::anisotropy(f), notes)),
        spectrum,
        lnrho,
        a_theta,
    }
}

/// Reduces the per-snapshot products of the series to time averages; the
/// last snapshot's global diagnostics with the alpha_2D fit of the
/// averaged snapshots.
pub(crate) fn fluct(series: Series, p: &Params, notes: &mut Vec<String>) -> (Fluct, Global) {
    let Series {
        steps,
        last,
        tracker,
        t_first,
        ..
    } = series;
    let metas: Vec<_> = steps.iter().map(|s| s.meta.clone()).collect();
    let n_all = steps.len();
    // Only initial conditions: average over them rather than over nothing.
    let any = steps.iter().any(|s| p.averaged(s.meta.time, t_first));
    let steps: Vec<_> = steps
        .into_iter()
        .filter(|s| !any || p.averaged(s.meta.time, t_first))
        .collect();
    if steps.len() < n_all {
        let from = p
            .tmin
            .map_or("after the initial conditions (t > 0)".into(), |t| {
                format!("at t >= {t}")
            });
        notes.push(format!(
            "time averages, the alpha_2D fit and D_T over the {} of {n_all} snapshots {from} (see their start time tmin)",
            steps.len()
        ));
    }
    let paths: Vec<PathBuf> = steps.iter().map(|s| s.path.clone()).collect();
    let mut fields = Vec::new();
    let mut ranges = Vec::new();
    let mut spectra = Vec::new();
    let mut lnrho = Vec::new();
    let mut a_theta = Vec::new();
    // The alpha_2D samples per fit radius; a radius any snapshot lacks is
    // not averaged.
    let mut alpha: Vec<Outcome<Vec<RadiusSample>>> = vec![Ok(Vec::new()); p.fit_radii.len()];
    for s in steps {
        fields.push(s.field);
        ranges.push(s.field_range);
        spectra.push(s.spectrum);
        lnrho.push(s.lnrho);
        a_theta.push(s.a_theta);
        for (all, one) in alpha.iter_mut().zip(s.alpha) {
            if let Ok(v) = all {
                match one {
                    Ok(x) => v.push(x),
                    Err(e) => *all = Err(format!("{}: {e}", s.path.display())),
                }
            }
        }
    }
    fn zip<T>(paths: &[PathBuf], v: Vec<Outcome<T>>) -> Vec<(PathBuf, Outcome<T>)> {
        paths.iter().cloned().zip(v).collect()
    }
    let products = Products {
        fields: series::all("mean field", zip(&paths, fields), notes),
        ranges: series::all("mean field over R in [1, 2.5]", zip(&paths, ranges), notes),
        spectra: series::all("ring spectrum", zip(&paths, spectra), notes),
        lnrho: series::all("PDF of ln rho", zip(&paths, lnrho), notes),
        a_theta: series::all("PDF of a_theta", zip(&paths, a_theta), notes),
    };
    if paths.len() == 1 {
        notes.push(
            "the time averages hold one snapshot: their ± (the standard deviation over time) is 0, no estimate of the spread"
                .into(),
        );
    }
    let avg = averages(products, p, notes);
    let central = if metas.len() > 1 {
        ok("Mdot_0", mdot::central(&metas), notes)
    } else {
        notes.push("Mdot_0: needs at least two snapshots".into());
        None
    };
    // The headline Mdot_0 is a time average like the others: over the
    // intervals between the averaged snapshots (the table keeps them all).
    let averaged: Vec<_> = metas
        .iter()
        .filter(|m| p.averaged(m.time, t_first))
        .cloned()
        .collect();
    let central_avg = if averaged.len() > 1 && averaged.len() < metas.len() {
        mdot::central(&averaged).ok()
    } else {
        central.clone()
    };
    let diffusion = match tracker {
        Ok(t) if paths.len() > 1 => ok("D_T", t.finish(), notes).inspect(|d| {
            notes.extend(d.warnings.iter().cloned());
        }),
        Ok(_) => {
            notes.push("D_T: needs at least two snapshots".into());
            None
        }
        Err(e) => {
            notes.push(format!("D_T: {e}"));
            None
        }
    };
    (
        Fluct {
            avg,
            central,
            central_avg,
            diffusion,
        },
        with_series_alpha(last, series::alpha_fit(alpha, p)),
    )
}

/// `g`, the last snapshot's global diagnostics, with the series' alpha_2D
/// fit in place of its own and Re_eff from it with the last snapshot's
/// Mach numbers.
fn with_series_alpha(
    mut g: Global,
    (fit, failures): (Outcome<AlphaFit>, Vec<(f64, String)>),
) -> Global {
    g.reynolds = series::reynolds_of(&g.fit_mach, &fit);
    g.alpha = fit;
    g.fit_failures = failures;
    g
}
