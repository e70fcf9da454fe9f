//! The momentum equation (Eq. 1): pressure and artificial-viscosity pair
//! forces in the symmetric grad-h form, plus the softened point-mass star.
//!
//! For particle `i` and each neighbour `j` with `r_ij < 2 max(h_i, h_j)`:
//!
//! ```text
//! dv_i/dt = - sum_j m_j [ P_i/(Omega_i rho_i^2) grad_i W(r_ij, h_i)
//!                       + P_j/(Omega_j rho_j^2) grad_i W(r_ij, h_j)
//!                       + Pi_ij (grad_i W(r_ij, h_i) + grad_i W(r_ij, h_j)) / 2 ]
//! ```
//!
//! This is Eq. 1 written for a variable `h` (Springel & Hernquist 2002; Price
//! 2012: the `Omega` terms come from the density iteration, Eq. 3), with the
//! viscous term `Pi_ij` (Eq. 4-6) multiplied by the mean of the two kernel
//! gradients. Every pair term is antisymmetric in `i <-> j` and directed
//! along `r_ij`, so the hydrodynamic forces conserve linear and angular
//! momentum to round-off.

use rayon::prelude::*;
use thiserror::Error;

use crate::invalid::InvalidParameter;
use crate::kernel::{self, CubicSpline, SUPPORT};
use crate::lanes::Lanes;
use crate::neighbours::{KdTree, NeighbourLists, batch_len};
use crate::viscosity::{ArtificialViscosity, mu_ij};

/// Errors building a star.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StarError {
    /// A parameter out of range.
    #[error(transparent)]
    Invalid(#[from] InvalidParameter),
}

/// Errors of the force loop on inconsistent inputs.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ForceError {
    /// `fluid` and the tree hold different numbers of particles.
    #[error("{fluid} fluid particles but the tree holds {tree}")]
    LengthMismatch {
        /// Length of `fluid`.
        fluid: usize,
        /// Number of particles in the tree.
        tree: usize,
    },
    /// Neighbour lists that are not those of the targets.
    #[error("neighbour lists of {lists} targets for {targets} targets")]
    ListsMismatch {
        /// Number of lists.
        lists: usize,
        /// Number of targets.
        targets: usize,
    },
    /// A target index beyond the particles.
    #[error("target index {index} out of range for {len} particles")]
    BadTarget {
        /// The index given.
        index: usize,
        /// Number of particles.
        len: usize,
    },
}

/// The softening parameter `epsilon` of Eq. 1 (0.1): the star's softening
/// length of a particle is `epsilon h`, in units of its smoothing length.
pub const STAR_EPSILON: f64 = 0.1;

/// The central star: a point mass at the origin whose pull on each particle
/// is softened over a length proportional to that particle's smoothing
/// length.
///
/// The paper prints the star term of Eq. 1 as
/// `-G M_* r_a / (r_a + epsilon h)^(3/2)` with `epsilon = 0.1`, whose
/// denominator is a length^(3/2) where an acceleration `G M_* r_a / d^3`
/// needs a length^3; the dimensionally consistent reading, used here, is the
/// Plummer form with the softening length `epsilon h_a`:
///
/// ```text
/// a_a = -G M_* r_a / (|r_a|^2 + (epsilon h_a)^2)^(3/2),
/// Phi_a = -G M_* / sqrt(|r_a|^2 + (epsilon h_a)^2)
/// ```
///
/// with `G = 1`. In the paper's disc `epsilon h` is about 1e-3 at `R_in`, so
/// the pull is Keplerian to a few parts in 1e5 and the analysis may use the
/// unsoftened `Omega_K`. The star is fixed at the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Star {
    mass: f64,
    epsilon: f64,
}

impl Star {
    /// A star of mass `mass` whose softening length is `epsilon` times each
    /// particle's smoothing length ([`STAR_EPSILON`] in Eq. 1).
    pub fn new(mass: f64, epsilon: f64) -> Result<Self, StarError> {
        for (name, value) in [("mass", mass), ("epsilon", epsilon)] {
            InvalidParameter::require(
                "star",
                name,
                value,
                value > 0.0,
                "must be finite and positive",
            )?;
        }
        Ok(Star { mass, epsilon })
    }

    /// Mass `M_*` (`G M_*` in code units).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// The softening parameter `epsilon` of Eq. 1 (softening length over `h`).
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// `|r|^2 + (epsilon h)^2`, the softened squared distance.
    #[inline]
    fn softened2(&self, r2: f64, h: f64) -> f64 {
        let s = self.epsilon * h;
        r2 + s * s
    }

    /// `a = -G M r / (r^2 + (epsilon h)^2)^(3/2)` on a particle at `x` with
    /// smoothing length `h` (star term of Eq. 1).
    #[inline]
    pub fn acceleration(&self, x: [f64; 3], h: f64) -> [f64; 3] {
        let s2 = self.softened2(x[0] * x[0] + x[1] * x[1] + x[2] * x[2], h);
        let f = -self.mass / (s2 * s2.sqrt());
        [f * x[0], f * x[1], f * x[2]]
    }

    /// Potential per unit mass, `Phi = -G M / sqrt(r^2 + (epsilon h)^2)`.
    #[inline]
    pub fn potential(&self, x: [f64; 3], h: f64) -> f64 {
        -self.mass
            / self
                .softened2(x[0] * x[0] + x[1] * x[1] + x[2] * x[2], h)
                .sqrt()
    }

    /// Circular speed squared in the mid-plane of a particle with smoothing
    /// length `h`, `v_c^2 = G M R^2 / (R^2 + (epsilon h)^2)^(3/2)`.
    pub fn circular_speed2(&self, r: f64, h: f64) -> f64 {
        let s2 = self.softened2(r * r, h);
        self.mass * r * r / (s2 * s2.sqrt())
    }
}

/// What the force loop needs of one particle (of any particle: targets and
/// neighbours alike). The fields a neighbour's pair term reads come first,
/// in rows of four `f64`, so that the four-lane force loop loads them as
/// three aligned rows per neighbour (one cache line and half of the next)
/// and transposes them into one register per field.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct FluidParticle {
    /// Velocity (predicted to the current time for inactive particles).
    pub v: [f64; 3],
    /// Mass.
    pub m: f64,
    /// Smoothing length.
    pub h: f64,
    /// Density.
    pub rho: f64,
    /// Sound speed.
    pub c: f64,
    /// `P / (Omega rho^2)`, the particle's factor in the pressure term of Eq. 1.
    pub p_term: f64,
    /// `sigma / h^5`, so that `grad W(r, h) = grad_norm (f'(q)/q) r_vec`.
    grad_norm: f64,
    /// `1 / h`.
    inv_h: f64,
    /// `(2 h)^2`, the squared kernel support.
    support2: f64,
    /// Time-step bin (larger = shorter step); the force loop reports the
    /// largest bin among the neighbours, for the time-step limiter.
    pub bin: u32,
    /// Zero: completes the row of `bin`, which the force loop loads whole.
    pad: u32,
    /// Position.
    pub x: [f64; 3],
    /// `1 / Omega`, the grad-h factor of the density's rate of change.
    inv_omega: f64,
}

impl FluidParticle {
    /// A particle at `x` moving at `v`, with mass `m`, smoothing length `h`,
    /// density `rho`, grad-h term `omega` and sound speed `c` (isothermal:
    /// `P = c^2 rho`, Eq. 12).
    pub fn new(x: [f64; 3], v: [f64; 3], m: f64, h: f64, rho: f64, omega: f64, c: f64) -> Self {
        let kernel = CubicSpline::three_d();
        FluidParticle {
            x,
            v,
            m,
            h,
            rho,
            c,
            p_term: c * c / (omega * rho),
            bin: 0,
            pad: 0,
            grad_norm: kernel.norm(h) / (h * h),
            inv_h: 1.0 / h,
            support2: (SUPPORT * h) * (SUPPORT * h),
            inv_omega: 1.0 / omega,
        }
    }

    /// The same particle in time-step bin `bin`.
    pub fn with_bin(self, bin: u32) -> Self {
        FluidParticle { bin, ..self }
    }

    /// The fields a pair term reads, one lane.
    #[inline(always)]
    fn side(&self) -> Side<f64> {
        Side {
            v: self.v,
            m: self.m,
            h: self.h,
            rho: self.rho,
            c: self.c,
            p_term: self.p_term,
            grad_norm: self.grad_norm,
            inv_h: self.inv_h,
        }
    }
}

/// What a pair term reads of one member of the pair, for one pair or for
/// several at once ([`Lanes`]).
#[derive(Clone, Copy)]
struct Side<L> {
    v: [L; 3],
    m: L,
    h: L,
    rho: L,
    c: L,
    p_term: L,
    grad_norm: L,
    inv_h: L,
}

impl<L: Lanes> Side<L> {
    /// `(dW/dr)(r, h) / r` for this member's `h`.
    #[inline(always)]
    fn gradient_factor(&self, r: L) -> L {
        self.grad_norm * kernel::shape_derivative_over_q(r * self.inv_h)
    }
}

/// The pressure pair term of Eq. 1 with grad-h, as a factor of `r_ij`:
/// `P_i/(Omega_i rho_i^2) F_i + P_j/(Omega_j rho_j^2) F_j`, where
/// `F = (dW/dr)/r` is evaluated with `h_i` and `h_j` respectively. The two
/// products are rounded before the sum, so the term is the same for
/// `(i, j)` and `(j, i)`.
#[inline(always)]
pub fn pressure_pair<L: Lanes>(p_term_i: L, f_i: L, p_term_j: L, f_j: L) -> L {
    p_term_i * f_i + p_term_j * f_j
}

/// The viscous pair term of Eq. 1, as a factor of `r_ij`: `Pi_ij (F_i + F_j) / 2`
/// with `Pi_ij` from Eq. 4-6 and the mean of the two kernel gradients.
#[inline(always)]
pub fn viscous_pair<L: Lanes>(pi_ij: L, f_i: L, f_j: L) -> L {
    L::splat(0.5) * pi_ij * (f_i + f_j)
}

/// The pair term of the SPH continuity equation with grad-h (Price 2012):
/// `m_j (v_i - v_j) . grad_i W(r_ij, h_i)`, with `vr = v_ij . r_ij`
/// and `f_i = (dW/dr)/r` at `h_i`; their sum over `j` divided by `Omega_i`
/// is `d rho_i / dt`, from which a time integrator predicts `h` (Eq. 3).
#[inline(always)]
pub fn density_rate_pair<L: Lanes>(m_j: L, f_i: L, vr: L) -> L {
    m_j * f_i * vr
}

/// What one pair (or several, [`Lanes`]) gives target `i`.
struct PairTerm<L> {
    /// The acceleration per unit neighbour mass (see [`PairForces`]).
    f: [L; 3],
    /// [`density_rate_pair`].
    drho: L,
    /// The pair's signal speed.
    vsig: L,
}

/// Eq. 1 (with Eq. 4-6) of target `i` and neighbour `j` at separation
/// `dx = x_i - x_j`, `r2 = |dx|^2`: [`pressure_pair`] plus [`viscous_pair`]
/// along `dx`, the continuity term and the signal speed.
#[inline(always)]
fn pair_term<L: Lanes>(
    pi: &Side<L>,
    pj: &Side<L>,
    av: &ArtificialViscosity,
    dx: [L; 3],
    r2: L,
) -> PairTerm<L> {
    let half = L::splat(0.5);
    let r = r2.sqrt();
    let (f_i, f_j) = (pi.gradient_factor(r), pj.gradient_factor(r));
    let dv = [pi.v[0] - pj.v[0], pi.v[1] - pj.v[1], pi.v[2] - pj.v[2]];
    let vr = dv[0] * dx[0] + dv[1] * dx[1] + dv[2] * dx[2];
    let hbar = half * (pi.h + pj.h);
    let cbar = half * (pi.c + pj.c);
    let mu = mu_ij(hbar, vr, r2);
    let visc = av.pi_ij(vr, mu, cbar, half * (pi.rho + pj.rho));
    let coeff = pressure_pair(pi.p_term, f_i, pj.p_term, f_j) + viscous_pair(visc, f_i, f_j);
    PairTerm {
        f: [-coeff * dx[0], -coeff * dx[1], -coeff * dx[2]],
        drho: density_rate_pair(pj.m, f_i, vr),
        vsig: av.signal_speed(vr, mu, cbar),
    }
}

/// The hydrodynamic acceleration of one particle and what the time step needs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HydroForce {
    /// Pressure + viscous acceleration (Eq. 1 without the star).
    pub acc: [f64; 3],
    /// Largest pair signal speed (at least the particle's sound speed).
    pub vsig: f64,
    /// Number of interacting neighbours (including the particle itself).
    pub neighbours: usize,
    /// Largest time-step bin among the neighbours (and the particle itself).
    pub max_neighbour_bin: u32,
    /// `d rho / dt` from the continuity equation ([`density_rate_pair`]).
    pub drho_dt: f64,
}

/// Where the force loop finds the symmetric neighbours of its targets:
/// every `j` with `r_ij < 2 max(h_i, h_j)`, in tree order.
trait Neighbours {
    /// Calls `f(j, dx, r2)` for each neighbour of `i`, the `k`-th target.
    fn for_each(
        &self,
        k: usize,
        i: usize,
        fluid: &[FluidParticle],
        f: impl FnMut(usize, [f64; 3], f64),
    );
}

impl Neighbours for KdTree {
    #[inline]
    fn for_each(
        &self,
        _k: usize,
        i: usize,
        fluid: &[FluidParticle],
        f: impl FnMut(usize, [f64; 3], f64),
    ) {
        self.symmetric(fluid[i].x, fluid[i].h, f);
    }
}

impl Neighbours for NeighbourLists {
    #[inline]
    fn for_each(
        &self,
        k: usize,
        i: usize,
        fluid: &[FluidParticle],
        mut f: impl FnMut(usize, [f64; 3], f64),
    ) {
        // (2 max(h_i, h_j))^2, as the squared support is monotonic in h.
        let support2_i = fluid[i].support2;
        NeighbourLists::for_each(self, k, |j, dx, r2| {
            if r2 < support2_i.max(fluid[j].support2) {
                f(j, dx, r2);
            }
        });
    }
}

/// Hydrodynamic accelerations (Eq. 1) of the particles `targets`, in
/// parallel. `fluid` holds every particle, indexed as at the build of `tree`;
/// `tree` must hold their current smoothing lengths.
pub fn hydro_forces(
    tree: &KdTree,
    fluid: &[FluidParticle],
    av: &ArtificialViscosity,
    targets: &[usize],
) -> Result<Vec<HydroForce>, ForceError> {
    if fluid.len() != tree.len() {
        return Err(ForceError::LengthMismatch {
            fluid: fluid.len(),
            tree: tree.len(),
        });
    }
    check_targets(fluid, targets)?;
    Ok(targets
        .par_iter()
        .map(|&i| hydro_force(tree, fluid, av, (0, i), |_, _| {}))
        .collect())
}

/// Every pair term of Eq. 1 of a set of targets, in target order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairForces {
    /// Targets per chunk.
    batch: usize,
    /// Number of particles of the force loop: every neighbour is below it.
    particles: usize,
    /// The pairs of `batch` consecutive targets each; chunks beyond the
    /// targets' keep their memory for the next force loop.
    chunks: Vec<PairChunk>,
}

/// The pairs of consecutive targets.
#[derive(Debug, Clone, Default, PartialEq)]
struct PairChunk {
    /// Pairs of local target `l`: `start[l]..start[l + 1]`.
    start: Vec<u32>,
    /// The neighbour of each pair.
    neighbour: Vec<u32>,
    /// The force of each pair per unit mass of each member, divided by the
    /// other member's mass: `-(pressure_pair + viscous_pair) r_ij`, so that
    /// target `i` is accelerated by `m_j f` and neighbour `j` by `-m_i f`;
    /// one array per axis.
    force: [Vec<f64>; 3],
}

impl PairChunk {
    /// Empties the chunk, with room for `entries` pairs: memory too small
    /// is replaced, not grown, as none of its content is kept.
    fn clear(&mut self, entries: usize) {
        fn clear_with_room<T>(v: &mut Vec<T>, room: usize) {
            v.clear();
            if v.capacity() < room {
                *v = Vec::with_capacity(room);
            }
        }
        self.start.clear();
        clear_with_room(&mut self.neighbour, entries);
        for a in &mut self.force {
            clear_with_room(a, entries);
        }
    }
}

impl PairForces {
    /// The pairs of the `k`-th target: `(j, f)` with the acceleration of the
    /// target `m_j f` and that of `j` `-m_i f`.
    pub fn pairs(&self, k: usize) -> impl Iterator<Item = (usize, [f64; 3])> + '_ {
        let (j, [x, y, z]) = self.pair_slices(k);
        (0..j.len()).map(move |p| (j[p] as usize, [x[p], y[p], z[p]]))
    }

    /// Number of particles of the force loop that filled the pairs (every
    /// neighbour is below it).
    pub(crate) fn particles(&self) -> usize {
        self.particles
    }

    /// The pairs of the `k`-th target as the neighbours `j` and the `f` of
    /// [`PairForces::pairs`] axis by axis, in the same order (all as long).
    pub(crate) fn pair_slices(&self, k: usize) -> (&[u32], [&[f64]; 3]) {
        let c = &self.chunks[k / self.batch];
        let l = k % self.batch;
        let range = c.start[l] as usize..c.start[l + 1] as usize;
        let [x, y, z] = &c.force;
        let f = [x, y, z].map(|a| &a[range.clone()]);
        (&c.neighbour[range], f)
    }
}

/// [`hydro_forces`] with the neighbours from `lists` (filled for these
/// `targets` with smoothing lengths that no particle's current one exceeds
/// by more than the lists' margin), that also replaces the content of
/// `pairs` by every pair term, so that a time integrator can apply each
/// pair's two halves at the same time with the same weight (the pair terms
/// of `i` and `j` are exact opposites, times the masses). The forces are
/// identical to those of [`hydro_forces`].
pub fn hydro_pair_forces(
    lists: &NeighbourLists,
    fluid: &[FluidParticle],
    av: &ArtificialViscosity,
    targets: &[usize],
    pairs: &mut PairForces,
) -> Result<Vec<HydroForce>, ForceError> {
    listed_pair_forces(lists, fluid, av, targets, pairs, vector_lanes())
}

/// Whether the listed force loop runs four pairs at a time (on processors
/// with AVX2).
fn vector_lanes() -> bool {
    #[cfg(target_arch = "x86_64")]
    return crate::lanes::has_avx2();
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}

/// [`hydro_pair_forces`], four pairs at a time if `vector` (which the
/// processor must then support) or one at a time: the same bits either way.
fn listed_pair_forces(
    lists: &NeighbourLists,
    fluid: &[FluidParticle],
    av: &ArtificialViscosity,
    targets: &[usize],
    pairs: &mut PairForces,
    vector: bool,
) -> Result<Vec<HydroForce>, ForceError> {
    check_targets(fluid, targets)?;
    if lists.len() != targets.len() {
        return Err(ForceError::ListsMismatch {
            lists: lists.len(),
            targets: targets.len(),
        });
    }
    if lists.particles() != fluid.len() {
        return Err(ForceError::LengthMismatch {
            fluid: fluid.len(),
            tree: lists.particles(),
        });
    }
    let batch = batch_len(targets.len());
    let used = targets.len().div_ceil(batch);
    if pairs.chunks.len() < used {
        pairs.chunks.resize_with(used, PairChunk::default);
    }
    pairs.batch = batch;
    pairs.particles = fluid.len();
    let mut forces = vec![HydroForce::default(); targets.len()];
    forces
        .par_chunks_mut(batch)
        .zip(pairs.chunks[..used].par_iter_mut())
        .zip(targets.par_chunks(batch))
        .enumerate()
        .with_max_len(1)
        .for_each(|(c, ((out, pc), chunk))| {
            let entries = (c * batch..c * batch + chunk.len())
                .map(|k| lists.entries(k).0.len().next_multiple_of(4))
                .sum();
            pc.clear(entries);
            pc.start.push(0);
            for (l, (o, &i)) in out.iter_mut().zip(chunk).enumerate() {
                let k = c * batch + l;
                *o = match vector {
                    // SAFETY: `vector` only where the processor has AVX2,
                    // and every listed index is below `fluid.len()` (the
                    // lists were filled from as many particles).
                    #[cfg(target_arch = "x86_64")]
                    true => unsafe { avx2::listed_force(fluid, av, i, lists.entries(k), pc) },
                    _ => hydro_force(lists, fluid, av, (k, i), |j, f| {
                        pc.neighbour.push(j as u32);
                        for (a, f) in pc.force.iter_mut().zip(f) {
                            a.push(f);
                        }
                    }),
                };
                pc.start.push(pc.neighbour.len() as u32);
            }
        });
    Ok(forces)
}

fn check_targets(fluid: &[FluidParticle], targets: &[usize]) -> Result<(), ForceError> {
    if let Some(&index) = targets.iter().find(|&&i| i >= fluid.len()) {
        return Err(ForceError::BadTarget {
            index,
            len: fluid.len(),
        });
    }
    Ok(())
}

/// Eq. 1 for particle `i`, the `k`-th target: the sum of [`pressure_pair`]
/// and [`viscous_pair`] over its symmetric neighbours; `on_pair(j, f)` sees
/// each pair's acceleration per unit neighbour mass (see [`PairForces`]).
fn hydro_force(
    neighbours: &impl Neighbours,
    fluid: &[FluidParticle],
    av: &ArtificialViscosity,
    (k, i): (usize, usize),
    mut on_pair: impl FnMut(usize, [f64; 3]),
) -> HydroForce {
    let pi = &fluid[i];
    let side_i = pi.side();
    let mut acc = [0.0; 3];
    let mut vsig = pi.c;
    let mut count = 0;
    let mut max_neighbour_bin = pi.bin;
    let mut drho = 0.0;
    neighbours.for_each(k, i, fluid, |j, dx, r2| {
        let pj = &fluid[j];
        let t = pair_term(&side_i, &pj.side(), av, dx, r2);
        for (acc, f) in acc.iter_mut().zip(t.f) {
            *acc += pj.m * f;
        }
        on_pair(j, t.f);
        drho += t.drho;
        vsig = vsig.max(t.vsig);
        count += 1;
        max_neighbour_bin = max_neighbour_bin.max(pj.bin);
    });
    HydroForce {
        acc,
        vsig,
        neighbours: count,
        max_neighbour_bin,
        drho_dt: pi.inv_omega * drho,
    }
}

/// The listed force loop four pairs at a time.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;
    use std::mem::{align_of, offset_of};

    use super::{FluidParticle, HydroForce, PairChunk, Side, pair_term};
    use crate::lanes::{F64x4, Lanes};
    use crate::neighbours::{ACCEPTED, PACK, PACK_F64};
    use crate::viscosity::ArtificialViscosity;

    // The rows the loop loads: (v, m), (h, rho, c, p_term) and
    // (grad_norm, inv_h, support2, bin), each 32-byte aligned.
    const _: () = assert!(
        offset_of!(FluidParticle, v) == 0
            && offset_of!(FluidParticle, m) == 24
            && offset_of!(FluidParticle, h) == 32
            && offset_of!(FluidParticle, rho) == 40
            && offset_of!(FluidParticle, c) == 48
            && offset_of!(FluidParticle, p_term) == 56
            && offset_of!(FluidParticle, grad_norm) == 64
            && offset_of!(FluidParticle, inv_h) == 72
            && offset_of!(FluidParticle, support2) == 80
            && offset_of!(FluidParticle, bin) == 88
            && offset_of!(FluidParticle, pad) == 92
            && align_of::<FluidParticle>() >= 32
    );

    /// The low 32 bits of each of the four 64-bit lanes of `v`, in order.
    #[inline(always)]
    fn low_halves(v: __m256d) -> __m128i {
        // SAFETY: an `__m256d` here comes from the AVX2 loop below, so AVX2
        // is there.
        unsafe {
            _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
                _mm256_castpd_si256(v),
                _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7),
            ))
        }
    }

    /// Hydrodynamic force of target `i` over its list `(j, dx)`, appending
    /// its interacting pairs to `pc`, as `hydro_force` with the same lists
    /// gives it, bit for bit: the pair terms of four entries at a time (the
    /// neighbours' fields loaded from `fluid` as rows and transposed),
    /// entries beyond both supports weighted by zero, then the sums in the
    /// list's order (an added zero leaves a sum that starts at +0
    /// unchanged).
    ///
    /// # Safety
    /// The processor has AVX2, and every `j` is below `fluid.len()`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn listed_force(
        fluid: &[FluidParticle],
        av: &ArtificialViscosity,
        i: usize,
        (j, dx): (&[u32], [&[f64]; 3]),
        pc: &mut PairChunk,
    ) -> HydroForce {
        let pi = &fluid[i];
        let one = pi.side();
        let side_i = Side {
            v: one.v.map(F64x4::splat),
            m: F64x4::splat(one.m),
            h: F64x4::splat(one.h),
            rho: F64x4::splat(one.rho),
            c: F64x4::splat(one.c),
            p_term: F64x4::splat(one.p_term),
            grad_norm: F64x4::splat(one.grad_norm),
            inv_h: F64x4::splat(one.inv_h),
        };
        let support2_i = F64x4::splat(pi.support2);
        let n = j.len();
        let first = pc.neighbour.len();
        // Room for a block of four at every entry's place, past the
        // records so far, written before it is counted in the records.
        let room = n.next_multiple_of(4);
        pc.neighbour.reserve(room);
        pc.force.iter_mut().for_each(|a| a.reserve(room));
        let out_j = pc.neighbour.spare_capacity_mut().as_mut_ptr().cast::<u32>();
        let [fx, fy, fz] = &mut pc.force;
        let out_f = [fx, fy, fz].map(|a| a.spare_capacity_mut().as_mut_ptr().cast::<f64>());
        let mut kept = 0;
        let (mut acc, mut drho) = ([0.0; 3], 0.0);
        let mut vsig = F64x4::splat(pi.c);
        let mut max_bin = _mm_set1_epi32(pi.bin as i32);
        let mut tail_j: [u32; 4];
        let mut tail_d = [[0.0; 4]; 3];
        for block in (0..n).step_by(4) {
            let lanes = (n - block).min(4);
            // The block's entries, the missing lanes of the last one a
            // copy of its first neighbour at zero separation.
            let blocks = (
                j[block..].first_chunk::<4>(),
                dx.map(|d| d[block..].first_chunk::<4>()),
            );
            let (jb, db) = match blocks {
                (Some(jb), [Some(x), Some(y), Some(z)]) => (jb, [x, y, z]),
                _ => {
                    tail_j = [j[block]; 4];
                    tail_j[..lanes].copy_from_slice(&j[block..]);
                    for (t, d) in tail_d.iter_mut().zip(dx) {
                        t[..lanes].copy_from_slice(&d[block..]);
                    }
                    let [x, y, z] = &tail_d;
                    (&tail_j, [x, y, z])
                }
            };
            // SAFETY: AVX2 is there; every index of `jb` is below
            // `fluid.len()`, so each row is one of a particle's (32-byte
            // aligned, asserted above), and `db` holds four values per axis.
            let (pj, support2_j, bin_j, d) = unsafe {
                let row = |r: usize| {
                    jb.map(|j| {
                        let p = fluid.as_ptr().add(j as usize).cast::<f64>();
                        F64x4(_mm256_load_pd(p.add(4 * r)))
                    })
                };
                let [vx, vy, vz, m] = F64x4::transpose(row(0));
                let [h, rho, c, p_term] = F64x4::transpose(row(1));
                let [grad_norm, inv_h, support2, bin] = F64x4::transpose(row(2));
                let pj = Side {
                    v: [vx, vy, vz],
                    m,
                    h,
                    rho,
                    c,
                    p_term,
                    grad_norm,
                    inv_h,
                };
                // The bins are the low halves of the last column's lanes.
                let bin_j = low_halves(bin.0);
                let d = db.map(|d| F64x4(_mm256_loadu_pd(d.as_ptr())));
                (pj, support2, bin_j, d)
            };
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            // All ones for an interacting pair, r2 < (2 max(h_i, h_j))^2,
            // of a lane in use; else zero.
            let mask = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_LT_OQ>(r2.0, support2_i.max(support2_j).0),
                _mm256_cmp_pd::<_CMP_LT_OQ>(
                    _mm256_setr_pd(0.0, 1.0, 2.0, 3.0),
                    _mm256_set1_pd(lanes as f64),
                ),
            );
            let keep = F64x4(_mm256_and_pd(mask, _mm256_set1_pd(1.0)));
            let bits = _mm256_movemask_pd(mask) as usize;
            // The mask for the bins' 32-bit lanes.
            let mask32 = low_halves(mask);
            max_bin = _mm_max_epu32(max_bin, _mm_and_si128(bin_j, mask32));
            let t = pair_term(&side_i, &pj, av, d, r2);
            let f = t.f.map(|c| c * keep);
            let mf = f.map(|c| pj.m * c);
            vsig = vsig.max(t.vsig * keep);
            // The interacting pairs' records packed to the front of the
            // registers, stored at the end of the records so far.
            // SAFETY: AVX2 is there; `kept <= block`, so the four lanes
            // stored at `kept` lie within the room reserved past them.
            unsafe {
                let pack = _mm256_loadu_si256(PACK_F64[bits].as_ptr().cast());
                for (out, f) in out_f.iter().zip(&f) {
                    let packed = _mm256_permutevar8x32_epi32(_mm256_castpd_si256(f.0), pack);
                    _mm256_storeu_si256(out.add(kept).cast(), packed);
                }
                let j4 = _mm_loadu_si128(jb.as_ptr().cast());
                let packed = _mm_shuffle_epi8(j4, _mm_loadu_si128(PACK[bits].as_ptr().cast()));
                _mm_storeu_si128(out_j.add(kept).cast(), packed);
            }
            kept += usize::from(ACCEPTED[bits]);
            let (mf, dr) = (mf.map(F64x4::to_array), (t.drho * keep).to_array());
            for l in 0..lanes {
                for a in 0..3 {
                    acc[a] += mf[a][l];
                }
                drho += dr[l];
            }
        }
        // SAFETY: the `kept` records past the first were written above (the
        // stores of each block at the count of the records before it), and
        // the room reserved holds them.
        unsafe {
            pc.neighbour.set_len(first + kept);
            pc.force.iter_mut().for_each(|a| a.set_len(first + kept));
        }
        let max_neighbour_bin = {
            let mut out = [0u32; 4];
            // SAFETY: AVX2 is there; `out` holds four values.
            unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), max_bin) };
            out.into_iter().fold(0, u32::max)
        };
        let vsig = vsig.to_array().into_iter().fold(0.0, f64::max);
        HydroForce {
            acc,
            vsig,
            neighbours: kept,
            max_neighbour_bin,
            drho_dt: pi.inv_omega * drho,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{DensityParams, solve_particles};
    use crate::neighbours::PeriodicBox;
    use crate::rng::Rng;
    use crate::viscosity::AvKind;

    /// A random clump with random velocities and unequal masses, densities
    /// from the Eq. 3 iteration, and a locally varying sound speed.
    fn clump(n: usize, seed: u64) -> (KdTree, Vec<FluidParticle>) {
        let mut rng = Rng::new(seed);
        let pos: Vec<[f64; 3]> = (0..n)
            .map(|_| [rng.normal(), rng.normal(), 0.5 * rng.normal()])
            .collect();
        let vel: Vec<[f64; 3]> = (0..n)
            .map(|_| [rng.normal(), rng.normal(), rng.normal()])
            .collect();
        let m: Vec<f64> = (0..n).map(|_| 1e-3 * (1.0 + rng.uniform())).collect();
        let h0 = vec![0.3; n];
        let tree = KdTree::build(&pos, &h0, PeriodicBox::open()).unwrap();
        let all: Vec<usize> = (0..n).collect();
        let sol = solve_particles(&tree, &pos, &m, &h0, &all, &DensityParams::default()).unwrap();
        let h: Vec<f64> = sol.iter().map(|s| s.h).collect();
        let tree = KdTree::build(&pos, &h, PeriodicBox::open()).unwrap();
        let fluid = (0..n)
            .map(|i| {
                let c = 0.5 + pos[i][0].abs();
                FluidParticle::new(pos[i], vel[i], m[i], sol[i].h, sol[i].rho, sol[i].omega, c)
            })
            .collect();
        (tree, fluid)
    }

    #[test]
    fn hydro_and_viscosity_conserve_momentum_to_round_off() {
        let (tree, fluid) = clump(600, 17);
        let all: Vec<usize> = (0..fluid.len()).collect();
        for av in [
            ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap(),
            ArtificialViscosity::new(AvKind::Mu96, 0.5, 0.0).unwrap(),
        ] {
            let f = hydro_forces(&tree, &fluid, &av, &all).unwrap();
            let (mut p, mut l, mut scale_p, mut scale_l) = ([0.0f64; 3], [0.0f64; 3], 0.0, 0.0);
            for (pi, fi) in fluid.iter().zip(&f) {
                let ma = fi.acc.map(|a| a * pi.m);
                let x = pi.x;
                let torque = [
                    x[1] * ma[2] - x[2] * ma[1],
                    x[2] * ma[0] - x[0] * ma[2],
                    x[0] * ma[1] - x[1] * ma[0],
                ];
                for a in 0..3 {
                    p[a] += ma[a];
                    l[a] += torque[a];
                }
                scale_p += ma.iter().map(|c| c.abs()).sum::<f64>();
                scale_l += torque.iter().map(|c| c.abs()).sum::<f64>();
                assert!(fi.vsig >= pi.c && fi.neighbours > 1);
            }
            for a in 0..3 {
                assert!(
                    p[a].abs() < 1e-13 * scale_p,
                    "{av:?}: dP/dt = {p:?}, scale {scale_p}"
                );
                assert!(
                    l[a].abs() < 1e-13 * scale_l,
                    "{av:?}: dL/dt = {l:?}, scale {scale_l}"
                );
            }
        }
    }

    #[test]
    fn listed_pair_forces_equal_the_tree_forces_and_are_antisymmetric() {
        let (tree, fluid) = clump(800, 23);
        let pos: Vec<[f64; 3]> = fluid.iter().map(|p| p.x).collect();
        let h: Vec<f64> = fluid.iter().map(|p| p.h).collect();
        let targets: Vec<usize> = (0..fluid.len()).step_by(2).collect();
        let av = ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap();
        let mut lists = NeighbourLists::default();
        lists.fill(&tree, &pos, &h, &targets, 1.08);
        let mut pairs = PairForces::default();
        let listed = hydro_pair_forces(&lists, &fluid, &av, &targets, &mut pairs).unwrap();
        assert_eq!(listed, hydro_forces(&tree, &fluid, &av, &targets).unwrap());
        for (k, (&i, f)) in targets.iter().zip(&listed).enumerate() {
            // The pair terms sum to the acceleration; a target's pair with
            // another target is the exact opposite of that one's.
            let mut acc = [0.0; 3];
            for (j, fij) in pairs.pairs(k) {
                for a in 0..3 {
                    acc[a] += fluid[j].m * fij[a];
                }
                if j % 2 == 0 && j != i {
                    let fji = pairs.pairs(j / 2).find(|&(n, _)| n == i).unwrap().1;
                    assert_eq!(fji, fij.map(|c| -c));
                }
            }
            assert_eq!(acc, f.acc);
        }
    }

    /// Every bit of a force, for comparisons that tell -0 from +0.
    fn bits(f: &HydroForce) -> ([u64; 3], u64, u64, usize, u32) {
        (
            f.acc.map(f64::to_bits),
            f.vsig.to_bits(),
            f.drho_dt.to_bits(),
            f.neighbours,
            f.max_neighbour_bin,
        )
    }

    #[test]
    fn four_pairs_at_a_time_give_the_bits_of_one_at_a_time() {
        assert!(
            !cfg!(target_arch = "x86_64") || vector_lanes(),
            "this test needs a processor with AVX2"
        );
        // Lists of every length modulo 4, with entries beyond both supports
        // (the margin), random bins, both viscosities.
        let (_, fluid) = clump(900, 31);
        let mut rng = Rng::new(5);
        let fluid: Vec<FluidParticle> = fluid
            .into_iter()
            .map(|p| p.with_bin((4.0 * rng.uniform()) as u32))
            .collect();
        let pos: Vec<[f64; 3]> = fluid.iter().map(|p| p.x).collect();
        let h: Vec<f64> = fluid.iter().map(|p| p.h).collect();
        let tree = KdTree::build(&pos, &h, PeriodicBox::open()).unwrap();
        let targets: Vec<usize> = (0..fluid.len()).step_by(3).collect();
        let mut lists = NeighbourLists::default();
        lists.fill(&tree, &pos, &h, &targets, 1.08);
        for av in [
            ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap(),
            ArtificialViscosity::new(AvKind::Mu96, 0.5, 0.0).unwrap(),
        ] {
            let (mut one, mut four) = (PairForces::default(), PairForces::default());
            let a = listed_pair_forces(&lists, &fluid, &av, &targets, &mut one, false).unwrap();
            let b = listed_pair_forces(&lists, &fluid, &av, &targets, &mut four, vector_lanes())
                .unwrap();
            for (k, (a, b)) in a.iter().zip(&b).enumerate() {
                assert_eq!(bits(a), bits(b), "target {k}, {av:?}");
                let pairs = |p: &PairForces| -> Vec<(usize, [u64; 3])> {
                    p.pairs(k).map(|(j, f)| (j, f.map(f64::to_bits))).collect()
                };
                assert_eq!(pairs(&one), pairs(&four), "target {k}, {av:?}");
            }
        }
    }

    #[test]
    fn coincident_particles_feel_finite_forces() {
        let (tree, mut fluid) = clump(200, 4);
        fluid[1] = fluid[0];
        let pos: Vec<[f64; 3]> = fluid.iter().map(|p| p.x).collect();
        let h: Vec<f64> = fluid.iter().map(|p| p.h).collect();
        let mut tree = tree;
        tree.refit(&pos, &h).unwrap();
        let av = ArtificialViscosity::new(AvKind::Mg83, 5.0, 10.0).unwrap();
        for f in hydro_forces(&tree, &fluid, &av, &[0, 1]).unwrap() {
            assert!(f.acc.iter().all(|a| a.is_finite()) && f.vsig.is_finite());
        }
    }

    #[test]
    fn pressure_gradient_of_a_uniform_isothermal_lattice_vanishes() {
        // Periodic uniform lattice: by symmetry every acceleration is zero.
        let n = 6;
        let dx = 1.0 / n as f64;
        let pos: Vec<[f64; 3]> = (0..n * n * n)
            .map(|k| {
                [
                    (k / (n * n)) as f64 * dx,
                    ((k / n) % n) as f64 * dx,
                    (k % n) as f64 * dx,
                ]
            })
            .collect();
        let m = vec![dx * dx * dx; pos.len()];
        let b = PeriodicBox::new([Some((0.0, 1.0)); 3]).unwrap();
        let h0 = vec![0.25; pos.len()];
        let tree = KdTree::build(&pos, &h0, b).unwrap();
        let all: Vec<usize> = (0..pos.len()).collect();
        let sol = solve_particles(&tree, &pos, &m, &h0, &all, &DensityParams::default()).unwrap();
        let h: Vec<f64> = sol.iter().map(|s| s.h).collect();
        let tree = KdTree::build(&pos, &h, b).unwrap();
        let fluid: Vec<FluidParticle> = (0..pos.len())
            .map(|i| {
                FluidParticle::new(pos[i], [0.0; 3], m[i], h[i], sol[i].rho, sol[i].omega, 1.0)
            })
            .collect();
        let av = ArtificialViscosity::new(AvKind::Mu96, 1.0, 0.0).unwrap();
        for f in hydro_forces(&tree, &fluid, &av, &all).unwrap() {
            assert!(f.acc.iter().all(|a| a.abs() < 1e-10), "{:?}", f.acc);
        }
    }

    #[test]
    fn inconsistent_inputs_are_errors() {
        let (tree, fluid) = clump(50, 2);
        let av = ArtificialViscosity::new(AvKind::Mu96, 1.0, 0.0).unwrap();
        assert_eq!(
            hydro_forces(&tree, &fluid[1..], &av, &[0]),
            Err(ForceError::LengthMismatch {
                fluid: 49,
                tree: 50
            })
        );
        assert_eq!(
            hydro_forces(&tree, &fluid, &av, &[50]),
            Err(ForceError::BadTarget { index: 50, len: 50 })
        );
    }

    #[test]
    fn star_is_softened_over_epsilon_h() {
        let star = Star::new(1.0, STAR_EPSILON).unwrap();
        // h = 2: softening length 0.2, so |r|^2 + s^2 = 25.04 at r = (3, 4, 0).
        let a = star.acceleration([3.0, 4.0, 0.0], 2.0);
        let s3 = 25.04f64.powf(1.5);
        assert!((a[0] + 3.0 / s3).abs() < 1e-15 && (a[1] + 4.0 / s3).abs() < 1e-15);
        assert!((star.potential([0.0; 3], 2.0) + 5.0).abs() < 1e-12);
        // a = -grad Phi at fixed h, by finite differences.
        let (x, h, e) = ([0.3, -0.2, 0.1], 0.5, 1e-6);
        let fd = -(star.potential([x[0] + e, x[1], x[2]], h)
            - star.potential([x[0] - e, x[1], x[2]], h))
            / (2.0 * e);
        assert!((star.acceleration(x, h)[0] - fd).abs() < 1e-6);
        assert!((star.circular_speed2(2.0, 2.0) - 4.0 / 4.04f64.powf(1.5)).abs() < 1e-15);
        // The pull tends to the point mass's as h -> 0.
        assert!((star.circular_speed2(0.2, 1e-9) * 0.2 - 1.0).abs() < 1e-12);
        assert!(Star::new(1.0, 0.0).is_err());
    }
}
