//! An output directory built under a temporary name beside its final place
//! and renamed into place when complete, so that an error (or an
//! interruption) never leaves a partial directory where the output belongs.
//!
//! An existing directory at the final place is replaced only when it is
//! empty or an earlier output of the same kind (it holds the `marker` file,
//! such as `summary.json`) and holds none of the inputs; anything else is refused,
//! so that `-o` can never delete a user's files.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A directory being written.
pub struct Staging {
    /// Where the files are written until [`Staging::commit`].
    pub dir: PathBuf,
    out: PathBuf,
    done: bool,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.to_path_buf();
    move |source| Error::Io { path, source }
}

/// Whether a process with this id is running.
fn alive(pid: u32) -> bool {
    Path::new("/proc").join(pid.to_string()).exists()
}

impl Staging {
    /// Starts the output `out`, which may replace an earlier output holding
    /// `marker`, and must not hold any of `inputs`. Leftovers of runs that
    /// were killed (`.NAME.partial-PID`, `.NAME.old-PID` of a process that
    /// is gone) are removed.
    pub fn new(out: &Path, marker: &str, inputs: &[PathBuf]) -> Result<Staging> {
        let name = out
            .file_name()
            .ok_or_else(|| Error::Request(format!("{}: not a directory name", out.display())))?
            .to_string_lossy()
            .into_owned();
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
                    "{}: the output directory holds the input {}; choose another -o",
                    out.display(),
                    i.display()
                )));
            }
            let empty = std::fs::read_dir(out).map_err(io(out))?.next().is_none();
            if !empty && !out.join(marker).is_file() {
                return Err(Error::Request(format!(
                    "{}: exists and is not an earlier output (no {marker}); choose another -o or remove it",
                    out.display()
                )));
            }
        }
        let parent = out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(io(parent))?;
        if let Ok(entries) = std::fs::read_dir(parent) {
            for e in entries.flatten() {
                let f = e.file_name().to_string_lossy().into_owned();
                let stale = [".partial-", ".old-"].iter().any(|kind| {
                    f.strip_prefix(&format!(".{name}{kind}"))
                        .and_then(|pid| pid.parse::<u32>().ok())
                        .is_some_and(|pid| pid != std::process::id() && !alive(pid))
                });
                if stale {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let dir = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        Ok(Staging {
            dir,
            out: out.to_path_buf(),
            done: false,
        })
    }

    /// Moves the finished directory into place, replacing the earlier
    /// output (put back if the move fails).
    pub fn commit(mut self) -> Result<()> {
        let name = self.out.file_name().unwrap_or_default().to_string_lossy();
        let old = self
            .dir
            .with_file_name(format!(".{name}.old-{}", std::process::id()));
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
