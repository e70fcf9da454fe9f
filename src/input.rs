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
    /// Reads one snapshot, loading only `columns` besides the required ones
    /// (`None`: all the file holds).
    pub fn read(&self, path: &Path, columns: Option<Vec<String>>) -> Result<Snapshot> {
        self.read_as(path, columns).map(|(_, s)| s)
    }

    /// [`InputArgs::read`], also returning the format the file was read as
    /// (from the one opening of the file, so that a FIFO works too).
    pub fn read_as(
        &self,
        path: &Path,
        columns: Option<Vec<String>>,
    ) -> Result<(SourceFormat, Snapshot)> {
        io::read_as(path, &self.options(columns)).map_err(|e| anyhow!(e))
    }

    /// The options of a read loading `columns` besides the required ones
    /// (`None`: all the file holds).
    pub fn options(&self, columns: Option<Vec<String>>) -> ReadOptions {
        ReadOptions {
            format: self.format,
            columns,
            ascii_columns: self.ascii_columns.clone(),
        }
    }

    /// Whether a flag of these was given.
    pub fn given(&self) -> bool {
        self.format.is_some() || self.ascii_columns.is_some()
    }
}
