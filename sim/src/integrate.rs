//! Time integration: kick-drift-kick leapfrog with individual power-of-two
//! block time steps (or one global step), in which every pair force acts on
//! both members of the pair at the same time with the same weight.
//!
//! A call to [`Simulation::advance_to`] integrates one output interval
//! `[t0, t1]`. Particle `i` lives in bin `b_i` with step `(t1 - t0) / 2^b_i`,
//! so all steps are nested and every particle ends exactly at `t1`, where the
//! state is synchronised. Each step of the shortest running steps is
//!
//! 1. drift `x += w dt` of every particle with its drift velocity `w` (the
//!    leapfrog's half-step velocity);
//! 2. density (Eq. 3) and force (Eq. 1) of the particles whose step ends
//!    (the active ones), using the velocities `v + a (t - t_b)` predicted
//!    from each particle's last own step start `t_b` (for the particles the
//!    force loop reads: the others' velocities are predicted when they are
//!    read, and are the state's again at the end of the interval);
//! 3. new steps for the active particles (below);
//! 4. kicks. The star's pull on an active particle closes its old step and
//!    opens its new one, `(dt_old + dt_new) / 2` times the acceleration.
//!    A pair force acts at the times when either member is active, on both
//!    members at once: with `t_p` and `t_n` the pair's previous and next
//!    such times (the later of the two step starts, the earlier of the two
//!    step ends), both get `(t_n - t_p) / 2` times their pair acceleration,
//!    the half before `t` closing and the half after opening. An inactive
//!    member's drift velocity takes the reaction.
//!
//! Because every pair impulse is applied to both members at the same
//! positions, antisymmetric and along `r_ij`, and the star's pull is
//! central, linear (apart from the star) and angular momentum are conserved
//! to round-off with block steps as with a global step. This is why the
//! usual block scheme, which kicks each particle with its own pair sum
//! over its own step, is not used: it gives the two halves of a pair
//! different weights at different times, |dL|/L = 6.8e-5 by t = 2 for the
//! N = 2e4 reference disc (MG83 alpha = 1, beta = 2), 1.8e-5 with
//! beta = 0, 4.7e-7 without viscosity, the error of the viscous pair
//! forces across bin boundaries.
//!
//! The step of a particle is the largest power-of-two fraction of the
//! interval below `min(C h / v_sig, C_f sqrt(h / |a|), dt_max)` (Courant
//! factor `C = 0.3` with the viscous signal speed of
//! [`ArtificialViscosity::signal_speed`](crate::viscosity::ArtificialViscosity::signal_speed),
//! force factor `C_f = 0.25`). As in Phantom, when a particle is active its
//! new step can grow by at most a factor two (and only where the longer step
//! starts on the block grid), and never exceeds twice the smallest step among
//! its neighbours. In [`StepMode::Global`] every particle takes the smallest
//! of these steps.
//!
//! At the start of each interval the particles are sorted into tree order
//! and the steps are chosen afresh from the criteria; this makes a run
//! restarted from the state written at an output time identical, bit for
//! bit, to the uninterrupted run.
//!
//! After each step, particles closer to the origin than the accretion radius
//! are removed and their mass, momentum and angular momentum (with the drift
//! velocity, the one the conservation holds for) added to
//! [`Accreted`](crate::state::Accreted).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use thiserror::Error;

use crate::density::{self, DensityError};
use crate::forces::{self, FluidParticle, PairForces};
use crate::invalid::InvalidParameter;
use crate::kick::{KickFields, PairKicks};
use crate::neighbours::{KdTree, NeighbourError, NeighbourLists, batch_len};
use crate::state::{self, Params, Record, State, StateError, StepMode};

/// Deepest bin: steps down to `(t1 - t0) / 2^40`.
const MAX_BIN: u32 = 40;
/// Integer length of an output interval.
const TI_END: u64 = 1 << MAX_BIN;
// The kicks' lanes take integer times as `f64` exactly below 2^52 (`kick`).
const _: () = assert!(TI_END < 1 << 52);

/// Particles per task of the passes over all particles (the drift, the
/// fluid state's): a plain loop within, few tasks.
const PASS_CHUNK: usize = 2048;

/// Integer length of a step in bin `b`.
#[inline]
fn ticks(bin: u32) -> u64 {
    1 << (MAX_BIN - bin)
}

/// The length of `ticks` integer time units of `unit` each. Through
/// `i64` (exact, ticks being below 2^41), whose conversion is one
/// instruction where that of a `u64` is several.
#[inline]
fn span(ticks: u64, unit: f64) -> f64 {
    ticks as i64 as f64 * unit
}

/// Errors of a run; each names the particle (by id) and the step.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// Invalid initial state or parameters.
    #[error(transparent)]
    State(#[from] StateError),
    /// The density iteration failed.
    #[error("step {step}: particle {id}: {source}")]
    Density {
        /// Particle id.
        id: u64,
        /// Step number.
        step: u64,
        /// The iteration's error.
        source: DensityError,
    },
    /// A NaN or infinite value appeared.
    #[error("step {step}: particle {id}: non-finite {quantity}")]
    NonFinite {
        /// Particle id.
        id: u64,
        /// Step number.
        step: u64,
        /// Which quantity.
        quantity: &'static str,
    },
    /// A particle needs a step below the deepest block bin.
    #[error("step {step}: particle {id} needs dt = {dt:e}, below the smallest step {dt_min:e}")]
    TimestepTooSmall {
        /// Particle id.
        id: u64,
        /// Step number.
        step: u64,
        /// The step the criteria ask for.
        dt: f64,
        /// The smallest step of the interval.
        dt_min: f64,
    },
    /// The neighbour tree could not be built.
    #[error(transparent)]
    Tree(#[from] NeighbourError),
    /// Inconsistent internal arrays (a bug, reported rather than panicking).
    #[error("internal inconsistency: {0}")]
    Internal(String),
    /// The target time is not after the current time.
    #[error("cannot advance from t = {from} to t = {to}")]
    BadTarget {
        /// Current time.
        from: f64,
        /// Requested time.
        to: f64,
    },
}

/// What the time-step choice needs from a particle's force evaluation.
#[derive(Debug, Clone, Copy)]
struct StepNeeds {
    /// Largest pair signal speed.
    vsig: f64,
    /// Largest time-step bin among the neighbours.
    max_neighbour_bin: u32,
}

/// Progress of the run, passed to the callback after every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Simulated time after the step.
    pub time: f64,
    /// Steps done since the simulation was created.
    pub step: u64,
    /// Particles updated in this step.
    pub active: usize,
    /// Particles in the simulation.
    pub n: usize,
    /// Particle updates (density + force) since the simulation was created.
    pub updates: u64,
}

/// A running simulation: the state plus the integrator's bookkeeping.
#[derive(Debug, Clone)]
pub struct Simulation {
    state: State,
    tree: KdTree,
    /// Drift velocity: the velocity at the start of the current step plus
    /// every opening half-kick received since.
    drift_vel: Vec<[f64; 3]>,
    /// Velocity at the start of the current step (after its closing kicks).
    start_vel: Vec<[f64; 3]>,
    /// Time-step bin.
    bin: Vec<u32>,
    /// Integer start time of the current step.
    ti_begin: Vec<u64>,
    /// Integer end time of the current step (of the step opened at the
    /// current time, for an active particle that has its new bin).
    ti_end: Vec<u64>,
    /// Whether the particle is active in the current step.
    active_now: Vec<bool>,
    /// The particles by the end of their current step.
    ends: StepEnds,
    /// `dh/dt` at the particle's last density and force evaluation, from
    /// the continuity equation, to predict its `h` at the next one.
    dh_dt: Vec<f64>,
    /// `dh/dt` at the evaluation before the last one, and the time between
    /// the two (zero when there is no such pair in the current output
    /// interval): their difference quotient is the `d^2h/dt^2` of the
    /// prediction.
    dh_dt_before: Vec<(f64, f64)>,
    /// The neighbour lists of the active particles (memory reused by every
    /// step).
    lists: NeighbourLists,
    /// The pair forces of the active particles (memory reused by every step).
    pairs: PairForces,
    /// What the force loop needs of each particle, current for the
    /// neighbours of the active particles (memory reused by every step).
    fluid: Vec<FluidParticle>,
    step: u64,
    updates: u64,
    dt_range: (f64, f64),
}

impl Simulation {
    /// Starts a simulation from `state` (positions are wrapped into the
    /// periodic box, if any).
    pub fn new(mut state: State) -> Result<Self, SimError> {
        state.validate()?;
        let boundary = state.params.boundary;
        for x in &mut state.particles.pos {
            *x = boundary.wrap(*x);
        }
        let n = state.particles.len();
        let tree = build_tree(&state, 0)?;
        Ok(Simulation {
            tree,
            drift_vel: state.particles.vel.clone(),
            start_vel: state.particles.vel.clone(),
            bin: vec![0; n],
            ti_begin: vec![0; n],
            ti_end: vec![0; n],
            active_now: vec![false; n],
            ends: StepEnds::default(),
            dh_dt: vec![0.0; n],
            dh_dt_before: vec![(0.0, 0.0); n],
            lists: NeighbourLists::default(),
            pairs: PairForces::default(),
            fluid: Vec::new(),
            state,
            step: 0,
            updates: 0,
            dt_range: (0.0, 0.0),
        })
    }

    /// The current state, synchronised after [`Simulation::advance_to`];
    /// `rho`, `omega` and `acc` are those of the last density and force
    /// evaluation ([`Simulation::refresh`] computes them at the start).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The state, consuming the simulation.
    pub fn into_state(self) -> State {
        self.state
    }

    /// Steps done so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Particle updates (density + force evaluations) done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The time-series record of the current state, with the range of steps
    /// used in the last output interval (zeros before the first).
    pub fn record(&self) -> Record {
        let (lo, hi) = self.dt_range;
        Record::new(&self.state, if lo.is_finite() { lo } else { 0.0 }, hi)
    }

    /// Integrates to `t_end`, where all particles are synchronised, calling
    /// `on_step` after every step.
    pub fn advance_to(
        &mut self,
        t_end: f64,
        on_step: impl FnMut(&StepInfo),
    ) -> Result<(), SimError> {
        let t0 = self.state.time;
        if !(t_end.is_finite() && t_end > t0) {
            return Err(SimError::BadTarget {
                from: t0,
                to: t_end,
            });
        }
        with_workers_awake(|| self.advance_steps(t_end, on_step))
    }

    /// The steps of [`Simulation::advance_to`] to the valid target `t_end`.
    fn advance_steps(
        &mut self,
        t_end: f64,
        mut on_step: impl FnMut(&StepInfo),
    ) -> Result<(), SimError> {
        let t0 = self.state.time;
        let dt_top = t_end - t0;
        let unit = dt_top / TI_END as f64;
        self.dt_range = (f64::INFINITY, 0.0);
        self.accrete()?;
        self.reorder()?;
        self.ti_begin.iter_mut().for_each(|t| *t = 0);
        self.dh_dt_before.iter_mut().for_each(|r| *r = (0.0, 0.0));
        let all: Vec<usize> = (0..self.len()).collect();
        self.active_now.iter_mut().for_each(|a| *a = true);
        let needs = self.update(&all, None)?;
        self.updates += all.len() as u64;
        for (&i, need) in all.iter().zip(&needs) {
            self.bin[i] = self.desired_bin(i, need.vsig, dt_top)?;
        }
        // The bins are all new: find each particle's largest neighbour bin.
        let neighbour_bins = self.neighbour_bins(&all);
        self.finish_bins(&all, &neighbour_bins, dt_top);
        self.ends = StepEnds::default();
        self.open_steps(&all, 0);
        self.kick(&all, 0, unit);
        self.active_now.iter_mut().for_each(|a| *a = false);

        let mut ti = 0u64;
        while ti < TI_END && !self.state.particles.is_empty() {
            let (ti_next, mut active) = self
                .ends
                .pop_first()
                .ok_or_else(|| SimError::Internal("no particle's step ends".into()))?;
            let inside = self.drift(span(ti_next - ti, unit));
            ti = ti_next;
            self.state.time = if ti == TI_END {
                t_end
            } else {
                t0 + span(ti, unit)
            };
            for &i in &active {
                self.active_now[i] = true;
            }
            self.predict_h(&active, ti, unit);
            if 2 * active.len() >= self.len() {
                self.tree = build_tree(&self.state, self.step)?;
                self.renumber(&mut active);
            } else {
                self.refit()?;
            }
            let forces = self.update(&active, Some((ti, unit)))?;
            if ti < TI_END {
                for (&i, f) in active.iter().zip(&forces) {
                    let desired = self.desired_bin(i, f.vsig, dt_top)?;
                    self.bin[i] = grown_bin(desired, self.bin[i], ti);
                }
                // Neighbour bins as they were during the force loop.
                let neighbour_bins: Vec<u32> = forces.iter().map(|f| f.max_neighbour_bin).collect();
                self.finish_bins(&active, &neighbour_bins, dt_top);
            }
            self.open_steps(&active, ti);
            self.kick(&active, ti, unit);
            for &i in &active {
                self.active_now[i] = false;
            }
            self.step += 1;
            self.updates += active.len() as u64;
            if inside {
                self.accrete()?;
            }
            on_step(&StepInfo {
                time: self.state.time,
                step: self.step,
                active: active.len(),
                n: self.len(),
                updates: self.updates,
            });
        }
        self.state.time = t_end;
        Ok(())
    }

    /// Recomputes density, smoothing length, `Omega` and acceleration of
    /// every particle at the current positions and velocities (the work of
    /// one step with all particles active), after sorting the particles into
    /// tree order. Useful before writing the initial state.
    pub fn refresh(&mut self) -> Result<(), SimError> {
        self.reorder()?;
        let all: Vec<usize> = (0..self.len()).collect();
        self.update(&all, None)?;
        self.updates += all.len() as u64;
        Ok(())
    }

    fn len(&self) -> usize {
        self.state.particles.len()
    }

    /// Builds the tree and sorts the particles into its order.
    fn reorder(&mut self) -> Result<(), SimError> {
        self.tree = build_tree(&self.state, self.step)?;
        self.renumber(&mut []);
        Ok(())
    }

    /// Renumbers the particles in the order of the current tree, so that
    /// the neighbours of a leaf lie close in memory (the neighbour loops
    /// gather them): every per-particle array is permuted, and the step
    /// ends and `active` (left ascending) renumbered.
    fn renumber(&mut self, active: &mut [usize]) {
        let order = self.tree.renumber_by_slot();
        let mut renumbered = vec![0; order.len()];
        for (k, &i) in order.iter().enumerate() {
            renumbered[i] = k;
        }
        self.state.particles.permute(&order);
        state::permute(&mut self.drift_vel, &order);
        state::permute(&mut self.start_vel, &order);
        state::permute(&mut self.bin, &order);
        state::permute(&mut self.ti_begin, &order);
        state::permute(&mut self.ti_end, &order);
        state::permute(&mut self.active_now, &order);
        state::permute(&mut self.dh_dt, &order);
        state::permute(&mut self.dh_dt_before, &order);
        self.ends.renumber(&renumbered);
        for i in active.iter_mut() {
            *i = renumbered[*i];
        }
        active.sort_unstable();
    }

    /// Refits the tree to the current positions and smoothing lengths.
    fn refit(&mut self) -> Result<(), SimError> {
        let p = &self.state.particles;
        self.tree
            .refit(&p.pos, &p.h)
            .map_err(|e| tree_error(e, &self.state, self.step))
    }

    /// Density and acceleration of the `active` particles, and their pair
    /// forces; returns their signal speeds and largest neighbour bins.
    /// With `predict = Some((ti, unit))` the velocities the force loop reads
    /// are first predicted to integer time `ti` (the state's velocities are
    /// current without).
    ///
    /// One search, with the margin of the density iteration's cache (a
    /// tree walk per leaf holding active particles), finds the neighbours
    /// for both the density and the force loop. The force loop needs every pair within `2 max(h_i, h_j)`
    /// of the new smoothing lengths, which the lists hold unless an `h` grew
    /// by more than the margin; then the lists are searched again.
    fn update(
        &mut self,
        active: &[usize],
        predict: Option<(u64, f64)>,
    ) -> Result<Vec<StepNeeds>, SimError> {
        let params = self.state.params;
        let p = &mut self.state.particles;
        self.lists
            .fill(&self.tree, &p.pos, &p.h, active, density::CACHE_FACTOR);
        let sol = density::solve_listed(
            &self.tree,
            &self.lists,
            &p.pos,
            &p.mass,
            &p.h,
            active,
            &params.density,
        )
        .map_err(|source| density_error(source, &p.id, self.step))?;
        let mut outgrown = false;
        for (&i, s) in active.iter().zip(&sol) {
            if !(s.h.is_finite() && s.rho.is_finite() && s.omega.is_finite()) {
                return Err(non_finite(p.id[i], self.step, "density"));
            }
            outgrown |= s.h > density::CACHE_FACTOR * p.h[i];
            p.h[i] = s.h;
            p.rho[i] = s.rho;
            p.omega[i] = s.omega;
        }
        if outgrown {
            self.refit()?;
            let p = &self.state.particles;
            self.lists.fill(&self.tree, &p.pos, &p.h, active, 1.0);
        }
        self.fill_fluid(predict);
        let p = &mut self.state.particles;
        let hydro = forces::hydro_pair_forces(
            &self.lists,
            &self.fluid,
            &params.viscosity,
            active,
            &mut self.pairs,
        )
        .map_err(|e| SimError::Internal(e.to_string()))?;
        let mut out = Vec::with_capacity(active.len());
        for (&i, f) in active.iter().zip(&hydro) {
            let g = star_pull(&params, p.pos[i], p.h[i]);
            let a = std::array::from_fn(|k| f.acc[k] + g[k]);
            if !a.iter().all(|c: &f64| c.is_finite()) {
                return Err(non_finite(p.id[i], self.step, "acceleration"));
            }
            if !f.vsig.is_finite() {
                return Err(non_finite(p.id[i], self.step, "signal speed"));
            }
            p.acc[i] = a;
            // h = eta (m / rho)^(1/3) (Eq. 3): dh/dt = -h/(3 rho) drho/dt.
            self.dh_dt_before[i].0 = self.dh_dt[i];
            self.dh_dt[i] = -p.h[i] / (3.0 * p.rho[i]) * f.drho_dt;
            out.push(StepNeeds {
                vsig: f.vsig,
                max_neighbour_bin: f.max_neighbour_bin,
            });
        }
        Ok(out)
    }

    /// The fluid state of every particle in the neighbour lists (the only
    /// ones the force loop reads): the others keep stale entries, so that
    /// the sound speed (a `powf`) and the kernel factors are computed for
    /// the neighbourhood of the active particles, not for all. With
    /// `predict = Some((ti, unit))` their velocities are first predicted to
    /// integer time `ti`, `v = v_b + a (t - t_b)` from the start `t_b` of
    /// each one's step (and kept in the state).
    fn fill_fluid(&mut self, predict: Option<(u64, f64)>) {
        let n = self.len();
        let needed: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
        // A flag is written once: the other workers' copies of its cache
        // line stay valid while it is read for the other entries.
        self.lists.par_for_each_neighbour(|j| {
            if !needed[j].load(Ordering::Relaxed) {
                needed[j].store(true, Ordering::Relaxed);
            }
        });
        let p = &mut self.state.particles;
        let (pos, mass, h, rho, omega, acc) = (&p.pos, &p.mass, &p.h, &p.rho, &p.omega, &p.acc);
        let (bins, eos) = (&self.bin, &self.state.params.eos);
        let (start_vel, ti_begin) = (&self.start_vel, &self.ti_begin);
        let placeholder = FluidParticle::new([0.0; 3], [0.0; 3], 1.0, 1.0, 1.0, 1.0, 1.0);
        self.fluid.resize(n, placeholder);
        self.fluid
            .par_chunks_mut(PASS_CHUNK)
            .zip(p.vel.par_chunks_mut(PASS_CHUNK))
            .zip(needed.par_chunks(PASS_CHUNK))
            .enumerate()
            .with_max_len(1)
            .for_each(|(chunk, ((fs, vs), needed))| {
                let items = fs.iter_mut().zip(vs).zip(needed).enumerate();
                for (l, ((f, v), _)) in items.filter(|(_, (_, n))| n.load(Ordering::Relaxed)) {
                    let i = chunk * PASS_CHUNK + l;
                    if let Some((ti, unit)) = predict {
                        let dt = span(ti - ti_begin[i], unit);
                        *v = std::array::from_fn(|k| start_vel[i][k] + dt * acc[i][k]);
                    }
                    let c = eos.sound_speed(pos[i]);
                    *f = FluidParticle::new(pos[i], *v, mass[i], h[i], rho[i], omega[i], c)
                        .with_bin(bins[i]);
                }
            });
    }

    /// The bin asked for by the Courant and force criteria and `dt_max`.
    fn desired_bin(&self, i: usize, vsig: f64, dt_top: f64) -> Result<u32, SimError> {
        let p = &self.state.particles;
        let ts = &self.state.params.timestep;
        let a = p.acc[i];
        let amag = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let dt_courant = ts.courant * p.h[i] / vsig;
        let dt_force = ts.force * (p.h[i] / amag).sqrt();
        let dt = dt_courant.min(dt_force).min(ts.dt_max);
        if dt.is_nan() {
            return Err(non_finite(p.id[i], self.step, "time step"));
        }
        let mut bin = 0;
        while bin <= MAX_BIN && dt_top / (1u64 << bin) as f64 > dt {
            bin += 1;
        }
        if bin > MAX_BIN {
            return Err(SimError::TimestepTooSmall {
                id: p.id[i],
                step: self.step,
                dt,
                dt_min: dt_top / TI_END as f64,
            });
        }
        Ok(bin)
    }

    /// The largest bin among the symmetric neighbours of each of `targets`
    /// (the neighbours of their pair forces).
    fn neighbour_bins(&self, targets: &[usize]) -> Vec<u32> {
        let (bins, pairs) = (&self.bin, &self.pairs);
        targets
            .par_iter()
            .enumerate()
            .map(|(k, &i)| pairs.pairs(k).fold(bins[i], |b, (j, _)| b.max(bins[j])))
            .collect()
    }

    /// Applies the neighbour limiter to the `active` particles (a step at
    /// most twice the smallest neighbour step: bin at least the largest
    /// neighbour bin minus one), then the global mode, and records the step
    /// range.
    fn finish_bins(&mut self, active: &[usize], neighbour_bins: &[u32], dt_top: f64) {
        for (&i, &nb) in active.iter().zip(neighbour_bins) {
            self.bin[i] = self.bin[i].max(nb.saturating_sub(1));
        }
        if self.state.params.timestep.mode == StepMode::Global {
            let b = self.bin.iter().copied().max().unwrap_or(0);
            self.bin.iter_mut().for_each(|x| *x = b);
        }
        for &i in active {
            let dt = dt_top / (1u64 << self.bin[i]) as f64;
            self.dt_range.0 = self.dt_range.0.min(dt);
            self.dt_range.1 = self.dt_range.1.max(dt);
        }
    }

    /// The end of the step that each of the `active` particles opens at
    /// integer time `ti` with its new bin (none after the interval: the
    /// end is `ti` there).
    fn open_steps(&mut self, active: &[usize], ti: u64) {
        for &i in active {
            self.ti_end[i] = if ti == TI_END {
                ti
            } else {
                ti + ticks(self.bin[i])
            };
            self.ends.push(self.ti_end[i], i);
        }
    }

    /// The kicks at integer time `ti` (step 4 of the module docs), once the
    /// `active` particles have their new bins and step ends: the star's
    /// half-kicks of the active particles and both halves of each of their
    /// pair forces, on both members of the pair. Ends the step of the
    /// active particles.
    fn kick(&mut self, active: &[usize], ti: u64, unit: f64) {
        let (p, pairs) = (&self.state.particles, &self.pairs);
        let params = &self.state.params;
        let fields = KickFields {
            mass: &p.mass,
            ti_begin: &self.ti_begin,
            ti_end: &self.ti_end,
            active_now: &self.active_now,
        };
        let (ti_begin, ti_end) = (fields.ti_begin, fields.ti_end);
        let kicks = PairKicks::new(pairs, fields);
        let drift_vel = &self.drift_vel;
        let batch = batch_len(active.len());
        let kicked: Vec<KickedBatch> = active
            .par_chunks(batch)
            .enumerate()
            .with_max_len(1)
            .map(|(c, chunk)| {
                let pairs = (0..chunk.len()).map(|k| kicks.pairs(c * batch + k)).sum();
                let mut reactions = Vec::with_capacity(pairs);
                let velocities = chunk
                    .iter()
                    .enumerate()
                    .map(|(k, &i)| {
                        let g = star_pull(params, p.pos[i], p.h[i]);
                        let close = 0.5 * span(ti - ti_begin[i], unit);
                        let open = 0.5 * span(ti_end[i] - ti, unit);
                        let mut dv = [g.map(|a| close * a), g.map(|a| open * a)];
                        kicks.target(c * batch + k, (i, ti, unit), &mut dv, &mut reactions);
                        let v = std::array::from_fn(|a| drift_vel[i][a] + dv[0][a]);
                        [v, std::array::from_fn(|a| v[a] + dv[1][a])]
                    })
                    .collect();
                (velocities, reactions)
            })
            .collect();
        let mut k = 0;
        for (velocities, reactions) in kicked {
            for [start, drift] in velocities {
                let i = active[k];
                self.start_vel[i] = start;
                self.drift_vel[i] = drift;
                self.state.particles.vel[i] = start;
                self.ti_begin[i] = ti;
                k += 1;
            }
            for (j, dv) in reactions {
                for (w, d) in self.drift_vel[j].iter_mut().zip(dv) {
                    *w += d;
                }
            }
        }
    }

    /// `x += w dt` for every particle, with its drift velocity `w`, wrapped
    /// into the periodic box. Returns whether a particle then lies inside
    /// the accretion radius (positions change nowhere else, so a step
    /// without one skips the accretion scan).
    fn drift(&mut self, dt: f64) -> bool {
        let boundary = self.state.params.boundary;
        let r2_acc = self
            .state
            .params
            .accretion_radius
            .map_or(f64::NEG_INFINITY, |r| r * r);
        let open = boundary.is_open();
        let drift_vel = &self.drift_vel;
        self.state
            .particles
            .pos
            .par_chunks_mut(PASS_CHUNK)
            .zip(drift_vel.par_chunks(PASS_CHUNK))
            .with_max_len(1)
            .map(|(xs, vs)| {
                let mut any = false;
                for (x, v) in xs.iter_mut().zip(vs) {
                    let moved = std::array::from_fn(|k| x[k] + v[k] * dt);
                    *x = if open { moved } else { boundary.wrap(moved) };
                    any |= inside(*x, r2_acc);
                }
                any
            })
            .reduce(|| false, |a, b| a || b)
    }

    /// Starting guesses of the density iteration at integer time `ti`:
    /// the `h` of each of the `active` particles advanced from the start
    /// of its step to second order, with its `dh/dt` and the `d^2h/dt^2`
    /// of its last two rates, so that the iteration (Eq. 3) mostly
    /// converges at its first evaluation (to first order only, for the
    /// first step of an output interval, when there is one rate). A
    /// second-order guess that is not positive and finite falls back to the
    /// first-order one, and that to the old `h`. At the start of
    /// an output interval (every step start there) the guesses are the
    /// `h` of the state, as in a restart from it.
    fn predict_h(&mut self, active: &[usize], ti: u64, unit: f64) {
        let h = &mut self.state.particles.h;
        for &i in active {
            let dt = span(ti - self.ti_begin[i], unit);
            let rate = self.dh_dt[i];
            let second = h[i] + dt * (rate + 0.5 * dt * d2h_dt2(rate, self.dh_dt_before[i]));
            if let Some(guess) = [second, h[i] + dt * rate]
                .into_iter()
                .find(|g| g.is_finite() && *g > 0.0)
            {
                h[i] = guess;
            }
            self.dh_dt_before[i].1 = dt;
        }
    }

    /// Removes the particles inside the accretion radius from the particles
    /// and the tree, adding them to the accreted totals.
    fn accrete(&mut self) -> Result<(), SimError> {
        let Some(r_acc) = self.state.params.accretion_radius else {
            return Ok(());
        };
        let p = &self.state.particles;
        // A NaN position is kept (and then reported), not accreted.
        let keep: Vec<bool> = p.pos.iter().map(|&x| !inside(x, r_acc * r_acc)).collect();
        if keep.iter().all(|&k| k) {
            return Ok(());
        }
        for (i, _) in keep.iter().enumerate().filter(|(_, k)| !**k) {
            self.state
                .accreted
                .absorb(p.mass[i], p.pos[i], self.drift_vel[i]);
        }
        self.state.particles.retain(&keep);
        state::retain(&mut self.drift_vel, &keep);
        state::retain(&mut self.start_vel, &keep);
        state::retain(&mut self.bin, &keep);
        state::retain(&mut self.ti_begin, &keep);
        state::retain(&mut self.ti_end, &keep);
        state::retain(&mut self.active_now, &keep);
        state::retain(&mut self.dh_dt, &keep);
        state::retain(&mut self.dh_dt_before, &keep);
        self.ends.retain(&keep);
        self.tree
            .retain(&keep)
            .map_err(|e| SimError::Internal(e.to_string()))
    }
}

/// Runs `f` while the other workers of the current thread pool poll the
/// pool for work instead of going to sleep when they find none. A step
/// alternates short serial parts with a handful of parallel loops; a worker
/// that fell asleep in a serial part must be woken for the next loop, which
/// on this virtual machine costs more than many small loops' share of the
/// work. Only the scheduling changes: every loop splits its work as before.
fn with_workers_awake<R>(f: impl FnOnce() -> R) -> R {
    let helpers = rayon::current_num_threads().saturating_sub(1);
    if helpers == 0 {
        return f();
    }
    /// Ends the polling when `f` returns or unwinds.
    struct Done<'a>(&'a AtomicBool);
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Release);
        }
    }
    let done = AtomicBool::new(false);
    let caller = rayon::current_thread_index();
    rayon::in_place_scope(|s| {
        for _ in 0..helpers {
            s.spawn(|s| poll(s, &done, caller));
        }
        let _done = Done(&done);
        f()
    })
}

/// Empty polling rounds after which a poller hands over to a new one
/// (a millisecond or two).
const POLL_ROUNDS: u32 = 2_000;

/// Executes the pool's work as it comes until `done`. A worker may pick up
/// a poller while it waits inside one of the run's own tasks, which would
/// then wait for the poller: so after [`POLL_ROUNDS`] empty rounds the
/// poller returns, leaving a new one queued, and the task it interrupted
/// resumes. The caller of the run never polls (it would wait for itself).
fn poll<'s>(s: &rayon::Scope<'s>, done: &'s AtomicBool, caller: Option<usize>) {
    if caller.is_some() && rayon::current_thread_index() == caller {
        return;
    }
    let mut idle = 0;
    while !done.load(Ordering::Acquire) {
        if rayon::yield_now() == Some(rayon::Yield::Executed) {
            idle = 0;
        } else if idle == POLL_ROUNDS {
            s.spawn(move |s| poll(s, done, caller));
            return;
        } else {
            // Leaves the core to any other runnable thread (on a loaded
            // machine, possibly the run's own caller); returns at once
            // on a free core.
            idle += 1;
            std::thread::yield_now();
        }
    }
}

/// Whether `x` lies closer to the origin than the radius whose square is
/// `r2_acc` (never for a NaN position).
#[inline]
fn inside(x: [f64; 3], r2_acc: f64) -> bool {
    x[0] * x[0] + x[1] * x[1] + x[2] * x[2] < r2_acc
}

/// The particles by the integer end time of their current step, so that a
/// step finds its active particles and the next step's end without a scan
/// of all particles.
#[derive(Debug, Clone, Default)]
struct StepEnds(BTreeMap<u64, Vec<usize>>);

impl StepEnds {
    /// Drops the particles whose `keep` entry is false and renumbers the
    /// others as the particle arrays' `retain` does.
    fn retain(&mut self, keep: &[bool]) {
        let removed: Vec<usize> = (0..keep.len()).filter(|&i| !keep[i]).collect();
        for particles in self.0.values_mut() {
            particles.retain(|&i| keep[i]);
            for i in particles.iter_mut() {
                *i -= removed.partition_point(|&r| r < *i);
            }
        }
        self.0.retain(|_, particles| !particles.is_empty());
    }

    /// Renumbers every particle `i` as `renumbered[i]`.
    fn renumber(&mut self, renumbered: &[usize]) {
        for particles in self.0.values_mut() {
            for i in particles.iter_mut() {
                *i = renumbered[*i];
            }
        }
    }

    /// Files particle `i` under step end `t`.
    fn push(&mut self, t: u64, i: usize) {
        self.0.entry(t).or_default().push(i);
    }

    /// The earliest step end and its particles in ascending order (the
    /// order of the particle arrays), removed.
    fn pop_first(&mut self) -> Option<(u64, Vec<usize>)> {
        let (t, mut particles) = self.0.pop_first()?;
        particles.sort_unstable();
        Some((t, particles))
    }
}

/// `d^2h/dt^2` from the last rate `dh/dt` and the one `(before, dt)` the
/// time `dt` before it (zero without one, `dt = 0`).
fn d2h_dt2(rate: f64, (before, dt): (f64, f64)) -> f64 {
    if dt > 0.0 { (rate - before) / dt } else { 0.0 }
}

/// The kicks of a batch of active particles: their start and drift
/// velocities, and the reactions `(j, dv)` on inactive neighbours.
type KickedBatch = (Vec<[[f64; 3]; 2]>, Vec<(usize, [f64; 3])>);

/// The star's pull on a particle at `x` with smoothing length `h` (zero
/// without a star).
fn star_pull(params: &Params, x: [f64; 3], h: f64) -> [f64; 3] {
    params.star.map_or([0.0; 3], |star| star.acceleration(x, h))
}

/// A step may grow by one bin at most, and only onto the block grid.
fn grown_bin(desired: u32, old: u32, ti: u64) -> u32 {
    let b = desired.max(old.saturating_sub(1));
    if b < old && !ti.is_multiple_of(ticks(b)) {
        old
    } else {
        b
    }
}

fn build_tree(state: &State, step: u64) -> Result<KdTree, SimError> {
    let p = &state.particles;
    KdTree::build(&p.pos, &p.h, state.params.boundary).map_err(|e| tree_error(e, state, step))
}

fn tree_error(e: NeighbourError, state: &State, step: u64) -> SimError {
    match e {
        NeighbourError::NonFinite { index } => {
            non_finite(state.particles.id[index], step, "position or h")
        }
        e => SimError::Tree(e),
    }
}

fn density_error(source: DensityError, ids: &[u64], step: u64) -> SimError {
    match source {
        DensityError::NoConvergence { index, .. } | DensityError::BadInput { index, .. } => {
            SimError::Density {
                id: ids[index],
                step,
                source,
            }
        }
        DensityError::BadParams(reason) => {
            SimError::State(StateError::Parameter(InvalidParameter {
                owner: "density iteration",
                name: "density",
                value: f64::NAN,
                reason,
            }))
        }
        e @ (DensityError::LengthMismatch { .. }
        | DensityError::BadTarget { .. }
        | DensityError::BadLists { .. }) => SimError::Internal(e.to_string()),
    }
}

fn non_finite(id: u64, step: u64, quantity: &'static str) -> SimError {
    SimError::NonFinite { id, step, quantity }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::disc::DiscParams;

    #[test]
    fn bins_grow_one_at_a_time_onto_the_grid() {
        // Bin 5 at a time on the bin-4 grid may move to bin 4, not further.
        assert_eq!(grown_bin(0, 5, ticks(4) * 3), 4);
        // Off the bin-4 grid it must stay in bin 5.
        assert_eq!(grown_bin(0, 5, ticks(5) * 3), 5);
        // Shrinking is always allowed.
        assert_eq!(grown_bin(9, 5, ticks(5) * 3), 9);
        assert_eq!(ticks(MAX_BIN), 1);
        assert_eq!(ticks(0), TI_END);
    }

    /// After an accretion the step ends hold the kept particles, numbered
    /// as the compacted arrays number them, by the same ends (an end whose
    /// particles all went is gone).
    #[test]
    fn an_accretion_renumbers_the_step_ends() {
        let mut rng = crate::rng::Rng::new(3);
        let n = 500;
        let ti_end: Vec<u64> = (0..n).map(|_| (8.0 * rng.uniform()) as u64).collect();
        let keep: Vec<bool> = ti_end
            .iter()
            .map(|&t| t != 7 && rng.uniform() > 0.1)
            .collect();
        let mut ends = StepEnds::default();
        for (i, &t) in ti_end.iter().enumerate() {
            ends.push(t, i);
        }
        ends.retain(&keep);
        let expected: Vec<u64> = (0..n).filter(|&i| keep[i]).map(|i| ti_end[i]).collect();
        let mut by_end = BTreeMap::<u64, Vec<usize>>::new();
        for (i, &t) in expected.iter().enumerate() {
            by_end.entry(t).or_default().push(i);
        }
        assert!(!by_end.contains_key(&7));
        let mut got = BTreeMap::new();
        while let Some((t, particles)) = ends.pop_first() {
            got.insert(t, particles);
        }
        assert_eq!(got, by_end);
    }

    /// The parallel batches of the neighbour lists, pair forces and kicks
    /// follow the number of threads: a run with block steps (inactive
    /// neighbours receiving reactions) on one thread and on three must
    /// agree bit for bit.
    #[test]
    fn block_steps_do_not_depend_on_the_number_of_threads() {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let state = DiscParams {
                    n: 2000,
                    ..DiscParams::default()
                }
                .build()
                .unwrap();
                let mut sim = Simulation::new(state).unwrap();
                sim.advance_to(0.1, |_| {}).unwrap();
                let p = &sim.state.particles;
                let work = (sim.steps(), sim.updates());
                (work, p.pos.clone(), p.vel.clone(), sim.drift_vel.clone())
            })
        };
        let one = run(1);
        let (steps, updates) = one.0;
        // Fewer updates than steps times particles: some were inactive.
        assert!(updates < steps * 2000, "{updates} updates in {steps} steps");
        assert_eq!(one, run(3));
    }

    #[test]
    fn a_nan_position_stops_the_run_naming_particle_and_step() {
        let state = DiscParams {
            n: 200,
            ..DiscParams::default()
        }
        .build()
        .unwrap();
        let mut sim = Simulation::new(state).unwrap();
        sim.advance_to(0.01, |_| {}).unwrap();
        let k = 17;
        let id = sim.state.particles.id[k];
        sim.state.particles.pos[k][1] = f64::NAN;
        let err = sim.advance_to(0.02, |_| {}).unwrap_err();
        assert_eq!(
            err,
            SimError::NonFinite {
                id,
                step: sim.steps(),
                quantity: "position or h"
            }
        );
        assert!(err.to_string().contains(&format!("particle {id}")));
    }
}
