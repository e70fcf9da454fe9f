//! `discdiag compare`: the paper's comparison figures (Figs. 5, 9, 10, 11,
//! 16, 18, 19, 25) and Table 3 from the `summary.json` of several reports,
//! and, when runs are the paper's runs of Table 3, that table and Fig. 11
//! with the paper's own numbers beside ours ([`paper`]; from the window of
//! each report's `window.json` when it has one).
//!
//! [`plan`] is pure: summaries in, figures, tables and notes out. A run
//! that lacks a number is left out of the figure or table that needs it,
//! with a note; a figure no run has numbers for is skipped with a note.
//! [`compare`] renders the plan into a directory (every figure as PNG and
//! SVG, every table as CSV, Parquet and JSON, and `comparison.json` listing
//! the runs, the files with their captions and the notes), built under a
//! temporary name and renamed into place, so a failed write leaves nothing.

pub mod figures;
pub mod panels;
pub mod paper;
pub mod runs;
pub mod tables;

use std::path::{Path, PathBuf};

use discdiag_analysis::plot::Figure;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::progress::Quiet;
use crate::run::window::Window;
use crate::staging::{Staging, listed_in};
use crate::summary::{Output, Summary};
use crate::writer::Writer;
use tables::RunTable;

/// The version of the `comparison.json` layout.
pub const VERSION: u32 = 1;

/// The file name of the listing inside the output directory.
pub const FILE: &str = "comparison.json";

/// A report to compare: its directory and its summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The report directory (or summary file) it was read from.
    pub dir: PathBuf,
    /// Its `summary.json`.
    pub summary: Summary,
}

impl Report {
    /// Reads the summary of the report directory `dir` (or the summary
    /// file `dir`).
    pub fn read(dir: &Path) -> Result<Report> {
        Ok(Report {
            dir: dir.to_path_buf(),
            summary: Summary::read(dir)?,
        })
    }
}

/// Choices of a comparison.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    /// Radius of Table 3 and Fig. 11; `None`: R = 1 when every run has
    /// alpha_2D and alpha_cont there, else the first radius they all have.
    pub radius: Option<f64>,
}

/// A comparison figure, ready to render.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// File name without extension (`fig05_mdot0`).
    pub stem: String,
    /// Caption, citing the paper's figure.
    pub caption: String,
    /// The figure.
    pub figure: Figure,
}

/// Everything a comparison shows, before anything is written.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The figures that have data, in the paper's order.
    pub figures: Vec<Plot>,
    /// Table 3 and its radius, when the runs share a fit radius.
    pub table3: Option<(f64, RunTable)>,
    /// Every headline number per run.
    pub headlines: RunTable,
    /// The paper's Table 3 and Fig. 11 beside ours, when runs are the
    /// paper's.
    pub paper: Option<paper::PaperTable3>,
    /// What was left out and why, one line each.
    pub notes: Vec<String>,
}

/// One compared run, as listed in `comparison.json`; its position is the
/// `run` column of the CSV and Parquet tables.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunEntry {
    /// Run name.
    pub name: String,
    /// The report directory it was read from.
    pub dir: String,
    /// AV kind.
    pub av: Option<String>,
    /// AV alpha.
    pub alpha: Option<f64>,
    /// AV beta.
    pub beta: Option<f64>,
    /// Gas particles.
    #[serde(rename = "N")]
    pub n: u64,
}

/// What [`compare`] wrote: the content of `comparison.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// [`VERSION`].
    pub version: u32,
    /// The runs, in the order given.
    pub runs: Vec<RunEntry>,
    /// The files written (relative to the output directory), with captions;
    /// `comparison.json` itself is written last and not listed.
    pub outputs: Vec<Output>,
    /// What was left out and why.
    pub notes: Vec<String>,
}

/// The figures and tables of `runs` (pure: nothing is read or written).
pub fn plan(runs: &[Summary], opts: &Options) -> Result<Plan> {
    plan_with(runs, &[], opts)
}

/// [`plan`] with the Table 3 windows of the runs (`windows[i]` that of
/// `runs[i]`; missing entries are runs without one).
pub fn plan_with(runs: &[Summary], windows: &[Option<&Window>], opts: &Options) -> Result<Plan> {
    if runs.is_empty() {
        return Err(Error::Request("no reports to compare".into()));
    }
    if let Some(r) = opts.radius {
        let fitted = runs::radii(runs, |s| &s.alpha_2d);
        // An infinite radius would be the "same" as any by relative error.
        if !(r.is_finite() && fitted.iter().any(|&f| runs::same_radius(f, r))) {
            let list: Vec<String> = fitted.iter().map(|&f| runs::number(f)).collect();
            return Err(Error::Request(format!(
                "--radius {r}: no run was fitted there (their fit radii: {})",
                if list.is_empty() {
                    "none".into()
                } else {
                    list.join(", ")
                }
            )));
        }
    }
    let mut notes: Vec<String> = runs
        .iter()
        .filter(|s| s.run.alpha.is_none())
        .map(|s| {
            format!(
                "run {} records no AV alpha: left out of every panel against α",
                s.run.name
            )
        })
        .collect();
    if let Some(other) = runs
        .iter()
        .find(|s| s.alpha_2d_form != runs[0].alpha_2d_form)
    {
        notes.push(format!(
            "α_2D of the runs was fitted with different models (run {}: {}, run {}: {}; report --fit-form): Figs. 9-11 and Table 3 set them side by side",
            runs[0].run.name, runs[0].alpha_2d_form, other.run.name, other.alpha_2d_form
        ));
    }
    let radius = runs::common_radius(runs, opts.radius);
    let figures = [
        figures::fig5(runs, &mut notes),
        figures::fig9(runs, &mut notes),
        figures::fig10(runs, &mut notes),
        figures::fig11(runs, radius, &mut notes),
        figures::fig16(runs, &mut notes),
        figures::fig18(runs, &mut notes),
        figures::fig19(runs, &mut notes),
        figures::fig25(runs, &mut notes),
    ]
    .into_iter()
    .flatten()
    .collect();
    let table3 = match radius {
        Some(r) => Some((r, tables::table3(runs, r, &mut notes))),
        None => {
            notes.push("Table 3 skipped: the runs share no fit radius of α_2D and α_cont".into());
            None
        }
    };
    let headlines = tables::headlines(runs);
    for (stem, t) in table3
        .iter()
        .map(|(_, t)| ("table3", t))
        .chain([("headlines", &headlines)])
    {
        for (column, lacking) in t.incomplete() {
            notes.push(format!(
                "{stem}.csv, {stem}.parquet: column {column} left out (no value for {}); {stem}.json has it as null",
                lacking.join(", ")
            ));
        }
    }
    Ok(Plan {
        figures,
        table3,
        headlines,
        paper: paper::table3(runs, windows),
        notes,
    })
}

/// Compares `reports` into the directory `out` (created when missing):
/// the [`plan`] of their summaries rendered to files, then
/// `comparison.json`, written under a temporary name and renamed into
/// place ([`Staging`]): an error leaves `out` as it was.
pub fn compare(reports: &[Report], out: &Path, opts: &Options) -> Result<Comparison> {
    let mut seen = std::collections::HashMap::new();
    for r in reports {
        let file = match r.dir.is_dir() {
            true => r.dir.join(crate::summary::FILE),
            false => r.dir.clone(),
        };
        let key = file.canonicalize().unwrap_or(file);
        if let Some(first) = seen.insert(key, &r.dir) {
            return Err(Error::Request(format!(
                "{} and {} are the same report: give each run once",
                first.display(),
                r.dir.display()
            )));
        }
    }
    let summaries: Vec<Summary> = reports.iter().map(|r| r.summary.clone()).collect();
    let windows = reports
        .iter()
        .map(|r| match r.dir.is_dir() {
            true => Window::read(&r.dir),
            false => Ok(None),
        })
        .collect::<Result<Vec<_>>>()?;
    let window_refs: Vec<Option<&Window>> = windows.iter().map(Option::as_ref).collect();
    let Plan {
        figures,
        table3,
        headlines,
        paper,
        notes,
    } = plan_with(&summaries, &window_refs, opts)?;
    let inputs: Vec<PathBuf> = reports.iter().map(|r| r.dir.clone()).collect();
    Staging::new(out, FILE, &inputs, &listed_in(out, FILE))?.fill(|dir| {
    let w = Writer::new(dir);
    const TABLES: [&str; 3] = ["csv", "parquet", "json"];
    if let Some((r, t)) = &table3 {
        let caption = format!(
            "Table 3: α_cont and α_2D ± fit error at R = {} (run = index into comparison.json runs)",
            runs::number(*r)
        );
        w.table_as("table3", &caption, t, &TABLES)?;
    }
    w.table_as(
        "headlines",
        "Every headline number of every run (run = index into comparison.json runs)",
        &headlines,
        &TABLES,
    )?;
    let markdown = match paper {
        Some(t) => {
            w.table_as(
                "table3_paper",
                "Table 3 against the paper: α_cont and α_2D at R = 1, the paper's and ours, the difference in combined errors (run = index into comparison.json runs)",
                &t.table,
                &TABLES,
            )?;
            w.figure(&t.figure.stem, &t.figure.caption, t.figure.figure);
            Some(t.markdown)
        }
        None => None,
    };
    for p in figures {
        w.figure(&p.stem, &p.caption, p.figure);
    }
    w.render(&Quiet)?;
    let mut outputs = w.outputs();
    if let Some(text) = markdown {
        let name = "table3_paper.md";
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| Error::Io { path, source })?;
        outputs.push(Output {
            path: name.into(),
            kind: "table".into(),
            caption: "Table 3 of the paper with ours beside it, as Markdown".into(),
        });
    }
    let comparison = Comparison {
        version: VERSION,
        runs: reports
            .iter()
            .map(|r| RunEntry {
                name: r.summary.run.name.clone(),
                dir: r.dir.display().to_string(),
                av: r.summary.run.av.clone(),
                alpha: r.summary.run.alpha,
                beta: r.summary.run.beta,
                n: r.summary.run.n,
            })
            .collect(),
        outputs,
        notes,
    };
    let text = serde_json::to_string_pretty(&comparison)
        .map_err(|e| Error::Request(format!("comparison.json: {e}")))?;
    let listing = dir.join(FILE);
    std::fs::write(&listing, format!("{text}\n")).map_err(|source| Error::Io {
        path: listing,
        source,
    })?;
    Ok(comparison)
    })
}
