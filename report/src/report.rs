//! `discdiag report`: every diagnostic of the paper on a snapshot series,
//! into one directory: `tables/` (CSV + Parquet), `figures/` (PNG + SVG),
//! `each/` (with `each`), `summary.json` and `index.html`.
//!
//! The directory is built under a temporary name beside `out` and renamed
//! into place at the end, so an error leaves no partial report.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use discdiag_analysis::fluct::pdf::{self, Pdf, Quantity};
use discdiag_analysis::fluct::spectrum::{self, COMPONENTS, SnapshotSpectrum, Spectrum};
use discdiag_analysis::fluct::turbulence::{self, MachKind, MeanField};
use discdiag_analysis::fluct::{TimeStat, diffusion::Diffusion};
use discdiag_analysis::global::alpha::{AlphaFit, RadiusSample};
use discdiag_analysis::global::mdot;
use discdiag_analysis::io;
use discdiag_analysis::meta::Units;
use discdiag_analysis::plot;
use discdiag_analysis::plot::figures::{self, Scales};

use crate::error::{Error, Result};
use crate::params::Params;
use crate::progress::{Progress, Quiet};
use crate::series::{self, Global, Outcome, Series};
use crate::staging::Staging;
use crate::summary::{self, AtRadius, Delta, Output, Run, Shape, SpectralSlope, Summary, Value};
use crate::writer::{Writer, mkdir};
use crate::{accuracy, html};

/// A value and its error, when both are finite.
fn value(v: f64, err: f64) -> Option<Value> {
    (v.is_finite() && err.is_finite()).then_some(Value { value: v, err })
}

fn stat(s: TimeStat) -> Option<Value> {
    value(s.mean, s.std)
}

/// The value of a diagnostic of `file`, or `None` with a note saying what
/// failed.
fn got<'a, T>(
    what: &str,
    r: &'a Outcome<T>,
    file: &Path,
    notes: &mut Vec<String>,
) -> Option<&'a T> {
    r.as_ref()
        .map_err(|e| notes.push(format!("{what}: {}: {e}", file.display())))
        .ok()
}

/// When an alpha_2D fit was made and how its errors were taken, for
/// captions: the window of a fit over several snapshots, else the time
/// `at` of its snapshot.
fn alpha_window(a: &AlphaFit, at: &str) -> String {
    match a.window() {
        Some((n, t0, t1)) if n > 1 => format!(
            "(the v_R profile averaged over {n} snapshots, t = {t0:.4} .. {t1:.4}; errors by jackknife over azimuthal sectors and snapshots)"
        ),
        _ => format!("{at} (errors by jackknife over azimuthal sectors)"),
    }
}

/// Writes the tables and queues the figures of one snapshot's global
/// diagnostics under `prefix` (`""` or `each/<stem>/`); failures become
/// notes.
fn global_outputs(
    g: &Global,
    prefix: &str,
    u: &Scales,
    w: &Writer,
    notes: &mut Vec<String>,
) -> Result<()> {
    let at = format!("(t = {:.4})", g.time);
    let file = g.path.as_path();
    if let Some(s) = got("Sigma", &g.sigma, file, notes) {
        let fig =
            format!("Sigma(R) and the vertical profile rho(z) with its Gaussian fit (Fig. 2) {at}");
        let panel = figures::sigma(s, g.vertical.as_ref().ok(), u);
        w.pair(
            prefix,
            "sigma",
            &format!("Surface density Sigma(R), Eq. 14 {at}"),
            s,
            Some((&fig, panel)),
        )?;
    }
    if let Some(v) = got("vertical profile", &g.vertical, file, notes) {
        let caption = format!("rho(z) at R = {} and its Gaussian H, Eq. 9 {at}", v.R);
        w.pair(prefix, "vertical", &caption, v, None)?;
    }
    if let Some(h) = got("H(R)", &g.heights, file, notes) {
        let fig = format!("Scale height H(R) against the analytic c_s/Omega {at}");
        let caption = format!("Fitted scale height H(R) {at}");
        w.pair(
            prefix,
            "scale_heights",
            &caption,
            h,
            Some((&fig, figures::scale_heights(h, u))),
        )?;
    }
    if let Some(m) = got("v_R map", &g.vr_map, file, notes) {
        let fig = format!("Meridional flow <v_R>(R, z) (Fig. 3) {at}");
        let caption = format!("Azimuthally averaged <v_R>(R, z) {at}");
        w.pair(
            prefix,
            "vr_map",
            &caption,
            m,
            Some((&fig, figures::vr_map(m, u))),
        )?;
    }
    if let Some(m) = got("Mach", &g.mach, file, notes) {
        let fig = format!("Midplane Mach number Ma(R) = |v|/c_s {at}");
        let caption = format!("Midplane Mach number Ma(R) {at}");
        w.pair(
            prefix,
            "mach",
            &caption,
            m,
            Some((&fig, figures::mach(m, u))),
        )?;
    }
    if let Some(m) = got("Mdot(R)", &g.mdot, file, notes) {
        let fig = format!("Sigma(R) and Mdot(R) (Fig. 6) {at}");
        let caption = format!("Accretion rate Mdot(R) and R_t (Sect. 4.3.2) {at}");
        w.pair(
            prefix,
            "mdot",
            &caption,
            m,
            Some((&fig, figures::sigma_mdot(m, u))),
        )?;
    }
    let alpha_at = g
        .alpha
        .as_ref()
        .map_or(at.clone(), |a| alpha_window(a, &at));
    if let Some(a) = got("alpha_2D", &g.alpha, file, notes) {
        let fig = format!("v_R(z) and the fitted alpha_2D model (Fig. 8) {alpha_at}");
        let caption = format!("alpha_2D fits of v_R(z) (App. B) {alpha_at}");
        w.pair(
            prefix,
            "fit_alpha",
            &caption,
            a,
            Some((&fig, figures::alpha_fit(a, u))),
        )?;
    }
    if let Some(a) = got("alpha_cont", &g.alpha_cont, file, notes) {
        let fig = format!("alpha_cont(R) = k alpha <h>/H (Eqs. 7-8) {at}");
        let caption = format!("Continuum viscosity alpha_cont(R), Eqs. 7-8 {at}");
        w.pair(
            prefix,
            "alpha_cont",
            &caption,
            a,
            Some((&fig, figures::alpha_cont(a, u))),
        )?;
    }
    for (name, what, img) in [
        ("column_face", "Face-on", &g.face_on),
        ("column_edge", "Edge-on", &g.edge_on),
    ] {
        if let Some(img) = got(what, img, file, notes) {
            let caption = format!("{what} column density Sigma (log scale) {at}");
            w.figure(
                &format!("{prefix}figures/{name}"),
                &caption,
                figures::image(img, u, true),
            );
        }
    }
    if let Some(r) = got("Re_eff", &g.reynolds, file, notes) {
        let series = g.alpha.as_ref().ok().and_then(AlphaFit::window);
        let when = if series.is_some_and(|(n, _, _)| n > 1) {
            format!("(Ma at t = {:.4}; alpha_2D {alpha_at})", g.time)
        } else {
            at.clone()
        };
        let fig = format!("Re_eff at the fit radii (Fig. 10) {when}");
        let caption = format!("Effective Reynolds number Re = Ma/alpha_2D, Eq. 16 {when}");
        w.pair(
            prefix,
            "reynolds",
            &caption,
            r,
            Some((&fig, figures::reynolds(r, u))),
        )?;
    }
    Ok(())
}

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
struct Fluct {
    avg: Averages,
    /// Mdot_0(t) over the whole series (the table and figure).
    central: Option<mdot::CentralProfile>,
    /// Mdot_0(t) over the averaged snapshots (the headline).
    central_avg: Option<mdot::CentralProfile>,
    diffusion: Option<Diffusion>,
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
fn fluct(series: Series, p: &Params, notes: &mut Vec<String>) -> (Fluct, Global) {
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
            "time averages, the alpha_2D fit and D_T over the {} of {n_all} snapshots {from} (see --tmin)",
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

fn fluct_outputs(f: &Fluct, u: &Scales, w: &Writer) -> Result<()> {
    let avg = &f.avg;
    if let Some(a) = &avg.alpha_rs {
        let caption = format!(
            "Reynolds-stress alpha_RS(R, z), Eq. 18, and Re_T = Ma / |alpha_RS|, Eq. 19 (time average; {} mean field)",
            a.mean_field
        );
        let fig = "alpha_RS: map, radial and vertical profiles (Figs. 12-14)";
        w.pair(
            "",
            "alpha_rs",
            &caption,
            a,
            Some((fig, plot::turbulence::alpha_rs(a))),
        )?;
    }
    if let Some(m) = &avg.mach_f {
        let caption = format!(
            "Fluctuation Mach number Ma_f = <|u|> / c_s (R, z), Eq. 22 (time average; {} mean field)",
            m.mean_field
        );
        let fig = "Fluctuation Mach numbers Ma_f, sigma_i/c_s (Figs. 17-18)";
        w.pair(
            "",
            "mach_fluct",
            &caption,
            m,
            Some((fig, plot::turbulence::mach_fluct(m))),
        )?;
    }
    if let Some(d) = &avg.delta {
        let caption = format!(
            "Anisotropy vector delta over R in [1, 2.5], Eq. 23 ({} mean field)",
            d.mean_field
        );
        let fig = "Anisotropy of the velocity fluctuations (Fig. 19)";
        w.pair(
            "",
            "anisotropy",
            &caption,
            d,
            Some((fig, plot::turbulence::anisotropy(d))),
        )?;
    }
    if let Some(s) = &avg.spectrum {
        let window = match (s.fit_k1, s.fit_k_max, s.fit_method) {
            (Some(k1), Some(kw), Some(how)) => format!("; {how} (k_1 = {k1:.4}, k_W = {kw:.4})"),
            _ => String::new(),
        };
        let caption = format!(
            "Ring power spectra of the velocity fluctuations about the mean flow at R = {}, \
             z = {}, Eq. 24; column transfer = |W~(2 pi k h)|^2{window}",
            s.R, s.z
        );
        let fig = "Compensated power spectra k^(5/3) P(k) of u_R, u_theta, u_z (Figs. 20-22)";
        w.pair(
            "",
            "spectrum",
            &caption,
            s,
            Some((fig, plot::fluct::spectrum(s))),
        )?;
    }
    for (name, p, figs) in [
        ("pdf_lnrho", &avg.lnrho, "Figs. 23, 25"),
        ("pdf_a_theta", &avg.a_theta, "Figs. 24, 25"),
    ] {
        if let Some(p) = p {
            let q = p.quantity.name();
            let caption = match p.quantity {
                Quantity::LnRho => format!(
                    "PDF of {q} on the ring, S and K; the log-normal model's Ma from the \
                     velocity fluctuations about the mean flow"
                ),
                Quantity::ATheta => format!("PDF of {q} on the ring, S and K"),
            };
            let fig = format!("PDF of {q} on the ring ({figs})");
            w.pair("", name, &caption, p, Some((&fig, plot::fluct::pdf(p))))?;
        }
    }
    if let Some(c) = &f.central {
        let caption = "Central accretion rate Mdot_0(t), Sect. 4.3.1";
        let fig = "Central accretion rate Mdot_0(t) (Fig. 4)";
        w.pair(
            "",
            "mdot_central",
            caption,
            c,
            Some((fig, figures::central(c, u))),
        )?;
    }
    if let Some(d) = &f.diffusion {
        let caption = format!(
            "Turbulent diffusion D_T(t) at R = {}, Eqs. 20-21; asymptotic value the mean over the last third of the times, error a jackknife over the particles",
            d.R
        );
        let fig = "S_zz(t) and D_T(t) (Fig. 15)";
        w.pair(
            "",
            "diffusion",
            &caption,
            d,
            Some((fig, plot::fluct::diffusion(d))),
        )?;
    }
    Ok(())
}

/// The per-radius values of the last snapshot's fits.
fn at_radii(
    g: &Global,
    p: &Params,
) -> (Vec<AtRadius>, Option<Value>, Vec<AtRadius>, Vec<AtRadius>) {
    let missing = |r: f64, e: &str| AtRadius {
        R: r,
        value: None,
        err: None,
        note: Some(e.to_string()),
    };
    // A fit radius missing from a result failed: say why.
    let failed = |r: f64, whole: Option<&String>| {
        let why = g.fit_failures.iter().find(|f| f.0 == r).map(|f| &f.1);
        missing(r, why.or(whole).map_or("not fitted", |s| s.as_str()))
    };
    let alpha = p
        .fit_radii
        .iter()
        .map(
            |&r| match g.alpha.as_ref().map(|a| a.radii.iter().find(|f| f.R == r)) {
                Ok(Some(f)) => AtRadius {
                    R: r,
                    value: f.alpha_2d.is_finite().then_some(f.alpha_2d),
                    err: f.alpha_2d_err.is_finite().then_some(f.alpha_2d_err),
                    note: f.note.clone(),
                },
                Ok(None) => failed(r, None),
                Err(e) => failed(r, Some(e)),
            },
        )
        .collect();
    let mean = g.alpha.as_ref().ok().and_then(|a| {
        a.alpha_2d_mean
            .zip(a.alpha_2d_mean_err)
            .and_then(|(m, e)| value(m, e))
    });
    let cont = p
        .fit_radii
        .iter()
        .zip(&g.alpha_cont_at)
        .map(|(&r, a)| match a.as_ref().map(|a| a.bins.first()) {
            Ok(Some(b)) => AtRadius {
                R: r,
                value: b.alpha_cont.is_finite().then_some(b.alpha_cont),
                err: b.alpha_cont_err.is_finite().then_some(b.alpha_cont_err),
                note: None,
            },
            Ok(None) => missing(r, "no particles in the annulus"),
            Err(e) => missing(r, e),
        })
        .collect();
    let re = p
        .fit_radii
        .iter()
        .map(|&r| {
            match g
                .reynolds
                .as_ref()
                .map(|re| re.radii.iter().find(|x| x.R == r))
            {
                Ok(Some(x)) => AtRadius {
                    R: r,
                    value: x.re.is_finite().then_some(x.re),
                    err: x.re_err.is_finite().then_some(x.re_err),
                    note: (!x.meaningful).then(|| "the alpha_2D fit is meaningless".to_string()),
                },
                Ok(None) => failed(r, None),
                Err(e) => failed(r, Some(e)),
            }
        })
        .collect();
    (alpha, mean, cont, re)
}

fn shape(p: &Option<Pdf>) -> Option<Shape> {
    let p = p.as_ref()?;
    Some(Shape {
        S: stat(p.S)?,
        K: stat(p.K)?,
    })
}

/// The headline numbers.
#[allow(clippy::too_many_arguments)]
pub(crate) fn summary(
    run: Run,
    f: &Averages,
    central: Option<&mdot::CentralProfile>,
    diffusion: Option<&Diffusion>,
    g: &Global,
    p: &Params,
    units: Option<&Units>,
    notes: Vec<String>,
) -> Summary {
    let (alpha_2d, alpha_2d_mean, alpha_cont, re_eff) = at_radii(g, p);
    let mdot0 = central.and_then(|c| {
        stat(TimeStat::of(
            &c.rates.iter().map(|r| r.mdot0).collect::<Vec<_>>(),
        ))
    });
    let k = units.map(mdot::msun_per_year);
    Summary {
        version: summary::VERSION,
        run,
        alpha_2d,
        alpha_2d_mean,
        alpha_cont,
        re_eff,
        alpha_rs_mean: f
            .alpha_rs
            .as_ref()
            .and_then(|a| a.alpha_rs_range)
            .and_then(|a| value(a.mean, a.err)),
        re_t: f.alpha_rs.as_ref().and_then(|a| {
            let r = &a.re_t_mean;
            r.value.zip(r.err).and_then(|(v, e)| value(v, e))
        }),
        mdot0,
        mdot0_msun_yr: mdot0
            .zip(k)
            .and_then(|(m, k)| value(m.value * k, m.err * k)),
        d_t_over_csh: diffusion
            .and_then(|d| value(d.d_t_asymptotic_over_csh, d.d_t_asymptotic_err / d.cs_H)),
        ma_f_mean: f.mach_f.as_ref().and_then(|m| stat(m.ma_f_mean)),
        mean_field: Some(p.mean_field.name().to_string()),
        delta: f.delta.as_ref().and_then(|d| {
            Some(Delta {
                R: stat(d.delta_R)?,
                theta: stat(d.delta_theta)?,
                z: stat(d.delta_z)?,
            })
        }),
        spectral_slope: f
            .spectrum
            .as_ref()
            .and_then(|s| s.slopes.as_ref())
            .map(|sl| {
                COMPONENTS
                    .iter()
                    .zip(sl)
                    .map(|(c, s)| SpectralSlope {
                        component: c.to_string(),
                        slope: s.and_then(|s| value(s.slope, s.slope_err)),
                    })
                    .collect()
            })
            .unwrap_or_default(),
        spectral_k1: f.spectrum.as_ref().and_then(|s| s.fit_k1),
        spectral_k_max: f.spectrum.as_ref().and_then(|s| s.fit_k_max),
        spectral_fit: f
            .spectrum
            .as_ref()
            .and_then(|s| s.fit_method)
            .map(String::from),
        pdf_lnrho: shape(&f.lnrho),
        pdf_a_theta: shape(&f.a_theta),
        notes,
        outputs: Vec::new(),
    }
}

/// The run description from the series.
fn run_info(files: &[PathBuf], series: &Series, p: &Params) -> Run {
    let first = series.steps.first();
    let last = series.steps.last();
    let meta = last.map(|s| &s.meta);
    let header = meta.and_then(|m| m.av.as_ref());
    let av = match p.av {
        Some(v) => Some((v.kind().to_string(), v.alpha(), Some(v.beta()))),
        None => header.map(|a| (a.kind.clone(), a.alpha, a.beta)),
    };
    Run {
        name: p.name.clone().unwrap_or_else(|| {
            files[0]
                .canonicalize()
                .ok()
                .and_then(|f| {
                    f.parent()
                        .and_then(|d| d.file_name())
                        .map(|n| n.to_string_lossy().into_owned())
                })
                .unwrap_or_else(|| "run".into())
        }),
        n: first.map_or(0, |s| s.n),
        av: av.as_ref().map(|a| a.0.clone()),
        alpha: av.as_ref().map(|a| a.1),
        beta: av.as_ref().and_then(|a| a.2),
        snapshots: series.steps.len(),
        t_first: first.map_or(0.0, |s| s.meta.time),
        t_last: last.map_or(0.0, |s| s.meta.time),
        format: p
            .read
            .format
            .or_else(|| first.and_then(|s| io::detect::detect(&s.path).ok()))
            .or(meta.map(|m| m.source_format))
            .map_or(String::new(), |f| f.name().to_string()),
        skipped: series.skipped.clone(),
    }
}

fn scales(p: &Params, units: Option<&Units>) -> Result<Scales> {
    match (p.physical, units) {
        (true, Some(u)) => Ok(Scales::physical(u)),
        (true, None) => Err(Error::Request(
            "--physical: the snapshots record no units".into(),
        )),
        (false, u) => Ok(Scales::code(u)),
    }
}

/// The folder of a snapshot's outputs under `each/`: its file stem.
fn each_dir(path: &Path) -> String {
    path.file_stem()
        .map_or("snapshot".into(), |s| s.to_string_lossy().into_owned())
}

/// Runs the report on `files` (in time order) into `out`, replacing an
/// older report there; returns its summary.
pub fn report(
    files: &[PathBuf],
    out: &Path,
    p: &Params,
    progress: &dyn Progress,
) -> Result<Summary> {
    report_with(files, out, p, progress, |each| {
        series::run(files, p, progress, each)
    })
}

/// [`report`] with the pass over the series made by `pass`, which is
/// handed the receiver of each snapshot's global diagnostics (`each`).
pub(crate) fn report_with(
    files: &[PathBuf],
    out: &Path,
    p: &Params,
    progress: &dyn Progress,
    pass: impl FnOnce(&dyn Fn(&Global) -> Result<()>) -> Result<Series>,
) -> Result<Summary> {
    if p.each {
        let mut seen: std::collections::HashMap<String, &PathBuf> = Default::default();
        for f in files {
            let stem = each_dir(f);
            if let Some(other) = seen.insert(stem.clone(), f) {
                return Err(Error::Request(format!(
                    "--each: {} and {} would both write each/{stem}/; give snapshots with distinct names",
                    other.display(),
                    f.display()
                )));
            }
        }
    }
    Staging::new(out, summary::FILE, files)?.fill(|dir| write_report(dir, files, p, progress, pass))
}

/// Writes the report on `files` into the directory `dir`.
fn write_report(
    dir: &Path,
    files: &[PathBuf],
    p: &Params,
    progress: &dyn Progress,
    pass: impl FnOnce(&dyn Fn(&Global) -> Result<()>) -> Result<Series>,
) -> Result<Summary> {
    for sub in ["tables", "figures"] {
        mkdir(&dir.join(sub))?;
    }
    let w = Writer::new(dir);
    let each_notes = Mutex::new(Vec::new());
    let each = |g: &Global| -> Result<()> {
        let stem = each_dir(&g.path);
        let mut notes = Vec::new();
        let u = scales(p, g.units.as_ref())?;
        global_outputs(g, &format!("each/{stem}/"), &u, &w, &mut notes)?;
        // Rendered now, so that the figures of a long series are not held.
        w.render(&Quiet)?;
        each_notes
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(notes);
        Ok(())
    };
    let series = pass(&each)?;
    if p.accuracy {
        let path = &series.last.path;
        let snap = series::read(path, &series.params)?;
        let acc = accuracy::accuracy(&snap, path, &series.params, progress);
        let caption = "Analysis accuracy: the headline numbers of the last snapshot at other ring, grid and fit resolutions, with wall seconds";
        let fig = "Error against run time of the analysis: the largest relative change of a headline number against the wall time of each setting";
        w.pair(
            "",
            "accuracy",
            caption,
            &acc,
            Some((fig, accuracy::figure(&acc))),
        )?;
    }
    let run = run_info(files, &series, p);
    let units = series.steps.last().and_then(|s| s.meta.units);
    let u = scales(p, units.as_ref())?;
    let mut notes: Vec<String> = series
        .skipped
        .iter()
        .map(|s| format!("skipped {s}"))
        .collect();
    let (f, last) = fluct(series, p, &mut notes);
    global_outputs(&last, "", &u, &w, &mut notes)?;
    fluct_outputs(&f, &u, &w)?;
    w.render(progress)?;
    notes.extend(each_notes.into_inner().unwrap_or_else(|e| e.into_inner()));
    let mut s = summary(
        run,
        &f.avg,
        f.central_avg.as_ref(),
        f.diffusion.as_ref(),
        &last,
        p,
        units.as_ref(),
        notes,
    );
    s.outputs = w.outputs();
    let write_text = |name: &str, text: String| -> Result<()> {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| Error::Io { path, source })
    };
    s.outputs.push(Output {
        path: "index.html".into(),
        kind: "page".into(),
        caption: "The report: figures with captions and the summary table".into(),
    });
    write_text(summary::FILE, s.to_json() + "\n")?;
    write_text("index.html", html::page(&s))?;
    Ok(s)
}
