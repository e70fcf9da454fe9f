//! Partial outputs: the temporary files and directories an output is built
//! in before it is renamed into place, named `.NAME.KIND-PID` beside it.
//!
//! Two paths remove them when the process does not finish:
//!
//! - a process stopped by SIGINT or SIGTERM: every partial output in flight
//!   is registered here ([`Partial`]) and [`remove_in_flight`] deletes them;
//!   the binary calls it from its signal thread before it exits. This
//!   registry is the crate's one piece of process-wide state, as a signal
//!   reaches the process, not a call;
//! - a process killed outright (SIGKILL, a crash): the next output written
//!   in the same directory removes the leftovers of processes that no longer
//!   run ([`sweep`]).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The partial outputs of this process not yet renamed into place.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// The name of the partial output of kind `kind` (`tmp`, `partial`, `old`)
/// for the final output `path`, in this process: `.NAME.KIND-PID` beside it.
pub fn partial_name(path: &Path, kind: &str) -> PathBuf {
    let name = stem(path);
    path.with_file_name(format!(".{name}.{kind}-{}", std::process::id()))
}

/// Longest output name kept whole in a partial output's name: with the dot,
/// `.partial-` and a ten-digit process id it stays within the 255 bytes a
/// file name may have.
const MAX_STEM: usize = 200;

/// The NAME of the partial outputs of `path`: its file name, or for a name
/// longer than [`MAX_STEM`] bytes (which the partial name's additions
/// would take past the file system's limit, refusing an output that
/// itself fits) its first 180 bytes and a hash of the whole name, so that
/// two long names differing only at their end do not share one.
fn stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if name.len() <= MAX_STEM {
        return name;
    }
    let mut cut = 180;
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    // FNV-1a: stable across builds, so a later run finds the leftovers.
    let hash = name.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{}~{hash:016x}", &name[..cut])
}

/// A partial output registered for removal on SIGINT/SIGTERM while the guard
/// lives. Dropping the guard only unregisters: the owner removes or renames
/// the path itself.
#[derive(Debug)]
pub struct Partial {
    path: PathBuf,
}

impl Partial {
    /// Registers `path`.
    pub fn register(path: &Path) -> Partial {
        in_flight().push(path.to_path_buf());
        Partial {
            path: path.to_path_buf(),
        }
    }

    /// The registered path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        let mut list = in_flight();
        if let Some(i) = list.iter().position(|p| *p == self.path) {
            list.swap_remove(i);
        }
    }
}

/// Removes every registered partial output (files and directories) and
/// returns how many were there. For the binary's SIGINT/SIGTERM handler.
pub fn remove_in_flight() -> usize {
    let list = std::mem::take(&mut *in_flight());
    list.iter().for_each(|p| remove(p));
    list.len()
}

/// Removes a file, or a directory with everything in it; a path already gone
/// is no error.
fn remove(p: &Path) {
    if p.is_dir() {
        let _ = std::fs::remove_dir_all(p);
    } else {
        let _ = std::fs::remove_file(p);
    }
}

/// Whether a process with this id is running.
pub fn alive(pid: u32) -> bool {
    Path::new("/proc").join(pid.to_string()).exists()
}

/// The process id of a leftover `.NAME.KIND-PID` of `path` for one of
/// `kinds`, when `entry` (a file name in `path`'s directory) is one.
pub fn leftover_pid(path: &Path, kinds: &[&str], entry: &str) -> Option<u32> {
    path.file_name()?;
    let name = stem(path);
    kinds.iter().find_map(|kind| {
        entry
            .strip_prefix(&format!(".{name}.{kind}-"))
            .and_then(|pid| pid.parse::<u32>().ok())
    })
}

/// Removes the leftovers `.NAME.KIND-PID` of `path` for `kinds` whose
/// process is gone (files and directories).
pub fn sweep(path: &Path, kinds: &[&str]) {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let f = e.file_name().to_string_lossy().into_owned();
        let stale = leftover_pid(path, kinds, &f)
            .is_some_and(|pid| pid != std::process::id() && !alive(pid));
        if stale {
            remove(&e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A process id no process has (above the kernel's pid_max limit).
    const DEAD: u32 = 4_194_305;

    /// An output name that fits the file system's 255 bytes has partial
    /// outputs that fit too, distinct for names that differ at the end,
    /// and found again as leftovers.
    #[test]
    fn a_long_output_name_has_a_partial_name_that_fits() {
        let dir = tempfile::tempdir().unwrap();
        let long = |last: char| dir.path().join(format!("{}{last}.csv", "é".repeat(124)));
        let (a, b) = (long('a'), long('b'));
        assert_eq!(a.file_name().unwrap().len(), 253);
        let (pa, pb) = (partial_name(&a, "partial"), partial_name(&b, "partial"));
        assert!(pa.file_name().unwrap().len() <= 255, "{}", pa.display());
        assert_ne!(pa, pb);
        std::fs::write(&pa, b"x").unwrap();
        std::fs::write(&a, b"x").unwrap();
        let entry = pa.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(
            leftover_pid(&a, &["partial"], &entry),
            Some(std::process::id())
        );
        assert_eq!(leftover_pid(&b, &["partial"], &entry), None);
    }

    #[test]
    fn sweep_removes_dead_leftovers_only() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run.h5");
        let dead = dir.path().join(format!(".run.h5.tmp-{DEAD}"));
        let mine = partial_name(&out, "tmp");
        let other = dir.path().join(format!(".other.h5.tmp-{DEAD}"));
        for p in [&dead, &mine, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join(format!(".run.h5.partial-{DEAD}"))).unwrap();
        sweep(&out, &["tmp", "partial"]);
        assert!(!dead.exists());
        assert!(!dir.path().join(format!(".run.h5.partial-{DEAD}")).exists());
        assert!(mine.exists(), "this process's own partial output is kept");
        assert!(
            other.exists(),
            "another output's leftover is not this one's"
        );
    }

    /// The registry itself, without [`remove_in_flight`], which would also
    /// take the partial outputs of tests running beside this one.
    #[test]
    fn a_guard_registers_its_path_while_it_lives() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a");
        let g = Partial::register(&p);
        assert_eq!(g.path(), p);
        assert!(in_flight().contains(&p));
        drop(g);
        assert!(!in_flight().contains(&p));
    }

    #[test]
    fn remove_takes_files_and_whole_directories() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        std::fs::write(&a, b"x").unwrap();
        std::fs::create_dir(&b).unwrap();
        std::fs::write(b.join("inner"), b"x").unwrap();
        remove(&a);
        remove(&b);
        remove(&dir.path().join("never there"));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
