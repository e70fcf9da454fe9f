"""discdiag.render against sarracen's render, in one Python process, on the
same synthetic Phantom full dump of N particles (compare_sarracen.write_dump:
R in [0.2, 4], h = 0.05 R), face-on column density over [-4.2, 4.2]^2:

  - discdiag.render(snap, pixels=512) (the array; the computation a user
    waits for) and 4096 x 4096,
  - sarracen's render(sdf, "rho", x_pixels=512, ...) (the column density
    drawn on matplotlib axes, as a user calls it, the figure closed after),
    with its default normalize=True and with normalize=False (the plain
    column density, the same sum as discdiag's),
  - sarracen.interpolate.interpolate_3d_proj alone (its array, no figure),
and how far the images differ: the mass in the image (sum x pixel area,
against the particles' total) and the median relative difference of the
pixels above a hundredth of the peak.

Best of 5 (discdiag) and of 3 (sarracen, after one call that compiles its
numba kernels), on the page-cached file.

Usage: python3 scripts/bench_render.py N   (needs discdiag built in
release, `pip install ./python`, and sarracen, matplotlib)
"""
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from compare_sarracen import best_of, write_dump  # noqa: E402

LIM = (-4.2, 4.2)


def main():
    n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 1_000_000
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import discdiag
    import sarracen
    from sarracen.interpolate import interpolate_3d_proj

    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "synthetic_00000")
        write_dump(path, n)
        snap = discdiag.read(path)
        sdf = sarracen.read_phantom(path)
    sdf.calc_density()
    ext = LIM + LIM
    box = dict(x_pixels=512, y_pixels=512, xlim=LIM, ylim=LIM)

    def sarracen_render(normalize):
        ax = sarracen.render(sdf, "rho", normalize=normalize, **box)
        plt.close(ax.figure)

    for normalize in (True, False):
        sarracen_render(normalize)
    interpolate_3d_proj(sdf, "rho", **box)

    dd_512 = best_of(5, lambda: discdiag.render(snap, pixels=512, extent=ext, centre=(0, 0, 0)))
    dd_4096 = best_of(3, lambda: discdiag.render(snap, pixels=4096, extent=ext, centre=(0, 0, 0)))
    sa_norm = best_of(3, lambda: sarracen_render(True))
    sa_plain = best_of(3, lambda: sarracen_render(False))
    sa_array = best_of(3, lambda: interpolate_3d_proj(sdf, "rho", normalize=False, **box))

    ours = discdiag.render(snap, pixels=512, extent=ext, centre=(0, 0, 0))
    theirs = interpolate_3d_proj(sdf, "rho", normalize=False, **box)
    area = ((LIM[1] - LIM[0]) / 512) ** 2
    total = sdf.params["mass"] * len(sdf)
    bright = ours > 1e-2 * ours.max()
    diff = np.median(np.abs(theirs[bright] / ours[bright] - 1))

    print(f"N = {n:.0e}, discdiag {discdiag.__version__}, sarracen {sarracen.__version__}")
    print(f"discdiag.render 512 x 512          {dd_512 * 1e3:8.1f} ms")
    print(f"discdiag.render 4096 x 4096        {dd_4096 * 1e3:8.1f} ms")
    print(f"sarracen render (normalize=True)   {sa_norm * 1e3:8.1f} ms  ({sa_norm / dd_512:.1f}x discdiag)")
    print(f"sarracen render (normalize=False)  {sa_plain * 1e3:8.1f} ms  ({sa_plain / dd_512:.1f}x discdiag)")
    print(f"sarracen interpolate_3d_proj alone  {sa_array * 1e3:8.1f} ms  ({sa_array / dd_512:.1f}x discdiag)")
    print(f"  mass in the image / total: discdiag {ours.sum() * area / total:.8f}, sarracen {theirs.sum() * area / total:.8f}")
    print(f"  median |sarracen / discdiag - 1| of the pixels above 1% of the peak: {diff:.1e}")


if __name__ == "__main__":
    main()
