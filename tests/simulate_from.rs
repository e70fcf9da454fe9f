//! End-to-end tests of `discdiag simulate --from` (a run from the
//! particles of a Phantom dump) and `--relax` (a disc relaxed before
//! t = 0).

mod common;

use common::{assert_clear_error, discdiag, fixture, ok};

use std::collections::HashMap;
use std::path::Path;

use discdiag_analysis::Snapshot;
use discdiag_analysis::io::{self, ReadOptions};

fn read(path: &Path) -> Snapshot {
    io::read(path, &ReadOptions::default()).unwrap()
}

/// A number of the Phantom header, by its tag.
fn header(snap: &Snapshot, tag: &str) -> f64 {
    snap.meta.parameters[tag].parse().unwrap()
}

/// Per particle id: position, velocity and mass.
fn by_id(snap: &Snapshot) -> HashMap<u64, [f64; 7]> {
    let c = ["x", "y", "z", "vx", "vy", "vz", "m"].map(|c| snap.f64s(c).unwrap());
    snap.ids()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, &id)| (id, c.map(|col| col[i])))
        .collect()
}

/// Total mass, linear and angular momentum of the gas plus the accreted.
fn totals(snap: &Snapshot) -> (f64, [f64; 3], [f64; 3]) {
    let acc = &snap.meta.accreted;
    let (mut m, mut p, mut l) = (acc.mass, acc.momentum, acc.angular_momentum);
    for [x, y, z, vx, vy, vz, mi] in by_id(snap).into_values() {
        m += mi;
        let (r, v) = ([x, y, z], [vx, vy, vz]);
        for a in 0..3 {
            p[a] += mi * v[a];
            let (b, c) = ((a + 1) % 3, (a + 2) % 3);
            l[a] += mi * (r[b] * v[c] - r[c] * v[b]);
        }
    }
    (m, p, l)
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|c| c * c).sum::<f64>().sqrt()
}

#[test]
fn a_run_from_the_phantom_dump_keeps_its_particles_and_conserved_totals() {
    let dump_path = fixture("phantom/disc20k_00000");
    let dump = read(&dump_path);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let src = dump_path.to_str().unwrap();
    // Phantom's header names its own viscosity, which the simulator does
    // not implement, and records no accretion radius.
    assert_clear_error(
        &discdiag(&[
            "simulate",
            "--from",
            src,
            "--accretion-radius",
            "0.1",
            "-o",
            d,
        ]),
        "not one the simulator implements: give its scheme, mg83 or mu96 (--av)",
    );
    assert_clear_error(
        &discdiag(&["simulate", "--from", src, "--av", "mg83", "-o", d]),
        "the header records no accretion radius: give it, or 0 for none (--accretion-radius)",
    );
    assert_clear_error(
        &discdiag(&["simulate", "--from", src, "--n", "10", "-o", d]),
        "a run from a snapshot takes its particles: the number of particles cannot be given (--n)",
    );
    let given = |extra: &[&str]| {
        let mut args = vec!["simulate", "--from", src, "--av", "mg83"];
        args.extend(["--accretion-radius", "0.1", "-o", d]);
        args.extend(extra);
        discdiag(&args)
    };
    assert_clear_error(
        &given(&["--cs0=-1"]),
        "cs0 = -1 is invalid (must be positive) (--cs0)",
    );
    assert_clear_error(&given(&["--q=nan"]), "(--q)");
    assert_clear_error(
        &given(&["--q=1e300"]),
        "the temperature exponent q = 1e300 must be within 0 .. 10",
    );
    let d2 = dir.path().join("all");
    assert_clear_error(
        &discdiag(&[
            "simulate",
            "--from",
            src,
            "--av",
            "mg83",
            "--accretion-radius=1e300",
            "-o",
            d2.to_str().unwrap(),
        ]),
        "every particle lies inside the accretion radius 1e300: the run would accrete them all in its first step (--accretion-radius)",
    );
    assert!(!d2.exists());
    // A GADGET box holds its disc about the box's centre, (5, 5, 5) here,
    // away from the simulator's star at the origin.
    let gadget = fixture("gadget/disc2k_gadget.hdf5");
    assert_clear_error(
        &discdiag(&[
            "simulate",
            "--from",
            gadget.to_str().unwrap(),
            "--av",
            "mg83",
            "--accretion-radius",
            "0.1",
            "--cs0",
            "0.05",
            "--q",
            "0.75",
            "--eos-radius",
            "cylindrical",
            "--star-mass",
            "1",
            "-o",
            d,
        ]),
        "the particles' centre of mass is at (5.0000, 5.0000, 5.0000), 8.6603 from the star at the origin",
    );
    assert!(!dir.path().join("snap_00000.h5").exists());
    let tmax = 0.004;
    ok(&discdiag(&[
        "simulate",
        "--from",
        src,
        "--av",
        "mg83",
        "--accretion-radius",
        "0.1",
        "--tmax",
        &tmax.to_string(),
        "--dt-out",
        "0.002",
        "-o",
        d,
    ]));
    // t = 0 is the dump: the same particles, bit for bit.
    let first = read(&dir.path().join("snap_00000.h5"));
    assert_eq!(first.meta.time, 0.0);
    assert_eq!(by_id(&first), by_id(&dump));
    // The physics of the header (alpha = 1 of its viscosity, Phantom's
    // spherical-radius EOS with c_s0 = 0.05 and q = 0.75, the star of
    // iexternalforce = 1, hfact) with the scheme's beta = 2 and the flags.
    let p = &first.meta.parameters;
    for (k, v) in [
        ("av_kind", "mg83"),
        ("av_alpha", "1"),
        ("av_beta", "2"),
        ("eos_geometry", "spherical"),
        ("eos_q", "0.75"),
        ("star_mass", "1"),
        ("accretion_radius", "0.1"),
        ("eta", "1.14"),
        ("scene", "disc"),
    ] {
        assert_eq!(p[k], v, "{k}");
    }
    assert!((p["eos_cs0"].parse::<f64>().unwrap() - 0.05).abs() < 1e-12);
    assert_eq!(p["from"], src);
    assert_eq!(first.meta.units, dump.meta.units);

    // The conserved totals against Phantom's own values of the dump
    // (mtot_in, angtot_in, totmom_in: |L| and |P| at t = 0).
    let last = read(&dir.path().join("snap_00002.h5"));
    assert_eq!(last.meta.time, tmax);
    let (m0, p0, l0) = totals(&dump);
    let (m, p, l) = totals(&last);
    let mtot = header(&dump, "mtot_in");
    assert!((m0 - mtot).abs() <= 1e-12 * mtot, "{m0} {mtot}");
    // Nothing is lost or created: the mass to round-off.
    assert!((m - mtot).abs() <= 1e-12 * mtot, "{m} {mtot}");
    // Angular momentum: Phantom's |L| of the dump to 1e-9, ours kept to
    // 1e-8 over these steps (the 2e4 disc loses < 5e-5 by t = 2).
    let angtot = header(&dump, "angtot_in");
    assert!(
        (norm(l0) - angtot).abs() <= 1e-9 * angtot,
        "{l0:?} {angtot}"
    );
    let dl = norm([0, 1, 2].map(|a| l[a] - l0[a])) / angtot;
    assert!(dl < 1e-8, "|dL|/L = {dl:e}");
    // Linear momentum: Phantom's |P| of the dump; it changes only by the
    // fixed star's pull, sum_i m_i G M x_i / |x_i|^3 over time tmax
    // (Newton's, computed here; the star is softened over 0.1 h, a 1e-4
    // relative change at h / R = 0.03 that the 2 per cent allows).
    let totmom = header(&dump, "totmom_in");
    assert!((norm(p0) - totmom).abs() <= 1e-9 * totmom.max(1e-12) + 1e-15);
    let pull = {
        let mut f = [0.0; 3];
        for [x, y, z, _, _, _, mi] in by_id(&dump).into_values() {
            let r3 = (x * x + y * y + z * z).powf(1.5);
            for (a, c) in [x, y, z].into_iter().enumerate() {
                f[a] -= mi * c / r3;
            }
        }
        f
    };
    // The dump's momentum is zero to round-off, so the bound also allows
    // the round-off of the sum, 1e-14 of sum_i m_i |v_i|.
    let scale: f64 = by_id(&dump)
        .into_values()
        .map(|[.., vx, vy, vz, mi]| mi * norm([vx, vy, vz]))
        .sum();
    let dp = [0, 1, 2].map(|a| p[a] - p0[a] - pull[a] * tmax);
    assert!(
        norm(dp) <= 0.02 * norm(pull) * tmax + 1e-14 * scale,
        "dP - F t = {dp:?}, F t = {:e}",
        norm(pull) * tmax
    );
}

/// rms of v_R / c_s and v_z / c_s of a disc snapshot (c_s of Eq. 12 at
/// R = 1: c_s0 = 0.05, q = 3/4).
fn rms_meridional(snap: &Snapshot) -> (f64, f64) {
    let (mut sr, mut sz) = (0.0, 0.0);
    let p = by_id(snap);
    for [x, y, _, vx, vy, vz, _] in p.values() {
        let r = x.hypot(*y);
        let cs = 0.05 * r.powf(-0.375);
        let vr = (x * vx + y * vy) / r;
        sr += (vr / cs).powi(2);
        sz += (vz / cs).powi(2);
    }
    let n = p.len() as f64;
    ((sr / n).sqrt(), (sz / n).sqrt())
}

#[test]
fn relaxation_damps_the_meridional_motions_of_the_sampled_disc() {
    // The sampled disc starts on circular orbits (v_R = v_z = 0) out of
    // pressure equilibrium; integrated for half an orbit at R = 1 it
    // oscillates. The same half orbit with the relaxation's drag must
    // leave it with the rms v_R / c_s and v_z / c_s at least 1.4 times
    // smaller (N = 2000, seed 3).
    let half_orbit = std::f64::consts::PI.to_string();
    let run = |relax: Option<&str>, tmax: &str| {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().to_str().unwrap();
        let mut args = vec![
            "simulate", "--scene", "disc", "--n", "2000", "--seed", "3", "--tmax", tmax,
            "--dt-out", tmax, "-o", d,
        ];
        if let Some(o) = relax {
            args.extend(["--relax", o]);
        }
        ok(&discdiag(&args));
        let k = if relax.is_some() { 0 } else { 1 };
        read(&dir.path().join(format!("snap_{k:05}.h5")))
    };
    let plain = run(None, &half_orbit);
    let relaxed = run(Some("0.5"), "0.01");
    assert_eq!(relaxed.meta.time, 0.0);
    assert_eq!(relaxed.meta.parameters["relax_orbits"], "0.5");
    let (pr, pz) = rms_meridional(&plain);
    let (rr, rz) = rms_meridional(&relaxed);
    assert!(
        pr > 1.4 * rr && pz > 1.4 * rz,
        "without drag {pr} {pz}, with {rr} {rz}"
    );
    // No relaxation without a star to orbit.
    let dir = tempfile::tempdir().unwrap();
    assert_clear_error(
        &discdiag(&[
            "simulate",
            "--scene",
            "sod",
            "--relax",
            "1",
            "-o",
            dir.path().to_str().unwrap(),
        ]),
        "the relaxation damps the orbits about the star, and this run has none (--relax)",
    );
}

/// The physics of the shared Phantom disc that an ASCII copy of it lacks:
/// its AV scheme, accretion radius and equation of state.
const FIXTURE_PHYSICS: [&str; 10] = [
    "--av",
    "mg83",
    "--accretion-radius",
    "0.1",
    "--cs0",
    "0.05",
    "--q",
    "0.75",
    "--eos-radius",
    "spherical",
];

#[test]
fn a_run_from_an_ascii_file_reads_it_as_its_flags_say() {
    // The Phantom dump's first 3000 particles as a headerless ASCII file
    // with the columns in a non-canonical order: only --ascii-columns
    // names them, and the run's t = 0 must hold the file's numbers.
    let dump = read(&fixture("phantom/disc20k_00000"));
    let order = ["m", "h", "vx", "vy", "vz", "x", "y", "z"];
    let cols = order.map(|c| dump.f64s(c).unwrap());
    let ids = dump.ids().unwrap();
    let n = 3000;
    let text: String = (0..n)
        .map(|i| {
            let row: Vec<String> = cols.iter().map(|c| format!("{:e}", c[i])).collect();
            format!("{} {}\n", ids[i], row.join(" "))
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("particles.data");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("run");
    let (src, d) = (file.to_str().unwrap(), out.to_str().unwrap());
    let physics = ["--star-mass", "1", "--tmax", "0.002", "--dt-out", "0.002"];
    let with = |extra: &[&str]| {
        let mut args = vec!["simulate", "--from", src, "-o", d];
        args.extend(FIXTURE_PHYSICS);
        args.extend(physics);
        args.extend(extra);
        discdiag(&args)
    };
    // Without the names the reader takes the first line for a header of
    // unknown names, and says what it lacks.
    let err = assert_clear_error(&with(&[]), "particles.data");
    assert!(err.contains("--ascii-columns"), "{err}");
    // The format given is the one read: this file is not GADGET's HDF5.
    assert_clear_error(&with(&["--format", "gadget"]), "unable to open file");
    // The flags of the reader belong to --from.
    assert_clear_error(
        &discdiag(&["simulate", "--format", "ascii", "-o", d]),
        "give --from",
    );
    ok(&with(&[
        "--ascii-columns",
        &format!("id,{}", order.join(",")),
    ]));
    let first = read(&out.join("snap_00000.h5"));
    assert_eq!(first.len(), n);
    let mut want = by_id(&dump);
    want.retain(|id, _| ids[..n].contains(id));
    assert_eq!(by_id(&first), want);
    assert_eq!(read(&out.join("snap_00001.h5")).meta.time, 0.002);
}

/// A run whose first step cannot be taken (a star of 1e300 pulls the
/// particles to a step of zero) fails naming it, and leaves no directory
/// holding only the initial state it wrote: there is nothing to resume.
#[test]
fn a_run_that_cannot_take_its_first_step_leaves_no_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let ascii = fixture("ascii/disc2k.txt");
    let mut args = vec!["simulate", "--from", ascii.to_str().unwrap()];
    args.extend(FIXTURE_PHYSICS);
    args.extend([
        "--star-mass",
        "1e300",
        "--tmax",
        "0.1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_clear_error(&discdiag(&args), "step 0: particle");
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
