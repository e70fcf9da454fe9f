//! The paper's comparison figures, built from the reports' own numbers.
//! Each function reads the summaries, leaves out (with a note) the runs
//! that lack its numbers, and returns `None`, with a note, when no run has
//! any.

use discdiag_analysis::plot::{Figure, Panel, XyPanel, dashed};

use super::Plot;
use super::panels::{Key, Quantity, figure, grouped};
use super::runs::{at, number, radii, value};
use crate::summary::{Delta, Shape, Summary, Value};

fn plot(stem: &str, caption: &str, figure: Option<Figure>) -> Option<Plot> {
    figure.map(|figure| Plot {
        stem: stem.to_string(),
        caption: caption.to_string(),
        figure,
    })
}

/// Fig. 5: the central accretion rate Mdot_0 against the AV alpha, one
/// series per (AV kind, beta), and against N (log axis), with the time
/// standard deviation as error bars; in Msun/yr when every run with an
/// Mdot_0 has it in Msun/yr, else in code units (with a note).
pub fn fig5(runs: &[Summary], notes: &mut Vec<String>) -> Option<Plot> {
    let without: Vec<&str> = runs
        .iter()
        .filter(|s| s.mdot0.is_some() && s.mdot0_msun_yr.is_none())
        .map(|s| s.run.name.as_str())
        .collect();
    let q = if without.is_empty() {
        Quantity::new("Ṁ₀ [M☉/yr]", |s: &Summary| value(s.mdot0_msun_yr))
    } else {
        notes.push(format!(
            "Fig. 5: in code units, since run(s) {} have no units for Msun/yr",
            without.join(", ")
        ));
        Quantity::new("Ṁ₀ [code units]", |s: &Summary| value(s.mdot0))
    };
    plot(
        "fig05_mdot0",
        "Fig. 5: central mass accretion rate Ṁ₀ against the AV α per (AV, β) and against N",
        figure("Fig. 5", runs, &[q], notes),
    )
}

/// Fig. 9: alpha_2D (App. B) against the AV alpha per (AV kind, beta) and
/// against N, with fit errors: the first row is the mean of the fits (as
/// the paper's figure), then one row per fit radius.
pub fn fig9(runs: &[Summary], notes: &mut Vec<String>) -> Option<Plot> {
    let mut qs = vec![Quantity::new(
        "α_2D (mean of the fit radii)",
        |s: &Summary| value(s.alpha_2d_mean),
    )];
    qs.extend(radii(runs, |s| &s.alpha_2d).into_iter().map(|r| {
        Quantity::new(format!("α_2D at R = {}", number(r)), move |s: &Summary| {
            at(&s.alpha_2d, r)
        })
    }));
    plot(
        "fig09_alpha_2d",
        "Fig. 9: effective viscosity α_2D (mean of the fits, then at each fit radius) against the AV α per (AV, β) and against N",
        figure("Fig. 9", runs, &qs, notes),
    )
}

/// Fig. 10: the effective Reynolds number Re_eff = Ma / alpha_2D (Eq. 16)
/// at each fit radius against the AV alpha per (AV kind, beta) and against
/// N, one row per radius.
pub fn fig10(runs: &[Summary], notes: &mut Vec<String>) -> Option<Plot> {
    let qs: Vec<Quantity> = radii(runs, |s| &s.re_eff)
        .into_iter()
        .map(|r| {
            Quantity::new(
                format!("Re_eff at R = {}", number(r)),
                move |s: &Summary| at(&s.re_eff, r),
            )
        })
        .collect();
    plot(
        "fig10_re_eff",
        "Fig. 10: effective Reynolds number Re_eff = Ma/α_2D at each fit radius against the AV α per (AV, β) and against N",
        figure("Fig. 10", runs, &qs, notes),
    )
}

/// Fig. 11: alpha_2D against alpha_cont (Eqs. 7-8) at radius `r` (see
/// [`super::runs::common_radius`]), one colour per AV kind, alpha_2D fit
/// errors as error bars, and the dotted identity line alpha_2D = alpha_cont.
pub fn fig11(runs: &[Summary], r: Option<f64>, notes: &mut Vec<String>) -> Option<Plot> {
    let Some(r) = r else {
        notes.push("Fig. 11 skipped: the runs share no fit radius of α_2D and α_cont".into());
        return None;
    };
    let rs = number(r);
    let mut points = Vec::new();
    for s in runs {
        match (at(&s.alpha_cont, r), at(&s.alpha_2d, r)) {
            (Ok((x, _)), Ok((y, e))) => {
                let key = Key {
                    av: s.run.av.clone(),
                    alpha: None,
                    beta: None,
                };
                points.push((key, (x, y, e)));
            }
            (c, a) => {
                let why: Vec<String> = [("α_cont", c), ("α_2D", a)]
                    .into_iter()
                    .filter_map(|(n, v)| v.err().map(|w| format!("{n} {w}")))
                    .collect();
                notes.push(format!(
                    "Fig. 11: run {} left out: {}",
                    s.run.name,
                    why.join("; ")
                ));
            }
        }
    }
    if points.is_empty() {
        notes.push(format!(
            "Fig. 11 skipped: no run has both α_cont and α_2D at R = {rs}"
        ));
        return None;
    }
    let (lo, hi) = points
        .iter()
        .flat_map(|(_, (x, y, _))| [*x, *y])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let mut series = grouped(points, false);
    let colour = series.len();
    let diagonal: Vec<(f64, f64)> = (0..=40)
        .map(|i| {
            let x = lo + (hi - lo) * f64::from(i) / 40.0;
            (x, x)
        })
        .collect();
    series.extend(dashed(&diagonal, "identity α_2D = α_cont", colour));
    let p = XyPanel::linear(
        &format!("α_2D against α_cont at R = {rs}"),
        &format!("α_cont at R = {rs} (Eqs. 7-8)"),
        &format!("α_2D at R = {rs} (App. B)"),
        series,
    );
    plot(
        "fig11_alpha_2d_alpha_cont",
        &format!(
            "Fig. 11: effective viscosity α_2D against the continuum viscosity α_cont at R = {rs}, with the dotted identity line"
        ),
        Some(Figure {
            panels: vec![Panel::Xy(p)],
            rows: 1,
            cols: 1,
            size: (900, 700),
        }),
    )
}

/// Fig. 16: the asymptotic turbulent diffusion coefficient D_T / (c_s H)
/// (Eqs. 20-21) against the AV alpha per (AV kind, beta) and against N.
pub fn fig16(runs: &[Summary], notes: &mut Vec<String>) -> Option<Plot> {
    let q = Quantity::new("D_T / (c_s H)", |s: &Summary| value(s.d_t_over_csh));
    plot(
        "fig16_d_t",
        "Fig. 16: asymptotic turbulent diffusion coefficient D_T/(c_s H) against the AV α per (AV, β) and against N",
        figure("Fig. 16", runs, &[q], notes),
    )
}

/// Fig. 18: the mean Mach number of the velocity fluctuations Ma_f
/// (Eq. 22) over R in [1, 2.5] against the AV alpha per (AV kind, beta)
/// and against N.
pub fn fig18(runs: &[Summary], notes: &mut Vec<String>) -> Option<Plot> {
    let q = Quantity::new("⟨Ma_f⟩ over R ∈ [1, 2.5]", |s: &Summary| {
        value(s.ma_f_mean)
    });
    plot(
        "fig18_ma_f",
        "Fig. 18: mean Mach number of the velocity fluctuations Ma_f over R ∈ [1, 2.5] against the AV α per (AV, β) and against N",
        figure("Fig. 18", runs, &[q], notes),
    )
}

/// Fig. 19: the three components of the anisotropy vector delta (Eq. 23),
/// one row each, against the AV alpha per (AV kind, beta) and against N,
/// with the line delta = 0 (isotropy).
pub fn fig19(runs: &[Summary], notes: &mut Vec<String>) -> Option<Plot> {
    type Component = fn(&Delta) -> Value;
    let comps: [(&str, Component); 3] = [("δ_R", |d| d.R), ("δ_θ", |d| d.theta), ("δ_z", |d| d.z)];
    let qs: Vec<Quantity> = comps
        .into_iter()
        .map(|(sym, c)| {
            Quantity::new(sym, move |s: &Summary| value(s.delta.as_ref().map(c))).with_zero_line()
        })
        .collect();
    plot(
        "fig19_delta",
        "Fig. 19: anisotropy vector of the velocity fluctuations (δ_R, δ_θ, δ_z) against the AV α per (AV, β) and against N",
        figure("Fig. 19", runs, &qs, notes),
    )
}

/// Fig. 25: skewness S and kurtosis K of the PDFs of ln(rho/⟨rho⟩) and of
/// a_theta / <|a_theta|> on the ring (Eqs. 26-27), one row each, against
/// the AV alpha per (AV kind, beta) and against N, error bars the time
/// standard deviation; S has the Gaussian line S = 0.
pub fn fig25(runs: &[Summary], notes: &mut Vec<String>) -> Option<Plot> {
    type Pick = fn(&Summary) -> Option<Shape>;
    type Moment = fn(Shape) -> Value;
    let pdfs: [(&str, Pick); 2] = [
        ("ln(ρ/⟨ρ⟩)", |s| s.pdf_lnrho),
        ("a_θ/⟨|a_θ|⟩", |s| s.pdf_a_theta),
    ];
    let moments: [(&str, Moment, bool); 2] = [("S", |p| p.S, true), ("K", |p| p.K, false)];
    let mut qs = Vec::new();
    for (moment, get, gaussian_zero) in moments {
        for (of, pick) in pdfs {
            let q = Quantity::new(format!("{moment} of {of}"), move |s: &Summary| {
                value(pick(s).map(get))
            });
            qs.push(if gaussian_zero { q.with_zero_line() } else { q });
        }
    }
    plot(
        "fig25_s_k",
        "Fig. 25: skewness S and kurtosis K of the PDFs of ln(ρ/⟨ρ⟩) and a_θ/⟨|a_θ|⟩ against the AV α per (AV, β) and against N",
        figure("Fig. 25", runs, &qs, notes),
    )
}
