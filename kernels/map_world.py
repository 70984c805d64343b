"""The map-world plant (the paper's autistic vehicle, Eq. 2): no rigid bodies, n channels with
x_{k+1} = gain * y_k + noise * U(-1, 1), sensed as x (kernels/sensors.py, kind SENSOR_MAP) and
driven by n motors. The noise is its own RNG channel, apart from the sensor noise. Reads Model
map_gain, map_noise; writes State world_x. Same hook as kernels/rigid_bodies.py.
"""
import taichi as ti

from . import rng
from .sensors import preview, sense
from .spatial import non_finite

NOISE_CHANNEL = 1000003     # RNG channel offset of the map's noise


@ti.data_oriented
class MapWorld:
    def __init__(self, fields, controller, n: int):
        self.ctrl = controller
        self.n, self.ns = int(n), fields.ns

    @ti.func
    def observe(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template()):
        preview(m, s, io, w, e, self.ns)

    @ti.func
    def diverged(self, e, s: ti.template()):
        bad = False
        for i in range(self.n):
            bad = bad or non_finite(s.world_x[e, i])
        return bad

    @ti.func
    def control_step(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), dt, n_sub,
                     fresh):
        """Sense x, act, then x <- gain*y + noise*U(-1, 1)."""
        sense(m, s, io, w, e, self.ns)
        self.ctrl.act(e, s.step[e], s.step[e] * dt, io)
        for i in range(self.n):
            u = rng.uniform(s.seed[e], s.step[e], NOISE_CHANNEL + i)
            s.world_x[e, i] = m.map_gain[e] * io.y[e, i] + m.map_noise[e] * u
        return 0
