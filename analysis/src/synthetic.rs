//! A synthetic disc for benchmarks: Sigma ∝ 1/R on [0.5, 4] (uniform in
//! R), Gaussian vertical profiles with H = 0.05 R^1.125, Keplerian rotation
//! about a unit mass with small Gaussian velocity noise, and
//! h = 1.14 (m/rho)^(1/3) of the analytic density. It carries the EOS
//! (c_s0 = 0.05, q = 0.75) and an MG83 viscosity (alpha = 1, beta = 2) in
//! its header, so every diagnostic runs on it; it is not a solution of the
//! SPH equations (the simulator makes those).

use crate::meta::{Eos, EosRadius, Meta, Viscosity};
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
        eos: Some(Eos {
            cs0: 0.05,
            q: 0.75,
            radius: EosRadius::Cylindrical,
        }),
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
