"""Fig. 11 (Sect. 8.1): the HEXAPOD dropped from a little above the ground under each learning
rule from C = 0, h = 0 first develops a swaying/rolling pattern with coherent joint angles.

The run, conditions and measures are figures/_hexapod.py's (thresholds fixed there before any
run). Claims, per seed and condition:
  sways   a pattern starts (onset) and in the SWAY_S after it the joints are phase-locked while
          the robot stays on its feet (airborne in fewer than AIR of the samples)
The report gives the onset times, the lock and airborne fraction of that span; fig12 judges
the same experiment's later jumping.

    taichi-so figure fig11_hexapod_sway [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                        [--controller ulr|homeokinesis|pimax|dep|all]
                                        [--protocol paper|noisy]
"""
from __future__ import annotations

from taichi_so.figures import _hexapod as hx

NAME = "fig11_hexapod_sway"
CLAIMS = {"sways": "first a swaying/rolling pattern with coherent joint angles"}


def judge(m, sim, coarse, fine, s):
    return {"sways": m["sway"][s]}


def main(argv=None):
    return hx.figure(NAME, __doc__, CLAIMS, judge, argv)


if __name__ == "__main__":
    main()
