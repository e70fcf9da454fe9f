//! Hydrodynamic accelerations (Eq. 1: pressure with grad-h, plus the
//! artificial viscosity of Eqs. 4-6) of the particles near a [`Ring`], for
//! snapshots that hold no `ax ay az`, computed with the simulator's density
//! iteration ([`discdiag_sim::density::solve_listed`], Eq. 3) and force
//! loop ([`discdiag_sim::forces::hydro_pair_forces`]) over the simulator's
//! neighbour lists.
//!
//! Only the particles that matter are used, each set selected by its
//! distance `d` to the ring circle: the targets, the ring's particles within
//! `L = 2 h_p` of the circle (`h_p` the largest `h` of the ring points, so
//! that every particle inside a point's kernel is one), and the particles
//! they interact with, `|x_i - x_j| < 2 max(h_i, h_j)` for the solved `h`.
//! The densities are solved on a torus of particles about the ring, grown
//! until it holds every neighbour each solve needs (Eq. 3 sums over the
//! particles within `2h` of each), in two stages: the targets first, whose
//! neighbours lie within their own support; then the candidate partners,
//! `d_j < L + 2 max(h_t, s h_j)` with `h_t` the largest solved target `h`
//! and `s` a margin on the snapshot's `h_j`, grown to the partners' largest
//! ratio of solved to snapshot `h` until none exceeds it (a snapshot's `h`
//! may be off the Eq. 3 ones, written by another code or before the last
//! density update). A candidate farther from the ring than
//! `L + 2 h_t` meets no target when its solved `h` is below
//! `(d_j - L) / 2`, and that is proven without solving it: the Eq. 3 sum
//! over any subset of the particles is below the whole one, so a trial `h`
//! at which the subset's density already exceeds `eta^3 m / h^3` bounds
//! the solution from above. Such candidates add no term and are left out,
//! so that the outlying particles of large `h` far above the disc, whose
//! neighbour spheres would span the disc, cost nothing. The star's pull is
//! radial about the centre and adds nothing to `a_theta`; it is left out.

use discdiag_sim::density::{self, CACHE_FACTOR, DensityParams, DensitySolution};
use discdiag_sim::forces::{FluidParticle, PairForces, hydro_pair_forces};
use discdiag_sim::kernel::SUPPORT;
use discdiag_sim::neighbours::{KdTree, NeighbourLists, PeriodicBox};
use discdiag_sim::viscosity::ArtificialViscosity;
use rayon::prelude::*;

use super::ring::{Ring, distances};
use crate::error::{Error, Result};
use crate::meta::{LocallyIsothermal, RadiusGeometry};
use crate::snapshot::Snapshot;

/// Margin on the snapshot's `h` in the selections, for `h` that the Eq. 3
/// solution changes a little (and on the largest ratio of solved to
/// snapshot `h` when the solution changes them more).
const SAFETY: f64 = 1.25;

/// Particles per batch of neighbour lists in a density solve: enough to
/// keep both cores busy, few enough that the lists stay in cache-sized
/// memory reused from batch to batch.
const LIST_BATCH: usize = 4096;

fn sim_error(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Diagnostic(format!("accelerations from the force routine: {what}: {e}"))
}

/// The solved `h` of a candidate partner proven apart from the targets may
/// exceed the bound the proof gives by this factor: a hundred times the
/// solver's relative tolerance on `h` (1e-4), by which its converged `h`
/// can lie off the root of Eq. 3.
const SOLVED_MARGIN: f64 = 1.01;

/// The largest value of `column` over `rows` (snapshot rows), 0 for none.
fn max_at(column: &[f64], rows: &[usize]) -> f64 {
    rows.iter().map(|&i| column[i]).fold(0.0, f64::max)
}

/// The positions of the rows `sub` within the ascending rows `all`, which
/// hold every one of them.
fn positions_in(all: &[usize], sub: &[usize]) -> Vec<usize> {
    sub.iter()
        .map(|r| all.binary_search(r).unwrap_or_default())
        .collect()
}

/// The particle columns the density solves read, by snapshot row, and
/// each particle's distance to the ring circle.
struct Columns<'a> {
    pos: &'a (dyn Fn(usize) -> [f64; 3] + Sync),
    m: &'a [f64],
    h: &'a [f64],
    dist: &'a [f64],
}

/// The snapshot rows closer than `radius` to the ring circle, ascending.
fn rows_within(dist: &[f64], radius: f64) -> Vec<usize> {
    (0..dist.len())
        .into_par_iter()
        .filter(|&i| dist[i] < radius)
        .collect()
}

/// The particles closer than `radius` to the ring circle, with a neighbour
/// tree over them and the Eq. 3 solutions found on it so far.
struct Torus {
    radius: f64,
    /// Snapshot rows, ascending.
    rows: Vec<usize>,
    pos: Vec<[f64; 3]>,
    masses: Vec<f64>,
    h: Vec<f64>,
    tree: KdTree,
    /// Whether it holds every particle of the snapshot.
    whole: bool,
    /// The Eq. 3 solution of each particle solved on this tree, by
    /// position in `rows`: a solve depends on the tree alone, so a particle
    /// is solved once however many solves ask for it.
    solved: Vec<Option<DensitySolution>>,
}

/// What the Eq. 3 sums over a [`Torus`] prove about whether a candidate
/// partner can meet a target.
enum Apart {
    /// Its solved `h` is too small to reach any target.
    Proven,
    /// It may meet a target: closer than the targets' support, or with
    /// every neighbour of the trial `h` in the torus and no bound found.
    Possible,
    /// The torus misses some of its neighbours and no bound was found.
    Unknown,
}

impl Torus {
    fn new(cols: &Columns, radius: f64) -> Result<Torus> {
        let rows = rows_within(cols.dist, radius);
        let pos: Vec<[f64; 3]> = rows.par_iter().map(|&i| (cols.pos)(i)).collect();
        let masses: Vec<f64> = rows.par_iter().map(|&i| cols.m[i]).collect();
        let h: Vec<f64> = rows.par_iter().map(|&i| cols.h[i]).collect();
        let tree =
            KdTree::build(&pos, &h, PeriodicBox::open()).map_err(|e| sim_error("tree", e))?;
        let whole = rows.len() == cols.dist.len();
        let solved = vec![None; rows.len()];
        Ok(Torus {
            radius,
            rows,
            pos,
            masses,
            h,
            tree,
            whole,
            solved,
        })
    }

    /// The radius that holds the neighbours of `rows` (snapshot rows)
    /// within the support of their snapshot `h`, with the margin [`SAFETY`].
    fn radius_for(cols: &Columns, rows: &[usize]) -> f64 {
        max_at(cols.dist, rows) + SAFETY * SUPPORT * max_at(cols.h, rows)
    }

    /// Whether it holds every particle closer than `r` to one at distance
    /// `d` from the ring.
    fn holds(&self, d: f64, r: f64) -> bool {
        self.whole || d + r <= self.radius
    }

    /// The Eq. 3 solutions of `rows` (snapshot rows), the torus grown first
    /// until it holds the neighbours within the support of the snapshot's
    /// `h` (with the margin [`SAFETY`]) and of the solved `h` of every one.
    fn solve(
        &mut self,
        cols: &Columns,
        rows: &[usize],
        params: &DensityParams,
    ) -> Result<Vec<DensitySolution>> {
        let d_max = max_at(cols.dist, rows);
        let mut margin = SAFETY * SUPPORT * max_at(cols.h, rows);
        loop {
            if !self.holds(d_max, margin) {
                *self = Torus::new(cols, d_max + margin)?;
            }
            let index = positions_in(&self.rows, rows);
            self.solve_new(&index, params)?;
            let sol: Vec<DensitySolution> = index.iter().filter_map(|&k| self.solved[k]).collect();
            let h_max = sol.iter().map(|s| s.h).fold(0.0, f64::max);
            if self.holds(d_max, SUPPORT * h_max) {
                return Ok(sol);
            }
            margin = SAFETY * SUPPORT * h_max;
        }
    }

    /// Solves Eq. 3 for the particles at `index` (positions in `rows`) not
    /// solved on this tree yet, from their snapshot `h`, with neighbour
    /// lists of margin [`CACHE_FACTOR`] found by one walk per leaf of the
    /// tree (the solutions of a walk per particle, bit for bit). They are
    /// solved [`LIST_BATCH`] at a time in tree order, so that one leaf's
    /// particles share a walk and the lists' memory is reused.
    fn solve_new(&mut self, index: &[usize], params: &DensityParams) -> Result<()> {
        let mut wanted = vec![false; self.rows.len()];
        for &k in index {
            wanted[k] = self.solved[k].is_none();
        }
        let new: Vec<usize> = self
            .tree
            .order()
            .iter()
            .copied()
            .filter(|&k| wanted[k])
            .collect();
        let mut lists = NeighbourLists::default();
        for batch in new.chunks(LIST_BATCH) {
            lists.fill(&self.tree, &self.pos, &self.h, batch, CACHE_FACTOR);
            let sol = density::solve_listed(
                &self.tree,
                &lists,
                &self.pos,
                &self.masses,
                &self.h,
                batch,
                params,
            )
            .map_err(|e| sim_error("density (Eq. 3)", e))?;
            for (&k, s) in batch.iter().zip(sol) {
                self.solved[k] = Some(s);
            }
        }
        Ok(())
    }

    /// Whether the candidate partner `j` (a snapshot row) is proven apart
    /// from the targets, which lie within `reach` of the ring and whose
    /// solved `h` are at most `h_t`: its solved `h` must stay below
    /// `(d_j - reach) / 2`, proven by a trial `h` at which the torus's
    /// Eq. 3 density already exceeds `eta^3 m_j / h^3`. `rho h^3` grows
    /// with `h` (each `m W(r, h) h^3` does), so a proof at any trial is one
    /// at the bound: the trials (from the snapshot `h`, grown by [`SAFETY`]
    /// up to the bound) only keep the gathers small, the snapshot's `h`
    /// being near the solved one.
    fn apart(&self, cols: &Columns, j: usize, reach: f64, h_t: f64, eta: f64) -> Result<Apart> {
        let gap = cols.dist[j] - reach;
        if gap < SUPPORT * h_t {
            return Ok(Apart::Possible);
        }
        let top = gap / (SOLVED_MARGIN * SUPPORT);
        let x = (cols.pos)(j);
        let need = eta.powi(3) * cols.m[j];
        let mut trial = cols.h[j].min(top);
        loop {
            let s = density::sum_at(&self.tree, &self.masses, x, trial)
                .map_err(|e| sim_error("density (Eq. 3)", e))?;
            if s.rho * trial.powi(3) >= need {
                return Ok(Apart::Proven);
            }
            if trial >= top {
                return Ok(if self.holds(cols.dist[j], SUPPORT * top) {
                    Apart::Possible
                } else {
                    Apart::Unknown
                });
            }
            trial = (SAFETY * trial).min(top);
        }
    }
}

/// `(a_x, a_y)` of the hydrodynamic force of Eq. 1 on each particle near
/// the ring, in the order of [`Ring::rows`] (needs `vx vy vz`); zero for
/// the particles outside the kernel of every ring point, whose values no
/// interpolation on the ring reads.
pub fn near_ring(
    snap: &Snapshot,
    ring: &Ring,
    av: &ArtificialViscosity,
    eos: &LocallyIsothermal,
    eta: f64,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (x, y, z, m, h) = (
        snap.f64s("x")?,
        snap.f64s("y")?,
        snap.f64s("z")?,
        snap.f64s("m")?,
        snap.f64s("h")?,
    );
    let (vx, vy, vz) = (snap.f64s("vx")?, snap.f64s("vy")?, snap.f64s("vz")?);
    let dist = distances(snap, &ring.origin, ring.r, ring.z)?;
    let reach = SUPPORT * ring.h.iter().copied().fold(0.0, f64::max);
    let near: Vec<usize> = (0..ring.rows().len())
        .filter(|&k| dist[ring.rows()[k]] < reach)
        .collect();
    let targets: Vec<usize> = near.iter().map(|&k| ring.rows()[k]).collect();
    let params = DensityParams {
        eta,
        ..DensityParams::default()
    };
    let cols = Columns {
        pos: &|i: usize| [x[i], y[i], z[i]],
        m,
        h,
        dist: &dist,
    };
    // The targets first: their neighbours lie within their own support.
    let mut torus = Torus::new(&cols, Torus::radius_for(&cols, &targets))?;
    let sol_t = torus.solve(&cols, &targets, &params)?;
    let h_t = sol_t.iter().map(|s| s.h).fold(0.0, f64::max);
    // Then the partners: j meets a target i only if
    // |x_i - x_j| < 2 max(h_i, h_j), and |x_i - x_j| > d_j - reach. The
    // candidates are taken with the targets' solved h and their own
    // snapshot h times `safety`, which grows to the largest ratio of solved
    // to snapshot h among the partners until none exceeds it: a snapshot
    // whose h are off the Eq. 3 ones (another eta, a stale h) is off alike
    // for neighbouring particles.
    // A candidate's verdict does not depend on `safety`: the candidates
    // of a larger one are those of the smaller plus new ones, and only
    // those are judged.
    let mut safety = SAFETY;
    let mut decided = vec![false; dist.len()];
    for &i in &targets {
        decided[i] = true;
    }
    let mut partners = Vec::new();
    let (partners, sol_p) = loop {
        let mut open: Vec<usize> = (0..dist.len())
            .into_par_iter()
            .filter(|&j| !decided[j] && dist[j] < reach + SUPPORT * h_t.max(safety * h[j]))
            .collect();
        for &j in &open {
            decided[j] = true;
        }
        // The candidates that may meet a target, the torus doubled while
        // it misses neighbours of some undecided one.
        loop {
            let verdicts: Vec<Apart> = open
                .par_iter()
                .map(|&j| torus.apart(&cols, j, reach, h_t, eta))
                .collect::<Result<_>>()?;
            let mut unknown = Vec::new();
            for (&j, verdict) in open.iter().zip(verdicts) {
                match verdict {
                    Apart::Proven => {}
                    Apart::Possible => partners.push(j),
                    Apart::Unknown => unknown.push(j),
                }
            }
            if unknown.is_empty() {
                break;
            }
            open = unknown;
            torus = Torus::new(&cols, 2.0 * torus.radius)?;
        }
        partners.sort_unstable();
        let sol_p = torus.solve(&cols, &partners, &params)?;
        let ratio = partners
            .iter()
            .zip(&sol_p)
            .map(|(&j, s)| s.h / h[j])
            .fold(0.0, f64::max);
        if ratio <= safety {
            break (std::mem::take(&mut partners), sol_p);
        }
        safety = SAFETY * ratio;
    };
    let mut solved: Vec<(usize, DensitySolution)> = targets
        .iter()
        .copied()
        .zip(sol_t)
        .chain(partners.into_iter().zip(sol_p))
        .collect();
    solved.sort_unstable_by_key(|&(i, _)| i);
    let (force_rows, sol): (Vec<usize>, Vec<DensitySolution>) = solved.into_iter().unzip();
    let pos =
        |rows: &[usize]| -> Vec<[f64; 3]> { rows.iter().map(|&i| [x[i], y[i], z[i]]).collect() };
    let f_pos = pos(&force_rows);
    let f_h: Vec<f64> = sol.iter().map(|s| s.h).collect();
    let f_tree =
        KdTree::build(&f_pos, &f_h, PeriodicBox::open()).map_err(|e| sim_error("tree", e))?;
    let fluid: Vec<FluidParticle> = force_rows
        .iter()
        .zip(&sol)
        .map(|(&i, s)| {
            let rr = match eos.geometry() {
                RadiusGeometry::Cylindrical => x[i].hypot(y[i]),
                RadiusGeometry::Spherical => x[i].hypot(y[i]).hypot(z[i]),
            };
            FluidParticle::new(
                [x[i], y[i], z[i]],
                [vx[i], vy[i], vz[i]],
                m[i],
                s.h,
                s.rho,
                s.omega,
                eos.sound_speed_at_radius(rr),
            )
        })
        .collect();
    let f_targets = positions_in(&force_rows, &targets);
    let mut lists = NeighbourLists::default();
    lists.fill(&f_tree, &f_pos, &f_h, &f_targets, 1.0);
    let forces = hydro_pair_forces(&lists, &fluid, av, &f_targets, &mut PairForces::default())
        .map_err(|e| sim_error("forces (Eq. 1)", e))?;
    let (mut ax, mut ay) = (vec![0.0; ring.rows().len()], vec![0.0; ring.rows().len()]);
    for (&k, f) in near.iter().zip(&forces) {
        (ax[k], ay[k]) = (f.acc[0], f.acc[1]);
    }
    Ok((ax, ay))
}
