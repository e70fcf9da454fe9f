//! The ring diagnostics (App. A3) on a real particle disc sampled by the
//! simulator's disc scene (Sect. 2.2) with the particles' own Eq. 3 `h` and
//! `rho`, the moments against Gaussian and log-normal samples (Eq. 27),
//! and D_T (Eqs. 20-21) against an Ornstein-Uhlenbeck random walk in z
//! whose diffusion coefficient is known.

use std::f64::consts::{PI, TAU};
use std::sync::OnceLock;

use discdiag_analysis::fluct::diffusion::{self, Tracker};
use discdiag_analysis::fluct::pdf::{self, Quantity, lognormal_moments, moments};
use discdiag_analysis::fluct::ring::{Ring, RingParams};
use discdiag_analysis::fluct::spectrum::{self, ring_spectrum};
use discdiag_analysis::meta::{LocallyIsothermal, Meta, RadiusGeometry};
use discdiag_analysis::{Columns, Snapshot};
use discdiag_sim::density::{DensityParams, solve_particles};
use discdiag_sim::neighbours::{KdTree, PeriodicBox};
use discdiag_sim::rng::Rng;
use discdiag_sim::scene::disc::DiscParams;
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};
use statrs::distribution::{ChiSquared, ContinuousCDF};

const N: usize = 20_000;

fn scene() -> DiscParams {
    DiscParams {
        n: N,
        seed: 11,
        ..DiscParams::default()
    }
}

/// Positions, masses and Eq. 3 `h`, `rho` of the disc: the particles within
/// 0.6 of R = 2 solved by the simulator, the others at the scene's analytic
/// guess (they are beyond any ring point's reach).
struct Disc {
    pos: Vec<[f64; 3]>,
    m: Vec<f64>,
    h: Vec<f64>,
    rho: Vec<f64>,
}

fn disc() -> &'static Disc {
    static DISC: OnceLock<Disc> = OnceLock::new();
    DISC.get_or_init(|| {
        let state = scene().build().unwrap();
        let p = state.particles;
        let tree = KdTree::build(&p.pos, &p.h, PeriodicBox::open()).unwrap();
        let targets: Vec<usize> = (0..p.len())
            .filter(|&i| (p.pos[i][0].hypot(p.pos[i][1]) - 2.0).abs() < 0.6)
            .collect();
        let params = DensityParams::default();
        let sol = solve_particles(&tree, &p.pos, &p.mass, &p.h, &targets, &params).unwrap();
        let mut h = p.h.clone();
        let mut rho: Vec<f64> = (0..p.len())
            .map(|i| p.mass[i] * (params.eta / h[i]).powi(3))
            .collect();
        for (&i, s) in targets.iter().zip(&sol) {
            h[i] = s.h;
            rho[i] = s.rho;
        }
        Disc {
            pos: p.pos,
            m: p.mass,
            h,
            rho,
        }
    })
}

fn eos() -> LocallyIsothermal {
    LocallyIsothermal::unfloored(scene().cs0(), scene().q, RadiusGeometry::Cylindrical).unwrap()
}

/// The disc with the velocity field `v(x)` (and acceleration `a(x)`) at
/// time `t`.
fn snapshot(
    t: f64,
    v: impl Fn(usize, [f64; 3]) -> [f64; 3],
    a: Option<&dyn Fn(usize, [f64; 3]) -> [f64; 3]>,
) -> Snapshot {
    snapshot_with_h(t, v, a, disc().h.clone())
}

/// [`snapshot`] with the smoothing lengths `h` in place of the disc's.
fn snapshot_with_h(
    t: f64,
    v: impl Fn(usize, [f64; 3]) -> [f64; 3],
    a: Option<&dyn Fn(usize, [f64; 3]) -> [f64; 3]>,
    h: Vec<f64>,
) -> Snapshot {
    let d = disc();
    let col = |f: &dyn Fn(usize, [f64; 3]) -> [f64; 3], k: usize| -> Vec<f64> {
        d.pos.iter().enumerate().map(|(i, &x)| f(i, x)[k]).collect()
    };
    let c = Columns {
        id: Some((0..d.pos.len() as u64).collect()),
        x: d.pos.iter().map(|x| x[0]).collect(),
        y: d.pos.iter().map(|x| x[1]).collect(),
        z: d.pos.iter().map(|x| x[2]).collect(),
        v: Some([col(&v, 0), col(&v, 1), col(&v, 2)]),
        m: d.m.clone(),
        h,
        rho: Some(d.rho.clone()),
        a: a.map(|a| [col(a, 0), col(a, 1), col(a, 2)]),
        itype: None,
    };
    let meta = Meta {
        time: t,
        eos: Some(eos()),
        hfact: Some(1.14),
        ..Meta::default()
    };
    Snapshot::from_columns(c, meta).unwrap()
}

/// Keplerian rotation plus the velocity `du(i, x)` given in cylindrical
/// components `[u_R, u_theta, u_z]`.
fn kepler_with(du: impl Fn(usize, [f64; 3]) -> [f64; 3]) -> impl Fn(usize, [f64; 3]) -> [f64; 3] {
    move |i, x| {
        let r = x[0].hypot(x[1]);
        let (s, c) = x[1].atan2(x[0]).sin_cos();
        let [ur, ut, uz] = du(i, x);
        let vt = r.powf(-0.5) + ut;
        [ur * c - vt * s, ur * s + vt * c, uz]
    }
}

/// Keplerian rotation plus a radial velocity `vr(theta)`.
fn kepler_plus(vr: impl Fn(f64) -> f64) -> impl Fn(usize, [f64; 3]) -> [f64; 3] {
    kepler_with(move |_, x| [vr(x[1].atan2(x[0])), 0.0, 0.0])
}

fn ring(points: usize, z: f64) -> RingParams {
    RingParams {
        r: 2.0,
        z,
        points,
        ..RingParams::default()
    }
}

#[test]
fn a_cos_mode_on_the_particles_peaks_at_its_wavenumber_with_a_squared_over_two() {
    let (a, m0) = (0.02, 4.0);
    let snap = snapshot(0.0, kepler_plus(|th| a * (m0 * th).cos()), None);
    let s = spectrum::snapshot_spectrum(&snap, &ring(256, 0.0)).unwrap();
    let [pr, pt, _] = &s.components;
    let peak = (0..pr.p.len())
        .max_by(|&i, &j| pr.p[i].total_cmp(&pr.p[j]))
        .unwrap();
    assert!((pr.k[peak] - m0 / (2.0 * PI * 2.0)).abs() < 1e-12);
    // The kernel smooths a mode of k h ~ 0.2 by under 1 % in amplitude and
    // the particle noise adds a little power: 5 % on the power.
    let want = a * a / 2.0;
    assert!(
        (pr.p[peak] / want - 1.0).abs() < 0.05,
        "P = {} vs {want}",
        pr.p[peak]
    );
    // Nearly all the variance is in the mode; Parseval holds to the
    // (negligible) Nyquist term of an even ring.
    let sum: f64 = pr.p.iter().sum();
    assert!((sum - pr.variance).abs() < 1e-3 * pr.variance);
    // The mode sampled by irregular particles leaves a little power at
    // other wavenumbers (0.05 % of the variance here; the Keplerian shear,
    // were it not removed per particle, would leave 6 %).
    assert!(pr.p[peak] > 0.99 * sum);
    // The rotation does not leak into u_theta at the mode's wavenumber.
    assert!(pt.p[peak] < 1e-3 * want, "P_theta = {}", pt.p[peak]);
    // k_2 = 1/h of the ring.
    assert!(s.h > 0.05 && s.h < 0.15, "h = {}", s.h);
}

#[test]
fn white_noise_is_flat_and_sums_to_its_variance() {
    let mut rng = Rng::new(3);
    let n = 4096;
    let v: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let s = ring_spectrum(&v, 1.5).unwrap();
    let half = s.p.len() / 2;
    let low: f64 = s.p[..half].iter().sum::<f64>() / half as f64;
    let high: f64 = s.p[half..].iter().sum::<f64>() / (s.p.len() - half) as f64;
    // Each mean of ~1000 exponential values: 3 % standard error.
    assert!((low / high - 1.0).abs() < 0.12, "low {low} high {high}");
    // Flat at the level 2 var / N_g.
    assert!((low * n as f64 / (2.0 * s.variance) - 1.0).abs() < 0.1);
    // The missing Nyquist term is var/N chi^2_1: below 5 var/N.
    let sum: f64 = s.p.iter().sum();
    assert!((s.variance - sum) >= -1e-12 && s.variance - sum < 5.0 * s.variance / n as f64);
}

#[test]
fn sph_interpolation_reproduces_a_linear_field_within_one_percent() {
    let field = |x: [f64; 3]| 2.0 + 0.3 * x[0] - 0.2 * x[1] + 0.5 * x[2];
    let snap = snapshot(0.0, |_, x| [field(x), 0.0, 0.0], None);
    for z in [0.0, 0.05] {
        let r = Ring::build(&snap, &ring(128, z)).unwrap();
        let got = r.interpolate(snap.f64s("vx").unwrap()).unwrap();
        let rel: Vec<f64> = got
            .iter()
            .zip(&r.points)
            .map(|(g, x)| g / field(*x) - 1.0)
            .collect();
        // Within 1 % in the rms over the ring. On an unrelaxed (Poisson)
        // disc of 2e4 particles each point carries the noise of its ~40
        // neighbours, about |grad f| h / sqrt(40): under 2 % at every point.
        let rms = (rel.iter().map(|e| e * e).sum::<f64>() / rel.len() as f64).sqrt();
        assert!(rms < 0.01, "rms relative error {rms} at z = {z}");
        let max = rel.iter().map(|e| e.abs()).fold(0.0, f64::max);
        assert!(max < 0.02, "largest relative error {max} at z = {z}");
    }
}

#[test]
fn iterated_h_at_a_point_agrees_with_the_particles_h_nearby() {
    let snap = snapshot(0.0, kepler_plus(|_| 0.0), None);
    let r = Ring::build(&snap, &ring(64, 0.0)).unwrap();
    let d = disc();
    let mut ratios = Vec::new();
    for (x, &h) in r.points.iter().zip(&r.h) {
        let near: Vec<f64> = (0..d.pos.len())
            .filter(|&i| {
                let dx: f64 = (0..3).map(|k| (d.pos[i][k] - x[k]).powi(2)).sum();
                dx.sqrt() < h
            })
            .map(|i| d.h[i])
            .collect();
        assert!(near.len() >= 3, "{} particles within h", near.len());
        let mean = near.iter().sum::<f64>() / near.len() as f64;
        // Each point within 30 % of its neighbours' mean: only 4-9
        // particles lie within h, whose h scatter by about 10 % (Poisson
        // disc), so 30 % is 3 sigma (measured: 0.93-1.26 on this disc).
        assert!((h / mean - 1.0).abs() < 0.3, "h = {h}, particles {mean}");
        ratios.push(h / mean);
    }
    let mean_ratio = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!((mean_ratio - 1.0).abs() < 0.05, "mean ratio {mean_ratio}");
    // Eq. A8 holds at every point.
    for (&h, &rho) in r.h.iter().zip(&r.rho) {
        let m = d.m[0];
        assert!((h - 1.14 * (m / rho).cbrt()).abs() < 1e-3 * h);
    }
}

#[test]
fn rings_outside_the_disc_and_bad_parameters_are_clear_errors() {
    let snap = snapshot(0.0, kepler_plus(|_| 0.0), None);
    let err = |p: RingParams| Ring::build(&snap, &p).unwrap_err().to_string();
    assert!(
        err(RingParams {
            r: 20.0,
            ..ring(64, 0.0)
        })
        .contains("outside the disc")
    );
    assert!(err(ring(64, 1.5)).contains("beyond the disc surface"));
    assert!(err(ring(4, 0.0)).contains("the ring needs 8 to 65536 points, got 4"));
    assert!(err(ring(10_000_000, 0.0)).contains("the ring needs 8 to 65536 points, got 10000000"));
    assert!(
        err(RingParams {
            r: -1.0,
            ..ring(64, 0.0)
        })
        .contains("positive radius")
    );
    let no_v = snap.project(&["rho"]).unwrap();
    assert_eq!(
        spectrum::snapshot_spectrum(&no_v, &ring(64, 0.0))
            .unwrap_err()
            .to_string(),
        "the snapshot has no column `vx`"
    );
    let p = pdf::Params {
        ring: ring(64, 0.0),
        quantity: Quantity::ATheta,
        ..pdf::Params::default()
    };
    assert!(
        pdf::sample(&snap, &p)
            .unwrap_err()
            .to_string()
            .contains("no column `ax`")
    );
}

#[test]
fn time_average_of_spectra_and_slope_fit() {
    let snaps: Vec<_> = [0.02, 0.03]
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let kepler = kepler_plus(move |th| a * (3.0 * th).cos());
            let v = |i: usize, x: [f64; 3]| {
                let k = kepler(i, x);
                [k[0], k[1], a * (2.0 * x[1].atan2(x[0])).sin()]
            };
            let s = snapshot(i as f64, v, None);
            spectrum::snapshot_spectrum(&s, &ring(128, 0.0)).unwrap()
        })
        .collect();
    let params = spectrum::Params {
        ring: ring(128, 0.0),
        fit_k1: Some(0.5),
    };
    let s = spectrum::average(&snaps, &params).unwrap();
    let peak = &s.P[0][2];
    let (p0, p1) = (snaps[0].components[0].p[2], snaps[1].components[0].p[2]);
    assert!((peak.mean - 0.5 * (p0 + p1)).abs() < 1e-15);
    assert!((peak.std - (p1 - p0).abs() / 2f64.sqrt()).abs() < 1e-12);
    assert_eq!(s.times, [0.0, 1.0]);
    let slopes = s.slopes.as_ref().unwrap();
    assert_eq!(slopes.len(), 3);
    assert!(
        slopes
            .iter()
            .all(|f| f.as_ref().is_some_and(|f| f.slope.is_finite() && f.n >= 2))
    );
    assert!((s.k2.mean - 1.0 / s.h.mean).abs() < 0.05 * s.k2.mean);
}

/// `sigma_i / c_s(R_s)` of the three fluctuation components on a ring.
fn ring_mach(s: &spectrum::SnapshotSpectrum) -> [f64; 3] {
    let cs = eos().sound_speed_at_radius(2.0);
    [0, 1, 2].map(|c| s.components[c].variance.sqrt() / cs)
}

#[test]
fn keplerian_rotation_leaves_no_fluctuation_on_the_ring() {
    let snap = snapshot(0.0, kepler_plus(|_| 0.0), None);
    for z in [0.0, 0.05] {
        let r = Ring::build(&snap, &ring(512, z)).unwrap();
        // The mean flow is the rotation: v_K(2) = 2^(-1/2) to the
        // fourth-order remainder of the quadratic fit over the selection
        // (v_K^(4) L^4 / 24 ~ 1e-4 v_K for L ~ 5 h; measured 1.2e-4).
        let m = r.mean_flow(&snap).unwrap().at(2.0, z);
        assert!(
            (m[1] * 2f64.sqrt() - 1.0).abs() < 5e-4,
            "<v_theta> = {}",
            m[1]
        );
        assert!(m[0].abs() < 1e-8 && m[2].abs() < 1e-8, "{m:?}");
        // Without fluctuations the ring sees none: Ma_i below 0.01
        // (interpolating v_x, v_y and projecting afterwards reads
        // Ma_R = 0.093, Ma_theta = 0.05 here). Measured: Ma_theta = 9e-4,
        // that remainder through the particle disorder; Ma_R = Ma_z = 0.
        let s = spectrum::on_ring(&snap, &r).unwrap();
        let ma = ring_mach(&s);
        assert!(ma.iter().all(|m| *m < 0.01), "Ma = {ma:?} at z = {z}");
    }
    let p = pdf::Params {
        ring: ring(512, 0.0),
        ..pdf::Params::default()
    };
    let mach = pdf::sample(&snap, &p).unwrap().mach.unwrap();
    assert!(mach < 0.01, "PDF Mach number {mach}");
}

#[test]
fn imposed_modes_of_known_rms_are_given_back_on_the_ring() {
    // Each component carries four modes m = 1..4 with random phases and
    // amplitudes A_m = A / sqrt(m): rms sqrt(sum A_m^2 / 2) = 0.1 c_s.
    let cs = eos().sound_speed_at_radius(2.0);
    let mut rng = Rng::new(17);
    let weight: f64 = (1..=4).map(|m| 1.0 / m as f64).sum();
    let amp = 0.1 * cs * (2.0 / weight).sqrt();
    let phase: Vec<[f64; 4]> = (0..3)
        .map(|_| [0; 4].map(|_| TAU * rng.uniform()))
        .collect();
    let du = |_: usize, x: [f64; 3]| {
        let th = x[1].atan2(x[0]);
        [0, 1, 2].map(|c| {
            (1..=4)
                .map(|m| amp / (m as f64).sqrt() * (m as f64 * th + phase[c][m - 1]).cos())
                .sum::<f64>()
        })
    };
    let snap = snapshot(0.0, kepler_with(du), None);
    let r = Ring::build(&snap, &ring(512, 0.0)).unwrap();
    let s = spectrum::on_ring(&snap, &r).unwrap();
    // The kernel keeps over 98.8 % of the power of m <= 4 (k h < 0.035, its
    // transfer) and the particle disorder moves a little: the rms within
    // 3 % (measured 0.3 % low).
    let ma = ring_mach(&s);
    for (c, m) in ma.iter().enumerate() {
        assert!((m / 0.1 - 1.0).abs() < 0.03, "Ma_{c} = {m}, imposed 0.1");
    }
    let p = pdf::Params {
        ring: ring(512, 0.0),
        ..pdf::Params::default()
    };
    let mach = pdf::sample_on(&snap, &r, &p).unwrap().mach.unwrap();
    assert!(
        (mach / (0.1 * 3f64.sqrt()) - 1.0).abs() < 0.03,
        "PDF Ma = {mach}"
    );
}

/// The disc with Keplerian rotation and independent Gaussian velocities of
/// standard deviation `sigma` in every component of every particle.
fn white_noise(seed: u64, sigma: f64) -> Snapshot {
    let mut rng = Rng::new(seed);
    let noise: Vec<[f64; 3]> = (0..N)
        .map(|_| [0; 3].map(|_| sigma * rng.normal()))
        .collect();
    snapshot(seed as f64, kepler_with(|i, _| noise[i]), None)
}

#[test]
fn white_particle_noise_is_the_kernel_weighted_variance_with_a_flat_slope() {
    let sigma = 0.1 * eos().sound_speed_at_radius(2.0);
    let points = 512;
    let first = white_noise(1, sigma);
    let r = Ring::build(&first, &ring(points, 0.0)).unwrap();
    let spectra: Vec<_> = (1..=24)
        .map(|seed| spectrum::on_ring(&white_noise(seed, sigma), &r).unwrap())
        .collect();
    // The interpolated noise has the variance
    // sigma^2 sum_b w_b^2 / (sum_b w_b)^2, w_b = m_b / rho_b W(x - x_b, h),
    // at each point: the exact sums over the particles, here.
    let d = disc();
    let kernel = discdiag_sim::kernel::CubicSpline::three_d();
    let expected = r
        .points
        .iter()
        .zip(&r.h)
        .map(|(x, &h)| {
            let (mut s1, mut s2) = (0.0, 0.0);
            for (b, p) in d.pos.iter().enumerate() {
                let dist = (0..3).map(|k| (p[k] - x[k]).powi(2)).sum::<f64>().sqrt();
                let w = d.m[b] / d.rho[b] * kernel.w(dist, h);
                s1 += w;
                s2 += w * w;
            }
            sigma * sigma * s2 / (s1 * s1)
        })
        .sum::<f64>()
        / points as f64;
    let measured = spectra
        .iter()
        .flat_map(|s| s.components.iter().map(|c| c.variance))
        .sum::<f64>()
        / (3 * spectra.len()) as f64;
    // 72 ring variances, each of some 60 independent kernel widths (14 %
    // each): 2 % standard error; within 8 % (measured 3 % low).
    assert!(
        (measured / expected - 1.0).abs() < 0.08,
        "variance {measured:e}, expected {expected:e}"
    );
    // Its spectrum is flat times the kernel transfer: the slope in the
    // default window (where the transfer stays above 0.9) is that of the
    // transfer, -0.1, with the error of 24 periodograms of 8 wavenumbers
    // (0.24): |a_2| < 1 (measured -0.01, 0.08, -0.29).
    let params = spectrum::Params {
        ring: ring(points, 0.0),
        fit_k1: Some(spectrum::default_k1(&spectra).unwrap()),
    };
    let avg = spectrum::average(&spectra, &params).unwrap();
    for f in avg.slopes.as_ref().unwrap() {
        let f = f.as_ref().unwrap();
        assert!(f.slope.abs() < 1.0, "a_2 of {}: {}", f.component, f.slope);
    }
    // Between k_2 / 4 and k_2 the slope is the kernel's (measured -6.1):
    // the least-squares slope of ln P (the three components' mean).
    let (lx, ly): (Vec<f64>, Vec<f64>) = (0..avg.k.len())
        .filter(|&i| avg.k[i] >= avg.k2.mean / 4.0 && avg.k[i] <= avg.k2.mean)
        .map(|i| {
            (
                avg.k[i].ln(),
                avg.P.iter().map(|p| p[i].mean).sum::<f64>().ln(),
            )
        })
        .unzip();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let slope = sxy / lx.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    assert!(slope < -4.0, "slope over k_2/4 .. k_2: {slope}");
    assert_eq!(avg.fit_method, Some(spectrum::FIT_METHOD));
    let k_w = avg.fit_k_max.unwrap();
    assert!((k_w / avg.k2.mean - spectrum::window_top()).abs() < 1e-12);
}

#[test]
fn a_power_law_field_gives_its_slope_back() {
    // u_theta = sum_m A m^(a/2) cos(m theta + phi_m), m = 1 .. 128 (well
    // past the window): P(k_m) = A^2 m^a / 2 times the kernel transfer.
    let a = -5.0 / 3.0;
    let amp = 0.1 * eos().sound_speed_at_radius(2.0);
    let mut rng = Rng::new(23);
    let phase: Vec<f64> = (0..128).map(|_| TAU * rng.uniform()).collect();
    let du = |_: usize, x: [f64; 3]| {
        let th = x[1].atan2(x[0]);
        let ut = (1..=128)
            .map(|m| amp * (m as f64).powf(a / 2.0) * (m as f64 * th + phase[m - 1]).cos())
            .sum::<f64>();
        [0.0, ut, 0.0]
    };
    let snap = snapshot(0.0, kepler_with(du), None);
    let r = Ring::build(&snap, &ring(512, 0.0)).unwrap();
    let s = vec![spectrum::on_ring(&snap, &r).unwrap()];
    let params = spectrum::Params {
        ring: ring(512, 0.0),
        fit_k1: Some(spectrum::default_k1(&s).unwrap()),
    };
    let avg = spectrum::average(&s, &params).unwrap();
    let f = avg.slopes.as_ref().unwrap()[1].unwrap();
    // The transfer falls from 0.99 to 0.9 across the window (slope -0.1)
    // and the disorder adds a little power: within 0.2 of -5/3 (measured
    // -1.61 over 8 wavenumbers).
    assert!((f.slope - a).abs() < 0.2, "a_2 = {}, imposed {a}", f.slope);
}

#[test]
fn gaussian_samples_have_s_0_and_k_3() {
    let mut rng = Rng::new(7);
    let x: Vec<f64> = (0..20_000).map(|_| rng.normal()).collect();
    let m = moments(&x).unwrap();
    // Standard errors sqrt(6/n) = 0.017 and sqrt(24/n) = 0.035.
    assert!(m.s.abs() < 0.05, "S = {}", m.s);
    assert!((m.k - 3.0).abs() < 0.1, "K = {}", m.k);
}

#[test]
fn log_normal_samples_have_the_moments_of_eq_27() {
    let mut rng = Rng::new(9);
    let sigma2: f64 = 0.01;
    let x: Vec<f64> = (0..200_000)
        .map(|_| (sigma2.sqrt() * rng.normal()).exp())
        .collect();
    let m = moments(&x).unwrap();
    let want = lognormal_moments(sigma2);
    // Eq. 27: S = 0.302, K = 3.162; sampling errors about 0.006 and 0.015.
    assert!((m.s - want.s).abs() < 0.03, "S = {} vs {}", m.s, want.s);
    assert!((m.k - want.k).abs() < 0.08, "K = {} vs {}", m.k, want.k);
}

#[test]
fn density_and_acceleration_pdfs_on_the_ring() {
    let p = pdf::Params {
        ring: ring(256, 0.0),
        bins: 16,
        ..pdf::Params::default()
    };
    let mut rng = Rng::new(5);
    let noise: Vec<[f64; 3]> = (0..N)
        .map(|_| [rng.normal(), rng.normal(), rng.normal()])
        .collect();
    let kepler = kepler_plus(|_| 0.0);
    let snap = snapshot(
        0.0,
        |i, x| {
            let (k, n) = (kepler(i, x), noise[i].map(|v| 0.01 * v));
            [k[0] + n[0], k[1] + n[1], n[2]]
        },
        Some(&|_, x: [f64; 3]| [-x[1] * 1e-3 + 1e-4 * x[0], x[0] * 1e-3, 0.0]),
    );
    let s = pdf::sample(&snap, &p).unwrap();
    let r = pdf::pdf(&[s.clone(), s], &p).unwrap();
    let total: f64 = r.pdf.iter().map(|b| b.mean * r.dx).sum();
    assert!((total - 1.0).abs() < 1e-9);
    assert!(r.pdf.iter().all(|b| b.std == 0.0));
    let l = r
        .lognormal
        .as_ref()
        .expect("EOS known: log-normal comparison");
    assert!(l.mach.mean > 0.0 && l.sigma_p2 > 0.0);
    assert!((l.predicted.s - lognormal_moments(l.sigma_p2).s).abs() < 1e-15);
    // a_theta of a_x = -y a, a_y = x a is R a on the whole ring: the PDF
    // is a spike at 1, to the interpolation noise of a linear field.
    let q = pdf::Params {
        quantity: Quantity::ATheta,
        ..p
    };
    let a = pdf::sample(&snap, &q).unwrap();
    // Noise ~ |grad a| h / sqrt(40) / (R a) ~ 4 % (see the linear test).
    let rms = (a.x.iter().map(|v| (v - 1.0).powi(2)).sum::<f64>() / a.x.len() as f64).sqrt();
    assert!(rms < 0.06, "rms deviation from 1: {rms}");
    let at = Ring::build(&snap, &p.ring).unwrap().a_theta(&snap).unwrap();
    let mean = at.iter().sum::<f64>() / at.len() as f64;
    assert!((mean / 2e-3 - 1.0).abs() < 0.01, "<a_theta> = {mean}");
}

/// The star's gravity alone, radial at every particle, has no azimuthal
/// component on the ring: each particle's a_theta is projected before it is
/// interpolated. Interpolating a_x, a_y and projecting at the points read
/// an rms a_theta of 5e-3 g on this disc (the shear of the radial field
/// across a kernel).
#[test]
fn central_gravity_leaves_no_azimuthal_acceleration_on_the_ring() {
    let g = |_: usize, x: [f64; 3]| {
        let r3 = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).powf(1.5);
        [-x[0] / r3, -x[1] / r3, -x[2] / r3]
    };
    let snap = snapshot(0.0, kepler_plus(|_| 0.0), Some(&g));
    for z in [0.0, 0.05] {
        let at = Ring::build(&snap, &ring(256, z))
            .unwrap()
            .a_theta(&snap)
            .unwrap();
        let rms = (at.iter().map(|a| a * a).sum::<f64>() / at.len() as f64).sqrt();
        assert!(
            rms < 1e-12 * 0.25,
            "z = {z}: rms a_theta {rms} against g = 0.25"
        );
    }
}

/// The variance of v_z and its correlation time in [`ou_sequence`].
const OU_S2: f64 = 1e-4;
const OU_TAU: f64 = 2.0;

/// Particles in the annulus R in [1.9, 2.1] with Ornstein-Uhlenbeck
/// vertical velocities of variance s2 and correlation time tau, so that
/// S_zz = s2 exp(-t/tau) and D_T -> s2 tau; sampled every tau/5 to 8 tau.
fn ou_sequence(n: usize, drop_after: Option<usize>) -> Vec<Snapshot> {
    ou_series(n, drop_after, 21, 0.4, 40)
}

/// [`ou_sequence`] with the seed, the spacing `dt` of the snapshots and
/// their number `steps + 1`.
fn ou_series(
    n: usize,
    drop_after: Option<usize>,
    seed: u64,
    dt: f64,
    steps: usize,
) -> Vec<Snapshot> {
    let (s2, tau) = (OU_S2, OU_TAU);
    let mut rng = Rng::new(seed);
    let mut pos: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let (r, th) = (1.9 + 0.2 * rng.uniform(), TAU * rng.uniform());
            [r * th.cos(), r * th.sin(), 0.0]
        })
        .collect();
    let mut vz: Vec<f64> = (0..n).map(|_| s2.sqrt() * rng.normal()).collect();
    let decay = (-dt / tau).exp();
    let mut out = Vec::new();
    for k in 0..=steps {
        let keep = match drop_after {
            Some(s) if k > s => n - n / 10,
            _ => n,
        };
        let c = Columns {
            id: Some((0..keep as u64).collect()),
            x: pos[..keep].iter().map(|p| p[0]).collect(),
            y: pos[..keep].iter().map(|p| p[1]).collect(),
            z: pos[..keep].iter().map(|p| p[2]).collect(),
            v: Some([vec![0.0; keep], vec![0.0; keep], vz[..keep].to_vec()]),
            m: vec![1e-7; keep],
            h: vec![0.05; keep],
            ..Columns::default()
        };
        let meta = Meta {
            time: k as f64 * dt,
            eos: Some(eos()),
            ..Meta::default()
        };
        out.push(Snapshot::from_columns(c, meta).unwrap());
        for (p, v) in pos.iter_mut().zip(vz.iter_mut()) {
            p[2] += *v * dt;
            *v = *v * decay + (s2 * (1.0 - decay * decay)).sqrt() * rng.normal();
        }
    }
    out
}

#[test]
fn random_walk_in_z_gives_its_diffusion_coefficient_within_ten_percent() {
    let params = diffusion::Params::default();
    let d = diffusion::diffusion(ou_sequence(20_000, None).into_iter().map(Ok), &params).unwrap();
    // D = s2 tau (1 - exp(-t/tau)) -> 2e-4; over the last third (t > 5.3 tau)
    // the mean is within 0.5 % of it; the statistical error is about 3 %.
    let want = 1e-4 * 2.0;
    assert!(
        (d.d_t_asymptotic / want - 1.0).abs() < 0.1,
        "D_T = {}",
        d.d_t_asymptotic
    );
    assert_eq!(d.selected, 20_000);
    assert_eq!(d.dropped, 0);
    assert!((d.points[0].szz / 1e-4 - 1.0).abs() < 0.05);
    let cs = eos().sound_speed_at_radius(2.0);
    let cs_h = cs * cs / 2f64.powf(-1.5);
    assert!((d.d_t_asymptotic_over_csh - d.d_t_asymptotic / cs_h).abs() < 1e-15);
    // Omega(2) dt = 0.14: a fine cadence.
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    assert!((d.omega - 2f64.powf(-1.5)).abs() < 1e-15);
}

#[test]
fn the_error_of_d_t_covers_the_truth_over_many_realisations() {
    // The expected S_zz at the snapshot times is exactly s2 exp(-t/tau)
    // (the OU update is exact), so the expected D_T of the trapezoidal rule
    // over them, and its mean over the last third, are exact sums. Over 20
    // independent sequences of 1000 particles, the standardised errors
    // (D_T - truth) / err must follow a unit normal: sum z^2 within the
    // 0.5 % and 99.5 % points of chi-squared with 20 degrees of freedom,
    // and D_T within 3 err of the truth in each.
    let (dt, steps) = (0.4, 40);
    let t: Vec<f64> = (0..=steps).map(|k| k as f64 * dt).collect();
    let mut d = 0.0;
    let mut d_t = vec![0.0];
    for k in 1..t.len() {
        let s = |t: f64| OU_S2 * (-t / OU_TAU).exp();
        d += 0.5 * (s(t[k]) + s(t[k - 1])) * dt;
        d_t.push(d);
    }
    let tail = &d_t[(2 * d_t.len()) / 3..];
    let truth = tail.iter().sum::<f64>() / tail.len() as f64;
    let runs = 20;
    let z: Vec<f64> = (0..runs)
        .map(|k| {
            let seq = ou_series(1000, None, 100 + k, dt, steps);
            let d = diffusion::diffusion(seq.into_iter().map(Ok), &diffusion::Params::default())
                .unwrap();
            let z = (d.d_t_asymptotic - truth) / d.d_t_asymptotic_err;
            assert!(
                z.abs() < 3.0,
                "D_T = {} ± {}, truth {truth}",
                d.d_t_asymptotic,
                d.d_t_asymptotic_err
            );
            z
        })
        .collect();
    let chi2: f64 = z.iter().map(|z| z * z).sum();
    let dist = ChiSquared::new(runs as f64).unwrap();
    let (lo, hi) = (dist.inverse_cdf(0.005), dist.inverse_cdf(0.995));
    assert!(
        chi2 > lo && chi2 < hi,
        "sum z^2 = {chi2}, want in [{lo}, {hi}]: {z:?}"
    );
}

#[test]
fn a_cadence_that_aliases_the_vertical_oscillation_is_warned_about() {
    // Omega(R = 2) = 2^(-3/2) = 0.354: a spacing of 4 is Omega dt = 1.41
    // (4.4 snapshots per vertical period), 0.4 is 0.14 (44 per period).
    let p = diffusion::Params::default();
    let coarse =
        diffusion::diffusion(ou_series(200, None, 5, 4.0, 6).into_iter().map(Ok), &p).unwrap();
    // (S_zz also decays to exp(-2) within that spacing: the second warning.)
    assert_eq!(coarse.warnings.len(), 2, "{:?}", coarse.warnings);
    let w = &coarse.warnings[0];
    assert!(
        w.contains("1.41 / Omega(R)") && w.contains("4.4 snapshots"),
        "{w}"
    );
    // (x/2) / tan(x/2) at x = 1.41: the trapezoidal bias on an oscillation.
    assert!(w.contains("0.83 times"), "{w}");
    assert_eq!(coarse.dt_max, 4.0);
    let fine =
        diffusion::diffusion(ou_series(200, None, 5, 0.4, 6).into_iter().map(Ok), &p).unwrap();
    assert!(fine.warnings.is_empty(), "{:?}", fine.warnings);
    // Beyond the Nyquist limit Omega dt = pi the oscillation aliases.
    let nyquist =
        diffusion::diffusion(ou_series(200, None, 5, 10.0, 3).into_iter().map(Ok), &p).unwrap();
    assert!(
        nyquist.warnings[0].contains("aliases"),
        "{:?}",
        nyquist.warnings
    );
}

#[test]
fn a_correlation_decaying_within_a_spacing_is_warned_about_with_its_bias() {
    // tau = 2 sampled every 2.8 (Omega dt = 0.99: the oscillation is
    // resolved): S_zz(dt) / S_zz(0) = exp(-1.4) = 0.247, and the trapezoidal
    // D_T is (x/2) / tanh(x/2) = 1.164 times s2 tau. The warning says so,
    // and the D_T measured is that much too large (its error about 2 %).
    let p = diffusion::Params::default();
    let d =
        diffusion::diffusion(ou_series(20_000, None, 9, 2.8, 20).into_iter().map(Ok), &p).unwrap();
    assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
    let w = &d.warnings[0];
    assert!(w.contains("S_zz falls to 0.2") && w.contains("1.1"), "{w}");
    let bias = 0.7 / 0.7f64.tanh();
    assert!((diffusion::decay_bias((-1.4f64).exp()).unwrap() - bias).abs() < 1e-12);
    let ratio = d.d_t_asymptotic / (OU_S2 * OU_TAU);
    assert!(
        (ratio / bias - 1.0).abs() < 0.06,
        "D_T / (s2 tau) = {ratio}, bias {bias}"
    );
    // The trapezoidal sum of exp(-k x) itself: (x/2) (1 + e) / (1 - e).
    let x: f64 = 1.4;
    let sum: f64 = (0..2000)
        .map(|k| 0.5 * x * ((-(k as f64) * x).exp() + (-(k as f64 + 1.0) * x).exp()))
        .sum();
    assert!((sum - bias).abs() < 1e-12, "{sum} against {bias}");
    // A lag above a third is not warned about, nor one at or below zero.
    assert_eq!(diffusion::decay_bias(0.34), None);
    assert_eq!(diffusion::decay_bias(-0.1), None);
}

#[test]
fn accreted_particles_are_dropped_and_counted() {
    let seq = ou_sequence(2000, Some(20));
    let d = diffusion::diffusion(seq.into_iter().map(Ok), &diffusion::Params::default()).unwrap();
    assert_eq!(d.dropped, 200);
    assert_eq!(d.points[20].n, 2000);
    assert_eq!(d.points[21].n, 1800);
}

#[test]
fn sequences_without_unique_ids_or_increasing_times_are_clear_errors() {
    let seq = ou_sequence(50, None);
    let p = diffusion::Params::default();
    let no_id = seq[1].project(&["vz"]).unwrap();
    let mut t = Tracker::new(&seq[0], &p).unwrap();
    assert!(
        t.push(&no_id)
            .unwrap_err()
            .to_string()
            .contains("no particle ids")
    );
    assert!(
        t.push(&seq[0])
            .unwrap_err()
            .to_string()
            .contains("times must increase")
    );
    let mut c = Columns {
        id: Some(vec![7, 7]),
        x: vec![2.0, 2.0],
        y: vec![0.0, 0.01],
        z: vec![0.0; 2],
        v: Some([vec![0.0; 2], vec![0.0; 2], vec![1e-3, -1e-3]]),
        m: vec![1.0; 2],
        h: vec![0.1; 2],
        ..Columns::default()
    };
    let meta = Meta {
        eos: Some(eos()),
        ..Meta::default()
    };
    let dup = Snapshot::from_columns(c.clone(), meta.clone()).unwrap();
    assert!(
        Tracker::new(&dup, &p)
            .unwrap_err()
            .to_string()
            .contains("id 7 twice")
    );
    c.id = Some(vec![1, 2]);
    let one = Snapshot::from_columns(c.clone(), meta.clone()).unwrap();
    let err = Tracker::new(&one, &p).unwrap().finish().unwrap_err();
    assert!(err.to_string().contains("at least two snapshots"));
    let still = Snapshot::from_columns(
        Columns {
            v: Some([vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]]),
            ..c.clone()
        },
        meta.clone(),
    )
    .unwrap();
    assert!(
        Tracker::new(&still, &p)
            .unwrap_err()
            .to_string()
            .contains("so S_zz vanishes")
    );
    let far = diffusion::Params { r: 9.0, ..p };
    assert!(
        Tracker::new(&one, &far)
            .unwrap_err()
            .to_string()
            .contains("no particle in the annulus")
    );
}

#[test]
fn accelerations_near_the_ring_match_the_force_routine_on_the_whole_disc() {
    let snap = ring_accelerations_match_the_whole_disc(1.0);
    // Through the PDF: computed, and said so.
    let p = pdf::Params {
        ring: RingParams {
            points: 64,
            ..RingParams::default()
        },
        quantity: Quantity::ATheta,
        av: Some(ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap()),
        ..pdf::Params::default()
    };
    let s = pdf::sample(&snap, &p).unwrap();
    assert!(s.accelerations.unwrap().contains("force routine"));
}

#[test]
fn ring_accelerations_from_a_snapshot_whose_h_are_too_small_meet_every_partner() {
    // Half the Eq. 3 h (another code's eta, or h written before the last
    // density update): the solved h are twice the snapshot's, beyond the
    // selection's margin, and the pairs they reach must still be found.
    ring_accelerations_match_the_whole_disc(0.5);
}

/// Asserts that [`accel::near_ring`] on the disc with its Eq. 3 `h` scaled
/// by `h_scale` in the snapshot gives the accelerations of Eq. 3 solved for
/// every particle of the disc, then Eq. 1; returns the snapshot.
fn ring_accelerations_match_the_whole_disc(h_scale: f64) -> Snapshot {
    use discdiag_analysis::fluct::accel;
    use discdiag_sim::forces::{FluidParticle, hydro_forces};
    let mut rng = Rng::new(13);
    let d = disc();
    let noise: Vec<[f64; 3]> = (0..N)
        .map(|_| [rng.normal(), rng.normal(), rng.normal()].map(|v| 0.01 * v))
        .collect();
    let kepler = kepler_plus(|_| 0.0);
    let v = |i: usize, x: [f64; 3]| {
        let k = kepler(i, x);
        [k[0] + noise[i][0], k[1] + noise[i][1], noise[i][2]]
    };
    let snap = snapshot_with_h(0.0, v, None, d.h.iter().map(|h| h * h_scale).collect());
    let ring = Ring::build(&snap, &ring(64, 0.0)).unwrap();
    let av = ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap();
    let (ax, ay) = accel::near_ring(&snap, &ring, &av, &eos(), 1.14).unwrap();
    // The truth: Eq. 3 for every particle of the disc, then Eq. 1.
    let tree = KdTree::build(&d.pos, &d.h, PeriodicBox::open()).unwrap();
    let all: Vec<usize> = (0..N).collect();
    let sol = solve_particles(&tree, &d.pos, &d.m, &d.h, &all, &DensityParams::default()).unwrap();
    let h: Vec<f64> = sol.iter().map(|s| s.h).collect();
    let tree = KdTree::build(&d.pos, &h, PeriodicBox::open()).unwrap();
    let e = eos();
    let fluid: Vec<FluidParticle> = (0..N)
        .map(|i| {
            let x = d.pos[i];
            FluidParticle::new(
                x,
                v(i, x),
                d.m[i],
                sol[i].h,
                sol[i].rho,
                sol[i].omega,
                e.sound_speed_at_radius(x[0].hypot(x[1])),
            )
        })
        .collect();
    let truth = hydro_forces(&tree, &fluid, &av, ring.rows()).unwrap();
    let scale = truth
        .iter()
        .map(|f| f.acc[0].hypot(f.acc[1]))
        .fold(0.0, f64::max);
    // Accelerations are computed for the particles inside the kernel of
    // some ring point (the only ones the interpolation reads), zero for
    // the others.
    let dist =
        discdiag_analysis::fluct::ring::distances(&snap, &ring.origin, ring.r, ring.z).unwrap();
    let support = discdiag_sim::kernel::SUPPORT * ring.h.iter().copied().fold(0.0, f64::max);
    for (k, f) in truth.iter().enumerate() {
        if dist[ring.rows()[k]] >= support {
            assert_eq!((ax[k], ay[k]), (0.0, 0.0), "{k}");
            continue;
        }
        // Both solve Eq. 3 to the relative tolerance 1e-4 from different
        // starting h.
        assert!(
            (ax[k] - f.acc[0]).abs() < 1e-3 * scale,
            "{k}: {} vs {}",
            ax[k],
            f.acc[0]
        );
        assert!(
            (ay[k] - f.acc[1]).abs() < 1e-3 * scale,
            "{k}: {} vs {}",
            ay[k],
            f.acc[1]
        );
    }
    snap
}
