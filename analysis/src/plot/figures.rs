//! The paper's figures built from diagnostic results: Sigma with the
//! vertical profile (Fig. 2), the <v_R> map (Fig. 3), Sigma and Mdot stacked
//! (Fig. 6) and the alpha_2D fit (Fig. 8), plain profiles for the other
//! diagnostics, and rendered images of the particles. Axes are in code
//! units (G = M_star = R0 = 1, as the paper's figures) or, with
//! [`Scales::physical`], in au, yr, km/s and cgs; accretion rates are in
//! Msun/yr whenever the snapshot has units.

use super::{Figure, ImagePanel, MapPanel, Panel, Series, XyPanel};
use crate::global::alpha::AlphaFit;
use crate::global::alpha_cont::AlphaCont;
use crate::global::mach::MachProfile;
use crate::global::mdot::{CentralProfile, MdotProfile, msun_per_year};
use crate::global::profile::Profile;
use crate::global::reynolds::Reynolds;
use crate::global::sigma::SigmaProfile;
use crate::global::vertical::{ScaleHeights, VerticalProfile, gaussian};
use crate::global::vrmap::VrMap;
use crate::meta::Units;
use crate::render::{Image, Mode};

/// Centimetres in an astronomical unit (IAU 2012).
pub const AU_CM: f64 = 1.495_978_707e13;

/// A conversion from code units for one kind of quantity.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    /// Factor from code units to the displayed unit.
    pub factor: f64,
    /// The displayed unit.
    pub unit: String,
}

impl Scale {
    fn code() -> Self {
        Scale {
            factor: 1.0,
            unit: "code units".into(),
        }
    }

    fn new(factor: f64, unit: &str) -> Self {
        Scale {
            factor,
            unit: unit.into(),
        }
    }

    fn label(&self, symbol: &str) -> String {
        format!("{symbol} [{}]", self.unit)
    }
}

/// The units figure axes are drawn in.
#[derive(Clone, Debug, PartialEq)]
pub struct Scales {
    /// Lengths (R, z, H).
    pub length: Scale,
    /// Times.
    pub time: Scale,
    /// Velocities.
    pub velocity: Scale,
    /// Surface densities.
    pub sigma: Scale,
    /// Volume densities.
    pub rho: Scale,
    /// Mass accretion rates.
    pub mdot: Scale,
}

impl Scales {
    /// Code units, with accretion rates in Msun/yr when `units` are known.
    pub fn code(units: Option<&Units>) -> Self {
        Scales {
            length: Scale::code(),
            time: Scale::code(),
            velocity: Scale::code(),
            sigma: Scale::code(),
            rho: Scale::code(),
            mdot: units.map_or(Scale::code(), |u| Scale::new(msun_per_year(u), "M☉/yr")),
        }
    }

    /// Physical units when `physical` (an error when the snapshot records
    /// no `units`), else code units.
    pub fn select(units: Option<&Units>, physical: bool) -> crate::Result<Self> {
        match (physical, units) {
            (true, Some(u)) => Ok(Scales::physical(u)),
            (true, None) => Err(crate::Error::Diagnostic(
                "physical units: the snapshot records no units".into(),
            )),
            (false, u) => Ok(Scales::code(u)),
        }
    }

    /// au, yr, km/s, g/cm^2, g/cm^3 and Msun/yr from the snapshot's units.
    pub fn physical(u: &Units) -> Self {
        Scales {
            length: Scale::new(u.udist / AU_CM, "au"),
            time: Scale::new(u.utime_years(), "yr"),
            velocity: Scale::new(u.udist / u.utime / 1e5, "km/s"),
            sigma: Scale::new(u.umass / (u.udist * u.udist), "g/cm²"),
            rho: Scale::new(u.umass / (u.udist * u.udist * u.udist), "g/cm³"),
            mdot: Scale::new(msun_per_year(u), "M☉/yr"),
        }
    }
}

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

fn single(p: Panel) -> Figure {
    Figure {
        panels: vec![p],
        rows: 1,
        cols: 1,
        size: (900, 600),
    }
}

fn sigma_panel(s: &SigmaProfile, u: &Scales) -> XyPanel {
    let (l, k) = (u.length.factor, u.sigma.factor);
    let mut p = XyPanel::linear(
        &format!(
            "Surface density, t = {:.4} {}",
            s.time * u.time.factor,
            u.time.unit
        ),
        &u.length.label("R"),
        &u.sigma.label("Σ"),
        vec![points(
            s.bins
                .iter()
                .map(|b| (b.R * l, b.sigma * k, b.sigma_err * k)),
            "Σ(R)",
            0,
        )],
    );
    p.log_x = true;
    p.log_y = true;
    p
}

/// The vertical profile rho(z) with its Gaussian fit (the inset of Fig. 2).
pub fn vertical_panel(v: &VerticalProfile, u: &Scales) -> XyPanel {
    let (l, k) = (u.length.factor, u.rho.factor);
    let zs: Vec<f64> = v.bins.iter().map(|b| b.z).collect();
    let (z0, z1) = (
        zs.first().copied().unwrap_or(-1.0),
        zs.last().copied().unwrap_or(1.0),
    );
    let fit = (0..=100).map(|i| {
        let z = z0 + (z1 - z0) * i as f64 / 100.0;
        (z * l, gaussian(&[v.rho0.ln(), v.H.ln()], z).0 * k)
    });
    XyPanel::linear(
        &format!(
            "ρ(R = {:.4}, z): H = {:.4} ± {:.4} {}",
            v.R * l,
            v.H * l,
            v.H_err * l,
            u.length.unit
        ),
        &u.length.label("z"),
        &u.rho.label("ρ"),
        vec![
            points(
                v.bins.iter().map(|b| (b.z * l, b.rho * k, b.rho_err * k)),
                "ρ(z)",
                0,
            ),
            curve(fit, "Gaussian fit (Eq. 9)", 1),
        ],
    )
}

/// Fig. 2: Sigma(R) on log axes, with the vertical profile at R_s beside it
/// when given.
pub fn sigma(s: &SigmaProfile, v: Option<&VerticalProfile>, u: &Scales) -> Figure {
    match v {
        None => single(Panel::Xy(sigma_panel(s, u))),
        Some(v) => Figure {
            panels: vec![
                Panel::Xy(sigma_panel(s, u)),
                Panel::Xy(vertical_panel(v, u)),
            ],
            rows: 1,
            cols: 2,
            size: (1400, 600),
        },
    }
}

/// The vertical profile alone.
pub fn vertical(v: &VerticalProfile, u: &Scales) -> Figure {
    single(Panel::Xy(vertical_panel(v, u)))
}

/// Fig. 3: <v_R>_theta(R, z), diverging colours centred on 0 (inflow blue).
pub fn vr_map(m: &VrMap, u: &Scales) -> Figure {
    let (l, k) = (u.length.factor, u.velocity.factor);
    let (hr, hz) = (
        0.5 * (m.r.hi - m.r.lo) / m.r.n as f64,
        0.5 * (m.z.hi - m.z.lo) / m.z.n as f64,
    );
    single(Panel::Map(MapPanel {
        title: "Azimuthally averaged radial velocity ⟨v_R⟩_θ".into(),
        x_desc: u.length.label("R"),
        y_desc: u.length.label("z"),
        bar_desc: format!("⟨v_R⟩ [{}] (< 0: inflow)", u.velocity.unit),
        cells: m
            .cells
            .iter()
            .map(|c| {
                [
                    (c.R - hr) * l,
                    (c.R + hr) * l,
                    (c.z - hz) * l,
                    (c.z + hz) * l,
                    c.vR * k,
                ]
            })
            .collect(),
        diverging: true,
    }))
}

/// Fig. 6: Sigma(R) above Mdot(R), with R_t marked.
pub fn sigma_mdot(m: &MdotProfile, u: &Scales) -> Figure {
    let (l, ks, km) = (u.length.factor, u.sigma.factor, u.mdot.factor);
    let mut top = XyPanel::linear(
        "Surface density",
        &u.length.label("R"),
        &u.sigma.label("Σ"),
        vec![curve(m.bins.iter().map(|b| (b.R * l, b.sigma * ks)), "", 0)],
    );
    top.log_y = true;
    let mut bottom = XyPanel::linear(
        "Mass accretion rate Ṁ(R) = −2πRΣ⟨v_R⟩ (> 0: accretion)",
        &u.length.label("R"),
        &u.mdot.label("Ṁ"),
        vec![points(
            m.bins
                .iter()
                .map(|b| (b.R * l, b.mdot * km, b.mdot_err * km)),
            "",
            1,
        )],
    );
    bottom.zero_line = true;
    if let Some(rt) = m.r_t {
        top.x_marks.push(rt * l);
        bottom.x_marks.push(rt * l);
        bottom
            .title
            .push_str(&format!(", R_t = {:.3} {}", rt * l, u.length.unit));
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
pub fn alpha_fit(a: &AlphaFit, u: &Scales) -> Figure {
    let (l, k) = (u.length.factor, u.velocity.factor);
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
                (z * l, f.model(a.form, z) * k)
            });
            let verdict = if f.meaningful {
                format!("α_2D = {:.4} ± {:.4}", f.alpha_2d, f.alpha_2d_err)
            } else {
                "fit meaningless".to_string()
            };
            let mut p = XyPanel::linear(
                &format!(
                    "R = {:.4} {}: {verdict}, χ²_red = {:.2}, p = {}",
                    f.R * l,
                    u.length.unit,
                    f.chi2_red,
                    if f.chi2_p >= 0.01 {
                        format!("{:.2}", f.chi2_p)
                    } else {
                        format!("{:.0e}", f.chi2_p)
                    }
                ),
                &u.length.label("z"),
                &u.velocity.label("⟨v_R⟩_θ"),
                vec![
                    points(
                        // At the bin's rms height, where the model is the
                        // bin's average (the fit's rule, see VzBin::z2).
                        f.bins
                            .iter()
                            .map(|b| (b.z.signum() * b.z2.sqrt() * l, b.vR * k, b.vR_err * k)),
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
pub fn mach(m: &MachProfile, u: &Scales) -> Figure {
    let l = u.length.factor;
    let mut p = XyPanel::linear(
        "Midplane Mach number",
        &u.length.label("R"),
        "Ma = |v| / c_s",
        vec![
            points(
                m.bins.iter().map(|b| (b.R * l, b.mach, b.mach_err)),
                "Ma(R)",
                0,
            ),
            curve(
                m.bins.iter().map(|b| (b.R * l, b.mach_kepler)),
                "v_K / c_s",
                1,
            ),
        ],
    );
    p.log_x = true;
    single(Panel::Xy(p))
}

/// alpha_cont(R) (Eqs. 7, 8).
pub fn alpha_cont(a: &AlphaCont, u: &Scales) -> Figure {
    let l = u.length.factor;
    single(Panel::Xy(XyPanel::linear(
        &format!("α_cont, {:?}, α = {}", a.av, a.alpha),
        &u.length.label("R"),
        "α_cont",
        vec![points(
            a.bins
                .iter()
                .map(|b| (b.R * l, b.alpha_cont, b.alpha_cont_err)),
            "",
            0,
        )],
    )))
}

/// A radial profile or an R-z map of an expression (the quantity itself is
/// drawn in code units).
pub fn profile(p: &Profile, u: &Scales) -> Figure {
    let l = u.length.factor;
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
            x_desc: u.length.label("R"),
            y_desc: u.length.label("z"),
            bar_desc: format!("{} [code units]", p.quantity),
            cells: p
                .bins
                .iter()
                .map(|b| {
                    let z = b.z.unwrap_or(0.0);
                    [
                        (b.R - hr) * l,
                        (b.R + hr) * l,
                        (z - hz) * l,
                        (z + hz) * l,
                        b.mean,
                    ]
                })
                .collect(),
            diverging: false,
        }))
    } else {
        single(Panel::Xy(XyPanel::linear(
            &format!("⟨{}⟩_θz", p.quantity),
            &u.length.label("R"),
            &format!("{} [code units]", p.quantity),
            vec![points(
                p.bins.iter().map(|b| (b.R * l, b.mean, b.err)),
                "",
                0,
            )],
        )))
    }
}

/// H(R) of every annulus with the analytic H of Eq. 13 when known.
pub fn scale_heights(s: &ScaleHeights, u: &Scales) -> Figure {
    let l = u.length.factor;
    let mut series = vec![points(
        s.radii.iter().map(|v| (v.R * l, v.H * l, v.H_err * l)),
        "Gaussian fit",
        0,
    )];
    if s.radii.iter().all(|v| v.H_analytic.is_some()) {
        series.push(curve(
            s.radii
                .iter()
                .map(|v| (v.R * l, v.H_analytic.unwrap_or(f64::NAN) * l)),
            "H = c_s/Ω (Eq. 13)",
            1,
        ));
    }
    let mut p = XyPanel::linear(
        "Scale height",
        &u.length.label("R"),
        &u.length.label("H"),
        series,
    );
    p.log_x = true;
    p.log_y = true;
    single(Panel::Xy(p))
}

/// The central accretion rate Mdot_0(t) (Sect. 4.3.1).
pub fn central(c: &CentralProfile, u: &Scales) -> Figure {
    let (kt, km) = (u.time.factor, u.mdot.factor);
    single(Panel::Xy(XyPanel::linear(
        "Central accretion rate",
        &u.time.label("t"),
        &u.mdot.label("Ṁ₀"),
        vec![
            curve(c.rates.iter().map(|r| (r.t * kt, r.mdot0 * km)), "", 0),
            points(c.rates.iter().map(|r| (r.t * kt, r.mdot0 * km, 0.0)), "", 0),
        ],
    )))
}

/// Re_eff at the fitted radii (Eq. 16).
pub fn reynolds(r: &Reynolds, u: &Scales) -> Figure {
    let l = u.length.factor;
    single(Panel::Xy(XyPanel::linear(
        "Effective Reynolds number Re = Ma / α_2D",
        &u.length.label("R"),
        "Re_eff",
        vec![points(
            r.radii.iter().map(|x| (x.R * l, x.re, x.re_err)),
            "",
            0,
        )],
    )))
}

/// The unit a rendered quantity is drawn in: `rho` as a density, the
/// velocity columns as velocities, the length columns as lengths, any
/// other expression in code units.
fn quantity_scale(q: &str, u: &Scales) -> Scale {
    match q.trim() {
        "rho" => u.rho.clone(),
        "vx" | "vy" | "vz" | "vR" | "vtheta" | "vphi" | "v" | "vK" | "cs" => u.velocity.clone(),
        "x" | "y" | "z" | "R" | "zc" | "r" | "h" | "H" => u.length.clone(),
        _ => Scale::code(),
    }
}

/// A rendered image (`discdiag render`) with its colorbar: the column
/// density Σ, a line-of-sight mean or a slice, in the units of `u`,
/// optionally as log10 (non-positive pixels blank, four decades of
/// colour). The time is in the
/// title; the plotting area keeps the image's aspect ratio unless it is
/// flatter than 640 x 200 pixels.
pub fn image(img: &Image, u: &Scales, log: bool) -> Figure {
    let l = u.length.factor;
    let (what, symbol, scale) = match img.mode {
        Mode::Column if img.is_sigma() => (
            "Column density".to_string(),
            "Σ".to_string(),
            u.sigma.clone(),
        ),
        Mode::Column => (
            format!("Mass-weighted line-of-sight mean of {}", img.quantity),
            format!("⟨{}⟩", img.quantity),
            quantity_scale(&img.quantity, u),
        ),
        Mode::Slice { z, normalised } => (
            format!(
                "{} at z′ = {:.4} {} (SPH, {})",
                img.quantity,
                z * l,
                u.length.unit,
                if normalised {
                    "normalised"
                } else {
                    "unnormalised"
                }
            ),
            img.quantity.clone(),
            quantity_scale(&img.quantity, u),
        ),
    };
    let values: Vec<f64> = img
        .values
        .iter()
        .map(|&v| {
            let v = v * scale.factor;
            if !log {
                v
            } else if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        })
        .collect();
    // On a log scale, the faint rim where kernels end would stretch the
    // colours over many decades: the range spans at most four decades
    // below the peak (and starts no lower than the first percentile).
    let range = log.then(|| {
        let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let hi = v.last().copied().unwrap_or(1.0);
        let lo = v.get(v.len() / 100).copied().unwrap_or(hi - 1.0);
        (lo.max(hi - 4.0), hi)
    });
    let (ax, ay) = img.view.axes();
    let [x0, x1, y0, y1] = img.extent();
    let unit = format!("[{}]", scale.unit);
    let plot_w = 640.0;
    let plot_h = (plot_w * img.ny as f64 / img.nx.max(1) as f64).clamp(200.0, 900.0);
    Figure {
        panels: vec![Panel::Image(ImagePanel {
            title: format!(
                "{what}, {}, t = {:.4} {}",
                img.view.describe(),
                img.time * u.time.factor,
                u.time.unit
            ),
            x_desc: u.length.label(ax),
            y_desc: u.length.label(ay),
            bar_desc: if log {
                format!("log₁₀ {symbol} {unit}")
            } else {
                format!("{symbol} {unit}")
            },
            extent: [x0 * l, x1 * l, y0 * l, y1 * l],
            nx: img.nx,
            ny: img.ny,
            values,
            range,
        })],
        rows: 1,
        cols: 1,
        size: ((plot_w + 224.0) as u32, (plot_h + 100.0) as u32),
    }
}
