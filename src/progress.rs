//! Progress bars that show on a terminal and stay silent otherwise.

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
