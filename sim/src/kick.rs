//! The pair loop of the kicks (step 4 of [`crate::integrate`]): for each
//! pair of an active particle `i` and a neighbour `j`, the halves of the
//! pair impulse that close and open `i`'s step and, for an inactive `j`,
//! the reaction on `j`. The pair term is written once over [`Lanes`]: one
//! pair at a time, or (on x86-64 processors with AVX2) four, with the same
//! bits; the sums over the pairs are taken in the pairs' order either way.
//!
//! Integer times enter as `f64`: every time is an integer below `2^52`, so
//! its conversion, the difference of two and their maximum or minimum are
//! exact, and `(t_a - t_b) unit` is the same number as when the difference
//! is taken in integers and then converted.

use crate::forces::PairForces;
use crate::lanes::Lanes;

/// What the pair kicks read of every particle, indexed as the pairs'
/// neighbours.
pub(crate) struct KickFields<'a> {
    /// Masses.
    pub mass: &'a [f64],
    /// Integer start time of each particle's current step.
    pub ti_begin: &'a [u64],
    /// Integer end time of each particle's current step (of the new one,
    /// for an active particle).
    pub ti_end: &'a [u64],
    /// Whether the particle is active at the kick's time.
    pub active_now: &'a [bool],
}

/// The pair kicks of one step: the pairs of its force loop and what the
/// kicks read of its particles, checked to hold one value per particle.
pub(crate) struct PairKicks<'a> {
    pairs: &'a PairForces,
    fields: KickFields<'a>,
}

impl<'a> PairKicks<'a> {
    /// The kicks of `pairs` with `fields`.
    ///
    /// # Panics
    /// If a field does not hold one value per particle of the force loop
    /// that filled `pairs`.
    pub(crate) fn new(pairs: &'a PairForces, fields: KickFields<'a>) -> Self {
        let n = pairs.particles();
        assert!(
            fields.mass.len() == n
                && fields.ti_begin.len() == n
                && fields.ti_end.len() == n
                && fields.active_now.len() == n,
            "kick fields of another number of particles than the pairs"
        );
        PairKicks { pairs, fields }
    }

    /// Number of pairs of the `k`-th target of the force loop (the most
    /// reactions its kicks append).
    pub(crate) fn pairs(&self, k: usize) -> usize {
        self.pairs.pair_slices(k).0.len()
    }

    /// The pair kicks of the `k`-th target of the force loop, particle
    /// `i`, at integer time `now`, integer times being `unit` long: adds
    /// the closing and opening halves to `dv` (`[closing, opening]`, in the
    /// pairs' order) and appends the reactions `(j, dv_j)` on the inactive
    /// neighbours to `reactions`, in the pairs' order. Four pairs at a time
    /// on processors with AVX2, the same bits.
    ///
    /// # Panics
    /// If `i` is not below the number of particles.
    pub(crate) fn target(
        &self,
        k: usize,
        (i, now, unit): (usize, u64, f64),
        dv: &mut [[f64; 3]; 2],
        reactions: &mut Vec<(usize, [f64; 3])>,
    ) {
        assert!(
            i < self.pairs.particles(),
            "kick of a particle beyond the pairs'"
        );
        let pairs = self.pairs.pair_slices(k);
        #[cfg(target_arch = "x86_64")]
        if crate::lanes::has_avx2() {
            // SAFETY: the processor has AVX2; `i` and, by the invariant of
            // `PairForces`, every neighbour are below the number of
            // particles, which every field holds (checked by `new`), and
            // every axis of the pair forces holds one value per pair.
            return unsafe { avx2::pair_kicks(&self.fields, (i, now, unit), pairs, dv, reactions) };
        }
        pair_kicks_one_by_one(&self.fields, (i, now, unit), pairs, dv, reactions);
    }
}

/// What a pair kick reads of the active particle `i`, in every lane.
#[derive(Clone, Copy)]
struct Target<L> {
    /// The kick's integer time.
    now: L,
    /// Start of `i`'s step that the kick closes.
    begin: L,
    /// End of `i`'s step that the kick opens.
    end: L,
    /// Length of one integer time unit.
    unit: L,
    /// `-m_i`, the factor of the reaction.
    neg_mass: L,
}

impl<L: Lanes> Target<L> {
    /// The active particle `i` at the kick's integer time `now`, in every
    /// lane.
    #[inline(always)]
    fn new(fields: &KickFields, i: usize, now: u64, unit: f64) -> Self {
        Target {
            now: L::splat(time(now)),
            begin: L::splat(time(fields.ti_begin[i])),
            end: L::splat(time(fields.ti_end[i])),
            unit: L::splat(unit),
            neg_mass: L::splat(-fields.mass[i]),
        }
    }
}

/// The pair impulse of `i` and `j` (step 4 of [`crate::integrate`]) per
/// unit pair acceleration `f` (`i` is accelerated by `m_j f`, `j` by
/// `-m_i f`, see [`crate::forces::PairForces`]): with `t_p` the later of
/// the two step starts and `t_n` the earlier of the two step ends, `i`
/// gets `m_j f (t - t_p) / 2` closing its step and `m_j f (t_n - t) / 2`
/// opening the next, and `j` the reaction `-m_i f (t_n - t_p) / 2`.
/// Returns the three as `[closing, opening, reaction]`.
#[inline(always)]
fn pair_kick<L: Lanes>(i: &Target<L>, begin_j: L, end_j: L, m_j: L, f: [L; 3]) -> [[L; 3]; 3] {
    let half = L::splat(0.5);
    let close = half * ((i.now - i.begin.max(begin_j)) * i.unit);
    let open = half * ((i.end.min(end_j) - i.now) * i.unit);
    let (mc, mo) = (m_j * close, m_j * open);
    let w = i.neg_mass * (close + open);
    [f.map(|c| mc * c), f.map(|c| mo * c), f.map(|c| w * c)]
}

/// An integer time as an `f64`, exactly (below `2^53`). Through `i64`,
/// whose conversion is one instruction where that of a `u64` is several.
#[inline(always)]
fn time(ti: u64) -> f64 {
    ti as i64 as f64
}

/// [`PairKicks::target`] one pair at a time, over the pairs `(j, f)`.
fn pair_kicks_one_by_one(
    fields: &KickFields,
    (i, now, unit): (usize, u64, f64),
    (js, fs): (&[u32], [&[f64]; 3]),
    dv: &mut [[f64; 3]; 2],
    reactions: &mut Vec<(usize, [f64; 3])>,
) {
    let target = Target::<f64>::new(fields, i, now, unit);
    for (p, &j) in js.iter().enumerate() {
        let (j, f) = (j as usize, fs.map(|a| a[p]));
        let [close, open, reaction] = pair_kick(
            &target,
            time(fields.ti_begin[j]),
            time(fields.ti_end[j]),
            fields.mass[j],
            f,
        );
        for a in 0..3 {
            dv[0][a] += close[a];
            dv[1][a] += open[a];
        }
        if !fields.active_now[j] {
            reactions.push((j, reaction));
        }
    }
}

/// The pair kicks four pairs at a time.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{KickFields, Target, pair_kick, pair_kicks_one_by_one};
    use crate::lanes::F64x4;

    /// [`super::PairKicks::target`] over the pairs `(js, fs)`, with the
    /// pair terms of four pairs at a time
    /// (the neighbours' fields gathered), their sums and reactions taken
    /// lane by lane in the pairs' order; the last pairs one at a time.
    ///
    /// # Safety
    /// The processor has AVX2, `i` and every `j` are below the length of
    /// every field of `fields`, and every axis of `fs` is as long as `js`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn pair_kicks(
        fields: &KickFields,
        (i, now, unit): (usize, u64, f64),
        (js, fs): (&[u32], [&[f64]; 3]),
        dv: &mut [[f64; 3]; 2],
        reactions: &mut Vec<(usize, [f64; 3])>,
    ) {
        let target = Target::<F64x4>::new(fields, i, now, unit);
        let n = js.len();
        let blocks = n / 4;
        let first = reactions.len();
        reactions.reserve(4 * blocks);
        let out = reactions.spare_capacity_mut();
        let mut kept = 0;
        for (b, jb) in js.chunks_exact(4).enumerate() {
            // SAFETY: AVX2 is there; every index of `jb` is below the
            // fields' length, so the gathers read particles' fields, and
            // each axis of `fs` holds as many values as `js`, four at `4 b`.
            let (begin_j, end_j, m_j, f) = unsafe {
                let j4 = _mm_loadu_si128(jb.as_ptr().cast());
                let ticks = |t: &[u64]| {
                    let x = _mm256_i32gather_epi64::<8>(t.as_ptr().cast(), j4);
                    F64x4(exact_f64(x))
                };
                let m = F64x4(_mm256_i32gather_pd::<8>(fields.mass.as_ptr(), j4));
                let f = fs.map(|a| F64x4(_mm256_loadu_pd(a[4 * b..4 * b + 4].as_ptr())));
                (ticks(fields.ti_begin), ticks(fields.ti_end), m, f)
            };
            let [close, open, reaction] = pair_kick(&target, begin_j, end_j, m_j, f);
            let (close, open, reaction) = (
                close.map(F64x4::to_array),
                open.map(F64x4::to_array),
                reaction.map(F64x4::to_array),
            );
            for (l, &j) in jb.iter().enumerate() {
                for a in 0..3 {
                    dv[0][a] += close[a][l];
                    dv[1][a] += open[a][l];
                }
                let j = j as usize;
                // SAFETY: `kept` counts some of the pairs before this one,
                // so it is below the `4 blocks` reserved; `j` is below the
                // fields' length.
                unsafe {
                    out.get_unchecked_mut(kept)
                        .write((j, [reaction[0][l], reaction[1][l], reaction[2][l]]));
                    kept += usize::from(!*fields.active_now.get_unchecked(j));
                }
            }
        }
        // SAFETY: the `kept` reactions past the first were written above
        // (each at the count of the reactions before it).
        unsafe { reactions.set_len(first + kept) };
        let done = 4 * blocks;
        pair_kicks_one_by_one(
            fields,
            (i, now, unit),
            (&js[done..], fs.map(|a| &a[done..])),
            dv,
            reactions,
        );
    }

    /// Four integers below `2^52` as `f64`, exactly: the integer's bits
    /// under the exponent of `2^52` make the `f64` `2^52 + x`, from which
    /// `2^52` is subtracted without rounding.
    #[inline(always)]
    fn exact_f64(x: __m256i) -> __m256d {
        const TWO_52: f64 = 4_503_599_627_370_496.0;
        // SAFETY: an `__m256i` here comes from AVX2 code, so AVX2 is there.
        unsafe {
            let magic = _mm256_castpd_si256(_mm256_set1_pd(TWO_52));
            let biased = _mm256_castsi256_pd(_mm256_or_si256(x, magic));
            _mm256_sub_pd(biased, _mm256_set1_pd(TWO_52))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The closing and opening sums and the reactions of some pair kicks.
    type Kicks = ([[f64; 3]; 2], Vec<(usize, [f64; 3])>);

    /// The pair kicks as integer spans converted to `f64`, as the
    /// integrator's module docs state them: `t_p = max(t_b,i, t_b,j)`,
    /// `t_n = min(t_e,i, t_e,j)`, closing `m_j f (t - t_p) unit / 2`,
    /// opening `m_j f (t_n - t) unit / 2`, reaction on an inactive `j`
    /// `-m_i f ((t - t_p) unit / 2 + (t_n - t) unit / 2)`.
    fn integer_spans(
        fields: &KickFields,
        (i, now, unit): (usize, u64, f64),
        (js, fs): (&[u32], &[[f64; 3]]),
    ) -> Kicks {
        let span = |ticks: u64| 0.5 * (ticks as f64 * unit);
        let mut dv = [[0.0; 3]; 2];
        let mut reactions = Vec::new();
        for (&j, f) in js.iter().zip(fs) {
            let j = j as usize;
            let close = span(now - fields.ti_begin[i].max(fields.ti_begin[j]));
            let open = span(fields.ti_end[i].min(fields.ti_end[j]) - now);
            for a in 0..3 {
                dv[0][a] += fields.mass[j] * close * f[a];
                dv[1][a] += fields.mass[j] * open * f[a];
            }
            if !fields.active_now[j] {
                let w = -fields.mass[i] * (close + open);
                reactions.push((j, f.map(|c| w * c)));
            }
        }
        (dv, reactions)
    }

    fn bits(dv: &[[f64; 3]; 2], r: &[(usize, [f64; 3])]) -> (Vec<u64>, Vec<(usize, [u64; 3])>) {
        (
            dv.iter().flatten().map(|x| x.to_bits()).collect(),
            r.iter().map(|(j, d)| (*j, d.map(f64::to_bits))).collect(),
        )
    }

    #[test]
    fn four_pairs_at_a_time_give_the_bits_of_integer_spans_one_at_a_time() {
        #[cfg(target_arch = "x86_64")]
        assert!(
            crate::lanes::has_avx2(),
            "this test needs a processor with AVX2"
        );
        let mut rng = Rng::new(11);
        let n = 300;
        // Steps of bins 0 to 40 on the grid of 2^40 ticks, around `now`.
        let now: u64 = 3 << 37;
        let step = |rng: &mut Rng| 1u64 << (37 - (30.0 * rng.uniform()) as u32);
        let ti_begin: Vec<u64> = (0..n).map(|_| now - step(&mut rng)).collect();
        let ti_end: Vec<u64> = (0..n).map(|_| now + step(&mut rng)).collect();
        let mass: Vec<f64> = (0..n).map(|_| 1e-5 * (1.0 + rng.uniform())).collect();
        let active_now: Vec<bool> = (0..n).map(|_| rng.uniform() < 0.3).collect();
        let fields = KickFields {
            mass: &mass,
            ti_begin: &ti_begin,
            ti_end: &ti_end,
            active_now: &active_now,
        };
        let unit = 2.0 * std::f64::consts::PI / (1u64 << 40) as f64;
        for len in 0..41 {
            let i = (rng.uniform() * n as f64) as usize;
            let js: Vec<u32> = (0..len)
                .map(|_| (rng.uniform() * n as f64) as u32)
                .collect();
            let fs: Vec<[f64; 3]> = (0..len)
                .map(|k| {
                    if k % 9 == 0 {
                        [0.0, -0.0, 0.0]
                    } else {
                        [rng.normal(), rng.normal(), rng.normal()]
                    }
                })
                .collect();
            let (want_dv, want_r) = integer_spans(&fields, (i, now, unit), (&js, &fs));
            let axes: [Vec<f64>; 3] = [0, 1, 2].map(|a| fs.iter().map(|f| f[a]).collect());
            let [x, y, z] = &axes;
            let soa = (&js[..], [&x[..], &y[..], &z[..]]);
            let (mut one_dv, mut one_r) = ([[0.0; 3]; 2], vec![(7, [1.0; 3])]);
            pair_kicks_one_by_one(&fields, (i, now, unit), soa, &mut one_dv, &mut one_r);
            let (mut dv, mut r) = ([[0.0; 3]; 2], vec![(7, [1.0; 3])]);
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the processor has AVX2 (asserted above), every `j` and
            // `i` are below `n`, and every axis holds `len` values.
            unsafe {
                avx2::pair_kicks(&fields, (i, now, unit), soa, &mut dv, &mut r)
            };
            #[cfg(not(target_arch = "x86_64"))]
            pair_kicks_one_by_one(&fields, (i, now, unit), soa, &mut dv, &mut r);
            assert_eq!(one_r[0], (7, [1.0; 3]), "earlier reactions kept");
            assert_eq!(
                bits(&want_dv, &want_r),
                bits(&one_dv, &one_r[1..]),
                "{len} pairs"
            );
            assert_eq!(bits(&one_dv, &one_r), bits(&dv, &r), "{len} pairs");
        }
    }
}
