"""How well TL02's parabola describes a measured v_R(z) profile.

Eq. 15 ties the midplane value of v_R to its curvature: with
x = z / H, v_R = alpha A [(6p + q - 3) - (9 - 5q) x^2], one alpha for both.
This reads the JSON of `discdiag fit-alpha ... -o FIT.json` (its z bins,
p, q, H and the model's amplitude A per unit alpha), fits the free
parabola v_R = a - b x^2 by least squares with fit-alpha's weights (the
bins' per-particle standard errors; the coefficients' errors propagated
from the bins' jackknife errors, their correlation left out), and gives the alpha
each coefficient implies alone: from the level, a / (A (6p + q - 3)),
which leans on the fitted Sigma slope p; from the curvature,
b / (A (9 - 5q)), which does not. When the model holds the two agree
within their errors; fit-alpha's single alpha lies between them, nearer
the one its weights favour. Then the single-alpha fit again with three
weightings of the bins: fit-alpha's (which reproduces its alpha), the
bins' velocity dispersion (standard error times sqrt(n)) and equal weights.

Usage: python3 scripts/alpha2d_shape.py FIT.json...   (numpy)
"""
import json
import sys

import numpy as np


def amplitude(r):
    """A of Eq. 15 per unit alpha at the fit's radius, as fit-alpha forms it."""
    if r.get("cs0") is not None:
        return 0.5 * r["cs0"] * r["H"] * r["R"] ** (-0.5 * (1.0 + r["q"]))
    return 0.5 * r["cs"] * r["H"] / r["R"]


def single(x2, v, w, r):
    """The one-alpha least-squares fit of Eq. 15 with weights w."""
    f = amplitude(r) * ((6 * r["p"] + r["q"] - 3) - (9 - 5 * r["q"]) * x2)
    return np.sum(w * f * v) / np.sum(w * f * f)


def main(paths):
    for path in paths:
        for r in json.load(open(path))["radii"]:
            bins = [b for b in r["bins"] if b["n"] >= 10]
            x2 = np.array([b["z2"] for b in bins]) / r["H"] ** 2
            v = np.array([b["vR"] for b in bins])
            se = np.array([b["vR_err_indep"] for b in bins])
            jk = np.array([b["vR_err"] for b in bins])
            n = np.array([b["n"] for b in bins])
            x = np.vstack([np.ones_like(x2), -x2]).T
            w = 1 / se**2
            inv = np.linalg.inv(x.T @ (w[:, None] * x))
            a, b = inv @ (x.T @ (w * v))
            cov = inv @ (x.T @ ((w**2 * jk**2)[:, None] * x)) @ inv
            ea, eb = np.sqrt(np.diag(cov))
            amp = amplitude(r)
            level = amp * (6 * r["p"] + r["q"] - 3)
            curv = amp * (9 - 5 * r["q"])
            print(
                f"{path} R = {r['R']}: alpha_2D {r['alpha_2d']:.4f} +- {r['alpha_2d_err']:.4f}; "
                f"from the level {a / level:.4f} +- {ea / level:.4f}, "
                f"from the curvature {b / curv:.4f} +- {eb / curv:.4f} (p = {r['p']:.3f}); "
                f"weights: fit-alpha's {single(x2, v, w, r):.4f}, "
                f"dispersion {single(x2, v, w / n, r):.4f}, "
                f"equal {single(x2, v, np.ones_like(v), r):.4f}"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
