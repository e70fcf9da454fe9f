//! A synthetic disc for benchmarks: Sigma ∝ 1/R on [0.5, 4] (uniform in
//! R), Gaussian vertical profiles with H = 0.05 R^1.125, Keplerian rotation
//! about a unit mass with small Gaussian velocity noise, and
//! h = 1.14 (m/rho)^(1/3) of the analytic density. It carries the EOS
//! (c_s0 = 0.05, q = 0.75) and an MG83 viscosity (alpha = 1, beta = 2) in
//! its header, so every diagnostic runs on it; it is not a solution of the
//! SPH equations (the simulator makes those). Also a smooth random field,
//! the noise that neighbouring particles share, for the tests of error
//! estimates.

use crate::meta::{Meta, RadiusGeometry, Viscosity, header_eos};
use crate::{Columns, Result, Snapshot};
use discdiag_sim::rng::Rng;

/// A synthetic disc of `n` particles drawn with `seed`, at time `t`.
pub fn disc(n: usize, seed: u64, t: f64) -> Result<Snapshot> {
    let (mass, r_in, r_out) = (0.01, 0.5, 4.0);
    let m = mass / n as f64;
    let mut rng = Rng::new(seed);
    let mut c = Columns {
        m: vec![m; n],
        ..Columns::default()
    };
    let (mut vx, mut vy, mut vz) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let r = r_in + (r_out - r_in) * rng.uniform();
        let th = std::f64::consts::TAU * rng.uniform();
        let hz = 0.05 * r.powf(1.125);
        let z = hz * rng.normal();
        let sigma = mass / (std::f64::consts::TAU * r * (r_out - r_in));
        let rho = sigma / (std::f64::consts::TAU.sqrt() * hz) * (-0.5 * (z / hz).powi(2)).exp();
        let vt = r.powf(-0.5) + 0.01 * rng.normal();
        c.x.push(r * th.cos());
        c.y.push(r * th.sin());
        c.z.push(z);
        c.h.push(1.14 * (m / rho).cbrt());
        vx.push(-vt * th.sin() + 0.01 * rng.normal());
        vy.push(vt * th.cos() + 0.01 * rng.normal());
        vz.push(0.01 * rng.normal());
    }
    c.id = Some((0..n as u64).collect());
    c.v = Some([vx, vy, vz]);
    let meta = Meta {
        time: t,
        m_star: Some(1.0),
        eos: Some(header_eos(0.05, 0.75, RadiusGeometry::Cylindrical)?),
        av: Some(Viscosity {
            kind: "mg83".into(),
            alpha: 1.0,
            beta: Some(2.0),
        }),
        hfact: Some(1.14),
        ..Meta::default()
    };
    Snapshot::from_columns(c, meta)
}

/// A smooth Gaussian random field: standard normals on a cubic lattice of
/// spacing `ell` over a box (at a random offset), interpolated trilinearly.
/// Points closer than about `ell` share its noise, as the SPH kernel makes
/// neighbouring particles share theirs: added to a velocity field it gives
/// noise correlated over a kernel length, which an error estimate that
/// treats particles as independent understates. Its variance is 1 at the
/// nodes and (2/3)^3 on average over a cell.
#[derive(Clone, Debug)]
pub struct NoiseField {
    ell: f64,
    lo: [f64; 3],
    n: [usize; 3],
    nodes: Vec<f64>,
}

impl NoiseField {
    /// The field of `seed` over the box from `lo` to `hi`, with lattice
    /// spacing `ell`.
    pub fn new(seed: u64, ell: f64, lo: [f64; 3], hi: [f64; 3]) -> NoiseField {
        let mut rng = Rng::new(seed);
        let lo: [f64; 3] = std::array::from_fn(|d| lo[d] - ell * rng.uniform());
        let n: [usize; 3] = std::array::from_fn(|d| ((hi[d] - lo[d]) / ell).ceil() as usize + 2);
        let nodes = (0..n[0] * n[1] * n[2]).map(|_| rng.normal()).collect();
        NoiseField { ell, lo, n, nodes }
    }

    /// The field at `x` (a point outside the box takes the value at the
    /// nearest point of it).
    pub fn at(&self, x: [f64; 3]) -> f64 {
        let mut base = [0usize; 3];
        let mut w = [0.0; 3];
        for d in 0..3 {
            let u = ((x[d] - self.lo[d]) / self.ell).clamp(0.0, (self.n[d] - 2) as f64);
            base[d] = (u.floor() as usize).min(self.n[d] - 2);
            w[d] = u - base[d] as f64;
        }
        (0..8)
            .map(|corner: usize| {
                let (mut weight, mut k) = (1.0, 0);
                for d in 0..3 {
                    let up = (corner >> d) & 1;
                    weight *= if up == 1 { w[d] } else { 1.0 - w[d] };
                    k = k * self.n[d] + base[d] + up;
                }
                weight * self.nodes[k]
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_field_is_smooth_unit_scale_and_seeded() {
        let f = NoiseField::new(7, 0.1, [-1.0; 3], [1.0; 3]);
        // Over many points: mean 0 and variance (2/3)^3 (the average over a
        // cell of the trilinear weights' squares), within 10 % at 20 000
        // points of about 8 000 nodes.
        let mut rng = Rng::new(1);
        let v: Vec<f64> = (0..20_000)
            .map(|_| f.at(std::array::from_fn(|_| 1.8 * rng.uniform() - 0.9)))
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        assert!(mean.abs() < 0.04, "{mean}");
        assert!((var / (8.0 / 27.0) - 1.0).abs() < 0.1, "{var}");
        // Continuous: a step of ell/100 changes it by a few percent at most;
        // points 3 ell apart share no node.
        let x = [0.123, -0.456, 0.789];
        assert!((f.at(x) - f.at([0.124, -0.456, 0.789])).abs() < 0.1);
        assert_eq!(f.at(x), NoiseField::new(7, 0.1, [-1.0; 3], [1.0; 3]).at(x));
        assert_ne!(f.at(x), NoiseField::new(8, 0.1, [-1.0; 3], [1.0; 3]).at(x));
    }
}
