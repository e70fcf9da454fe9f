"""Snapshots: reading, the Arrow exports (checked by buffer address, so no
copy is made) and `from_arrow` of foreign tables."""

import sys

import numpy as np
import pandas as pd
import polars as pl
import pyarrow as pa
import pytest

import discdiag
from conftest import PHANTOM

FLOATS = ["x", "y", "z", "vx", "vy", "vz", "m", "h", "rho"]


def test_read_gives_the_fixture_and_its_numpy_sums(phantom, truth):
    assert phantom.n == len(phantom) == truth["n"]
    assert phantom.time == 0.0
    assert phantom.columns == ["id"] + FLOATS
    assert phantom.path == PHANTOM
    meta = phantom.meta
    assert meta["source_format"] == "phantom"
    # Phantom's c_s = cs0 (r / r0)^-q about r0 = 1, with no floor: r_min is
    # the smallest normal double.
    assert meta["eos"] == {
        "cs0": 0.05,
        "q": 0.75,
        "r0": 1.0,
        "r_min": sys.float_info.min,
        "radius": "spherical",
    }
    t = pa.table(phantom)
    # Sums of the exported columns against numpy's on the file's arrays
    # (fixtures/make_fixtures.py): h exactly as stored, rho = m (hfact/h)^3.
    assert np.sum(t["h"].to_numpy()) == pytest.approx(truth["sum_h"], rel=1e-12)
    assert np.sum(t["rho"].to_numpy()) == pytest.approx(truth["sum_rho"], rel=1e-12)
    assert t["m"].to_numpy().sum() == pytest.approx(truth["total_mass"], rel=1e-12)
    for end, row in (("first", 0), ("last", -1)):
        for c in ("x", "y", "z", "vx", "h", "id"):
            assert t[c][row].as_py() == truth[end][c]


def test_columns_are_read_on_request(truth):
    s = discdiag.read(PHANTOM, columns=["vx"])
    assert s.columns == ["x", "y", "z", "vx", "vy", "vz", "m", "h"]
    assert s.n == truth["n"]
    # One name for one column.
    assert discdiag.read(PHANTOM, columns="vx").columns == s.columns


def test_pyarrow_polars_numpy_share_the_snapshot_buffers(phantom):
    table = pa.table(phantom)
    batch = pa.record_batch(phantom)  # through __arrow_c_array__
    frame = pl.DataFrame(phantom)
    assert table.schema.metadata[b"discdiag.meta"]
    for c in FLOATS + ["id"]:
        address = phantom.buffer_address(c)
        assert table[c].chunk(0).buffers()[1].address == address, c
        assert batch[c].buffers()[1].address == address, c
        values = frame[c].to_numpy(allow_copy=False)
        assert values.__array_interface__["data"][0] == address, c
        assert table[c].to_numpy().__array_interface__["data"][0] == address, c
    assert phantom.to_arrow()["x"].chunk(0).buffers()[1].address == phantom.buffer_address("x")
    # polars.from_arrow makes a Series of structs of any capsule object (its
    # rule); of the pyarrow table it makes the frame, still without a copy.
    via_table = pl.from_arrow(phantom.to_arrow())
    assert via_table["h"].to_numpy(allow_copy=False).__array_interface__["data"][0] == phantom.buffer_address("h")
    assert pl.from_arrow(phantom).struct.unnest().equals(frame)
    assert phantom.to_polars().equals(frame)


def test_to_pandas_holds_the_same_values(phantom):
    df = phantom.to_pandas()
    assert list(df.columns) == phantom.columns
    np.testing.assert_array_equal(df["x"].to_numpy(), pa.table(phantom)["x"].to_numpy())


def test_from_arrow_of_a_snapshot_table_is_the_snapshot_without_a_copy(phantom):
    for table in (pa.table(phantom), pa.record_batch(phantom)):
        s = discdiag.from_arrow(table)
        assert s.meta == phantom.meta  # from the schema's discdiag.meta
        assert s.columns == phantom.columns
        assert s.buffer_address("x") == phantom.buffer_address("x")
    s = discdiag.from_arrow(pa.table(phantom), meta={"time": 2.5})
    assert s.time == 2.5 and s.meta["eos"] == phantom.meta["eos"]
    # polars keeps no schema metadata: the meta is given again.
    s = discdiag.from_arrow(pl.DataFrame(phantom), meta=phantom.meta)
    assert s.meta == phantom.meta
    assert s.buffer_address("h") == phantom.buffer_address("h")


def test_a_sarracen_like_pandas_frame_round_trips(phantom):
    """sarracen's read_phantom gives a DataFrame of x y z h vx vy vz (float)
    plus other columns, and keeps the common particle mass in
    params['mass']: through pyarrow it makes the same snapshot and the same
    Sigma(R) as the file."""
    t = pa.table(phantom)
    df = pd.DataFrame({c: t[c].to_numpy() for c in ("x", "y", "z", "h", "vx", "vy", "vz")})
    df["divv"] = 0.0  # not a snapshot column: left out
    params = {"mass": t["m"][0].as_py()}
    meta = {"m_star": 1.0, "eos": phantom.meta["eos"], "hfact": 1.14}
    s = discdiag.from_arrow(pa.Table.from_pandas(df), meta=meta, mass=params["mass"])
    assert s.columns == ["x", "y", "z", "vx", "vy", "vz", "m", "h"]
    assert s.meta["eos"] == phantom.meta["eos"] and s.meta["source_format"] == "arrow"
    back = pa.table(s).to_pandas()
    pd.testing.assert_frame_equal(back[df.columns[:-1]], df[df.columns[:-1]])
    want = discdiag.sigma(phantom, rmin=0.5, rmax=2.0, bins=6)
    assert discdiag.sigma(s, rmin=0.5, rmax=2.0, bins=6).equals(want)
    # A pandas frame offers __arrow_c_stream__ itself.
    df["m"] = params["mass"]
    assert discdiag.from_arrow(df.drop(columns="divv")).n == phantom.n


def test_from_arrow_refuses_what_is_not_a_snapshot(phantom):
    t = pa.table(phantom)
    with pytest.raises(ValueError, match="the snapshot has no column `h`"):
        discdiag.from_arrow(t.drop_columns(["h"]))
    with pytest.raises(ValueError, match="column `x` has type Utf8, not a number"):
        discdiag.from_arrow(t.set_column(1, "x", pa.array(["a"] * t.num_rows)))
    bad = t["y"].to_numpy().copy()
    bad[7] = np.nan
    with pytest.raises(ValueError, match="column `y`: particle 7 has the non-finite value NaN"):
        discdiag.from_arrow(t.set_column(2, "y", pa.array(bad)))
    with pytest.raises(ValueError, match="meta: Out of range float values are not JSON compliant"):
        discdiag.from_arrow(t, meta={"time": float("nan")})
    with pytest.raises(ValueError, match="meta: unknown key `tiem`"):
        discdiag.from_arrow(t, meta={"tiem": 1.0})
    with pytest.raises(ValueError, match=r"header: G \(must be positive\) is -1"):
        discdiag.from_arrow(t, meta={"g": -1.0})
    with pytest.raises(ValueError, match="the table has a mass column"):
        discdiag.from_arrow(t, mass=1.0)
    with pytest.raises(TypeError, match="not an Arrow table"):
        discdiag.from_arrow(42)
    # Two columns for one: which holds the masses is not ours to guess.
    with pytest.raises(ValueError, match=r"\(`m`\) and .* \(`mass`\) both stand for the column `m`"):
        discdiag.from_arrow(t.append_column("mass", t["m"]))
    # As read() refuses a file with no particles.
    with pytest.raises(ValueError, match="^from_arrow: the table holds no particles$"):
        discdiag.from_arrow(t.slice(0, 0))


def test_compressed_files_of_pyarrow_and_polars_are_read(tmp_path, phantom):
    # Feather as pyarrow and pandas write it (lz4), Parquet as polars does (zstd).
    import pyarrow.feather as feather

    t = pa.table(phantom)
    feather.write_feather(t, tmp_path / "a.feather")
    pl.from_arrow(t).write_parquet(tmp_path / "b.parquet")
    for path in (tmp_path / "a.feather", tmp_path / "b.parquet"):
        got = pa.table(discdiag.read(path))
        assert got["x"] == t["x"] and got["m"] == t["m"], path


def test_a_box_centred_table_needs_its_centre(phantom):
    # The fixture's disc moved to (5, 5, 5), as a simulation box holds it:
    # measured about the origin it would be a ring, so the default centre
    # is refused; about (5, 5, 5) Sigma is the unmoved disc's.
    t = pa.table(phantom)
    moved = t
    for c in "xyz":
        moved = moved.set_column(moved.column_names.index(c), c, pa.array(t[c].to_numpy() + 5.0))
    s = discdiag.from_arrow(moved.replace_schema_metadata(None), meta={"eos": phantom.meta["eos"]})
    with pytest.raises(ValueError, match=r"centre of mass is at \(5.0000, 5.0000, 5.0000\).*\(centre=\)"):
        discdiag.sigma(s)
    got = discdiag.sigma(s, centre=(5.0, 5.0, 5.0), rmin=0.5, rmax=2.0, bins=6)
    want = discdiag.sigma(phantom, rmin=0.5, rmax=2.0, bins=6)
    np.testing.assert_allclose(got["sigma"].to_numpy(), want["sigma"].to_numpy(), rtol=1e-9)
