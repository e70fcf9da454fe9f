//! The files of an output directory as they are written: tables through
//! the analysis crate's [`write()`], figures queued and rendered in parallel
//! (PNG and SVG), and the list of what was written with captions.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use discdiag_analysis::global::{Diagnostic, write};
use discdiag_analysis::plot::{self, Figure};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::summary::Output;

/// Creates `dir` and its parents.
pub(crate) fn mkdir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Collects the files of a report as they are written, and the figures to
/// render at the end.
pub struct Writer {
    root: PathBuf,
    outputs: Mutex<Vec<Output>>,
    figures: Mutex<Vec<(String, String, Figure)>>,
}

impl Writer {
    /// A writer into `root`.
    pub fn new(root: &Path) -> Writer {
        Writer {
            root: root.to_path_buf(),
            outputs: Mutex::new(Vec::new()),
            figures: Mutex::new(Vec::new()),
        }
    }

    fn record(&self, path: String, kind: &str, caption: &str) {
        self.outputs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(Output {
                path,
                kind: kind.into(),
                caption: caption.into(),
            });
    }

    /// Writes `d` as `rel.csv` and `rel.parquet`.
    pub fn table(&self, rel: &str, caption: &str, d: &impl Diagnostic) -> Result<()> {
        self.table_as(rel, caption, d, &["csv", "parquet"])
    }

    /// Writes `d` as `rel.EXT` for each of `exts` (`csv`, `parquet`,
    /// `json`: see [`write()`]).
    pub fn table_as(
        &self,
        rel: &str,
        caption: &str,
        d: &impl Diagnostic,
        exts: &[&str],
    ) -> Result<()> {
        for ext in exts {
            let rel = format!("{rel}.{ext}");
            let path = self.root.join(&rel);
            if let Some(dir) = path.parent() {
                mkdir(dir)?;
            }
            write(&path, d)?;
            self.record(rel, "table", caption);
        }
        Ok(())
    }

    /// Queues a figure, rendered as `rel.png` and `rel.svg` by [`Writer::render`].
    pub fn figure(&self, rel: &str, caption: &str, fig: Figure) {
        self.figures
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((rel.to_string(), caption.to_string(), fig));
    }

    /// Renders the queued figures in parallel.
    pub fn render(&self, progress: &dyn Progress) -> Result<()> {
        let figs = std::mem::take(&mut *self.figures.lock().unwrap_or_else(|e| e.into_inner()));
        progress.stage("figures", figs.len() as u64);
        let written: Vec<Vec<Output>> = figs
            .par_iter()
            .map(|(rel, caption, fig)| {
                let mut out = Vec::with_capacity(2);
                for ext in ["png", "svg"] {
                    let rel = format!("{rel}.{ext}");
                    let path = self.root.join(&rel);
                    if let Some(dir) = path.parent() {
                        mkdir(dir)?;
                    }
                    plot::save(&path, fig)?;
                    out.push(Output {
                        path: rel,
                        kind: "figure".into(),
                        caption: caption.clone(),
                    });
                }
                progress.step();
                Ok(out)
            })
            .collect::<Result<_>>()?;
        self.outputs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(written.into_iter().flatten());
        Ok(())
    }

    /// The files written, tables in the order written, then the figures in
    /// the order queued.
    pub fn outputs(&self) -> Vec<Output> {
        self.outputs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }
}
