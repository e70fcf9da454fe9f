//! The simulation state handed to the caller at each output: particles,
//! time, accreted totals and every physical and numerical parameter, plus
//! the per-output time-series record.

use thiserror::Error;

use crate::density::DensityParams;
use crate::eos::LocallyIsothermal;
use crate::forces::Star;
use crate::invalid::InvalidParameter;
use crate::neighbours::PeriodicBox;
use crate::viscosity::ArtificialViscosity;

/// Errors in a state or its parameters.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StateError {
    /// Particle columns of different lengths.
    #[error("particle column {column} has {len} entries, expected {expected}")]
    ColumnLength {
        /// Column name.
        column: &'static str,
        /// Its length.
        len: usize,
        /// The length of `id`.
        expected: usize,
    },
    /// A NaN or infinite value in the initial data.
    #[error("particle {id}: non-finite {column}")]
    NonFinite {
        /// Id of the particle.
        id: u64,
        /// Column name.
        column: &'static str,
    },
    /// A mass or smoothing length that is not positive.
    #[error("particle {id}: {column} must be positive")]
    NotPositive {
        /// Id of the particle.
        id: u64,
        /// Column name.
        column: &'static str,
    },
    /// A numerical parameter out of range.
    #[error(transparent)]
    Parameter(#[from] InvalidParameter),
}

/// What the parameters checked here belong to, in their errors.
const OWNER: &str = "simulation parameter";

/// Time-stepping scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum StepMode {
    /// Individual power-of-two block time steps (Phantom-like).
    #[default]
    Block,
    /// One global step for all particles (the smallest of the block steps).
    Global,
}

/// Time-step criteria and scheme.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimestepParams {
    /// Courant factor `C` in `dt = C h / v_sig` (0.3).
    pub courant: f64,
    /// Force factor `C_f` in `dt = C_f sqrt(h / |a|)` (0.25).
    pub force: f64,
    /// Largest allowed step (infinite: only the output interval limits it).
    pub dt_max: f64,
    /// Block or global time steps.
    pub mode: StepMode,
}

impl Default for TimestepParams {
    fn default() -> Self {
        TimestepParams {
            courant: 0.3,
            force: 0.25,
            dt_max: f64::INFINITY,
            mode: StepMode::Block,
        }
    }
}

/// Every physical and numerical parameter of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Locally isothermal equation of state (Eq. 12).
    pub eos: LocallyIsothermal,
    /// Artificial viscosity (Eq. 4-6).
    pub viscosity: ArtificialViscosity,
    /// The central star, if any.
    pub star: Option<Star>,
    /// Particles closer than this to the origin are accreted (removed), if set.
    pub accretion_radius: Option<f64>,
    /// Density iteration (Eq. 3).
    pub density: DensityParams,
    /// Time stepping.
    pub timestep: TimestepParams,
    /// Periodic axes, if any.
    pub boundary: PeriodicBox,
}

impl Params {
    /// Checks the parameters not already checked by their constructors.
    pub fn validate(&self) -> Result<(), StateError> {
        let positive = |name, value: f64| {
            InvalidParameter::require(
                OWNER,
                name,
                value,
                value > 0.0,
                "must be finite and positive",
            )
        };
        if let Some(r) = self.accretion_radius {
            positive("accretion_radius", r)?;
        }
        positive("courant", self.timestep.courant)?;
        positive("force", self.timestep.force)?;
        if self.timestep.dt_max.is_nan() || self.timestep.dt_max <= 0.0 {
            return Err(InvalidParameter {
                owner: OWNER,
                name: "dt_max",
                value: self.timestep.dt_max,
                reason: "must be positive",
            }
            .into());
        }
        if self.density.max_iterations == 0 {
            return Err(InvalidParameter {
                owner: OWNER,
                name: "max_iterations",
                value: 0.0,
                reason: "must be at least 1",
            }
            .into());
        }
        positive("eta", self.density.eta)?;
        positive("density tolerance", self.density.tolerance)?;
        Ok(())
    }
}

/// Particle data, one entry per particle in every column.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Particles {
    /// Unique particle id, kept through reordering and accretion.
    pub id: Vec<u64>,
    /// Position.
    pub pos: Vec<[f64; 3]>,
    /// Velocity (synchronised at output times).
    pub vel: Vec<[f64; 3]>,
    /// Mass.
    pub mass: Vec<f64>,
    /// Smoothing length (Eq. 3).
    pub h: Vec<f64>,
    /// Density (Eq. 3 / A8).
    pub rho: Vec<f64>,
    /// Grad-h term `Omega`.
    pub omega: Vec<f64>,
    /// Total acceleration (hydro + star).
    pub acc: Vec<[f64; 3]>,
}

impl Particles {
    /// Particles from initial columns; `rho` and `acc` start at zero and
    /// `omega` at one until the integrator computes them.
    pub fn new(
        id: Vec<u64>,
        pos: Vec<[f64; 3]>,
        vel: Vec<[f64; 3]>,
        mass: Vec<f64>,
        h: Vec<f64>,
    ) -> Result<Self, StateError> {
        let n = id.len();
        let p = Particles {
            rho: vec![0.0; n],
            omega: vec![1.0; n],
            acc: vec![[0.0; 3]; n],
            id,
            pos,
            vel,
            mass,
            h,
        };
        p.validate()?;
        Ok(p)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Whether there is no particle.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Checks column lengths, finiteness of positions, velocities, masses and
    /// smoothing lengths, and positivity of masses and smoothing lengths.
    pub fn validate(&self) -> Result<(), StateError> {
        let n = self.id.len();
        for (column, len) in [
            ("pos", self.pos.len()),
            ("vel", self.vel.len()),
            ("mass", self.mass.len()),
            ("h", self.h.len()),
            ("rho", self.rho.len()),
            ("omega", self.omega.len()),
            ("acc", self.acc.len()),
        ] {
            if len != n {
                return Err(StateError::ColumnLength {
                    column,
                    len,
                    expected: n,
                });
            }
        }
        for i in 0..n {
            let id = self.id[i];
            let finite = |column, ok: bool| {
                if ok {
                    Ok(())
                } else {
                    Err(StateError::NonFinite { id, column })
                }
            };
            finite("pos", self.pos[i].iter().all(|c| c.is_finite()))?;
            finite("vel", self.vel[i].iter().all(|c| c.is_finite()))?;
            finite("mass", self.mass[i].is_finite())?;
            finite("h", self.h[i].is_finite())?;
            for (column, v) in [("mass", self.mass[i]), ("h", self.h[i])] {
                if v <= 0.0 {
                    return Err(StateError::NotPositive { id, column });
                }
            }
        }
        Ok(())
    }

    /// Reorders every column: entry `k` becomes the old entry `order[k]`.
    pub(crate) fn permute(&mut self, order: &[usize]) {
        permute(&mut self.id, order);
        permute(&mut self.pos, order);
        permute(&mut self.vel, order);
        permute(&mut self.mass, order);
        permute(&mut self.h, order);
        permute(&mut self.rho, order);
        permute(&mut self.omega, order);
        permute(&mut self.acc, order);
    }

    /// Keeps the particles whose `keep` entry is true, in order.
    pub(crate) fn retain(&mut self, keep: &[bool]) {
        retain(&mut self.id, keep);
        retain(&mut self.pos, keep);
        retain(&mut self.vel, keep);
        retain(&mut self.mass, keep);
        retain(&mut self.h, keep);
        retain(&mut self.rho, keep);
        retain(&mut self.omega, keep);
        retain(&mut self.acc, keep);
    }
}

/// `v[k] <- v[order[k]]`.
pub(crate) fn permute<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
    *v = order.iter().map(|&i| v[i]).collect();
}

/// Keeps `v[k]` where `keep[k]`.
pub(crate) fn retain<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter().copied();
    v.retain(|_| k.next().unwrap_or(true));
}

/// Mass, linear and angular momentum of the accreted particles, kept so that
/// totals including the star stay conserved and `Mdot_0(t)` can be measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Accreted {
    /// Number of particles accreted.
    pub count: u64,
    /// Accreted mass.
    pub mass: f64,
    /// Accreted linear momentum.
    pub momentum: [f64; 3],
    /// Accreted angular momentum about the origin.
    pub angular_momentum: [f64; 3],
}

impl Accreted {
    /// Adds a particle of mass `m` at `x` moving at `v`.
    pub fn absorb(&mut self, m: f64, x: [f64; 3], v: [f64; 3]) {
        self.count += 1;
        self.mass += m;
        let l = cross(x, v);
        for a in 0..3 {
            self.momentum[a] += m * v[a];
            self.angular_momentum[a] += m * l[a];
        }
    }
}

/// `a x b`.
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Everything a snapshot holds: particles, time, accreted totals, parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// The particles.
    pub particles: Particles,
    /// Simulated time.
    pub time: f64,
    /// Totals accreted by the star.
    pub accreted: Accreted,
    /// Physical and numerical parameters.
    pub params: Params,
}

impl State {
    /// A state at `time` with nothing accreted yet.
    pub fn new(particles: Particles, time: f64, params: Params) -> Result<Self, StateError> {
        let s = State {
            particles,
            time,
            accreted: Accreted::default(),
            params,
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks particles and parameters.
    pub fn validate(&self) -> Result<(), StateError> {
        InvalidParameter::require(OWNER, "time", self.time, true, "must be finite")?;
        self.params.validate()?;
        self.particles.validate()
    }

    /// Conserved totals of the gas plus what was accreted.
    pub fn totals(&self) -> Totals {
        let p = &self.particles;
        let mut t = Totals {
            ekin: 0.0,
            epot: 0.0,
            angular_momentum: self.accreted.angular_momentum,
            momentum: self.accreted.momentum,
            mass: self.accreted.mass,
        };
        for i in 0..p.len() {
            let (m, x, v, h) = (p.mass[i], p.pos[i], p.vel[i], p.h[i]);
            t.ekin += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if let Some(star) = &self.params.star {
                t.epot += m * star.potential(x, h);
            }
            let l = cross(x, v);
            for a in 0..3 {
                t.angular_momentum[a] += m * l[a];
                t.momentum[a] += m * v[a];
            }
            t.mass += m;
        }
        t
    }
}

/// Totals over the gas and the accreted particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Totals {
    /// Kinetic energy of the gas.
    pub ekin: f64,
    /// Potential energy of the gas in the star's field.
    pub epot: f64,
    /// Angular momentum of gas plus accreted.
    pub angular_momentum: [f64; 3],
    /// Linear momentum of gas plus accreted.
    pub momentum: [f64; 3],
    /// Mass of gas plus accreted.
    pub mass: f64,
}

/// One line of `timeseries.csv`: `t,ekin,epot,lx,ly,lz,m_accreted,n,dt_min,dt_max`
/// (angular momentum including what was accreted).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Time.
    pub t: f64,
    /// Kinetic energy of the gas.
    pub ekin: f64,
    /// Potential energy of the gas in the star's field.
    pub epot: f64,
    /// Angular momentum `x` component, gas plus accreted.
    pub lx: f64,
    /// Angular momentum `y` component, gas plus accreted.
    pub ly: f64,
    /// Angular momentum `z` component, gas plus accreted.
    pub lz: f64,
    /// Mass accreted so far.
    pub m_accreted: f64,
    /// Number of gas particles.
    pub n: usize,
    /// Smallest time step used since the previous record.
    pub dt_min: f64,
    /// Largest time step used since the previous record.
    pub dt_max: f64,
}

impl Record {
    /// The record of `state`, with the step range used to reach it.
    pub fn new(state: &State, dt_min: f64, dt_max: f64) -> Self {
        let t = state.totals();
        Record {
            t: state.time,
            ekin: t.ekin,
            epot: t.epot,
            lx: t.angular_momentum[0],
            ly: t.angular_momentum[1],
            lz: t.angular_momentum[2],
            m_accreted: state.accreted.mass,
            n: state.particles.len(),
            dt_min,
            dt_max,
        }
    }
}
