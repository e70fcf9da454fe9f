//! `discdiag report` across the ranks of an MPI job: the snapshots of a
//! series are split between the ranks and rank 0 reduces what each
//! measured into the one report.
//!
//! Rank 0 reads the first snapshot, which fixes the radial bins of the
//! whole series, and goes on alone up to the first averaged snapshot, on
//! which the D_T tracker selects its particles; it sends the bins and the
//! tracker to every rank. The remaining snapshots are split in contiguous
//! blocks, one per rank, rank 0's the last (so that it holds the last
//! snapshot for the global diagnostics). Each rank measures its block as the
//! single process does (a [`series::Step`] per snapshot, and what the
//! tracker takes from it, [`Sighting`]) and sends the blocks to rank 0,
//! which takes them in, in time order, through the same pass as the single
//! process. The time averages, standard deviations, D_T and the summary are
//! therefore made from the same numbers in the same order: the report
//! equals the single-process one bit for bit, whatever the number of ranks.
//!
//! Rank 0 writes every output; the other ranks write nothing. An error on
//! any rank reaches rank 0, which names it in one line; every rank then
//! exits non-zero.
//!
//! The per-snapshot outputs of `--each` are made by the process that reads
//! each snapshot and are not sent between ranks: with more than one rank,
//! `--each` is refused.

use std::cell::Cell;
use std::ops::Range;
use std::path::{Path, PathBuf};

use discdiag_analysis::Snapshot;
use discdiag_analysis::grid::DiscExtent;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{Mpi, decode};
use crate::error::{Error, Result};
use crate::params::Params;
use crate::progress::Progress;
use crate::series::{
    self, Done, Global, Outcome, Pass, RunIdentity, Series, Sighting, Source, Step, Track,
};
use crate::summary::Summary;

/// What rank 0 sends every rank once it has taken in the first averaged
/// snapshot: the first snapshot's index, run and disc extent, the index of
/// the first file left, the first snapshot's time and the D_T tracker.
type Head = (usize, RunIdentity, Option<DiscExtent>, usize, f64, Track);

/// What a rank made of one file of its block.
#[derive(Serialize, Deserialize)]
enum Item {
    /// Its step and what the tracker takes from it.
    Measured(Box<Step>, Sighting),
    /// Skipped with `skip_bad`, with the reason.
    Skipped(String),
}

/// The files `next..n` of `rank`'s block: contiguous blocks in rank order
/// 1, 2, .., size - 1, then rank 0's last, sizes differing by at most one.
fn block(next: usize, n: usize, rank: usize, size: usize) -> Range<usize> {
    let k = (rank + size - 1) % size;
    let len = n - next;
    let edge = |k: usize| next + len * k / size;
    edge(k)..edge(k + 1)
}

/// The report on `files` into `out` with every rank of `mpi` measuring a
/// part of the series: the summary on rank 0, `None` on the others.
/// `files` is rank 0's list of the snapshots (the others take it from
/// rank 0), or why there is none.
pub fn report(
    mpi: &Mpi,
    files: Outcome<Vec<PathBuf>>,
    out: &Path,
    p: &Params,
    progress: &dyn Progress,
) -> Result<Option<Summary>> {
    if mpi.size() == 1 {
        let files = files.map_err(Error::Request)?;
        return crate::report::report(&files, out, p, progress).map(Some);
    }
    if p.each {
        return Err(Error::Request(format!(
            "--each: the per-snapshot outputs are not gathered across MPI ranks; run it with one rank, not {}",
            mpi.size()
        )));
    }
    if !mpi.is_root() {
        let files: Outcome<Vec<PathBuf>> = mpi.broadcasted()?;
        return match files {
            Ok(files) => worker(mpi, &files, p).map(|()| None),
            Err(_) => Err(Error::Request("no snapshots on rank 0".into())),
        };
    }
    mpi.broadcast(&files)?;
    let files = files.map_err(Error::Request)?;
    let started = Cell::new(false);
    let made = crate::report::report_with(&files, out, p, progress, |each| {
        started.set(true);
        root(mpi, &files, p, progress, each)
    });
    if !started.get() {
        let why = made.as_ref().err().map_or(String::new(), |e| e.to_string());
        mpi.broadcast(&Err::<(), String>(why))?;
    }
    mpi.broadcast(&made.as_ref().map(drop).map_err(|e| e.to_string()))?;
    made.map(Some)
}

/// Rank 0's pass: the head of the series alone, then the blocks of every
/// rank taken in, in order.
fn root(
    mpi: &Mpi,
    files: &[PathBuf],
    p: &Params,
    progress: &dyn Progress,
    each: &dyn Fn(&Global) -> Result<()>,
) -> Result<Series> {
    let first = match series::start(files, p, progress) {
        Ok(s) => s,
        Err(e) => {
            mpi.broadcast(&Err::<(), String>(e.to_string()))?;
            return Err(e);
        }
    };
    let (i0, run, pf) = (first.i0, &first.run, &first.p);
    let mut pass = Pass::new(pf, each, first.skipped, files.len());
    let next = match head(&mut pass, files, i0, first.snap, run, progress) {
        Ok(next) => next,
        Err(e) => {
            mpi.broadcast(&Err::<(), String>(e.to_string()))?;
            return Err(e);
        }
    };
    let t_first = pass.t_first.unwrap_or_default();
    mpi.broadcast(&Ok::<_, String>((
        i0,
        run,
        pf.disc,
        next,
        t_first,
        &pass.tracker,
    )))?;
    let range = block(next, files.len(), 0, mpi.size());
    let own = Block {
        files,
        range: range.clone(),
        p: pf,
        run,
        first: &files[i0],
        t_first,
    };
    let (own, last) = own.measure(&pass.tracker, true);
    // The blocks are taken in as they are received, one at a time (each
    // holds the tracked particles of its snapshots); after an error the
    // others are still received, so that no rank is left waiting to send.
    let mut failed = None;
    for r in 1..mpi.size() {
        let bytes = mpi.receive(r);
        if failed.is_none() {
            let range = block(next, files.len(), r, mpi.size());
            failed = decode(&bytes)
                .and_then(|items| take_in(&mut pass, &files[range], items, progress))
                .err();
        }
    }
    if let Some(e) = failed {
        return Err(e);
    }
    take_in(&mut pass, &files[range], own, progress)?;
    if let Some((snap, path)) = last {
        pass.keep_last(snap, &path);
    }
    pass.finish(progress)
}

/// Takes in, in order, what a rank made of each of `files`.
fn take_in(
    pass: &mut Pass,
    files: &[PathBuf],
    items: Vec<Outcome<Item>>,
    progress: &dyn Progress,
) -> Result<()> {
    for (path, item) in files.iter().zip(items) {
        progress.step();
        let done = match item.map_err(Error::Request)? {
            Item::Measured(step, seen) => Done::Read(Source::There(seen), step, None),
            Item::Skipped(why) => Done::Skipped(why),
        };
        pass.absorb(path, done)?;
    }
    Ok(())
}

/// Rank 0 takes in the first snapshot and the files after it up to the
/// first averaged one; returns the index of the first file left.
fn head(
    pass: &mut Pass,
    files: &[PathBuf],
    i0: usize,
    snap: Snapshot,
    run: &RunIdentity,
    progress: &dyn Progress,
) -> Result<usize> {
    let p = pass.params();
    let first = &files[i0];
    let (step, g) = series::measure(&snap, first, p);
    pass.absorb(
        first,
        Done::Read(Source::Here(Box::new(snap)), Box::new(step), g),
    )?;
    let mut next = i0 + 1;
    while !pass.averaged_any() && next < files.len() {
        let path = &files[next];
        let done = match series::read_and_measure(path, p, run, first, progress)? {
            Ok(snap) => {
                let (step, g) = series::measure(&snap, path, p);
                Done::Read(Source::Here(Box::new(snap)), Box::new(step), g)
            }
            Err(why) => Done::Skipped(why),
        };
        progress.step();
        pass.absorb(path, done)?;
        next += 1;
    }
    Ok(next)
}

/// A rank other than 0: measures its block and sends it to rank 0.
fn worker(mpi: &Mpi, files: &[PathBuf], p: &Params) -> Result<()> {
    let head: Outcome<Head> = mpi.broadcasted()?;
    if let Ok((i0, run, disc, next, t_first, tracker)) = head {
        let b = Block {
            files,
            range: block(next, files.len(), mpi.rank(), mpi.size()),
            p: &p.fit_to(disc),
            run: &run,
            first: &files[i0],
            t_first,
        };
        let (items, _) = b.measure(&tracker, false);
        mpi.send_root(&items)?;
    }
    let status: Outcome<()> = mpi.broadcasted()?;
    status.map_err(|_| Error::Request("the report failed on rank 0".into()))
}

/// One rank's block of the series.
struct Block<'a> {
    files: &'a [PathBuf],
    range: Range<usize>,
    /// The parameters fitted to the first snapshot.
    p: &'a Params,
    /// The run of the first snapshot, `first`, and its time.
    run: &'a RunIdentity,
    first: &'a Path,
    t_first: f64,
}

impl Block<'_> {
    /// Measures the files in order, a window of them in parallel as in the
    /// single process, up to the first error, with what `tracker` takes
    /// from each; returns what was made of each and, with `keep`, the
    /// last snapshot read.
    fn measure(
        &self,
        tracker: &Track,
        keep: bool,
    ) -> (Vec<Outcome<Item>>, Option<(Snapshot, PathBuf)>) {
        let (p, quiet) = (self.p, crate::progress::Quiet);
        let mut items = Vec::with_capacity(self.range.len());
        let mut last = None;
        let window = rayon::current_num_threads().clamp(1, series::MAX_WINDOW);
        for chunk in self.files[self.range.clone()].chunks(window) {
            let done: Vec<(Outcome<Item>, Option<Snapshot>)> = chunk
                .par_iter()
                .map(
                    |path| match series::read_and_measure(path, p, self.run, self.first, &quiet) {
                        Ok(Ok(snap)) => {
                            let (step, _) = series::measure(&snap, path, p);
                            let seen = Sighting::of(tracker, &snap, p, self.t_first);
                            let item = Ok(Item::Measured(Box::new(step), seen));
                            (item, keep.then_some(snap))
                        }
                        Ok(Err(why)) => (Ok(Item::Skipped(why)), None),
                        Err(e) => (Err(e.to_string()), None),
                    },
                )
                .collect();
            for (path, (item, snap)) in chunk.iter().zip(done) {
                let failed = item.is_err();
                items.push(item);
                if let Some(snap) = snap {
                    last = Some((snap, path.clone()));
                }
                if failed {
                    return (items, last);
                }
            }
        }
        (items, last)
    }
}
