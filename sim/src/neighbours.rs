//! Neighbour search: a k-d tree over particle positions whose nodes store their
//! bounding box and the largest smoothing length they contain.
//!
//! The per-node maximum `h` makes the symmetric ("scatter") search, which needs
//! every `j` with `|r_i - r_j| < 2 max(h_i, h_j)`, prune as efficiently as a
//! plain gather search even when `h` varies by orders of magnitude across a
//! disc (as in Phantom and GADGET). Queries work for any point, not only for
//! particles, and honour an optional periodic box (any subset of the axes).

use std::mem::MaybeUninit;

use rayon::prelude::*;
use thiserror::Error;

use crate::kernel::SUPPORT;

/// Largest number of particles in a leaf of the tree; the median splits
/// leave between half this and this many. A leaf's active particles share
/// one walk for their neighbour lists ([`NeighbourLists::fill`]): larger
/// leaves mean fewer walks but more candidates per target, and on the
/// reference disc (N = 2e4 to 2e5) leaves of 10-20 cost the least CPU time.
const LEAF_SIZE: usize = 20;

/// Errors building or refitting a [`KdTree`].
#[derive(Debug, Error, Clone, PartialEq)]
pub enum NeighbourError {
    /// Positions and smoothing lengths of different lengths.
    #[error("{positions} positions but {lengths} smoothing lengths")]
    LengthMismatch {
        /// Number of positions given.
        positions: usize,
        /// Number of smoothing lengths given.
        lengths: usize,
    },
    /// A position or smoothing length is NaN or infinite.
    #[error("particle {index}: non-finite position or smoothing length")]
    NonFinite {
        /// Index of the offending particle in the input arrays.
        index: usize,
    },
    /// A refit with a different number of particles than the tree holds.
    #[error("tree holds {expected} particles, refit given {got}")]
    CountChanged {
        /// Number of particles in the tree.
        expected: usize,
        /// Number of particles given to the refit.
        got: usize,
    },
    /// A periodic axis whose upper bound does not exceed its lower bound.
    #[error("periodic axis {axis}: upper bound {hi} must exceed lower bound {lo}")]
    EmptyPeriod {
        /// The axis (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
}

/// An axis-aligned box that is periodic along any subset of the axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeriodicBox {
    /// `(lower bound, period length)` of each periodic axis, `None` if open.
    axes: [Option<(f64, f64)>; 3],
}

impl PeriodicBox {
    /// No periodic axis: open boundaries everywhere.
    pub fn open() -> Self {
        PeriodicBox::default()
    }

    /// Periodic along each axis given as `Some((lo, hi))`, open along `None`.
    pub fn new(bounds: [Option<(f64, f64)>; 3]) -> Result<Self, NeighbourError> {
        let mut axes = [None; 3];
        for (axis, b) in bounds.iter().enumerate() {
            if let Some((lo, hi)) = *b {
                if !lo.is_finite() || !hi.is_finite() || hi <= lo {
                    return Err(NeighbourError::EmptyPeriod { axis, lo, hi });
                }
                axes[axis] = Some((lo, hi - lo));
            }
        }
        Ok(PeriodicBox { axes })
    }

    /// `Some((lo, hi))` for a periodic axis, `None` for an open one.
    pub fn bounds(&self, axis: usize) -> Option<(f64, f64)> {
        self.axes[axis].map(|(lo, len)| (lo, lo + len))
    }

    /// Whether no axis is periodic.
    pub fn is_open(&self) -> bool {
        self.axes.iter().all(Option::is_none)
    }

    /// `x` mapped into `[lo, hi)` along every periodic axis.
    pub fn wrap(&self, mut x: [f64; 3]) -> [f64; 3] {
        for (xa, axis) in x.iter_mut().zip(&self.axes) {
            if let Some((lo, len)) = *axis {
                let w = *xa - len * ((*xa - lo) / len).floor();
                // Rounding can land exactly on the upper bound.
                *xa = if w >= lo + len { lo } else { w };
            }
        }
        x
    }

    /// The shortest periodic image of a separation vector.
    pub fn minimum_image(&self, mut d: [f64; 3]) -> [f64; 3] {
        for (da, axis) in d.iter_mut().zip(&self.axes) {
            if let Some((_, len)) = *axis {
                *da -= len * (*da / len).round();
            }
        }
        d
    }

    /// Calls `f` with the shift of every periodic image of the box of query
    /// points `[p_lo, p_hi]` that may lie within `reach` of the box
    /// `[lo, hi]` (for a single point `p_lo = p_hi`).
    fn for_each_image(
        &self,
        (p_lo, p_hi): ([f64; 3], [f64; 3]),
        reach: f64,
        lo: [f64; 3],
        hi: [f64; 3],
        mut f: impl FnMut([f64; 3]),
    ) {
        let range = |a: usize| -> (i64, i64) {
            match self.axes[a] {
                None => (0, 0),
                Some((_, len)) => (
                    ((lo[a] - reach - p_hi[a]) / len).ceil() as i64,
                    ((hi[a] + reach - p_lo[a]) / len).floor() as i64,
                ),
            }
        };
        let shift = |a: usize, k: i64| self.axes[a].map_or(0.0, |(_, len)| k as f64 * len);
        let (rx, ry, rz) = (range(0), range(1), range(2));
        for kx in rx.0..=rx.1 {
            for ky in ry.0..=ry.1 {
                for kz in rz.0..=rz.1 {
                    f([shift(0, kx), shift(1, ky), shift(2, kz)]);
                }
            }
        }
    }
}

/// Squared distance between the boxes `[a_lo, a_hi]` and `[b_lo, b_hi]`
/// (0 if they overlap).
#[inline]
fn box_distance2((a_lo, a_hi): ([f64; 3], [f64; 3]), (b_lo, b_hi): ([f64; 3], [f64; 3])) -> f64 {
    let d = |a: usize| (a_lo[a] - b_hi[a]).max(b_lo[a] - a_hi[a]).max(0.0);
    let (dx, dy, dz) = (d(0), d(1), d(2));
    dx * dx + dy * dy + dz * dz
}

/// `p + shift`, a periodic image of `p`.
#[inline]
fn shifted(p: [f64; 3], shift: [f64; 3]) -> [f64; 3] {
    [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]
}

/// A particle as stored in tree order (`repr(C)`: four `f64` in a row,
/// which the AVX2 group walk loads at once).
#[derive(Debug, Clone, Copy)]
#[repr(C)]
struct Point {
    x: [f64; 3],
    h: f64,
}

/// A tree node: bounding box, largest `h`, its slice of points and children.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    hmax: f64,
    start: usize,
    end: usize,
    /// Index of the right child; the left child is the next node. 0 for a leaf.
    right: usize,
}

impl Node {
    /// Squared distance from `p` to the node's bounding box (0 inside).
    #[inline]
    fn distance2(&self, p: [f64; 3]) -> f64 {
        let d = |a: usize| (self.lo[a] - p[a]).max(p[a] - self.hi[a]).max(0.0);
        let (dx, dy, dz) = (d(0), d(1), d(2));
        dx * dx + dy * dy + dz * dz
    }
}

/// How far a query reaches: the pruning radius of a node and the acceptance
/// test of one point.
trait Reach {
    /// Largest distance at which any point of a node with this `hmax` can be
    /// accepted.
    fn node_reach(&self, hmax: f64) -> f64;
    /// Whether a point at squared distance `r2` with smoothing length `h` is
    /// accepted.
    fn accepts(&self, r2: f64, h: f64) -> bool;
}

/// Gather query: all points within a fixed radius.
struct Gather {
    radius: f64,
}

impl Reach for Gather {
    #[inline]
    fn node_reach(&self, _hmax: f64) -> f64 {
        self.radius
    }
    #[inline]
    fn accepts(&self, r2: f64, _h: f64) -> bool {
        r2 < self.radius * self.radius
    }
}

/// Symmetric query: all points with `r < 2 max(h_query, h_j)`.
struct Symmetric {
    h: f64,
}

impl Reach for Symmetric {
    #[inline]
    fn node_reach(&self, hmax: f64) -> f64 {
        SUPPORT * self.h.max(hmax)
    }
    #[inline]
    fn accepts(&self, r2: f64, h: f64) -> bool {
        let s = SUPPORT * self.h.max(h);
        r2 < s * s
    }
}

/// A k-d tree over particle positions with per-node bounding boxes and
/// maximum smoothing length.
#[derive(Debug, Clone)]
pub struct KdTree {
    nodes: Vec<Node>,
    /// Tree slot -> index into the arrays the tree was built from.
    index: Vec<usize>,
    /// Index into the build arrays -> the leaf (node) holding it.
    leaf: Vec<u32>,
    points: Vec<Point>,
    boundary: PeriodicBox,
}

impl KdTree {
    /// Builds the tree over `positions` with smoothing lengths `h` (use zeros
    /// for plain point sets) in the given periodic box. Positions are wrapped
    /// into the box along periodic axes.
    pub fn build(
        positions: &[[f64; 3]],
        h: &[f64],
        boundary: PeriodicBox,
    ) -> Result<Self, NeighbourError> {
        check_inputs(positions, h)?;
        let points: Vec<Point> = positions
            .iter()
            .zip(h)
            .map(|(&x, &h)| Point {
                x: boundary.wrap(x),
                h,
            })
            .collect();
        let mut index: Vec<usize> = (0..points.len()).collect();
        let nodes = if points.is_empty() {
            Vec::new()
        } else {
            build_nodes(&points, &mut index, 0)
        };
        let points = index.iter().map(|&i| points[i]).collect();
        let mut leaf = vec![0; index.len()];
        for (k, node) in nodes.iter().enumerate().filter(|(_, n)| n.right == 0) {
            for &i in &index[node.start..node.end] {
                leaf[i] = k as u32;
            }
        }
        let mut tree = KdTree {
            nodes,
            index,
            leaf,
            points,
            boundary,
        };
        tree.update_boxes();
        Ok(tree)
    }

    /// Updates positions and smoothing lengths (same particles, same order as
    /// at build) and recomputes the boxes, keeping the tree's topology. Queries
    /// stay exact; only pruning gets looser as particles move.
    pub fn refit(&mut self, positions: &[[f64; 3]], h: &[f64]) -> Result<(), NeighbourError> {
        check_inputs(positions, h)?;
        if positions.len() != self.points.len() {
            return Err(NeighbourError::CountChanged {
                expected: self.points.len(),
                got: positions.len(),
            });
        }
        if self.boundary.is_open() {
            for (p, &i) in self.points.iter_mut().zip(&self.index) {
                *p = Point {
                    x: positions[i],
                    h: h[i],
                };
            }
        } else {
            for (p, &i) in self.points.iter_mut().zip(&self.index) {
                p.x = self.boundary.wrap(positions[i]);
                p.h = h[i];
            }
        }
        self.update_boxes();
        Ok(())
    }

    /// Removes the points whose `keep` entry (indexed as the build arrays)
    /// is false, keeping the topology of the tree; the remaining points are
    /// renumbered as the arrays with the removed entries taken out (as
    /// `Vec::retain` leaves them). Cheaper than a new build when a few
    /// points go; queries stay exact.
    pub fn retain(&mut self, keep: &[bool]) -> Result<(), NeighbourError> {
        if keep.len() != self.points.len() {
            return Err(NeighbourError::CountChanged {
                expected: self.points.len(),
                got: keep.len(),
            });
        }
        let mut renumbered = vec![usize::MAX; keep.len()];
        let mut kept = 0;
        for (i, _) in keep.iter().enumerate().filter(|(_, k)| **k) {
            renumbered[i] = kept;
            kept += 1;
        }
        // Slots before each old slot that are kept.
        let mut before = Vec::with_capacity(self.points.len() + 1);
        let mut points = Vec::with_capacity(kept);
        let mut index = Vec::with_capacity(kept);
        for (slot, &i) in self.index.iter().enumerate() {
            before.push(points.len());
            if keep[i] {
                points.push(self.points[slot]);
                index.push(renumbered[i]);
            }
        }
        before.push(points.len());
        for node in &mut self.nodes {
            node.start = before[node.start];
            node.end = before[node.end];
        }
        let mut k = keep.iter();
        self.leaf.retain(|_| k.next().copied().unwrap_or(true));
        self.points = points;
        self.index = index;
        self.update_boxes();
        Ok(())
    }

    /// Renumbers the points by their slots, so that point `k` is the one
    /// in slot `k` (tree order), and returns the former index of each:
    /// arrays indexed as the build arrays are renumbered alike by
    /// `new[k] = old[order[k]]`. The tree itself is unchanged.
    pub fn renumber_by_slot(&mut self) -> Vec<usize> {
        let order = std::mem::replace(&mut self.index, (0..self.points.len()).collect());
        self.leaf = order.iter().map(|&i| self.leaf[i]).collect();
        order
    }

    /// Number of points in the tree.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the tree holds no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The periodic box the tree was built in.
    pub fn boundary(&self) -> &PeriodicBox {
        &self.boundary
    }

    /// Indices of the points in tree (spatially coherent) order.
    pub fn order(&self) -> &[usize] {
        &self.index
    }

    /// Calls `f(j, dx, r2)` for every point `j` with `|p - x_j| < radius`, where
    /// `dx = p - x_j` (nearest periodic images included; with a radius above
    /// half a period a point can appear once per image) and `r2 = |dx|^2`.
    pub fn gather(&self, p: [f64; 3], radius: f64, f: impl FnMut(usize, [f64; 3], f64)) {
        self.visit(p, &Gather { radius }, f);
    }

    /// Calls `f(j, dx, r2)` for every point `j` with
    /// `|p - x_j| < 2 max(h, h_j)`: the neighbours that interact with a
    /// particle at `p` of smoothing length `h` in the symmetric SPH sums.
    pub fn symmetric(&self, p: [f64; 3], h: f64, f: impl FnMut(usize, [f64; 3], f64)) {
        self.visit(p, &Symmetric { h }, f);
    }

    /// The points that may be symmetric neighbours, with the margin
    /// `factor`, of some query point in the box `[lo, hi]` whose smoothing
    /// lengths are at most `hmax`: every slot within
    /// `2 factor max(hmax, h_j)` of the box, image by image and in tree
    /// order within each image, with the position, index and squared
    /// support `(2 factor h_j)^2` of each, so that the per-target filters
    /// read them contiguously. `found` is cleared first.
    fn group_candidates(
        &self,
        (lo, hi): ([f64; 3], [f64; 3]),
        hmax: f64,
        factor: f64,
        found: &mut GroupCandidates,
    ) {
        found.clear();
        let Some(root) = self.nodes.first() else {
            return;
        };
        let reach = |h: f64| SUPPORT * (factor * hmax.max(h));
        // A balanced tree of under 2^63 leaves is less than 64 levels deep.
        let mut stack = [0usize; 64];
        self.boundary
            .for_each_image((lo, hi), reach(root.hmax), root.lo, root.hi, |shift| {
                let (qlo, qhi) = (shifted(lo, shift), shifted(hi, shift));
                let mut depth = 1;
                stack[0] = 0;
                while depth > 0 {
                    depth -= 1;
                    let k = stack[depth];
                    let node = &self.nodes[k];
                    let r = reach(node.hmax);
                    if box_distance2((node.lo, node.hi), (qlo, qhi)) >= r * r {
                        continue;
                    }
                    if node.right == 0 {
                        self.leaf_candidates(node.start..node.end, (qlo, qhi), hmax, factor, found);
                    } else {
                        stack[depth] = node.right;
                        stack[depth + 1] = k + 1;
                        depth += 2;
                    }
                }
                found.images.push((shift, found.j.len()));
            });
    }

    /// Appends to `found` the points of the tree slots `slots` (one leaf)
    /// within `2 factor max(hmax, h_j)` of the box `[qlo, qhi]`, in order
    /// ([`KdTree::group_candidates`]); four points at a time with AVX2
    /// (the same tests).
    #[inline]
    fn leaf_candidates(
        &self,
        slots: std::ops::Range<usize>,
        (qlo, qhi): ([f64; 3], [f64; 3]),
        hmax: f64,
        factor: f64,
        found: &mut GroupCandidates,
    ) {
        let mut first = slots.start;
        #[cfg(target_arch = "x86_64")]
        if crate::lanes::has_avx2() {
            // SAFETY: the processor has AVX2.
            first = unsafe {
                self.leaf_candidates_avx2(slots.clone(), (qlo, qhi), hmax, factor, found)
            };
        }
        for slot in first..slots.end {
            let pt = &self.points[slot];
            let r = SUPPORT * (factor * hmax.max(pt.h));
            if box_distance2((pt.x, pt.x), (qlo, qhi)) < r * r {
                let s = SUPPORT * (factor * pt.h);
                found.x.push(pt.x[0]);
                found.y.push(pt.x[1]);
                found.z.push(pt.x[2]);
                found.support2.push(s * s);
                found.j.push(self.index[slot] as u32);
            }
        }
    }

    /// [`KdTree::leaf_candidates`] for the first multiple of four of the
    /// slots, four points at a time, each four accepted ones packed to the
    /// front of a register (the tables of [`PACK_F64`] and [`PACK_LOW32`])
    /// and stored at the end of `found`; returns the first slot not done.
    ///
    /// # Safety
    /// The processor has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn leaf_candidates_avx2(
        &self,
        slots: std::ops::Range<usize>,
        (qlo, qhi): ([f64; 3], [f64; 3]),
        hmax: f64,
        factor: f64,
        found: &mut GroupCandidates,
    ) -> usize {
        use crate::lanes::F64x4;
        use std::arch::x86_64::*;
        let points = &self.points[slots.clone()];
        let index = &self.index[slots.clone()];
        let blocks = points.len() / 4;
        let (lo, hi) = (
            qlo.map(|c| _mm256_set1_pd(c)),
            qhi.map(|c| _mm256_set1_pd(c)),
        );
        let (support, factor4) = (_mm256_set1_pd(SUPPORT), _mm256_set1_pd(factor));
        let (hmax4, zero) = (_mm256_set1_pd(hmax), _mm256_setzero_pd());
        for v in [
            &mut found.x,
            &mut found.y,
            &mut found.z,
            &mut found.support2,
        ] {
            v.reserve(4 * blocks);
        }
        found.j.reserve(4 * blocks);
        for (pts, idx) in points.chunks_exact(4).zip(index.chunks_exact(4)) {
            // SAFETY: AVX2 is there; a `Point` is four f64 (`repr(C)`),
            // `idx` four usize, and each array of `found` has room for four
            // more values (reserved above, at most four per block).
            unsafe {
                // Rows (x, y, z, h) of the four points, transposed.
                let row = |k: usize| F64x4(_mm256_loadu_pd(pts[k].x.as_ptr()));
                let [x0, x1, x2, h] = F64x4::transpose([0, 1, 2, 3].map(row)).map(|c| c.0);
                let x = [x0, x1, x2];
                // box_distance2 of the point and the box, lane by lane.
                let dist = |k: usize| {
                    let d = _mm256_max_pd(_mm256_sub_pd(x[k], hi[k]), _mm256_sub_pd(lo[k], x[k]));
                    _mm256_max_pd(d, zero)
                };
                let (dx, dy, dz) = (dist(0), dist(1), dist(2));
                let d2 = _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                    _mm256_mul_pd(dz, dz),
                );
                let r = _mm256_mul_pd(support, _mm256_mul_pd(factor4, _mm256_max_pd(hmax4, h)));
                let bits = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d2, _mm256_mul_pd(r, r)))
                    as usize;
                let s = _mm256_mul_pd(support, _mm256_mul_pd(factor4, h));
                let pack = _mm256_loadu_si256(PACK_F64[bits].as_ptr().cast());
                let packed = |v: __m256d| {
                    _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(v), pack))
                };
                let n = bits.count_ones() as usize;
                for (out, v) in [
                    (&mut found.x, x[0]),
                    (&mut found.y, x[1]),
                    (&mut found.z, x[2]),
                    (&mut found.support2, _mm256_mul_pd(s, s)),
                ] {
                    let len = out.len();
                    _mm256_storeu_pd(out.as_mut_ptr().add(len), packed(v));
                    out.set_len(len + n);
                }
                let j = _mm256_loadu_si256(idx.as_ptr().cast());
                let low = _mm256_loadu_si256(PACK_LOW32[bits].as_ptr().cast());
                let j = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(j, low));
                let len = found.j.len();
                _mm_storeu_si128(found.j.as_mut_ptr().add(len).cast(), j);
                found.j.set_len(len + n);
            }
        }
        slots.start + 4 * blocks
    }

    fn visit<R: Reach>(&self, p: [f64; 3], reach: &R, mut f: impl FnMut(usize, [f64; 3], f64)) {
        let Some(root) = self.nodes.first() else {
            return;
        };
        let p = self.boundary.wrap(p);
        let root_reach = reach.node_reach(root.hmax);
        let mut stack = Vec::with_capacity(64);
        self.boundary
            .for_each_image((p, p), root_reach, root.lo, root.hi, |shift| {
                let q = shifted(p, shift);
                stack.push(0usize);
                while let Some(k) = stack.pop() {
                    let node = &self.nodes[k];
                    let r = reach.node_reach(node.hmax);
                    if node.distance2(q) >= r * r {
                        continue;
                    }
                    if node.right == 0 {
                        for slot in node.start..node.end {
                            let pt = &self.points[slot];
                            let dx = [q[0] - pt.x[0], q[1] - pt.x[1], q[2] - pt.x[2]];
                            let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
                            if reach.accepts(r2, pt.h) {
                                f(self.index[slot], dx, r2);
                            }
                        }
                    } else {
                        stack.push(node.right);
                        stack.push(k + 1);
                    }
                }
            });
    }

    /// Recomputes boxes and `hmax` bottom-up (children follow their parent in
    /// the node array, so a reverse pass sees children first).
    fn update_boxes(&mut self) {
        for k in (0..self.nodes.len()).rev() {
            let node = self.nodes[k];
            let (lo, hi, hmax) = if node.right == 0 {
                bounds(&self.points[node.start..node.end])
            } else {
                let (a, b) = (&self.nodes[k + 1], &self.nodes[node.right]);
                (
                    std::array::from_fn(|i| smaller(a.lo[i], b.lo[i])),
                    std::array::from_fn(|i| larger(a.hi[i], b.hi[i])),
                    larger(a.hmax, b.hmax),
                )
            };
            let n = &mut self.nodes[k];
            n.lo = lo;
            n.hi = hi;
            n.hmax = hmax;
        }
    }
}

fn check_inputs(positions: &[[f64; 3]], h: &[f64]) -> Result<(), NeighbourError> {
    if positions.len() != h.len() {
        return Err(NeighbourError::LengthMismatch {
            positions: positions.len(),
            lengths: h.len(),
        });
    }
    // `0 c` is a zero for a finite `c` and NaN otherwise: one pass without
    // a branch per point, then the search for the first bad one if any.
    let all_finite = positions.iter().zip(h).fold(true, |ok, (x, &h)| {
        ok & (0.0 * x[0] + 0.0 * x[1] + 0.0 * x[2] + 0.0 * h == 0.0)
    });
    if all_finite {
        return Ok(());
    }
    match positions
        .iter()
        .zip(h)
        .position(|(x, h)| !(x.iter().all(|c| c.is_finite()) && h.is_finite()))
    {
        Some(index) => Err(NeighbourError::NonFinite { index }),
        None => Ok(()),
    }
}

/// The smaller of two numbers that are not NaN (the tree's are finite):
/// one compare and select, where `f64::min` also handles NaN.
#[inline(always)]
fn smaller(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

/// The larger of two numbers that are not NaN ([`smaller`]).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

/// Bounding box and largest `h` of a set of (finite) points.
fn bounds(points: &[Point]) -> ([f64; 3], [f64; 3], f64) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut hmax = 0.0f64;
    for p in points {
        for a in 0..3 {
            lo[a] = smaller(lo[a], p.x[a]);
            hi[a] = larger(hi[a], p.x[a]);
        }
        hmax = larger(hmax, p.h);
    }
    (lo, hi, hmax)
}

/// Targets per parallel task in the loops over the active particles of a
/// step: small enough that a few active particles still spread over every
/// core, large enough to amortise the task. The loops make each batch a
/// task of its own (`with_max_len(1)`), so that a worker that finishes
/// early takes the next batch: rayon's adaptive splitting would hand each
/// worker a few long runs of batches, and one of two workers would wait at
/// the end of each loop.
pub(crate) fn batch_len(targets: usize) -> usize {
    (targets / (8 * rayon::current_num_threads())).clamp(1, 256)
}

/// The symmetric neighbours of a set of targets with a margin, so that the
/// density iteration and the force loop of a step share one search; the
/// targets in one leaf of the tree share one walk.
///
/// Target `k` lists, in tree order, every `j` with
/// `|x_k - x_j| < 2 factor max(h_k, h_j)` for the smoothing lengths of the
/// build, with the separation `x_k - x_j`, as [`KdTree::symmetric`] would
/// find them with `factor h`. Filtering a list by a smaller radius gives the
/// points, in the order, that a tree query of that radius gives.
#[derive(Debug, Clone, Default)]
pub struct NeighbourLists {
    factor: f64,
    /// Number of particles of the fill: every entry is below it.
    particles: usize,
    /// Target `k`'s entries: `(chunk, start, end)`.
    location: Vec<(u32, u32, u32)>,
    /// The lists of batches of leaves; chunks beyond those in use keep
    /// their memory for the next fill.
    chunks: Vec<ListChunk>,
    /// Chunks in use.
    used: usize,
}

/// The lists of the targets of a batch of leaves.
#[derive(Debug, Clone, Default)]
struct ListChunk {
    j: Vec<u32>,
    /// The separations `x_k - x_j`, one array per axis.
    dx: [Vec<f64>; 3],
    /// `(k, start, end)` of each target of the batch.
    targets: Vec<(u32, u32, u32)>,
    found: GroupCandidates,
    /// One target's tests of its candidates in one image, 0 or 1 each
    /// ([`GroupCandidates::filter`]).
    accepted: Vec<u64>,
    /// The numbers of the candidates that one target accepts in one image.
    kept: Vec<u32>,
}

/// For each 4-bit set of accepted lanes, the byte shuffle that moves the
/// 32-bit lanes of the set, in order, to the front of a register.
#[cfg(target_arch = "x86_64")]
pub(crate) const PACK: [[u8; 16]; 16] = {
    let mut table = [[0x80; 16]; 16];
    let mut bits = 0;
    while bits < 16 {
        let (mut lane, mut to) = (0, 0);
        while lane < 4 {
            if bits & (1 << lane) != 0 {
                let mut byte = 0;
                while byte < 4 {
                    table[bits][4 * to + byte] = (4 * lane + byte) as u8;
                    byte += 1;
                }
                to += 1;
            }
            lane += 1;
        }
        bits += 1;
    }
    table
};

/// The number of accepted lanes of each 4-bit set.
#[cfg(target_arch = "x86_64")]
pub(crate) const ACCEPTED: [u8; 16] = [0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4];

/// For each 4-bit set of accepted lanes, the 32-bit lane permutation that
/// moves the 64-bit lanes of the set, in order, to the front of a register.
#[cfg(target_arch = "x86_64")]
pub(crate) const PACK_F64: [[u32; 8]; 16] = pack_table(2);

/// For each 4-bit set of accepted 64-bit lanes, the 32-bit lane
/// permutation that moves the low halves of the set, in order, to the
/// front of a register.
#[cfg(target_arch = "x86_64")]
const PACK_LOW32: [[u32; 8]; 16] = pack_table(1);

/// The permutation tables of [`PACK_F64`] (`width` 2: both halves of each
/// accepted 64-bit lane) and [`PACK_LOW32`] (`width` 1: its low half).
#[cfg(target_arch = "x86_64")]
const fn pack_table(width: usize) -> [[u32; 8]; 16] {
    let mut table = [[0; 8]; 16];
    let mut bits = 0;
    while bits < 16 {
        let (mut lane, mut to) = (0, 0);
        while lane < 4 {
            if bits & (1 << lane) != 0 {
                let mut half = 0;
                while half < width {
                    table[bits][width * to + half] = (2 * lane + half) as u32;
                    half += 1;
                }
                to += 1;
            }
            lane += 1;
        }
        bits += 1;
    }
    table
}

/// The candidates of a group walk, in structure-of-arrays form: position,
/// index and squared support `(2 factor h_j)^2` of each, and for each
/// periodic image its shift and the end of its candidates.
#[derive(Debug, Clone, Default)]
struct GroupCandidates {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    support2: Vec<f64>,
    j: Vec<u32>,
    images: Vec<([f64; 3], usize)>,
}

impl GroupCandidates {
    fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.support2.clear();
        self.j.clear();
        self.images.clear();
    }

    /// Writes to the front of `kept`, in order, the numbers of the
    /// candidates in `range` within `2 factor max(h_i, h_j)` of `q` (a
    /// target's image, `support2_i = (2 factor h_i)^2`), and returns how
    /// many there are. `accepted` and `kept` hold a slot for every
    /// candidate. Without a branch per candidate: with AVX2 four tests at
    /// a time pack the accepted numbers ([`GroupCandidates::filter_avx2`]);
    /// else two passes, the tests, independent of each other and so
    /// computed two to a vector register, into `accepted`, then a
    /// compaction that writes every candidate's number and advances past
    /// the accepted ones. Both make the same tests: the same lists. Out of
    /// line: inlined into the loop over targets it costs more
    /// instructions.
    #[inline(never)]
    fn filter(
        &self,
        q: [f64; 3],
        support2_i: f64,
        range: std::ops::Range<usize>,
        accepted: &mut [u64],
        kept: &mut [u32],
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if crate::lanes::has_avx2() {
            // SAFETY: the processor has AVX2.
            return unsafe { self.filter_avx2(q, support2_i, range, kept) };
        }
        self.filter_two_passes(q, support2_i, range, accepted, kept)
    }

    /// [`GroupCandidates::filter`] four candidates at a time, in one pass:
    /// the same tests, whose four results select, from a table, the
    /// shuffle that packs the accepted numbers to the front of a register
    /// stored at the end of `kept` so far.
    ///
    /// # Safety
    /// The processor has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn filter_avx2(
        &self,
        q: [f64; 3],
        support2_i: f64,
        range: std::ops::Range<usize>,
        kept: &mut [u32],
    ) -> usize {
        use std::arch::x86_64::*;
        let m = range.len();
        let axes = [&self.x, &self.y, &self.z].map(|a| &a[range.clone()]);
        let support2 = &self.support2[range.clone()];
        let kept = &mut kept[..m];
        let (q4, s2i) = (q.map(|c| _mm256_set1_pd(c)), _mm256_set1_pd(support2_i));
        let mut count = 0;
        let blocks = m / 4;
        let mut numbers = _mm_add_epi32(
            _mm_set1_epi32(range.start as i32),
            _mm_setr_epi32(0, 1, 2, 3),
        );
        let out = kept.as_mut_ptr();
        for k in (0..4 * blocks).step_by(4) {
            // SAFETY: AVX2 is there; every axis and `support2` hold `m`
            // values, four at `k <= m - 4`, and `kept` four at
            // `count <= k`.
            unsafe {
                let load = |a: &[f64]| _mm256_loadu_pd(a.as_ptr().add(k));
                let d = [(q4[0], axes[0]), (q4[1], axes[1]), (q4[2], axes[2])]
                    .map(|(q, c)| _mm256_sub_pd(q, load(c)));
                let r2 = _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(d[0], d[0]), _mm256_mul_pd(d[1], d[1])),
                    _mm256_mul_pd(d[2], d[2]),
                );
                let accept = _mm256_or_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(r2, s2i),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(r2, load(support2)),
                );
                let bits = _mm256_movemask_pd(accept) as usize;
                let packed = _mm_shuffle_epi8(numbers, _mm_loadu_si128(PACK[bits].as_ptr().cast()));
                _mm_storeu_si128(out.add(count).cast(), packed);
                count += usize::from(ACCEPTED[bits]);
                numbers = _mm_add_epi32(numbers, _mm_set1_epi32(4));
            }
        }
        for c in 4 * blocks..m {
            let dx = [0, 1, 2].map(|a| q[a] - axes[a][c]);
            let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
            kept[count] = (range.start + c) as u32;
            count += usize::from((r2 < support2_i) | (r2 < support2[c]));
        }
        count
    }

    /// [`GroupCandidates::filter`] in two passes.
    #[inline(always)]
    fn filter_two_passes(
        &self,
        q: [f64; 3],
        support2_i: f64,
        range: std::ops::Range<usize>,
        accepted: &mut [u64],
        kept: &mut [u32],
    ) -> usize {
        let xs = &self.x[range.clone()];
        let m = xs.len();
        if m == 0 {
            return 0;
        }
        let (ys, zs) = (&self.y[range.start..][..m], &self.z[range.start..][..m]);
        let support2 = &self.support2[range.start..][..m];
        let accepted = &mut accepted[..m];
        for c in 0..m {
            let dx = [q[0] - xs[c], q[1] - ys[c], q[2] - zs[c]];
            let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
            // r2 < (2 factor max(h_i, h_j))^2, both supports being
            // monotonic in h.
            accepted[c] = u64::from((r2 < support2_i) | (r2 < support2[c]));
        }
        let kept = &mut kept[..m];
        let mut count = 0;
        for (c, &a) in accepted.iter().enumerate() {
            kept[count.min(m - 1)] = (range.start + c) as u32;
            count += a as usize;
        }
        count
    }
}

impl GroupCandidates {
    /// Appends the candidates `kept` (numbers below the candidates' count)
    /// to a list of a target's image at `q`: their indices to `j`, their
    /// separations `q - x` to `dx`. Four at a time with AVX2 (the same
    /// subtractions).
    fn append(&self, q: [f64; 3], kept: &[u32], j: &mut Vec<u32>, dx: &mut [Vec<f64>; 3]) {
        let n = kept.len();
        j.reserve(n);
        dx.iter_mut().for_each(|d| d.reserve(n));
        let [ox, oy, oz] = dx;
        let out_j = &mut j.spare_capacity_mut()[..n];
        let [sx, sy, sz] = [ox, oy, oz].map(|d| &mut d.spare_capacity_mut()[..n]);
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if crate::lanes::has_avx2() {
            // SAFETY: the processor has AVX2, and every number of `kept`
            // is below the candidates' count.
            done = unsafe { self.append_avx2(q, kept, out_j, [&mut *sx, &mut *sy, &mut *sz]) };
        }
        for (k, &c) in kept.iter().enumerate().skip(done) {
            let c = c as usize;
            out_j[k].write(self.j[c]);
            sx[k].write(q[0] - self.x[c]);
            sy[k].write(q[1] - self.y[c]);
            sz[k].write(q[2] - self.z[c]);
        }
        // SAFETY: the `n` entries past each array's length were written
        // above, four at a time and then one at a time, within the room
        // reserved.
        unsafe {
            j.set_len(j.len() + n);
            dx.iter_mut().for_each(|d| d.set_len(d.len() + n));
        }
    }

    /// The first multiple of four of [`GroupCandidates::append`]'s
    /// entries, written four at a time; returns how many.
    ///
    /// # Safety
    /// The processor has AVX2, and every number of `kept` is below the
    /// candidates' count.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn append_avx2(
        &self,
        q: [f64; 3],
        kept: &[u32],
        j: &mut [MaybeUninit<u32>],
        dx: [&mut [MaybeUninit<f64>]; 3],
    ) -> usize {
        use std::arch::x86_64::*;
        let blocks = kept.len() / 4;
        let axes = [&self.x, &self.y, &self.z];
        for b in 0..blocks {
            let k = 4 * b;
            // SAFETY: AVX2 is there; the four numbers at `k` index the
            // candidates, and the outputs hold four values at `k`.
            unsafe {
                let c = _mm_loadu_si128(kept[k..k + 4].as_ptr().cast());
                let jc = _mm_i32gather_epi32::<4>(self.j.as_ptr().cast(), c);
                _mm_storeu_si128(j[k..k + 4].as_mut_ptr().cast(), jc);
                for a in 0..3 {
                    let x = _mm256_i32gather_pd::<8>(axes[a].as_ptr(), c);
                    let d = _mm256_sub_pd(_mm256_set1_pd(q[a]), x);
                    _mm256_storeu_pd(dx[a][k..k + 4].as_mut_ptr().cast(), d);
                }
            }
        }
        4 * blocks
    }
}

impl NeighbourLists {
    /// Replaces the lists by those of `targets` (indices into `positions`
    /// and `h`, the arrays `tree` holds) with the margin `factor >= 1`,
    /// found in parallel, reusing the memory of the previous lists.
    pub fn fill(
        &mut self,
        tree: &KdTree,
        positions: &[[f64; 3]],
        h: &[f64],
        targets: &[usize],
        factor: f64,
    ) {
        // Targets sorted by leaf; each run of one leaf is a group.
        let mut by_leaf: Vec<(u32, u32)> = targets
            .iter()
            .enumerate()
            .map(|(k, &i)| (tree.leaf[i], k as u32))
            .collect();
        by_leaf.sort_unstable();
        let groups: Vec<&[(u32, u32)]> = by_leaf.chunk_by(|a, b| a.0 == b.0).collect();
        let batch = batch_len(groups.len());
        self.used = groups.len().div_ceil(batch);
        if self.chunks.len() < self.used {
            self.chunks.resize_with(self.used, ListChunk::default);
        }
        self.chunks[..self.used]
            .par_iter_mut()
            .zip(groups.par_chunks(batch))
            .with_max_len(1)
            .for_each(|(c, groups)| {
                c.j.clear();
                c.dx.iter_mut().for_each(Vec::clear);
                c.targets.clear();
                for group in groups {
                    c.fill_group(tree, (positions, h), targets, group, factor);
                }
            });
        self.location.clear();
        self.location.resize(targets.len(), (0, 0, 0));
        for (c, chunk) in self.chunks[..self.used].iter().enumerate() {
            for &(k, start, end) in &chunk.targets {
                self.location[k as usize] = (c as u32, start, end);
            }
        }
        self.factor = factor;
        self.particles = positions.len();
    }

    /// Number of particles the lists were filled from (every listed index
    /// is below it).
    pub fn particles(&self) -> usize {
        self.particles
    }

    /// The margin the lists were built with.
    pub fn factor(&self) -> f64 {
        self.factor
    }

    /// Number of targets.
    pub fn len(&self) -> usize {
        self.location.len()
    }

    /// Whether there is no target.
    pub fn is_empty(&self) -> bool {
        self.location.is_empty()
    }

    /// Calls `f(j)` for every entry of every target, in parallel (an entry
    /// may be seen once per target that lists it).
    pub fn par_for_each_neighbour(&self, f: impl Fn(usize) + Sync) {
        self.chunks[..self.used]
            .par_iter()
            .with_max_len(1)
            .for_each(|c| c.j.iter().for_each(|&j| f(j as usize)));
    }

    /// Calls `f(j, dx, r2)` for every entry of the `k`-th target, in tree
    /// order, with `dx = x_k - x_j` and `r2 = |dx|^2`.
    #[inline]
    pub fn for_each(&self, k: usize, mut f: impl FnMut(usize, [f64; 3], f64)) {
        let (j, [dx, dy, dz]) = self.entries(k);
        for (k, &j) in j.iter().enumerate() {
            let dx = [dx[k], dy[k], dz[k]];
            let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
            f(j as usize, dx, r2);
        }
    }

    /// The entries of the `k`-th target, in tree order: the indices `j`
    /// and the separations `x_k - x_j`, axis by axis (all as long).
    #[inline]
    pub(crate) fn entries(&self, k: usize) -> (&[u32], [&[f64]; 3]) {
        let (c, start, end) = self.location[k];
        let c = &self.chunks[c as usize];
        let range = start as usize..end as usize;
        let [dx, dy, dz] = &c.dx;
        let n = range.len();
        let dx = [dx, dy, dz].map(|d| &d[range.start..][..n]);
        (&c.j[range], dx)
    }
}

impl ListChunk {
    /// Appends the lists of the targets `(leaf, k)` of one leaf: one walk
    /// for the box of the group, then each target's filter of its
    /// candidates.
    fn fill_group(
        &mut self,
        tree: &KdTree,
        (positions, h): (&[[f64; 3]], &[f64]),
        targets: &[usize],
        group: &[(u32, u32)],
        factor: f64,
    ) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut hmax = 0.0f64;
        for &(_, k) in group {
            let i = targets[k as usize];
            let p = tree.boundary.wrap(positions[i]);
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
            hmax = hmax.max(h[i]);
        }
        tree.group_candidates((lo, hi), hmax, factor, &mut self.found);
        let found = &self.found;
        let n = found.j.len();
        if self.kept.len() < n {
            self.kept.resize(n, 0);
            self.accepted.resize(n, 0);
        }
        let (kept, accepted) = (&mut self.kept[..n], &mut self.accepted[..n]);
        for &(_, k) in group {
            let i = targets[k as usize];
            let p = tree.boundary.wrap(positions[i]);
            let s = SUPPORT * (factor * h[i]);
            let support2_i = s * s;
            let start = self.j.len() as u32;
            let mut first = 0;
            for &(shift, end) in &found.images {
                let q = shifted(p, shift);
                let count = found.filter(q, support2_i, first..end, accepted, kept);
                found.append(q, &kept[..count], &mut self.j, &mut self.dx);
                first = end;
            }
            self.targets.push((k, start, self.j.len() as u32));
        }
    }
}

/// Subtrees larger than this are built in parallel.
const PARALLEL_BUILD: usize = 8192;

/// Sorts `index` (the points of one subtree, the first at global slot
/// `offset`) into k-d order and returns the subtree's nodes in pre-order,
/// splitting at the median of the widest axis; large subtrees build their
/// two halves in parallel.
fn build_nodes(points: &[Point], index: &mut [usize], offset: usize) -> Vec<Node> {
    if index.len() <= PARALLEL_BUILD {
        let mut nodes = Vec::with_capacity(2 * index.len() / LEAF_SIZE + 1);
        split(&mut nodes, points, index, offset);
        return nodes;
    }
    let mid = median_split(points, index);
    let (left, right) = index.split_at_mut(mid);
    let (l, r) = rayon::join(
        || build_nodes(points, left, offset),
        || build_nodes(points, right, offset + mid),
    );
    let mut nodes = Vec::with_capacity(1 + l.len() + r.len());
    nodes.push(Node {
        lo: [0.0; 3],
        hi: [0.0; 3],
        hmax: 0.0,
        start: offset,
        end: offset + index.len(),
        right: 1 + l.len(),
    });
    let shift = |mut n: Node, by: usize| {
        if n.right != 0 {
            n.right += by;
        }
        n
    };
    let l_len = l.len();
    nodes.extend(l.into_iter().map(|n| shift(n, 1)));
    nodes.extend(r.into_iter().map(|n| shift(n, 1 + l_len)));
    nodes
}

/// Appends the node for `index` (whose first point is at global slot
/// `offset`) and, recursively, its children, in pre-order.
fn split(nodes: &mut Vec<Node>, points: &[Point], index: &mut [usize], offset: usize) {
    let k = nodes.len();
    nodes.push(Node {
        lo: [0.0; 3],
        hi: [0.0; 3],
        hmax: 0.0,
        start: offset,
        end: offset + index.len(),
        right: 0,
    });
    if index.len() <= LEAF_SIZE {
        return;
    }
    let mid = median_split(points, index);
    let (left, right) = index.split_at_mut(mid);
    split(nodes, points, left, offset);
    nodes[k].right = nodes.len();
    split(nodes, points, right, offset + mid);
}

/// Partitions `index` about the median of the widest axis of its points;
/// returns the position of the median.
fn median_split(points: &[Point], index: &mut [usize]) -> usize {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in index.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(points[i].x[a]);
            hi[a] = hi[a].max(points[i].x[a]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    let mid = index.len() / 2;
    index.select_nth_unstable_by(mid, |&i, &j| {
        points[i].x[axis].total_cmp(&points[j].x[axis])
    });
    mid
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Random points in the unit cube with `h` spanning a factor `10^1.5`.
    fn random_set(n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<f64>) {
        let mut rng = Rng::new(seed);
        let pos = (0..n)
            .map(|_| [rng.uniform(), rng.uniform(), rng.uniform()])
            .collect();
        let h = (0..n)
            .map(|_| 0.01 * 10f64.powf(1.5 * rng.uniform()))
            .collect();
        (pos, h)
    }

    /// All `(j, image)` pairs within reach, trying the images at -1, 0, +1
    /// periods along periodic axes (enough for reaches below one period).
    fn brute_force(
        pos: &[[f64; 3]],
        boundary: &PeriodicBox,
        p: [f64; 3],
        accept: impl Fn(usize, f64) -> bool,
    ) -> Vec<usize> {
        let shifts = |a: usize| -> Vec<f64> {
            match boundary.bounds(a) {
                Some((lo, hi)) => vec![lo - hi, 0.0, hi - lo],
                None => vec![0.0],
            }
        };
        let mut v = Vec::new();
        for (j, x) in pos.iter().enumerate() {
            let d = boundary.minimum_image([p[0] - x[0], p[1] - x[1], p[2] - x[2]]);
            for sx in shifts(0) {
                for sy in shifts(1) {
                    for sz in shifts(2) {
                        let e = [d[0] + sx, d[1] + sy, d[2] + sz];
                        if accept(j, e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) {
                            v.push(j);
                        }
                    }
                }
            }
        }
        v
    }

    fn found(f: impl FnOnce(&mut dyn FnMut(usize, [f64; 3], f64))) -> Vec<usize> {
        let mut v = Vec::new();
        f(&mut |j, dx, r2| {
            assert!((dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2] - r2).abs() < 1e-15);
            v.push(j)
        });
        v.sort_unstable();
        v
    }

    fn check_against_brute_force(boundary: PeriodicBox, seed: u64) {
        let (pos, h) = random_set(2000, seed);
        let tree = KdTree::build(&pos, &h, boundary).unwrap();
        let mut rng = Rng::new(seed + 1);
        for k in 0..200 {
            // Half the queries on particles, half on arbitrary points.
            let (p, hq) = if k % 2 == 0 {
                (pos[k], h[k])
            } else {
                let q = [rng.uniform(), rng.uniform(), rng.uniform()];
                (q, 0.01 + 0.2 * rng.uniform())
            };
            let radius = 2.0 * hq;
            let g = found(|f| tree.gather(p, radius, f));
            let gb = brute_force(&pos, &boundary, p, |_, r2| r2 < radius * radius);
            assert_eq!(g, gb, "gather around {p:?}");
            let s = found(|f| tree.symmetric(p, hq, f));
            let sb = brute_force(&pos, &boundary, p, |j, r2| {
                r2 < 4.0 * hq.max(h[j]) * hq.max(h[j])
            });
            assert_eq!(s, sb, "symmetric around {p:?}");
        }
    }

    #[test]
    fn matches_brute_force_open() {
        check_against_brute_force(PeriodicBox::open(), 7);
    }

    #[test]
    fn matches_brute_force_periodic_in_y_and_z() {
        let b = PeriodicBox::new([None, Some((0.0, 1.0)), Some((0.0, 1.0))]).unwrap();
        check_against_brute_force(b, 11);
    }

    #[test]
    fn parallel_build_matches_brute_force() {
        let (pos, h) = random_set(3 * PARALLEL_BUILD, 21);
        let tree = KdTree::build(&pos, &h, PeriodicBox::open()).unwrap();
        let mut seen = vec![false; pos.len()];
        for &i in tree.order() {
            seen[i] = true;
        }
        assert!(seen.iter().all(|&s| s), "order is a permutation");
        for i in (0..pos.len()).step_by(997) {
            let s = found(|f| tree.symmetric(pos[i], h[i], f));
            let sb = brute_force(&pos, &PeriodicBox::open(), pos[i], |j, r2| {
                r2 < 4.0 * h[i].max(h[j]) * h[i].max(h[j])
            });
            assert_eq!(s, sb);
        }
    }

    #[test]
    fn renumbered_by_slot_the_tree_serves_the_permuted_points() {
        let (pos, h) = random_set(2000, 41);
        let b = PeriodicBox::new([Some((0.0, 1.0)), None, None]).unwrap();
        let mut tree = KdTree::build(&pos, &h, b).unwrap();
        let order = tree.renumber_by_slot();
        let mut seen = vec![false; pos.len()];
        order.iter().for_each(|&i| seen[i] = true);
        assert!(seen.iter().all(|&s| s), "order is a permutation");
        assert!(tree.order().iter().enumerate().all(|(k, &i)| k == i));
        let pos: Vec<[f64; 3]> = order.iter().map(|&i| pos[i]).collect();
        let h: Vec<f64> = order.iter().map(|&i| h[i]).collect();
        // The brute-force symmetric neighbours of particle `i` at `at`.
        let expected = |at: &[[f64; 3]], i: usize| {
            brute_force(at, &b, at[i], |j, r2| {
                r2 < 4.0 * h[i].max(h[j]) * h[i].max(h[j])
            })
        };
        for i in (0..pos.len()).step_by(37) {
            let s = found(|f| tree.symmetric(pos[i], h[i], f));
            assert_eq!(s, expected(&pos, i), "particle {i}");
        }
        // The renumbered points' lists match the brute-force ones as well
        // (the lists read the leaves through the renumbered `leaf`), and a
        // refit with the renumbered arrays keeps every query exact.
        let targets: Vec<usize> = (0..pos.len()).step_by(7).collect();
        let mut lists = NeighbourLists::default();
        lists.fill(&tree, &pos, &h, &targets, 1.0);
        for (k, &i) in targets.iter().enumerate() {
            let listed = found(|f| lists.for_each(k, f));
            assert_eq!(listed, expected(&pos, i), "target {i}");
        }
        let moved: Vec<[f64; 3]> = pos
            .iter()
            .map(|x| [x[0] + 0.01, x[1], x[2] - 0.02])
            .collect();
        tree.refit(&moved, &h).unwrap();
        for i in (0..pos.len()).step_by(53) {
            let s = found(|f| tree.symmetric(moved[i], h[i], f));
            assert_eq!(s, expected(&moved, i), "moved particle {i}");
        }
    }

    /// Lists with the margin `factor` of a random subset of targets: each
    /// holds exactly the brute-force neighbours within
    /// `2 factor max(h_i, h_j)`, and filtered to `factor = 1` it is the
    /// tree's symmetric query, entry by entry and in order.
    fn check_lists(boundary: PeriodicBox, seed: u64) {
        let (pos, h) = random_set(3000, seed);
        let tree = KdTree::build(&pos, &h, boundary).unwrap();
        let mut rng = Rng::new(seed + 1);
        let targets: Vec<usize> = (0..pos.len()).filter(|_| rng.uniform() < 0.3).collect();
        let factor = 1.08;
        let mut lists = NeighbourLists::default();
        // A first fill of other targets leaves memory that the second reuses.
        lists.fill(&tree, &pos, &h, &[5, 900, 17], factor);
        lists.fill(&tree, &pos, &h, &targets, factor);
        assert_eq!(lists.len(), targets.len());
        for (k, &i) in targets.iter().enumerate() {
            let listed = found(|f| lists.for_each(k, f));
            let sb = brute_force(&pos, &boundary, pos[i], |j, r2| {
                let s = 2.0 * factor * h[i].max(h[j]);
                r2 < s * s
            });
            assert_eq!(listed, sb, "target {i}");
            let mut filtered = Vec::new();
            lists.for_each(k, |j, dx, r2| {
                let s = 2.0 * h[i].max(h[j]);
                if r2 < s * s {
                    filtered.push((j, dx));
                }
            });
            let mut direct = Vec::new();
            tree.symmetric(pos[i], h[i], |j, dx, _| direct.push((j, dx)));
            assert_eq!(filtered, direct, "target {i}");
        }
    }

    #[test]
    fn the_filter_four_at_a_time_keeps_what_two_passes_keep() {
        #[cfg(target_arch = "x86_64")]
        {
            assert!(
                crate::lanes::has_avx2(),
                "this test needs a processor with AVX2"
            );
            let mut rng = Rng::new(9);
            let mut found = GroupCandidates::default();
            for _ in 0..300 {
                let (p, h) = (rng.uniform(), 0.05 + 0.2 * rng.uniform());
                found.x.push(p);
                found.y.push(rng.uniform());
                found.z.push(rng.uniform());
                found.support2.push(4.0 * h * h);
                found.j.push(found.j.len() as u32);
            }
            let (mut accepted, mut one, mut four) = (vec![0; 300], vec![0; 300], vec![0; 300]);
            for start in 0..40 {
                let range = start..300 - 3 * start;
                let q = [rng.uniform(), rng.uniform(), rng.uniform()];
                let s2 = 0.3 * rng.uniform();
                let n = found.filter_two_passes(q, s2, range.clone(), &mut accepted, &mut one);
                // SAFETY: the processor has AVX2 (asserted above).
                let m = unsafe { found.filter_avx2(q, s2, range, &mut four) };
                assert!(n > 0 && n < 300 - 4 * start, "{n} of a range from {start}");
                assert_eq!(one[..n], four[..m], "range from {start}");
            }
        }
    }

    #[test]
    fn lists_match_brute_force_and_the_tree_open() {
        check_lists(PeriodicBox::open(), 31);
    }

    #[test]
    fn lists_match_brute_force_and_the_tree_periodic() {
        let b = PeriodicBox::new([Some((0.0, 1.0)), None, Some((0.0, 1.0))]).unwrap();
        check_lists(b, 37);
    }

    #[test]
    fn refit_keeps_queries_exact() {
        let (mut pos, h) = random_set(500, 3);
        let mut tree = KdTree::build(&pos, &h, PeriodicBox::open()).unwrap();
        let mut rng = Rng::new(5);
        for x in &mut pos {
            for c in x.iter_mut() {
                *c += 0.1 * (rng.uniform() - 0.5);
            }
        }
        tree.refit(&pos, &h).unwrap();
        for i in (0..500).step_by(17) {
            let s = found(|f| tree.symmetric(pos[i], h[i], f));
            let sb = brute_force(&pos, &PeriodicBox::open(), pos[i], |j, r2| {
                r2 < 4.0 * h[i].max(h[j]) * h[i].max(h[j])
            });
            assert_eq!(s, sb);
        }
    }

    #[test]
    fn retain_keeps_queries_exact() {
        let (pos, h) = random_set(1500, 41);
        let mut tree = KdTree::build(&pos, &h, PeriodicBox::open()).unwrap();
        let keep: Vec<bool> = (0..pos.len()).map(|i| i % 7 != 3).collect();
        tree.retain(&keep).unwrap();
        let mut k = keep.iter();
        let mut left = pos.clone();
        left.retain(|_| *k.next().unwrap());
        let mut k = keep.iter();
        let mut h_left = h.clone();
        h_left.retain(|_| *k.next().unwrap());
        assert_eq!(tree.len(), left.len());
        let targets: Vec<usize> = (0..left.len()).step_by(5).collect();
        let mut lists = NeighbourLists::default();
        lists.fill(&tree, &left, &h_left, &targets, 1.0);
        for (k, &i) in targets.iter().enumerate() {
            let s = found(|f| tree.symmetric(left[i], h_left[i], f));
            let sb = brute_force(&left, &PeriodicBox::open(), left[i], |j, r2| {
                r2 < 4.0 * h_left[i].max(h_left[j]) * h_left[i].max(h_left[j])
            });
            assert_eq!(s, sb);
            assert_eq!(found(|f| lists.for_each(k, f)), sb);
        }
        assert!(tree.retain(&keep[1..]).is_err());
    }

    #[test]
    fn periodic_images_beyond_half_a_period_are_all_found() {
        // One point in a box of period 1 along x: a radius of 1.5 sees the
        // images at separations 0, +-1 (three of them).
        let b = PeriodicBox::new([Some((0.0, 1.0)), None, None]).unwrap();
        let tree = KdTree::build(&[[0.5, 0.0, 0.0]], &[0.0], b).unwrap();
        let mut seps = Vec::new();
        tree.gather([0.5, 0.0, 0.0], 1.5, |_, dx, _| seps.push(dx[0]));
        seps.sort_by(f64::total_cmp);
        assert_eq!(seps, vec![-1.0, 0.0, 1.0]);
    }

    #[test]
    fn bad_input_is_an_error() {
        let e = KdTree::build(
            &[[0.0; 3], [f64::NAN, 0.0, 0.0]],
            &[1.0, 1.0],
            PeriodicBox::open(),
        );
        assert_eq!(e.unwrap_err(), NeighbourError::NonFinite { index: 1 });
        let e = KdTree::build(&[[0.0; 3]], &[], PeriodicBox::open());
        assert!(matches!(e, Err(NeighbourError::LengthMismatch { .. })));
        assert!(PeriodicBox::new([Some((1.0, 1.0)), None, None]).is_err());
        let empty = KdTree::build(&[], &[], PeriodicBox::open()).unwrap();
        assert!(empty.is_empty());
        empty.gather([0.0; 3], 1.0, |_, _, _| panic!("no points"));
    }

    #[test]
    fn wrap_and_minimum_image() {
        let b = PeriodicBox::new([Some((-1.0, 1.0)), None, None]).unwrap();
        assert_eq!(b.wrap([1.5, 7.0, 0.0]), [-0.5, 7.0, 0.0]);
        assert_eq!(b.wrap([-3.25, 0.0, 0.0]), [0.75, 0.0, 0.0]);
        assert_eq!(b.minimum_image([1.5, 3.0, 0.0]), [-0.5, 3.0, 0.0]);
    }
}
