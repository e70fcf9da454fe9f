//! The snapshot files of a series as the user names them: files, or
//! directories of a run.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Files that sit beside snapshots in a run directory and are not ones.
const NOT_SNAPSHOTS: [&str; 12] = [
    "csv", "json", "toml", "txt", "log", "md", "png", "svg", "html", "in", "setup", "pdf",
];

/// The snapshot files of `paths`: files as given, directories expanded to
/// their files in name order (hidden files and the text, table and figure
/// files of a run directory left out).
pub fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|source| Error::Io {
                    path: p.clone(),
                    source,
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && is_snapshot_name(f))
                .collect();
            if files.is_empty() {
                return Err(Error::Input {
                    path: p.clone(),
                    what: "no snapshot files in the directory".into(),
                });
            }
            files.sort();
            out.extend(files);
        } else if p.exists() {
            out.push(p.clone());
        } else {
            return Err(Error::Input {
                path: p.clone(),
                what: "no such file".into(),
            });
        }
    }
    Ok(out)
}

fn is_snapshot_name(f: &Path) -> bool {
    let hidden = f
        .file_name()
        .is_some_and(|n| n.to_string_lossy().starts_with('.'));
    let ext = f
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    !hidden && !ext.is_some_and(|e| NOT_SNAPSHOTS.contains(&e.as_str()))
}
