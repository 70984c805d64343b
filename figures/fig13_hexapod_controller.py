"""Fig. 13 (Sect. 8.1): the controller matrix C (and the model A) of the HEXAPOD in the jumping
pattern is highly structured: in the 12 x 12 hip block each row, read from the diagonal and
wrapping around, follows the same strategy for every hip joint, and likewise in the knee block.

The experiment is fig11/fig12's (figures/_hexapod.py), which also computes the spreads below
for every run; C and A are taken at the end of the run. Row profile of a k x k block B: p_i(j) = B[i, (i + j) mod k], j = 1..k-1 (the off-diagonal
entries, so that a mere C = c I does not count as structure), in the body's channel order (hip
up/down fl fr ml mr hl hr, then hip front/back in that order: the 12 hip channels; the 6 knees).
Spread = the mean over j of the std over rows i of p_i(j), divided by the std of all the
profiles' entries (0: every row follows the same profile). The null: the same with each row's
profile shuffled (SHUFFLES shuffles, fixed random seed), median. (C at the start is 0: no
spread is defined for it.) Claims,
per seed and condition (thresholds fixed here before any run):
  structured   hip and knee block spreads both below STRUCTURED x their null
  jumping      structured, and the seed jumps (fig12's measure)
The figure draws C and A of the first jumping env (else env 0) as heat maps.

    taichi-so figure fig13_hexapod_controller [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                              [--controller ulr|homeokinesis|pimax|dep|all]
                                              [--protocol paper|noisy]
"""
from __future__ import annotations

import numpy as np

from taichi_so.figures import _hexapod as hx

NAME = "fig13_hexapod_controller"
STRUCTURED = 0.5
spread, null_spread = hx.spread, hx.null_spread
CLAIMS = {"structured": "C is highly structured: every row of the hip and knee blocks follows the same profile",
          "jumping": "C is so structured in the jumping pattern"}


def judge(m, sim, coarse, fine, s):
    ok = (m["hip_spread"][s] < STRUCTURED * m["hip_null"][s]) & (m["knee_spread"][s] < STRUCTURED * m["knee_null"][s])
    snap = sim.snapshot()
    shown = int(np.argmax(m["jump"][s])) if m["jump"][s].any() else 0
    A = snap["ctrl_A"][s][shown] if "ctrl_A" in snap else None
    SHOWN.append((f"{sim.controller.name}, env {s.start + shown}", snap["ctrl_C"][s][shown], A))
    return {"structured": ok, "jumping": ok & m["jump"][s]}


SHOWN: list = []     # (title, C, A) of the env drawn per condition, filled by judge


def main(argv=None):
    SHOWN.clear()
    res = hx.figure(NAME, __doc__, CLAIMS, judge, argv)
    heat_maps(res["files"]["png"].replace(".png", "_matrices.png"))
    return res


def heat_maps(path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from taichi_so.plots import save_figure

    fig, ax = plt.subplots(2, len(SHOWN), figsize=(4.5 * len(SHOWN), 8), squeeze=False)
    for j, (title, C, A) in enumerate(SHOWN):
        for i, (M, name) in enumerate(((C, "C"), (A, "A"))):
            if M is None:
                ax[i, j].axis("off")
                continue
            lim = max(float(np.abs(M).max()), 1e-12)
            im = ax[i, j].imshow(M, cmap="RdBu_r", vmin=-lim, vmax=lim)
            ax[i, j].set(title=f"{name}: {title}")
            fig.colorbar(im, ax=ax[i, j], fraction=0.046)
    save_figure(fig, path)


if __name__ == "__main__":
    main()
