//! Flags shared by the global-flow commands: centre, radial bins, EOS
//! override, table and figure outputs; and the artificial-viscosity flags
//! of `simulate`, `report`, `pdf` and `alpha-cont`.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use discdiag_analysis::Snapshot;
use discdiag_analysis::global::table::TableFormat;
use discdiag_analysis::global::{Diagnostic, write};
use discdiag_analysis::grid::{Centre, RSpec};
use discdiag_analysis::meta::{LocallyIsothermal, RadiusGeometry, Units};
use discdiag_analysis::plot::figures::Scales;
use discdiag_analysis::plot::{self, Figure};
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind, ViscosityError};

use crate::input::InputArgs;
use crate::ranks::Ranks;

/// Input, centre, EOS override and outputs.
#[derive(clap::Args, Clone, Debug)]
pub struct Common {
    /// Snapshot file.
    pub snapshot: PathBuf,
    #[command(flatten)]
    pub frame: Frame,
    /// Write the table: .csv, .json or .parquet.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write the figure: .png or .svg.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Figure axes in physical units (au, yr, km/s, g/cm², g/cm³) from the
    /// snapshot header instead of code units; tables stay in code units.
    #[arg(long)]
    pub physical: bool,
    #[command(flatten)]
    pub input: InputArgs,
}

/// The centre of the cylindrical coordinates and the EOS override, shared
/// by every command that measures a disc.
#[derive(clap::Args, Clone, Debug)]
pub struct Frame {
    /// Centre of the cylindrical coordinates: X,Y,Z, `com` or `sink`
    /// (default: the sink when the file has one, else the origin).
    #[arg(long, value_parser = parse_centre, default_value = "auto")]
    pub centre: Centre,
    /// Sound speed at R0 = 1, replacing the header's EOS (with --q).
    #[arg(long, requires = "q")]
    pub cs0: Option<f64>,
    /// Temperature slope q of T ∝ R^-q, replacing the header's (with --cs0).
    #[arg(long, requires = "cs0")]
    pub q: Option<f64>,
}

/// The artificial-viscosity flags, one set for every command that takes
/// them (`simulate`, `report`, `pdf`, `alpha-cont`). What is not given comes
/// from the run (the scene's viscosity for `simulate`, the header's for
/// `alpha-cont`): its alpha always, its beta when the scheme is the run's;
/// else the scheme's defaults, the paper's (Sect. 2.1.1): mg83 alpha = 1,
/// beta = 2 (its "standard" values); mu96 alpha = 1, beta = 0 (Eq. 6 has no
/// beta term). `report` and `pdf` replace the headers' viscosity with the
/// one given, defaults being the scheme's.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct AvArgs {
    /// Artificial viscosity: mg83 (Eqs. 4-5) or mu96 (Eq. 6) [default: the
    /// run's; report and pdf: the headers'].
    #[arg(long)]
    pub av: Option<String>,
    /// Linear AV coefficient alpha [default: the run's, else 1; alpha-cont,
    /// whose alpha_cont is proportional to it, takes it from the header or
    /// here only].
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Quadratic AV coefficient beta [default: the run's for its own scheme,
    /// else 2 for mg83 and 0 for mu96].
    #[arg(long)]
    pub beta: Option<f64>,
}

impl AvArgs {
    /// The scheme given with `--av`, or one error naming `--av`.
    pub fn kind(&self) -> Result<Option<AvKind>> {
        self.av
            .as_deref()
            .map(str::parse::<AvKind>)
            .transpose()
            .map_err(|e| anyhow!("--av: {e}"))
    }

    /// The viscosity that replaces the headers' (`report`, `pdf`): none
    /// without `--av`; else the scheme, with the values not given at its
    /// defaults.
    pub fn replacing_headers(&self) -> Result<Option<ArtificialViscosity>> {
        ArtificialViscosity::replacing_headers(self.kind()?, self.alpha, self.beta).map_err(|e| match e {
            ViscosityError::WithoutScheme => anyhow!(
                "--alpha and --beta replace the headers' viscosity with --av: give --av mg83|mu96"
            ),
            e => anyhow!("--av: {e}"),
        })
    }
}

fn parse_centre(s: &str) -> Result<Centre, String> {
    s.parse()
        .map_err(|e: discdiag_analysis::Error| e.to_string())
}

impl Frame {
    /// The EOS given on the command line, if any, or one error naming
    /// `--cs0` and `--q`.
    pub fn eos(&self) -> Result<Option<LocallyIsothermal>> {
        self.cs0
            .zip(self.q)
            .map(|(cs0, q)| LocallyIsothermal::unfloored(cs0, q, RadiusGeometry::Cylindrical))
            .transpose()
            .map_err(|e| anyhow!("--cs0, --q: {e}"))
    }
}

impl Common {
    /// Checks the outputs before anything is read or written: `-o` and
    /// `--plot` must name a table and a figure format by their extensions
    /// and lie in existing directories, and neither may be the snapshot or
    /// one of `more` (through a link too).
    pub fn check_outputs(&self, more: &[PathBuf]) -> Result<()> {
        if let Some(o) = &self.output {
            TableFormat::of(o)?;
        }
        if let Some(p) = &self.plot {
            plot::FigureFormat::of(p)?;
        }
        discdiag_analysis::io::refuse_missing_dirs(
            self.output.iter().chain(&self.plot).map(PathBuf::as_path),
        )?;
        discdiag_analysis::io::refuse_inputs(
            std::iter::once(self.snapshot.as_path()).chain(more.iter().map(PathBuf::as_path)),
            self.output.iter().chain(&self.plot).map(PathBuf::as_path),
        )?;
        Ok(())
    }

    /// Checks the outputs ([`Common::check_outputs`]) and lists the
    /// snapshots of a series: this one, then `more`.
    pub fn series<'a>(&'a self, more: &'a [PathBuf]) -> Result<Vec<&'a PathBuf>> {
        self.check_outputs(more)?;
        Ok(std::iter::once(&self.snapshot).chain(more).collect())
    }

    /// Checks the outputs ([`Common::check_outputs`] with no other
    /// snapshot), then reads this process's particles of the snapshot
    /// ([`Ranks::read`]) with only `columns` besides x, y, z, m, h.
    pub fn open(&self, ranks: &Ranks, columns: &[&str]) -> Result<Snapshot> {
        self.check_outputs(&[])?;
        ranks.read(&self.input, &self.snapshot, columns)
    }

    /// The EOS given on the command line, if any.
    pub fn eos(&self) -> Result<Option<LocallyIsothermal>> {
        self.frame.eos()
    }

    /// Labels a diagnostic error with the snapshot's name.
    pub fn fail(&self, e: discdiag_analysis::Error) -> anyhow::Error {
        crate::flags::in_file(&self.snapshot, e)
    }

    /// The units of figure axes for a snapshot with `units` (`--physical`
    /// needs them).
    pub fn scales(&self, units: Option<&Units>) -> Result<Scales> {
        match (self.physical, units) {
            (true, Some(u)) => Ok(Scales::physical(u)),
            (true, None) => Err(anyhow!(
                "{}: --physical: the snapshot records no units",
                self.snapshot.display()
            )),
            (false, u) => Ok(Scales::code(u)),
        }
    }

    /// Writes the table (when `-o` was given) and the figure (when `--plot`
    /// was given) with axes in the units of [`Common::scales`].
    pub fn emit(
        &self,
        units: Option<&Units>,
        d: &impl Diagnostic,
        fig: impl FnOnce(&Scales) -> Figure,
    ) -> Result<()> {
        // The figure's units first: a --physical that the snapshot cannot
        // honour fails before the table is written.
        let scales = self
            .plot
            .as_ref()
            .map(|p| self.scales(units).map(|s| (p, s)))
            .transpose()?;
        let fig = scales.map(|(p, scales)| (p, fig(&scales)));
        let paths: Vec<&Path> = self
            .output
            .iter()
            .chain(&self.plot)
            .map(PathBuf::as_path)
            .collect();
        // Both or neither: a figure that cannot be written leaves the
        // table as it was.
        discdiag_analysis::io::write_together(&paths, || {
            if let Some(out) = &self.output {
                write(out, d)?;
            }
            if let Some((p, fig)) = &fig {
                plot::save(p, fig)?;
            }
            Ok(())
        })
        .map_err(|e| anyhow!(e))?;
        for p in paths {
            eprintln!("wrote {}", p.display());
        }
        Ok(())
    }
}

/// Radial bins.
#[derive(clap::Args, Clone, Debug)]
pub struct RArgs {
    /// Inner edge of the radial range (default: the bulk of the disc, the
    /// 0.2 % innermost particles left out).
    #[arg(long)]
    pub rmin: Option<f64>,
    /// Outer edge of the radial range (default: the bulk of the disc, the
    /// 0.2 % outermost particles left out).
    #[arg(long)]
    pub rmax: Option<f64>,
    /// Number of radial bins [default: 40, at most one per 40 particles
    /// when both edges are defaulted; a count given is kept].
    #[arg(long)]
    pub bins: Option<usize>,
    /// Logarithmic radial bins (geometric bin centres).
    #[arg(long)]
    pub log: bool,
}

impl RArgs {
    /// The default number of radial bins.
    pub const BINS: usize = 40;

    /// The binning request.
    pub fn spec(&self) -> RSpec {
        RSpec {
            rmin: self.rmin,
            rmax: self.rmax,
            bins: self.bins.unwrap_or(Self::BINS),
            log: self.log,
            exact: self.bins.is_some(),
        }
    }
}
