//! Everything about a snapshot that is not a per-particle column.

use std::collections::BTreeMap;

use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::param::Param;

/// Physical units of the code units, in cgs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Units {
    /// Length unit in cm (1.496e15 for R0 = 100 au).
    pub udist: f64,
    /// Mass unit in g.
    pub umass: f64,
    /// Time unit in s.
    pub utime: f64,
}

impl Units {
    /// Seconds in a Julian year, used to label times in years.
    pub const YEAR_S: f64 = 3.15576e7;

    /// Time unit in years.
    pub fn utime_years(&self) -> f64 {
        self.utime / Self::YEAR_S
    }
}

/// The equation of state of a snapshot is the simulator's (Eq. 12), so that
/// c_s(R) has one definition; readers of files that record no floor build
/// it with [`LocallyIsothermal::unfloored`].
pub use discdiag_sim::eos::{LocallyIsothermal, RadiusGeometry};
/// The equation of state a file header records (c_s0 at R0 = 1, q and the
/// radius, no floor), or a one-line error naming the wrong value.
pub fn header_eos(cs0: f64, q: f64, radius: RadiusGeometry) -> Result<LocallyIsothermal> {
    LocallyIsothermal::unfloored(cs0, q, radius).map_err(|e| Error::Invalid(format!("header: {e}")))
}

/// The totals removed at the inner boundary are the simulator's record.
pub use discdiag_sim::state::Accreted;

/// Artificial viscosity of the run that wrote the snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Viscosity {
    /// `mg83`, `mu96`, or the writing code's own scheme (e.g. `phantom`).
    pub kind: String,
    /// The linear coefficient alpha.
    pub alpha: f64,
    /// The quadratic coefficient beta, when the file records it.
    pub beta: Option<f64>,
}

impl Viscosity {
    /// The scheme, when it is one the simulator implements.
    pub fn scheme(&self) -> Option<AvKind> {
        self.kind.parse().ok()
    }
}

impl From<ArtificialViscosity> for Viscosity {
    fn from(av: ArtificialViscosity) -> Self {
        Viscosity {
            kind: av.kind().to_string(),
            alpha: av.alpha(),
            beta: Some(av.beta()),
        }
    }
}

/// The simulator's viscosity of a header's AV record (`mg83` with `alpha`
/// and `beta`, or `mu96` with `alpha`), or why it cannot be used.
impl TryFrom<&Viscosity> for ArtificialViscosity {
    type Error = Error;
    fn try_from(av: &Viscosity) -> Result<Self> {
        let kind = av.scheme().ok_or_else(|| {
            Error::param(
                Param::Viscosity,
                format!(
                    "the header's artificial viscosity `{}` is not one the simulator implements: \
                     give its scheme (mg83 or mu96), alpha and beta",
                    av.kind
                ),
            )
        })?;
        let beta = match (kind, av.beta) {
            (_, Some(b)) => b,
            (AvKind::Mu96, None) => 0.0,
            (AvKind::Mg83, None) => {
                return Err(Error::param(
                    Param::Viscosity,
                    "the header's MG83 viscosity has no beta: give the scheme (mg83 or mu96), alpha and beta",
                ));
            }
        };
        ArtificialViscosity::new(kind, av.alpha, beta)
            .map_err(|e| Error::Diagnostic(format!("artificial viscosity: {e}")))
    }
}

/// A sink (point-mass) particle, e.g. the star of a Phantom disc.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sink {
    /// Position.
    pub pos: [f64; 3],
    /// Velocity (zero when the file holds none, e.g. small dumps).
    pub vel: [f64; 3],
    /// Mass.
    pub m: f64,
    /// Accretion radius.
    pub h_acc: f64,
    /// Gravitational softening length.
    pub h_soft: f64,
}

/// The file formats discdiag reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SourceFormat {
    /// discdiag's own HDF5 layout (docs/format.md).
    Native,
    /// Phantom native (Fortran unformatted, tagged) dump.
    Phantom,
    /// Phantom dump converted to HDF5 by `phantom2hdf5`.
    PhantomHdf5,
    /// GADGET-2/3/4 HDF5 snapshot.
    Gadget,
    /// SWIFT HDF5 snapshot.
    Swift,
    /// SPLASH-style whitespace-separated columns.
    Ascii,
    /// Apache Parquet.
    Parquet,
    /// Arrow IPC file.
    Arrow,
    /// Made in memory (simulator, tests).
    Memory,
}

impl SourceFormat {
    /// All formats that can be named on the command line.
    pub const ALL: [SourceFormat; 8] = [
        SourceFormat::Native,
        SourceFormat::Phantom,
        SourceFormat::PhantomHdf5,
        SourceFormat::Gadget,
        SourceFormat::Swift,
        SourceFormat::Ascii,
        SourceFormat::Parquet,
        SourceFormat::Arrow,
    ];

    /// The name used by `--format` and in `info --json`.
    pub fn name(self) -> &'static str {
        match self {
            SourceFormat::Native => "native",
            SourceFormat::Phantom => "phantom",
            SourceFormat::PhantomHdf5 => "phantom-hdf5",
            SourceFormat::Gadget => "gadget",
            SourceFormat::Swift => "swift",
            SourceFormat::Ascii => "ascii",
            SourceFormat::Parquet => "parquet",
            SourceFormat::Arrow => "arrow",
            SourceFormat::Memory => "memory",
        }
    }

    /// Whether files of the format are HDF5 files (read with libhdf5).
    pub fn is_hdf5(self) -> bool {
        matches!(
            self,
            SourceFormat::Native
                | SourceFormat::PhantomHdf5
                | SourceFormat::Gadget
                | SourceFormat::Swift
        )
    }

    /// Parses a `--format` name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .chain([SourceFormat::Memory])
            .find(|f| f.name() == s)
    }
}

/// Everything about a snapshot that is not a per-particle column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Simulation time, code units.
    pub time: f64,
    /// Physical units of the code units, when the file records them.
    pub units: Option<Units>,
    /// Gravitational constant in code units (1 in the paper's units).
    pub g: f64,
    /// Mass of the central star, code units, when known.
    pub m_star: Option<f64>,
    /// Locally isothermal equation of state, when known.
    pub eos: Option<LocallyIsothermal>,
    /// Artificial viscosity, when known.
    pub av: Option<Viscosity>,
    /// h = hfact (m/rho)^(1/3) factor (the paper's eta = 1.14), when known.
    pub hfact: Option<f64>,
    /// Totals removed at the inner boundary.
    pub accreted: Accreted,
    /// Sink particles (not part of the gas table).
    pub sinks: Vec<Sink>,
    /// Format the snapshot was read from.
    pub source_format: SourceFormat,
    /// Where the data came from: the writing code's identifier and any
    /// conversion applied while reading (e.g. of the smoothing length).
    pub provenance: String,
    /// Other parameters of the writing code, by name, as text (numbers in
    /// Rust's shortest round-trip form): the simulator's run parameters,
    /// needed to restart from the snapshot. Absent in older files.
    #[serde(default)]
    pub parameters: BTreeMap<String, String>,
}

impl Meta {
    /// The [`Meta::parameters`] key of the id of the run a snapshot belongs
    /// to: made when `discdiag simulate` starts a run, written in each of
    /// its snapshots and kept across restarts, so that snapshots of
    /// different runs are told apart.
    pub const RUN_ID: &'static str = "run_id";
    /// The [`Meta::parameters`] key of the seed of the run's initial
    /// conditions.
    pub const SEED: &'static str = "seed";

    /// Checks the header's numbers, once for every reader: finite time and
    /// sink vectors, a non-negative accreted mass (the accreted momenta may
    /// be unknown: Phantom keeps no valid position of some accreted
    /// particles); positive G, star and sink masses, units and `hfact`
    /// (the equation of state checks itself when built); non-negative
    /// viscosity coefficients and
    /// radii. A wrong value is named, never carried into a diagnostic.
    pub fn check(&self) -> Result<()> {
        let bad = |what: &str, v: f64| Error::Invalid(format!("header: {what} is {v}"));
        let finite = |what: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(what, v))
            }
        };
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(&format!("{what} (must be positive)"), v))
            }
        };
        let non_negative = |what: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(&format!("{what} (must be zero or positive)"), v))
            }
        };
        finite("the time", self.time)?;
        positive("G", self.g)?;
        if let Some(m) = self.m_star {
            positive("the star's mass", m)?;
        }
        if let Some(u) = self.units {
            positive("udist", u.udist)?;
            positive("umass", u.umass)?;
            positive("utime", u.utime)?;
        }
        if let Some(av) = &self.av {
            non_negative("the viscosity alpha", av.alpha)?;
            if let Some(b) = av.beta {
                non_negative("the viscosity beta", b)?;
            }
        }
        if let Some(h) = self.hfact {
            positive("hfact", h)?;
        }
        non_negative("the accreted mass", self.accreted.mass)?;
        for (i, k) in self.sinks.iter().enumerate() {
            positive(&format!("the mass of sink {i}"), k.m)?;
            non_negative(&format!("the accretion radius of sink {i}"), k.h_acc)?;
            non_negative(&format!("the softening length of sink {i}"), k.h_soft)?;
            for v in k.pos.iter().chain(&k.vel) {
                finite(&format!("a position or velocity component of sink {i}"), *v)?;
            }
        }
        Ok(())
    }
}

impl Default for Meta {
    fn default() -> Self {
        Meta {
            time: 0.0,
            units: None,
            g: 1.0,
            m_star: None,
            eos: None,
            av: None,
            hfact: None,
            accreted: Accreted::default(),
            sinks: Vec::new(),
            source_format: SourceFormat::Memory,
            provenance: String::new(),
            parameters: BTreeMap::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Columns, Snapshot};

    fn snapshot(meta: Meta, m: f64) -> crate::Result<Snapshot> {
        Snapshot::from_columns(
            Columns {
                x: vec![1.0, 2.0],
                y: vec![0.0; 2],
                z: vec![0.0; 2],
                m: vec![1e-3, m],
                h: vec![0.1; 2],
                ..Columns::default()
            },
            meta,
        )
    }

    #[test]
    fn header_viscosities_map_to_the_simulator_or_say_why_not() {
        let av = |kind: &str, beta| Viscosity {
            kind: kind.into(),
            alpha: 1.0,
            beta,
        };
        assert_eq!(
            ArtificialViscosity::try_from(&av("mg83", Some(2.0))).unwrap(),
            ArtificialViscosity::Mg83 {
                alpha: 1.0,
                beta: 2.0
            }
        );
        assert_eq!(
            ArtificialViscosity::try_from(&av("mu96", None)).unwrap(),
            ArtificialViscosity::Mu96 { alpha: 1.0 }
        );
        let e = ArtificialViscosity::try_from(&av("phantom", None))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`phantom` is not one the simulator implements"));
        assert!(
            ArtificialViscosity::try_from(&av("mg83", None))
                .unwrap_err()
                .to_string()
                .contains("no beta")
        );
    }

    #[test]
    fn wrong_header_numbers_and_masses_are_refused_by_every_reader() {
        let sink = Sink {
            pos: [0.0; 3],
            vel: [0.0; 3],
            m: 1.0,
            h_acc: 0.1,
            h_soft: 0.0,
        };
        assert!(snapshot(Meta::default(), 1e-3).is_ok());
        let cases: [(Meta, &str); 5] = [
            (
                Meta {
                    sinks: vec![Sink { m: -1.0, ..sink }],
                    ..Meta::default()
                },
                "header: the mass of sink 0 (must be positive) is -1",
            ),
            (
                Meta {
                    sinks: vec![
                        sink,
                        Sink {
                            m: f64::NAN,
                            ..sink
                        },
                    ],
                    ..Meta::default()
                },
                "header: the mass of sink 1 (must be positive) is NaN",
            ),
            (
                Meta {
                    hfact: Some(0.0),
                    ..Meta::default()
                },
                "header: hfact (must be positive) is 0",
            ),
            (
                Meta {
                    time: f64::INFINITY,
                    ..Meta::default()
                },
                "header: the time is inf",
            ),
            (
                Meta {
                    m_star: Some(-1.0),
                    ..Meta::default()
                },
                "header: the star's mass (must be positive) is -1",
            ),
        ];
        for (meta, msg) in cases {
            let e = snapshot(meta, 1e-3).unwrap_err().to_string();
            assert_eq!(e, msg);
        }
        let e = snapshot(Meta::default(), -1e-3).unwrap_err().to_string();
        assert_eq!(e, "column `m`: particle 1 has the non-positive mass -0.001");
    }
}
