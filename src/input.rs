//! Flags shared by every command that reads snapshots.

use std::path::Path;

use anyhow::{Result, anyhow};
use discdiag_analysis::Snapshot;
use discdiag_analysis::io::{self, ReadOptions};
use discdiag_analysis::meta::SourceFormat;

/// How to read input files.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct InputArgs {
    /// Input format instead of detecting it from the first bytes:
    /// native, phantom, phantom-hdf5, gadget, swift, ascii, parquet, arrow.
    #[arg(long, value_parser = parse_format)]
    pub format: Option<SourceFormat>,
    /// For ASCII files: the canonical name of each file column, in order
    /// (e.g. x,y,z,m,h,rho; `-` skips a column), replacing the file's header.
    #[arg(long, value_delimiter = ',')]
    pub ascii_columns: Option<Vec<String>>,
}

fn parse_format(s: &str) -> Result<SourceFormat, String> {
    SourceFormat::parse(s).ok_or_else(|| {
        let names: Vec<&str> = SourceFormat::ALL.iter().map(|f| f.name()).collect();
        format!("unknown format `{s}` (known: {})", names.join(", "))
    })
}

impl InputArgs {
    /// The format of `path`: `--format` if given, else detected.
    pub fn format_of(&self, path: &Path) -> Result<SourceFormat> {
        match self.format {
            Some(f) => Ok(f),
            None => io::detect::detect(path).map_err(|e| anyhow!(e)),
        }
    }

    /// Reads one snapshot, loading only `columns` besides the required ones
    /// (`None`: all the file holds).
    pub fn read(&self, path: &Path, columns: Option<Vec<String>>) -> Result<Snapshot> {
        let opts = ReadOptions {
            format: self.format,
            columns,
            ascii_columns: self.ascii_columns.clone(),
        };
        io::read(path, &opts).map_err(|e| anyhow!(e))
    }
}
