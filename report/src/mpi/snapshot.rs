//! One snapshot split between the ranks of an MPI job: each rank reads a
//! contiguous range of its particles ([`Mpi::read_part`], never the whole
//! file) and a binned diagnostic reduces its partial sums: every rank bins
//! its own particles on the axes of the whole snapshot, rank 0 merges the
//! sums in rank order (so in particle order) and sends the merged sums to
//! every rank, which makes the same table from them. The numbers equal
//! those of one process to round-off: the same sums, added in another
//! order (the radial range of the disc is selected exactly across ranks).
//!
//! Done so far: Sigma(R) (Eq. 14), from native HDF5 snapshots, about a
//! centre that needs no particle sums (a point, the sink, or auto).

use std::path::Path;

use discdiag_analysis::Snapshot;
use discdiag_analysis::global::sigma::{self, SigmaProfile};
use discdiag_analysis::grid::{self, Axis, BinSums, Centre, DiscExtent, Origin, RSpec};
use discdiag_analysis::io::{self, ReadOptions};
use discdiag_analysis::meta::SourceFormat;
use rayon::prelude::*;

use super::{Mpi, decode};
use crate::error::{Error, Result};
use crate::series::Outcome;

/// This rank's part of a snapshot split between the ranks.
pub struct Part {
    /// Its particles, with the snapshot's whole header.
    pub snap: Snapshot,
    /// The index in the file of its first particle.
    pub first: usize,
    /// The particles of the whole snapshot.
    pub n: usize,
}

impl Mpi {
    /// Reads this rank's part of the native HDF5 snapshot at `path` (the
    /// `rank`-th of `size` contiguous ranges of its particles, whole
    /// binning slices each), or every rank's one error.
    pub fn read_part(&self, path: &Path, opts: &ReadOptions) -> Result<Part> {
        let read = || -> Result<Part> {
            let format = match opts.format {
                Some(f) => f,
                None => io::detect::detect(path)?,
            };
            if format != SourceFormat::Native {
                return Err(Error::Input {
                    path: path.to_path_buf(),
                    what: format!(
                        "a {} snapshot: only native HDF5 snapshots are split between MPI ranks (`discdiag convert` makes one)",
                        format.name()
                    ),
                });
            }
            let (snap, first, n) = io::native::read_part(path, opts, self.rank(), self.size())?;
            if n == 0 {
                return Err(Error::Input {
                    path: path.to_path_buf(),
                    what: "no particles".into(),
                });
            }
            Ok(Part { snap, first, n })
        };
        self.agree(read())
    }

    /// Sigma(R) (Eq. 14) of the snapshot whose parts the ranks hold, on
    /// every rank: [`sigma::sigma`] of the whole snapshot, to round-off.
    pub fn sigma(&self, part: &Part, p: &sigma::Params) -> Result<SigmaProfile> {
        let origin = self.origin(part, p.centre)?;
        let axis = self.axis(part, origin, &p.r)?;
        let sums = self.agree(sigma::sums(&part.snap, origin, axis).map_err(Error::from))?;
        let all = self.merged(sums)?;
        Ok(sigma::profile(
            part.snap.meta.time,
            &all.binned()?,
            p.fit_p,
        )?)
    }

    /// The centre, which must not need sums over the particles.
    fn origin(&self, part: &Part, centre: Centre) -> Result<Origin> {
        if centre == Centre::Com {
            return Err(Error::Request(
                "--centre com: the centre of mass is not reduced across MPI ranks; give the centre as X,Y,Z, or sink".into(),
            ));
        }
        Ok(centre.resolve(&part.snap)?)
    }

    /// The radial axis of `r` for the whole snapshot: a missing edge from
    /// the extent of the disc ([`DiscExtent`]), its two radii selected
    /// exactly across the ranks.
    fn axis(&self, part: &Part, origin: Origin, r: &RSpec) -> Result<Axis> {
        if !r.needs_extent() {
            return Ok(r.axis_over(None)?);
        }
        let mut radii = self.agree(
            grid::frame(&part.snap, origin, &[])
                .and_then(|lf| grid::frame_radii(&lf))
                .map_err(Error::from),
        )?;
        radii.par_sort_unstable_by(f64::total_cmp);
        let n = self.sum(radii.len() as u64) as usize;
        let extent = DiscExtent::tail_ranks(n).and_then(|(lo, hi)| {
            let (r_lo, r_hi) = (self.select(&radii, lo), self.select(&radii, hi));
            (r_hi > r_lo).then_some(DiscExtent { r_lo, r_hi, n })
        });
        Ok(r.axis_over(extent)?)
    }

    /// The value of rank `k` (0-based, increasing) among the non-negative
    /// `values` of every rank, each rank's sorted: a bisection over the
    /// bit patterns of f64 (in the order of the values for non-negative
    /// numbers), each step a sum across the ranks of the counts at or
    /// below its middle, found by binary search in the sorted values.
    fn select(&self, values: &[f64], k: usize) -> f64 {
        let (mut lo, mut hi) = (0u64, f64::INFINITY.to_bits());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let x = f64::from_bits(mid);
            let below = values.partition_point(|&v| v <= x);
            if self.sum(below as u64) > k as u64 {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        f64::from_bits(lo)
    }

    /// The sums of every rank merged in rank order, on every rank.
    fn merged(&self, mine: BinSums) -> Result<BinSums> {
        let all: Outcome<BinSums> = if self.is_root() {
            let sent: Vec<Vec<u8>> = (1..self.size()).map(|r| self.receive(r)).collect();
            let mut all = mine;
            let merged = sent.iter().try_for_each(|bytes| {
                let theirs: BinSums = decode(bytes)?;
                all.merge(&theirs).map_err(Error::from)
            });
            let all = merged.map(|()| all).map_err(|e| e.to_string());
            self.broadcast(&all)?;
            all
        } else {
            self.send_root(&mine)?;
            self.broadcasted()?
        };
        all.map_err(Error::Request)
    }
}
