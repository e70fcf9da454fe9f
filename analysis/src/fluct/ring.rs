//! The ring of grid points of App. A3: `N_g` points at radius `R_s` and
//! height `z_s` about the centre, where the flow is sampled by SPH.
//!
//! At each point `a` the smoothing length and density solve the coupled
//! equations of Eq. A8,
//!
//! ```text
//! rho_a = sum_b m_b W(r_ab, h_a),     h_a = eta (m / rho_a)^(1/3)
//! ```
//!
//! with the simulator's cubic-spline kernel, k-d tree and Newton-bisection
//! solver ([`discdiag_sim::density::solve_points`]); `eta` is the
//! snapshot's `hfact` (1.14, the paper's value, when the header has none)
//! and `m` the particle mass. A particle quantity `A` is then interpolated by
//! SPH smoothing with the point's `h_a`,
//!
//! ```text
//! A(x_a) = sum_b (m_b / rho_b) A_b W(|x_a - x_b|, h_a)  /  sum_b (m_b / rho_b) W(|x_a - x_b|, h_a)
//! ```
//!
//! ([`discdiag_sim::density::interpolate`] for both sums). The denominator
//! (the interpolated unity) makes a constant field exact, so that the
//! orbital velocity, some hundred times the turbulent one, does not leak
//! into the fluctuations through the few-percent noise of the kernel sum.
//!
//! Velocities enter as fluctuations about the axisymmetric mean flow
//! ([`MeanFlow`]): each particle near the ring has its cylindrical
//! components `v_R, v_theta, v_z` about the centre, the mean flow
//! `<v_i>(R, z)` is their mass-weighted least-squares fit by a quadratic
//! polynomial in `(R - R_s, z - z_s)` over those particles (the azimuthal
//! average as a smooth function of `R` and `z`, with its radial and vertical
//! trends), and the ring interpolates each particle's
//! `u_i = v_i - <v_i>(R_b, z_b)`. Interpolating `v_x, v_y` and projecting
//! afterwards would count the shear of the rotation across a kernel
//! (Keplerian `v_theta ~ R^(-1/2)` changes by `h v_K / R` across it, more
//! than the fluctuations) as turbulence through the particle disorder.
//!
//! Only particles near the ring take part: those whose distance to the ring
//! circle in the R-z plane is below a radius `L` (first twice the kernel
//! support of the median `h` of the particles that reach the ring), with `L`
//! enlarged until it covers the kernel support `2 h_a` of every point, so
//! the sums are exactly those over the whole snapshot.
//!
//! The particles may be split between processes ([`Ring::build_in`]): each
//! then sums the kernel terms of its own particles at the points (the
//! density and its derivative at every iteration of `h`, the normalisation,
//! each interpolated quantity, the normal equations of the mean flow) and
//! the sums are reduced, so the ring is that of the whole snapshot.

use discdiag_sim::density::{self, DensityError, DensityParams, DensitySum};
use discdiag_sim::kernel::SUPPORT;
use discdiag_sim::neighbours::{KdTree, PeriodicBox};
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::grid::{Centre, Origin, Particles, Whole};
use crate::snapshot::Snapshot;

/// The paper's `eta` of Eq. A8, used when the snapshot has no `hfact`.
pub const ETA: f64 = 1.14;

/// Where the ring is and how finely it samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingParams {
    /// Centre of the ring (and of the cylindrical velocity components).
    pub centre: Centre,
    /// Radius `R_s`.
    pub r: f64,
    /// Height `z_s` above the centre.
    pub z: f64,
    /// Number of points `N_g`.
    pub points: usize,
    /// `eta` of Eq. A8 (default: the snapshot's `hfact`, else 1.14).
    pub eta: Option<f64>,
}

impl Default for RingParams {
    fn default() -> Self {
        RingParams {
            centre: Centre::Auto,
            r: 2.0,
            z: 0.0,
            points: 1024,
            eta: None,
        }
    }
}

/// The ring: points, their Eq. A8 solution, and the particles near it
/// (this process's, of a snapshot whose particles `parts` holds: every sum
/// at the points is reduced over the processes).
#[derive(Debug)]
pub struct Ring<'a> {
    /// Radius `R_s`.
    pub r: f64,
    /// Height `z_s`.
    pub z: f64,
    /// The centre the ring is laid about.
    pub origin: Origin,
    /// Azimuth of each point, `theta_j = 2 pi j / N_g`.
    pub theta: Vec<f64>,
    /// Position of each point.
    pub points: Vec<[f64; 3]>,
    /// Smoothing length of each point (Eq. A8).
    pub h: Vec<f64>,
    /// Density of each point (Eq. A8).
    pub rho: Vec<f64>,
    /// Number of particles within `2 h` of each point.
    pub neighbours: Vec<usize>,
    /// Snapshot rows of the particles near the ring, in tree order of `tree`.
    rows: Vec<usize>,
    /// Every particle closer than this to the ring circle is in `rows`.
    reach: f64,
    masses: Vec<f64>,
    particle_rho: Vec<f64>,
    tree: KdTree,
    /// The interpolated unity at each point (the normalisation).
    norm: Vec<f64>,
    /// Where the snapshot's particles are.
    parts: &'a dyn Particles,
}

/// The most ring points: at R = 2 and h = 0.01 (a disc of some 1e8
/// particles) 4096 points already space the ring at h/3; 65536 sample far
/// beyond any SPH resolution, and more only cost time (10^7 points took
/// 47 s and 3.4 GB).
pub const MAX_POINTS: usize = 1 << 16;
/// The largest eta of the ring's density iteration (Eq. A8): 2145
/// neighbours a kernel, against 58 at the usual 1.2.
const MAX_ETA: f64 = 4.0;

/// Attempts at enlarging the particle selection before giving up.
const MAX_WIDENING: usize = 8;

fn sim_error(e: DensityError) -> Error {
    Error::Diagnostic(format!("ring density iteration (Eq. A8): {e}"))
}

/// An error of the solve of Eq. A8 at the points: the solver's, or one of
/// the reduction of its sums.
struct SolveError(Error);

impl From<DensityError> for SolveError {
    fn from(e: DensityError) -> Self {
        SolveError(sim_error(e))
    }
}

impl Ring<'static> {
    /// Lays the ring on `snap` and solves Eq. A8 at its points.
    ///
    /// Errors: a radius or point count out of range, a ring that no
    /// particle reaches within `2h`, or a height above the disc surface (the
    /// highest or lowest particle of the annulus around `R_s`).
    pub fn build(snap: &Snapshot, p: &RingParams) -> Result<Ring<'static>> {
        Ring::build_in(&Whole, snap, p)
    }
}

impl<'a> Ring<'a> {
    /// [`Ring::build`] on the snapshot whose particles `parts` holds, `snap`
    /// being this process's part of them: each process sums the kernel
    /// terms of its own particles at the points, and the sums are reduced
    /// at every iteration of `h`, so the ring is that of the whole snapshot.
    pub fn build_in(parts: &'a dyn Particles, snap: &Snapshot, p: &RingParams) -> Result<Ring<'a>> {
        if !(p.r.is_finite() && p.r > 0.0 && p.z.is_finite()) {
            return Err(Error::Diagnostic(format!(
                "the ring needs a positive radius and a finite height, got R = {}, z = {}",
                p.r, p.z
            )));
        }
        if !(8..=MAX_POINTS).contains(&p.points) {
            return Err(Error::Diagnostic(format!(
                "the ring needs 8 to {MAX_POINTS} points, got {}: 256 to 4096 resolve every \
                 wavenumber up to k_2 = 1/h (a point spacing of 2 pi R / N_g well below h)",
                p.points
            )));
        }
        let eta = p.eta.or(snap.meta.hfact).unwrap_or(ETA);
        if !(eta > 0.0 && eta <= MAX_ETA) {
            return Err(Error::Diagnostic(format!(
                "eta = {eta} of h = eta (m/rho)^(1/3) must be within 0 .. {MAX_ETA}: a kernel then holds (4/3) pi (2 eta)^3 neighbours, 58 at the usual 1.2 and 2145 at {MAX_ETA}, and beyond the density iteration searches most of the disc"
            )));
        }
        let origin = parts.origin(snap, p.centre)?;
        let (x, y, z) = (snap.f64s("x")?, snap.f64s("y")?, snap.f64s("z")?);
        let (m, h) = (snap.f64s("m")?, snap.f64s("h")?);
        let dist = distances(snap, &origin, p.r, p.z)?;
        check_surface(parts, snap, p, &origin)?;
        // The particles whose kernels reach the ring.
        let (touch_h, touch_m): (Vec<f64>, Vec<f64>) = dist
            .par_iter()
            .zip(h)
            .zip(m)
            .filter(|((d, h), _)| **d < SUPPORT * **h)
            .map(|((_, &h), &m)| (h, m))
            .unzip();
        let touch_n = parts.total(Ok(touch_h.len()))?;
        if touch_n == 0 {
            return Err(Error::Diagnostic(format!(
                "no particle is within 2h of the ring at R = {}, z = {}: the ring lies outside the disc",
                p.r, p.z
            )));
        }
        // The common particle mass, else the mean mass of those particles.
        let range = m.iter().fold(None, |r: Option<(f64, f64)>, &v| {
            Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
        });
        let mass = match parts.span(Ok(range))? {
            Some((lo, hi)) if lo == hi => lo,
            _ => parts.sum(Ok(vec![touch_m.iter().sum::<f64>()]))?[0] / touch_n as f64,
        };
        // Their median h: the first guess of the points' h and of the
        // selection radius (the few large h of the disc's surface layers
        // would select most of the disc).
        let h_guess = parts.nth(Ok(touch_h), touch_n / 2)?;
        let rho_col = snap.f64s("rho").ok();
        let theta: Vec<f64> = (0..p.points)
            .map(|j| std::f64::consts::TAU * j as f64 / p.points as f64)
            .collect();
        let points: Vec<[f64; 3]> = theta
            .iter()
            .map(|t| {
                [
                    origin.pos[0] + p.r * t.cos(),
                    origin.pos[1] + p.r * t.sin(),
                    origin.pos[2] + p.z,
                ]
            })
            .collect();
        let params = DensityParams {
            eta,
            ..DensityParams::default()
        };
        let mut reach = 2.0 * SUPPORT * h_guess;
        for _ in 0..MAX_WIDENING {
            let rows: Vec<usize> = (0..snap.len()).filter(|&i| dist[i] < reach).collect();
            let pos: Vec<[f64; 3]> = rows.iter().map(|&i| [x[i], y[i], z[i]]).collect();
            let hs: Vec<f64> = rows.iter().map(|&i| h[i]).collect();
            let masses: Vec<f64> = rows.iter().map(|&i| m[i]).collect();
            // Particle densities: the file's, else those of Eq. 3 from h.
            let particle_rho: Vec<f64> = rows
                .iter()
                .map(|&i| rho_col.map_or(m[i] * (eta / h[i]).powi(3), |r| r[i]))
                .collect();
            let tree = KdTree::build(&pos, &hs, PeriodicBox::open())
                .map_err(|e| Error::Diagnostic(format!("ring neighbour tree: {e}")))?;
            let sol = density::solve_points_summed(&points, mass, h_guess, &params, |active, h| {
                let mine = active
                    .par_iter()
                    .zip(h)
                    .map(|(&k, &h)| density::sum_at(&tree, &masses, points[k], h))
                    .collect::<std::result::Result<Vec<DensitySum>, _>>()
                    .map(|s| {
                        s.iter()
                            .flat_map(|s| [s.rho, s.drho_dh, s.neighbours as f64])
                            .collect()
                    })
                    .map_err(sim_error);
                let all = parts.sum(mine).map_err(SolveError)?;
                Ok::<_, SolveError>(
                    all.chunks(3)
                        .map(|c| DensitySum {
                            rho: c[0],
                            drho_dh: c[1],
                            neighbours: c[2] as usize,
                        })
                        .collect(),
                )
            })
            .map_err(|SolveError(e)| e)?;
            let h_max = sol.iter().map(|s| s.h).fold(0.0, f64::max);
            if SUPPORT * h_max < reach {
                let h: Vec<f64> = sol.iter().map(|s| s.h).collect();
                let norm = summed_at(parts, &tree, &masses, &particle_rho, &points, &h, |_| 1.0)?;
                return Ok(Ring {
                    r: p.r,
                    z: p.z,
                    origin,
                    theta,
                    points,
                    h: sol.iter().map(|s| s.h).collect(),
                    rho: sol.iter().map(|s| s.rho).collect(),
                    neighbours: sol.iter().map(|s| s.neighbours).collect(),
                    rows,
                    reach,
                    masses,
                    particle_rho,
                    tree,
                    norm,
                    parts,
                });
            }
            reach = 2.0 * SUPPORT * h_max;
        }
        Err(Error::Diagnostic(format!(
            "the ring at R = {}, z = {}: the smoothing lengths of its points keep growing \
             (the disc is too sparse there)",
            p.r, p.z
        )))
    }

    /// Number of points `N_g`.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the ring has no point (never, once built).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The smoothing length at `(R_s, z_s)`: the mean over the points (the
    /// disc is axisymmetric, so `h` does not depend on `theta`).
    pub fn h_mean(&self) -> f64 {
        self.h.iter().sum::<f64>() / self.len() as f64
    }

    /// The ring mean of the point densities.
    pub fn rho_mean(&self) -> f64 {
        self.rho.iter().sum::<f64>() / self.len() as f64
    }

    /// The snapshot rows of the particles near the ring (those that enter
    /// the sums), in the order of [`Ring::interpolate_near`]'s values.
    pub fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// Every particle closer than this to the ring circle (in the R-z
    /// plane) is one of [`Ring::rows`].
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Normalised SPH interpolation (module docs) at every point of the
    /// particle column `values` (indexed by snapshot row).
    pub fn interpolate(&self, values: &[f64]) -> Result<Vec<f64>> {
        self.check_rows(values.len())?;
        let rows = &self.rows;
        self.interpolate_by(|j| values[rows[j]])
    }

    /// Normalised SPH interpolation of values given only for the particles
    /// near the ring, in the order of [`Ring::rows`].
    pub fn interpolate_near(&self, values: &[f64]) -> Result<Vec<f64>> {
        if values.len() != self.rows.len() {
            return Err(Error::Diagnostic(format!(
                "{} values given for the {} particles near the ring",
                values.len(),
                self.rows.len()
            )));
        }
        self.interpolate_by(|j| values[j])
    }

    fn interpolate_by(&self, value: impl Fn(usize) -> f64 + Sync) -> Result<Vec<f64>> {
        let sums = summed_at(
            self.parts,
            &self.tree,
            &self.masses,
            &self.particle_rho,
            &self.points,
            &self.h,
            value,
        )?;
        Ok(sums.iter().zip(&self.norm).map(|(v, n)| v / n).collect())
    }

    /// The cylindrical coordinates `(R, z)` about the centre and velocity
    /// components `[v_R, v_theta, v_z]` relative to the centre's velocity
    /// of each particle near the ring, in the order of [`Ring::rows`]
    /// (needs `vx vy vz`).
    fn near_velocities(&self, snap: &Snapshot) -> Result<Vec<([f64; 2], [f64; 3])>> {
        let (x, y, z) = (snap.f64s("x")?, snap.f64s("y")?, snap.f64s("z")?);
        let (vx, vy, vz) = (snap.f64s("vx")?, snap.f64s("vy")?, snap.f64s("vz")?);
        self.check_rows(x.len())?;
        let (o, w) = (self.origin.pos, self.origin.vel);
        Ok(self
            .rows
            .iter()
            .map(|&i| {
                let (dx, dy) = (x[i] - o[0], y[i] - o[1]);
                let (s, c) = dy.atan2(dx).sin_cos();
                let (ux, uy) = (vx[i] - w[0], vy[i] - w[1]);
                (
                    [dx.hypot(dy), z[i] - o[2]],
                    [c * ux + s * uy, c * uy - s * ux, vz[i] - w[2]],
                )
            })
            .collect())
    }

    /// The axisymmetric mean flow of the particles near the ring (module
    /// docs; needs `vx vy vz`).
    pub fn mean_flow(&self, snap: &Snapshot) -> Result<MeanFlow> {
        MeanFlow::fit(self, &self.near_velocities(snap)?)
    }

    /// The velocity fluctuations `u_R, u_theta, u_z` at each point: the
    /// interpolation of each particle's velocity less the [`MeanFlow`] at
    /// its `(R, z)` (module docs; needs `vx vy vz`).
    pub fn fluctuations(&self, snap: &Snapshot) -> Result<[Vec<f64>; 3]> {
        let near = self.near_velocities(snap)?;
        let mean = MeanFlow::fit(self, &near)?;
        let u = |i: usize| -> Result<Vec<f64>> {
            let values: Vec<f64> = near
                .iter()
                .map(|&([r, z], v)| v[i] - mean.at(r, z)[i])
                .collect();
            self.interpolate_near(&values)
        };
        Ok([u(0)?, u(1)?, u(2)?])
    }

    /// The azimuthal acceleration `a_theta` at each point from the
    /// snapshot's `ax ay` columns: each particle's own azimuthal component
    /// about the centre, interpolated (as the velocities are), so that the
    /// central gravity, radial at every particle, leaves nothing.
    pub fn a_theta(&self, snap: &Snapshot) -> Result<Vec<f64>> {
        let (ax, ay) = (snap.f64s("ax")?, snap.f64s("ay")?);
        let at = self.near_azimuthal(snap, |k| {
            let i = self.rows[k];
            (ax[i], ay[i])
        })?;
        self.interpolate_near(&at)
    }

    /// `a_theta` at each point from accelerations given for the particles
    /// near the ring, in the order of [`Ring::rows`] (projected per
    /// particle as in [`Ring::a_theta`]).
    pub fn a_theta_near(&self, snap: &Snapshot, ax: &[f64], ay: &[f64]) -> Result<Vec<f64>> {
        if ax.len() != self.rows.len() || ay.len() != self.rows.len() {
            return Err(Error::Diagnostic(format!(
                "{} and {} accelerations given for the {} particles near the ring",
                ax.len(),
                ay.len(),
                self.rows.len()
            )));
        }
        let at = self.near_azimuthal(snap, |k| (ax[k], ay[k]))?;
        self.interpolate_near(&at)
    }

    /// The azimuthal component `(dx a_y - dy a_x) / R` about the centre of
    /// the vector `a(k)` of the `k`-th particle near the ring.
    fn near_azimuthal(&self, snap: &Snapshot, a: impl Fn(usize) -> (f64, f64)) -> Result<Vec<f64>> {
        let (x, y) = (snap.f64s("x")?, snap.f64s("y")?);
        self.check_rows(x.len())?;
        let o = self.origin.pos;
        Ok(self
            .rows
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                let (dx, dy) = (x[i] - o[0], y[i] - o[1]);
                let (ax, ay) = a(k);
                (dx * ay - dy * ax) / dx.hypot(dy)
            })
            .collect())
    }

    /// Refuses a snapshot of `n` particles that lacks a row of the ring's.
    fn check_rows(&self, n: usize) -> Result<()> {
        match self.rows.iter().max() {
            Some(&last) if last >= n => Err(Error::Diagnostic(format!(
                "the snapshot has {n} particles, the ring needs row {last}"
            ))),
            _ => Ok(()),
        }
    }
}

/// Number of terms of the mean-flow polynomial: `1, x, y, x^2, x y, y^2`.
const TERMS: usize = 6;

/// The terms of the mean-flow polynomial at `x = (R - R_s) / L`,
/// `y = (z - z_s) / L` (`L` the selection radius, so that every term is of
/// order one).
fn terms(x: f64, y: f64) -> SVector<f64, TERMS> {
    SVector::from([1.0, x, y, x * x, x * y, y * y])
}

/// Singular values of the normal matrix below this fraction of the largest
/// are dropped (a direction the particles do not span, e.g. `z` in a disc
/// of zero thickness).
const RANK_TOLERANCE: f64 = 1e-10;

/// The axisymmetric mean flow near a ring, `<v_R>, <v_theta>, <v_z>` as
/// functions of `(R, z)`: the mass-weighted least-squares fit of the
/// particles' cylindrical velocities by a quadratic polynomial in
/// `(R - R_s, z - z_s)` (the azimuthal mean of Sect. 3.2 near the ring,
/// with its shear: a Keplerian `v_theta` is matched to second order in
/// `(R - R_s) / R_s`, leaving a residual of third order). The turbulent
/// fluctuations of Eqs. 22 and 24 are the velocities about it.
#[derive(Clone, Debug, PartialEq)]
pub struct MeanFlow {
    r: f64,
    z: f64,
    scale: f64,
    coef: [SVector<f64, TERMS>; 3],
}

impl MeanFlow {
    /// Fits the mean flow to the particles near `ring`, given as
    /// `([R, z], [v_R, v_theta, v_z])` about the centre.
    fn fit(ring: &Ring, near: &[([f64; 2], [f64; 3])]) -> Result<MeanFlow> {
        let scale = ring.reach;
        let mut a = SMatrix::<f64, TERMS, TERMS>::zeros();
        let mut b = [SVector::<f64, TERMS>::zeros(); 3];
        for (([r, z], v), &m) in near.iter().zip(&ring.masses) {
            let t = terms((r - ring.r) / scale, (z - ring.z) / scale);
            a += m * t * t.transpose();
            for (bi, vi) in b.iter_mut().zip(v) {
                *bi += m * vi * t;
            }
        }
        // The normal equations of every process's particles.
        let mine: Vec<f64> = a
            .iter()
            .chain(b.iter().flat_map(|bi| bi.iter()))
            .copied()
            .collect();
        let all = ring.parts.sum(Ok(mine))?;
        let (sa, sb) = all.split_at(TERMS * TERMS);
        let a = SMatrix::<f64, TERMS, TERMS>::from_column_slice(sa);
        let b: [SVector<f64, TERMS>; 3] =
            std::array::from_fn(|i| SVector::from_column_slice(&sb[i * TERMS..(i + 1) * TERMS]));
        let svd = a.svd(true, true);
        let eps = RANK_TOLERANCE * svd.singular_values.max();
        let solve = |bi: &SVector<f64, TERMS>| {
            svd.solve(bi, eps)
                .map_err(|e| Error::Diagnostic(format!("mean flow near the ring: {e}")))
        };
        let coef = [solve(&b[0])?, solve(&b[1])?, solve(&b[2])?];
        if coef.iter().any(|c| c.iter().any(|x| !x.is_finite())) {
            return Err(Error::Diagnostic(
                "mean flow near the ring: the particle velocities are not finite".into(),
            ));
        }
        Ok(MeanFlow {
            r: ring.r,
            z: ring.z,
            scale,
            coef,
        })
    }

    /// `<v_R>, <v_theta>, <v_z>` at cylindrical radius `r` and height `z`
    /// about the centre (relative to the centre's velocity).
    pub fn at(&self, r: f64, z: f64) -> [f64; 3] {
        let t = terms((r - self.r) / self.scale, (z - self.z) / self.scale);
        self.coef.map(|c| c.dot(&t))
    }
}

/// The SPH sums `sum_b m_b / rho_b A_b W(|x_a - x_b|, h_a)` at every point
/// `x_a` of `points` with its `h_a`, `A_b = value(b)`, over the particles
/// of `tree` (this process's), added up over the processes of `parts`.
fn summed_at(
    parts: &dyn Particles,
    tree: &KdTree,
    masses: &[f64],
    rho: &[f64],
    points: &[[f64; 3]],
    h: &[f64],
    value: impl Fn(usize) -> f64 + Sync,
) -> Result<Vec<f64>> {
    let mine = points
        .par_iter()
        .zip(h)
        .map(|(&x, &h)| density::interpolate(tree, masses, rho, x, h, &value))
        .collect::<std::result::Result<Vec<f64>, _>>()
        .map_err(sim_error);
    parts.sum(mine)
}

/// The distance of each particle of `snap` to the ring circle of radius `r`
/// at height `z` about `origin`, in the R-z plane.
pub fn distances(snap: &Snapshot, origin: &Origin, r: f64, z: f64) -> Result<Vec<f64>> {
    let (xs, ys, zs) = (snap.f64s("x")?, snap.f64s("y")?, snap.f64s("z")?);
    Ok((0..snap.len())
        .into_par_iter()
        .map(|i| {
            let (dx, dy) = (xs[i] - origin.pos[0], ys[i] - origin.pos[1]);
            let dr = (dx * dx + dy * dy).sqrt() - r;
            let dz = zs[i] - origin.pos[2] - z;
            (dr * dr + dz * dz).sqrt()
        })
        .collect())
}

/// Refuses a ring height beyond the disc surface at `R_s`: above the highest
/// (below the lowest) particle of the annulus `|R - R_s| < 2h`.
fn check_surface(
    parts: &dyn Particles,
    snap: &Snapshot,
    p: &RingParams,
    origin: &Origin,
) -> Result<()> {
    let (x, y, z, h) = (
        snap.f64s("x")?,
        snap.f64s("y")?,
        snap.f64s("z")?,
        snap.f64s("h")?,
    );
    let (lo, hi) = (0..snap.len())
        .into_par_iter()
        .filter_map(|i| {
            let (dx, dy) = (x[i] - origin.pos[0], y[i] - origin.pos[1]);
            ((dx * dx + dy * dy).sqrt() - p.r)
                .abs()
                .lt(&(SUPPORT * h[i]))
                .then_some(z[i] - origin.pos[2])
        })
        .fold(
            || (f64::INFINITY, f64::NEG_INFINITY),
            |(lo, hi), zc| (lo.min(zc), hi.max(zc)),
        )
        .reduce(
            || (f64::INFINITY, f64::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let Some((lo, hi)) = parts.span(Ok((lo <= hi).then_some((lo, hi))))? else {
        return Err(Error::Diagnostic(format!(
            "no particle is within 2h of R = {}: the ring lies outside the disc",
            p.r
        )));
    };
    if p.z > hi || p.z < lo {
        return Err(Error::Diagnostic(format!(
            "z = {} is beyond the disc surface at R = {} (its particles span z = {lo:.4} .. {hi:.4})",
            p.z, p.r
        )));
    }
    Ok(())
}
