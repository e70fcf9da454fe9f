//! The paper's figures built from diagnostic results: Sigma with the
//! vertical profile (Fig. 2), the <v_R> map (Fig. 3), Sigma and Mdot stacked
//! (Fig. 6) and the alpha_2D fit (Fig. 8), plus plain profiles for the other
//! diagnostics. Quantities are in code units (G = M_star = R0 = 1), except
//! accretion rates, which are in Msun/yr when the snapshot has units.

use super::{Figure, MapPanel, Panel, Series, XyPanel};
use crate::global::alpha::AlphaFit;
use crate::global::alpha_cont::AlphaCont;
use crate::global::mach::MachProfile;
use crate::global::mdot::{CentralProfile, MdotProfile};
use crate::global::profile::Profile;
use crate::global::reynolds::Reynolds;
use crate::global::sigma::SigmaProfile;
use crate::global::vertical::{ScaleHeights, VerticalProfile, gaussian};
use crate::global::vrmap::VrMap;

fn points(s: impl Iterator<Item = (f64, f64, f64)>, label: &str, colour: usize) -> Series {
    Series {
        label: label.to_string(),
        points: s.collect(),
        line: false,
        colour,
    }
}

fn curve(s: impl Iterator<Item = (f64, f64)>, label: &str, colour: usize) -> Series {
    Series {
        label: label.to_string(),
        points: s.map(|(x, y)| (x, y, 0.0)).collect(),
        line: true,
        colour,
    }
}

fn xy(title: &str, x_desc: &str, y_desc: &str, series: Vec<Series>) -> XyPanel {
    XyPanel {
        title: title.to_string(),
        x_desc: x_desc.to_string(),
        y_desc: y_desc.to_string(),
        log_x: false,
        log_y: false,
        zero_line: false,
        x_marks: Vec::new(),
        series,
    }
}

fn single(p: Panel) -> Figure {
    Figure {
        panels: vec![p],
        rows: 1,
        cols: 1,
        size: (900, 600),
    }
}

fn sigma_panel(s: &SigmaProfile) -> XyPanel {
    let mut p = xy(
        &format!("Surface density, t = {}", s.time),
        "R [code units]",
        "Σ [code units]",
        vec![points(
            s.bins.iter().map(|b| (b.R, b.sigma, b.sigma_err)),
            "Σ(R)",
            0,
        )],
    );
    p.log_x = true;
    p.log_y = true;
    p
}

/// The vertical profile rho(z) with its Gaussian fit (the inset of Fig. 2).
pub fn vertical_panel(v: &VerticalProfile) -> XyPanel {
    let zs: Vec<f64> = v.bins.iter().map(|b| b.z).collect();
    let (z0, z1) = (
        zs.first().copied().unwrap_or(-1.0),
        zs.last().copied().unwrap_or(1.0),
    );
    let fit = (0..=100).map(|i| {
        let z = z0 + (z1 - z0) * i as f64 / 100.0;
        (z, gaussian(&[v.rho0.ln(), v.H.ln()], z).0)
    });
    xy(
        &format!("ρ(R = {}, z): H = {:.4} ± {:.4}", v.R, v.H, v.H_err),
        "z [code units]",
        "ρ [code units]",
        vec![
            points(v.bins.iter().map(|b| (b.z, b.rho, b.rho_err)), "ρ(z)", 0),
            curve(fit, "Gaussian fit (Eq. 9)", 1),
        ],
    )
}

/// Fig. 2: Sigma(R) on log axes, with the vertical profile at R_s beside it
/// when given.
pub fn sigma(s: &SigmaProfile, v: Option<&VerticalProfile>) -> Figure {
    match v {
        None => single(Panel::Xy(sigma_panel(s))),
        Some(v) => Figure {
            panels: vec![Panel::Xy(sigma_panel(s)), Panel::Xy(vertical_panel(v))],
            rows: 1,
            cols: 2,
            size: (1400, 600),
        },
    }
}

/// The vertical profile alone.
pub fn vertical(v: &VerticalProfile) -> Figure {
    single(Panel::Xy(vertical_panel(v)))
}

/// Fig. 3: <v_R>_theta(R, z), diverging colours centred on 0 (inflow blue).
pub fn vr_map(m: &VrMap) -> Figure {
    let (hr, hz) = (
        0.5 * (m.r.hi - m.r.lo) / m.r.n as f64,
        0.5 * (m.z.hi - m.z.lo) / m.z.n as f64,
    );
    single(Panel::Map(MapPanel {
        title: "Azimuthally averaged radial velocity ⟨v_R⟩_θ".into(),
        x_desc: "R [code units]".into(),
        y_desc: "z [code units]".into(),
        bar_desc: "⟨v_R⟩ [code units] (< 0: inflow)".into(),
        cells: m
            .cells
            .iter()
            .map(|c| [c.R - hr, c.R + hr, c.z - hz, c.z + hz, c.vR])
            .collect(),
        diverging: true,
    }))
}

/// Fig. 6: Sigma(R) above Mdot(R), with R_t marked.
pub fn sigma_mdot(m: &MdotProfile) -> Figure {
    let mut top = xy(
        "Surface density",
        "R [code units]",
        "Σ [code units]",
        vec![curve(m.bins.iter().map(|b| (b.R, b.sigma)), "", 0)],
    );
    top.log_y = true;
    let (k, unit) = match m.msun_per_yr {
        Some(k) => (k, "M☉/yr"),
        None => (1.0, "code units"),
    };
    let mut bottom = xy(
        "Mass accretion rate Ṁ(R) = −2πRΣ⟨v_R⟩ (> 0: accretion)",
        "R [code units]",
        &format!("Ṁ [{unit}]"),
        vec![points(
            m.bins.iter().map(|b| (b.R, b.mdot * k, b.mdot_err * k)),
            "",
            1,
        )],
    );
    bottom.zero_line = true;
    if let Some(rt) = m.r_t {
        top.x_marks.push(rt);
        bottom.x_marks.push(rt);
        bottom.title.push_str(&format!(", R_t = {rt:.3}"));
    }
    Figure {
        panels: vec![Panel::Xy(top), Panel::Xy(bottom)],
        rows: 2,
        cols: 1,
        size: (900, 900),
    }
}

/// Fig. 8: the v_R(z) profile at each radius with error bars and the fitted
/// TL02 curve.
pub fn alpha_fit(a: &AlphaFit) -> Figure {
    let panels: Vec<Panel> = a
        .radii
        .iter()
        .map(|f| {
            let (z0, z1) = (
                f.bins.first().map_or(-1.0, |b| b.z),
                f.bins.last().map_or(1.0, |b| b.z),
            );
            let model = (0..=100).map(|i| {
                let z = z0 + (z1 - z0) * i as f64 / 100.0;
                (z, f.model(a.form, z))
            });
            let verdict = if f.meaningful {
                format!("α_2D = {:.4} ± {:.4}", f.alpha_2d, f.alpha_2d_err)
            } else {
                "fit meaningless".to_string()
            };
            let mut p = xy(
                &format!("R = {}: {verdict}, χ²_red = {:.2}", f.R, f.chi2_red),
                "z [code units]",
                "⟨v_R⟩_θ [code units]",
                vec![
                    points(
                        f.bins.iter().map(|b| (b.z, b.vR, b.vR_err)),
                        "simulation",
                        0,
                    ),
                    curve(model, "TL02 model", 1),
                ],
            );
            p.zero_line = true;
            Panel::Xy(p)
        })
        .collect();
    let rows = panels.len().max(1);
    Figure {
        panels,
        rows,
        cols: 1,
        size: (900, 450 * rows as u32),
    }
}

/// Ma(R) with the Keplerian estimate of Sect. 4.2.2.
pub fn mach(m: &MachProfile) -> Figure {
    let mut p = xy(
        "Midplane Mach number",
        "R [code units]",
        "Ma = |v| / c_s",
        vec![
            points(m.bins.iter().map(|b| (b.R, b.mach, b.mach_err)), "Ma(R)", 0),
            curve(m.bins.iter().map(|b| (b.R, b.mach_kepler)), "v_K / c_s", 1),
        ],
    );
    p.log_x = true;
    single(Panel::Xy(p))
}

/// alpha_cont(R) (Eqs. 7, 8).
pub fn alpha_cont(a: &AlphaCont) -> Figure {
    single(Panel::Xy(xy(
        &format!("α_cont, {:?}, α = {}", a.av, a.alpha),
        "R [code units]",
        "α_cont",
        vec![points(
            a.bins.iter().map(|b| (b.R, b.alpha_cont, b.alpha_cont_err)),
            "",
            0,
        )],
    )))
}

/// A radial profile or an R-z map of an expression.
pub fn profile(p: &Profile) -> Figure {
    if p.bins.iter().any(|b| b.z.is_some()) {
        let mut rs: Vec<f64> = p.bins.iter().map(|b| b.R).collect();
        rs.dedup();
        let mut zs: Vec<f64> = p.bins.iter().filter_map(|b| b.z).collect();
        zs.sort_by(f64::total_cmp);
        zs.dedup();
        let half = |v: &[f64]| {
            if v.len() > 1 {
                0.5 * (v[1] - v[0])
            } else {
                0.5
            }
        };
        let (hr, hz) = (half(&rs), half(&zs));
        single(Panel::Map(MapPanel {
            title: format!("⟨{}⟩_θ", p.quantity),
            x_desc: "R [code units]".into(),
            y_desc: "z [code units]".into(),
            bar_desc: p.quantity.clone(),
            cells: p
                .bins
                .iter()
                .map(|b| {
                    let z = b.z.unwrap_or(0.0);
                    [b.R - hr, b.R + hr, z - hz, z + hz, b.mean]
                })
                .collect(),
            diverging: false,
        }))
    } else {
        single(Panel::Xy(xy(
            &format!("⟨{}⟩_θz", p.quantity),
            "R [code units]",
            &p.quantity,
            vec![points(p.bins.iter().map(|b| (b.R, b.mean, b.err)), "", 0)],
        )))
    }
}

/// H(R) of every annulus with the analytic H of Eq. 13 when known.
pub fn scale_heights(s: &ScaleHeights) -> Figure {
    let mut series = vec![points(
        s.radii.iter().map(|v| (v.R, v.H, v.H_err)),
        "Gaussian fit",
        0,
    )];
    if s.radii.iter().all(|v| v.H_analytic.is_some()) {
        series.push(curve(
            s.radii
                .iter()
                .map(|v| (v.R, v.H_analytic.unwrap_or(f64::NAN))),
            "H = c_s/Ω (Eq. 13)",
            1,
        ));
    }
    let mut p = xy("Scale height", "R [code units]", "H [code units]", series);
    p.log_x = true;
    p.log_y = true;
    single(Panel::Xy(p))
}

/// The central accretion rate Mdot_0(t) (Sect. 4.3.1).
pub fn central(c: &CentralProfile) -> Figure {
    let (k, unit) = match c.msun_per_yr {
        Some(k) => (k, "M☉/yr"),
        None => (1.0, "code units"),
    };
    single(Panel::Xy(xy(
        "Central accretion rate",
        "t [code units]",
        &format!("Ṁ₀ [{unit}]"),
        vec![
            curve(c.rates.iter().map(|r| (r.t, r.mdot0 * k)), "", 0),
            points(c.rates.iter().map(|r| (r.t, r.mdot0 * k, 0.0)), "", 0),
        ],
    )))
}

/// Re_eff at the fitted radii (Eq. 16).
pub fn reynolds(r: &Reynolds) -> Figure {
    single(Panel::Xy(xy(
        "Effective Reynolds number Re = Ma / α_2D",
        "R [code units]",
        "Re_eff",
        vec![points(r.radii.iter().map(|x| (x.R, x.re, x.re_err)), "", 0)],
    )))
}
