//! The rule every command that writes files follows: an output is never one
//! of the command's inputs, however it is named.

use std::path::Path;

use anyhow::{Result, bail};
use discdiag_report::staging::same_file;

/// Refuses, before anything is written, an output that is one of the
/// inputs (writing it would destroy the data being read).
pub fn refuse_inputs<'a>(
    inputs: impl IntoIterator<Item = &'a Path> + Clone,
    outputs: impl IntoIterator<Item = &'a Path>,
) -> Result<()> {
    for out in outputs {
        if let Some(input) = inputs.clone().into_iter().find(|i| same_file(i, out)) {
            bail!(
                "{}: the output is the input {}; choose another output",
                out.display(),
                input.display()
            );
        }
    }
    Ok(())
}
