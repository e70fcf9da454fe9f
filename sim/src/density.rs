//! Density and smoothing length, solved together (Eq. 3 and Eq. A8):
//!
//! ```text
//! rho_a = sum_b m_b W(|r_a - r_b|, h_a),     h_a = eta (m_a / rho_a)^(1/3),  eta = 1.14
//! ```
//!
//! The pair is solved by Newton-Raphson on `f(h) = rho_sum(h) - m (eta/h)^3`,
//! safeguarded by a bracket: a Newton step that leaves the bracket is replaced
//! by bisection (or by doubling `h` while no upper bound is known). The
//! iteration stops when the Newton step is below `tolerance * h`; the returned
//! `h`, `rho` and `Omega` are all evaluated at the same `h`, so solving again
//! from the returned `h` returns it unchanged.
//!
//! The grad-h term is `Omega = 1 - (dh/drho) sum_b m_b dW/dh = 1 + h/(3 rho)
//! sum_b m_b dW/dh` (Springel & Hernquist 2002; Price 2012), used by the
//! momentum equation in [`crate::forces`].
//!
//! The same solver works on arbitrary points (Eq. A8, e.g. the ring of grid
//! points of the power spectrum diagnostic) as on particles.

use rayon::prelude::*;
use thiserror::Error;

use crate::kernel::{CubicSpline, SUPPORT};
use crate::lanes::Lanes;
use crate::neighbours::{KdTree, NeighbourLists, batch_len};

/// The gather radius is this factor above `2h`, so that a few Newton steps
/// that increase `h` reuse the cached neighbour list.
pub const CACHE_FACTOR: f64 = 1.08;

/// Parameters of the density / smoothing-length iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensityParams {
    /// `eta` of Eq. 3 (1.14 in the paper: about 50 neighbours in 3D).
    pub eta: f64,
    /// Convergence tolerance on `h`, relative (1e-4).
    pub tolerance: f64,
    /// Iterations before giving up with [`DensityError::NoConvergence`].
    pub max_iterations: usize,
}

impl Default for DensityParams {
    fn default() -> Self {
        DensityParams {
            eta: 1.14,
            tolerance: 1e-4,
            max_iterations: 100,
        }
    }
}

/// Errors of the density iteration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DensityError {
    /// The iteration did not converge for one particle or point.
    #[error(
        "density iteration did not converge for particle/point {index} at {position:?} \
         after {iterations} iterations (last h = {h:e})"
    )]
    NoConvergence {
        /// Index of the particle (or query point) in the caller's arrays.
        index: usize,
        /// Its position.
        position: [f64; 3],
        /// The last smoothing length tried.
        h: f64,
        /// Iterations done.
        iterations: usize,
    },
    /// An initial guess or mass that is not strictly positive and finite.
    #[error("particle/point {index}: initial h {h} and mass {mass} must be positive and finite")]
    BadInput {
        /// Index of the particle (or query point) in the caller's arrays.
        index: usize,
        /// The initial smoothing length given.
        h: f64,
        /// The mass given.
        mass: f64,
    },
    /// Parameters out of range.
    #[error("invalid density parameters: {0}")]
    BadParams(&'static str),
    /// A per-particle array whose length differs from the tree's.
    #[error("{what} has {len} entries, the tree holds {expected} particles")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Its length.
        len: usize,
        /// The number of particles in the tree.
        expected: usize,
    },
    /// Neighbour lists that are not those of the targets, whose margin
    /// is below [`CACHE_FACTOR`], or filled from other particles.
    #[error(
        "neighbour lists of {lists} targets for {targets} targets, or a margin below \
         {CACHE_FACTOR}, or filled from other particles"
    )]
    BadLists {
        /// Number of lists.
        lists: usize,
        /// Number of targets.
        targets: usize,
    },
    /// A target index beyond the particle arrays.
    #[error("target index {index} out of range for {len} particles")]
    BadTarget {
        /// The index given.
        index: usize,
        /// Number of particles.
        len: usize,
    },
}

/// Checks that each `(name, length)` matches the number of particles in `tree`.
fn check_lengths(tree: &KdTree, arrays: &[(&'static str, usize)]) -> Result<(), DensityError> {
    match arrays.iter().find(|(_, len)| *len != tree.len()) {
        Some(&(what, len)) => Err(DensityError::LengthMismatch {
            what,
            len,
            expected: tree.len(),
        }),
        None => Ok(()),
    }
}

/// The converged smoothing length, density and grad-h term at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensitySolution {
    /// Smoothing length `h`.
    pub h: f64,
    /// Density `rho = sum_b m_b W(r_ab, h)`.
    pub rho: f64,
    /// Grad-h term `Omega = 1 + h/(3 rho) sum_b m_b dW/dh`.
    pub omega: f64,
    /// Number of neighbours within `2h` (including the particle itself).
    pub neighbours: usize,
}

/// The kernel sums at a fixed `h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensitySum {
    /// `sum_b m_b W(r_ab, h)`.
    pub rho: f64,
    /// `sum_b m_b dW/dh (r_ab, h)`.
    pub drho_dh: f64,
    /// Number of `b` with `r_ab < 2h`.
    pub neighbours: usize,
}

/// The density pair term of Eq. A8: `(m_b W(r, h), m_b dW/dh(r, h))`, of
/// one pair or several ([`Lanes`]).
#[inline(always)]
pub fn density_pair<L: Lanes>(kernel: &CubicSpline, m_b: L, r: L, h: f64) -> (L, L) {
    (m_b * kernel.w(r, h), m_b * kernel.dw_dh(r, h))
}

/// The kernel sums of Eq. A8 at `x` with a given `h`, over the particles of
/// `tree` whose masses are `masses` (indexed as at tree build).
pub fn sum_at(
    tree: &KdTree,
    masses: &[f64],
    x: [f64; 3],
    h: f64,
) -> Result<DensitySum, DensityError> {
    check_lengths(tree, &[("masses", masses.len())])?;
    let kernel = CubicSpline::three_d();
    let mut s = DensitySum {
        rho: 0.0,
        drho_dh: 0.0,
        neighbours: 0,
    };
    tree.gather(x, SUPPORT * h, |j, _, r2| {
        let (w, dw) = density_pair(&kernel, masses[j], r2.sqrt(), h);
        s.rho += w;
        s.drho_dh += dw;
        s.neighbours += 1;
    });
    Ok(s)
}

/// Scratch space of one point's density iteration, reused between points.
#[derive(Debug, Clone, Default)]
struct Cache {
    /// `(r, m_b)` of the candidate neighbours.
    pairs: Vec<(f64, f64)>,
    /// Their [`density_pair`] terms at the `h` being tried.
    terms: Vec<(f64, f64)>,
}

/// Sums of the 3D kernel over the cached `(r, m_b)`, which may hold
/// points beyond the support `2h`: their terms are zero, added without a
/// branch. The terms
/// are computed first, independently of each other and so two to a vector
/// register (four with AVX2: the same operations), then added in the
/// order of the cache.
fn sum_cached(cache: &mut Cache, h: f64) -> DensitySum {
    let Cache { pairs, terms } = cache;
    terms.resize(pairs.len(), (0.0, 0.0));
    #[cfg(target_arch = "x86_64")]
    let neighbours = if crate::lanes::has_avx2() {
        // SAFETY: the processor has AVX2.
        unsafe { terms_avx2(pairs, terms, h) }
    } else {
        terms_one_by_one(pairs, terms, h)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let neighbours = terms_one_by_one(pairs, terms, h);
    let mut s = DensitySum {
        rho: 0.0,
        drho_dh: 0.0,
        neighbours,
    };
    for &(w, dw) in terms.iter() {
        s.rho += w;
        s.drho_dh += dw;
    }
    s
}

/// Writes the 3D [`density_pair`] terms of `pairs` at `h` into `terms` (as
/// long) and returns how many pairs lie within the support `2h`.
#[inline(always)]
fn terms_one_by_one(pairs: &[(f64, f64)], terms: &mut [(f64, f64)], h: f64) -> usize {
    let kernel = CubicSpline::three_d();
    let mut neighbours = 0;
    for (t, &(r, m)) in terms.iter_mut().zip(pairs) {
        *t = density_pair(&kernel, m, r, h);
        neighbours += usize::from(r < SUPPORT * h);
    }
    neighbours
}

/// [`terms_one_by_one`] four pairs at a time, with the same bits.
///
/// # Safety
/// The processor has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn terms_avx2(pairs: &[(f64, f64)], terms: &mut [(f64, f64)], h: f64) -> usize {
    use crate::lanes::F64x4;
    use std::arch::x86_64::*;
    let kernel = CubicSpline::three_d();
    let blocks = pairs.len() / 4;
    let support = _mm256_set1_pd(SUPPORT * h);
    let mut inside = 0;
    for (t, p) in terms
        .chunks_exact_mut(4)
        .zip(pairs.chunks_exact(4))
        .take(blocks)
    {
        // SAFETY: AVX2 is there; `p` and `t` hold four (f64, f64) each,
        // read and written as two vectors of four f64.
        unsafe {
            let a = _mm256_loadu_pd(p.as_ptr().cast());
            let b = _mm256_loadu_pd(p.as_ptr().cast::<f64>().add(4));
            // r and m of pairs 0, 2, 1, 3.
            let (r, m) = (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b));
            let (w, dw) = density_pair(&kernel, F64x4(m), F64x4(r), h);
            let out = t.as_mut_ptr().cast::<f64>();
            _mm256_storeu_pd(out, _mm256_unpacklo_pd(w.0, dw.0));
            _mm256_storeu_pd(out.add(4), _mm256_unpackhi_pd(w.0, dw.0));
            let within = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r, support));
            inside += within.count_ones() as usize;
        }
    }
    let done = 4 * blocks;
    inside + terms_one_by_one(&pairs[done..], &mut terms[done..], h)
}

/// Fills `cache` with `(r, m_b)` of every particle `b` within `radius` of a
/// point, in tree order.
trait Candidates {
    fn fill(&mut self, radius: f64, cache: &mut Vec<(f64, f64)>);
}

/// The candidates of a point found by tree walks.
struct Walk<'a> {
    tree: &'a KdTree,
    masses: &'a [f64],
    x: [f64; 3],
}

impl Candidates for Walk<'_> {
    #[inline]
    fn fill(&mut self, radius: f64, cache: &mut Vec<(f64, f64)>) {
        cache.clear();
        self.tree.gather(self.x, radius, |j, _, r2| {
            cache.push((r2.sqrt(), self.masses[j]))
        });
    }
}

/// The candidates of the `k`-th target of a [`NeighbourLists`], from its
/// list while the radius is within the list's reach `2 factor h`, else by a
/// tree walk. The whole list is taken (the entries beyond the radius are
/// symmetric neighbours of larger `h_j`, beyond the support of every `h`
/// the cache serves, so their terms are zero).
struct Listed<'a> {
    lists: &'a NeighbourLists,
    k: usize,
    reach: f64,
    walk: Walk<'a>,
}

impl Candidates for Listed<'_> {
    #[inline]
    fn fill(&mut self, radius: f64, cache: &mut Vec<(f64, f64)>) {
        if radius > self.reach {
            return self.walk.fill(radius, cache);
        }
        cache.clear();
        let masses = self.walk.masses;
        #[cfg(target_arch = "x86_64")]
        if crate::lanes::has_avx2() {
            // SAFETY: the processor has AVX2, and every listed index is
            // below `masses.len()` (checked by `solve_listed`).
            return unsafe { listed_pairs_avx2(self.lists.entries(self.k), masses, cache) };
        }
        self.lists
            .for_each(self.k, |j, _, r2| cache.push((r2.sqrt(), masses[j])));
    }
}

/// `(r, m_j)` of the list entries `(j, dx)`, appended to `cache`, four at a
/// time: the `r2` of [`NeighbourLists::for_each`], its square root and the
/// masses gathered, the same bits as one at a time.
///
/// # Safety
/// The processor has AVX2, and every `j` is below `masses.len()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn listed_pairs_avx2(
    (j, dx): (&[u32], [&[f64]; 3]),
    masses: &[f64],
    cache: &mut Vec<(f64, f64)>,
) {
    use crate::lanes::F64x4;
    use std::arch::x86_64::*;
    let n = j.len();
    cache.reserve(n);
    let room = &mut cache.spare_capacity_mut()[..n];
    let blocks = n / 4;
    for (b, (out, jb)) in room
        .chunks_exact_mut(4)
        .zip(j.chunks_exact(4))
        .take(blocks)
        .enumerate()
    {
        // SAFETY: AVX2 is there; each axis of `dx` holds four values at
        // `4 b`, `out` holds 8, and every index of `jb` is below
        // `masses.len()`.
        unsafe {
            let d = dx.map(|d| F64x4(_mm256_loadu_pd(d[4 * b..4 * b + 4].as_ptr())));
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().0;
            let j4 = _mm_loadu_si128(jb.as_ptr().cast());
            let m = _mm256_i32gather_pd::<8>(masses.as_ptr(), j4);
            let (lo, hi) = (_mm256_unpacklo_pd(r, m), _mm256_unpackhi_pd(r, m));
            let o = out.as_mut_ptr().cast::<f64>();
            _mm256_storeu_pd(o, _mm256_permute2f128_pd::<0x20>(lo, hi));
            _mm256_storeu_pd(o.add(4), _mm256_permute2f128_pd::<0x31>(lo, hi));
        }
    }
    for k in 4 * blocks..n {
        let d = dx.map(|d| d[k]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        room[k].write((r2.sqrt(), masses[j[k] as usize]));
    }
    // SAFETY: the `n` pairs were written above, four at a time and then
    // one at a time, within the room reserved.
    unsafe { cache.set_len(cache.len() + n) };
}

/// The Newton-bisection state of one point's solve of Eq. A8: the `h`
/// tried next and the bracket `[lo, hi]` of the root found so far.
#[derive(Clone, Copy, Debug)]
struct Bracket {
    h: f64,
    lo: f64,
    hi: f64,
}

impl Bracket {
    /// The solve from the first guess `h`.
    fn new(h: f64) -> Bracket {
        Bracket {
            h,
            lo: 0.0,
            hi: f64::INFINITY,
        }
    }

    /// Takes in the kernel sums `s` at the current `h` of a point carrying
    /// mass `mass`: the solution when the next step is below the tolerance,
    /// else `None` with `h` moved (the Newton step inside the bracket, else
    /// bisection, else doubling while no upper bound is known).
    fn step(
        &mut self,
        s: &DensitySum,
        mass: f64,
        params: &DensityParams,
    ) -> Option<DensitySolution> {
        let h = self.h;
        let rho_h = mass * params.eta.powi(3) / (h * h * h);
        let f = s.rho - rho_h;
        let df = s.drho_dh + 3.0 * rho_h / h;
        if f < 0.0 {
            self.lo = h;
        } else {
            self.hi = h;
        }
        let newton = h - f / df;
        let h_new = if df > 0.0 && newton > self.lo && newton < self.hi {
            newton
        } else if self.hi.is_finite() {
            0.5 * (self.lo + self.hi)
        } else {
            2.0 * h
        };
        if (h_new - h).abs() < params.tolerance * h {
            return Some(DensitySolution {
                h,
                rho: s.rho,
                omega: 1.0 + h * s.drho_dh / (3.0 * s.rho),
                neighbours: s.neighbours,
            });
        }
        self.h = h_new;
        None
    }
}

/// Solves Eq. A8 for `(h, rho)` at one point carrying mass `mass`, whose
/// neighbours `candidates` finds. `cache` is scratch space reused between
/// calls. On failure returns the last `h` tried.
fn iterate(
    mut candidates: impl Candidates,
    mass: f64,
    h_guess: f64,
    params: &DensityParams,
    cache: &mut Cache,
) -> Result<DensitySolution, f64> {
    let mut b = Bracket::new(h_guess);
    let mut cache_radius = 0.0;
    for _ in 0..params.max_iterations {
        if SUPPORT * b.h > cache_radius {
            cache_radius = SUPPORT * (b.h * CACHE_FACTOR);
            candidates.fill(cache_radius, &mut cache.pairs);
        }
        if let Some(sol) = b.step(&sum_cached(cache, b.h), mass, params) {
            return Ok(sol);
        }
    }
    Err(b.h)
}

fn check_params(params: &DensityParams) -> Result<(), DensityError> {
    if !(params.eta.is_finite() && params.eta > 0.0) {
        return Err(DensityError::BadParams("eta must be positive"));
    }
    if !(params.tolerance.is_finite() && params.tolerance > 0.0 && params.tolerance < 1.0) {
        return Err(DensityError::BadParams("tolerance must be in (0, 1)"));
    }
    if params.max_iterations == 0 {
        return Err(DensityError::BadParams("max_iterations must be at least 1"));
    }
    Ok(())
}

/// One point's solve with its inputs checked and its failure named.
fn solve_one(
    candidates: impl Candidates,
    (index, x, mass, h): (usize, [f64; 3], f64, f64),
    params: &DensityParams,
    cache: &mut Cache,
) -> Result<DensitySolution, DensityError> {
    if !(h.is_finite() && h > 0.0 && mass.is_finite() && mass > 0.0) {
        return Err(DensityError::BadInput { index, h, mass });
    }
    iterate(candidates, mass, h, params, cache).map_err(|h| DensityError::NoConvergence {
        index,
        position: x,
        h,
        iterations: params.max_iterations,
    })
}

/// Checks the parameters, the lengths of the particle arrays and the
/// targets of a solve on particles.
fn check_particles(
    tree: &KdTree,
    positions: &[[f64; 3]],
    masses: &[f64],
    h_guess: &[f64],
    targets: &[usize],
    params: &DensityParams,
) -> Result<(), DensityError> {
    check_params(params)?;
    check_lengths(
        tree,
        &[
            ("positions", positions.len()),
            ("masses", masses.len()),
            ("h_guess", h_guess.len()),
        ],
    )?;
    match targets.iter().find(|&&i| i >= positions.len()) {
        Some(&index) => Err(DensityError::BadTarget {
            index,
            len: positions.len(),
        }),
        None => Ok(()),
    }
}

/// Solves Eq. 3 for the particles listed in `targets` (indices into
/// `positions`, `masses`, `h_guess`, which are the arrays `tree` was built
/// from), in parallel. Returns one solution per target, in order.
pub fn solve_particles(
    tree: &KdTree,
    positions: &[[f64; 3]],
    masses: &[f64],
    h_guess: &[f64],
    targets: &[usize],
    params: &DensityParams,
) -> Result<Vec<DensitySolution>, DensityError> {
    check_particles(tree, positions, masses, h_guess, targets, params)?;
    targets
        .par_iter()
        .map_init(Cache::default, |cache, &i| {
            let (x, m, h) = (positions[i], masses[i], h_guess[i]);
            solve_one(Walk { tree, masses, x }, (i, x, m, h), params, cache)
        })
        .collect()
}

/// [`solve_particles`] with the neighbours of each target taken from
/// `lists`, built for these `targets` from these `h_guess` with a margin
/// of at least [`CACHE_FACTOR`]; the tree is walked only for a target whose
/// `h` grows beyond its list's reach. The solutions are identical to those
/// of [`solve_particles`].
pub fn solve_listed(
    tree: &KdTree,
    lists: &NeighbourLists,
    positions: &[[f64; 3]],
    masses: &[f64],
    h_guess: &[f64],
    targets: &[usize],
    params: &DensityParams,
) -> Result<Vec<DensitySolution>, DensityError> {
    check_particles(tree, positions, masses, h_guess, targets, params)?;
    if lists.len() != targets.len()
        || lists.factor() < CACHE_FACTOR
        || lists.particles() != masses.len()
    {
        return Err(DensityError::BadLists {
            lists: lists.len(),
            targets: targets.len(),
        });
    }
    // Written in place, batch by batch, each batch its own task: a
    // collected `Result` would gather the pieces in a list and copy them
    // once more on one thread.
    let batch = batch_len(targets.len());
    let unset = DensitySolution {
        h: 0.0,
        rho: 0.0,
        omega: 0.0,
        neighbours: 0,
    };
    let mut out = vec![unset; targets.len()];
    out.par_chunks_mut(batch)
        .zip(targets.par_chunks(batch))
        .enumerate()
        .with_max_len(1)
        .try_for_each_init(Cache::default, |cache, (c, (out, chunk))| {
            for (l, (o, &i)) in out.iter_mut().zip(chunk).enumerate() {
                let (x, m, h) = (positions[i], masses[i], h_guess[i]);
                let listed = Listed {
                    lists,
                    k: c * batch + l,
                    reach: SUPPORT * (lists.factor() * h),
                    walk: Walk { tree, masses, x },
                };
                *o = solve_one(listed, (i, x, m, h), params, cache)?;
            }
            Ok(())
        })?;
    Ok(out)
}

/// Solves Eq. A8 at arbitrary points, each carrying mass `mass` (typically
/// the particle mass), starting from `h_guess`, in parallel. Errors name the
/// point by its index in `points`.
pub fn solve_points(
    tree: &KdTree,
    masses: &[f64],
    points: &[[f64; 3]],
    mass: f64,
    h_guess: f64,
    params: &DensityParams,
) -> Result<Vec<DensitySolution>, DensityError> {
    check_lengths(tree, &[("masses", masses.len())])?;
    solve_points_summed(points, mass, h_guess, params, |active, h| {
        active
            .par_iter()
            .zip(h)
            .map(|(&k, &h)| sum_at(tree, masses, points[k], h))
            .collect()
    })
}

/// [`solve_points`] with the kernel sums taken from `sums`: given the
/// points still iterating (indices into `points`) and their current `h`,
/// it returns the sums of Eq. A8 there. Every point iterates in step with
/// the others and stops where a solve of its own would stop, so the
/// particles may be spread over processes that each sum their own and add
/// the sums up inside `sums`.
pub fn solve_points_summed<E: From<DensityError>>(
    points: &[[f64; 3]],
    mass: f64,
    h_guess: f64,
    params: &DensityParams,
    mut sums: impl FnMut(&[usize], &[f64]) -> Result<Vec<DensitySum>, E>,
) -> Result<Vec<DensitySolution>, E> {
    check_params(params)?;
    if !(h_guess.is_finite() && h_guess > 0.0 && mass.is_finite() && mass > 0.0) {
        return Err(DensityError::BadInput {
            index: 0,
            h: h_guess,
            mass,
        }
        .into());
    }
    let mut brackets = vec![Bracket::new(h_guess); points.len()];
    let mut solved: Vec<Option<DensitySolution>> = vec![None; points.len()];
    let mut active: Vec<usize> = (0..points.len()).collect();
    for _ in 0..params.max_iterations {
        if active.is_empty() {
            break;
        }
        let h: Vec<f64> = active.iter().map(|&k| brackets[k].h).collect();
        let s = sums(&active, &h)?;
        for (&k, s) in active.iter().zip(&s) {
            solved[k] = brackets[k].step(s, mass, params);
        }
        active.retain(|&k| solved[k].is_none());
    }
    match active.first() {
        Some(&k) => Err(DensityError::NoConvergence {
            index: k,
            position: points[k],
            h: brackets[k].h,
            iterations: params.max_iterations,
        }
        .into()),
        None => Ok(solved.into_iter().flatten().collect()),
    }
}

/// SPH interpolation of a particle quantity at `x` with smoothing length `h`:
/// `A(x) = sum_b m_b / rho_b A_b W(|x - r_b|, h)`.
pub fn interpolate(
    tree: &KdTree,
    masses: &[f64],
    rho: &[f64],
    x: [f64; 3],
    h: f64,
    value: impl Fn(usize) -> f64,
) -> Result<f64, DensityError> {
    check_lengths(tree, &[("masses", masses.len()), ("rho", rho.len())])?;
    let kernel = CubicSpline::three_d();
    let mut sum = 0.0;
    tree.gather(x, SUPPORT * h, |j, _, r2| {
        sum += masses[j] / rho[j] * value(j) * kernel.w(r2.sqrt(), h);
    });
    Ok(sum)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::PeriodicBox;
    use crate::rng::Rng;

    /// A cubic lattice of `n^3` particles of spacing `1/n` in the periodic
    /// unit box, total mass 1: density exactly 1.
    fn lattice(n: usize) -> (Vec<[f64; 3]>, Vec<f64>, PeriodicBox) {
        let dx = 1.0 / n as f64;
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    pos.push([
                        (i as f64 + 0.5) * dx,
                        (j as f64 + 0.5) * dx,
                        (k as f64 + 0.5) * dx,
                    ]);
                }
            }
        }
        let m = vec![1.0 / pos.len() as f64; pos.len()];
        let b = PeriodicBox::new([Some((0.0, 1.0)); 3]).unwrap();
        (pos, m, b)
    }

    #[test]
    fn four_terms_at_a_time_give_the_bits_of_one_at_a_time() {
        #[cfg(target_arch = "x86_64")]
        {
            assert!(
                crate::lanes::has_avx2(),
                "this test needs a processor with AVX2"
            );
            let mut rng = Rng::new(3);
            for len in 0..40 {
                let h = 0.05 + rng.uniform();
                // Separations across both pieces of the kernel, its edge
                // and beyond it, coincident points included.
                let pairs: Vec<(f64, f64)> = (0..len)
                    .map(|k| {
                        let r = if k % 7 == 0 {
                            0.0
                        } else {
                            2.4 * h * rng.uniform()
                        };
                        (r, 1e-3 * (1.0 + rng.uniform()))
                    })
                    .collect();
                let mut one = vec![(0.0, 0.0); len];
                let mut four = vec![(0.0, 0.0); len];
                let n_one = terms_one_by_one(&pairs, &mut one, h);
                // SAFETY: the processor has AVX2 (asserted above).
                let n_four = unsafe { terms_avx2(&pairs, &mut four, h) };
                let bits = |t: &[(f64, f64)]| -> Vec<(u64, u64)> {
                    t.iter().map(|&(w, d)| (w.to_bits(), d.to_bits())).collect()
                };
                assert_eq!(n_one, n_four, "{len} pairs");
                assert_eq!(bits(&one), bits(&four), "{len} pairs");
            }
        }
    }

    #[test]
    fn uniform_lattice_density_within_one_percent() {
        let n = 8;
        let (pos, m, b) = lattice(n);
        let guess = vec![0.2; pos.len()];
        let tree = KdTree::build(&pos, &guess, b).unwrap();
        let targets: Vec<usize> = (0..pos.len()).collect();
        let params = DensityParams::default();
        let sol = solve_particles(&tree, &pos, &m, &guess, &targets, &params).unwrap();
        let dx = 1.0 / n as f64;
        for s in &sol {
            assert!((s.rho - 1.0).abs() < 0.01, "rho = {}", s.rho);
            assert!((s.h / (params.eta * dx) - 1.0).abs() < 0.01, "h = {}", s.h);
            // Eq. 3 holds to the iteration tolerance (times 3 Omega).
            let h_eq3 = params.eta * (m[0] / s.rho).cbrt();
            assert!((s.h - h_eq3).abs() < 4e-4 * s.h);
            assert!((45..=70).contains(&s.neighbours));
        }
        // The same solve on arbitrary points inside the lattice.
        let mut rng = Rng::new(1);
        let pts: Vec<[f64; 3]> = (0..20)
            .map(|_| [rng.uniform(), rng.uniform(), rng.uniform()])
            .collect();
        let sp = solve_points(&tree, &m, &pts, m[0], 0.05, &params).unwrap();
        for s in &sp {
            assert!((s.rho - 1.0).abs() < 0.01, "point rho = {}", s.rho);
        }
    }

    #[test]
    fn solving_again_from_the_solution_is_idempotent() {
        let mut rng = Rng::new(3);
        let pos: Vec<[f64; 3]> = (0..400)
            .map(|_| [rng.uniform(), rng.uniform(), rng.normal() * 0.1])
            .collect();
        let m = vec![1e-3; pos.len()];
        let h0 = vec![0.1; pos.len()];
        let tree = KdTree::build(&pos, &h0, PeriodicBox::open()).unwrap();
        let t: Vec<usize> = (0..pos.len()).collect();
        let p = DensityParams::default();
        let a = solve_particles(&tree, &pos, &m, &h0, &t, &p).unwrap();
        let h1: Vec<f64> = a.iter().map(|s| s.h).collect();
        let b = solve_particles(&tree, &pos, &m, &h1, &t, &p).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn listed_solve_equals_the_tree_solve() {
        // From guesses both too small and too large, so that some targets
        // outgrow their lists and walk the tree.
        let mut rng = Rng::new(12);
        let pos: Vec<[f64; 3]> = (0..2000)
            .map(|_| [rng.normal(), rng.normal(), 0.2 * rng.normal()])
            .collect();
        let m = vec![1e-3; pos.len()];
        let h0: Vec<f64> = (0..pos.len()).map(|_| 0.05 + 0.3 * rng.uniform()).collect();
        let tree = KdTree::build(&pos, &h0, PeriodicBox::open()).unwrap();
        let targets: Vec<usize> = (0..pos.len()).step_by(3).collect();
        let p = DensityParams::default();
        let mut lists = NeighbourLists::default();
        lists.fill(&tree, &pos, &h0, &targets, CACHE_FACTOR);
        let listed = solve_listed(&tree, &lists, &pos, &m, &h0, &targets, &p).unwrap();
        let walked = solve_particles(&tree, &pos, &m, &h0, &targets, &p).unwrap();
        assert_eq!(listed, walked);
        assert!(
            listed
                .iter()
                .zip(&targets)
                .any(|(s, &i)| s.h > CACHE_FACTOR * h0[i]),
            "some h outgrew its list"
        );
        lists.fill(&tree, &pos, &h0, &targets[1..], CACHE_FACTOR);
        assert!(matches!(
            solve_listed(&tree, &lists, &pos, &m, &h0, &targets, &p),
            Err(DensityError::BadLists { .. })
        ));
    }

    #[test]
    fn omega_matches_finite_difference_of_the_sum() {
        let (pos, m, b) = lattice(6);
        let mut rng = Rng::new(8);
        let pos: Vec<[f64; 3]> = pos
            .iter()
            .map(|x| x.map(|c| c + 0.03 * (rng.uniform() - 0.5)))
            .collect();
        let tree = KdTree::build(&pos, &vec![0.0; pos.len()], b).unwrap();
        let (x, h, eps) = (pos[5], 0.2, 1e-6);
        let s = sum_at(&tree, &m, x, h).unwrap();
        let fd = (sum_at(&tree, &m, x, h + eps).unwrap().rho
            - sum_at(&tree, &m, x, h - eps).unwrap().rho)
            / (2.0 * eps);
        assert!((s.drho_dh - fd).abs() < 1e-6 * s.rho / h);
    }

    #[test]
    fn interpolation_of_a_constant_field_on_a_lattice() {
        let (pos, m, b) = lattice(8);
        let tree = KdTree::build(&pos, &vec![0.0; pos.len()], b).unwrap();
        let rho = vec![1.0; pos.len()];
        // A constant field is reproduced to the density error (< 1 %).
        let one = interpolate(&tree, &m, &rho, [0.31, 0.47, 0.52], 0.15, |_| 1.0).unwrap();
        assert!((one - 1.0).abs() < 0.01);
    }

    #[test]
    fn unsolvable_particle_is_named_in_the_error() {
        // A particle a thousand times heavier than the whole lattice can never
        // reach its own Eq. 3 density: the iteration must fail and name it.
        let (mut pos, mut m, _) = lattice(5);
        pos.push([0.5, 0.5, 0.5]);
        m.push(1e3);
        let h = vec![0.3; pos.len()];
        let tree = KdTree::build(&pos, &h, PeriodicBox::open()).unwrap();
        let heavy = pos.len() - 1;
        let params = DensityParams::default();
        let err = solve_particles(&tree, &pos, &m, &h, &[3, heavy], &params).unwrap_err();
        match err {
            DensityError::NoConvergence {
                index, position, ..
            } => {
                assert_eq!(index, heavy);
                assert_eq!(position, [0.5; 3]);
            }
            e => panic!("unexpected {e}"),
        }
        assert!(matches!(
            solve_particles(&tree, &pos, &m, &h, &[pos.len()], &params),
            Err(DensityError::BadTarget { .. })
        ));
        assert!(matches!(
            sum_at(&tree, &m[1..], [0.0; 3], 0.1),
            Err(DensityError::LengthMismatch { what: "masses", .. })
        ));
        let zero_h = vec![0.0; pos.len()];
        let bad = solve_particles(&tree, &pos, &m, &zero_h, &[0], &params);
        assert!(matches!(bad, Err(DensityError::BadInput { index: 0, .. })));
    }
}
