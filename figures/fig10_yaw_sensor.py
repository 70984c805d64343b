"""Fig. 10 (Sect. 7.2): the HUMANOID on the bungee with the trunk's rotation rate about its
lateral axis as an extra sensor (humanoid_rot) under each learning rule from C = 0, h = 0:
rotations about that axis grow until the robot loops, and it loops while its motion is nearly
left-right symmetric.

Full turns of the trunk about its lateral axis are counted from the recorded trunk (Thorax)
pose: the world's vertical seen in the trunk's frame, g = R^T z, turns in the trunk's x-z plane
by the angle atan2(g_x, g_z), unwrapped (a rotation about the vertical leaves it unchanged);
pose_turns = its largest excursion from the start / 2 pi. Claims, per seed and condition:
  loops      pose_turns >= 1 (at least one full turn)
  symmetric  a looping seed's mirror defect in the last window is below MIRROR
The report also gives `turns`, the same excursion of the integrated extra sensor (ROTATION, the
Hip's body-frame rate about its lateral axis / 10, times 10, records every COARSE_DT, then every
control step in the window), and the measures of figures/_humanoid.py. Until 2026-12-16 the
loops claim was judged on `turns`; the pose cross-check showed that the integrated body rate
counts turns the trunk does not make (docs/humanoid.md, Fig. 10), so the claim now reads the
pose, as the issue asks ("count full rotations of the trunk").

    taichi-so figure fig10_yaw_sensor [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                      [--controller ulr|homeokinesis|pimax|dep|all]
                                      [--protocol paper|noisy|kick60|...|noise0.05]
"""
from __future__ import annotations

import numpy as np

from taichi_so.figures import _humanoid as hu
from taichi_so.metrics import rotation_matrices

NAME = "fig10_yaw_sensor"
BODY = "humanoid_rot"
ROTATION = "hip_rotation"
SCALE = 10.0     # rad/s per sensor unit (bodies/humanoid.py)
CLAIMS = {"loops": "the rotations about the lateral axis grow until the robot loops (a full turn)",
          "symmetric": "it loops while the motion is nearly left-right symmetric"}


def turns(sim, coarse, fine, s):
    """Full turns per env of rows s: the largest excursion of the integrated rotation sensor / 2 pi."""
    i = sim.sensor_names.index(ROTATION)
    rate = SCALE * np.concatenate([coarse["x"][:, s, i], fine["x"][:, s, i]])
    t = np.concatenate([coarse["time"], fine["time"]])
    dt = np.diff(t, prepend=t[0] - (t[1] - t[0]))
    angle = np.cumsum(rate * dt[:, None], axis=0)
    return np.abs(angle - angle[0]).max(0) / (2 * np.pi)


def pose_turns(coarse, fine, s):
    """Full turns per env of rows s about the trunk's lateral axis, from the recorded base pose."""
    g = rotation_matrices(np.concatenate([coarse["base_quat"][:, s], fine["base_quat"][:, s]]))[..., 2, :]  # R^T z
    angle = np.unwrap(np.arctan2(g[..., 0], g[..., 2]), axis=0)
    return np.abs(angle - angle[0]).max(0) / (2 * np.pi)


def judge(m, sim, coarse, fine, s):
    n = turns(sim, coarse, fine, s)
    m.setdefault("turns", np.zeros(sim.envs))[s] = n
    m.setdefault("pose_turns", np.zeros(sim.envs))[s] = pose_turns(coarse, fine, s)
    loops = m["pose_turns"][s] >= 1.0
    return {"loops": loops, "symmetric": loops & m["symmetric"][s]}


def main(argv=None):
    return hu.figure(NAME, __doc__, BODY, CLAIMS, judge, argv)


if __name__ == "__main__":
    main()
