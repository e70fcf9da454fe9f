//! Phantom's conventions applied on reading (accreted particles, sinks,
//! particle types, small dumps, EOS), on dumps written with the crate's
//! Phantom writer in Phantom's layout, against values worked out by hand.

use discdiag_analysis::io::phantom_dump::{
    ArrayData, ByteOrder, DataType, HeaderEntry, HeaderValues,
};
use discdiag_analysis::io::phantom_write::{
    ArraySpec, BlockSpec, DumpSpec, GFORTRAN_MAX_SUBRECORD, write_dump,
};
use discdiag_analysis::io::{self, ReadOptions};
use discdiag_analysis::meta::RadiusGeometry;

fn int(tag: &str, v: &[i64], dt: DataType) -> Vec<HeaderEntry> {
    v.iter()
        .map(|&x| HeaderEntry {
            data_type: dt,
            tag: tag.into(),
            values: HeaderValues::Int(vec![x]),
        })
        .collect()
}

fn real(tag: &str, v: &[f64]) -> Vec<HeaderEntry> {
    v.iter()
        .map(|&x| HeaderEntry {
            data_type: DataType::DefaultReal,
            tag: tag.into(),
            values: HeaderValues::Real(vec![x]),
        })
        .collect()
}

/// A dump of 4 particles, 2 gas (itype 1) and 2 dust (itype 2), the last
/// accreted (h < 0), with one sink at the origin: full (f64) or small (f32).
fn dump(full: bool) -> Vec<u8> {
    let real_bytes = if full { 8 } else { 4 };
    let reals = |v: Vec<f64>| {
        if full {
            ArrayData::F8(v)
        } else {
            ArrayData::F4(v.into_iter().map(|x| x as f32).collect())
        }
    };
    let mut header = Vec::new();
    header.extend(int("nparttot", &[4], DataType::DefaultInt));
    header.extend(int(
        "npartoftype",
        &[2, 2, 0, 0, 0, 0, 0, 0],
        DataType::DefaultInt,
    ));
    header.extend(int("nblocks", &[1], DataType::DefaultInt));
    header.extend(int("nptmass", &[1], DataType::DefaultInt));
    header.extend(int("ieos", &[3], DataType::Int4));
    header.extend(real("RK2", &[0.00375]));
    header.extend(real("qfacdisc", &[0.25]));
    header.extend(real("time", &[2.5]));
    header.extend(real("hfact", &[1.25]));
    header.extend(real("alpha", &[0.5]));
    header.extend(real(
        "massoftype",
        &[1e-3, 4e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    header.push(HeaderEntry {
        data_type: DataType::Real8,
        tag: "udist".into(),
        values: HeaderValues::Real(vec![1.496e15]),
    });
    let mut gas = vec![
        ArraySpec::new("itype", DataType::Int1, ArrayData::I1(vec![1, 2, 1, 2])),
        ArraySpec::new(
            "x",
            DataType::DefaultReal,
            reals(vec![1.0, 0.0, -2.0, 0.05]),
        ),
        ArraySpec::new("y", DataType::DefaultReal, reals(vec![0.0, 1.5, 0.0, 0.0])),
        ArraySpec::new("z", DataType::DefaultReal, reals(vec![0.0, 0.1, -0.1, 0.0])),
        ArraySpec::new(
            "h",
            DataType::Real4,
            ArrayData::F4(vec![0.5, 0.25, 1.0, -0.125]),
        ),
    ];
    if full {
        gas.push(ArraySpec::new(
            "iorig",
            DataType::Int8,
            ArrayData::I8(vec![11, 12, 13, 14]),
        ));
        for (tag, v) in [
            ("vx", vec![0.0, -0.8, 0.0, 0.0]),
            ("vy", vec![1.0, 0.0, -0.7, 4.0]),
            ("vz", vec![0.0, 0.0, 0.0, 0.5]),
        ] {
            gas.push(ArraySpec::new(tag, DataType::DefaultReal, ArrayData::F8(v)));
        }
    }
    let mut sink: Vec<ArraySpec> = ["x", "y", "z", "m", "h", "hsoft"]
        .iter()
        .zip([0.0, 0.0, 0.0, 0.98, 0.1, 0.05])
        .map(|(t, v)| ArraySpec::new(t, DataType::DefaultReal, reals(vec![v])))
        .collect();
    if full {
        sink.push(ArraySpec::new(
            "vx",
            DataType::DefaultReal,
            ArrayData::F8(vec![1e-4]),
        ));
    }
    let spec = DumpSpec {
        byte_order: ByteOrder::Big,
        real_bytes,
        int_bytes: 4,
        version: 1,
        file_id: format!(
            "{}T:Phantom:test: (hydro+dust)",
            if full { 'F' } else { 'S' }
        ),
        header,
        domains: vec![vec![
            BlockSpec { n: 4, arrays: gas },
            BlockSpec { n: 1, arrays: sink },
        ]],
        max_subrecord: GFORTRAN_MAX_SUBRECORD,
    };
    let mut bytes = Vec::new();
    write_dump(&spec, &mut bytes).unwrap();
    bytes
}

#[test]
fn accreted_particles_sinks_types_and_eos() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dump_00010");
    std::fs::write(&path, dump(true)).unwrap();
    let s = io::read(&path, &ReadOptions::default()).unwrap();
    // The accreted particle (h < 0) is not gas.
    assert_eq!(s.len(), 3);
    assert_eq!(s.ids().unwrap(), [11, 12, 13]);
    assert_eq!(s.itypes().unwrap(), [1, 2, 1]);
    assert_eq!(s.f64s("m").unwrap(), [1e-3, 4e-3, 1e-3]);
    assert_eq!(s.f64s("h").unwrap(), [0.5, 0.25, 1.0]);
    // rho = m (hfact / h)^3.
    let rho = s.f64s("rho").unwrap();
    for (i, (m, h)) in [(1e-3, 0.5), (4e-3, 0.25), (1e-3, 1.0)].iter().enumerate() {
        let want: f64 = m * (1.25f64 / h).powi(3);
        assert!((rho[i] - want).abs() < 1e-15 * want, "rho {i}");
    }
    let m = &s.meta;
    assert_eq!(m.time, 2.5);
    // Accreted: one dust particle of mass 4e-3 at (0.05, 0, 0) with v = (0, 4, 0.5).
    assert_eq!(m.accreted.count, 1);
    assert_eq!(m.accreted.mass, 4e-3);
    assert_eq!(m.accreted.momentum, [0.0, 4e-3 * 4.0, 4e-3 * 0.5]);
    let l = m.accreted.angular_momentum;
    assert_eq!(l[0], 0.0);
    assert!((l[1] - (-0.05 * 4e-3 * 0.5)).abs() < 1e-18);
    assert!((l[2] - 0.05 * 4e-3 * 4.0).abs() < 1e-18);
    // The sink is the star.
    assert_eq!(m.sinks.len(), 1);
    assert_eq!(m.m_star, Some(0.98));
    assert_eq!(
        (m.sinks[0].h_acc, m.sinks[0].h_soft, m.sinks[0].vel[0]),
        (0.1, 0.05, 1e-4)
    );
    // ieos 3: c_s^2 = (2/3) RK2 r^(-2 qfacdisc) in the spherical r.
    let eos = m.eos.unwrap();
    assert!((eos.cs0() - 0.05).abs() < 1e-15);
    assert_eq!((eos.q(), eos.geometry()), (0.5, RadiusGeometry::Spherical));
    assert_eq!(m.av.as_ref().unwrap().alpha, 0.5);
    assert_eq!(m.parameters["nptmass"], "1");
}

#[test]
fn small_dumps_have_positions_and_h_only() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dump_00011");
    std::fs::write(&path, dump(false)).unwrap();
    let s = io::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(s.column_names(), ["x", "y", "z", "m", "h", "rho", "itype"]);
    assert_eq!(s.f64s("y").unwrap(), [0.0, 1.5, 0.0]);
    // float32 values widen exactly; 0.1 does not survive float32.
    assert_eq!(s.f64s("z").unwrap()[1], f64::from(0.1f32));
    assert_eq!(s.meta.accreted.count, 1);
    assert_eq!(
        s.meta.accreted.momentum, [0.0; 3],
        "no velocities in a small dump"
    );
    assert_eq!(s.meta.m_star, Some(f64::from(0.98f32)));
    assert!(s.ids().is_err());
}
