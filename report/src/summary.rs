//! `summary.json`: the headline numbers of a report, the run parameters
//! they belong to, and the list of files the report wrote. `discdiag
//! compare` reads it back, so every field is both written and parsed here.

use std::path::Path;

use discdiag_analysis::global::alpha::Form;
use discdiag_analysis::io;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The version of the summary layout; bumped when a field changes meaning.
pub const VERSION: u32 = 1;

/// The file name of the summary inside a report directory.
pub const FILE: &str = "summary.json";

/// A value with its uncertainty: an error of a fit, or the standard
/// deviation over the snapshots of a time average.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Value {
    /// The value.
    pub value: f64,
    /// Its error or time standard deviation (0 for a single snapshot).
    pub err: f64,
}

/// A value at one radius.
#[allow(non_snake_case)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AtRadius {
    /// Radius, code units.
    pub R: f64,
    /// The value, when it is determined there.
    pub value: Option<f64>,
    /// Its error.
    pub err: Option<f64>,
    /// Why the value is missing or not to be trusted, when it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The run the snapshots come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Run name (the simulation name, e.g. `S17`, or the directory name).
    pub name: String,
    /// Gas particles in the first snapshot: the run's resolution (the
    /// paper's N; accretion removes some later).
    pub n: u64,
    /// Artificial-viscosity kind (`mg83`, `mu96`), when the files record it.
    pub av: Option<String>,
    /// AV alpha.
    pub alpha: Option<f64>,
    /// AV beta.
    pub beta: Option<f64>,
    /// Snapshots in the series.
    pub snapshots: usize,
    /// Time of the first snapshot, code units.
    pub t_first: f64,
    /// Time of the last snapshot, code units.
    pub t_last: f64,
    /// Format of the files.
    pub format: String,
    /// Snapshots that were skipped as unreadable (`--skip-bad`), with why.
    #[serde(default)]
    pub skipped: Vec<String>,
}

/// One file the report wrote, relative to the report directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Output {
    /// Path relative to the report directory.
    pub path: String,
    /// `table` or `figure`.
    pub kind: String,
    /// What it shows (the caption of a figure).
    pub caption: String,
}

/// Skewness and kurtosis of a PDF over the series (Figs. 23-25).
#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    /// Skewness S, with its time standard deviation.
    pub S: Value,
    /// Kurtosis K, with its time standard deviation.
    pub K: Value,
}

/// The anisotropy vector delta of Eq. 23 (Fig. 19).
#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Delta {
    /// delta_R.
    pub R: Value,
    /// delta_theta.
    pub theta: Value,
    /// delta_z.
    pub z: Value,
}

/// The slope a_2 of one velocity component's ring spectrum (Figs. 20-22).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpectralSlope {
    /// `R`, `theta` or `z`.
    pub component: String,
    /// The slope, when the component has power between k_1 and k_2.
    pub slope: Option<Value>,
}

/// The headline numbers of a report. A number that the series cannot give
/// (a time derivative of a single snapshot, say) is `None`, written as
/// `null`, with the reason in `notes`.
#[allow(non_snake_case)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// [`VERSION`].
    pub version: u32,
    /// The run.
    pub run: Run,
    /// alpha_2D at each fit radius (App. B, Fig. 9): one fit of the v_R(z)
    /// profile averaged over the snapshots of the time averages.
    pub alpha_2d: Vec<AtRadius>,
    /// The model of those fits (`derived`, TL02 Eq. 11, or `paper`, Eq. 15
    /// as printed; summaries written before this field used `derived`).
    #[serde(default)]
    pub alpha_2d_form: Form,
    /// Inverse-variance mean of the meaningful alpha_2D fits.
    pub alpha_2d_mean: Option<Value>,
    /// alpha_cont (Eqs. 7-8) at each fit radius (Fig. 11, Table 3).
    pub alpha_cont: Vec<AtRadius>,
    /// Re_eff = Ma / alpha_2D (Eq. 16) at each fit radius (Fig. 10).
    pub re_eff: Vec<AtRadius>,
    /// Mean alpha_RS (Eq. 18) over R in [1, 2.5], with its standard error
    /// (particle sampling, or the time scatter when larger).
    pub alpha_rs_mean: Option<Value>,
    /// Re_T = ⟨Ma⟩ / |⟨alpha_RS⟩| (Eq. 19) over R in [1, 2.5], with its
    /// propagated standard error; `null` (reason in `notes`) when alpha_RS
    /// is within 2 standard errors of zero.
    pub re_t: Option<Value>,
    /// Central accretion rate Mdot_0 (Sect. 4.3.1, Fig. 5), code units,
    /// mean and std over the intervals of the series.
    pub mdot0: Option<Value>,
    /// The same in Msun/yr, when the files have units.
    pub mdot0_msun_yr: Option<Value>,
    /// Asymptotic D_T / (c_s H) (Eqs. 20-21, Fig. 16), with its jackknife
    /// standard error over the particles followed.
    pub d_t_over_csh: Option<Value>,
    /// Mean Ma_f = <|u|> / c_s (Eq. 22) over R in [1, 2.5] (Fig. 18).
    pub ma_f_mean: Option<Value>,
    /// The mean field of the fluctuation diagnostics (alpha_RS, Re_T, Ma_f,
    /// delta): `linear` in R across a cell or the paper's plain `cell` mean.
    #[serde(default)]
    pub mean_field: Option<String>,
    /// Anisotropy vector (Eq. 23, Fig. 19).
    pub delta: Option<Delta>,
    /// Spectral slopes a_2 on the ring.
    pub spectral_slope: Vec<SpectralSlope>,
    /// k_1 of the slope fit (k_2 = 1/h is the ring's own).
    pub spectral_k1: Option<f64>,
    /// k_W, the top of the slope fit, where the kernel's transfer
    /// |W~(2 pi k h)|^2 falls to 0.9 (k_W = 0.094 k_2).
    #[serde(default)]
    pub spectral_k_max: Option<f64>,
    /// How the slope is fitted (the window, and that P is not divided by
    /// the transfer).
    #[serde(default)]
    pub spectral_fit: Option<String>,
    /// S and K of the PDF of ln(rho/⟨rho⟩) on the ring (Figs. 23, 25).
    pub pdf_lnrho: Option<Shape>,
    /// S and K of the PDF of a_theta / <|a_theta|> on the ring (Figs. 24, 25).
    pub pdf_a_theta: Option<Shape>,
    /// Why a headline number is missing, one line each.
    pub notes: Vec<String>,
    /// The files written, with captions.
    pub outputs: Vec<Output>,
}

/// The longest summary read, bytes (a report's is a few tens of kB).
const READ_LIMIT: u64 = 64 << 20;

impl Summary {
    /// Reads `DIR/summary.json` (or the file itself when given a file).
    pub fn read(path: &Path) -> Result<Summary> {
        let file = if path.is_dir() {
            path.join(FILE)
        } else {
            path.to_path_buf()
        };
        let text = io::read_text(&file, READ_LIMIT).map_err(|source| Error::Io {
            path: file.clone(),
            source,
        })?;
        let s: Summary = serde_json::from_str(&text).map_err(|e| Error::Input {
            path: file.clone(),
            what: format!("not a discdiag summary: {e}"),
        })?;
        if s.version != VERSION {
            return Err(Error::Input {
                path: file,
                what: format!(
                    "summary version {} (this discdiag reads {VERSION})",
                    s.version
                ),
            });
        }
        Ok(s)
    }

    /// Every headline number that is determined, by name (`alpha_2d(R=1)`,
    /// `delta_theta`, `S_lnrho`, ...), in a fixed order.
    pub fn headlines(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        let mut put = |name: String, v: Option<f64>| {
            if let Some(v) = v.filter(|v| v.is_finite()) {
                out.push((name, v));
            }
        };
        for (what, list) in [
            ("alpha_2d", &self.alpha_2d),
            ("alpha_cont", &self.alpha_cont),
            ("re_eff", &self.re_eff),
        ] {
            for a in list {
                put(format!("{what}(R={})", a.R), a.value);
            }
        }
        let v = |x: &Option<Value>| x.map(|x| x.value);
        put("alpha_2d_mean".into(), v(&self.alpha_2d_mean));
        put("alpha_rs_mean".into(), v(&self.alpha_rs_mean));
        put("re_t".into(), v(&self.re_t));
        put("mdot0".into(), v(&self.mdot0));
        put("d_t_over_csh".into(), v(&self.d_t_over_csh));
        put("ma_f_mean".into(), v(&self.ma_f_mean));
        if let Some(d) = self.delta {
            put("delta_R".into(), Some(d.R.value));
            put("delta_theta".into(), Some(d.theta.value));
            put("delta_z".into(), Some(d.z.value));
        }
        for c in &self.spectral_slope {
            put(format!("slope_{}", c.component), c.slope.map(|s| s.value));
        }
        for (what, p) in [("lnrho", self.pdf_lnrho), ("a_theta", self.pdf_a_theta)] {
            if let Some(p) = p {
                put(format!("S_{what}"), Some(p.S.value));
                put(format!("K_{what}"), Some(p.K.value));
            }
        }
        out
    }

    /// The summary as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary of plain values always serialises")
    }
}
