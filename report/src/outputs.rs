//! What a report writes, as data: each output is an [`Entry`] (a table's
//! name and caption, and its figure with its own caption), listed once for
//! one snapshot's global diagnostics and once for the series' time
//! averages, and written by one loop. A diagnostic that failed is left out
//! with a note.

use discdiag_analysis::fluct::pdf::{Pdf, Quantity};
use discdiag_analysis::global::Diagnostic;
use discdiag_analysis::global::alpha::AlphaFit;
use discdiag_analysis::plot::figures::{self, Scales};
use discdiag_analysis::plot::{self, Figure};
use discdiag_analysis::render::Image;

use crate::accuracy::{self, Accuracy};
use crate::averages::Fluct;
use crate::error::Result;
use crate::series::Global;
use crate::writer::Writer;

/// A diagnostic written as a table, whatever its type (an `Entry` list
/// holds diagnostics of many types).
trait Tabled {
    /// Writes the table as `rel.csv` and `rel.parquet`.
    fn write(&self, w: &Writer, rel: &str, caption: &str) -> Result<()>;
}

impl<T: Diagnostic> Tabled for T {
    fn write(&self, w: &Writer, rel: &str, caption: &str) -> Result<()> {
        w.table(rel, caption, self)
    }
}

/// One output of a report: the table `tables/{name}` and the figure
/// `figures/{name}`, each with its caption, either of them absent.
pub(crate) struct Entry<'a> {
    name: &'static str,
    table: Option<(String, &'a dyn Tabled)>,
    figure: Option<(String, Figure)>,
}

impl<'a> Entry<'a> {
    /// The table of `d` named `name`, without a figure.
    fn table(name: &'static str, caption: impl Into<String>, d: &'a impl Diagnostic) -> Self {
        Entry {
            name,
            table: Some((caption.into(), d)),
            figure: None,
        }
    }

    /// A figure named `name`, without a table.
    fn image(name: &'static str, caption: impl Into<String>, fig: Figure) -> Self {
        Entry {
            name,
            table: None,
            figure: Some((caption.into(), fig)),
        }
    }

    /// The same entry with the figure `fig`.
    fn with_figure(mut self, caption: impl Into<String>, fig: Figure) -> Self {
        self.figure = Some((caption.into(), fig));
        self
    }

    /// Writes the table and queues the figure under `prefix` (`""` or
    /// `each/<stem>/`).
    pub(crate) fn write(self, prefix: &str, w: &Writer) -> Result<()> {
        if let Some((caption, d)) = &self.table {
            d.write(w, &format!("{prefix}tables/{}", self.name), caption)?;
        }
        if let Some((caption, fig)) = self.figure {
            w.figure(&format!("{prefix}figures/{}", self.name), &caption, fig);
        }
        Ok(())
    }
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

/// The outputs of one snapshot's global diagnostics, each with the name
/// of its diagnostic, or why that diagnostic failed.
fn global_entries<'a>(
    g: &'a Global,
    u: &Scales,
) -> Vec<(&'static str, std::result::Result<Entry<'a>, &'a String>)> {
    let at = format!("(t = {:.4})", g.time);
    let alpha_at = g
        .alpha
        .as_ref()
        .map_or(at.clone(), |a| alpha_window(a, &at));
    let series_fit = g.alpha.as_ref().ok().and_then(AlphaFit::window);
    let re_at = if series_fit.is_some_and(|(n, _, _)| n > 1) {
        format!("(Ma at t = {:.4}; alpha_2D {alpha_at})", g.time)
    } else {
        at.clone()
    };
    let column = |name: &'static str, what: &str, img: &Image| {
        Entry::image(
            name,
            format!("{what} column density Sigma (log scale) {at}"),
            figures::image(img, u, true),
        )
    };
    vec![
        (
            "Sigma",
            g.sigma.as_ref().map(|s| {
                Entry::table("sigma", format!("Surface density Sigma(R), Eq. 14 {at}"), s)
                    .with_figure(
                        format!("Sigma(R) and the vertical profile rho(z) with its Gaussian fit (Fig. 2) {at}"),
                        figures::sigma(s, g.vertical.as_ref().ok(), u),
                    )
            }),
        ),
        (
            "vertical profile",
            g.vertical.as_ref().map(|v| {
                Entry::table(
                    "vertical",
                    format!("rho(z) at R = {} and its Gaussian H, Eq. 9 {at}", v.R),
                    v,
                )
            }),
        ),
        (
            "H(R)",
            g.heights.as_ref().map(|h| {
                Entry::table("scale_heights", format!("Fitted scale height H(R) {at}"), h)
                    .with_figure(
                        format!("Scale height H(R) against the analytic c_s/Omega {at}"),
                        figures::scale_heights(h, u),
                    )
            }),
        ),
        (
            "v_R map",
            g.vr_map.as_ref().map(|m| {
                Entry::table("vr_map", format!("Azimuthally averaged <v_R>(R, z) {at}"), m)
                    .with_figure(
                        format!("Meridional flow <v_R>(R, z) (Fig. 3) {at}"),
                        figures::vr_map(m, u),
                    )
            }),
        ),
        (
            "Mach",
            g.mach.as_ref().map(|m| {
                Entry::table("mach", format!("Midplane Mach number Ma(R) {at}"), m).with_figure(
                    format!("Midplane Mach number Ma(R) = |v|/c_s {at}"),
                    figures::mach(m, u),
                )
            }),
        ),
        (
            "Mdot(R)",
            g.mdot.as_ref().map(|m| {
                Entry::table(
                    "mdot",
                    format!("Accretion rate Mdot(R) and R_t (Sect. 4.3.2) {at}"),
                    m,
                )
                .with_figure(
                    format!("Sigma(R) and Mdot(R) (Fig. 6) {at}"),
                    figures::sigma_mdot(m, u),
                )
            }),
        ),
        (
            "alpha_2D",
            g.alpha.as_ref().map(|a| {
                Entry::table(
                    "fit_alpha",
                    format!("alpha_2D fits of v_R(z) (App. B) {alpha_at}"),
                    a,
                )
                .with_figure(
                    format!("v_R(z) and the fitted alpha_2D model (Fig. 8) {alpha_at}"),
                    figures::alpha_fit(a, u),
                )
            }),
        ),
        (
            "alpha_cont",
            g.alpha_cont.as_ref().map(|a| {
                Entry::table(
                    "alpha_cont",
                    format!("Continuum viscosity alpha_cont(R), Eqs. 7-8 {at}"),
                    a,
                )
                .with_figure(
                    format!("alpha_cont(R) = k alpha <h>/H (Eqs. 7-8) {at}"),
                    figures::alpha_cont(a, u),
                )
            }),
        ),
        (
            "Face-on",
            g.face_on
                .as_ref()
                .map(|img| column("column_face", "Face-on", img)),
        ),
        (
            "Edge-on",
            g.edge_on
                .as_ref()
                .map(|img| column("column_edge", "Edge-on", img)),
        ),
        (
            "Re_eff",
            g.reynolds.as_ref().map(|r| {
                Entry::table(
                    "reynolds",
                    format!("Effective Reynolds number Re = Ma/alpha_2D, Eq. 16 {re_at}"),
                    r,
                )
                .with_figure(
                    format!("Re_eff at the fit radii (Fig. 10) {re_at}"),
                    figures::reynolds(r, u),
                )
            }),
        ),
    ]
}

/// Writes the tables and queues the figures of one snapshot's global
/// diagnostics under `prefix` (`""` or `each/<stem>/`); a diagnostic that
/// failed becomes a note.
pub(crate) fn write_global(
    g: &Global,
    prefix: &str,
    u: &Scales,
    w: &Writer,
    notes: &mut Vec<String>,
) -> Result<()> {
    for (what, entry) in global_entries(g, u) {
        match entry {
            Ok(e) => e.write(prefix, w)?,
            Err(e) => notes.push(format!("{what}: {}: {e}", g.path.display())),
        }
    }
    Ok(())
}

/// The PDF of one quantity on the ring (the paper's figures `figs`).
fn pdf_entry<'a>(name: &'static str, p: &'a Pdf, figs: &str) -> Entry<'a> {
    let q = p.quantity.name();
    let caption = match p.quantity {
        Quantity::LnRho => format!(
            "PDF of {q} on the ring, S and K; the log-normal model's Ma from the \
             velocity fluctuations about the mean flow"
        ),
        Quantity::ATheta => format!("PDF of {q} on the ring, S and K"),
    };
    Entry::table(name, caption, p).with_figure(
        format!("PDF of {q} on the ring ({figs})"),
        plot::fluct::pdf(p),
    )
}

/// The outputs of the series: the time-averaged fluctuation diagnostics,
/// Mdot_0(t) and D_T(t) (those measured).
fn series_entries<'a>(f: &'a Fluct, u: &Scales) -> Vec<Entry<'a>> {
    let avg = &f.avg;
    [
        avg.alpha_rs.as_ref().map(|a| {
            Entry::table(
                "alpha_rs",
                format!(
                    "Reynolds-stress alpha_RS(R, z), Eq. 18, and Re_T = Ma / |alpha_RS|, Eq. 19 (time average; {} mean field)",
                    a.mean_field
                ),
                a,
            )
            .with_figure(
                "alpha_RS: map, radial and vertical profiles (Figs. 12-14)",
                plot::turbulence::alpha_rs(a),
            )
        }),
        avg.mach_f.as_ref().map(|m| {
            Entry::table(
                "mach_fluct",
                format!(
                    "Fluctuation Mach number Ma_f = <|u|> / c_s (R, z), Eq. 22 (time average; {} mean field)",
                    m.mean_field
                ),
                m,
            )
            .with_figure(
                "Fluctuation Mach numbers Ma_f, sigma_i/c_s (Figs. 17-18)",
                plot::turbulence::mach_fluct(m),
            )
        }),
        avg.delta.as_ref().map(|d| {
            Entry::table(
                "anisotropy",
                format!(
                    "Anisotropy vector delta over R in [1, 2.5], Eq. 23 ({} mean field)",
                    d.mean_field
                ),
                d,
            )
            .with_figure(
                "Anisotropy of the velocity fluctuations (Fig. 19)",
                plot::turbulence::anisotropy(d),
            )
        }),
        avg.spectrum.as_ref().map(|s| {
            let window = match (s.fit_k1, s.fit_k_max, s.fit_method) {
                (Some(k1), Some(kw), Some(how)) => {
                    format!("; {how} (k_1 = {k1:.4}, k_W = {kw:.4})")
                }
                _ => String::new(),
            };
            Entry::table(
                "spectrum",
                format!(
                    "Ring power spectra of the velocity fluctuations about the mean flow at R = {}, \
                     z = {}, Eq. 24; column transfer = |W~(2 pi k h)|^2{window}",
                    s.R, s.z
                ),
                s,
            )
            .with_figure(
                "Compensated power spectra k^(5/3) P(k) of u_R, u_theta, u_z (Figs. 20-22)",
                plot::fluct::spectrum(s),
            )
        }),
        avg.lnrho
            .as_ref()
            .map(|p| pdf_entry("pdf_lnrho", p, "Figs. 23, 25")),
        avg.a_theta
            .as_ref()
            .map(|p| pdf_entry("pdf_a_theta", p, "Figs. 24, 25")),
        f.central.as_ref().map(|c| {
            Entry::table(
                "mdot_central",
                "Central accretion rate Mdot_0(t), Sect. 4.3.1",
                c,
            )
            .with_figure(
                "Central accretion rate Mdot_0(t) (Fig. 4)",
                figures::central(c, u),
            )
        }),
        f.diffusion.as_ref().map(|d| {
            Entry::table(
                "diffusion",
                format!(
                    "Turbulent diffusion D_T(t) at R = {}, Eqs. 20-21; asymptotic value the mean over the last third of the times, error a jackknife over the particles",
                    d.R
                ),
                d,
            )
            .with_figure("S_zz(t) and D_T(t) (Fig. 15)", plot::fluct::diffusion(d))
        }),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// Writes the tables and queues the figures of the series.
pub(crate) fn write_series(f: &Fluct, u: &Scales, w: &Writer) -> Result<()> {
    series_entries(f, u)
        .into_iter()
        .try_for_each(|e| e.write("", w))
}

/// The accuracy table and its figure (`report --accuracy`).
pub(crate) fn accuracy(acc: &Accuracy) -> Entry<'_> {
    Entry::table(
        "accuracy",
        "Analysis accuracy: the headline numbers of the last snapshot at other ring, grid and fit resolutions, with wall seconds",
        acc,
    )
    .with_figure(
        "Error against run time of the analysis: the largest relative change of a headline number against the wall time of each setting",
        accuracy::figure(acc),
    )
}
