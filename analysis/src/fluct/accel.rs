//! Hydrodynamic accelerations (Eq. 1: pressure with grad-h, plus the
//! artificial viscosity of Eqs. 4-6) of the particles near a [`Ring`], for
//! snapshots that hold no `ax ay az`, computed with the simulator's density
//! iteration ([`discdiag_sim::density::solve_particles`], Eq. 3) and force
//! loop ([`discdiag_sim::forces::hydro_forces`]).
//!
//! Only the particles that matter are used, each set selected by its
//! distance to the ring circle: the targets, the ring's particles within
//! `L = 2 h_p` of the circle (`h_p` the largest `h` of the ring points, so
//! that every particle inside a point's kernel is one), the particles they
//! interact with (`j` with `d_j < L + 2 max(h_t, h_j)`, `h_t` the largest
//! target `h`), and the neighbours of those within `2h` of their solved
//! `h`, for their densities (Eq. 3). The star's pull is radial about the centre and adds nothing
//! to `a_theta`; it is left out.

use discdiag_sim::density::{self, DensityParams};
use discdiag_sim::forces::{FluidParticle, hydro_forces};
use discdiag_sim::kernel::SUPPORT;
use discdiag_sim::neighbours::{KdTree, PeriodicBox};
use discdiag_sim::viscosity::ArtificialViscosity;

use super::ring::{Ring, distances};
use crate::error::{Error, Result};
use crate::meta::{LocallyIsothermal, RadiusGeometry};
use crate::snapshot::Snapshot;

/// Margin on the snapshot's `h` in the selections, for `h` that the Eq. 3
/// solution changes a little.
const SAFETY: f64 = 1.25;

fn sim_error(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Diagnostic(format!("accelerations from the force routine: {what}: {e}"))
}

/// Rows of the particles closer than `reach` to the ring, ascending.
fn within(dist: &[f64], reach: f64) -> Vec<usize> {
    (0..dist.len()).filter(|&i| dist[i] < reach).collect()
}

fn max_h(h: &[f64], rows: &[usize]) -> f64 {
    rows.iter().map(|&i| h[i]).fold(0.0, f64::max)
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
    // Interaction partners: j meets a target i only if
    // |x_i - x_j| < 2 max(h_i, h_j), and |x_i - x_j| > d_j - reach.
    let h_t = max_h(h, &targets);
    let force_rows: Vec<usize> = (0..dist.len())
        .filter(|&j| dist[j] < reach + SAFETY * SUPPORT * h_t.max(h[j]))
        .collect();
    let d_max = force_rows.iter().map(|&j| dist[j]).fold(0.0, f64::max);
    let pos =
        |rows: &[usize]| -> Vec<[f64; 3]> { rows.iter().map(|&i| [x[i], y[i], z[i]]).collect() };
    let col = |c: &[f64], rows: &[usize]| -> Vec<f64> { rows.iter().map(|&i| c[i]).collect() };
    // Positions of `sub` (ascending) within `all` (ascending).
    let index_in = |all: &[usize], sub: &[usize]| -> Vec<usize> {
        sub.iter()
            .map(|r| all.binary_search(r).unwrap_or_default())
            .collect()
    };
    // Their densities: the neighbours within 2h of each, enlarged until the
    // solved h are covered.
    let params = DensityParams {
        eta,
        ..DensityParams::default()
    };
    let mut margin = SAFETY * SUPPORT * max_h(h, &force_rows);
    let sol = loop {
        let density_rows = within(&dist, d_max + margin);
        let d_pos = pos(&density_rows);
        let d_h = col(h, &density_rows);
        let d_m = col(m, &density_rows);
        let d_tree =
            KdTree::build(&d_pos, &d_h, PeriodicBox::open()).map_err(|e| sim_error("tree", e))?;
        let sol = density::solve_particles(
            &d_tree,
            &d_pos,
            &d_m,
            &d_h,
            &index_in(&density_rows, &force_rows),
            &params,
        )
        .map_err(|e| sim_error("density (Eq. 3)", e))?;
        let h_max = sol.iter().map(|s| s.h).fold(0.0, f64::max);
        if SUPPORT * h_max < margin {
            break sol;
        }
        margin = SAFETY * SUPPORT * h_max;
    };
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
    let forces = hydro_forces(&f_tree, &fluid, av, &index_in(&force_rows, &targets))
        .map_err(|e| sim_error("forces (Eq. 1)", e))?;
    let (mut ax, mut ay) = (vec![0.0; ring.rows().len()], vec![0.0; ring.rows().len()]);
    for (&k, f) in near.iter().zip(&forces) {
        (ax[k], ay[k]) = (f.acc[0], f.acc[1]);
    }
    Ok((ax, ay))
}
