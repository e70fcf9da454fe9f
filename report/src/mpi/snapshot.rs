//! One snapshot split between the ranks of an MPI job: each rank reads a
//! contiguous range of its particles ([`Mpi::read_part`], never the whole
//! file), and the diagnostics, written against
//! [`discdiag_analysis::grid::Particles`], reduce their partial sums: every
//! rank bins its own particles on the axes of the whole snapshot, rank 0
//! merges the sums in rank order (so in particle order) and sends the
//! merged sums to every rank, which makes the same table from them; the
//! centre of mass is an all-reduced sum. The numbers equal those of one
//! process to round-off: the same sums, added in another order (the radial
//! range of the disc is selected exactly across ranks).

use std::path::Path;

use discdiag_analysis as analysis;
use discdiag_analysis::Snapshot;
use discdiag_analysis::grid::{BinSums, DiscExtent, Particles};
use discdiag_analysis::io::{self, ReadOptions};
use discdiag_analysis::meta::{Accreted, SourceFormat};
use mpi::collective::SystemOperation;
use mpi::traits::*;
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
    /// Reads this rank's part of the snapshot at `path` (the `rank`-th of
    /// `size` contiguous ranges of its particles, whole binning slices
    /// each) from an HDF5 file (native, phantom2hdf5, GADGET or SWIFT: a
    /// hyperslab of each dataset), a Parquet or Arrow IPC file or a Phantom
    /// dump, or every rank's one error. The particles a Phantom dump or its
    /// phantom2hdf5 conversion keeps as accreted (h <= 0) are summed over
    /// the ranks ([`Mpi::accreted`]), so that the part's header and
    /// particle count are those of the whole snapshot.
    pub fn read_part(&self, path: &Path, opts: &ReadOptions) -> Result<Part> {
        let read = || -> Result<(Part, SourceFormat)> {
            let format = match opts.format {
                Some(f) => f,
                None => io::detect::detect(path)?,
            };
            let (snap, first, n) = io::read_part(path, opts, format, self.rank(), self.size())?
                .ok_or_else(|| Error::Input {
                    path: path.to_path_buf(),
                    what: format!(
                        "a {} snapshot: only HDF5 (native, phantom2hdf5, GADGET, SWIFT), Parquet, Arrow IPC and Phantom snapshots are split between MPI ranks (`discdiag convert` makes a native one)",
                        format.name()
                    ),
                })?;
            Ok((Part { snap, first, n }, format))
        };
        let (mut part, format) = self.agree(read())?;
        if matches!(format, SourceFormat::Phantom | SourceFormat::PhantomHdf5) {
            part.n = self.count(part.snap.len() as u64) as usize;
            let whole = self.accreted(&part.snap.meta.accreted);
            part.snap.meta.accreted = whole;
        }
        // A dump whose particles were all accreted is kept, as one process
        // keeps it: its header still holds the accreted mass.
        if part.n == 0 && part.snap.meta.accreted.count == 0 {
            return Err(Error::Input {
                path: path.to_path_buf(),
                what: "no particles".into(),
            });
        }
        Ok(part)
    }

    /// The accreted totals of the whole snapshot from those of each rank's
    /// part: the counts and the sums of mass, momentum and angular
    /// momentum over the ranks, on every rank.
    fn accreted(&self, mine: &Accreted) -> Accreted {
        let mut v = vec![mine.mass];
        v.extend(mine.momentum);
        v.extend(mine.angular_momentum);
        let total = self.summed(&v);
        Accreted {
            count: self.count(mine.count),
            mass: total[0],
            momentum: [total[1], total[2], total[3]],
            angular_momentum: [total[4], total[5], total[6]],
        }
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
            if self.count(below as u64) > k as u64 {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        f64::from_bits(lo)
    }

    /// The sums over the ranks of each rank's `v` (of one length on every
    /// rank), reduced on rank 0 and broadcast, so that every rank holds the
    /// same bits.
    fn summed(&self, v: &[f64]) -> Vec<f64> {
        let root = self.world.process_at_rank(0);
        let mut total = vec![0.0; v.len()];
        if self.is_root() {
            root.reduce_into_root(v, &mut total[..], SystemOperation::sum());
        } else {
            root.reduce_into(v, SystemOperation::sum());
        }
        root.broadcast_into(&mut total[..]);
        total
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

/// The ranks' parts of one snapshot: every reduction is collective, each
/// rank's outcome agreed first ([`Mpi::agree`]) so that an error on one
/// rank is the error of all.
impl Particles for Mpi {
    fn total(&self, n: analysis::Result<usize>) -> analysis::Result<usize> {
        let n = self.agreed(n)?;
        Ok(self.count(n as u64) as usize)
    }

    /// Reduced on rank 0 and broadcast, so that every rank holds the same
    /// bits (a solve that iterates on the sums takes the same steps on
    /// every rank).
    fn sum(&self, v: analysis::Result<Vec<f64>>) -> analysis::Result<Vec<f64>> {
        let v = self.agreed(v)?;
        Ok(self.summed(&v))
    }

    fn reduce(&self, sums: analysis::Result<BinSums>) -> analysis::Result<BinSums> {
        let mine = self.agreed(sums)?;
        self.merged(mine).map_err(into_analysis)
    }

    fn span(
        &self,
        span: analysis::Result<Option<(f64, f64)>>,
    ) -> analysis::Result<Option<(f64, f64)>> {
        let (lo, hi) = self
            .agreed(span)?
            .unwrap_or((f64::INFINITY, f64::NEG_INFINITY));
        let (mut min, mut max) = (0.0, 0.0);
        self.world
            .all_reduce_into(&lo, &mut min, SystemOperation::min());
        self.world
            .all_reduce_into(&hi, &mut max, SystemOperation::max());
        Ok((min <= max).then_some((min, max)))
    }

    /// The two tail radii of [`DiscExtent`] selected exactly across the
    /// ranks ([`Mpi::select`]), each rank's radii sorted once.
    fn extent(&self, radii: analysis::Result<Vec<f64>>) -> analysis::Result<Option<DiscExtent>> {
        let mut radii = self.agreed(radii)?;
        radii.par_sort_unstable_by(f64::total_cmp);
        let n = self.count(radii.len() as u64) as usize;
        Ok(DiscExtent::tail_ranks(n).and_then(|(lo, hi)| {
            let (r_lo, r_hi) = (self.select(&radii, lo), self.select(&radii, hi));
            (r_hi > r_lo).then_some(DiscExtent { r_lo, r_hi, n })
        }))
    }

    /// Each rank's values sorted once, then selected exactly.
    fn nth(&self, values: analysis::Result<Vec<f64>>, k: usize) -> analysis::Result<f64> {
        let mut values = self.agreed(values)?;
        values.par_sort_unstable_by(f64::total_cmp);
        let n = self.count(values.len() as u64) as usize;
        if k >= n {
            return Err(analysis::Error::Diagnostic(format!(
                "value {k} of {n} asked for"
            )));
        }
        Ok(self.select(&values, k))
    }
}

impl Mpi {
    /// `r` on every rank if it is `Ok` on every rank, as [`Mpi::agree`],
    /// for the outcomes of the analysis crate.
    fn agreed<T>(&self, r: analysis::Result<T>) -> analysis::Result<T> {
        self.agree(r.map_err(Error::from)).map_err(into_analysis)
    }
}

/// An error of this crate as one of the analysis crate (the one it wraps,
/// or its line).
fn into_analysis(e: Error) -> analysis::Error {
    match e {
        Error::Analysis(e) => e,
        e => analysis::Error::Diagnostic(e.to_string()),
    }
}
