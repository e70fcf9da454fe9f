//! `discdiag report`: every diagnostic of the paper on a snapshot series,
//! into one directory: `tables/` (CSV + Parquet), `figures/` (PNG + SVG),
//! `each/` (with `each`), `summary.json` and `index.html`.
//!
//! The directory is built under a temporary name beside `out` and renamed
//! into place at the end, so an error leaves no partial report.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use discdiag_analysis::Param;
use discdiag_analysis::meta::Units;
use discdiag_analysis::plot::figures::Scales;

use crate::error::{Error, Result};
use crate::params::Params;
use crate::progress::{Progress, Quiet};
use crate::run::window;
use crate::series::{self, Global, Series};
use crate::staging::{Staging, listed_in};
use crate::summary::{self, Output, Summary};
use crate::writer::{Writer, mkdir};
use crate::{accuracy, averages, headlines, html, outputs};

/// The axis scales of the figures: physical units when asked for (the
/// snapshots must record them), else code units.
fn scales(p: &Params, units: Option<&Units>) -> Result<Scales> {
    match (p.physical, units) {
        (true, Some(u)) => Ok(Scales::physical(u)),
        (true, None) => Err(Error::param(
            Param::Physical,
            "figures in physical units need the units, and the snapshots record none",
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
                return Err(Error::param(
                    Param::Each,
                    format!(
                        "the outputs of each snapshot of {} and {} would both go to each/{stem}/; give snapshots with distinct names",
                        other.display(),
                        f.display()
                    ),
                ));
            }
        }
    }
    let listed = listed_in(out, summary::FILE);
    // reproduce keeps its Table 3 window beside a run's report.
    let wrote = |rel: &Path| listed(rel) || rel == Path::new(window::FILE);
    Staging::new(out, summary::FILE, files, &wrote)?
        .fill(|dir| write_report(dir, files, p, progress, pass))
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
        outputs::write_global(g, &format!("each/{stem}/"), &u, &w, &mut notes)?;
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
        outputs::accuracy(&acc).write("", &w)?;
    }
    let run = headlines::run_info(files, &series, p);
    let units = series.steps.last().and_then(|s| s.meta.units);
    let u = scales(p, units.as_ref())?;
    let mut notes: Vec<String> = series
        .skipped
        .iter()
        .map(|s| format!("skipped {s}"))
        .collect();
    let (f, last) = averages::fluct(series, p, &mut notes);
    outputs::write_global(&last, "", &u, &w, &mut notes)?;
    outputs::write_series(&f, &u, &w)?;
    w.render(progress)?;
    notes.extend(each_notes.into_inner().unwrap_or_else(|e| e.into_inner()));
    let mut s = headlines::summary(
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
