"""discdiag.render against the command line's .npy of the same image, and
against independent truths: the mass of random particles (numpy's exact
sum), and the face-on column density of the Phantom fixture evaluated by
numpy alone (fixtures/render/make_expected.py)."""

import json

import numpy as np
import pyarrow as pa
import pytest

import discdiag
from conftest import PHANTOM, ROOT


def cli_npy(cli, tmp_path, *args):
    out = tmp_path / "cli.npy"
    code, _, err = cli.run("render", PHANTOM, *args, "-o", out)
    assert code == 0, err
    return np.load(out)


@pytest.mark.parametrize(
    "kwargs, flags",
    [
        ({"pixels": 64}, ["--pixels", 64]),
        ({"view": "edge", "pixels": 48, "extent": (4, 1)}, ["--view", "edge", "--pixels", 48, "--extent", "4,1"]),
        (
            {"quantity": "vR", "view": (60, 0, 30), "pixels": 32},
            ["--quantity", "vR", "--view", "60,0,30", "--pixels", 32],
        ),
        (
            {"slice": "z=0.02", "normalise": True, "quantity": "vz", "pixels": 40, "extent": 3},
            ["--slice", "z=0.02", "--normalise", "--quantity", "vz", "--pixels", 40, "--extent", 3],
        ),
    ],
)
def test_render_equals_the_cli_npy(cli, tmp_path, phantom, kwargs, flags):
    got = discdiag.render(phantom, **kwargs)
    want = cli_npy(cli, tmp_path, *flags)
    assert got.dtype == np.float64 and got.shape == want.shape
    np.testing.assert_array_equal(got, want)


def test_column_density_holds_the_mass_of_random_particles():
    # 20000 particles from 0.01 to 10 pixels in h, all kernels inside the
    # extent: the image times the pixel area is numpy's sum of the masses
    # to 1e-6, and no pixel is below 0 (a column density of positive
    # masses, for the corner path and the corrected pixel centres alike).
    rng = np.random.default_rng(3)
    n, dx = 20_000, 8.0 / 128
    table = pa.table(
        {
            "x": rng.uniform(-3, 3, n),
            "y": rng.uniform(-3, 3, n),
            "z": 0.1 * rng.standard_normal(n),
            "m": rng.uniform(0, 1, n),
            "h": dx * 10 ** rng.uniform(-2, 1, n),
        }
    )
    snap = discdiag.from_arrow(table)
    img = discdiag.render(snap, pixels=128, extent=4.0, centre=(0, 0, 0))
    assert img.shape == (128, 128)
    total = np.sum(table["m"].to_numpy())
    assert abs(img.sum() * dx * dx / total - 1) < 1e-6
    assert img.min() >= 0.0


def test_face_on_column_density_of_the_phantom_fixture_matches_numpy(phantom):
    # Agreement to 2e-5 of the peak pixel and 5e-4 of each pixel above a
    # hundredth of the peak, as the Rust test of the same file.
    expected = json.loads((ROOT / "fixtures" / "render" / "render_face_on.json").read_text())
    want = np.array(expected["values"]).reshape(expected["ny"], expected["nx"])
    img = discdiag.render(phantom, pixels=expected["nx"], extent=expected["extent"], centre=expected["centre"])
    peak = want.max()
    assert np.all(np.abs(img - want) < 2e-5 * peak)
    bright = want > 1e-2 * peak
    assert np.all(np.abs(img - want)[bright] < 5e-4 * want[bright])
    dx = (expected["extent"][1] - expected["extent"][0]) / expected["nx"]
    assert abs(img.sum() * dx * dx / expected["mass_in_image"] - 1) < 1e-6


def test_render_writes_the_cli_outputs_and_tables(cli, tmp_path, phantom):
    outs = [tmp_path / "sigma.png", tmp_path / "sigma.npy"]
    img = discdiag.render(phantom, pixels=32, log=True, physical=True, output=outs)
    assert outs[0].stat().st_size > 1000
    np.testing.assert_array_equal(np.load(outs[1]), img)
    table = discdiag.render(phantom, pixels=32, frame="pyarrow")
    assert table.column_names == ["x", "y", "value"]
    np.testing.assert_array_equal(table["value"].to_numpy(), img.ravel())
    d = discdiag.render(phantom, pixels=32, frame="dict")
    assert (d["nx"], d["ny"]) == (32, 32) and d["values"] == img.ravel().tolist()


@pytest.mark.parametrize(
    "kwargs, flags",
    [
        ({"view": "up"}, ["--view", "up"]),
        ({"slice": "z=top"}, ["--slice", "z=top"]),
        ({"extent": (1, 2, 3)}, ["--extent", "1,2,3"]),
        ({"extent": (1, -1)}, ["--extent", "1,-1"]),
        ({"quantity": "vq"}, ["--quantity", "vq"]),
    ],
)
def test_bad_render_arguments_raise_valueerror(cli, tmp_path, phantom, kwargs, flags):
    with pytest.raises(ValueError) as e:
        discdiag.render(phantom, **kwargs)
    code, _, err = cli.run("render", PHANTOM, *flags, "-o", tmp_path / "x.npy")
    assert code == 2
    assert str(e.value) in err


def test_render_exclusive_arguments_raise_valueerror(phantom):
    with pytest.raises(ValueError, match="exclude each other"):
        discdiag.render(phantom, slice=0.0, column=True)
    with pytest.raises(ValueError, match="normalise applies to a slice"):
        discdiag.render(phantom, normalise=True)


def test_render_refuses_an_output_that_is_its_input(cli, tmp_path):
    snap = tmp_path / "snap.parquet"
    code, _, err = cli.run("convert", PHANTOM, "-o", snap)
    assert code == 0, err
    link = tmp_path / "link.parquet"
    link.symlink_to(snap)
    before = snap.read_bytes()
    for source in (snap, str(snap), discdiag.read(snap)):
        for out in (snap, link, [tmp_path / "fine.npy", link]):
            with pytest.raises(ValueError, match="the output is the input"):
                discdiag.render(source, pixels=16, output=out)
    assert snap.read_bytes() == before
    assert not (tmp_path / "fine.npy").exists()
