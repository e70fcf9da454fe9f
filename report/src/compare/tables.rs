//! The comparison tables: Table 3 (alpha_cont and alpha_2D at one radius)
//! and every headline number per run. Both are a [`RunTable`]: its JSON
//! keeps every value (missing ones as `null`) with the run names and AV
//! kinds; its CSV and Parquet hold the run index (into the `runs` of
//! `comparison.json`), N and the columns every row has a value in.

use discdiag_analysis::global::{Diagnostic, Table};
use serde::Serialize;

use super::runs::{at, entry, number, radii};
use crate::summary::{AtRadius, Summary, Value};

/// One numeric column of a [`RunTable`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Column {
    /// Column name.
    pub name: String,
    /// One value per row; `None` where the run has none.
    pub values: Vec<Option<f64>>,
}

/// A table with one row per run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunTable {
    /// Run names, one per row.
    pub runs: Vec<String>,
    /// AV kinds, one per row.
    pub av: Vec<Option<String>>,
    /// Position of each row's run in the comparison's list of runs.
    pub index: Vec<u64>,
    /// Gas particles of each row's run.
    #[serde(rename = "N")]
    pub n: Vec<u64>,
    /// The numeric columns.
    pub columns: Vec<Column>,
}

impl RunTable {
    /// An empty table over `rows` (comparison index, summary).
    pub(super) fn over(rows: &[(usize, &Summary)]) -> Self {
        RunTable {
            runs: rows.iter().map(|(_, s)| s.run.name.clone()).collect(),
            av: rows.iter().map(|(_, s)| s.run.av.clone()).collect(),
            index: rows.iter().map(|&(i, _)| i as u64).collect(),
            n: rows.iter().map(|(_, s)| s.run.n).collect(),
            columns: Vec::new(),
        }
    }

    /// Appends the column `name` with one value per row.
    pub(super) fn push(&mut self, name: &str, values: Vec<Option<f64>>) {
        self.columns.push(Column {
            name: name.to_string(),
            values,
        });
    }

    /// Appends the column `name` read from each row's summary.
    fn column(
        &mut self,
        rows: &[(usize, &Summary)],
        name: &str,
        f: impl Fn(&Summary) -> Option<f64>,
    ) {
        self.push(name, rows.iter().map(|(_, s)| f(s)).collect());
    }

    /// Appends `name` and `name_err` from a value with its error.
    fn pair(
        &mut self,
        rows: &[(usize, &Summary)],
        name: &str,
        f: impl Fn(&Summary) -> Option<Value>,
    ) {
        self.column(rows, name, |s| f(s).map(|v| v.value));
        self.column(rows, &format!("{name}_err"), |s| f(s).map(|v| v.err));
    }

    /// Appends `name_R<r>` (and `name_err_R<r>` with `err`) for every
    /// radius some row's per-radius list has.
    fn per_radius(
        &mut self,
        rows: &[(usize, &Summary)],
        name: &str,
        err: bool,
        list: impl Fn(&Summary) -> &[AtRadius],
    ) {
        for r in radii(rows.iter().map(|(_, s)| *s), &list) {
            let rs = number(r);
            self.column(rows, &format!("{name}_R{rs}"), |s| {
                entry(list(s), r).and_then(|a| a.value)
            });
            if err {
                self.column(rows, &format!("{name}_err_R{rs}"), |s| {
                    entry(list(s), r).and_then(|a| a.err)
                });
            }
        }
    }

    /// The columns left out of CSV and Parquet, each with the runs that
    /// lack a value in it.
    pub fn incomplete(&self) -> Vec<(&str, Vec<&str>)> {
        self.columns
            .iter()
            .filter_map(|c| {
                let lacking: Vec<&str> = c
                    .values
                    .iter()
                    .zip(&self.runs)
                    .filter(|(v, _)| v.is_none())
                    .map(|(_, n)| n.as_str())
                    .collect();
                (!lacking.is_empty()).then_some((c.name.as_str(), lacking))
            })
            .collect()
    }
}

impl Diagnostic for RunTable {
    fn table(&self) -> Table {
        let t = Table::default()
            .u64("run", self.index.clone())
            .str("name", self.runs.clone())
            .str(
                "av",
                self.av
                    .iter()
                    .map(|a| a.clone().unwrap_or_default())
                    .collect(),
            )
            .u64("N", self.n.clone());
        self.columns.iter().fold(t, |t, c| {
            match c.values.iter().copied().collect::<Option<Vec<f64>>>() {
                Some(v) => t.f64(&c.name, v),
                None => t,
            }
        })
    }
}

/// Table 3 at radius `r`: AV alpha and beta, R, alpha_cont, alpha_2D and
/// its fit error, one row per run that has both viscosities at `r` (the
/// others left out with a note).
pub fn table3(runs: &[Summary], r: f64, notes: &mut Vec<String>) -> RunTable {
    let rows: Vec<(usize, &Summary)> = runs
        .iter()
        .enumerate()
        .filter(|(_, s)| {
            let why: Vec<String> = [
                ("α_cont", at(&s.alpha_cont, r)),
                ("α_2D", at(&s.alpha_2d, r)),
            ]
            .into_iter()
            .filter_map(|(n, v)| v.err().map(|w| format!("{n} {w}")))
            .collect();
            if !why.is_empty() {
                notes.push(format!(
                    "Table 3: run {} left out: {}",
                    s.run.name,
                    why.join("; ")
                ));
            }
            why.is_empty()
        })
        .collect();
    let mut t = RunTable::over(&rows);
    t.column(&rows, "alpha", |s| s.run.alpha);
    t.column(&rows, "beta", |s| s.run.beta);
    t.column(&rows, "R", |_| Some(r));
    t.column(&rows, "alpha_cont", |s| {
        at(&s.alpha_cont, r).ok().map(|v| v.0)
    });
    t.column(&rows, "alpha_2d", |s| at(&s.alpha_2d, r).ok().map(|v| v.0));
    t.column(&rows, "alpha_2d_err", |s| {
        at(&s.alpha_2d, r).ok().map(|v| v.1)
    });
    t
}

/// Every headline number of every run: run parameters, alpha_2D,
/// alpha_cont and Re_eff at each fit radius, the time-averaged numbers
/// with their standard deviations, delta, the spectral slopes and the S
/// and K of both PDFs.
pub fn headlines(runs: &[Summary]) -> RunTable {
    let rows: Vec<(usize, &Summary)> = runs.iter().enumerate().collect();
    let mut t = RunTable::over(&rows);
    t.column(&rows, "alpha", |s| s.run.alpha);
    t.column(&rows, "beta", |s| s.run.beta);
    t.column(&rows, "snapshots", |s| Some(s.run.snapshots as f64));
    t.column(&rows, "t_first", |s| Some(s.run.t_first));
    t.column(&rows, "t_last", |s| Some(s.run.t_last));
    t.per_radius(&rows, "alpha_2d", true, |s| &s.alpha_2d);
    t.pair(&rows, "alpha_2d_mean", |s| s.alpha_2d_mean);
    t.per_radius(&rows, "alpha_cont", false, |s| &s.alpha_cont);
    t.per_radius(&rows, "re_eff", true, |s| &s.re_eff);
    t.pair(&rows, "alpha_rs_mean", |s| s.alpha_rs_mean);
    t.pair(&rows, "re_t", |s| s.re_t);
    t.pair(&rows, "mdot0", |s| s.mdot0);
    t.pair(&rows, "mdot0_msun_yr", |s| s.mdot0_msun_yr);
    t.pair(&rows, "d_t_over_csh", |s| s.d_t_over_csh);
    t.pair(&rows, "ma_f_mean", |s| s.ma_f_mean);
    t.pair(&rows, "delta_R", |s| s.delta.map(|d| d.R));
    t.pair(&rows, "delta_theta", |s| s.delta.map(|d| d.theta));
    t.pair(&rows, "delta_z", |s| s.delta.map(|d| d.z));
    let mut components: Vec<&str> = Vec::new();
    for c in runs.iter().flat_map(|s| &s.spectral_slope) {
        if !components.contains(&c.component.as_str()) {
            components.push(&c.component);
        }
    }
    for c in components {
        t.pair(&rows, &format!("slope_{c}"), |s| {
            s.spectral_slope
                .iter()
                .find(|x| x.component == c)
                .and_then(|x| x.slope)
        });
    }
    t.column(&rows, "spectral_k1", |s| s.spectral_k1);
    t.pair(&rows, "lnrho_S", |s| s.pdf_lnrho.map(|p| p.S));
    t.pair(&rows, "lnrho_K", |s| s.pdf_lnrho.map(|p| p.K));
    t.pair(&rows, "a_theta_S", |s| s.pdf_a_theta.map(|p| p.S));
    t.pair(&rows, "a_theta_K", |s| s.pdf_a_theta.map(|p| p.K));
    t
}
