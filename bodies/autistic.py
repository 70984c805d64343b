"""The autistic vehicle's sensorimotor loop (paper sections 2.2-2.3, Eq. 2): one wheel on a
rail whose measured rate x follows the commanded rate y linearly,

    x_{k+1} = a * y_k + xi_k,   y_k = controller(x_k)   (with y = tanh(c x + h): Eq. 2),

with world noise xi ~ xi_strength * U(-1, 1). No rigid bodies are simulated, so a batch of 10^4
envs sweeps c in one launch. Its symmetry is forward-backward, x -> -x (mirror plane 'x').
With channels = n > 1 it is n such wheels, uncoupled: an ideal plant x' = a y + xi in n
dimensions, against which a learning rule can be checked without any body (two channels are
an idealised TWOWHEELED).
"""
import numpy as np

from taichi_so.params import Param

NAME = "autistic"
DOC = __doc__

PARAMS = {
    "a": Param(1.0, -10.0, 10.0, "hardware constant: measured rate per commanded rate"),
    "xi": Param(0.0, 0.0, 10.0, "world noise strength: xi ~ xi*U(-1, 1) per step"),
    "x0": Param(0.0, -10.0, 10.0, "initial wheel rate"),
    "channels": Param(1, 1, 64, "number of independent channels (wheels)", integer=True),
}


def build(p, b):
    b.base("rail", mass=1.0, inertia=np.eye(3), floating=False)
    n = int(p["channels"])
    b.map_world(n, gain=p["a"], noise=p["xi"], x0=p["x0"])
    b.mirror("x")
