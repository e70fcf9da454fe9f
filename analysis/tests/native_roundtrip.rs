//! Property test: any valid snapshot survives a native HDF5 write and read
//! bit for bit, columns and meta alike, compressed or not.

use discdiag_analysis::io::{self, ReadOptions, WriteOptions};
use discdiag_analysis::meta::{
    Accreted, LocallyIsothermal, Meta, RadiusGeometry, Sink, SourceFormat, Units, Viscosity,
};
use discdiag_analysis::{Columns, Snapshot};
use proptest::prelude::*;
use proptest::test_runner::Config;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6..1e6f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(5e-324)
    ]
}

fn positive() -> impl Strategy<Value = f64> {
    prop_oneof![1e-12..1e3f64, Just(f64::MIN_POSITIVE), Just(f64::MAX)]
}

fn non_negative() -> impl Strategy<Value = f64> {
    prop_oneof![0.0..1e6f64, Just(0.0), Just(5e-324), Just(f64::MAX)]
}

fn triple(n: usize) -> impl Strategy<Value = Option<[Vec<f64>; 3]>> {
    proptest::option::of(
        (
            prop::collection::vec(finite(), n),
            prop::collection::vec(finite(), n),
            prop::collection::vec(finite(), n),
        )
            .prop_map(|(a, b, c)| [a, b, c]),
    )
}

fn columns() -> impl Strategy<Value = Columns> {
    (0usize..300).prop_flat_map(|n| {
        (
            proptest::option::of(prop::collection::vec(any::<u64>(), n)),
            (
                prop::collection::vec(finite(), n),
                prop::collection::vec(finite(), n),
                prop::collection::vec(finite(), n),
            ),
            triple(n),
            (
                // Masses of their own, or one for all.
                prop_oneof![
                    prop::collection::vec(positive(), n),
                    positive().prop_map(move |m| vec![m; n]),
                ],
                prop::collection::vec(positive(), n),
            ),
            proptest::option::of(prop::collection::vec(positive(), n)),
            triple(n),
            proptest::option::of(prop::collection::vec(any::<i8>(), n)),
        )
            .prop_map(|(id, (x, y, z), v, (m, h), rho, a, itype)| Columns {
                id,
                x,
                y,
                z,
                v,
                m,
                h,
                rho,
                a,
                itype,
            })
    })
}

fn meta() -> impl Strategy<Value = Meta> {
    (
        finite(),
        proptest::option::of((positive(), positive(), positive())),
        proptest::option::of((positive(), finite(), any::<bool>())),
        proptest::option::of((
            any::<bool>(),
            non_negative(),
            proptest::option::of(non_negative()),
        )),
        (any::<u64>(), non_negative(), [finite(), finite(), finite()]),
        prop::collection::vec(
            (
                prop::collection::vec(finite(), 6),
                positive(),
                non_negative(),
                non_negative(),
            ),
            0..3,
        ),
        "[a-zA-Z0-9 :()+/_.-]{0,80}",
        proptest::option::of(positive()),
        prop::collection::btree_map("[a-z_]{1,12}", "[ -~]{0,20}", 0..5),
    )
        .prop_map(
            |(time, units, eos, av, (count, mass, mom), sinks, provenance, m_star, parameters)| {
                Meta {
                    time,
                    units: units.map(|(udist, umass, utime)| Units {
                        udist,
                        umass,
                        utime,
                    }),
                    g: 1.0,
                    m_star,
                    eos: eos.map(|(cs0, q, cyl)| {
                        let radius = if cyl {
                            RadiusGeometry::Cylindrical
                        } else {
                            RadiusGeometry::Spherical
                        };
                        LocallyIsothermal::unfloored(cs0, q.abs(), radius).unwrap()
                    }),
                    av: av.map(|(mg, alpha, beta)| Viscosity {
                        kind: if mg { "mg83" } else { "mu96" }.into(),
                        alpha,
                        beta,
                    }),
                    hfact: Some(1.14),
                    accreted: Accreted {
                        count,
                        mass,
                        momentum: mom,
                        angular_momentum: [mom[2], mom[0], mom[1]],
                    },
                    sinks: sinks
                        .into_iter()
                        .map(|(s, m, h_acc, h_soft)| Sink {
                            pos: [s[0], s[1], s[2]],
                            vel: [s[3], s[4], s[5]],
                            m,
                            h_acc,
                            h_soft,
                        })
                        .collect(),
                    source_format: SourceFormat::Memory,
                    provenance,
                    parameters,
                }
            },
        )
}

fn bits(s: &Snapshot, c: &str) -> Vec<u64> {
    s.f64s(c).unwrap().iter().map(|v| v.to_bits()).collect()
}

proptest! {
    #![proptest_config(Config { cases: 48, failure_persistence: None, ..Config::default() })]

    #[test]
    fn native_round_trip_is_bit_exact(cols in columns(), meta in meta(), compress in proptest::option::of(1u8..=9)) {
        let snap = Snapshot::from_columns(cols, meta).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.h5");
        io::write(&path, &snap, &WriteOptions { compression: compress }).unwrap();
        let back = io::read(&path, &ReadOptions::default()).unwrap();
        prop_assert_eq!(back.column_names(), snap.column_names());
        for c in snap.column_names() {
            match c.as_str() {
                "id" => prop_assert_eq!(back.ids().unwrap(), snap.ids().unwrap()),
                "itype" => prop_assert_eq!(back.itypes(), snap.itypes()),
                _ => prop_assert_eq!(bits(&back, &c), bits(&snap, &c)),
            }
        }
        prop_assert_eq!(format!("{:?}", back.meta), format!("{:?}", snap.meta));
        // Found by the reader piece by piece, against scans of the columns.
        prop_assert_eq!(back.h_range(), snap.h_range());
        prop_assert_eq!(back.common_mass(), snap.common_mass());
    }
}
