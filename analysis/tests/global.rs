//! Global diagnostics against independent truths: snapshots sampled in the
//! test from a known disc (power-law Sigma, Gaussian columns, the TL02 v_R
//! field plus Gaussian noise, uniform inflow), each check with its stated
//! tolerance.

use discdiag_analysis::global::{
    alpha, alpha_cont, mach, mdot, profile, reynolds, sigma, vertical, vrmap,
};
use discdiag_analysis::grid::{Centre, RSpec};
use discdiag_analysis::meta::{LocallyIsothermal, Meta, RadiusGeometry, Sink, Viscosity};
use discdiag_analysis::{Columns, Error, Param, Snapshot};

/// SplitMix64 with Box-Muller normals: deterministic, dependency-free.
struct Rng(u64);

impl Rng {
    fn u(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (a, b) = (self.u().max(1e-300), self.u());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

const P: f64 = 1.5;
const Q: f64 = 0.75;
const CS0: f64 = 0.05;
const RIN: f64 = 0.2;
const ROUT: f64 = 4.0;
const MDISC: f64 = 0.01;

fn eos() -> LocallyIsothermal {
    LocallyIsothermal::unfloored(CS0, Q, RadiusGeometry::Cylindrical).unwrap()
}

/// Analytic H(R) of the sampled disc (Eq. 13 with G = M = 1).
fn h_of(r: f64) -> f64 {
    CS0 * r.powf((3.0 - Q) / 2.0)
}

/// Disc mass inside R for Sigma ∝ R^-P between RIN and ROUT.
fn mass_within(r: f64) -> f64 {
    let a = 2.0 - P;
    MDISC * (r.powf(a) - RIN.powf(a)) / (ROUT.powf(a) - RIN.powf(a))
}

/// A disc of `n` equal-mass particles with Sigma ∝ R^-P, Gaussian columns
/// of the analytic H(R), Keplerian rotation, v_R = `vr(R, z)` plus Gaussian
/// noise of `noise`, and v_z = noise.
fn disc(n: usize, seed: u64, vr: impl Fn(f64, f64) -> f64, noise: f64) -> Snapshot {
    disc_in(
        n,
        seed,
        (RIN, ROUT),
        |x, r| vr(r, x[2]) + noise * x[3],
        noise,
        0.0,
    )
}

/// [`disc`] on R in `span` at time `t`, with v_R = `vr([x, y, z, g], R)`
/// where g is a fresh standard normal per particle.
fn disc_in(
    n: usize,
    seed: u64,
    (rin, rout): (f64, f64),
    mut vr: impl FnMut([f64; 4], f64) -> f64,
    noise: f64,
    t: f64,
) -> Snapshot {
    let mut rng = Rng(seed);
    let a = 2.0 - P;
    let mut c = Columns {
        m: vec![MDISC / n as f64; n],
        h: vec![0.05; n],
        ..Columns::default()
    };
    let (mut vx, mut vy, mut vz) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let u = rng.u();
        let r = (rin.powf(a) + u * (rout.powf(a) - rin.powf(a))).powf(1.0 / a);
        let th = 2.0 * std::f64::consts::PI * rng.u();
        let z = h_of(r) * rng.normal();
        let (ct, st) = (th.cos(), th.sin());
        let v_r = vr([r * ct, r * st, z, rng.normal()], r);
        let v_t = r.powf(-0.5);
        c.x.push(r * ct);
        c.y.push(r * st);
        c.z.push(z);
        vx.push(v_r * ct - v_t * st);
        vy.push(v_r * st + v_t * ct);
        vz.push(noise * rng.normal());
    }
    c.v = Some([vx, vy, vz]);
    let meta = Meta {
        time: t,
        eos: Some(eos()),
        m_star: Some(1.0),
        ..Meta::default()
    };
    Snapshot::from_columns(c, meta).unwrap()
}

/// The TL02 meridional flow (derived form, TL02 Eq. 11) for alpha.
fn tl02(alpha: f64) -> impl Fn(f64, f64) -> f64 {
    move |r, z| {
        let h = h_of(r);
        let cs = CS0 * r.powf(-Q / 2.0);
        let u = z / h;
        0.5 * alpha * cs * h / r * ((6.0 * P + Q - 3.0) - (9.0 - 5.0 * Q) * u * u)
    }
}

#[test]
fn sigma_of_a_power_law_disc_matches_within_poisson_errors_and_p() {
    let s = disc(200_000, 2, |_, _| 0.0, 0.0);
    let prof = sigma::sigma(
        &s,
        &sigma::Params {
            centre: Centre::Auto,
            r: RSpec {
                rmin: Some(0.3),
                rmax: Some(3.5),
                bins: 30,
                log: true,
                exact: false,
            },
            fit_p: Some(2.0),
        },
    )
    .unwrap();
    let mut chi2 = 0.0;
    for b in &prof.bins {
        let truth = (mass_within(b.R_hi) - mass_within(b.R_lo))
            / (std::f64::consts::PI * (b.R_hi * b.R_hi - b.R_lo * b.R_lo));
        let pull = (b.sigma - truth) / b.sigma_err;
        assert!(pull.abs() < 4.0, "R = {}: pull {pull}", b.R);
        chi2 += pull * pull;
        // Local slope (fitted over R/2 .. 2R) within 0.05 of the sampled P.
        assert!(
            (b.p.unwrap() - P).abs() < 0.05,
            "R = {}: p = {:?}",
            b.R,
            b.p
        );
    }
    // 30 bins: chi^2 far above 30 + 4 sqrt(60) would mean wrong errors.
    assert!(chi2 < 30.0 + 4.0 * 60f64.sqrt(), "chi2 = {chi2}");
    // Geometric bin centres for log bins.
    let b = &prof.bins[3];
    assert!((b.R - (b.R_lo * b.R_hi).sqrt()).abs() < 1e-12);
}

#[test]
fn h_of_a_gaussian_column_within_two_percent() {
    // A column at 0.9 <= R < 1.1 with one Gaussian H, no EOS in the header.
    let h_true = 0.07;
    let n = 20_000;
    let mut rng = Rng(7);
    let mut c = Columns {
        m: vec![1e-6; n],
        h: vec![0.02; n],
        ..Columns::default()
    };
    for _ in 0..n {
        let r = (0.81 + 0.4 * rng.u()).sqrt();
        let th = std::f64::consts::TAU * rng.u();
        c.x.push(r * th.cos());
        c.y.push(r * th.sin());
        c.z.push(h_true * rng.normal());
    }
    let s = Snapshot::from_columns(c, Meta::default()).unwrap();
    let v = vertical::vertical(&s, &vertical::Params::default()).unwrap();
    assert!((v.H / h_true - 1.0).abs() < 0.02, "H = {}", v.H);
    assert!(
        v.H_err > 0.0 && (v.H - h_true).abs() < 4.0 * v.H_err,
        "{v:?}"
    );
    assert!(v.H_analytic.is_none());
    // Six bins over +-3H (dz = H): fitted as bin means, H stays within the
    // sampling error; a Gaussian through the bin centres would be about
    // dz^2 / (24 H) = 4 % wide.
    let coarse = vertical::vertical(
        &s,
        &vertical::Params {
            nz: 6,
            ..vertical::Params::default()
        },
    )
    .unwrap();
    assert!(
        (coarse.H / h_true - 1.0).abs() < 0.02,
        "coarse H = {} vs {h_true}",
        coarse.H
    );
    // rho_0 = M / (area sqrt(2 pi) H).
    let rho0 = 1e-6 * n as f64
        / (std::f64::consts::PI * 0.4 * (2.0 * std::f64::consts::PI).sqrt() * h_true);
    assert!((v.rho0 / rho0 - 1.0).abs() < 0.03, "{} vs {rho0}", v.rho0);
    // The analytic H of the EOS (Eq. 13) when the header has one.
    let disc = disc(20_000, 3, |_, _| 0.0, 0.0);
    let v = vertical::vertical(&disc, &vertical::Params::default()).unwrap();
    assert!((v.H_analytic.unwrap() - CS0).abs() < 1e-15);
}

fn alpha_params(form: alpha::Form) -> alpha::Params {
    alpha::Params {
        radii: vec![1.0, 2.0],
        form,
        ..alpha::Params::default()
    }
}

#[test]
fn alpha_2d_recovered_within_three_sigma_for_001_and_01() {
    for (alpha_true, seed) in [(0.01, 11), (0.1, 12)] {
        // Noise comparable to the flow at alpha = 0.01 (signal ~1e-4).
        let s = disc(300_000, seed, tl02(alpha_true), 2e-4);
        let fit = alpha::fit_alpha(&s, &alpha_params(alpha::Form::Derived)).unwrap();
        for f in &fit.radii {
            let pull = (f.alpha_2d - alpha_true) / f.alpha_2d_err;
            assert!(f.meaningful, "alpha {alpha_true} R {}: {:?}", f.R, f.note);
            assert!(
                pull.abs() < 3.0,
                "alpha {alpha_true} R {}: {} ± {} (pull {pull})",
                f.R,
                f.alpha_2d,
                f.alpha_2d_err
            );
            // A sensible error bar: neither absurdly small nor large.
            let rel = f.alpha_2d_err / alpha_true;
            assert!(rel > 1e-4 && rel < 0.2, "relative error {rel}");
            assert!((f.p - P).abs() < 0.1, "p = {}", f.p);
            assert!((f.H / h_of(f.R) - 1.0).abs() < 0.03, "H = {}", f.H);
        }
        let mean = fit.alpha_2d_mean.unwrap();
        assert!((mean - alpha_true).abs() < 3.0 * fit.alpha_2d_mean_err.unwrap());
    }
}

#[test]
fn coarse_z_bins_are_fitted_with_the_bin_averaged_model() {
    // The exact TL02 flow, no noise. With six z bins over +-2H (dz = 2H/3)
    // the model at the bin centres would be off by about
    // (9 - 5q) dz^2/(12 H^2) = 0.19 in the bracket (6p + q - 3 = 6.75 at
    // z = 0): alpha_2D 2.4 % below the fine bins' at R = 1 (measured). At
    // the bins' mean z^2 the model is the bins' average and the bin count
    // drops out. What is left is the H of the two fits (rho(z) binned as
    // v_R is), which differ by their sampling noise: 0.6 % at R = 2, within
    // its 0.75 % error, moving alpha_2D by up to 0.8 %.
    let s = disc(300_000, 16, tl02(0.05), 0.0);
    let fit = |nz| {
        let p = alpha::Params {
            nz,
            ..alpha_params(alpha::Form::Derived)
        };
        alpha::fit_alpha(&s, &p).unwrap()
    };
    let (coarse, fine) = (fit(6), fit(30));
    for (c, f) in coarse.radii.iter().zip(&fine.radii) {
        let rel = c.alpha_2d / f.alpha_2d - 1.0;
        assert!(
            rel.abs() < 0.0125,
            "R {}: {} vs {} ({rel:+.4})",
            c.R,
            c.alpha_2d,
            f.alpha_2d
        );
        for b in &c.bins {
            // Mean z^2 inside its bin of width 2H/3 about the centre z.
            let half = c.H / 3.0;
            let (lo, hi) = ((b.z.abs() - half).max(0.0), b.z.abs() + half);
            assert!(b.z2 >= lo * lo && b.z2 <= hi * hi, "{b:?}");
        }
    }
}

#[test]
fn printed_form_is_off_by_sqrt_r_at_r_2() {
    let s = disc(300_000, 13, tl02(0.05), 2e-4);
    let derived = alpha::fit_alpha(&s, &alpha_params(alpha::Form::Derived)).unwrap();
    let paper = alpha::fit_alpha(&s, &alpha_params(alpha::Form::Paper)).unwrap();
    // At R = R0 = 1 the forms agree up to c_s0 = H(R0) (fitted) vs the EOS's.
    let cs0 = paper.radii[0].cs0.unwrap();
    let at1 = paper.radii[0].alpha_2d / derived.radii[0].alpha_2d;
    assert!((at1 * cs0 / CS0 - 1.0).abs() < 1e-9, "{at1}");
    // At R = 2 the printed radial factor is larger by sqrt(2).
    let at2 = paper.radii[1].alpha_2d / derived.radii[1].alpha_2d;
    assert!((at2 * 2f64.sqrt() * cs0 / CS0 - 1.0).abs() < 1e-9, "{at2}");
    assert!((derived.radii[1].alpha_2d / 0.05 - 1.0).abs() < 0.1);
    assert!((paper.radii[1].alpha_2d * 2f64.sqrt() / 0.05 - 1.0).abs() < 0.1);
}

#[test]
fn joint_fit_agrees_with_the_linear_one() {
    let s = disc(200_000, 14, tl02(0.05), 1e-4);
    let mut p = alpha_params(alpha::Form::Derived);
    let lin = alpha::fit_alpha(&s, &p).unwrap();
    p.joint = true;
    let joint = alpha::fit_alpha(&s, &p).unwrap();
    for (a, b) in lin.radii.iter().zip(&joint.radii) {
        assert!(
            (a.alpha_2d - b.alpha_2d).abs() < 3.0 * a.alpha_2d_err,
            "{} vs {}",
            a.alpha_2d,
            b.alpha_2d
        );
        assert!(
            b.H > 0.0 && (b.H / h_of(b.R) - 1.0).abs() < 0.1,
            "H = {}",
            b.H
        );
    }
}

#[test]
fn pure_noise_is_flagged_meaningless() {
    let s = disc(100_000, 15, tl02(0.001), 3e-3);
    let fit = alpha::fit_alpha(&s, &alpha_params(alpha::Form::Derived)).unwrap();
    for f in &fit.radii {
        assert!(
            !f.meaningful,
            "R {}: {} ± {}",
            f.R, f.alpha_2d, f.alpha_2d_err
        );
        assert!(f.note.is_some());
    }
    assert!(fit.alpha_2d_mean.is_none());
}

#[test]
fn alpha_2d_of_a_series_is_the_fit_of_its_averaged_profile() {
    // Three snapshots of one TL02 disc (alpha = 0.05), each with its own
    // particles and noise: independent samples of the flow. The fit of their
    // pooled profile is within 3 sigma of the truth, with an error
    // 1/sqrt(3) = 0.58 of a single snapshot's (rms over the three), within
    // the noise of the jackknife estimates (11 and 35 degrees of freedom:
    // about 15 % on the ratio, 3 sigma 0.26).
    let p = alpha::Params {
        radii: vec![1.0],
        ..alpha::Params::default()
    };
    let samples: Vec<alpha::RadiusSample> = (0..3u64)
        .map(|k| {
            let s = disc_in(
                60_000,
                50 + k,
                (RIN, ROUT),
                |x, r| tl02(0.05)(r, x[2]) + 2e-4 * x[3],
                1e-4,
                1.0 + k as f64,
            );
            let mut at = alpha::sample(&s, &p).unwrap();
            assert_eq!(at.len(), 1);
            at.remove(0).unwrap()
        })
        .collect();
    let series = alpha::fit_samples(&samples, &p).unwrap();
    assert!(
        (series.alpha_2d - 0.05).abs() < 3.0 * series.alpha_2d_err,
        "{} ± {}",
        series.alpha_2d,
        series.alpha_2d_err
    );
    assert!(series.meaningful, "{:?}", series.note);
    assert_eq!(
        (series.snapshots, series.t_first, series.t_last),
        (3, 1.0, 3.0)
    );
    let single: Vec<f64> = samples
        .iter()
        .map(|s| {
            alpha::fit_samples(std::slice::from_ref(s), &p)
                .unwrap()
                .alpha_2d_err_fit
        })
        .collect();
    let rms = (single.iter().map(|e| e * e).sum::<f64>() / 3.0).sqrt();
    let ratio = series.alpha_2d_err_fit / rms;
    assert!((ratio - 0.577).abs() < 0.26, "error ratio {ratio}");
    // Snapshots sampled with other bins are not pooled.
    let coarse = alpha::Params {
        nz: 10,
        ..p.clone()
    };
    let other = alpha::sample(&disc(20_000, 53, tl02(0.05), 2e-4), &coarse).unwrap();
    let mixed = [
        samples[0].clone(),
        other.into_iter().next().unwrap().unwrap(),
    ];
    let e = alpha::fit_samples(&mixed, &p).unwrap_err().to_string();
    assert!(e.contains("different bins"), "{e}");
}

#[test]
fn mdot_of_a_uniform_inflow() {
    let v0 = 1e-3;
    let s = disc(200_000, 21, |_, _| -v0, 1e-4);
    let prof = mdot::mdot(
        &s,
        &mdot::Params {
            centre: Centre::Auto,
            r: RSpec {
                rmin: Some(0.3),
                rmax: Some(3.5),
                bins: 20,
                log: false,
                exact: false,
            },
        },
    )
    .unwrap();
    for b in &prof.bins {
        let expect = 2.0 * std::f64::consts::PI * b.R * b.sigma * v0;
        assert!(
            (b.mdot - expect).abs() < 4.0 * b.mdot_err,
            "R {}: {} vs {expect}",
            b.R,
            b.mdot
        );
        assert!(b.mdot > 0.0);
    }
    assert_eq!(prof.r_t, None);
    // An inner inflow and outer outflow turn over where v_R changes sign.
    let s = disc(100_000, 22, |r, _| if r < 1.5 { -v0 } else { v0 }, 0.0);
    let prof = mdot::mdot(&s, &mdot::Params::default()).unwrap();
    let rt = prof.r_t.unwrap();
    assert!((rt - 1.5).abs() < 0.1, "R_t = {rt}");
}

#[test]
fn mdot_turns_over_only_beyond_the_noise() {
    // No net flow, v_R pure noise: the profile changes sign from annulus to
    // annulus, and at three standard errors an annulus of 40 passes with
    // probability 0.27 %, so none of five discs shows a turnover.
    let noise = 1e-2;
    for seed in 30..35 {
        let s = disc(40_000, seed, |_, _| 0.0, noise);
        let prof = mdot::mdot(&s, &mdot::Params::default()).unwrap();
        let changes = prof
            .bins
            .windows(2)
            .filter(|w| w[0].mdot > 0.0 && w[1].mdot <= 0.0)
            .count();
        assert!(changes >= 3, "seed {seed}: {changes} changes of sign");
        assert_eq!(prof.r_t, None, "seed {seed}");
    }
    // The same noise over a flow turning at R = 1.5 (v_R = v0 (R - 1.5),
    // a tenth of the noise at R = 0.5 and 3.5): R_t within a bin.
    let v0 = 1e-3;
    let s = disc(200_000, 36, |r, _| v0 * (r - 1.5), noise);
    let prof = mdot::mdot(&s, &mdot::Params::default()).unwrap();
    let rt = prof.r_t.unwrap();
    let width = prof.bins[1].R - prof.bins[0].R;
    assert!((rt - 1.5).abs() < width, "R_t = {rt}, bins {width} wide");
}

#[test]
fn central_rate_from_accreted_totals() {
    let metas: Vec<Meta> = [(2.0, 3e-4), (0.0, 1e-4), (1.0, 1.5e-4)]
        .iter()
        .map(|&(t, m)| {
            let mut meta = Meta {
                time: t,
                ..Meta::default()
            };
            meta.accreted.mass = m;
            meta
        })
        .collect();
    let c = mdot::central(&metas).unwrap();
    assert_eq!(c.rates.len(), 2);
    assert!((c.rates[0].t - 0.5).abs() < 1e-15 && (c.rates[0].mdot0 - 5e-5).abs() < 1e-15);
    assert!((c.rates[1].mdot0 - 1.5e-4).abs() < 1e-15);
    assert!(mdot::central(&metas[..1]).is_err());
}

#[test]
fn central_rate_from_sink_mass_growth() {
    // A Phantom sink gains the accreted mass and the accreted particles stay
    // in the file with h < 0: the sink's growth alone is the rate.
    let metas: Vec<Meta> = [(0.0, 1.0), (4.0, 1.002)]
        .iter()
        .map(|&(t, m)| {
            let mut meta = Meta {
                time: t,
                ..Meta::default()
            };
            meta.accreted.mass = m - 1.0;
            meta.sinks.push(Sink {
                pos: [0.0; 3],
                vel: [0.0; 3],
                m,
                h_acc: 0.1,
                h_soft: 0.0,
            });
            meta
        })
        .collect();
    let c = mdot::central(&metas).unwrap();
    assert!(
        (c.rates[0].mdot0 - 5e-4).abs() < 1e-15,
        "{}",
        c.rates[0].mdot0
    );
}

#[test]
fn vr_map_recovers_the_tl02_pattern() {
    let s = disc(200_000, 31, tl02(0.1), 0.0);
    let map = vrmap::vr_map(
        &s,
        &vrmap::Params {
            r: RSpec {
                rmin: Some(0.5),
                rmax: Some(3.0),
                bins: 10,
                log: false,
                exact: false,
            },
            nz: 40,
            ..vrmap::Params::default()
        },
    )
    .unwrap();
    // Outflow at the midplane, inflow in the surface layers (|z| > 1.13 H).
    let f = tl02(0.1);
    let dz = map.z.hi - map.z.lo;
    let dz = dz / map.z.n as f64;
    // Cells narrower than H/2, where the cell mean is close to the point value.
    for c in map
        .cells
        .iter()
        .filter(|c| h_of(c.R) > 2.0 * dz && c.z.abs() < 2.0 * h_of(c.R))
    {
        let expect = f(c.R, c.z);
        let scale = f(c.R, 0.0);
        assert!(
            (c.vR - expect).abs() < 0.25 * scale,
            "R {} z {}: {} vs {expect}",
            c.R,
            c.z,
            c.vR
        );
    }
    assert!(
        map.cells
            .iter()
            .all(|c| c.vR.is_finite() && c.vR_err.is_finite())
    );
}

#[test]
fn bad_input_gives_clear_errors() {
    let s = disc(20_000, 41, |_, _| 0.0, 0.0);
    let nov = s.project(&[]).unwrap();
    let e = vrmap::vr_map(&nov, &vrmap::Params::default()).unwrap_err();
    assert_eq!(e.to_string(), "the snapshot has no column `vx`");
    let e = mdot::mdot(&nov, &mdot::Params::default()).unwrap_err();
    assert_eq!(e.to_string(), "the snapshot has no column `vx`");
    // A radius outside the disc.
    let p = vertical::Params {
        r: 6.0,
        ..vertical::Params::default()
    };
    let e = vertical::vertical(&s, &p).unwrap_err().to_string();
    assert!(
        e.contains("no particles") && e.contains("the disc spans"),
        "{e}"
    );
    let mut p = alpha_params(alpha::Form::Derived);
    p.radii = vec![5.0];
    assert!(alpha::fit_alpha(&s, &p).is_err());
    // Empty annuli: R bins finer than the particle spacing near the edge.
    let p = sigma::Params {
        r: RSpec {
            rmin: Some(0.01),
            rmax: Some(4.0),
            bins: 50,
            log: true,
            exact: false,
        },
        ..sigma::Params::default()
    };
    // An annulus without particles is measured as Sigma = 0, no error.
    let empty = sigma::sigma(&s, &p).unwrap();
    assert_eq!((empty.bins[0].n, empty.bins[0].sigma), (0, 0.0));
    let total: f64 = empty
        .bins
        .iter()
        .map(|b| b.sigma * std::f64::consts::PI * (b.R_hi * b.R_hi - b.R_lo * b.R_lo))
        .sum();
    let inside: f64 = (0..s.len())
        .filter(|&i| {
            let r = s.f64s("x").unwrap()[i].hypot(s.f64s("y").unwrap()[i]);
            (0.01..4.0).contains(&r)
        })
        .map(|i| s.f64s("m").unwrap()[i])
        .sum();
    assert!(
        (total / inside - 1.0).abs() < 1e-12,
        "{total} against {inside}"
    );
    // No EOS: alpha_2D says what it needs.
    let mut noeos = s.clone();
    noeos.meta.eos = None;
    let e = alpha::fit_alpha(&noeos, &alpha_params(alpha::Form::Derived)).unwrap_err();
    assert_needs_eos(&e, "alpha_2D");
}

/// `e` is the error of `what` that needs an EOS the snapshot lacks: it
/// names the EOS as the parameter, in the domain's words, and no front
/// end's way of giving it.
fn assert_needs_eos(e: &Error, what: &str) {
    assert_eq!(e.named_param(), Some(Param::Eos), "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("{what} needs the sound speed"))
            && msg.contains("c_s0 at R = 1 and its exponent q")
            && !msg.contains("--")
            && !msg.contains("cs0="),
        "{msg}"
    );
}

#[test]
fn mach_of_a_keplerian_disc_is_vk_over_cs() {
    let s = disc(100_000, 51, |_, _| 0.0, 0.0);
    let m = mach::mach(&s, &mach::Params::default()).unwrap();
    for b in &m.bins {
        // Section 4.2.2: Ma ≈ R^((q-1)/2) / c_s0 for Keplerian rotation.
        let kepler = b.R.powf((Q - 1.0) / 2.0) / CS0;
        assert!((b.mach_kepler / kepler - 1.0).abs() < 1e-12);
        assert!(
            (b.mach / kepler - 1.0).abs() < 2e-3,
            "R {}: {} vs {kepler}",
            b.R,
            b.mach
        );
    }
    let mut noeos = s.clone();
    noeos.meta.eos = None;
    let e = mach::mach(&noeos, &mach::Params::default()).unwrap_err();
    assert_needs_eos(&e, "the Mach number");
}

#[test]
fn alpha_cont_follows_eqs_7_and_8() {
    let mut s = disc(100_000, 52, |_, _| 0.0, 0.0);
    s.meta.av = Some(Viscosity {
        kind: "mu96".into(),
        alpha: 1.0,
        beta: None,
    });
    let p = alpha_cont::Params {
        r: RSpec {
            rmin: Some(0.5),
            rmax: Some(3.0),
            bins: 5,
            log: false,
            exact: false,
        },
        ..alpha_cont::Params::default()
    };
    let mu = alpha_cont::alpha_cont(&s, &p).unwrap();
    assert_eq!(mu.thickness, alpha_cont::Thickness::Eq10);
    for b in &mu.bins {
        // h = 0.05 for every particle; H = c_s / Omega_K (Eq. 10) of the
        // header's EOS, which is the analytic H of the sampled columns.
        assert!((b.h_mean - 0.05).abs() < 1e-12);
        let expect = 0.1 * 0.05 / h_of(b.R);
        assert!(
            (b.alpha_cont / expect - 1.0).abs() < 1e-12,
            "R {}: {} vs {expect}",
            b.R,
            b.alpha_cont
        );
    }
    // Without an EOS, H is the Gaussian fit to the sampled columns: the
    // same within the sampling noise.
    let mut noeos = s.clone();
    noeos.meta.eos = None;
    let fitted = alpha_cont::alpha_cont(&noeos, &p).unwrap();
    assert_eq!(fitted.thickness, alpha_cont::Thickness::Fitted);
    for b in &fitted.bins {
        let expect = 0.1 * 0.05 / h_of(b.R);
        assert!(
            (b.alpha_cont / expect - 1.0).abs() < 0.03,
            "R {}: {} vs {expect}",
            b.R,
            b.alpha_cont
        );
        assert!(b.H_err > 0.0);
    }
    let mg = alpha_cont::alpha_cont(
        &s,
        &alpha_cont::Params {
            av: Some(discdiag_sim::viscosity::AvKind::Mg83),
            ..p.clone()
        },
    )
    .unwrap();
    assert!((mg.bins[0].alpha_cont * 2.0 / mu.bins[0].alpha_cont - 1.0).abs() < 1e-12);
    s.meta.av = Some(Viscosity {
        kind: "phantom".into(),
        alpha: 1.0,
        beta: None,
    });
    let e = alpha_cont::alpha_cont(&s, &p).unwrap_err();
    assert_eq!(e.named_param(), Some(Param::Av), "{e}");
    assert!(e.to_string().contains("the header says `phantom`"), "{e}");
    s.meta.av = None;
    let e = alpha_cont::alpha_cont(
        &s,
        &alpha_cont::Params {
            av: Some(discdiag_sim::viscosity::AvKind::Mu96),
            ..p.clone()
        },
    )
    .unwrap_err();
    assert_eq!(e.named_param(), Some(Param::Alpha), "{e}");
}

#[test]
fn reynolds_is_mach_over_alpha() {
    let s = disc(300_000, 53, tl02(0.05), 2e-4);
    let re = reynolds::reynolds(&s, &reynolds::Params::default()).unwrap();
    for r in &re.radii {
        assert!(r.meaningful);
        let expect = r.R.powf((Q - 1.0) / 2.0) / CS0 / 0.05;
        assert!(
            (r.re - expect).abs() < 3.0 * r.re_err,
            "R {}: {} ± {} vs {expect}",
            r.R,
            r.re,
            r.re_err
        );
        assert!((r.re - r.mach / r.alpha_2d).abs() < 1e-12 * r.re);
    }
    // Another alpha_2D (of a series, say) at one of the radii: Re_eff is the
    // same Mach number over it, with the relative errors in quadrature.
    let p = reynolds::Params::default();
    let mach = reynolds::mach_at(&s, &[1.0, 2.0], &p).unwrap();
    let mut fit = alpha::fit_alpha(&s, &alpha::Params::default()).unwrap();
    fit.radii.truncate(1);
    let f = &mut fit.radii[0];
    f.alpha_2d *= 2.0;
    f.alpha_2d_err *= 3.0;
    let other = reynolds::Reynolds::of(&mach, &fit);
    assert_eq!(other.radii.len(), 1);
    let (a, b) = (&re.radii[0], &other.radii[0]);
    assert!((b.re - a.re / 2.0).abs() < 1e-12 * a.re && b.mach == a.mach);
    let rel = |x: f64, e: f64| e / x;
    let want =
        (rel(a.mach, a.mach_err).powi(2) + (1.5 * rel(a.alpha_2d, a.alpha_2d_err)).powi(2)).sqrt();
    assert!((rel(b.re, b.re_err) - want).abs() < 1e-12, "{b:?}");
}

#[test]
fn profiles_of_expressions() {
    let noise = 1e-3;
    let s = disc(100_000, 54, |_, _| 0.0, noise);
    let run = |q: &str, map: bool| {
        profile::profile(
            &s,
            &profile::Params {
                quantity: q.into(),
                map,
                r: RSpec {
                    rmin: Some(0.5),
                    rmax: Some(3.0),
                    bins: 10,
                    log: false,
                    exact: false,
                },
                nz: 8,
                ..profile::Params::default()
            },
        )
        .unwrap()
    };
    for b in &run("h", false).bins {
        assert!((b.mean - 0.05).abs() < 1e-12);
    }
    // Keplerian rotation: vtheta - vK vanishes up to the radial noise.
    for b in &run("vtheta - vK", false).bins {
        assert!(
            b.mean.abs() < 4.0 * b.err.max(1e-12) + 1e-6,
            "R {}: {}",
            b.R,
            b.mean
        );
    }
    // <vz^2> is the noise variance.
    for b in &run("vz^2", false).bins {
        assert!(
            (b.mean / (noise * noise) - 1.0).abs() < 0.1,
            "R {}: {}",
            b.R,
            b.mean
        );
    }
    // zc/H is 0 on average and its map has a z column.
    let m = run("zc/H", true);
    assert!(m.bins.iter().all(|b| b.z.is_some()));
    let e = profile::profile(
        &s,
        &profile::Params {
            quantity: "vR +".into(),
            ..profile::Params::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("quantity `vR +`"), "{e}");
}

/// The H that the Gaussian fit of [`vertical`] finds in the exact
/// expectation of the binned density of the annulus `[a, b]` of [`disc`]:
/// Gaussian columns of H(R) mixed over R with the weights Sigma R ∝
/// R^(1-P) (a midpoint rule of 2000 steps), in `nz` bins over ±3 H at the
/// annulus centre, fitted by Poisson maximum likelihood as the diagnostic
/// fits (the fitted H does not depend on the mass of one particle).
fn mixture_h(a: f64, b: f64, nz: usize) -> f64 {
    let hc = h_of(0.5 * (a + b));
    let (zmax, steps) = (3.0 * hc, 2000);
    let dz = 2.0 * zmax / nz as f64;
    let edge = |i: usize| -zmax + i as f64 * dz;
    let mut mass = vec![0.0; nz];
    for k in 0..steps {
        let r = a + (k as f64 + 0.5) * (b - a) / steps as f64;
        let (w, s) = (r.powf(1.0 - P), std::f64::consts::SQRT_2 * h_of(r));
        for (i, m) in mass.iter_mut().enumerate() {
            *m += w * 0.5 * (libm::erf(edge(i + 1) / s) - libm::erf(edge(i) / s));
        }
    }
    let z: Vec<f64> = (0..nz).map(|i| edge(i) + 0.5 * dz).collect();
    let rho: Vec<f64> = mass.iter().map(|m| m / dz).collect();
    vertical::fit_gaussian(&z, &rho, dz, hc, 1e-3 / dz)
        .unwrap()
        .h
}

#[test]
fn scale_heights_of_every_annulus_follow_eq_13() {
    let s = disc(100_000, 61, |_, _| 0.0, 0.0);
    let all = vertical::scale_heights(
        &s,
        &vertical::AllParams {
            centre: Centre::Auto,
            r: RSpec {
                rmin: Some(0.5),
                rmax: Some(3.5),
                bins: 6,
                log: false,
                exact: false,
            },
            nz: 30,
            zmax_in_h: 3.0,
            eos: None,
        },
    )
    .unwrap();
    assert_eq!(all.radii.len(), 6);
    for v in &all.radii {
        // Each annulus is 0.5 wide, so H varies across it: the expectation
        // is the fit to the exact binned mixture (2.5 % below H(0.75) for
        // the annulus 0.5-1), and what is left is sampling noise.
        let want = mixture_h(v.R - 0.25, v.R + 0.25, 30);
        assert!(
            (v.H - want).abs() < 3.0 * v.H_err,
            "R {}: H {} ± {} vs {want}",
            v.R,
            v.H,
            v.H_err
        );
        assert!((want / h_of(v.R) - 1.0).abs() < 0.03, "R {}: {want}", v.R);
        assert!((v.H_analytic.unwrap() / h_of(v.R) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn binning_over_several_slices_counts_every_particle() {
    // More rows than one slice of the binning, so slices are merged.
    let n = discdiag_analysis::grid::CHUNK_ROWS + 50_000;
    let s = disc(n, 71, |r, _| -1e-3 * r, 0.0);
    let r = RSpec {
        rmin: Some(0.5),
        rmax: Some(3.5),
        bins: 6,
        log: false,
        exact: false,
    };
    let prof = mdot::mdot(
        &s,
        &mdot::Params {
            centre: Centre::Auto,
            r,
        },
    )
    .unwrap();
    let (x, y) = (s.f64s("x").unwrap(), s.f64s("y").unwrap());
    let mut counts = [0u64; 6];
    let mut sum_vr = [0f64; 6];
    for (x, y) in x.iter().zip(y) {
        let rr = x.hypot(*y);
        if (0.5..3.5).contains(&rr) {
            let k = (((rr - 0.5) / 0.5) as usize).min(5);
            counts[k] += 1;
            sum_vr[k] += -1e-3 * rr;
        }
    }
    for (k, b) in prof.bins.iter().enumerate() {
        assert_eq!(b.n, counts[k], "bin {k}");
        let mean = sum_vr[k] / counts[k] as f64;
        assert!(
            (b.vR - mean).abs() < 1e-12 * mean.abs(),
            "{} vs {mean}",
            b.vR
        );
        // v_R = -1e-3 R is uniform-ish over a bin of width 0.5: s ≈ 1e-3 * 0.5/sqrt(12).
        let se = 1e-3 * 0.5 / 12f64.sqrt() / (counts[k] as f64).sqrt();
        assert!((b.vR_err / se - 1.0).abs() < 0.1, "{} vs {se}", b.vR_err);
    }
}

/// The particles that a disc of `n` equal masses as [`disc`] (Sigma ∝
/// R^-P, Gaussian columns of H(R), header EOS) puts in the annuli
/// `r ± dr/2`: each annulus holds its expected share of `n`, with radii
/// from Sigma R and heights from H(R). The vertical diagnostic sees only
/// these, so its H is that of the whole disc at a fraction of the cost.
fn annuli(n: usize, seed: u64, radii: &[f64], width: f64) -> Snapshot {
    let mut rng = Rng(seed);
    let a = 2.0 - P;
    let m = MDISC / n as f64;
    let mut c = Columns::default();
    for &r0 in radii {
        let (lo, hi) = (r0 * (1.0 - 0.5 * width), r0 * (1.0 + 0.5 * width));
        let count = (n as f64 * (mass_within(hi) - mass_within(lo)) / MDISC).round() as usize;
        for _ in 0..count {
            let r = (lo.powf(a) + rng.u() * (hi.powf(a) - lo.powf(a))).powf(1.0 / a);
            let th = std::f64::consts::TAU * rng.u();
            c.x.push(r * th.cos());
            c.y.push(r * th.sin());
            c.z.push(h_of(r) * rng.normal());
        }
    }
    c.m = vec![m; c.x.len()];
    c.h = vec![0.05; c.x.len()];
    let meta = Meta {
        eos: Some(eos()),
        m_star: Some(1.0),
        ..Meta::default()
    };
    Snapshot::from_columns(c, meta).unwrap()
}

#[test]
fn h_of_discs_of_2e4_particles_is_unbiased_on_average() {
    // The annuli R ± 0.1 R at R = 0.5, 1, 2 of a disc of N = 2e4 hold 910,
    // 1290 and 1820 particles in 30 bins over ±3H: a fit with errors from
    // the counts gave H/H(R) = 0.968, 0.973 and 0.978 on these discs (16 to
    // 20 standard errors low). One fit scatters
    // by about 1/sqrt(2 n) = 1.7-2.3 %, so over 200 discs the mean is known
    // to 0.13-0.18 %: the 0.5 % bound is about 3 standard errors and a 2 %
    // bias 11 or more. The annulus mixes columns of different H, which
    // moves the expectation of the fit to 0.17 % below H(R) at every R
    // (mixture_h; the annuli are alike in R / dR). The spread of H over the
    // discs is also the error the fit reports (its Fisher error, times
    // sqrt(chi2_red) when above 1).
    let (radii, seeds) = ([0.5, 1.0, 2.0], 200);
    let params = |r: f64| vertical::Params {
        r,
        dr: 0.2 * r,
        ..vertical::Params::default()
    };
    let mut stats = [[0.0; 3]; 3];
    for seed in 0..seeds {
        let s = annuli(20_000, 1000 + seed, &radii, 0.2);
        for (k, &r) in radii.iter().enumerate() {
            let v = vertical::vertical(&s, &params(r)).unwrap();
            let x = v.H / h_of(r);
            stats[k][0] += x;
            stats[k][1] += x * x;
            stats[k][2] += v.H_err / h_of(r);
        }
    }
    let n = seeds as f64;
    for (k, &r) in radii.iter().enumerate() {
        let mean = stats[k][0] / n;
        let sd = ((stats[k][1] / n - mean * mean) * n / (n - 1.0)).sqrt();
        let (sem, err) = (sd / n.sqrt(), stats[k][2] / n);
        assert!(sem < 0.002, "R {r}: standard error of the mean {sem}");
        assert!(
            (mean - 1.0).abs() < 0.005,
            "R {r}: mean H/H(R) = {mean:.4} ± {sem:.4}"
        );
        assert!(
            err / sd > 0.9 && err / sd < 1.2,
            "R {r}: mean error {err:.4} vs spread {sd:.4}"
        );
    }
}
