//! The headline numbers of a report (its [`Summary`]): the run it belongs
//! to, the time averages and the last snapshot's fits at the fit radii.

use std::path::PathBuf;

use discdiag_analysis::fluct::TimeStat;
use discdiag_analysis::fluct::diffusion::Diffusion;
use discdiag_analysis::fluct::pdf::Pdf;
use discdiag_analysis::fluct::spectrum::COMPONENTS;
use discdiag_analysis::global::mdot;
use discdiag_analysis::io;
use discdiag_analysis::meta::Units;

use crate::averages::Averages;
use crate::params::Params;
use crate::series::{Global, Series};
use crate::summary::{self, AtRadius, Delta, Run, Shape, SpectralSlope, Summary, Value};

/// A value and its error, when both are finite.
fn value(v: f64, err: f64) -> Option<Value> {
    (v.is_finite() && err.is_finite()).then_some(Value { value: v, err })
}

/// The mean over time and its standard deviation, when both are finite.
fn stat(s: TimeStat) -> Option<Value> {
    value(s.mean, s.std)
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
        alpha_2d_form: p.fit_form,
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
pub(crate) fn run_info(files: &[PathBuf], series: &Series, p: &Params) -> Run {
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
