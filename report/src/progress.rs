//! Progress of a long report: stages with a known number of steps, and
//! notes (a skipped snapshot). The command line shows them as progress
//! bars on a terminal; libraries and tests pass [`Quiet`].

/// Receives the progress of a report.
pub trait Progress: Sync {
    /// A new stage of `len` steps begins; a stage without a name (a
    /// simulation) is described by its [`Progress::status`] line.
    fn stage(&self, name: &str, len: u64);
    /// One step of the current stage is done.
    fn step(&self);
    /// Something the user should know (printed above the bar).
    fn note(&self, msg: &str);
    /// The current stage is at `pos` of its steps, with a status line (a
    /// simulation's time and speed). Shown by progress that displays one;
    /// ignored by default.
    fn status(&self, pos: u64, msg: &str) {
        let _ = (pos, msg);
    }
}

/// Progress that shows nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Quiet;

impl Progress for Quiet {
    fn stage(&self, _: &str, _: u64) {}
    fn step(&self) {}
    fn note(&self, _: &str) {}
}
