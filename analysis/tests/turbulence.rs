//! alpha_RS (Eq. 18), Re_T (Eq. 19), Ma_f (Eq. 22) and the anisotropy vector
//! (Eq. 23) of discs whose velocity fluctuations are drawn with known
//! dispersions and correlation, against the values those imply; and the
//! two mean fields on a Keplerian disc without fluctuations, against the
//! shear across a cell.

use std::f64::consts::PI;

use discdiag_analysis::fluct::turbulence::{
    self, MachKind, MeanField, MeanFieldKind, Params, ZERO_SIGMAS,
};
use discdiag_analysis::grid::RSpec;
use discdiag_analysis::meta::{LocallyIsothermal, Meta, RadiusGeometry};
use discdiag_analysis::{Columns, Snapshot};
use discdiag_sim::rng::Rng;

fn eos() -> LocallyIsothermal {
    LocallyIsothermal::unfloored(0.05, 0.75, RadiusGeometry::Cylindrical).unwrap()
}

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
        let cs = eos().sound_speed_at_radius(r);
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
        eos: Some(eos()),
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
            r.powf(-0.5) / eos().sound_speed_at_radius(r)
        })
        .sum::<f64>()
        / k as f64;
    let got = a.re_t_mean.value.unwrap();
    assert!(
        (got / (ma / want) - 1.0).abs() < 0.06,
        "Re_T = {got}, want {}",
        ma / want
    );
    // alpha_RS over the same range, with a standard error that makes it
    // far from zero.
    let r = a.alpha_rs_range.unwrap();
    assert!((r.mean / want - 1.0).abs() < 0.05, "{r:?}");
    assert!(r.mean > 10.0 * ZERO_SIGMAS * r.err, "{r:?}");
    assert!(a.re_t.iter().all(|p| p.value > 0.0));
}

#[test]
fn re_t_is_undetermined_without_a_reynolds_stress() {
    // u_R and u_theta independent: alpha_RS = 0 in truth, and its estimate
    // over 60 000 particles lies within its 2 standard errors of zero
    // (for this draw; 95 % of draws).
    let s = disc(60_000, [0.3, 0.2, 0.1], 0.0, 5);
    let a = turbulence::alpha_rs(&fields(std::slice::from_ref(&s), &params())).unwrap();
    let r = a.alpha_rs_range.unwrap();
    assert!(r.mean.abs() < ZERO_SIGMAS * r.err, "{r:?}");
    // The error is the sampling error of <u_R u_theta> = 0: over the
    // N particles in R in [1, 2.5], sqrt(<u_R^2 u_theta^2> / N) with
    // u_i = f_i c_s, so (2/3) f_R f_theta / sqrt(N) in alpha (c_s^2 drops
    // out). 3/4 of the particles lie in the range.
    let want = 2.0 / 3.0 * 0.3 * 0.2 / (0.75f64 * 60_000.0).sqrt();
    assert!((r.err / want - 1.0).abs() < 0.1, "{} against {want}", r.err);
    assert_eq!(a.re_t_mean.value, None);
    let note = a.re_t_mean.note.unwrap();
    assert!(note.contains("consistent with zero"), "{note}");
}

#[test]
fn mach_and_anisotropy_follow_the_dispersions() {
    let f = [0.3, 0.2, 0.1];
    let snaps = [disc(150_000, f, 0.0, 11), disc(150_000, f, 0.0, 12)];
    let grids = fields(&snaps, &params());
    let m = turbulence::mach_fluct(&grids, MachKind::Rms).unwrap();
    let want = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    assert!(
        (m.ma_f_mean.mean / want - 1.0).abs() < 0.03,
        "Ma_f_rms = {:?}",
        m.ma_f_mean
    );
    assert!(
        m.ma_f_mean.std < 0.02 * want,
        "two draws of one field agree"
    );
    assert_eq!(m.ma_f.quantity, "Ma_f_rms");
    let comp = |x: &turbulence::FieldMaps| x.mean.mean;
    assert!((comp(&m.ma_r) / f[0] - 1.0).abs() < 0.03);
    assert!((comp(&m.ma_z) / f[2] - 1.0).abs() < 0.03);
    // The paper's components: <|u_i|> = sqrt(2/pi) sigma_i for a Gaussian.
    let m = turbulence::mach_fluct(&grids, MachKind::Modulus).unwrap();
    for (x, fi) in [(&m.ma_r, f[0]), (&m.ma_theta, f[1]), (&m.ma_z, f[2])] {
        let want = (2.0 / PI).sqrt() * fi;
        assert!((comp(x) / want - 1.0).abs() < 0.03, "{}", x.quantity);
    }

    let p = Params {
        r: RSpec {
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

/// Ma_f over R in [1, 2.5] of one snapshot's mean field (Eq. 22, as the
/// modulus or the rms).
fn ma_f(field: &MeanField, kind: MachKind) -> f64 {
    turbulence::mach_fluct(std::slice::from_ref(field), kind)
        .unwrap()
        .ma_f_mean
        .mean
}

#[test]
fn ma_f_is_the_mean_modulus_of_the_fluctuations() {
    // Gaussian u_i of dispersion sigma = 0.2 c_s: for three isotropic
    // components |u| has the Maxwell mean sqrt(8/pi) sigma and the rms
    // sqrt(3) sigma (8.5 % more); for a radial one alone, sqrt(2/pi) sigma
    // and sigma (25 % more). Over the 60 000 particles in R in [1, 2.5]
    // the statistical error of the mean modulus is 0.42 / sqrt(60 000) =
    // 0.17 %, and fitting a line in each of the 138 cells takes about
    // 138 / 60 000 = 0.23 % off: 1.5 % is 7 sigma beyond that bias.
    let sigma = 0.2;
    let p = params();
    let field = |f: [f64; 3], seed: u64| {
        turbulence::mean_field(&disc(80_000, f, 0.0, seed), &p, None).unwrap()
    };
    let iso = field([sigma; 3], 31);
    let radial = field([sigma, 0.0, 0.0], 32);
    for (g, modulus, rms) in [
        (&iso, (8.0 / PI).sqrt(), 3f64.sqrt()),
        (&radial, (2.0 / PI).sqrt(), 1.0),
    ] {
        let got = ma_f(g, MachKind::Modulus);
        assert!(
            (got / (modulus * sigma) - 1.0).abs() < 0.015,
            "Ma_f = {got}"
        );
        let got = ma_f(g, MachKind::Rms);
        assert!(
            (got / (rms * sigma) - 1.0).abs() < 0.015,
            "Ma_f_rms = {got}"
        );
    }
    // A spherical EOS takes c_s at sqrt(R^2 + z^2), not at the cell's z/H:
    // on this thin disc (H/R = 0.05) it changes Ma_f by about
    // (q/4) <z^2/R^2> = 5e-4.
    let sph = Params {
        eos: Some(LocallyIsothermal::unfloored(0.05, 0.75, RadiusGeometry::Spherical).unwrap()),
        ..params()
    };
    let s = disc(80_000, [sigma; 3], 0.0, 31);
    let (a, b) = (
        ma_f(&iso, MachKind::Modulus),
        ma_f(
            &turbulence::mean_field(&s, &sph, None).unwrap(),
            MachKind::Modulus,
        ),
    );
    assert!((b / a - 1.0).abs() < 3e-3, "cylindrical {a}, spherical {b}");
}

#[test]
fn the_cell_mean_counts_the_keplerian_shear_and_the_linear_mean_does_not() {
    // No fluctuations: v = v_K(R) = R^(-1/2). Mass is uniform in R, so
    // within a radial bin [a, b] R is uniform and the plain cell mean leaves
    // u_theta = R^(-1/2) - m, m = 2 (sqrt b - sqrt a) / (b - a), whose mean
    // modulus is (F(b) - 2 F(r_m) + F(a)) / (b - a) with r_m = m^-2 and
    // F(r) = m r - 2 sqrt r the primitive of m - R^(-1/2), and whose
    // variance is ln(b/a) / (b - a) - m^2. c_s^2 = c_s0^2 R^(-q) averages to
    // c_s0^2 (b^(1-q) - a^(1-q)) / ((1 - q)(b - a)).
    let s = disc(60_000, [0.0; 3], 0.0, 41);
    let (nr, lo, hi) = (30, 1.0, 3.0);
    let field = |kind| {
        let p = Params {
            r: RSpec {
                rmin: Some(lo),
                rmax: Some(hi),
                bins: nr,
                log: false,
                exact: false,
            },
            mean_field: kind,
            ..params()
        };
        turbulence::mean_field(&s, &p, None).unwrap()
    };
    let q = eos().q();
    let w = (hi - lo) / nr as f64;
    let (mut modulus, mut rms, mut k) = (0.0, 0.0, 0);
    for i in 0..nr {
        let (a, b) = (lo + i as f64 * w, lo + (i + 1) as f64 * w);
        if 0.5 * (a + b) > turbulence::MEAN_RANGE.1 {
            break;
        }
        let m = 2.0 * (b.sqrt() - a.sqrt()) / (b - a);
        let prim = |r: f64| m * r - 2.0 * r.sqrt();
        let abs_u = (prim(b) - 2.0 * prim(m.powi(-2)) + prim(a)) / (b - a);
        let var_u = (b / a).ln() / (b - a) - m * m;
        let cs2 =
            eos().cs0() * eos().cs0() * (b.powf(1.0 - q) - a.powf(1.0 - q)) / ((1.0 - q) * (b - a));
        modulus += abs_u / cs2.sqrt();
        rms += (var_u / cs2).sqrt();
        k += 1;
    }
    let (modulus, rms) = (modulus / k as f64, rms / k as f64);
    // (v_K / c_s)(dR / R) / 8: 0.17 at R = 1, 0.06 at R = 2.5.
    assert!(modulus > 0.08, "{modulus}");
    // ~2000 particles per bin: the sample mean modulus is within
    // 0.58 / sqrt(46 000) = 0.3 % of the truth; 2 % is 7 sigma.
    let cell = field(MeanFieldKind::Cell);
    assert_eq!(cell.kind(), MeanFieldKind::Cell);
    let got = ma_f(&cell, MachKind::Modulus);
    assert!(
        (got / modulus - 1.0).abs() < 0.02,
        "cell: {got}, want {modulus}"
    );
    let got = ma_f(&cell, MachKind::Rms);
    assert!((got / rms - 1.0).abs() < 0.02, "cell: {got}, want {rms}");
    // The linear mean leaves only the curvature of R^(-1/2) inside a bin, a
    // residual (3/8) R^(-5/2) (x^2 - w^2/12) for x = R - R_c, whose mean
    // modulus 0.0642 (3/8) w^2 R^(-5/2) is at most 2.1e-3 in Mach number
    // (at R = 1; it falls as R^(-2.1)).
    let got = ma_f(&field(MeanFieldKind::Linear), MachKind::Modulus);
    let bound = 0.0642 * 0.375 * w * w / eos().cs0();
    assert!(
        got < bound && got > 0.2 * bound,
        "linear: {got}, bound {bound}"
    );
}
