//! End-to-end tests of `discdiag render` on the shared Phantom fixture: the
//! figure, the array and the table it writes, and its one-line errors.

mod common;

use common::{assert_clear_error, discdiag, fixture, ok};

/// The values of a float64 `.npy` file and its shape, read by hand from
/// the format's header.
fn npy(path: &std::path::Path) -> (Vec<usize>, Vec<f64>) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
    let len = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!((10 + len) % 64, 0, "header not padded to 64 bytes");
    let header = std::str::from_utf8(&b[10..10 + len]).unwrap();
    assert!(header.contains("'descr': '<f8'") && header.contains("'fortran_order': False"));
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap()
        .split(',')
        .filter_map(|v| v.trim().parse().ok())
        .collect();
    let values = b[10 + len..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    (shape, values)
}

#[test]
fn render_writes_a_figure_an_array_and_a_table() {
    let dir = tempfile::tempdir().unwrap();
    let snap = fixture("phantom/disc20k_00000");
    let (png, arr, table) = (
        dir.path().join("sigma.png"),
        dir.path().join("sigma.npy"),
        dir.path().join("sigma.csv"),
    );
    let out = ok(&discdiag(&[
        "render",
        snap.to_str().unwrap(),
        "--pixels",
        "64",
        "--log",
        "--physical",
        "-o",
        png.to_str().unwrap(),
        "-o",
        arr.to_str().unwrap(),
        "-o",
        table.to_str().unwrap(),
    ]));
    assert!(out.contains("64 x 64 pixels"), "{out}");
    // The default extent holds every kernel: the image holds the fixture's
    // 20000 x 5e-7 of mass (fixtures/phantom/truth.json) to 1e-6.
    let (shape, values) = npy(&arr);
    assert_eq!(shape, [64, 64]);
    let (head, rows) = common::csv(&table);
    assert_eq!(head, ["x", "y", "value"]);
    assert_eq!(rows.len(), 64 * 64);
    let dx = rows[1][0] - rows[0][0];
    let mass: f64 = values.iter().sum::<f64>() * dx * dx;
    assert!((mass - 0.01).abs() < 1e-8, "{mass}");
    for (r, v) in rows.iter().zip(&values) {
        assert_eq!(r[2], *v);
    }
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let reader = decoder.read_info().unwrap();
    assert!(reader.info().width > 600 && reader.info().height > 600);
}

#[test]
fn render_edge_on_slices_and_means() {
    let dir = tempfile::tempdir().unwrap();
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    let svg = dir.path().join("vphi.svg");
    ok(&discdiag(&[
        "render",
        s,
        "--view",
        "edge",
        "--quantity",
        "vphi",
        "--pixels",
        "48",
        "-o",
        svg.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("<image") && text.contains("edge-on"),
        "no embedded image"
    );
    let arr = dir.path().join("slice.npy");
    ok(&discdiag(&[
        "render",
        s,
        "--slice",
        "z=0",
        "--normalise",
        "--view",
        "30,0,0",
        "--pixels",
        "32",
        "-o",
        arr.to_str().unwrap(),
    ]));
    let (shape, values) = npy(&arr);
    assert_eq!(shape[1], 32);
    assert!(values.iter().any(|v| v.is_finite() && *v > 0.0));
    let bad = discdiag(&[
        "render",
        s,
        "--view",
        "sideways",
        "-o",
        arr.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    let bad = discdiag(&[
        "render",
        s,
        "-o",
        dir.path().join("x.tiff").to_str().unwrap(),
    ]);
    assert_clear_error(&bad, "x.tiff: cannot tell the output format");
    // A bad output among good ones is refused before any is written.
    let first = dir.path().join("first.npy");
    let bad = discdiag(&[
        "render",
        s,
        "-o",
        first.to_str().unwrap(),
        "-o",
        dir.path().join("x.tiff").to_str().unwrap(),
    ]);
    assert_clear_error(&bad, "x.tiff: cannot tell the output format");
    assert!(
        !first.exists(),
        "first.npy was written before the bad output"
    );
    let bad = discdiag(&[
        "render",
        s,
        "--quantity",
        "vR/0",
        "-o",
        arr.to_str().unwrap(),
    ]);
    assert_clear_error(&bad, "is not finite");
}
