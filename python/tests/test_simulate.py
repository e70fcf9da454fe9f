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
