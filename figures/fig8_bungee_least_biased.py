"""Fig. 8 (Sect. 7.1): the HUMANOID on the bungee under each learning rule from the least biased
start C = 0, h = 0: after the vertical oscillations of the fall a periodic whole-body pattern
emerges in which the joint angles change together, and the motion stays left-right symmetric.

One batch per rule (figures/_humanoid.py: rules, conditions, protocol and the measures with
their thresholds, fixed before any run). The robot starts 0.14 m above its hanging equilibrium
(the body's start_height) and falls into the rope. Claims, per seed and condition:
  emerges    a pattern starts (onset) and the last WINDOW_S is periodic
  together   the joints are phase- and frequency-locked ("all angles with the same velocity")
  symmetric  the mirror defect of the last WINDOW_S is below MIRROR
The report gives the onset times, periods, locks and mirror defects; the figure shows the
rolling amplitude of every env and one seed's joint angles at the end, per rule.

    taichi-so figure fig8_bungee_least_biased [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                              [--controller ulr|homeokinesis|pimax|dep|all]
                                              [--protocol paper|noisy]
"""
from __future__ import annotations

from taichi_so.figures import _humanoid as hu

NAME = "fig8_bungee_least_biased"
BODY = "humanoid"
CLAIMS = {"emerges": "a periodic whole-body pattern emerges after the vertical oscillations",
          "together": "the joint angles change together (phase- and frequency-locked)",
          "symmetric": "the motion stays left-right symmetric"}


def judge(m, sim, coarse, fine, s):
    return {"emerges": m["emerged"][s], "together": m["emerged"][s] & m["together"][s],
            "symmetric": m["emerged"][s] & m["symmetric"][s]}


def main(argv=None):
    return hu.figure(NAME, __doc__, BODY, CLAIMS, judge, argv)


if __name__ == "__main__":
    main()
