"""Reading speed and memory of `discdiag` against sarracen's read_phantom.

Writes a synthetic Phantom full dump of N particles (the layout of Phantom
2026's disc dumps: iorig int8; x y z vx vy vz float64; h alpha divv dt float32)
with numpy, then times, on the page-cached file:
  - `cat FILE > /dev/null`,
  - `discdiag info --json FILE` (whole process: read, validate, summarise),
  - `discdiag info --json FILE x 6` against one FILE: the cost of each read
    after the first in one process, as in a series (the memory of the
    snapshot before is reused),
  - sarracen.read_phantom(FILE) (in this Python process, import excluded),
  - `python3 -c "import sarracen; sarracen.read_phantom(FILE)"`: the whole
    process a Python user waits for, like for like with discdiag's,
and reports the peak resident memory of the discdiag process.

Usage: python3 scripts/compare_sarracen.py N [BIN]   (needs numpy, sarracen)
"""
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np


def record(f, payload: bytes):
    n = np.array([len(payload)], dtype="<i4").tobytes()
    f.write(n + payload + n)


def tags(names):
    return b"".join(t.ljust(16).encode() for t in names)


def write_dump(path, n, h_from_density=False):
    """The synthetic disc: R uniform in [0.2, 4] (so Sigma ~ 1/R), H = 0.05
    R^1.25, Keplerian. h = 0.05 R, or with `h_from_density` the h of
    hfact = 1.14 at the disc's midplane density (about 0.3 to 3 pixels of
    512 over [-4.2, 4.2]^2 at N = 1e6, as a real disc of that N has)."""
    rng = np.random.default_rng(1)
    r = 0.2 + 3.8 * rng.random(n)
    phi = 2 * np.pi * rng.random(n)
    cols8 = {
        "x": r * np.cos(phi), "y": r * np.sin(phi), "z": 0.05 * r * rng.standard_normal(n) * r**0.25,
        "vx": -np.sin(phi) / np.sqrt(r), "vy": np.cos(phi) / np.sqrt(r), "vz": np.zeros(n),
    }
    if h_from_density:
        volume = np.sqrt(2 * np.pi) * 0.05 * r**1.25 * 2 * np.pi * r * 3.8 / n
        h = 1.14 * volume ** (1 / 3)
    else:
        h = 0.05 * r
    cols4 = {"h": h.astype("<f4"), "alpha": np.ones(n, "<f4"),
             "divv": np.zeros(n, "<f4"), "dt": np.full(n, 0.01, "<f4")}
    with open(path, "wb") as f:
        record(f, np.array([60769], "<i4").tobytes() + np.array([60878.0], "<f8").tobytes()
               + np.array([60878, 1, 690706], "<i4").tobytes())
        record(f, b"FT:Phantom:synthetic: (hydro): written by compare_sarracen.py".ljust(100))
        ints = {"nparttot": [n], "ntypes": [8], "npartoftype": [n] + [0] * 7, "nblocks": [1], "nptmass": [0]}
        names = [k for k, v in ints.items() for _ in v]
        record(f, np.array([len(names)], "<i4").tobytes())
        record(f, tags(names))
        record(f, np.array([x for v in ints.values() for x in v], "<i4").tobytes())
        for k in (2, 3):
            record(f, np.array([0], "<i4").tobytes())
        record(f, np.array([2], "<i4").tobytes())
        record(f, tags(["iexternalforce", "ieos"]))
        record(f, np.array([1, 3], "<i4").tobytes())
        record(f, np.array([0], "<i4").tobytes())
        reals = {"gamma": [1.0], "RK2": [0.00375], "qfacdisc": [0.375], "time": [0.0], "hfact": [1.14],
                 "alpha": [1.0], "massoftype": [0.01 / n] + [0.0] * 7}
        names = [k for k, v in reals.items() for _ in v]
        record(f, np.array([len(names)], "<i4").tobytes())
        record(f, tags(names))
        record(f, np.array([x for v in reals.values() for x in v], "<f8").tobytes())
        record(f, np.array([0], "<i4").tobytes())
        record(f, np.array([3], "<i4").tobytes())
        record(f, tags(["udist", "umass", "utime"]))
        record(f, np.array([1.496e15, 1.9891e33, 5.022728790082334e9], "<f8").tobytes())
        record(f, np.array([2], "<i4").tobytes())
        record(f, np.array([n], "<i8").tobytes() + np.array([0, 0, 0, 0, 1, 6, 4, 0], "<i4").tobytes())
        record(f, np.array([0], "<i8").tobytes() + np.zeros(8, "<i4").tobytes())
        record(f, tags(["iorig"]))
        record(f, np.arange(1, n + 1, dtype="<i8").tobytes())
        for name, arr in list(cols8.items()) + list(cols4.items()):
            record(f, tags([name]))
            record(f, arr.astype(arr.dtype.newbyteorder("<")).tobytes())


def best_of(k, fn):
    best = float("inf")
    for _ in range(k):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main():
    n = int(float(sys.argv[1]))
    binary = sys.argv[2] if len(sys.argv) > 2 else "target/release/discdiag"
    import sarracen  # noqa: E402  (import time is not part of the read)

    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "synthetic_00000")
        write_dump(path, n)
        size = os.path.getsize(path)
        cat = best_of(5, lambda: subprocess.run(["cat", path], stdout=subprocess.DEVNULL, check=True))
        info = best_of(5, lambda: subprocess.run([binary, "info", "--json", path],
                                                 stdout=subprocess.DEVNULL, check=True))
        many = best_of(5, lambda: subprocess.run([binary, "info", "--json"] + [path] * 6,
                                                 stdout=subprocess.DEVNULL, check=True))
        each = (many - info) / 5
        sarr = best_of(3, lambda: sarracen.read_phantom(path))
        script = f"import sarracen; sarracen.read_phantom({path!r})"
        sarr_proc = best_of(3, lambda: subprocess.run([sys.executable, "-c", script], check=True))
        out = subprocess.run(["/usr/bin/time", "-f", "%M", binary, "info", "--json", path],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=True, text=True)
        rss_mb = int(out.stderr.strip().splitlines()[-1]) / 1024
        cols_mb = n * (8 * 10 + 8) / 2**20  # id + x y z vx vy vz m h rho
        print(f"N = {n:.0e}, file {size / 2**20:.0f} MiB")
        print(f"cat > /dev/null        {cat * 1e3:8.1f} ms")
        print(f"discdiag info --json   {info * 1e3:8.1f} ms  ({info / cat:.1f}x cat)")
        print(f"  each further file    {each * 1e3:8.1f} ms  ({each / cat:.1f}x cat)")
        print(f"sarracen.read_phantom  {sarr * 1e3:8.1f} ms  ({sarr / info:.1f}x discdiag's process,"
              f" {sarr / each:.1f}x a further file)")
        print(f"  whole Python process {sarr_proc * 1e3:8.1f} ms  ({sarr_proc / info:.1f}x discdiag's process)")
        print(f"discdiag peak RSS      {rss_mb:8.0f} MiB for {cols_mb:.0f} MiB of columns ({rss_mb / cols_mb:.2f}x)")


if __name__ == "__main__":
    main()
