"""discdiag.simulate against `discdiag simulate` with the same parameters."""

from pathlib import Path

import pytest

import discdiag


def _snapshots(directory):
    return sorted(p.name for p in Path(directory).glob("snap_*.h5"))


def test_simulate_writes_the_clis_run(cli, tmp_path):
    flags = dict(scene="sod", n=400, tmax=0.1, dt_out=0.05)
    out = discdiag.simulate(tmp_path / "py", **flags)
    assert out == tmp_path / "py"
    code, _, err = cli.run("simulate", "--scene", "sod", "--n", "400", "--tmax",
                           "0.1", "--dt-out", "0.05", "-o", tmp_path / "cli")
    assert code == 0, err
    assert _snapshots(out) == _snapshots(tmp_path / "cli") == [
        "snap_00000.h5", "snap_00001.h5", "snap_00002.h5"]
    for name in _snapshots(out):
        a = discdiag.read(out / name)
        b = discdiag.read(tmp_path / "cli" / name)
        assert a.n == b.n and a.time == b.time
        # The sod tube is deterministic: the same particles, bit for bit.
        assert a.to_arrow().equals(b.to_arrow())


def test_simulate_errors_are_the_clis_with_keywords_for_flags(cli, tmp_path):
    msg = cli.error("simulate", "--scene", "sod", "--tmax=-1", "-o", tmp_path / "a")
    assert msg == "the end time -1 must be a positive time (--tmax)"
    with pytest.raises(ValueError) as e:
        discdiag.simulate(tmp_path / "a", scene="sod", tmax=-1.0)
    assert str(e.value) == "the end time -1 must be a positive time (tmax=)"
    msg = cli.error("simulate", "--scene", "ring", "--av", "mg83", "-o", tmp_path / "a")
    with pytest.raises(ValueError) as e:
        discdiag.simulate(tmp_path / "a", scene="ring", av="mg83")
    assert msg.endswith(": only its alpha can be set (--av)"), msg
    assert str(e.value) == msg.replace("(--av)", "(av=)")
    with pytest.raises(ValueError, match="unknown"):
        discdiag.simulate(tmp_path / "b", scene="nope")
    with pytest.raises(OSError):
        discdiag.simulate(tmp_path / "c", from_=tmp_path / "missing.h5")


def test_simulate_from_reads_its_snapshot_as_format_and_ascii_columns_say(
        phantom, tmp_path):
    # The dump's first 2000 particles as a headerless ASCII file, columns
    # in a non-canonical order that only ascii_columns names.
    t = phantom.to_arrow()
    order = ["id", "m", "h", "vx", "vy", "vz", "x", "y", "z"]
    cols = [t.column(c).to_numpy()[:2000] for c in order]
    path = tmp_path / "particles.data"
    with open(path, "w") as f:
        for row in zip(*cols):
            f.write(" ".join(repr(v.item()) for v in row) + "\n")
    physics = dict(av="mg83", accretion_radius=0.1, star_mass=1.0, cs0=0.05,
                   q=0.75, eos_radius="spherical", tmax=0.002, dt_out=0.002)
    with pytest.raises(OSError, match="unable to open file"):
        discdiag.simulate(tmp_path / "a", from_=path, format="gadget", **physics)
    with pytest.raises(ValueError, match="give from_"):
        discdiag.simulate(tmp_path / "a", format="ascii")
    out = discdiag.simulate(tmp_path / "b", from_=path, ascii_columns=order,
                            **physics)
    # t = 0 holds the file's particles bit for bit (h is the simulator's
    # first density pass).
    first = discdiag.read(out / "snap_00000.h5").to_arrow()
    for c, col in zip(order, cols):
        if c in ("id", "h"):
            continue
        by_id = dict(zip(first.column("id").to_pylist(),
                         first.column(c).to_pylist()))
        assert [by_id[i] for i in cols[0].tolist()] == col.tolist(), c
