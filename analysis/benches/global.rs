//! Global diagnostics on a disc held in memory (the snapshot is built before
//! timing, as if just read): Sigma(R), the <v_R>(R, z) map, the alpha_2D
//! fit at R = 1 and 2, the vertical profile with H, the midplane Mach
//! number, Mdot(R), alpha_cont(R) and a mass-weighted radial profile of
//! the speed |v|, each with its defaults, on 1e6 particles; the first
//! three together on 1e6 and on 1e7 particles (run `--bench global_1e7`
//! under `/usr/bin/time -v` to see the peak memory against the 640 MB of
//! particle columns).

use criterion::{Criterion, criterion_group, criterion_main};
use discdiag_analysis::global::{alpha, alpha_cont, mach, mdot, profile, sigma, vertical, vrmap};
use discdiag_analysis::meta::{LocallyIsothermal, Meta, RadiusGeometry};
use discdiag_analysis::{Columns, Snapshot};
use discdiag_sim::rng::Rng;

/// The paper's reference disc (p = 3/2, q = 3/4, H0 = 0.05) with the TL02
/// flow of alpha = 0.05 and noise.
fn disc(n: usize) -> Snapshot {
    let (p, q, cs0, alpha) = (1.5, 0.75, 0.05, 0.05);
    let mut rng = Rng::new(1);
    let mut c = Columns {
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        z: Vec::with_capacity(n),
        m: vec![0.01 / n as f64; n],
        h: vec![0.05; n],
        ..Columns::default()
    };
    let (mut vx, mut vy, mut vz) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for _ in 0..n {
        let r = (0.2f64.sqrt() + rng.uniform() * (2.0 - 0.2f64.sqrt())).powi(2);
        let th = std::f64::consts::TAU * rng.uniform();
        let h = cs0 * r.powf((3.0 - q) / 2.0);
        let z = h * rng.normal();
        let u = z / h;
        let v_r = 0.5 * alpha * cs0 * r.powf(-q / 2.0) * h / r
            * ((6.0 * p + q - 3.0) - (9.0 - 5.0 * q) * u * u)
            + 1e-3 * rng.normal();
        let v_t = r.powf(-0.5);
        c.x.push(r * th.cos());
        c.y.push(r * th.sin());
        c.z.push(z);
        vx.push(v_r * th.cos() - v_t * th.sin());
        vy.push(v_r * th.sin() + v_t * th.cos());
        vz.push(1e-3 * rng.normal());
    }
    c.v = Some([vx, vy, vz]);
    let meta = Meta {
        m_star: Some(1.0),
        eos: Some(LocallyIsothermal::unfloored(cs0, q, RadiusGeometry::Cylindrical).unwrap()),
        ..Meta::default()
    };
    Snapshot::from_columns(c, meta).expect("a valid snapshot")
}

fn bench(c: &mut Criterion) {
    let s = disc(1_000_000);
    let sp = sigma::Params::default();
    let vp = vrmap::Params::default();
    let ap = alpha::Params::default();
    let mut g = c.benchmark_group("global_1e6");
    g.sample_size(10);
    g.bench_function("sigma", |b| {
        b.iter(|| sigma::sigma(&s, &sp).expect("sigma"))
    });
    g.bench_function("vr_map", |b| {
        b.iter(|| vrmap::vr_map(&s, &vp).expect("vr-map"))
    });
    g.bench_function("fit_alpha", |b| {
        b.iter(|| alpha::fit_alpha(&s, &ap).expect("fit-alpha"))
    });
    g.bench_function("sigma+vr_map+fit_alpha", |b| {
        b.iter(|| {
            (
                sigma::sigma(&s, &sp).expect("sigma"),
                vrmap::vr_map(&s, &vp).expect("vr-map"),
                alpha::fit_alpha(&s, &ap).expect("fit-alpha"),
            )
        })
    });
    let vertical_p = vertical::Params::default();
    g.bench_function("vertical", |b| {
        b.iter(|| vertical::vertical(&s, &vertical_p).expect("vertical"))
    });
    let mach_p = mach::Params::default();
    g.bench_function("mach", |b| {
        b.iter(|| mach::mach(&s, &mach_p).expect("mach"))
    });
    let mdot_p = mdot::Params::default();
    g.bench_function("mdot", |b| {
        b.iter(|| mdot::mdot(&s, &mdot_p).expect("mdot"))
    });
    let cont_p = alpha_cont::Params {
        av: Some(discdiag_sim::viscosity::AvKind::Mu96),
        alpha: Some(1.0),
        ..alpha_cont::Params::default()
    };
    g.bench_function("alpha_cont", |b| {
        b.iter(|| alpha_cont::alpha_cont(&s, &cont_p).expect("alpha-cont"))
    });
    let profile_p = profile::Params {
        quantity: "v".into(),
        ..profile::Params::default()
    };
    g.bench_function("profile_v", |b| {
        b.iter(|| profile::profile(&s, &profile_p).expect("profile"))
    });
    g.finish();
}

fn bench_1e7(c: &mut Criterion) {
    let s = disc(10_000_000);
    let (sp, vp, ap) = (
        sigma::Params::default(),
        vrmap::Params::default(),
        alpha::Params::default(),
    );
    let mut g = c.benchmark_group("global_1e7");
    g.sample_size(10);
    g.bench_function("sigma+vr_map+fit_alpha", |b| {
        b.iter(|| {
            (
                sigma::sigma(&s, &sp).expect("sigma"),
                vrmap::vr_map(&s, &vp).expect("vr-map"),
                alpha::fit_alpha(&s, &ap).expect("fit-alpha"),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench, bench_1e7);
criterion_main!(benches);
