//! The parameters a user gives to the libraries, named by errors.
//!
//! The same library call is made from the command line (flags such as
//! `--cs0`) and from Python (keyword arguments such as `cs0=`), so an
//! error cannot say how to give a parameter: its message says in the
//! domain's words what is missing or wrong, and it carries the [`Param`]
//! concerned, which each front end turns into its own names for it
//! ([`Error::named_param`](crate::Error::named_param) finds it).
//!
//! The enum lists the parameters of reading and of the diagnostics, and
//! also those of the report and of the run layer (`discdiag-report`),
//! which build on them: one list, so that a front end names every
//! parameter in one place.

/// A parameter of a library call that an error can name: missing (neither
/// given nor in the snapshot's header), out of range, or in conflict with
/// the data. Each front end maps it to how its users give it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Param {
    /// The format of an input file, instead of detecting it.
    Format,
    /// The names of the columns of an ASCII file, instead of its header.
    AsciiColumns,
    /// The centre of the cylindrical coordinates.
    Centre,
    /// The locally isothermal equation of state of Eq. 12: the sound
    /// speed `c_s0` at `R = 1` and its exponent `q`, given together.
    Eos,
    /// The sound speed `c_s0` at `R = 1` alone (a run from a snapshot).
    Cs0,
    /// The exponent `q` of `T ∝ R^-q` alone (a run from a snapshot).
    Q,
    /// Whether the radius in `c_s(R)` is cylindrical or spherical.
    EosRadius,
    /// The scheme of the artificial viscosity (MG83 or Mu96).
    Av,
    /// The linear coefficient alpha of the artificial viscosity.
    Alpha,
    /// The quadratic coefficient beta of the artificial viscosity.
    Beta,
    /// The whole artificial viscosity: scheme, alpha and beta.
    Viscosity,
    /// The radial width `dR` of the annulus of a vertical profile, of an
    /// alpha_2D fit or of D_T.
    AnnulusWidth,
    /// The number of radial bins (annuli).
    Bins,
    /// The R-z cells of a map: their numbers in R and z and the fewest
    /// particles a cell must hold.
    Cells,
    /// The half-height of the midplane slab, in units of H.
    ZmidInH,
    /// The bound on the relative error of a meaningful alpha_2D fit.
    MaxRelErr,
    /// The bound on the chi^2 p-value of a meaningful alpha_2D fit.
    MinChi2P,
    /// The wavenumber `k_1` where the fit of a spectral slope starts (the
    /// spectrum diagnostic's).
    FitSlope,
    /// The radii of the report's alpha_2D fits.
    FitRadii,
    /// The z bins of the report's alpha_2D fits.
    FitNz,
    /// The radius of the report's ring.
    RingR,
    /// The height of the report's ring.
    RingZ,
    /// The points on the report's ring.
    RingPoints,
    /// The report's `k_1` of the spectral slope fit.
    K1,
    /// The radial bins of the report's fluctuation grid.
    GridNr,
    /// The z/H bins of the report's fluctuation grid.
    GridNz,
    /// The radius of the report's D_T annulus.
    DtR,
    /// The time where the report's time averages start.
    Tmin,
    /// Whether the report measures every snapshot, not only the last.
    Each,
    /// Whether the report accepts snapshots of different runs.
    MixedRuns,
    /// Whether the report's figures are in physical units.
    Physical,
    /// The scene of a run (disc, sod, ring).
    Scene,
    /// The number of particles of a run.
    N,
    /// The seed of a run's initial sampling.
    Seed,
    /// The end time of a run.
    Tmax,
    /// The time between a run's snapshots.
    DtOut,
    /// The worker threads of a run.
    Threads,
    /// The orbits of relaxation before a run's `t = 0`.
    Relax,
    /// The star mass of a run from a snapshot.
    StarMass,
    /// The accretion radius of a run from a snapshot.
    AccretionRadius,
    /// Whether a run replaces an earlier one in its output directory.
    Replace,
    /// One global time step instead of block steps.
    GlobalDt,
    /// The name of a report's run.
    Name,
}
