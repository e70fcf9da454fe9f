//! `discdiag convert`: rewrite a snapshot in another format.

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use discdiag_analysis::io::{self, WriteOptions};

use crate::input::InputArgs;

/// Arguments of `discdiag convert`.
#[derive(clap::Args)]
pub struct Args {
    /// Input snapshot.
    input_file: PathBuf,
    /// Output file; the extension picks the format (.h5, .parquet, .arrow).
    #[arg(short, long)]
    output: PathBuf,
    /// Keep only these columns (x, y, z, m, h are always kept).
    #[arg(long, value_delimiter = ',')]
    columns: Option<Vec<String>>,
    /// Deflate level 1-9 for HDF5 output (default: uncompressed; Parquet
    /// and Arrow output take none).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=9))]
    compress: Option<u8>,
    #[command(flatten)]
    input: InputArgs,
}

/// Runs `discdiag convert`.
pub fn run(a: Args) -> Result<()> {
    let format = io::OutputFormat::from_path(&a.output)?;
    if let (Some(level), false) = (a.compress, format == io::OutputFormat::Native) {
        bail!(
            "--compress {level}: deflate applies to HDF5 output (.h5), not to {}",
            a.output.display()
        );
    }
    discdiag_analysis::io::refuse_missing_dirs([a.output.as_path()])?;
    discdiag_analysis::io::refuse_inputs([a.input_file.as_path()], [a.output.as_path()])?;
    let snap = a.input.read(&a.input_file, a.columns.clone())?;
    let names = snap.column_names();
    if let Some(missing) = a
        .columns
        .iter()
        .flatten()
        .find(|c| !names.iter().any(|n| n == *c))
    {
        bail!(
            "--columns: {} has no column `{missing}` (`discdiag info` lists its columns)",
            a.input_file.display()
        );
    }
    let opts = WriteOptions {
        compression: a.compress,
    };
    io::write(&a.output, &snap, &opts).map_err(|e| anyhow!(e))?;
    eprintln!(
        "wrote {} particles ({}) to {}",
        snap.len(),
        snap.column_names().join(" "),
        a.output.display()
    );
    Ok(())
}
