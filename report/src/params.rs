//! What a report measures and how finely: one set of choices (centre, EOS,
//! fit radii, ring, grids) from which the parameters of every diagnostic of
//! the analysis crate are made, so that a choice made once holds for all.

use discdiag_analysis::fluct::diffusion;
use discdiag_analysis::fluct::pdf::{self, Quantity};
use discdiag_analysis::fluct::ring::{MAX_POINTS, RingParams};
use discdiag_analysis::fluct::spectrum;
use discdiag_analysis::fluct::turbulence::{self, MEAN_RANGE, MeanFieldKind};
use discdiag_analysis::global::alpha::Form;
use discdiag_analysis::global::{alpha, alpha_cont, mach, mdot, reynolds, sigma, vertical, vrmap};
use discdiag_analysis::grid::{Centre, DiscExtent, MAX_BINS, RSpec};
use discdiag_analysis::io::ReadOptions;
use discdiag_analysis::meta::LocallyIsothermal;
use discdiag_analysis::{Param, render};
use discdiag_sim::viscosity::ArtificialViscosity;

use crate::error::{Error, Result};

/// The parameters of a report.
#[derive(Clone, Debug)]
pub struct Params {
    /// How to read the snapshots (format override; the columns are the
    /// report's own).
    pub read: ReadOptions,
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Equation of state replacing the headers'.
    pub eos: Option<LocallyIsothermal>,
    /// The artificial viscosity of the run, replacing the headers' (for
    /// alpha_cont, Eqs. 7-8, and for accelerations computed for the PDF of
    /// a_theta when the files have none).
    pub av: Option<ArtificialViscosity>,
    /// Run name for the summary (default: the snapshots' directory).
    pub name: Option<String>,
    /// Radii of the alpha_2D fits (App. B), of alpha_cont and Re_eff.
    pub fit_radii: Vec<f64>,
    /// Radial width of each fit annulus.
    pub fit_dr: f64,
    /// z bins of the v_R(z) profile of the fit.
    pub fit_nz: usize,
    /// The model of the fit: TL02's Eq. 11 with the EOS's c_s(R) (the
    /// default), or the paper's Eq. 15 as printed, whose c_s0 is the
    /// fitted H(R0) Omega(R0) (App. B step ii).
    pub fit_form: Form,
    /// Radial bins of Sigma, Mdot, Mach and the v_R map.
    pub r_bins: usize,
    /// The ring of the spectra and PDFs (App. A3).
    pub ring: RingParams,
    /// Bins of the PDFs.
    pub pdf_bins: usize,
    /// k_1 of the spectral slope fit (default: k_W / 4, two octaves below
    /// the top of the fit window, [`spectrum::window_top`]).
    pub k1: Option<f64>,
    /// Radial bins of the R-(z/H) grid of the fluctuation mean field.
    pub grid_nr: usize,
    /// z/H bins of that grid.
    pub grid_nz: usize,
    /// How the mean velocity of a grid cell is made (default: linear in R
    /// across the cell; `cell` is the paper's plain mean).
    pub mean_field: MeanFieldKind,
    /// Radius of the D_T annulus (Eqs. 20-21).
    pub d_t_r: f64,
    /// Its radial width.
    pub d_t_dr: f64,
    /// Time averages (fluctuations, the alpha_2D fit, D_T) start at this
    /// time (default: after the initial conditions, i.e. every snapshot but
    /// those at t = 0 when the series starts there).
    pub tmin: Option<f64>,
    /// Run the single-snapshot diagnostics on every snapshot, not only the
    /// last.
    pub each: bool,
    /// Skip unreadable snapshots (saying so) instead of stopping.
    pub skip_bad: bool,
    /// Accept snapshots whose headers say they come from different runs
    /// (see [`crate::series::run`]) instead of refusing the series.
    pub mixed_runs: bool,
    /// Figure axes in physical units.
    pub physical: bool,
    /// Also measure the headline numbers at other analysis resolutions
    /// ([`crate::accuracy`]).
    pub accuracy: bool,
    /// The disc's radial range and particle count, filled from the first
    /// snapshot by [`Params::fit_to`]: radial bins span it, and are fewer
    /// when the disc has too few particles for the bins asked.
    pub disc: Option<DiscExtent>,
}

impl Default for Params {
    /// The paper's choices: fits at R = 1 and 2 with dR = 0.2 and 20 z bins,
    /// the ring at R = 2, z = 0 with 1024 points, a 30 x 12 R-(z/H) grid,
    /// D_T at R = 2.
    fn default() -> Self {
        let a = alpha::Params::default();
        let ring = RingParams::default();
        let t = turbulence::Params::default();
        let d = diffusion::Params::default();
        Params {
            read: ReadOptions::default(),
            centre: Centre::Auto,
            eos: None,
            av: None,
            name: None,
            fit_radii: a.radii,
            fit_dr: a.dr,
            fit_nz: a.nz,
            fit_form: a.form,
            r_bins: 40,
            ring,
            pdf_bins: pdf::Params::default().bins,
            k1: None,
            grid_nr: t.r.bins,
            grid_nz: t.nz,
            mean_field: t.mean_field,
            d_t_r: d.r,
            d_t_dr: d.dr,
            tmin: None,
            each: false,
            skip_bad: false,
            mixed_runs: false,
            physical: false,
            accuracy: false,
            disc: None,
        }
    }
}

impl Params {
    /// An error naming the first parameter out of range: lengths and
    /// `cs0`, `k1` positive, `q` finite, and at least the bins each
    /// diagnostic needs.
    pub fn check(&self) -> Result<()> {
        let bad = |param: Param, msg: String| Err(Error::param(param, msg));
        let positive = [
            (
                Param::AnnulusWidth,
                "the width dR of the fit annuli",
                self.fit_dr,
            ),
            (
                Param::Cs0,
                "the sound speed c_s0",
                self.eos.map_or(1.0, |e| e.cs0()),
            ),
            (
                Param::K1,
                "the k_1 of the slope fit",
                self.k1.unwrap_or(1.0),
            ),
        ];
        if let Some((param, what, v)) = positive
            .into_iter()
            .find(|(_, _, v)| !(v.is_finite() && *v > 0.0))
        {
            return bad(param, format!("{what} = {v} must be a positive number"));
        }
        if let Some(q) = self.eos.map(|e| e.q()).filter(|q| !q.is_finite()) {
            return bad(
                Param::Q,
                format!("the exponent q = {q} must be a finite number"),
            );
        }
        if !self.ring.z.is_finite() {
            return bad(
                Param::RingZ,
                format!("the height z = {} of the ring must be finite", self.ring.z),
            );
        }
        if let Some((param, what, r)) = self
            .radii()
            .into_iter()
            .find(|(_, _, r)| !(r.is_finite() && *r > 0.0))
        {
            return bad(param, format!("{what} R = {r} must be positive"));
        }
        if self.fit_radii.is_empty() {
            return bad(
                Param::FitRadii,
                "no alpha_2D fit radius: give at least one".into(),
            );
        }
        if let Some((_, &r)) = self
            .fit_radii
            .iter()
            .enumerate()
            .find(|(i, r)| self.fit_radii[..*i].contains(r))
        {
            return bad(
                Param::FitRadii,
                format!("the alpha_2D fit radius R = {r} is given twice"),
            );
        }
        let counts = [
            (
                Param::FitNz,
                "z bins of the alpha_2D fit",
                self.fit_nz,
                3,
                MAX_BINS,
            ),
            (
                Param::RingPoints,
                "points on the ring",
                self.ring.points,
                8,
                MAX_POINTS,
            ),
            (
                Param::GridNr,
                "R bins of the fluctuation grid",
                self.grid_nr,
                1,
                MAX_BINS,
            ),
            (
                Param::GridNz,
                "z/H bins of the fluctuation grid",
                self.grid_nz,
                1,
                MAX_BINS,
            ),
            (Param::Bins, "radial bins", self.r_bins, 2, MAX_BINS),
        ];
        if let Some((param, what, v, min, max)) = counts
            .into_iter()
            .find(|(_, _, v, min, max)| !(min..=max).contains(&v))
        {
            return bad(param, format!("{v} {what}: {min} to {max} allowed"));
        }
        if self.name.as_deref().is_some_and(|n| n.trim().is_empty()) {
            return bad(
                Param::Name,
                "the run's name is empty: give one, or leave it out for the snapshots' directory"
                    .into(),
            );
        }
        Ok(())
    }

    /// The columns a report reads besides `x y z m h` (all of them: the
    /// report runs every diagnostic).
    pub fn columns() -> Vec<String> {
        ["id", "vx", "rho", "ax"].map(String::from).to_vec()
    }

    /// These parameters with radial bins fitted to `disc`.
    pub fn fit_to(&self, disc: Option<DiscExtent>) -> Params {
        Params {
            disc,
            ..self.clone()
        }
    }

    /// `bins` radial bins over the disc: its bulk when known (at most one
    /// bin per [`DiscExtent::PER_BIN`] particles, at least four), else the
    /// whole particle range.
    pub fn r(&self, bins: usize, log: bool) -> RSpec {
        match self.disc {
            Some(d) => RSpec::over(d, bins, log),
            None => RSpec::over_disc(bins, log),
        }
    }

    /// Whether a snapshot at time `t` enters the time averages of a series
    /// that starts at `t_first`.
    pub fn averaged(&self, t: f64, t_first: f64) -> bool {
        match self.tmin {
            Some(tmin) => t >= tmin,
            None => t_first != 0.0 || t > 0.0,
        }
    }

    /// Every radius the report is asked about, with the parameter that
    /// sets it and what it is the radius of.
    pub fn radii(&self) -> Vec<(Param, &'static str, f64)> {
        let mut r: Vec<(Param, &'static str, f64)> = self
            .fit_radii
            .iter()
            .map(|&r| (Param::FitRadii, "the alpha_2D fit radius", r))
            .collect();
        r.push((Param::RingR, "the ring's radius", self.ring.r));
        r.push((Param::DtR, "the radius of the D_T annulus", self.d_t_r));
        r
    }

    /// Sigma(R) (Eq. 14).
    pub fn sigma(&self) -> sigma::Params {
        sigma::Params {
            centre: self.centre,
            r: self.r(self.r_bins, true),
            fit_p: None,
        }
    }

    /// The 512-pixel column density seen from `view`, over every particle's
    /// kernel.
    pub fn render(&self, view: render::View) -> render::Params {
        render::Params {
            centre: self.centre,
            view,
            ..render::Params::default()
        }
    }

    /// rho(z) at the first fit radius (Fig. 2).
    pub fn vertical(&self) -> vertical::Params {
        vertical::Params {
            centre: self.centre,
            r: self.fit_radii.first().copied().unwrap_or(1.0),
            eos: self.eos,
            ..vertical::Params::default()
        }
    }

    /// H(R) in every annulus.
    pub fn scale_heights(&self) -> vertical::AllParams {
        let v = vertical::Params::default();
        vertical::AllParams {
            centre: self.centre,
            r: self.r(self.r_bins / 2, false),
            nz: v.nz,
            zmax_in_h: v.zmax_in_h,
            eos: self.eos,
        }
    }

    /// The <v_R>(R, z) map (Fig. 3).
    pub fn vr_map(&self) -> vrmap::Params {
        vrmap::Params {
            centre: self.centre,
            r: self.r(self.r_bins, false),
            eos: self.eos,
            ..vrmap::Params::default()
        }
    }

    /// The midplane Mach number.
    pub fn mach(&self) -> mach::Params {
        mach::Params {
            centre: self.centre,
            r: self.r(mach::Params::default().r.bins, true),
            eos: self.eos,
            ..mach::Params::default()
        }
    }

    /// Mdot(R) (Fig. 6).
    pub fn mdot(&self) -> mdot::Params {
        mdot::Params {
            centre: self.centre,
            r: self.r(self.r_bins, false),
        }
    }

    /// The alpha_2D fits (App. B).
    pub fn alpha(&self) -> alpha::Params {
        alpha::Params {
            centre: self.centre,
            radii: self.fit_radii.clone(),
            dr: self.fit_dr,
            nz: self.fit_nz,
            form: self.fit_form,
            eos: self.eos,
            sigma_bins: self.r(self.r_bins, true),
            ..alpha::Params::default()
        }
    }

    /// alpha_cont(R) over the disc (Eqs. 7-8).
    pub fn alpha_cont(&self) -> alpha_cont::Params {
        alpha_cont::Params {
            centre: self.centre,
            r: self.r(alpha_cont::Params::default().r.bins, false),
            av: self.av.map(|v| v.kind()),
            alpha: self.av.map(|v| v.alpha()),
            eos: self.eos,
            ..alpha_cont::Params::default()
        }
    }

    /// alpha_cont in the fit annulus about `r` (Table 3).
    pub fn alpha_cont_at(&self, r: f64) -> alpha_cont::Params {
        alpha_cont::Params {
            r: RSpec {
                rmin: Some(r - 0.5 * self.fit_dr),
                rmax: Some(r + 0.5 * self.fit_dr),
                bins: 1,
                log: false,
                exact: false,
            },
            ..self.alpha_cont()
        }
    }

    /// Re_eff at the fit radii (Eq. 16).
    pub fn reynolds(&self) -> reynolds::Params {
        reynolds::Params {
            alpha: self.alpha(),
            ..reynolds::Params::default()
        }
    }

    /// The fluctuation mean field over the whole disc (alpha_RS, Ma_f).
    pub fn turbulence(&self) -> turbulence::Params {
        turbulence::Params {
            centre: self.centre,
            r: self.r(self.grid_nr, false),
            nz: self.grid_nz,
            eos: self.eos,
            mean_field: self.mean_field,
            ..turbulence::Params::default()
        }
    }

    /// The mean field over the paper's range R in [1, 2.5] (delta, Fig. 19),
    /// as `discdiag anisotropy` takes it.
    pub fn anisotropy(&self) -> turbulence::Params {
        let p = self.turbulence();
        turbulence::Params {
            r: RSpec {
                rmin: Some(MEAN_RANGE.0),
                rmax: Some(MEAN_RANGE.1),
                ..p.r
            },
            ..p
        }
    }

    /// The ring with the report's centre.
    pub fn ring(&self) -> RingParams {
        RingParams {
            centre: self.centre,
            ..self.ring
        }
    }

    /// The spectrum average with the slope fit from `k1`.
    pub fn spectrum(&self, k1: Option<f64>) -> spectrum::Params {
        spectrum::Params {
            ring: self.ring(),
            fit_k1: k1,
        }
    }

    /// A PDF of `quantity` on the ring.
    pub fn pdf(&self, quantity: Quantity) -> pdf::Params {
        pdf::Params {
            ring: self.ring(),
            quantity,
            bins: self.pdf_bins,
            eos: self.eos,
            av: self.av,
            ..pdf::Params::default()
        }
    }

    /// D_T (Eqs. 20-21).
    pub fn diffusion(&self) -> diffusion::Params {
        diffusion::Params {
            centre: self.centre,
            r: self.d_t_r,
            dr: self.d_t_dr,
            eos: self.eos,
        }
    }
}
