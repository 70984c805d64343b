"""Fig. 9 (Sect. 7.1): the HUMANOID with its trunk fixed to the world and an extra back joint
(humanoid_fixed, 18 DOF, no rope) under each learning rule from C = 0, h = 0: after a transient
a collective mode of all lower-body degrees of freedom emerges.

No fall starts it: the only start signal is the difference between the initial joint angles
(all 0) and their equilibrium under gravity (and, in the paper protocol, the first 5 s of
noise). The measures of figures/_humanoid.py are taken over the lower-body sensors LOWER (hips,
knees, ankles, pelvis and the three back joints). Claims, per seed and condition:
  emerges     a pattern starts and the last window is periodic (lower body)
  collective  every lower-body sensor is active (std at least ACTIVE_FRACTION of the largest)
              and they are phase- and frequency-locked
The mirror defect (all sensors) is reported but not claimed here.

    taichi-so figure fig9_fixed_trunk_back_joint [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                                 [--controller ulr|homeokinesis|pimax|dep|all]
                                                 [--protocol paper|noisy]
"""
from __future__ import annotations

from taichi_so.figures import _humanoid as hu

NAME = "fig9_fixed_trunk_back_joint"
BODY = "humanoid_fixed"
LOWER = ("hip_l_a1", "hip_l_a2", "hip_r_a1", "hip_r_a2", "knee_l", "knee_r", "ankle_l", "ankle_r", "pelvis",
         "back_torsion", "back_bend", "back_side_bend")
CLAIMS = {"emerges": "a periodic lower-body pattern emerges",
          "collective": "a collective mode of all lower-body degrees of freedom"}


def judge(m, sim, coarse, fine, s):
    idx = [sim.sensor_names.index(n) for n in LOWER]
    std = fine["x"][:, s][..., idx].std(0)
    all_active = (std >= hu.ACTIVE_FRACTION * std.max(1, keepdims=True)).all(1)
    return {"emerges": m["emerged"][s], "collective": m["emerged"][s] & m["together"][s] & all_active}


def main(argv=None):
    return hu.figure(NAME, __doc__, BODY, CLAIMS, judge, argv, sensors=LOWER)

if __name__ == "__main__":
    main()
