//! Column-density images of the 1e6-particle synthetic disc
//! (`discdiag_analysis::synthetic`, R in [0.5, 4]) held in memory: 512 x 512
//! and 4096 x 4096 face-on over [-4.2, 4.2]² (`scripts/bench_render.py`
//! times the Python package against sarracen on the disc of
//! `scripts/compare_sarracen.py`). `DISCDIAG_BENCH_WRITE=DIR` also writes
//! this disc to `DIR/disc1e6.h5`.

use criterion::{Criterion, criterion_group, criterion_main};
use discdiag_analysis::render::{self, Params};
use discdiag_analysis::synthetic;

fn bench(c: &mut Criterion) {
    let s = synthetic::disc(1_000_000, 1, 0.0).expect("a synthetic disc");
    if let Ok(dir) = std::env::var("DISCDIAG_BENCH_WRITE") {
        let path = std::path::Path::new(&dir).join("disc1e6.h5");
        discdiag_analysis::io::write(&path, &s, &Default::default()).expect("write the disc");
    }
    let mut g = c.benchmark_group("render_1e6");
    g.sample_size(10);
    for pixels in [512, 4096] {
        let p = Params {
            pixels,
            extent: Some([-4.2, 4.2, -4.2, 4.2]),
            ..Params::default()
        };
        g.bench_function(format!("column_{pixels}"), |b| {
            b.iter(|| render::render(&s, &p).expect("render"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
