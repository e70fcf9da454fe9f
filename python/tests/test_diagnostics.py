"""Every diagnostic against the command line on the same files (the Phantom
fixture, a series with fluctuations): the same table or dict, bit for bit;
and Sigma of the Phantom fixture against numpy's exact sums."""

import json
from pathlib import Path

import numpy as np
import polars as pl
import pyarrow as pa
import pytest

import discdiag
from conftest import PHANTOM


def same_table(got, want):
    """Equal column names and values (Parquet's schema may differ in
    nullability only)."""
    assert got.column_names == want.column_names
    assert got.to_pydict() == want.to_pydict()


def test_sigma_equals_numpy_sums_of_the_phantom_fixture(phantom, truth):
    # The truth annuli (numpy in fixtures/make_fixtures.py), one bin each.
    edges = truth["annulus_edges"]
    for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        s = discdiag.sigma(phantom, rmin=lo, rmax=hi, bins=1)
        assert s["sigma"][0].as_py() == pytest.approx(truth["annulus_sigma"][k], rel=1e-12)
    # 40 linear annuli over [0.2, 4]: numpy's histogram of the exported columns.
    t = pa.table(phantom)
    r = np.hypot(t["x"].to_numpy(), t["y"].to_numpy())
    mass, e = np.histogram(r, bins=40, range=(0.2, 4.0), weights=t["m"].to_numpy())
    s = discdiag.sigma(phantom, rmin=0.2, rmax=4.0, bins=40)
    np.testing.assert_allclose(s["sigma"].to_numpy(), mass / (np.pi * np.diff(e**2)), rtol=1e-12)
    np.testing.assert_allclose(s["R_lo"].to_numpy(), e[:-1], rtol=1e-14)
    assert s["n"].to_numpy().sum() == np.count_nonzero((r >= 0.2) & (r < 4.0))


def test_a_count_of_bins_given_is_kept_over_a_small_disc(cli, tmp_path):
    # 2000 particles: a default count is bounded at one bin per 40 (50),
    # a count given is kept, as on the command line.
    f = PHANTOM.parent.parent / "ascii" / "disc2k.txt"
    assert discdiag.sigma(f).num_rows == 40
    s = discdiag.sigma(f, bins=80)
    assert s.num_rows == 80
    assert sum(s["n"].to_pylist()) == sum(discdiag.sigma(f)["n"].to_pylist())
    same_table(s, cli.table(tmp_path, "sigma", f, "--bins", 80))


@pytest.mark.parametrize(
    "kwargs, flags",
    [({}, []), ({"log": True, "bins": 20, "fit_p": 1.5}, ["--log", "--bins", 20, "--fit-p", 1.5])],
)
def test_sigma_equals_the_cli(cli, tmp_path, phantom, kwargs, flags):
    same_table(discdiag.sigma(phantom, **kwargs), cli.table(tmp_path, "sigma", PHANTOM, *flags))


def test_global_diagnostics_equal_the_cli(cli, tmp_path, phantom):
    f = PHANTOM
    cases = [
        (discdiag.vr_map(phantom, nr=20, nz=10), ["vr-map", f, "--nr", 20, "--nz", 10]),
        (discdiag.mach(f), ["mach", f]),
        (discdiag.mdot(phantom, bins=10), ["mdot", f, "--bins", 10]),
        (discdiag.reynolds(phantom, R=[1.5]), ["reynolds", f, "--R", 1.5]),
        (
            discdiag.alpha_cont(phantom, av="mu96", alpha=1.0, bins=8),
            ["alpha-cont", f, "--av", "mu96", "--alpha", 1, "--bins", 8],
        ),
        (
            discdiag.profile(phantom, "h/H", weight="none", bins=12),
            ["profile", f, "--quantity", "h/H", "--weight", "none", "--bins", 12],
        ),
        (discdiag.profile(phantom, "rho", map=True, bins=8, nz=6), ["profile", f, "--quantity", "rho", "--map", "--bins", 8, "--nz", 6]),
    ]
    for got, args in cases:
        same_table(got, cli.table(tmp_path, *args))


def test_json_results_equal_the_cli(cli, tmp_path, phantom):
    f = PHANTOM
    assert discdiag.vertical(phantom, R=1.5, dR=0.3) == cli.json(tmp_path, "vertical", f, "--R", 1.5, "--dR", 0.3)
    assert discdiag.vertical(f, all_R=True, bins=6, frame="dict") == cli.json(
        tmp_path, "vertical", f, "--all-R", "--bins", 6
    )
    fit = discdiag.fit_alpha(phantom, R=[1, 2])
    assert fit == cli.json(tmp_path, "fit-alpha", f, "--R", 1, "--R", 2)
    assert [r["R"] for r in fit["radii"]] == [1.0, 2.0]
    paper = discdiag.fit_alpha(f, R=1.5, form="paper", joint=True, cs0=0.05, q=0.75)
    assert paper == cli.json(
        tmp_path, "fit-alpha", f, "--R", 1.5, "--form", "paper", "--joint", "--cs0", 0.05, "--q", 0.75
    )


def test_series_diagnostics_equal_the_cli(cli, tmp_path, series):
    snaps = [discdiag.read(p) for p in series]
    grid = ["--nr", 8, "--nz", 6]
    central = discdiag.mdot(series, central=True, frame="dict")
    assert central == cli.json(tmp_path, "mdot", *series, "--central")
    same_table(discdiag.alpha_rs(snaps, nr=8, nz=6), cli.table(tmp_path, "alpha-rs", *series, *grid))
    assert discdiag.mach_fluct(series, nr=8, nz=6) == cli.json(tmp_path, "mach-fluct", *series, *grid)
    assert discdiag.anisotropy(snaps, nr=8, nz=6) == cli.json(tmp_path, "anisotropy", *series, *grid)
    fit = discdiag.fit_alpha(snaps, R=[1.5], dR=0.3, sectors=8)
    assert fit == cli.json(tmp_path, "fit-alpha", *series, "--R", 1.5, "--dR", 0.3, "--sectors", 8)
    assert fit["radii"][0]["snapshots"] == len(series)
    ring = ["--R", 1.5, "--points", 256]
    spec = discdiag.spectrum(snaps, R=1.5, points=256, fit_slope=True, frame="dict")
    assert spec == cli.json(tmp_path, "spectrum", *series, *ring, "--fit-slope")
    assert spec["slopes"] is not None
    same_table(
        discdiag.spectrum(series, R=1.5, points=256), cli.table(tmp_path, "spectrum", *series, *ring)
    )
    same_table(
        discdiag.pdf(snaps, R=1.5, points=256, bins=20),
        cli.table(tmp_path, "pdf", *series, *ring, "--bins", 20),
    )
    same_table(
        discdiag.diffusion(snaps, R=1.5, dR=0.3),
        cli.table(tmp_path, "diffusion", *series, "--R", 1.5, "--dR", 0.3),
    )


def test_the_viscosity_keywords_are_the_cli_flags(cli, tmp_path, series):
    # `av` alone takes the scheme's defaults (MG83: alpha 1, beta 2), as
    # `--av` does; `beta` without `av` is refused as `--beta` is.
    ring = ["--R", 1.5, "--points", 256, "--quantity", "a_theta"]
    got = discdiag.pdf(series, R=1.5, points=256, quantity="a_theta", av="mg83", frame="dict")
    assert got == cli.json(tmp_path, "pdf", *series, *ring, "--av", "mg83")
    with pytest.raises(ValueError, match="alpha and beta replace the headers' viscosity with av"):
        discdiag.pdf(series, beta=5.0)
    with pytest.raises(ValueError, match="av: unknown artificial viscosity"):
        discdiag.report(series, tmp_path / "r", av="x")


def test_frames_and_dicts_hold_the_same_table(phantom):
    arrow = discdiag.sigma(phantom, bins=10)
    polars = discdiag.sigma(phantom, bins=10, frame="polars")
    assert isinstance(polars, pl.DataFrame)
    assert polars.to_arrow().to_pydict() == arrow.to_pydict()
    d = discdiag.sigma(phantom, bins=10, frame="dict")
    assert [b["sigma"] for b in d["bins"]] == arrow["sigma"].to_pylist()


def test_report_equals_the_cli(cli, tmp_path, series):
    flags = {"R": [1.5], "fit_form": "paper", "grid_nr": 8, "grid_nz": 6, "ring_points": 256}
    # The run directory stands for its snapshot files, as on the command line.
    out = discdiag.report(series[0].parent, tmp_path / "py", **flags)
    assert out == tmp_path / "py"
    code, _, err = cli.run(
        "report", *series, "-o", tmp_path / "cli", "--R", 1.5, "--fit-form", "paper", "--grid-nr", 8, "--grid-nz", 6, "--ring-points", 256
    )
    assert code == 0, err
    tables = sorted(p.relative_to(out) for p in (out / "tables").glob("*.csv"))
    assert len(tables) > 10 and (out / "index.html").exists()
    for t in tables + [Path("summary.json")]:
        assert (out / t).read_text() == (tmp_path / "cli" / t).read_text(), t
    assert json.loads((out / "summary.json").read_text())["alpha_2d_form"] == "paper"


def test_signatures_show_the_defaults():
    import inspect

    p = inspect.signature(discdiag.sigma).parameters
    assert (p["bins"].default, p["log"].default, p["frame"].default) == (None, False, None)
    assert inspect.signature(discdiag.fit_alpha).parameters["max_rel_err"].default == 1 / 3
    assert inspect.signature(discdiag.render).parameters["quantity"].default == "rho"
    assert inspect.signature(discdiag.report).parameters["beta"].default is None
    assert "simulate" in discdiag.__all__
    assert all(hasattr(discdiag, name) for name in discdiag.__all__)
