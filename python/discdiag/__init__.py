"""discdiag: diagnostics of 3D SPH simulations of protoplanetary discs.

The diagnostics of Arena & Gonzalez 2013 (MNRAS 433, 98), one function
each, with the command line's flags as keyword arguments; equation numbers
in the docstrings are the paper's. Code units: G = M_star = R0 = 1.

    import discdiag
    snap = discdiag.read("disc_00010")          # any supported format
    pa_table = snap.to_arrow()                  # or pyarrow.table(snap), no copy
    sigma = discdiag.sigma(snap, bins=40, log=True)   # a pyarrow.Table
    fit = discdiag.fit_alpha(snap, R=[1, 2])    # a dict, as fit.json
    image = discdiag.render(snap, pixels=512)   # column density, numpy (ny, nx)

Every computation releases the GIL and can be interrupted with Ctrl-C.
Errors are OSError (unreadable files) or ValueError (bad arguments or
data), with the command line's one-line message.
"""

from ._native import (
    Snapshot,
    __version__,
    alpha_cont,
    alpha_rs,
    anisotropy,
    diffusion,
    fit_alpha,
    from_arrow,
    mach,
    mach_fluct,
    mdot,
    pdf,
    profile,
    read,
    render,
    report,
    reynolds,
    sigma,
    simulate,
    spectrum,
    vertical,
    vr_map,
)

__all__ = [
    "Snapshot",
    "__version__",
    "alpha_cont",
    "alpha_rs",
    "anisotropy",
    "diffusion",
    "fit_alpha",
    "from_arrow",
    "mach",
    "mach_fluct",
    "mdot",
    "pdf",
    "profile",
    "read",
    "render",
    "report",
    "reynolds",
    "sigma",
    "simulate",
    "spectrum",
    "vertical",
    "vr_map",
]
