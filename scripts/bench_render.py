"""discdiag.render against sarracen's render, in one Python process, on the
same synthetic Phantom full dump of N particles (compare_sarracen.write_dump:
R in [0.2, 4], h = 0.05 R), face-on column density over [-4.2, 4.2]^2:

  - discdiag.render(snap, pixels=P) (the array; the computation a user
    waits for) at 512 x 512 and 4096 x 4096,
  - sarracen's render(sdf, "rho", x_pixels=512, ...) (the column density
    drawn on matplotlib axes, as a user calls it, the figure closed after),
    with its default normalize=True and with normalize=False (the plain
    column density, the same sum as discdiag's),
  - sarracen.interpolate.interpolate_3d_proj alone (its array, no figure)
    at 512 x 512 and 4096 x 4096,
and how far the images differ: the mass in the image (sum x pixel area,
against the particles' total) and the median relative difference of the
pixels above a hundredth of the peak; and how many kernel values each
evaluates (discdiag: every pixel of each row's chord of the support, from
the particles' boxes; sarracen's interpolate_3d_proj: the pixel centres
inside the support, counted on a sample of 20000 particles).

Best of 5 (discdiag) and of 3 (sarracen, after one call that compiles its
numba kernels) at 512 x 512, best of 2 and 1 at 4096 x 4096, on the
page-cached file.

With `density` after N, the disc's h are those of its midplane density
(compare_sarracen.write_dump's h_from_density: 0.3 to 3 pixels of 512,
as a real disc of N = 1e6 has) instead of 0.05 R (0.6 to 12 pixels).

Usage: python3 scripts/bench_render.py N [density]   (needs discdiag built in
release, `pip install ./python`, and sarracen, matplotlib)
"""
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from compare_sarracen import best_of, write_dump  # noqa: E402

LIM = (-4.2, 4.2)


def kernel_values(sdf, pixels):
    """Kernel evaluations of one face-on column image over LIM^2: discdiag's
    (the pixels of each row's chord of the support, widened by a pixel on
    each side as the deposit does, for particles of 4 pixels or more in h; the (n + 1)^2 corner
    values of the corner table for smaller ones) and sarracen's
    interpolate_3d_proj (the pixel centres of its rounded box inside the
    support), the latter counted on 20000 particles and scaled."""
    x, y = sdf["x"].to_numpy(), sdf["y"].to_numpy()
    h = sdf["h"].to_numpy().astype(float)
    dx = (LIM[1] - LIM[0]) / pixels
    edge = lambda k: LIM[0] + k * dx  # noqa: E731
    lo = lambda a: np.clip(np.floor((a - 2 * h - LIM[0]) / dx), 0, pixels - 1)  # noqa: E731
    hi = lambda a: np.clip(np.floor((a + 2 * h - LIM[0]) / dx), 0, pixels - 1)  # noqa: E731
    i0, i1, j0, j1 = lo(x), hi(x), lo(y), hi(y)
    small = h < 4 * dx
    ours = ((i1 - i0 + 2) * (j1 - j0 + 2))[small].sum()
    rng = np.random.default_rng(2)
    big = np.flatnonzero(~small)
    pick = rng.choice(big, min(20000, big.size), replace=False) if big.size else big
    chords = 0
    for k in pick:
        v = (edge(np.arange(j0[k], j1[k] + 1) + 0.5) - y[k]) / h[k]
        c = np.sqrt(np.clip(4 - v * v, 0, None))[v * v < 4]
        u0 = (edge(0.5) - x[k]) / h[k]
        a = dx / h[k]
        a_lo = np.clip(np.trunc((-c - u0) / a), i0[k], i1[k])
        a_hi = np.clip(np.trunc((c - u0) / a) + 1, i0[k], i1[k])
        chords += (a_hi - a_lo + 1).sum()
    ours += chords * big.size / max(pick.size, 1)
    sample = rng.choice(len(x), min(20000, len(x)), replace=False)
    theirs = 0
    for k in sample:
        a0, a1 = (np.clip(np.rint((x[k] + s * 2 * h[k] - LIM[0]) / dx), 0, pixels) for s in (-1, 1))
        b0, b1 = (np.clip(np.rint((y[k] + s * 2 * h[k] - LIM[0]) / dx), 0, pixels) for s in (-1, 1))
        xs = edge(np.arange(a0, a1) + 0.5) - x[k]
        ys = edge(np.arange(b0, b1) + 0.5) - y[k]
        theirs += ((xs[None, :] ** 2 + ys[:, None] ** 2) <= 4 * h[k] ** 2).sum()
    return ours, theirs * len(x) / sample.size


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
        write_dump(path, n, h_from_density="density" in sys.argv[2:])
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

    box_4096 = dict(box, x_pixels=4096, y_pixels=4096)
    dd_512 = best_of(5, lambda: discdiag.render(snap, pixels=512, extent=ext, centre=(0, 0, 0)))
    sa_norm = best_of(3, lambda: sarracen_render(True))
    sa_plain = best_of(3, lambda: sarracen_render(False))
    sa_array = best_of(3, lambda: interpolate_3d_proj(sdf, "rho", normalize=False, **box))
    dd_4096 = best_of(2, lambda: discdiag.render(snap, pixels=4096, extent=ext, centre=(0, 0, 0)))
    sa_4096 = best_of(1, lambda: interpolate_3d_proj(sdf, "rho", normalize=False, **box_4096))

    ours = discdiag.render(snap, pixels=512, extent=ext, centre=(0, 0, 0))
    theirs = interpolate_3d_proj(sdf, "rho", normalize=False, **box)
    area = ((LIM[1] - LIM[0]) / 512) ** 2
    total = sdf.params["mass"] * len(sdf)
    bright = ours > 1e-2 * ours.max()
    diff = np.median(np.abs(theirs[bright] / ours[bright] - 1))

    print(f"N = {n:.0e}, discdiag {discdiag.__version__}, sarracen {sarracen.__version__}")
    print(f"discdiag.render 512 x 512          {dd_512 * 1e3:8.1f} ms")
    print(f"sarracen render (normalize=True)   {sa_norm * 1e3:8.1f} ms  ({sa_norm / dd_512:.1f}x discdiag)")
    print(f"sarracen render (normalize=False)  {sa_plain * 1e3:8.1f} ms  ({sa_plain / dd_512:.1f}x discdiag)")
    print(f"sarracen interpolate_3d_proj alone  {sa_array * 1e3:8.1f} ms  ({sa_array / dd_512:.1f}x discdiag)")
    print(f"discdiag.render 4096 x 4096        {dd_4096 * 1e3:8.1f} ms")
    print(f"sarracen interpolate_3d_proj 4096  {sa_4096 * 1e3:8.1f} ms  ({sa_4096 / dd_4096:.1f}x discdiag)")
    for pixels in (512, 4096):
        count_ours, count_theirs = kernel_values(sdf, pixels)
        print(f"  kernel values at {pixels} x {pixels}: discdiag {count_ours:.2e}, sarracen {count_theirs:.2e}")
    print(f"  mass in the image / total: discdiag {ours.sum() * area / total:.8f}, sarracen {theirs.sum() * area / total:.8f}")
    print(f"  median |sarracen / discdiag - 1| of the pixels above 1% of the peak: {diff:.1e}")


if __name__ == "__main__":
    main()
