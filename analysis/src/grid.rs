//! Shared binning machinery of the global diagnostics: radial and R-z bins,
//! azimuthal (and vertical) averages with counts and standard errors, all as
//! lazy polars queries that select only the columns a diagnostic needs and
//! push the R and z cuts down before anything is collected.
//!
//! Cylindrical coordinates are taken about a [`Centre`]: a given point, the
//! centre of mass, or the sink (star). The default is the first sink's
//! position when the snapshot has one, else the origin. Velocities are taken
//! relative to the centre's velocity (the sink's, or the centre of mass's).
//!
//! Every diagnostic in [`crate::global`] is a thin use of [`frame`],
//! [`Axis`] and [`bin`]: they never loop over particles themselves.

use std::str::FromStr;

use polars::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, shown, shown_to};
use crate::frame::{to_lazy, with_cylindrical};
use crate::meta::SourceFormat;
use crate::param::Param;
use crate::snapshot::Snapshot;

/// Where cylindrical coordinates are centred.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Centre {
    /// The first sink when the snapshot has one, else the origin.
    #[default]
    Auto,
    /// A fixed point (velocities are not shifted).
    Point([f64; 3]),
    /// The gas centre of mass (velocities relative to the centre-of-mass
    /// velocity).
    Com,
    /// The first sink particle (an error when there is none).
    Sink,
}

impl FromStr for Centre {
    type Err = Error;

    /// Parses `X,Y,Z`, `com`, `sink` or `auto`.
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Centre::Auto),
            "com" => Ok(Centre::Com),
            "sink" => Ok(Centre::Sink),
            _ => {
                let v: Vec<f64> = s
                    .split(',')
                    .map(|p| p.trim().parse::<f64>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| bad_centre(s))?;
                match v[..] {
                    [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Centre::Point([x, y, z])),
                    _ => Err(bad_centre(s)),
                }
            }
        }
    }
}

fn bad_centre(s: &str) -> Error {
    Error::Diagnostic(format!(
        "bad centre `{s}`: expected X,Y,Z (three numbers), `com` or `sink`"
    ))
}

/// A resolved centre: position and the velocity that is subtracted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Origin {
    /// Position of the centre.
    pub pos: [f64; 3],
    /// Velocity of the centre.
    pub vel: [f64; 3],
}

impl Centre {
    /// The position and velocity of the centre for `snap`.
    pub fn resolve(&self, snap: &Snapshot) -> Result<Origin> {
        match self {
            Centre::Point(p) => Ok(Origin {
                pos: *p,
                vel: [0.0; 3],
            }),
            Centre::Auto => auto_origin(snap, |sums| sums),
            Centre::Sink => snap
                .meta
                .sinks
                .first()
                .map(|s| Origin {
                    pos: s.pos,
                    vel: s.vel,
                })
                .ok_or_else(|| {
                    Error::param(
                        Param::Centre,
                        "the centre asked for is the sink, and the snapshot has no sink particle",
                    )
                }),
            Centre::Com => com_origin(&com_sums(snap)?),
        }
    }
}

/// The centre `auto` resolves to: the first sink, else the origin. A
/// GADGET or SWIFT box often holds its disc about the box's centre, and so
/// may a foreign table (Parquet, Arrow: pandas, polars, a table made in
/// Python, without a discdiag header), so for those the gas must lie about
/// the origin (its centre of mass within a tenth of its rms spread), else a
/// disc would be measured about a point beside it; `reduce` sums the
/// [`spread_sums`] of a snapshot split between processes.
fn auto_origin(
    snap: &Snapshot,
    reduce: impl FnOnce(Result<Vec<f64>>) -> Result<Vec<f64>>,
) -> Result<Origin> {
    if let Some(s) = snap.meta.sinks.first() {
        return Ok(Origin {
            pos: s.pos,
            vel: s.vel,
        });
    }
    let boxed = matches!(
        snap.meta.source_format,
        SourceFormat::Gadget | SourceFormat::Swift | SourceFormat::Parquet | SourceFormat::Arrow
    );
    if boxed && let Some(Off { com, off, spread }) = off_origin(&reduce(spread_sums(snap))?) {
        return Err(Error::param(
            Param::Centre,
            format!(
                "the gas's centre of mass is at ({:.4}, {:.4}, {:.4}), {off:.4} from the origin against its rms spread {spread:.4}: a simulation box (GADGET, SWIFT, a table made from one) often holds its disc about the box's centre; give the centre, com or the star's position",
                com[0], com[1], com[2],
            ),
        ));
    }
    Ok(Origin::default())
}

/// Gas whose centre of mass lies away from the origin ([`gas_off_origin`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Off {
    /// The centre of mass.
    pub com: [f64; 3],
    /// Its distance from the origin.
    pub off: f64,
    /// The gas's rms distance from its centre of mass.
    pub spread: f64,
}

/// The gas of `snap` when its centre of mass lies farther from the origin
/// than a tenth of its rms spread (a disc in a box about the box's
/// centre), else `None`.
pub fn gas_off_origin(snap: &Snapshot) -> Result<Option<Off>> {
    Ok(off_origin(&spread_sums(snap)?))
}

/// [`gas_off_origin`] from the [`spread_sums`] of a snapshot.
fn off_origin(s: &[f64]) -> Option<Off> {
    let m = s[0];
    let com = [s[1] / m, s[2] / m, s[3] / m];
    let off2: f64 = com.iter().map(|c| c * c).sum();
    let spread = (s[4] / m - off2).max(0.0).sqrt();
    let off = off2.sqrt();
    (m > 0.0 && off > 0.1 * spread).then_some(Off { com, off, spread })
}

/// The sums over the particles of `snap` that place the gas and its spread:
/// sum m, the sums of m x, m y, m z, and the sum of m |r|^2.
fn spread_sums(snap: &Snapshot) -> Result<Vec<f64>> {
    let r2 = col("x") * col("x") + col("y") * col("y") + col("z") * col("z");
    let exprs = vec![
        col("m").sum().alias("m"),
        (col("x") * col("m")).sum().alias("x"),
        (col("y") * col("m")).sum().alias("y"),
        (col("z") * col("m")).sum().alias("z"),
        (r2 * col("m")).sum().alias("r2"),
    ];
    let df = to_lazy(&snap.project(&[])?)?.select(exprs).collect()?;
    ["m", "x", "y", "z", "r2"]
        .iter()
        .map(|c| Ok(df.column(c)?.f64()?.get(0).unwrap_or(0.0)))
        .collect()
}

/// The sums over the particles of `snap` that make the centre of mass of
/// the gas: sum m, then the sums of m x, m y, m z and of m vx, m vy, m vz
/// (zero without velocities). Over the parts of a snapshot split between
/// processes they add up to the whole snapshot's ([`Particles::origin`]).
pub fn com_sums(snap: &Snapshot) -> Result<Vec<f64>> {
    let has_v = snap.has("vx");
    let names: &[&str] = if has_v {
        &["x", "y", "z", "vx", "vy", "vz"]
    } else {
        &["x", "y", "z"]
    };
    let mut exprs = vec![col("m").sum().alias("_m")];
    exprs.extend(names.iter().map(|c| (col(*c) * col("m")).sum().alias(*c)));
    let df = to_lazy(&snap.project(if has_v { &["vx", "vy", "vz"] } else { &[] })?)?
        .select(exprs)
        .collect()?;
    let mut sums = vec![0.0; 7];
    for (k, c) in std::iter::once("_m")
        .chain(names.iter().copied())
        .enumerate()
    {
        sums[k] = df.column(c)?.f64()?.get(0).unwrap_or(0.0);
    }
    Ok(sums)
}

/// The mass-weighted mean position and velocity of the gas, from its
/// [`com_sums`].
fn com_origin(sums: &[f64]) -> Result<Origin> {
    let m = sums[0];
    if m.is_nan() || m <= 0.0 {
        return Err(Error::param(
            Param::Centre,
            "the centre asked for is the centre of mass, and the snapshot holds no particles",
        ));
    }
    let mut o = Origin::default();
    for k in 0..3 {
        o.pos[k] = sums[1 + k] / m;
        o.vel[k] = sums[4 + k] / m;
    }
    Ok(o)
}

/// Raw snapshot columns needed to compute a derived column.
fn raw_columns(derived: &str) -> &'static [&'static str] {
    match derived {
        "R" | "theta" | "zc" => &["x", "y", "z"],
        "vR" | "vtheta" => &["x", "y", "vx", "vy"],
        "x" => &["x"],
        "y" => &["y"],
        "z" => &["z"],
        "m" => &["m"],
        "h" => &["h"],
        "vx" => &["vx"],
        "vy" => &["vy"],
        "vz" => &["vz"],
        "rho" => &["rho"],
        "ax" => &["ax"],
        "ay" => &["ay"],
        "az" => &["az"],
        _ => &[],
    }
}

/// Names of the columns [`frame`] can provide: the canonical float columns
/// and the cylindrical ones (`R`, `theta`, `zc`, `vR`, `vtheta`).
pub const FRAME_COLUMNS: [&str; 17] = [
    "x", "y", "z", "vx", "vy", "vz", "m", "h", "rho", "ax", "ay", "az", "R", "theta", "zc", "vR",
    "vtheta",
];

/// The particle table as a lazy frame about `origin`, holding `m`, `R`,
/// `zc` and the columns in `needs` (canonical or cylindrical names), and
/// nothing else. A needed column the snapshot lacks is
/// [`Error::MissingColumn`], naming it (e.g. `vx` for `vR`).
pub fn frame(snap: &Snapshot, origin: Origin, needs: &[&str]) -> Result<LazyFrame> {
    let keep = kept(needs);
    let mut raw: Vec<&str> = Vec::new();
    for n in &keep {
        check_column(snap, n)?;
        for c in raw_columns(n) {
            if !raw.contains(c) {
                raw.push(c);
            }
        }
    }
    let optional: Vec<&str> = raw
        .iter()
        .copied()
        .filter(|c| !crate::snapshot::REQUIRED.contains(c))
        .collect();
    let has_v = optional.contains(&"vx") && optional.contains(&"vy");
    let shifts: Vec<Expr> = ["vx", "vy", "vz"]
        .iter()
        .zip(origin.vel)
        // A zero shift would only copy the column.
        .filter(|(c, v)| optional.contains(c) && *v != 0.0)
        .map(|(c, v)| (col(*c) - lit(v)).alias(*c))
        .collect();
    let mut lf = to_lazy(&snap.project(&optional)?)?;
    if !shifts.is_empty() {
        lf = lf.with_columns(shifts);
    }
    let lf = with_cylindrical(lf, origin.pos, has_v);
    Ok(lf.select(keep.iter().map(|c| col(*c)).collect::<Vec<_>>()))
}

/// `m`, `R`, `zc` and then the other columns of `needs`, once each: the
/// columns of a [`frame`].
fn kept<'a>(needs: &[&'a str]) -> Vec<&'a str> {
    let mut keep: Vec<&str> = vec!["m", "R", "zc"];
    for n in needs {
        if !keep.contains(n) {
            keep.push(n);
        }
    }
    keep
}

/// Whether [`frame`] can make the column `n` of `snap`: an error naming an
/// unknown column, or the snapshot's column it lacks (e.g. `vx` for `vR`).
fn check_column(snap: &Snapshot, n: &str) -> Result<()> {
    let r = raw_columns(n);
    if r.is_empty() {
        return Err(Error::Diagnostic(format!(
            "`{n}` is not a particle column (known: {})",
            FRAME_COLUMNS.join(", ")
        )));
    }
    match r.iter().find(|c| !snap.has(c)) {
        Some(c) => Err(Error::MissingColumn((*c).to_string())),
        None => Ok(()),
    }
}

/// The particles of one snapshot about one origin as [`frame`] makes them,
/// for several diagnostics to bin: a lazy plan, of which each query
/// computes the columns it projects, or ([`Frame::held`]) computed once
/// and kept in memory, so that the diagnostics of one snapshot that read
/// the same cylindrical columns (the mean fields and the alpha_2D samples
/// of a report step) do not compute them again. A query of a held frame
/// reads the same values as one of the plan, so it gives the same bits.
#[derive(Clone)]
pub struct Frame {
    origin: Origin,
    lf: LazyFrame,
    columns: Vec<String>,
    /// The columns asked for that the snapshot cannot make, with why.
    absent: Vec<(String, String)>,
}

impl Frame {
    /// The plan of `snap` about `origin` with `m`, `R`, `zc` and the
    /// columns of `needs` (an error as [`frame`]'s for one the snapshot
    /// lacks).
    pub fn new(snap: &Snapshot, origin: Origin, needs: &[&str]) -> Result<Frame> {
        Ok(Frame {
            origin,
            lf: frame(snap, origin, needs)?,
            columns: kept(needs).into_iter().map(String::from).collect(),
            absent: Vec::new(),
        })
    }

    /// The plan of `snap` about `origin` with `m`, `R`, `zc` and those
    /// columns of `wanted` that the snapshot can make; [`Frame::select`]
    /// of another is the error [`frame`] gives for it.
    pub fn available(snap: &Snapshot, origin: Origin, wanted: &[&str]) -> Result<Frame> {
        let (mut have, mut absent) = (Vec::new(), Vec::new());
        for n in wanted {
            match check_column(snap, n) {
                Ok(()) => have.push(*n),
                Err(Error::MissingColumn(c)) => absent.push((n.to_string(), c)),
                Err(e) => return Err(e),
            }
        }
        Ok(Frame {
            absent,
            ..Frame::new(snap, origin, &have)?
        })
    }

    /// The frame computed now and held in memory.
    pub fn held(self) -> Result<Frame> {
        Ok(Frame {
            lf: self.lf.collect()?.lazy(),
            ..self
        })
    }

    /// The centre of its cylindrical coordinates.
    pub fn origin(&self) -> Origin {
        self.origin
    }

    /// `m`, `R`, `zc` and the columns of `needs`, as [`frame`] of the
    /// snapshot gives them.
    pub fn select(&self, needs: &[&str]) -> Result<LazyFrame> {
        let keep = kept(needs);
        for n in &keep {
            if let Some((_, c)) = self.absent.iter().find(|(a, _)| a == n) {
                return Err(Error::MissingColumn(c.clone()));
            }
            if !self.columns.iter().any(|c| c == n) {
                return Err(Error::Diagnostic(format!(
                    "`{n}` is not a column of this frame (it holds {})",
                    self.columns.join(", ")
                )));
            }
        }
        Ok(self
            .lf
            .clone()
            .select(keep.iter().map(|c| col(*c)).collect::<Vec<_>>()))
    }
}

/// One binned axis: `n` bins between `lo` and `hi`, linear or logarithmic.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Lower edge of the first bin.
    pub lo: f64,
    /// Upper edge of the last bin.
    pub hi: f64,
    /// Number of bins.
    pub n: usize,
    /// Logarithmic (equal in ln) bins instead of linear ones.
    pub log: bool,
}

/// The most bins one axis may have: a million bins over a disc of fewer
/// particles than that are empty, and the bound keeps a mistyped count
/// (`--bins 1000000000`) from asking for tens of gigabytes.
pub const MAX_BINS: usize = 1 << 20;

impl Axis {
    /// A checked axis: finite `lo < hi`, `1 <= n <=` [`MAX_BINS`], and
    /// `lo > 0` for log bins.
    pub fn new(lo: f64, hi: f64, n: usize, log: bool) -> Result<Self> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::Diagnostic(format!(
                "bin range [{}, {}) is empty or not finite",
                shown(lo),
                shown(hi)
            )));
        }
        if n == 0 {
            return Err(Error::Diagnostic(
                "the number of bins must be at least 1".into(),
            ));
        }
        if n > MAX_BINS {
            return Err(Error::Diagnostic(format!(
                "{n} bins asked, at most {MAX_BINS} allowed on one axis"
            )));
        }
        if log && lo <= 0.0 {
            return Err(Error::Diagnostic(format!(
                "logarithmic bins need a positive lower edge, got {}",
                shown(lo)
            )));
        }
        Ok(Axis { lo, hi, n, log })
    }

    /// The annulus `r ± dr/2` as one bin: it must lie at positive radii,
    /// `0 < dr < 2r` (an annulus through the centre is no annulus at R).
    pub fn annulus(r: f64, dr: f64) -> Result<Self> {
        let describe = || format!("annulus R = {} ± {}", shown(r), shown(dr / 2.0));
        if !(r.is_finite() && r > 0.0 && dr > 0.0 && dr < 2.0 * r) {
            return Err(Error::Diagnostic(format!(
                "{}: need 0 < dR < 2R",
                describe()
            )));
        }
        if r + 0.5 * dr <= r - 0.5 * dr {
            return Err(Error::Diagnostic(format!(
                "{}: f64 cannot tell its edges apart at that radius",
                describe()
            )));
        }
        Self::around(r, dr)
    }

    /// A single bin `centre ± width/2`.
    pub fn around(centre: f64, width: f64) -> Result<Self> {
        Self::new(centre - 0.5 * width, centre + 0.5 * width, 1, false)
    }

    /// Edge `i` (0 ..= n).
    pub fn edge(&self, i: usize) -> f64 {
        let f = i as f64 / self.n as f64;
        if i == self.n {
            self.hi
        } else if self.log {
            self.lo * (self.hi / self.lo).powf(f)
        } else {
            self.lo + (self.hi - self.lo) * f
        }
    }

    /// Centre of bin `i`: arithmetic for linear bins, geometric for log bins.
    pub fn centre(&self, i: usize) -> f64 {
        let (a, b) = (self.edge(i), self.edge(i + 1));
        if self.log {
            (a * b).sqrt()
        } else {
            0.5 * (a + b)
        }
    }

    /// The bin index of `e` as an expression (valid for `lo <= e < hi`).
    fn index(&self, e: Expr) -> Expr {
        let n = self.n as f64;
        let f = if self.log {
            (e.log(lit(std::f64::consts::E)) - lit(self.lo.ln()))
                * lit(n / (self.hi / self.lo).ln())
        } else {
            (e - lit(self.lo)) * lit(n / (self.hi - self.lo))
        };
        // Rounding at the upper edge can give n; clip to the last bin.
        f.floor().clip(lit(0.0), lit(n - 1.0)).cast(DataType::Int64)
    }

    /// Whether `e` lies in `[lo, hi)`, as an expression.
    fn contains(&self, e: Expr) -> Expr {
        e.clone().gt_eq(lit(self.lo)).and(e.lt(lit(self.hi)))
    }
}

/// How particles are weighted in averages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Weight {
    /// Mass-weighted (the default; a density-weighted average).
    #[default]
    Mass,
    /// Every particle counts once.
    None,
}

/// Statistics of one bin or cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Number of particles.
    pub n: u64,
    /// Sum of the particle masses.
    pub mass: f64,
    /// Sum of the squared particle masses (for Poisson errors of sums of mass).
    pub mass2: f64,
    /// Weighted mean of each quantity, in the order asked.
    pub mean: Vec<f64>,
    /// Standard error of each mean (NaN when `n < 2`, and for the
    /// quantities whose error [`bin_means`] was not asked).
    pub err: Vec<f64>,
}

/// The result of [`bin`]: one [`Cell`] per bin (R-major for maps), `None`
/// for bins that hold no particle.
#[derive(Clone, Debug)]
pub struct Binned {
    /// The radial axis.
    pub r: Axis,
    /// The vertical axis (of `zc`), when binned in z too.
    pub z: Option<Axis>,
    /// Cells, index `ir * nz + iz`.
    pub cells: Vec<Option<Cell>>,
}

impl Binned {
    /// Number of z bins (1 when not binned in z).
    pub fn nz(&self) -> usize {
        self.z.map_or(1, |z| z.n)
    }

    /// The cell of radial bin `ir` and vertical bin `iz`.
    pub fn cell(&self, ir: usize, iz: usize) -> Option<&Cell> {
        self.cells[ir * self.nz() + iz].as_ref()
    }

    /// Every cell with at least `min_n` particles, or an error naming the
    /// first one that has fewer (so no row is ever written with an undefined
    /// mean or error).
    pub fn require(&self, min_n: u64) -> Result<Vec<&Cell>> {
        self.cells
            .iter()
            .enumerate()
            .map(|(k, c)| match c {
                Some(c) if c.n >= min_n => Ok(c),
                _ => Err(self.sparse_error(k, c.as_ref().map_or(0, |c| c.n), min_n)),
            })
            .collect()
    }

    fn sparse_error(&self, k: usize, n: u64, min_n: u64) -> Error {
        let (ir, iz) = (k / self.nz(), k % self.nz());
        let mut place = format!(
            "R bin {ir} [{:.4}, {:.4})",
            self.r.edge(ir),
            self.r.edge(ir + 1)
        );
        if let Some(z) = self.z {
            place.push_str(&format!(
                ", z bin {iz} [{:.4}, {:.4})",
                z.edge(iz),
                z.edge(iz + 1)
            ));
        }
        Error::Diagnostic(format!(
            "{place} holds {n} particle(s), at least {min_n} needed: use fewer or wider bins or a narrower range"
        ))
    }
}

/// Rows per pass of [`bin`]: the particle table is binned in slices of this
/// many rows, so that the temporary columns of a query (R, z, v_R, cell
/// indices, ...) stay in the processor's cache between the expressions that
/// make them (whole-frame queries measured 1.6-1.9x slower), and never hold
/// more than a slice whatever the snapshot size.
pub const CHUNK_ROWS: usize = 1 << 18;

/// Running statistics of one quantity in one cell, merged across slices.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
struct Moments {
    /// Sum of weights.
    w: f64,
    /// Sum of squared weights.
    w2: f64,
    /// Weighted mean.
    mean: f64,
    /// Sum of w^2 (x - mean)^2.
    s: f64,
    /// Sum of w^2 (x - mean).
    t: f64,
}

impl Moments {
    /// Merges the statistics of two disjoint sets of particles; the sums of
    /// w^2 (x - m) and w^2 (x - m)^2 are moved to the combined mean m exactly,
    /// so nothing cancels catastrophically.
    fn merge(self, o: Moments) -> Moments {
        if self.w == 0.0 {
            return o;
        }
        let w = self.w + o.w;
        let mean = self.mean + (o.mean - self.mean) * (o.w / w);
        let shift = |m: &Moments| {
            let d = m.mean - mean;
            (m.s + 2.0 * d * m.t + d * d * m.w2, m.t + d * m.w2)
        };
        let (s1, t1) = shift(&self);
        let (s2, t2) = shift(&o);
        Moments {
            w,
            w2: self.w2 + o.w2,
            mean,
            s: s1 + s2,
            t: t1 + t2,
        }
    }
}

/// The cell of each particle of a [`frame`] as one integer key,
/// `ir * nz + iz` (the index of [`Binned::cells`]), so that a group-by has a
/// single key. Valid for particles inside the axes' ranges.
fn cell_index(r: Axis, z: Option<Axis>) -> Expr {
    match z {
        Some(z) => r.index(col("R")) * lit(z.n as i64) + z.index(col("zc")),
        None => r.index(col("R")),
    }
}

/// Whether a particle of a [`frame`] lies inside the ranges of `r` (and
/// `z`): the particles [`cell_index`] is valid for.
fn inside(r: Axis, z: Option<Axis>) -> Expr {
    let cut = r.contains(col("R"));
    match z {
        Some(z) => cut.and(z.contains(col("zc"))),
        None => cut,
    }
}

/// The column of each particle's cell index, `ir * nz + iz` (the index of
/// [`Binned::cells`]), added by [`with_cells`] and by [`bin`] before it
/// evaluates the quantities.
pub const CELL: &str = "_cell";

/// `lf` (a [`frame`]) with the [`CELL`] column of the grid `r` (and `z`),
/// computed once for the [`cell_value`]s read from it.
pub fn with_cells(lf: LazyFrame, r: Axis, z: Option<Axis>) -> LazyFrame {
    lf.with_column(cell_index(r, z).alias(CELL))
}

/// The value of `values` (one per cell, in the order of [`Binned::cells`])
/// at each particle's cell, read from the [`CELL`] column (of
/// [`with_cells`], or of [`bin`] in its quantities): a per-cell result of a
/// first [`bin`] carried back to the particles, for a second [`bin`] of
/// quantities relative to it. Valid for particles inside the axes' ranges
/// (the others get a neighbouring cell's value, and [`bin`] leaves them
/// out).
pub fn cell_value(values: Vec<f64>) -> Expr {
    lit(Series::new("".into(), values)).gather(col(CELL), false)
}

/// Counts, masses and per-quantity moments of one cell, merged across slices.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Acc {
    n: u64,
    mass: f64,
    mass2: f64,
    q: Vec<Moments>,
}

impl Acc {
    /// Takes in the statistics of a disjoint set of particles.
    fn merge(&mut self, o: &Acc) {
        self.n += o.n;
        self.mass += o.mass;
        self.mass2 += o.mass2;
        self.q
            .resize(o.q.len().max(self.q.len()), Moments::default());
        for (a, b) in self.q.iter_mut().zip(&o.q) {
            *a = a.merge(*b);
        }
    }

    /// The cell, `None` when it holds no particle.
    fn cell(&self) -> Option<Cell> {
        (self.n > 0).then(|| {
            let corr = if self.n > 1 {
                self.n as f64 / (self.n - 1) as f64
            } else {
                f64::NAN
            };
            Cell {
                n: self.n,
                mass: self.mass,
                mass2: self.mass2,
                mean: self.q.iter().map(|m| m.mean).collect(),
                err: self.q.iter().map(|m| (corr * m.s).sqrt() / m.w).collect(),
            }
        })
    }
}

/// The statistics [`bin`] makes of the particles of one part of a snapshot
/// split between processes (each holding a range of its particles): merged
/// over the parts ([`BinSums::merge`]), they give the cells of the whole
/// snapshot, equal to [`bin`]'s to round-off (the sums of the parts are
/// added in another order).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BinSums {
    r: Axis,
    z: Option<Axis>,
    /// Azimuthal sectors each cell is split into (1: not split).
    sectors: usize,
    /// Particles of the parts taken in.
    rows: usize,
    /// Whether the standard error of each quantity is made (NaN otherwise).
    errors: Vec<bool>,
    accs: Vec<Acc>,
}

impl BinSums {
    /// Takes in the sums of another part, binned on the same grid.
    pub fn merge(&mut self, o: &BinSums) -> Result<()> {
        if (self.r, self.z, self.sectors, &self.errors, self.accs.len())
            != (o.r, o.z, o.sectors, &o.errors, o.accs.len())
        {
            return Err(Error::Diagnostic(
                "the parts of a snapshot were binned on different axes".into(),
            ));
        }
        self.rows += o.rows;
        for (a, b) in self.accs.iter_mut().zip(&o.accs) {
            a.merge(b);
        }
        Ok(())
    }

    /// The cells of the parts taken in (`None` where empty), checked to be
    /// no more than the particles.
    fn into_cells(self) -> Result<Vec<Option<Cell>>> {
        let ncells = self.accs.len();
        if ncells > self.rows.max(1) {
            return Err(too_many_cells(&format!("{ncells} bins"), self.rows));
        }
        let mut cells: Vec<Option<Cell>> = self.accs.iter().map(Acc::cell).collect();
        for c in cells.iter_mut().flatten() {
            for (e, _) in c.err.iter_mut().zip(&self.errors).filter(|(_, a)| !**a) {
                *e = f64::NAN;
            }
        }
        Ok(cells)
    }
}

/// How the cell of each particle is found by a binning.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Keys {
    /// Computed from `R` and `zc`, each cell split into this many sectors of
    /// azimuth (`theta`; 1: not split).
    Sectors(usize),
    /// Read from the [`CELL`] column that [`with_cells`] added on the same
    /// grid.
    Held,
}

impl Keys {
    /// Sectors each cell is split into.
    fn sectors(self) -> usize {
        match self {
            Keys::Sectors(k) => k,
            Keys::Held => 1,
        }
    }
}

/// The statistics of the particles of `lf` (a [`frame`], all or one part
/// of a snapshot) in the cells of `r` and `z`, found as `keys` says (split
/// into sectors of azimuth, `lf` then holds `theta`), with the standard
/// error of quantity `k` when `errors[k]`.
#[allow(clippy::too_many_arguments)]
fn sums(
    lf: &LazyFrame,
    r: Axis,
    z: Option<Axis>,
    keys: Keys,
    quantities: &[(&str, Expr)],
    errors: &[bool],
    weight: Weight,
) -> Result<BinSums> {
    let cut = inside(r, z);
    let per = r.n * z.map_or(1, |z| z.n);
    let sectors = keys.sectors();
    let key = match keys {
        Keys::Held => col(CELL),
        Keys::Sectors(1) => cell_index(r, z),
        Keys::Sectors(k) => {
            let theta = Axis::new(-std::f64::consts::PI, std::f64::consts::PI, k, false)?;
            theta.index(col("theta")) * lit(per as i64) + cell_index(r, z)
        }
    };
    let rows = height(lf)?;
    let accs = cell_stats(
        lf,
        rows,
        cut,
        key,
        sectors * per,
        quantities,
        errors,
        weight,
    )?;
    Ok(BinSums {
        r,
        z,
        sectors,
        rows,
        errors: errors.to_vec(),
        accs,
    })
}

/// Where the particles of the snapshot that a diagnostic measures are: all
/// in this process ([`Whole`]), or split between processes that each hold
/// a part of them (the ranks of an MPI job) and reduce what they sum over
/// their own. A diagnostic that takes its centre, radial axis and bins
/// through the provided methods gives the numbers of the whole snapshot
/// either way.
///
/// The required methods are the reductions. Each takes this process's own
/// outcome: across processes, an error on one must come back on every one,
/// so that no process waits in a reduction another has left. An error that
/// depends only on the header or the parameters arises on every process
/// alike.
pub trait Particles: std::fmt::Debug {
    /// The sum of `n` over the processes.
    fn total(&self, n: Result<usize>) -> Result<usize>;

    /// The element-wise sum of `v` over the processes (`v` of one length
    /// on every process).
    fn sum(&self, v: Result<Vec<f64>>) -> Result<Vec<f64>>;

    /// The binning statistics of every process merged, in the order of the
    /// parts (so in particle order).
    fn reduce(&self, sums: Result<BinSums>) -> Result<BinSums>;

    /// The smallest and the largest of `span` over the processes (`None` on
    /// a process without particles).
    fn span(&self, span: Result<Option<(f64, f64)>>) -> Result<Option<(f64, f64)>>;

    /// The [`DiscExtent`] of the cylindrical radii of every process,
    /// `radii` being this process's.
    fn extent(&self, radii: Result<Vec<f64>>) -> Result<Option<DiscExtent>>;

    /// The `k`-th smallest (0-based) of the non-negative `values` of every
    /// process together (`k` below their total number).
    fn nth(&self, values: Result<Vec<f64>>, k: usize) -> Result<f64>;

    /// The centre `c` of the whole snapshot, `snap` holding this process's
    /// particles and the whole header.
    fn origin(&self, snap: &Snapshot, c: Centre) -> Result<Origin> {
        match c {
            Centre::Com => com_origin(&self.sum(com_sums(snap))?),
            Centre::Auto => auto_origin(snap, |sums| self.sum(sums)),
            c => c.resolve(snap),
        }
    }

    /// The radial axis of `spec` over the whole snapshot, a missing edge
    /// from its [`DiscExtent`]; `lf` is a [`frame`] of this process's
    /// particles.
    fn axis(&self, spec: &RSpec, lf: &LazyFrame) -> Result<Axis> {
        if spec.needs_extent() {
            spec.axis_over(self.extent(frame_radii(lf))?)
        } else {
            spec.axis_over(None)
        }
    }

    /// [`bin`] of the whole snapshot, `lf` a [`frame`] of this process's
    /// particles.
    fn bin(
        &self,
        lf: LazyFrame,
        r: Axis,
        z: Option<Axis>,
        quantities: &[(&str, Expr)],
        weight: Weight,
    ) -> Result<Binned> {
        let errors = vec![true; quantities.len()];
        let mut b = binned(
            self,
            lf,
            r,
            z,
            Keys::Sectors(1),
            quantities,
            &errors,
            weight,
        )?;
        Ok(b.remove(0))
    }

    /// [`bin_means`] of the whole snapshot, `lf` a [`frame`] of this
    /// process's particles.
    fn bin_means(
        &self,
        lf: LazyFrame,
        r: Axis,
        z: Option<Axis>,
        quantities: &[(&str, Expr)],
        errors: &[&str],
        weight: Weight,
    ) -> Result<Binned> {
        means(self, lf, r, z, Keys::Sectors(1), quantities, errors, weight)
    }

    /// [`Particles::bin_means`] of a frame `lf` that holds the [`CELL`]
    /// column of [`with_cells`] on the same `r` and `z`: the cells are read
    /// from it, not computed again (the same cells, so the same sums).
    fn bin_held_means(
        &self,
        lf: LazyFrame,
        r: Axis,
        z: Option<Axis>,
        quantities: &[(&str, Expr)],
        errors: &[&str],
        weight: Weight,
    ) -> Result<Binned> {
        means(self, lf, r, z, Keys::Held, quantities, errors, weight)
    }

    /// [`bin_sectors`] of the whole snapshot, `lf` a [`frame`] of this
    /// process's particles.
    fn bin_sectors(
        &self,
        lf: LazyFrame,
        r: Axis,
        z: Axis,
        sectors: usize,
        quantities: &[(&str, Expr)],
        weight: Weight,
    ) -> Result<Vec<Binned>> {
        let errors = vec![true; quantities.len()];
        binned(
            self,
            lf,
            r,
            Some(z),
            Keys::Sectors(sectors),
            quantities,
            &errors,
            weight,
        )
    }
}

/// Every particle of the snapshot in this process: each reduction is the
/// process's own outcome.
#[derive(Clone, Copy, Debug, Default)]
pub struct Whole;

impl Particles for Whole {
    fn total(&self, n: Result<usize>) -> Result<usize> {
        n
    }

    fn sum(&self, v: Result<Vec<f64>>) -> Result<Vec<f64>> {
        v
    }

    fn reduce(&self, sums: Result<BinSums>) -> Result<BinSums> {
        sums
    }

    fn span(&self, span: Result<Option<(f64, f64)>>) -> Result<Option<(f64, f64)>> {
        span
    }

    fn extent(&self, radii: Result<Vec<f64>>) -> Result<Option<DiscExtent>> {
        radii.map(DiscExtent::of)
    }

    fn nth(&self, values: Result<Vec<f64>>, k: usize) -> Result<f64> {
        let mut v = values?;
        if k >= v.len() {
            return Err(Error::Diagnostic(format!(
                "value {k} of {} asked for",
                v.len()
            )));
        }
        Ok(*v.select_nth_unstable_by(k, f64::total_cmp).1)
    }
}

/// The means of `quantities` in the cells of `r` and `z`, found as `keys`
/// says, with the standard errors of those named in `errors`: the one
/// binning behind [`Particles::bin_means`] and [`Particles::bin_held_means`].
#[allow(clippy::too_many_arguments)]
fn means<P: Particles + ?Sized>(
    p: &P,
    lf: LazyFrame,
    r: Axis,
    z: Option<Axis>,
    keys: Keys,
    quantities: &[(&str, Expr)],
    errors: &[&str],
    weight: Weight,
) -> Result<Binned> {
    let asked: Vec<bool> = quantities
        .iter()
        .map(|(name, _)| errors.contains(name))
        .collect();
    let mut b = binned(p, lf, r, z, keys, quantities, &asked, weight)?;
    Ok(b.remove(0))
}

/// The cells of the whole snapshot whose particles `p` holds (`lf` this
/// process's) on `r`, `z` and `sectors` sectors of azimuth, one [`Binned`]
/// per sector in order of azimuth: the shared path of [`bin`],
/// [`bin_means`] and [`bin_sectors`]. A grid of more cells than the
/// snapshot has particles is refused before the cells are allocated; a
/// range without particles is an error naming the disc's radial span.
#[allow(clippy::too_many_arguments)]
fn binned<P: Particles + ?Sized>(
    p: &P,
    lf: LazyFrame,
    r: Axis,
    z: Option<Axis>,
    keys: Keys,
    quantities: &[(&str, Expr)],
    errors: &[bool],
    weight: Weight,
) -> Result<Vec<Binned>> {
    let per = r.n * z.map_or(1, |z| z.n);
    let sectors = keys.sectors();
    let rows = p.total(height(&lf))?;
    if sectors.saturating_mul(per) > rows.max(1) {
        let cells = match sectors {
            1 => format!("{per} bins"),
            _ => format!("{sectors} sectors of {per} bins"),
        };
        return Err(too_many_cells(&cells, rows));
    }
    let mine = sums(&lf, r, z, keys, quantities, errors, weight);
    let mut cells = p.reduce(mine)?.into_cells()?;
    if cells.iter().all(Option::is_none) {
        return Err(no_particles(p.span(radial_extent(lf))?, r, z));
    }
    let mut out = Vec::with_capacity(sectors);
    for _ in 0..sectors {
        let rest = cells.split_off(per);
        out.push(Binned {
            r,
            z,
            cells: std::mem::replace(&mut cells, rest),
        });
    }
    Ok(out)
}

/// Bins the particles of `lf` (a [`frame`]) in R (and in `zc` when `z` is
/// given) and computes, per bin, the count, the mass, and the weighted mean
/// and standard error of each of `quantities` (name, expression). Particles
/// outside the axes' ranges are filtered out before grouping; the table is
/// processed in slices of [`CHUNK_ROWS`] rows whose statistics are merged.
///
/// The standard error of a weighted mean is the sandwich estimate
/// sqrt(n/(n-1) Σ w²(x - x̄)²) / Σ w, which is s/√n for equal weights.
///
/// A range that holds no particle at all is an error naming the radial extent
/// of the disc, so that a radius outside the disc is reported as such; so is
/// a grid of more cells than the frame has particles (checked before the
/// cells are allocated: some would be empty whatever the disc).
pub fn bin(
    lf: LazyFrame,
    r: Axis,
    z: Option<Axis>,
    quantities: &[(&str, Expr)],
    weight: Weight,
) -> Result<Binned> {
    Whole.bin(lf, r, z, quantities, weight)
}

/// [`bin`] with the standard errors of only the quantities named in
/// `errors` (the others' are NaN): the means of the rest cost a sum per
/// cell each, without the pass over their deviations.
pub fn bin_means(
    lf: LazyFrame,
    r: Axis,
    z: Option<Axis>,
    quantities: &[(&str, Expr)],
    errors: &[&str],
    weight: Weight,
) -> Result<Binned> {
    Whole.bin_means(lf, r, z, quantities, errors, weight)
}

/// [`bin`] with every R-z cell also split into `sectors` equal sectors of
/// azimuth (`theta` in [-pi, pi), so `lf` must hold `theta`): one
/// [`Binned`] per sector, in order of azimuth, in a single pass over the
/// particles. A range that holds no particle in any sector is an error as
/// for [`bin`]; a sector may be empty.
pub fn bin_sectors(
    lf: LazyFrame,
    r: Axis,
    z: Axis,
    sectors: usize,
    quantities: &[(&str, Expr)],
    weight: Weight,
) -> Result<Vec<Binned>> {
    Whole.bin_sectors(lf, r, z, sectors, quantities, weight)
}

/// The statistics of the cells `0 .. ncells` of the `rows` particles of
/// `lf` inside `cut`, keyed by `key`, slice by slice: the particles of a
/// slice, projected onto their cell, mass, weight and quantities, are
/// grouped by cell once for the counts, masses and weighted means, and once
/// more for the weighted deviations about each cell's mean of the
/// quantities `k` with `errors[k]` (for their standard errors), so that every
/// aggregate is a sum of a column that polars computes over the whole slice
/// at once, and no sum of squares cancels.
#[allow(clippy::too_many_arguments)]
fn cell_stats(
    lf: &LazyFrame,
    rows: usize,
    cut: Expr,
    key: Expr,
    ncells: usize,
    quantities: &[(&str, Expr)],
    errors: &[bool],
    weight: Weight,
) -> Result<Vec<Acc>> {
    let w = match weight {
        Weight::Mass => col("m"),
        Weight::None => lit(1.0),
    };
    // Internal column names; the aggregates are read back by position.
    let mut cols = vec![col(CELL), col("m"), w.alias("_w")];
    for (k, (_, e)) in quantities.iter().enumerate() {
        cols.push(e.clone().cast(DataType::Float64).alias(format!("_q{k}")));
    }
    // Every product is a column made before the grouping, so that each
    // aggregate is a plain sum over the cell's rows. Mass weights are the
    // masses: their sums are those of m and m^2, not summed twice.
    let mass_weighted = weight == Weight::Mass;
    let mut products = vec![
        ("m".to_string(), col("m")),
        ("_mass2".to_string(), col("m") * col("m")),
    ];
    if !mass_weighted {
        products.push(("_w".to_string(), col("_w")));
        products.push(("_w2".to_string(), col("_w") * col("_w")));
    }
    for k in 0..quantities.len() {
        products.push((format!("_wq{k}"), col("_w") * col(format!("_q{k}"))));
    }
    let (products, sums) = summed(products);
    let mut accs: Vec<Acc> = vec![Acc::default(); ncells];
    for off in (0..rows.max(1)).step_by(CHUNK_ROWS) {
        let particles = lf
            .clone()
            .slice(off as i64, CHUNK_ROWS as IdxSize)
            .with_column(key.clone().alias(CELL))
            .filter(cut.clone())
            .select(cols.clone())
            .collect()?;
        let grouped = particles
            .clone()
            .lazy()
            .select(products.clone())
            .group_by([col(CELL)])
            .agg(sums.clone())
            .collect()?;
        let mut part = slice_means(&grouped, ncells, quantities.len(), mass_weighted)?;
        if errors.contains(&true) {
            slice_deviations(particles, errors, &mut part)?;
        }
        for (a, p) in accs.iter_mut().zip(&part) {
            a.merge(p);
        }
    }
    Ok(accs)
}

/// The counts, masses and weighted means of the cells of one slice, from
/// its first grouping in [`cell_stats`] (cell, n, the sums of m, m^2, then
/// of w and w^2 unless the weights are the masses, and of w x for each
/// quantity x).
fn slice_means(df: &DataFrame, ncells: usize, nq: usize, mass_weighted: bool) -> Result<Vec<Acc>> {
    let cols = df.columns();
    let n: Vec<u64> = cols[1].u64()?.into_no_null_iter().collect();
    let f = cols[2..].iter().map(f64s).collect::<Result<Vec<_>>>()?;
    let (w, w2, q) = if mass_weighted { (0, 1, 2) } else { (2, 3, 4) };
    let mut accs: Vec<Acc> = vec![Acc::default(); ncells];
    for (row, c) in cells(df)?.into_iter().enumerate() {
        accs[c] = Acc {
            n: n[row],
            mass: f[0][row],
            mass2: f[1][row],
            q: (0..nq)
                .map(|k| Moments {
                    w: f[w][row],
                    w2: f[w2][row],
                    mean: f[q + k][row] / f[w][row],
                    s: 0.0,
                    t: 0.0,
                })
                .collect(),
        };
    }
    Ok(accs)
}

/// Fills in the sums of w^2 (x - mean)^2 and w^2 (x - mean) of each
/// quantity of each cell of one slice (`particles`, the projection of
/// [`cell_stats`]) about the cell means in `accs`.
fn slice_deviations(particles: DataFrame, errors: &[bool], accs: &mut [Acc]) -> Result<()> {
    let w2 = col("_w") * col("_w");
    let asked: Vec<usize> = (0..errors.len()).filter(|&k| errors[k]).collect();
    let mut devs = Vec::with_capacity(2 * asked.len());
    for &k in &asked {
        let mean: Vec<f64> = accs
            .iter()
            .map(|a| a.q.get(k).map_or(0.0, |m| m.mean))
            .collect();
        let dev = col(format!("_q{k}")) - cell_value(mean);
        devs.push((format!("_s{k}"), w2.clone() * dev.clone() * dev.clone()));
        devs.push((format!("_t{k}"), w2.clone() * dev));
    }
    let (devs, sums) = summed(devs);
    let df = particles
        .lazy()
        .select(devs)
        .group_by([col(CELL)])
        .agg(sums)
        .collect()?;
    let st = df.columns()[2..]
        .iter()
        .map(f64s)
        .collect::<Result<Vec<_>>>()?;
    for (row, c) in cells(&df)?.into_iter().enumerate() {
        for (i, &k) in asked.iter().enumerate() {
            if let Some(m) = accs[c].q.get_mut(k) {
                m.s = st[2 * i][row];
                m.t = st[2 * i + 1][row];
            }
        }
    }
    Ok(())
}

/// The projection onto the cell and the named `columns`, and the per-cell
/// aggregates of a grouping of it: the count, then each column's sum, in
/// the order of `columns`.
fn summed(columns: Vec<(String, Expr)>) -> (Vec<Expr>, Vec<Expr>) {
    let mut sums = vec![len().cast(DataType::UInt64).alias("_n")];
    let mut projection = vec![col(CELL)];
    for (name, e) in columns {
        sums.push(col(name.as_str()).sum());
        projection.push(e.alias(name));
    }
    (projection, sums)
}

/// The cell indices of the rows of a grouping (its first column).
fn cells(df: &DataFrame) -> Result<Vec<usize>> {
    Ok(df.columns()[0]
        .i64()?
        .into_no_null_iter()
        .map(|k| k as usize)
        .collect())
}

/// The values of a float column (NaN for nulls).
fn f64s(c: &Column) -> Result<Vec<f64>> {
    Ok(c.f64()?.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

/// The number of rows of `lf`.
fn height(lf: &LazyFrame) -> Result<usize> {
    Ok(lf
        .clone()
        .select([len().cast(DataType::UInt64).alias("n")])
        .collect()?
        .column("n")?
        .u64()?
        .get(0)
        .unwrap_or(0) as usize)
}

/// The error of a grid of `cells` (its count of bins, said in words) for
/// `rows` particles.
fn too_many_cells(cells: &str, rows: usize) -> Error {
    Error::Diagnostic(format!(
        "{cells} for {rows} particles: more bins than particles leave bins empty; use at most {rows} in all"
    ))
}

/// The error of a range `r` (and `z`) that holds no particle of a disc
/// whose radii span `span` (`None`: no particle at all).
fn no_particles(span: Option<(f64, f64)>, r: Axis, z: Option<Axis>) -> Error {
    let s = |x: f64| shown_to(x, 4);
    let zs = z.map_or(String::new(), |z| {
        format!(", z in [{}, {})", s(z.lo), s(z.hi))
    });
    let extent = match span {
        Some((lo, hi)) => format!("the disc spans R = {} .. {}", s(lo), s(hi)),
        None => "the snapshot holds no particles".to_string(),
    };
    Error::Diagnostic(format!(
        "no particles at R in [{}, {}){zs}: {extent}",
        s(r.lo),
        s(r.hi)
    ))
}

/// Smallest and largest cylindrical radius of the particles of `lf` (a
/// [`frame`]), `None` when it holds no particle.
pub fn radial_extent(lf: LazyFrame) -> Result<Option<(f64, f64)>> {
    let df = lf
        .select([col("R").min().alias("lo"), col("R").max().alias("hi")])
        .collect()?;
    let lo = df.column("lo")?.f64()?.get(0);
    let hi = df.column("hi")?.f64()?.get(0);
    Ok(lo.zip(hi))
}

/// The bulk of a disc's radii: the range between the radii inside and
/// outside which [`DiscExtent::TAIL`] of the particles lie, so that the few
/// stragglers of an evolved disc (inside its inner edge, flung beyond its
/// outer edge, or left by accretion onto a sink) do not stretch a default
/// radial range over empty bins.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscExtent {
    /// Radius inside which [`DiscExtent::TAIL`] of the particles lie.
    pub r_lo: f64,
    /// Radius outside which [`DiscExtent::TAIL`] of the particles lie.
    pub r_hi: f64,
    /// Particles.
    pub n: usize,
}

impl DiscExtent {
    /// The fraction of particles left out on each side.
    pub const TAIL: f64 = 0.002;

    /// Fewest particles per radial bin on average in a default binning.
    pub const PER_BIN: usize = 40;

    /// The extent of the cylindrical radii `r` (`None` for fewer than two
    /// particles or no spread).
    pub fn of(mut r: Vec<f64>) -> Option<DiscExtent> {
        let n = r.len();
        let (k, _) = Self::tail_ranks(n)?;
        let cmp = |a: &f64, b: &f64| a.total_cmp(b);
        let lo = *r.select_nth_unstable_by(k, cmp).1;
        let hi = *r.select_nth_unstable_by(n - 1 - k, cmp).1;
        (hi > lo).then_some(DiscExtent {
            r_lo: lo,
            r_hi: hi,
            n,
        })
    }

    /// The ranks (0-based, in increasing order of radius) of the radii
    /// `r_lo` and `r_hi` of the extent of `n` particles (`None` for fewer
    /// than two), so that the extent of particles spread over processes can
    /// be found by selecting these two radii.
    pub fn tail_ranks(n: usize) -> Option<(usize, usize)> {
        if n < 2 {
            return None;
        }
        let k = ((n as f64 * Self::TAIL) as usize).min(n / 2 - 1);
        Some((k, n - 1 - k))
    }

    /// `bins` bounded so that each holds at least [`DiscExtent::PER_BIN`]
    /// particles on average, the bound never below four bins. Fewer bins
    /// than that bound are kept as asked, and zero stays zero, for
    /// [`Axis::new`] to refuse: a count the user gave is never replaced by
    /// a larger one.
    pub fn bins(&self, bins: usize) -> usize {
        bins.min((self.n / Self::PER_BIN).max(4))
    }
}

/// The cylindrical radii `R` of the particles of `lf` (a [`frame`]).
pub fn frame_radii(lf: &LazyFrame) -> Result<Vec<f64>> {
    let df = lf.clone().select([col("R")]).collect()?;
    Ok(df.column("R")?.f64()?.into_no_null_iter().collect())
}

/// A radial binning request whose range defaults to the bulk of the disc
/// ([`DiscExtent`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RSpec {
    /// Inner edge (default: the disc's [`DiscExtent::r_lo`]).
    pub rmin: Option<f64>,
    /// Outer edge (default: the disc's [`DiscExtent::r_hi`]).
    pub rmax: Option<f64>,
    /// Number of bins (with both edges defaulted and not `exact`, at most
    /// one per [`DiscExtent::PER_BIN`] particles).
    pub bins: usize,
    /// Logarithmic bins.
    pub log: bool,
    /// `bins` is a count the user gave, kept as asked: an empty or sparse
    /// annulus is then the diagnostic's error to report, not a reason to
    /// bin differently. A default count (`false`) is bounded over the bulk
    /// of the disc.
    pub exact: bool,
}

impl RSpec {
    /// `bins` radial bins over the bulk of the disc.
    pub fn over_disc(bins: usize, log: bool) -> Self {
        RSpec {
            rmin: None,
            rmax: None,
            bins,
            log,
            exact: false,
        }
    }

    /// `bins` radial bins over the bulk `d` of a disc, fixed once (a series
    /// keeps its first snapshot's bins).
    pub fn over(d: DiscExtent, bins: usize, log: bool) -> Self {
        RSpec {
            rmin: Some(d.r_lo),
            rmax: Some(d.r_hi),
            bins: d.bins(bins),
            log,
            exact: false,
        }
    }

    /// The axis for the particles of `lf` (a [`frame`]), filling a missing
    /// edge from the disc's extent.
    pub fn axis(&self, lf: &LazyFrame) -> Result<Axis> {
        Whole.axis(self, lf)
    }

    /// Whether an edge is missing, to be taken from the disc's extent.
    pub fn needs_extent(&self) -> bool {
        self.rmin.is_none() || self.rmax.is_none()
    }

    /// The axis with a missing edge filled from the disc's extent `d`
    /// (which must be known when [`RSpec::needs_extent`]).
    pub fn axis_over(&self, d: Option<DiscExtent>) -> Result<Axis> {
        if let Some(lo) = self.rmin.filter(|lo| *lo < 0.0) {
            return Err(Error::Diagnostic(format!(
                "radial range from R = {}: a cylindrical radius is never negative",
                shown(lo)
            )));
        }
        if let Some(r) = [self.rmin, self.rmax]
            .into_iter()
            .flatten()
            .find(|r| r.is_finite() && !(r * r).is_finite())
        {
            return Err(Error::Diagnostic(format!(
                "radial range to R = {}: the area of an annulus out there overflows",
                shown(r)
            )));
        }
        match (self.rmin, self.rmax) {
            (Some(lo), Some(hi)) => Axis::new(lo, hi, self.bins, self.log),
            (lo, hi) => {
                let d = d.ok_or_else(|| {
                    Error::Diagnostic("the snapshot holds too few particles to bin".into())
                })?;
                let bins = if lo.is_none() && hi.is_none() && !self.exact {
                    d.bins(self.bins)
                } else {
                    self.bins
                };
                Axis::new(lo.unwrap_or(d.r_lo), hi.unwrap_or(d.r_hi), bins, self.log)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Columns, Meta};

    fn ring(n: usize) -> Snapshot {
        // Particles at R = 1 + (i + 1/2)/n (i < n), z alternating ±0.1, v_R = R.
        let r: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 + 0.5) / n as f64).collect();
        let th: Vec<f64> = (0..n).map(|i| i as f64 * 2.399963).collect();
        let x: Vec<f64> = r.iter().zip(&th).map(|(r, t)| r * t.cos()).collect();
        let y: Vec<f64> = r.iter().zip(&th).map(|(r, t)| r * t.sin()).collect();
        let vx: Vec<f64> = r.iter().zip(&th).map(|(r, t)| r * t.cos()).collect();
        let vy: Vec<f64> = r.iter().zip(&th).map(|(r, t)| r * t.sin()).collect();
        let z: Vec<f64> = (0..n)
            .map(|i| if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        Snapshot::from_columns(
            Columns {
                x,
                y,
                z,
                v: Some([vx, vy, vec![0.0; n]]),
                m: vec![1.0; n],
                h: vec![0.1; n],
                ..Columns::default()
            },
            Meta::default(),
        )
        .unwrap()
    }

    #[test]
    fn axis_edges_centres_and_index() {
        let a = Axis::new(1.0, 100.0, 2, true).unwrap();
        assert!((a.edge(1) - 10.0).abs() < 1e-12 && a.edge(2) == 100.0);
        assert!((a.centre(0) - 10f64.sqrt()).abs() < 1e-12);
        let l = Axis::new(0.0, 2.0, 4, false).unwrap();
        assert_eq!(l.centre(3), 1.75);
        assert!(Axis::new(0.0, 1.0, 3, true).is_err());
        assert!(Axis::new(1.0, 1.0, 3, false).is_err());
    }

    #[test]
    fn bins_count_mean_and_standard_error() {
        let s = ring(1000);
        let lf = frame(&s, Origin::default(), &["vR"]).unwrap();
        let a = Axis::new(1.0, 2.0, 4, false).unwrap();
        let b = bin(lf, a, None, &[("vR", col("vR"))], Weight::Mass).unwrap();
        let cells = b.require(2).unwrap();
        for (i, c) in cells.iter().enumerate() {
            assert_eq!(c.n, 250);
            // v_R = R uniform on the bin: mean at the centre, s = w/sqrt(12).
            assert!((c.mean[0] - a.centre(i)).abs() < 1e-3, "{}", c.mean[0]);
            let s = 0.25 / 12f64.sqrt();
            assert!((c.err[0] - s / 250f64.sqrt()).abs() < 1e-3 * s);
        }
    }

    #[test]
    fn means_without_errors_where_none_is_asked() {
        let s = ring(1000);
        let lf = frame(&s, Origin::default(), &["vR"]).unwrap();
        let a = Axis::new(1.0, 2.0, 4, false).unwrap();
        let q = [("vR", col("vR")), ("twice", lit(2.0) * col("vR"))];
        let b = bin_means(lf, a, None, &q, &["twice"], Weight::Mass).unwrap();
        for (i, c) in b.require(2).unwrap().iter().enumerate() {
            // v_R = R uniform on the bin: mean at the centre, s = w/sqrt(12).
            assert!((c.mean[0] - a.centre(i)).abs() < 1e-3, "{}", c.mean[0]);
            assert!(
                (c.mean[1] - 2.0 * a.centre(i)).abs() < 2e-3,
                "{}",
                c.mean[1]
            );
            assert!(c.err[0].is_nan());
            let s = 2.0 * 0.25 / 12f64.sqrt();
            assert!((c.err[1] - s / 250f64.sqrt()).abs() < 1e-3 * s);
        }
    }

    #[test]
    fn empty_bins_and_ranges_are_clear_errors() {
        let s = ring(100);
        let lf = frame(&s, Origin::default(), &[]).unwrap();
        let wide = Axis::new(0.0, 2.0, 4, false).unwrap();
        let b = bin(lf.clone(), wide, None, &[], Weight::Mass).unwrap();
        let e = b.require(1).unwrap_err().to_string();
        assert!(
            e.starts_with("R bin 0 [0.0000, 0.5000) holds 0 particle(s)"),
            "{e}"
        );
        let fine = Axis::new(1.0, 2.0, 101, false).unwrap();
        let e = bin(lf.clone(), fine, None, &[], Weight::Mass)
            .unwrap_err()
            .to_string();
        assert!(e.contains("101 bins for 100 particles"), "{e}");
        assert!(bin(lf.clone(), Axis { n: 100, ..fine }, None, &[], Weight::Mass).is_ok());
        let e = Axis::new(0.0, 1.0, 1_000_000_000, false).unwrap_err();
        assert!(e.to_string().contains("at most 1048576 allowed"), "{e}");
        let out = Axis::new(5.0, 6.0, 2, false).unwrap();
        let e = bin(lf, out, None, &[], Weight::Mass)
            .unwrap_err()
            .to_string();
        assert!(e.contains("the disc spans R = 1.0050 .. 1.9950"), "{e}");
        let e = frame(&s.project(&[]).unwrap(), Origin::default(), &["vR"]).err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("the snapshot has no column `vx`")
        );
    }

    #[test]
    fn sectors_split_each_cell_by_azimuth() {
        let s = ring(1000);
        let lf = frame(&s, Origin::default(), &["vR", "theta"]).unwrap();
        let (r, z) = (
            Axis::new(1.0, 2.0, 2, false).unwrap(),
            Axis::new(-0.2, 0.2, 2, false).unwrap(),
        );
        let k = 6;
        let per = bin_sectors(lf.clone(), r, z, k, &[("vR", col("vR"))], Weight::Mass).unwrap();
        assert_eq!(per.len(), k);
        // Direct counts from the particles' own coordinates.
        let (x, y, zc) = (
            s.f64s("x").unwrap(),
            s.f64s("y").unwrap(),
            s.f64s("z").unwrap(),
        );
        let tau = std::f64::consts::TAU;
        for (ks, b) in per.iter().enumerate() {
            for ir in 0..2 {
                for iz in 0..2 {
                    let n = (0..x.len())
                        .filter(|&i| {
                            let (rr, th) = (x[i].hypot(y[i]), y[i].atan2(x[i]));
                            let sk = (((th + tau / 2.0) / tau * k as f64) as usize).min(k - 1);
                            sk == ks
                                && rr >= r.edge(ir)
                                && rr < r.edge(ir + 1)
                                && zc[i] >= z.edge(iz)
                                && zc[i] < z.edge(iz + 1)
                        })
                        .count() as u64;
                    assert_eq!(b.cell(ir, iz).map_or(0, |c| c.n), n, "{ks} {ir} {iz}");
                }
            }
        }
        // The sectors together are the unsplit binning.
        let whole = bin(lf, r, Some(z), &[("vR", col("vR"))], Weight::Mass).unwrap();
        for ir in 0..2 {
            for iz in 0..2 {
                let (n, mv) = per
                    .iter()
                    .filter_map(|b| b.cell(ir, iz))
                    .fold((0, 0.0), |(n, mv), c| (n + c.n, mv + c.mass * c.mean[0]));
                let c = whole.cell(ir, iz).unwrap();
                assert_eq!(n, c.n);
                assert!((mv / c.mass - c.mean[0]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn held_frames_and_cells_bin_as_the_plan() {
        let s = ring(1000);
        let (r, z) = (
            Axis::new(1.0, 2.0, 4, false).unwrap(),
            Some(Axis::new(-0.2, 0.2, 2, false).unwrap()),
        );
        let q = [("vR", col("vR"))];
        let lf = frame(&s, Origin::default(), &["vR"]).unwrap();
        let plan = bin(lf, r, z, &q, Weight::Mass).unwrap();
        let held = Frame::new(&s, Origin::default(), &["vR", "theta"])
            .unwrap()
            .held()
            .unwrap();
        let cells = with_cells(held.select(&["vR"]).unwrap(), r, z)
            .collect()
            .unwrap()
            .lazy();
        let b = Whole
            .bin_held_means(cells, r, z, &q, &["vR"], Weight::Mass)
            .unwrap();
        assert_eq!(b.cells, plan.cells);
        // R = 1 + (i + 1/2)/1000 and z = ±0.1 by parity: 125 per cell.
        assert!(b.cells.iter().all(|c| c.as_ref().unwrap().n == 125));
        let bare = Frame::available(&s.project(&[]).unwrap(), Origin::default(), &["vR"]);
        let e = bare.unwrap().select(&["vR"]).err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("the snapshot has no column `vx`")
        );
    }

    fn moments(x: &[f64], w: &[f64]) -> Moments {
        let sw: f64 = w.iter().sum();
        let mean = x.iter().zip(w).map(|(x, w)| w * x).sum::<f64>() / sw;
        Moments {
            w: sw,
            w2: w.iter().map(|w| w * w).sum(),
            mean,
            s: x.iter()
                .zip(w)
                .map(|(x, w)| w * w * (x - mean).powi(2))
                .sum(),
            t: x.iter().zip(w).map(|(x, w)| w * w * (x - mean)).sum(),
        }
    }

    #[test]
    fn merged_slices_equal_one_pass() {
        // Values with a large mean and a small scatter (like v_theta).
        let x: Vec<f64> = (0..1000)
            .map(|i| 1.0 + 1e-6 * ((i * 37 % 101) as f64))
            .collect();
        let w: Vec<f64> = (0..1000).map(|i| 1.0 + (i % 7) as f64).collect();
        let whole = moments(&x, &w);
        let merged = moments(&x[..300], &w[..300]).merge(moments(&x[300..], &w[300..]));
        assert!((merged.mean - whole.mean).abs() < 1e-15);
        assert!(
            (merged.s / whole.s - 1.0).abs() < 1e-9,
            "{} vs {}",
            merged.s,
            whole.s
        );
        assert!((merged.w2 - whole.w2).abs() < 1e-9);
        assert!(Moments::default().merge(whole).mean == whole.mean);
    }

    #[test]
    fn sums_of_parts_merged_equal_one_binning() {
        // Three parts of uneven length (one empty), as processes would hold
        // them; the whole binned in one call is the truth.
        let n = 5000;
        let lf = frame(&ring(n), Origin::default(), &["vR"]).unwrap();
        let r = Axis::new(1.0, 2.0, 7, false).unwrap();
        let z = Some(Axis::new(-0.2, 0.2, 2, false).unwrap());
        let q = [("vR", col("vR"))];
        let whole = bin(lf.clone(), r, z, &q, Weight::Mass).unwrap();
        let part = |lo: usize, hi: usize| {
            sums(
                &lf.clone().slice(lo as i64, (hi - lo) as IdxSize),
                r,
                z,
                Keys::Sectors(1),
                &q,
                &[true],
                Weight::Mass,
            )
            .unwrap()
        };
        let mut all = part(0, 1234);
        for p in [part(1234, 1234), part(1234, n)] {
            all.merge(&p).unwrap();
        }
        let merged = all.clone().into_cells().unwrap();
        for (a, b) in merged.iter().zip(&whole.cells) {
            let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
            assert_eq!(a.n, b.n);
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs();
            assert!(close(a.mass, b.mass) && close(a.mass2, b.mass2));
            assert!(
                close(a.mean[0], b.mean[0]),
                "{} vs {}",
                a.mean[0],
                b.mean[0]
            );
            assert!(close(a.err[0], b.err[0]), "{} vs {}", a.err[0], b.err[0]);
        }
        let other = sums(
            &lf,
            Axis::new(1.0, 2.0, 8, false).unwrap(),
            z,
            Keys::Sectors(1),
            &q,
            &[true],
            Weight::Mass,
        );
        assert!(all.clone().merge(&other.unwrap()).is_err());
        let empty = sums(
            &lf.slice(0, 0),
            r,
            z,
            Keys::Sectors(1),
            &q,
            &[true],
            Weight::Mass,
        )
        .unwrap();
        let e = empty.into_cells().unwrap_err().to_string();
        assert!(e.contains("14 bins for 0 particles"), "{e}");
    }

    #[test]
    fn disc_extent_is_the_two_tail_ranks() {
        let r: Vec<f64> = (0..2000).map(|i| ((i * 7919) % 2000) as f64).collect();
        let (lo, hi) = DiscExtent::tail_ranks(r.len()).unwrap();
        assert_eq!((lo, hi), (4, 1995));
        let d = DiscExtent::of(r).unwrap();
        assert_eq!((d.r_lo, d.r_hi), (4.0, 1995.0));
        assert_eq!(DiscExtent::tail_ranks(1), None);
    }

    #[test]
    fn centres_parse_and_resolve() {
        assert_eq!(
            "1,2,3".parse::<Centre>().unwrap(),
            Centre::Point([1.0, 2.0, 3.0])
        );
        assert!("1,2".parse::<Centre>().is_err());
        let s = ring(4);
        assert!(Centre::Sink.resolve(&s).is_err());
        assert_eq!(Centre::Auto.resolve(&s).unwrap(), Origin::default());
        let c = Centre::Com.resolve(&s).unwrap();
        assert!(c.pos[2].abs() < 1e-15);
    }

    #[test]
    fn a_radial_range_whose_annuli_overflow_is_refused_in_short_form() {
        let spec = |rmax| RSpec {
            rmin: Some(0.2),
            rmax: Some(rmax),
            bins: 40,
            log: false,
            exact: false,
        };
        let e = spec(1e300).axis_over(None).unwrap_err().to_string();
        assert!(e.contains("R = 1e300") && e.contains("overflows"), "{e}");
        // 1e150^2 = 1e300 is finite: the range is a legal (if empty) one.
        assert_eq!(spec(1e150).axis_over(None).unwrap().hi, 1e150);
        let e = spec(f64::INFINITY).axis_over(None).unwrap_err().to_string();
        assert!(e.contains("[0.2, inf) is empty or not finite"), "{e}");
        let e = Axis::annulus(1e300, 0.2).unwrap_err().to_string();
        assert_eq!(
            e,
            "annulus R = 1e300 ± 0.1: f64 cannot tell its edges apart at that radius"
        );
        let e = Axis::annulus(2.0, 10.0).unwrap_err().to_string();
        assert!(e.ends_with("need 0 < dR < 2R"), "{e}");
        assert_eq!(
            Axis::annulus(2.0, 0.2).unwrap(),
            Axis::around(2.0, 0.2).unwrap()
        );
        assert_eq!(shown_to(1e149, 4), "1.0000e149");
        assert_eq!(shown_to(0.20326, 4), "0.2033");
    }
}
