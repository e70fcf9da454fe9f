//! An output directory built under a temporary name beside its final place
//! and renamed into place when complete, so that an error (or an
//! interruption) never leaves a partial directory where the output belongs.
//!
//! An existing directory at the final place is replaced only when it is
//! empty or an earlier output of the same kind (it holds the `marker` file,
//! such as `summary.json`) holding none of the inputs and no file that
//! output did not write (a snapshot kept in a report's directory, a note
//! beside a run); anything else is refused, so that `-o` can never delete a
//! user's files.
//!
//! The earlier output is moved aside (`.NAME.old-PID`) for the moment of the
//! swap; a process killed inside that moment leaves no output and the old
//! copy aside, and the next run puts the old copy back before anything else.
//! A partial directory is removed on SIGINT/SIGTERM
//! ([`discdiag_analysis::cleanup`]) and, after a kill, by the next run.

use std::path::{Path, PathBuf};

use discdiag_analysis::cleanup::{self, Partial};

use crate::error::{Error, Result};

/// The kind of the directory being written.
const PARTIAL: &str = "partial";
/// The kind of the earlier output moved aside during the swap.
const OLD: &str = "old";

/// A directory being written.
pub struct Staging {
    /// Where the files are written until [`Staging::commit`].
    pub dir: PathBuf,
    out: PathBuf,
    done: bool,
    _guard: Partial,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.to_path_buf();
    move |source| Error::Io { path, source }
}

/// Puts back an earlier output that a killed process had moved aside
/// (`.NAME.old-PID` of a process that is gone) when nothing is at `out`.
fn restore_old(out: &Path) -> Result<()> {
    if out.symlink_metadata().is_ok() {
        return Ok(());
    }
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let Ok(entries) = std::fs::read_dir(parent) else {
        return Ok(());
    };
    let old = entries.flatten().find(|e| {
        cleanup::leftover_pid(out, &[OLD], &e.file_name().to_string_lossy())
            .is_some_and(|pid| pid != std::process::id() && !cleanup::alive(pid))
    });
    if let Some(old) = old {
        std::fs::rename(old.path(), out).map_err(io(out))?;
    }
    Ok(())
}

/// The first file (or link, not followed) under `dir/rel`, depth first,
/// whose path relative to `dir` satisfies `pick`.
fn first_file(dir: &Path, rel: &Path, pick: &dyn Fn(&Path) -> bool) -> Result<Option<PathBuf>> {
    let here = dir.join(rel);
    let mut entries: Vec<_> = std::fs::read_dir(&here)
        .map_err(io(&here))?
        .collect::<std::io::Result<_>>()
        .map_err(io(&here))?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let path = rel.join(e.file_name());
        let is_dir = e.file_type().map_err(io(&e.path()))?.is_dir();
        let found = match is_dir {
            true => first_file(dir, &path, pick)?,
            false => pick(&path).then_some(path),
        };
        if found.is_some() {
            return Ok(found);
        }
    }
    Ok(None)
}

/// Whether a file, by its path relative to the output `out`, is `marker`
/// or one of the outputs that `out/marker` lists (a JSON object whose
/// `outputs` are objects with a `path`, as `summary.json` and
/// `comparison.json` are): the `wrote` of [`Staging::new`] for a report
/// or a comparison. The list is read once, here.
pub fn listed_in(out: &Path, marker: &str) -> impl Fn(&Path) -> bool + use<> {
    let text = std::fs::read_to_string(out.join(marker)).unwrap_or_default();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let mut listed: std::collections::HashSet<PathBuf> = json["outputs"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|o| o["path"].as_str().map(PathBuf::from))
        .collect();
    listed.insert(PathBuf::from(marker));
    move |rel| listed.contains(rel)
}

impl Staging {
    /// Starts the output `out`, which may replace an earlier output holding
    /// `marker` whose every file it wrote (`wrote`, called with each file's
    /// path relative to `out`), and must not hold any of
    /// `inputs`. An earlier output that a killed run left aside is first put
    /// back; the other leftovers of runs that were killed
    /// (`.NAME.partial-PID`, `.NAME.old-PID` of a process that is gone) are
    /// removed.
    pub fn new(
        out: &Path,
        marker: &str,
        inputs: &[PathBuf],
        wrote: &dyn Fn(&Path) -> bool,
    ) -> Result<Staging> {
        if out.file_name().is_none() {
            return Err(Error::Request(format!(
                "{}: not a directory name",
                out.display()
            )));
        }
        restore_old(out)?;
        if out.exists() {
            if !out.is_dir() {
                return Err(Error::Request(format!(
                    "{}: exists and is not a directory",
                    out.display()
                )));
            }
            let canon = out.canonicalize().map_err(io(out))?;
            if let Some(i) = inputs
                .iter()
                .find(|i| i.canonicalize().is_ok_and(|i| i.starts_with(&canon)))
            {
                return Err(Error::Request(format!(
                    "{}: the output directory holds the input {}; choose another output directory",
                    out.display(),
                    i.display()
                )));
            }
            let empty = std::fs::read_dir(out).map_err(io(out))?.next().is_none();
            if !empty && !out.join(marker).is_file() {
                return Err(Error::Request(format!(
                    "{}: exists and is not an earlier output (no {marker}); choose another output directory or remove it",
                    out.display()
                )));
            }
            if let Some(f) = first_file(out, Path::new(""), &|rel| !wrote(rel))? {
                return Err(Error::Request(format!(
                    "{}: holds {}, which the earlier output there did not write; move it, or choose another output directory",
                    out.display(),
                    out.join(f).display()
                )));
            }
        }
        let parent = out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(io(parent))?;
        cleanup::sweep(out, &[PARTIAL, OLD]);
        let dir = cleanup::partial_name(out, PARTIAL);
        let guard = Partial::register(&dir);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        Ok(Staging {
            dir,
            out: out.to_path_buf(),
            done: false,
            _guard: guard,
        })
    }

    /// Writes the output with `write` into the staging directory and moves
    /// it into place; an error of `write` names the final place `-o`, not
    /// the staging directory, and leaves the earlier output as it was.
    pub fn fill<T>(self, write: impl FnOnce(&Path) -> Result<T>) -> Result<T> {
        let t = write(&self.dir).map_err(|e| e.moved(&self.dir, &self.out))?;
        self.commit()?;
        Ok(t)
    }

    /// Moves the finished directory into place, replacing the earlier
    /// output (put back if the move fails).
    pub fn commit(mut self) -> Result<()> {
        let old = cleanup::partial_name(&self.out, OLD);
        let had = self.out.exists();
        if had {
            std::fs::rename(&self.out, &old).map_err(io(&self.out))?;
        }
        if let Err(e) = std::fs::rename(&self.dir, &self.out) {
            if had {
                let _ = std::fs::rename(&old, &self.out);
            }
            return Err(io(&self.out)(e));
        }
        self.done = true;
        if had {
            // The new output is in place; an old one that cannot be removed
            // now is swept by the next run.
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A process id no process has (above the kernel's pid_max limit).
    const DEAD: u32 = 4_194_305;

    /// Killed between its two renames, a report leaves no output and the
    /// old one aside; the next report, even one that fails, puts it back.
    #[test]
    fn an_old_output_left_aside_by_a_kill_is_restored_first() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("rep");
        let aside = dir.path().join(format!(".rep.old-{DEAD}"));
        std::fs::create_dir(&aside).unwrap();
        std::fs::write(aside.join("summary.json"), b"{\"old\": 1}").unwrap();
        let partial = dir.path().join(format!(".rep.partial-{DEAD}"));
        std::fs::create_dir(&partial).unwrap();
        let staging =
            Staging::new(&out, "summary.json", &[], &listed_in(&out, "summary.json")).unwrap();
        assert!(staging.dir.is_dir());
        drop(staging);
        assert_eq!(
            std::fs::read(out.join("summary.json")).unwrap(),
            b"{\"old\": 1}"
        );
        assert!(!aside.exists() && !partial.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn errors_while_filling_name_the_output_not_the_staging_directory() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("rep");
        let e = Staging::new(&out, "summary.json", &[], &listed_in(&out, "summary.json"))
            .unwrap()
            .fill(|d| -> Result<()> {
                let path = d.join("tables").join("sigma.csv");
                std::fs::write(&path, "x").map_err(|source| Error::Io { path, source })
            })
            .unwrap_err()
            .to_string();
        let want = format!("{}: ", out.join("tables").join("sigma.csv").display());
        assert!(e.starts_with(&want), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn commit_replaces_the_earlier_output() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("rep");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("summary.json"), b"old").unwrap();
        let staging =
            Staging::new(&out, "summary.json", &[], &listed_in(&out, "summary.json")).unwrap();
        std::fs::write(staging.dir.join("summary.json"), b"new").unwrap();
        staging.commit().unwrap();
        assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
