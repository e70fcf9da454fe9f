//! Images (`discdiag_analysis::render`) against independent truths: brute-force
//! integrals of the simulator's kernel, analytic column densities, exact
//! mass sums and a numpy evaluation of the shared Phantom fixture.

use std::path::Path;

use discdiag_analysis::grid::Centre;
use discdiag_analysis::render::deposit::{self, Grid, Kernel, Particles};
use discdiag_analysis::render::{self, Mode, Params, View};
use discdiag_analysis::{Columns, Meta, Snapshot};
use discdiag_sim::kernel::CubicSpline;
use discdiag_sim::rng::Rng;

/// Mass fraction of a unit particle at `(x, y)` (smoothing length `h`) in
/// each pixel of `grid`: a midpoint sum of the simulator's W over a 3D grid
/// of cells that partition every pixel, using neither the column kernel
/// nor its tables.
fn brute(grid: &Grid, (x, y, h): (f64, f64, f64), per_h: usize) -> Vec<f64> {
    let w = CubicSpline::three_d();
    let k = ((per_h as f64 * grid.dx / h).ceil() as usize).max(1);
    let d = grid.dx / k as f64;
    let nz = 2 * per_h;
    let dz = 4.0 * h / nz as f64;
    let mut out = vec![0.0; grid.nx * grid.ny];
    let cells = |a: f64, origin: f64, n: usize| {
        let lo = (((a - 2.0 * h - origin) / d).floor().max(0.0)) as usize;
        let hi = (((a + 2.0 * h - origin) / d).ceil() as usize).min(n * k);
        lo..hi
    };
    for cy in cells(y, grid.y0, grid.ny) {
        let yc = grid.y0 + (cy as f64 + 0.5) * d;
        for cx in cells(x, grid.x0, grid.nx) {
            let xc = grid.x0 + (cx as f64 + 0.5) * d;
            let r2 = (xc - x).powi(2) + (yc - y).powi(2);
            if r2 >= 4.0 * h * h {
                continue;
            }
            let col: f64 = (0..nz)
                .map(|i| {
                    let z = -2.0 * h + (i as f64 + 0.5) * dz;
                    w.w((r2 + z * z).sqrt(), h)
                })
                .sum::<f64>()
                * dz;
            out[(cy / k) * grid.nx + cx / k] += col * d * d;
        }
    }
    out
}

/// One particle of unit weight deposited as a column.
fn one(grid: &Grid, (x, y, h): (f64, f64, f64)) -> Vec<f64> {
    deposit::deposit(
        grid,
        &Particles {
            x: &[x],
            y: &[y],
            z: &[0.0],
            h: &[h],
            w: [&[1.0]],
        },
        Kernel::Column,
    )
}

#[test]
fn pixels_hold_the_integral_of_the_kernel_over_their_area() {
    // Every size from a tenth of a pixel (whole particle in one pixel) to
    // five pixels, off the pixel grid, on both deposit paths. The brute
    // force is good to about 1e-4 of the largest pixel; both paths agree
    // with it to 1e-3 of it.
    let grid = Grid {
        x0: 0.0,
        y0: 0.0,
        dx: 1.0,
        nx: 24,
        ny: 24,
    };
    for h in [0.1, 0.3, 0.7, 1.0, 1.4, 2.0, 3.0, 5.0] {
        let at = (12.37, 11.79, h);
        let img = one(&grid, at);
        let b = brute(&grid, at, 40);
        let max = b.iter().copied().fold(0.0, f64::max);
        for (k, (a, b)) in img.iter().zip(&b).enumerate() {
            assert!(
                (a - b).abs() < 1e-3 * max,
                "h = {h} pixels, pixel {k}: {a} against {b}"
            );
        }
        let total: f64 = img.iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "h = {h}: total {total}");
    }
}

#[test]
fn a_sub_pixel_particle_is_split_exactly_by_symmetry() {
    let grid = Grid {
        x0: 0.0,
        y0: 0.0,
        dx: 1.0,
        nx: 4,
        ny: 4,
    };
    // On the corner of four pixels: a quarter each; on an edge: halves.
    let img = one(&grid, (2.0, 2.0, 0.2));
    for k in [5, 6, 9, 10] {
        assert!((img[k] - 0.25).abs() < 1e-12, "{img:?}");
    }
    let img = one(&grid, (2.0, 1.5, 0.2));
    assert!((img[5] - 0.5).abs() < 1e-12 && (img[6] - 0.5).abs() < 1e-12);
    // Inside one pixel: all of it.
    let img = one(&grid, (1.5, 2.5, 0.1));
    assert!((img[9] - 1.0).abs() < 1e-15);
}

#[test]
fn the_image_holds_the_mass_of_the_particles_inside_it() {
    // Random particles from 0.01 to 10 pixels (log-uniform) and random
    // masses, all kernels inside the extent: the image times the pixel
    // area is their total mass (the exact sum) to 1e-6 (it is 1e-14).
    let mut rng = Rng::new(7);
    let n = 20_000;
    let dx = 8.0 / 128.0;
    let mut c = Columns::default();
    for _ in 0..n {
        let h = dx * 10f64.powf(-2.0 + 3.0 * rng.uniform());
        c.x.push(-3.0 + 6.0 * rng.uniform());
        c.y.push(-3.0 + 6.0 * rng.uniform());
        c.z.push(0.1 * rng.normal());
        c.h.push(h);
        c.m.push(rng.uniform());
    }
    let total: f64 = c.m.iter().sum();
    let snap = Snapshot::from_columns(c, Meta::default()).unwrap();
    let p = Params {
        centre: Centre::Point([0.0; 3]),
        pixels: 128,
        extent: Some([-4.0, 4.0, -4.0, 4.0]),
        ..Params::default()
    };
    let img = render::render(&snap, &p).unwrap();
    assert_eq!((img.nx, img.ny), (128, 128));
    assert!(
        ((img.mass() - total) / total).abs() < 1e-6,
        "{} against {total}",
        img.mass()
    );
    // Point-like particles (h = 1e-3 pixels) inside and outside a cut:
    // the image holds exactly those inside.
    let mut c = Columns::default();
    let mut inside = 0.0;
    for _ in 0..2000 {
        let (x, y, m) = (
            -2.0 + 4.0 * rng.uniform(),
            -2.0 + 4.0 * rng.uniform(),
            rng.uniform(),
        );
        c.x.push(x);
        c.y.push(y);
        c.z.push(0.0);
        c.h.push(1e-5);
        c.m.push(m);
        if x.abs() < 1.0 && y.abs() < 1.0 {
            inside += m;
        }
    }
    let snap = Snapshot::from_columns(c, Meta::default()).unwrap();
    let p = Params {
        extent: Some([-1.0, 1.0, -1.0, 1.0]),
        pixels: 100,
        ..p
    };
    let img = render::render(&snap, &p).unwrap();
    assert!(((img.mass() - inside) / inside).abs() < 1e-6);
}

/// A lattice of spacing `d` filling `[-a, a]² x [-t, t]` with density 1,
/// `h = 1.5 d`, and a density column equal to 1.
fn slab(d: f64, a: f64, t: f64) -> Snapshot {
    let (nxy, nz) = (
        (2.0 * a / d).round() as usize,
        (2.0 * t / d).round() as usize,
    );
    let mut c = Columns::default();
    for i in 0..nxy {
        for j in 0..nxy {
            for k in 0..nz {
                c.x.push(-a + (i as f64 + 0.5) * d);
                c.y.push(-a + (j as f64 + 0.5) * d);
                c.z.push(-t + (k as f64 + 0.5) * d);
                c.m.push(d * d * d);
                c.h.push(1.5 * d);
            }
        }
    }
    c.rho = Some(vec![1.0; c.x.len()]);
    Snapshot::from_columns(c, Meta::default()).unwrap()
}

#[test]
fn a_uniform_slab_has_its_analytic_column_and_density() {
    // rho = 1 in |x|, |y| < 1, |z| < 0.2: Sigma = 0.4 face-on, 2 edge-on
    // (through y), rho = 1 on the mid-plane, away from the edges by more
    // than 2h. The SPH sums over a cubic lattice with h = 1.5 spacings are
    // exact to about 1e-3 (the lattice's discreteness); the normalised
    // slice of a constant is exact.
    let snap = slab(0.05, 1.0, 0.2);
    let base = Params {
        centre: Centre::Point([0.0; 3]),
        pixels: 80,
        extent: Some([-1.2, 1.2, -1.2, 1.2]),
        ..Params::default()
    };
    let check = |p: &Params, truth: f64, tol: f64, zone: [f64; 2]| {
        let img = render::render(&snap, p).unwrap();
        let mut n = 0;
        for (k, v) in img.values.iter().enumerate() {
            let (x, y) = (
                img.x0 + ((k % img.nx) as f64 + 0.5) * img.dx,
                img.y0 + ((k / img.nx) as f64 + 0.5) * img.dx,
            );
            if x.abs() < zone[0] && y.abs() < zone[1] {
                assert!(
                    (v - truth).abs() < tol * truth,
                    "{:?} at ({x}, {y}): {v}",
                    p.mode
                );
                n += 1;
            }
        }
        assert!(n > 10, "{n} pixels checked");
    };
    check(&base, 0.4, 2e-3, [0.8, 0.8]);
    let edge = Params {
        view: View::Edge,
        extent: Some([-1.2, 1.2, -0.3, 0.3]),
        ..base.clone()
    };
    check(&edge, 2.0, 2e-3, [0.8, 0.04]);
    let slice = |normalised| Params {
        mode: Mode::Slice { z: 0.0, normalised },
        ..base.clone()
    };
    check(&slice(false), 1.0, 2e-3, [0.8, 0.8]);
    check(&slice(true), 1.0, 1e-12, [0.8, 0.8]);
}

/// Inverse of the standard normal CDF (Acklam's rational approximation,
/// relative error 1.2e-9).
fn probit(p: f64) -> f64 {
    let a = [
        -39.696_830_286_653_76,
        220.946_098_424_520_5,
        -275.928_510_446_968_7,
        138.357_751_867_269,
        -30.664_798_066_147_16,
        2.506_628_277_459_239,
    ];
    let b = [
        -54.476_098_798_224_06,
        161.585_836_858_040_9,
        -155.698_979_859_886_6,
        66.801_311_887_719_72,
        -13.280_681_552_885_72,
    ];
    let c = [
        -0.007_784_894_002_430_293,
        -0.322_396_458_041_136_5,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    let d = [
        0.007_784_695_709_041_462,
        0.322_467_129_070_039_8,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5])
            / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q
            / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0)
    }
}

#[test]
fn a_gaussian_disc_has_its_analytic_surface_density() {
    // Sigma(R) = exp(-R²/2s²), s = 0.5, on a lattice of columns of spacing
    // d = 0.03 (masses Sigma d² / nz), each column's nz = 6 particles at the
    // Gaussian quantiles of rho(z) with H = 0.1; h = 1.5 d. Face-on, the
    // image is Sigma (the kernel's smoothing changes it by 0.3 (h/s)² =
    // 0.25 % at the centre; tolerance 1 % where Sigma > 0.14); edge-on,
    // its integral over z is ∫ Sigma dy = sqrt(2 pi) s exp(-x²/2s²).
    let (s, d, nz, hz): (f64, f64, usize, f64) = (0.5, 0.03, 6, 0.1);
    let n = (3.0 / d).round() as usize;
    let mut c = Columns::default();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (-1.5 + (i as f64 + 0.5) * d, -1.5 + (j as f64 + 0.5) * d);
            let sigma = (-(x * x + y * y) / (2.0 * s * s)).exp();
            for k in 0..nz {
                c.x.push(x);
                c.y.push(y);
                c.z.push(hz * probit((k as f64 + 0.5) / nz as f64));
                c.m.push(sigma * d * d / nz as f64);
                c.h.push(1.5 * d);
            }
        }
    }
    let snap = Snapshot::from_columns(c, Meta::default()).unwrap();
    let p = Params {
        centre: Centre::Point([0.0; 3]),
        pixels: 60,
        extent: Some([-1.5, 1.5, -1.5, 1.5]),
        ..Params::default()
    };
    let img = render::render(&snap, &p).unwrap();
    let mut checked = 0;
    for (k, v) in img.values.iter().enumerate() {
        let (x, y) = (
            img.x0 + ((k % img.nx) as f64 + 0.5) * img.dx,
            img.y0 + ((k / img.nx) as f64 + 0.5) * img.dx,
        );
        let r2 = x * x + y * y;
        if r2 < 4.0 * s * s {
            let truth = (-r2 / (2.0 * s * s)).exp();
            assert!(
                (v - truth).abs() < 1e-2 * truth,
                "({x}, {y}): {v} against {truth}"
            );
            checked += 1;
        }
    }
    assert!(checked > 400, "{checked}");
    let edge = render::render(
        &snap,
        &Params {
            view: View::Edge,
            extent: None,
            ..p
        },
    )
    .unwrap();
    for i in 0..edge.nx {
        let x = edge.x0 + (i as f64 + 0.5) * edge.dx;
        if x.abs() < 2.0 * s {
            let column: f64 = (0..edge.ny)
                .map(|j| edge.values[j * edge.nx + i])
                .sum::<f64>()
                * edge.dx;
            let truth = (2.0 * std::f64::consts::PI).sqrt() * s * (-x * x / (2.0 * s * s)).exp();
            assert!(
                (column - truth).abs() < 1e-2 * truth,
                "x = {x}: {column} against {truth}"
            );
        }
    }
}

#[test]
fn views_rotate_about_the_centre() {
    // One small particle at (1, 0, 0.5) about the centre (1, 1, 0): the
    // image's centre of mass is where the rotation puts it (by hand).
    let mut c = Columns::default();
    c.x.push(2.0);
    c.y.push(1.0);
    c.z.push(0.5);
    c.m.push(1.0);
    c.h.push(0.01);
    let snap = Snapshot::from_columns(c, Meta::default()).unwrap();
    let at = |view: View| {
        let img = render::render(
            &snap,
            &Params {
                centre: Centre::Point([1.0, 1.0, 0.0]),
                view,
                pixels: 200,
                extent: Some([-2.0, 2.0, -2.0, 2.0]),
                ..Params::default()
            },
        )
        .unwrap();
        let (mut sx, mut sy, mut s) = (0.0, 0.0, 0.0);
        for (k, v) in img.values.iter().enumerate() {
            sx += v * (img.x0 + ((k % img.nx) as f64 + 0.5) * img.dx);
            sy += v * (img.y0 + ((k / img.nx) as f64 + 0.5) * img.dx);
            s += v;
        }
        (sx / s, sy / s)
    };
    let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-3 && (a.1 - b.1).abs() < 1e-3;
    assert!(close(at(View::Face), (1.0, 0.0)));
    // Edge-on: (x, z).
    assert!(close(at(View::Edge), (1.0, 0.5)));
    // 90° about z: (x, y) -> (-y, x).
    assert!(close(at(View::Rotated([0.0, 0.0, 90.0])), (0.0, 1.0)));
    // 90° about y: (x, y, z) -> (z, y, -x).
    assert!(close(at(View::Rotated([0.0, 90.0, 0.0])), (0.5, 0.0)));
    assert_eq!("edge".parse::<View>().unwrap(), View::Edge);
    assert!("1,2".parse::<View>().is_err());
}

/// The slice of one unit-mass particle at depth `dz`, against a
/// brute-force sum of W over each pixel at that plane.
#[test]
fn slice_pixels_hold_the_cross_section_of_the_kernel() {
    let w = CubicSpline::three_d();
    let grid = Grid {
        x0: 0.0,
        y0: 0.0,
        dx: 1.0,
        nx: 16,
        ny: 16,
    };
    for (h, dz) in [(0.2, 0.1), (0.4, 0.5), (3.0, 1.0), (3.0, 5.0)] {
        let (x, y) = (8.31, 7.62);
        let img = deposit::deposit(
            &grid,
            &Particles {
                x: &[x],
                y: &[y],
                z: &[dz],
                h: &[h],
                w: [&[1.0]],
            },
            Kernel::Slice(0.0),
        );
        // Cells of h/40 or smaller that partition the pixels, over the
        // support only.
        let k = (40.0 / h).ceil() as usize;
        let d = 1.0 / k as f64;
        let cells = |a: f64| {
            let lo = ((a - 2.0 * h) / d).floor().max(0.0) as usize;
            lo..((a + 2.0 * h) / d).ceil().min(16.0 * k as f64) as usize
        };
        let mut b = vec![0.0; 256];
        for cy in cells(y) {
            let yc = (cy as f64 + 0.5) * d;
            for cx in cells(x) {
                let xc = (cx as f64 + 0.5) * d;
                let r = ((xc - x).powi(2) + (yc - y).powi(2) + dz * dz).sqrt();
                b[(cy / k) * 16 + cx / k] += w.w(r, h) * d * d;
            }
        }
        let max = b.iter().copied().fold(0.0, f64::max);
        if dz >= 2.0 * h {
            assert!(img.iter().all(|v| *v == 0.0));
            continue;
        }
        for (a, b) in img.iter().zip(&b) {
            assert!(
                (a - b).abs() < 2e-3 * max,
                "h = {h}, dz = {dz}: {a} against {b}"
            );
        }
    }
}

#[test]
fn the_phantom_fixture_face_on_matches_numpy() {
    // fixtures/render/render_face_on.json: the same projection evaluated by
    // numpy alone (fixtures/render/make_expected.py, run once, committed).
    // Agreement to 2e-5 of the peak pixel, and 5e-4 of each pixel above a
    // hundredth of the peak (measured: 1.9e-6 and 5.1e-5).
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let expected: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("fixtures/render/render_face_on.json")).unwrap(),
    )
    .unwrap();
    let snap = discdiag_analysis::io::read(
        &root.join("fixtures/phantom/disc20k_00000"),
        &Default::default(),
    )
    .unwrap();
    let ext: Vec<f64> = expected["extent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let img = render::render(
        &snap,
        &Params {
            centre: Centre::Point([0.0; 3]),
            pixels: expected["nx"].as_u64().unwrap() as usize,
            extent: Some([ext[0], ext[1], ext[2], ext[3]]),
            ..Params::default()
        },
    )
    .unwrap();
    let want: Vec<f64> = expected["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(img.values.len(), want.len());
    let peak = want.iter().copied().fold(0.0, f64::max);
    for (k, (a, b)) in img.values.iter().zip(&want).enumerate() {
        assert!((a - b).abs() < 2e-5 * peak, "pixel {k}: {a} against {b}");
        if *b > 1e-2 * peak {
            assert!((a - b).abs() < 5e-4 * b, "pixel {k}: {a} against {b}");
        }
    }
    let mass = expected["mass_in_image"].as_f64().unwrap();
    assert!((img.mass() - mass).abs() < 1e-6 * mass);
}

#[test]
fn an_image_no_kernel_reaches_is_refused_and_far_extents_keep_the_mass() {
    // One particle at the origin, h = 0.1: its kernel reaches 0.2.
    let c = Columns {
        x: vec![0.0],
        y: vec![0.0],
        z: vec![0.0],
        h: vec![0.1],
        m: vec![1.0],
        rho: Some(vec![1.0]),
        ..Columns::default()
    };
    let snap = Snapshot::from_columns(c, Meta::default()).unwrap();
    let at = |extent: [f64; 4], mode: Mode| {
        render::render(
            &snap,
            &Params {
                centre: Centre::Point([0.0; 3]),
                pixels: 64,
                extent: Some(extent),
                mode,
                ..Params::default()
            },
        )
    };
    let img = at([0.19, 1.0, -1.0, 1.0], Mode::Column).unwrap();
    assert!(img.mass() > 0.0);
    // (The grid's pixels cover the extent asked: 24 of 1/32 from 0.25.)
    let refused = |r: discdiag_analysis::Result<render::Image>| match r {
        Ok(_) => panic!("an image was made"),
        Err(e) => e.to_string(),
    };
    let e = refused(at([0.25, 1.0, -1.0, 1.0], Mode::Column));
    assert!(
        e.contains("no particle's kernel reaches the extent x 0.2500"),
        "{e}"
    );
    let square = [-1.0, 1.0, -1.0, 1.0];
    let slice = |z| Mode::Slice {
        z,
        normalised: true,
    };
    let img = at(square, slice(0.19)).unwrap();
    assert!(img.values.iter().any(|v| v.is_finite()));
    let e = refused(at(square, slice(0.21)));
    assert!(
        e.contains("reaches the slice z' = 0.2100") && e.contains("span z' = -0.2000 .. 0.2000"),
        "{e}"
    );
    // f64 places a particle 1e11 from the origin to 1.5e-5, 1.5e-4 of h:
    // the whole mass lands in the image; at 1e13 it is refused.
    let img = at([-1e11, 1e11, -1e11, 1e11], Mode::Column).unwrap();
    assert!((img.mass() - 1.0).abs() < 1e-9, "{}", img.mass());
    let e = refused(at([-1e13, 1e13, -1e13, 1e13], Mode::Column));
    assert!(e.contains("give a smaller extent"), "{e}");
}
