//! alpha_RS (Eq. 18), Ma_f (Eq. 22) and the anisotropy vector (Eq. 23) of
//! discs whose velocity fluctuations are drawn with known dispersions and
//! correlation, against the values those imply.

use discdiag_analysis::fluct::turbulence::{self, MeanField, Params};
use discdiag_analysis::meta::{Eos, EosRadius, Meta};
use discdiag_analysis::{Columns, Snapshot};
use discdiag_sim::rng::Rng;

const EOS: Eos = Eos {
    cs0: 0.05,
    q: 0.75,
    radius: EosRadius::Cylindrical,
};

/// A disc on R in [1, 3] with Gaussian z of scale H(R) (Eq. 13), Keplerian
/// mean rotation (sheared across every grid cell) and fluctuations
/// u_i = f_i c_s(R) with corr(u_R, u_theta) = rho.
fn disc(n: usize, f: [f64; 3], rho: f64, seed: u64) -> Snapshot {
    let mut g = Rng::new(seed);
    let mut c = Columns::default();
    let (mut vx, mut vy, mut vz) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let r = 1.0 + 2.0 * g.uniform();
        let phi = std::f64::consts::TAU * g.uniform();
        let cs = EOS.cs(r);
        let h = cs / r.powf(-1.5);
        let (a, b) = (g.normal(), g.normal());
        let u_r = f[0] * cs * a;
        let u_t = f[1] * cs * (rho * a + (1.0 - rho * rho).sqrt() * b);
        let u_z = f[2] * cs * g.normal();
        let v_t = r.powf(-0.5) + u_t;
        c.x.push(r * phi.cos());
        c.y.push(r * phi.sin());
        c.z.push(h * g.normal());
        vx.push(u_r * phi.cos() - v_t * phi.sin());
        vy.push(u_r * phi.sin() + v_t * phi.cos());
        vz.push(u_z);
        c.m.push(1e-7);
        c.h.push(0.01);
    }
    c.v = Some([vx, vy, vz]);
    let meta = Meta {
        eos: Some(EOS),
        m_star: Some(1.0),
        ..Meta::default()
    };
    Snapshot::from_columns(c, meta).unwrap()
}

/// The mean fields of a series on the first one's radial axis.
fn fields(snaps: &[Snapshot], p: &Params) -> Vec<MeanField> {
    let f0 = turbulence::mean_field(&snaps[0], p, None).unwrap();
    let r = f0.radial_axis();
    std::iter::once(f0)
        .chain(
            snaps[1..]
                .iter()
                .map(|s| turbulence::mean_field(s, p, Some(r)).unwrap()),
        )
        .collect()
}

fn params() -> Params {
    Params {
        nz: 6,
        ..Params::default()
    }
}

#[test]
fn alpha_rs_recovers_an_imposed_reynolds_stress() {
    let (f, rho) = ([0.3, 0.2, 0.1], 0.5);
    let s = disc(200_000, f, rho, 7);
    let a = turbulence::alpha_rs(&fields(std::slice::from_ref(&s), &params())).unwrap();
    // Eq. 18: (2/3) rho f_R f_theta, independent of R and z.
    let want = 2.0 / 3.0 * rho * f[0] * f[1];
    let got = a.alpha_rs.mean.mean;
    assert!(
        (got / want - 1.0).abs() < 0.05,
        "alpha_RS = {got}, want {want}"
    );
    for q in &a.alpha_rs.radial {
        assert!(
            (q.value / want - 1.0).abs() < 0.25,
            "alpha_RS(R = {}) = {}",
            q.x,
            q.value
        );
    }
    assert_eq!(a.alpha_rs.vertical.len(), 6);
    // Re_T = Ma / alpha_RS (Eq. 19) with Ma = |v| / c_s.
    let re = &a.re_t[a.re_t.len() / 2];
    assert!(re.value > 0.0 && re.value.is_finite());
    // Over R in [1, 2.5] (mass uniform in R): <Ma> is the mean of
    // v_K / c_s = R^(-1/2) / c_s(R) (the fluctuations add (f^2/2)(c_s/v_K)^2,
    // 1e-4 of it), so Re_T = <Ma> / alpha_RS.
    let (lo, hi) = turbulence::MEAN_RANGE;
    let k = 10_000;
    let ma: f64 = (0..k)
        .map(|i| {
            let r = lo + (hi - lo) * (i as f64 + 0.5) / k as f64;
            r.powf(-0.5) / EOS.cs(r)
        })
        .sum::<f64>()
        / k as f64;
    let got = a.re_t_mean.unwrap().mean;
    assert!(
        (got / (ma / want) - 1.0).abs() < 0.06,
        "Re_T = {got}, want {}",
        ma / want
    );
}

#[test]
fn mach_and_anisotropy_follow_the_dispersions() {
    let f = [0.3, 0.2, 0.1];
    let snaps = [disc(150_000, f, 0.0, 11), disc(150_000, f, 0.0, 12)];
    let m = turbulence::mach_fluct(&fields(&snaps, &params())).unwrap();
    let want = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    assert!(
        (m.ma_f_mean.mean / want - 1.0).abs() < 0.03,
        "Ma_f = {:?}",
        m.ma_f_mean
    );
    assert!(
        m.ma_f_mean.std < 0.02 * want,
        "two draws of one field agree"
    );
    let comp = |x: &turbulence::FieldMaps| x.mean.mean;
    assert!((comp(&m.ma_r) / f[0] - 1.0).abs() < 0.03);
    assert!((comp(&m.ma_z) / f[2] - 1.0).abs() < 0.03);

    let p = Params {
        r: discdiag_analysis::grid::RSpec {
            rmin: Some(1.0),
            rmax: Some(2.5),
            ..params().r
        },
        ..params()
    };
    let d = turbulence::anisotropy(&fields(&snaps, &p)).unwrap();
    // Eq. 23 with sigma^2 in the ratio 0.09 : 0.04 : 0.01.
    let [dr, dt, dz] = turbulence::anisotropy_of([0.09, 0.04, 0.01]);
    assert!((d.delta_R.mean - dr).abs() < 0.03, "{d:?}");
    assert!((d.delta_theta.mean - dt).abs() < 0.08, "{d:?}");
    assert!((d.delta_z.mean - dz).abs() < 0.5, "{d:?}");
}

#[test]
fn missing_eos_or_velocities_are_clear_errors() {
    let mut s = disc(2_000, [0.1; 3], 0.0, 3);
    s.meta.eos = None;
    let e = turbulence::mean_field(&s, &params(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("equation of state"), "{e}");
    let s = disc(2_000, [0.1; 3], 0.0, 3).project(&[]).unwrap();
    let e = turbulence::mean_field(&s, &params(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("vx"), "{e}");
}
