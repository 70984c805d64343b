"""Fig. 12 (Sect. 8.1): the HEXAPOD dropped from a little above the ground under each learning
rule from C = 0, h = 0 later settles into a stable jumping pattern, all six feet off the ground
periodically.

The run, conditions and measures are figures/_hexapod.py's (thresholds fixed there before any
run); fig11 judges the same experiment's earlier swaying. Claims, per seed and condition:
  jumps        in the last window all six feet are off the ground in at least AIR of the
               samples and the trunk height is periodic
  after sway   it jumps, and it swayed first (fig11's measure) before its jump onset
The report gives the airborne fraction, the trunk height's std and autocorrelation peak, and
the time of the jump onset.

    taichi-so figure fig12_hexapod_jump [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                        [--controller ulr|homeokinesis|pimax|dep|all]
                                        [--protocol paper|noisy]
"""
from __future__ import annotations

import numpy as np

from taichi_so.figures import _hexapod as hx

NAME = "fig12_hexapod_jump"
CLAIMS = {"jumps": "a stable jumping pattern: all six feet off the ground, periodically",
          "after sway": "the jumping comes after a swaying pattern"}


def judge(m, sim, coarse, fine, s):
    first = np.nan_to_num(m["onset"][s], nan=np.inf) < np.nan_to_num(m["jump_onset"][s], nan=-np.inf)
    return {"jumps": m["jump"][s], "after sway": m["jump"][s] & m["sway"][s] & first}


def main(argv=None):
    return hx.figure(NAME, __doc__, CLAIMS, judge, argv)


if __name__ == "__main__":
    main()
