"""Bad input raises OSError (files) or ValueError (arguments, data) with
the command line's one-line message, where a parameter it names is given
by its keyword arguments instead of the command line's flags; the GIL is
released during a computation, and Ctrl-C interrupts one promptly."""

import math
import subprocess
import sys
import textwrap
import threading
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import discdiag
from conftest import PHANTOM, ROOT

ASCII = ROOT / "fixtures" / "ascii" / "disc2k.txt"


def without(message, names):
    """`message` without the names of the parameter it ends with, ` (a, b)`,
    which must be there."""
    hint = f" ({', '.join(names)})"
    assert message.endswith(hint), (message, hint)
    return message[: -len(hint)]


def assert_same_but_named(py, cli, keywords, flags):
    """The Python message `py` is the command line's `cli` with the
    parameter's keywords where the command line names its flags, and names
    no flag."""
    assert without(py, keywords) == without(cli, flags)
    assert "--" not in py, py


def test_unreadable_files_raise_oserror_with_the_cli_message(cli, tmp_path):
    missing = tmp_path / "missing_00000"
    with pytest.raises(FileNotFoundError) as e:
        discdiag.read(missing)
    assert str(e.value) == cli.error("sigma", missing)
    with pytest.raises(FileNotFoundError):
        discdiag.sigma(str(missing))
    cut = tmp_path / "cut_00000"
    cut.write_bytes(PHANTOM.read_bytes()[:300_000])
    with pytest.raises(OSError) as e:
        discdiag.read(cut)
    assert str(e.value) == cli.error("sigma", cut)
    assert "truncated" in str(e.value) or "end of file" in str(e.value)


def test_report_inputs_raise_oserror_with_the_cli_message(cli, tmp_path):
    empty = tmp_path / "run"
    empty.mkdir()
    (empty / "notes.txt").write_text("not a snapshot")
    for bad in (empty, tmp_path / "missing_00000"):
        with pytest.raises(OSError) as e:
            discdiag.report([bad], tmp_path / "out")
        assert str(e.value) == cli.error("report", bad, "-o", tmp_path / "out")
    with pytest.raises(ValueError) as e:
        discdiag.report(PHANTOM, tmp_path / "out", ring_points=4)
    cli_message = cli.error("report", PHANTOM, "-o", tmp_path / "out", "--ring-points", 4)
    assert str(e.value) == "4 points on the ring: 8 to 65536 allowed (ring_points=)"
    assert_same_but_named(str(e.value), cli_message, ["ring_points="], ["--ring-points"])
    # No fit radius (the command line's empty --R is its default).
    with pytest.raises(ValueError, match=r"no alpha_2D fit radius: give at least one \(R=\)"):
        discdiag.report(PHANTOM, tmp_path / "out", R=[])
    assert not (tmp_path / "out").exists()


def test_diagnostic_errors_raise_valueerror_with_the_cli_message(cli, phantom):
    f = PHANTOM
    cases = [
        (lambda: discdiag.diffusion([f, f]), ["diffusion", f, f]),
        (lambda: discdiag.fit_alpha([f, f]), ["fit-alpha", f, f]),
        (lambda: discdiag.anisotropy(phantom), ["anisotropy", f]),
        (lambda: discdiag.spectrum(phantom, points=4), ["spectrum", f, "--points", 4]),
        (lambda: discdiag.vertical(phantom, R=50.0), ["vertical", f, "--R", 50]),
        (lambda: discdiag.profile(phantom, "vq^2"), ["profile", f, "--quantity", "vq^2"]),
        # Values no measurement can have, refused rather than replaced.
        (lambda: discdiag.sigma(phantom, bins=0), ["sigma", f, "--bins", 0]),
        (lambda: discdiag.sigma(phantom, rmin=-1.0), ["sigma", f, "--rmin=-1"]),
        (lambda: discdiag.pdf(phantom, b=0.0), ["pdf", f, "--b", 0]),
    ]
    for call, args in cases:
        with pytest.raises(ValueError) as e:
            call()
        assert str(e.value) == cli.error(*args), args


def test_errors_naming_a_parameter_name_its_keywords_where_the_cli_names_flags(cli, phantom):
    """A parameter the snapshot's header lacks (the EOS, the artificial
    viscosity) or that was given out of range is named by the keyword
    arguments that give it, never by the command line's flags, in the
    command line's message otherwise."""
    f = PHANTOM
    cases = [
        # The ASCII fixture records no EOS and no artificial viscosity.
        (lambda: discdiag.mach(str(ASCII)), ["mach", ASCII], ["cs0=", "q="], ["--cs0", "--q"]),
        (
            lambda: discdiag.profile(str(ASCII), "cs/H"),
            ["profile", ASCII, "--quantity", "cs/H"],
            ["cs0=", "q="],
            ["--cs0", "--q"],
        ),
        (lambda: discdiag.alpha_cont(str(ASCII)), ["alpha-cont", ASCII], ["av="], ["--av"]),
        (lambda: discdiag.alpha_cont(phantom), ["alpha-cont", f], ["av="], ["--av"]),
        (
            lambda: discdiag.pdf(str(ASCII), quantity="a_theta"),
            ["pdf", ASCII, "--quantity", "a_theta"],
            ["av=", "alpha=", "beta="],
            ["--av", "--alpha", "--beta"],
        ),
        # Bounds and counts out of range.
        (
            lambda: discdiag.fit_alpha(phantom, min_chi2_p=2.0),
            ["fit-alpha", f, "--min-chi2-p", 2],
            ["min_chi2_p="],
            ["--min-chi2-p"],
        ),
        (
            lambda: discdiag.mach(phantom, zmid_in_H=math.nan),
            ["mach", f, "--zmid-in-H", "NaN"],
            ["zmid_in_H="],
            ["--zmid-in-H"],
        ),
        (
            lambda: discdiag.vr_map(phantom, min_n=10**8),
            ["vr-map", f, "--min-n", 10**8],
            ["nr=", "nz=", "min_n="],
            ["--nr", "--nz", "--min-n"],
        ),
        (
            lambda: discdiag.spectrum(phantom, fit_slope=1000.0),
            ["spectrum", f, "--fit-slope", 1000],
            ["fit_slope="],
            ["--fit-slope"],
        ),
        (
            lambda: discdiag.sigma(phantom, centre="sink"),
            ["sigma", f, "--centre", "sink"],
            ["centre="],
            ["--centre"],
        ),
    ]
    for call, args, keywords, flags in cases:
        with pytest.raises(ValueError) as e:
            call()
        assert_same_but_named(str(e.value), cli.error(*args), keywords, flags)
    with pytest.raises(ValueError) as e:
        discdiag.mach(str(ASCII))
    assert str(e.value) == (
        f"{ASCII}: the Mach number needs the sound speed, but the snapshot records no "
        "equation of state: give the sound speed c_s0 at R = 1 and its exponent q (cs0=, q=)"
    )


def test_a_file_that_needs_its_format_or_columns_named_names_the_keyword(cli, tmp_path):
    """Reading errors that naming the format or the columns would mend
    stay OSErrors, and name the keywords."""
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x00\x01 not a snapshot")
    bare = tmp_path / "bare.txt"
    bare.write_text("1 2 3 4 5\n")
    for path, keywords, flags in [(junk, ["format="], ["--format"]), (bare, ["ascii_columns="], ["--ascii-columns"])]:
        with pytest.raises(OSError) as e:
            discdiag.read(path)
        assert_same_but_named(str(e.value), cli.error("info", path), keywords, flags)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda s: discdiag.sigma(s, frame="csv"), "frame `csv`"),
        (lambda s: discdiag.sigma(s, centre="middle"), "bad centre `middle`"),
        (lambda s: discdiag.sigma(s, centre=(0.0, 1.0)), "centre: expected"),
        (lambda s: discdiag.fit_alpha(s, form="printed"), "form `printed`"),
        (lambda s: discdiag.fit_alpha([s, s]), "snapshots 0 and 1 are the same object"),
        (lambda s: discdiag.reynolds([s, s]), "reynolds takes one snapshot (2 given)"),
        (lambda s: discdiag.mach(s, cs0=0.05), "give both"),
        (lambda s: discdiag.pdf(s, quantity="rho"), "quantity `rho`"),
        (lambda s: discdiag.pdf(s, av="sph", alpha=1.0), "av: "),
        (lambda s: discdiag.alpha_rs([]), "no snapshots given"),
        (lambda s: discdiag.read(PHANTOM, format="fits"), "unknown format `fits`"),
        (lambda s: discdiag.read(PHANTOM, columns=["temperature"]), "`temperature` is not a snapshot column"),
        (lambda s: discdiag.render(s, output="img.xyz"), "cannot tell the output format from the extension"),
        (lambda s: discdiag.read(PHANTOM, columns=5), "columns: expected a name or a list of names"),
        (lambda s: discdiag.report(PHANTOM, "out", R="one"), "R: expected a radius or a list of radii"),
    ],
)
def test_bad_arguments_raise_valueerror(phantom, call, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        call(phantom)


def test_not_a_snapshot_raises_typeerror(phantom):
    with pytest.raises(TypeError, match="expected a discdiag.Snapshot or a path"):
        discdiag.sigma(3.0)
    with pytest.raises(TypeError, match="make one with discdiag.from_arrow"):
        discdiag.alpha_rs(phantom.to_pandas())
    with pytest.raises(TypeError, match="a path or a sequence of them, not NoneType"):
        discdiag.fit_alpha(None)
    with pytest.raises(TypeError, match="output: expected a path or a list of paths, not int"):
        discdiag.render(phantom, output=5)
    # A path as bytes is a path, for one snapshot and for a series.
    assert discdiag.mach(bytes(PHANTOM)) == discdiag.mach(PHANTOM)
    assert discdiag.fit_alpha(bytes(PHANTOM), R=1.0) == discdiag.fit_alpha(PHANTOM, R=1.0)


def test_the_gil_is_released_while_a_diagnostic_runs(phantom):
    count, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=spin)
    t.start()
    try:
        time.sleep(0.05)
        before = count[0]
        discdiag.mach_fluct(phantom, nr=8, nz=6)
        during = count[0] - before
    finally:
        stop.set()
        t.join()
    # With the GIL held, the thread would not run at all during the call.
    assert during > 10_000, during


def test_ctrl_c_interrupts_a_long_computation():
    """SIGINT half a second into a series of 200 snapshots (tens of seconds
    of work) raises KeyboardInterrupt within a fraction of a second."""
    script = textwrap.dedent(
        f"""
        import os, signal, sys, threading, time
        import discdiag
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        t0 = time.monotonic()
        try:
            discdiag.alpha_rs([{str(PHANTOM)!r}] * 200)
            print("finished")
        except KeyboardInterrupt:
            print("interrupted", time.monotonic() - t0)
        sys.stdout.flush()
        os._exit(0)
        """
    )
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    word, *elapsed = p.stdout.split()
    assert word == "interrupted", p.stdout + p.stderr
    assert float(elapsed[0]) < 0.5 + 0.5, elapsed


def test_a_series_of_two_runs_raises_valueerror_as_the_cli_refuses_it(cli, tmp_path):
    """Snapshots whose headers record two run ids are not one series:
    every diagnostic over snapshots refuses them with the command line's
    message (Mdot_0 would difference two runs' accreted masses)."""
    t = pa.table(discdiag.read(PHANTOM))
    paths = []
    for name, run, time in [("a.parquet", "aaaa", 1.0), ("b.parquet", "bbbb", 2.0)]:
        snap = discdiag.from_arrow(t, meta={"time": time, "parameters": {"run_id": run}})
        pq.write_table(pa.table(snap), tmp_path / name)
        paths.append(tmp_path / name)
    a, b = paths
    message = cli.error("alpha-rs", a, b)
    assert message == f"{b}: from another run than {a} (run id bbbb, not aaaa); give the snapshots of one run"
    for call in [
        lambda: discdiag.alpha_rs([a, b]),
        lambda: discdiag.fit_alpha([a, b]),
        lambda: discdiag.mdot([a, b], central=True),
        lambda: discdiag.spectrum([a, b]),
    ]:
        with pytest.raises(ValueError) as e:
            call()
        assert str(e.value) == message
