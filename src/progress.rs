//! Progress bars that show on a terminal and stay silent otherwise.

use std::sync::Mutex;

use discdiag_report::Progress;
use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `len` items; hidden when stderr is not a terminal or there is
/// only one item.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    if len < 2 {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} [{elapsed}]") {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar
}

/// A bar whose status line says where the work is (a simulation's time and
/// speed) instead of counting items.
fn status_bar(len: u64) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{bar:30} {msg} [{elapsed}]") {
        bar.set_style(style);
    }
    bar
}

/// Progress bars on stderr, one per stage (a stage without a name shows
/// its status line); hidden when not a terminal.
#[derive(Default)]
pub struct Bars(Mutex<Option<ProgressBar>>);

impl Bars {
    /// Runs `f` (which prints) with the current bar hidden.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        match &*self.0.lock().unwrap_or_else(|e| e.into_inner()) {
            Some(b) => b.suspend(f),
            None => f(),
        }
    }
}

impl Progress for Bars {
    fn stage(&self, name: &str, len: u64) {
        let mut b = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(old) = b.take() {
            old.finish_and_clear();
        }
        *b = Some(if name.is_empty() {
            status_bar(len)
        } else {
            bar(len, name)
        });
    }

    fn step(&self) {
        if let Some(b) = &*self.0.lock().unwrap_or_else(|e| e.into_inner()) {
            b.inc(1);
        }
    }

    fn note(&self, msg: &str) {
        self.suspend(|| eprintln!("{msg}"));
    }

    fn status(&self, pos: u64, msg: &str) {
        if let Some(b) = &*self.0.lock().unwrap_or_else(|e| e.into_inner()) {
            b.set_position(pos);
            b.set_message(msg.to_string());
        }
    }
}

impl Drop for Bars {
    fn drop(&mut self) {
        if let Some(b) = self.0.get_mut().unwrap_or_else(|e| e.into_inner()).take() {
            b.finish_and_clear();
        }
    }
}
