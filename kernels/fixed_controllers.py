"""The controller hook and the fixed controllers of the engine.

A controller is a `ti.data_oriented` object with
  allocate(fields)                     allocate its per-env state on the batch's fields
  act(e, step, t, io)     (ti.func)    read io.x[e, :], write io.y[e, :]; once per control step
  record(e, rec, slot, offset) (ti.func) write its recorded channels
and the Python-side description in `taichi_so/controllers.py`. The learning controllers plug
in the same way without changes to the engine.
"""
import taichi as ti

from .matvec import TreeSums, allocate


class OpenLoop:
    """A controller kernel that ignores the sensors and records nothing."""

    def __init__(self, ns, nm):
        self.ns, self.nm = ns, nm

    @ti.func
    def record(self, e, rec: ti.template(), slot, offset):
        pass


@ti.data_oriented
class ConstantKernel(OpenLoop):
    """y_i = u for every motor."""

    def allocate(self, f):
        self.u = f.per_env(ti.f64)

    @ti.func
    def act(self, e, step, t, io: ti.template()):
        for i in range(self.nm):
            io.y[e, i] = self.u[e]


@ti.data_oriented
class SineKernel(OpenLoop):
    """Open loop: y_i = amplitude * sin(2 pi frequency t + i * phase)."""

    def allocate(self, f):
        self.amplitude = f.per_env(ti.f64)
        self.frequency = f.per_env(ti.f64)
        self.phase = f.per_env(ti.f64)

    @ti.func
    def act(self, e, step, t, io: ti.template()):
        for i in range(self.nm):
            io.y[e, i] = self.amplitude[e] * ti.sin(2.0 * 3.141592653589793 * self.frequency[e] * t + i * self.phase[e])


@ti.data_oriented
class LinearKernel(TreeSums):
    """y = tanh(C x̄ + h) with fixed C (m x n) and h on the averaged sensors
    x̄ <- x̄ + (x - x̄) / s4avg (x̄ = x for s4avg <= 1); sums over sensors use the pairwise tree."""

    def __init__(self, ns, nm):
        self.ns, self.nm = ns, nm

    ARRAYS = (("C", "mn", ti.f64, "state"), ("h", "m", ti.f64, "state"), ("xbar", "n", ti.f64, "state"),
              ("p_s4avg", "", ti.f64, "param"),
              ("xn", "n", ti.f64, "scratch"),       # x̄ of this step
              ("bn", "n", ti.f64, "scratch"))       # the tree-sum row over sensors

    def allocate(self, f):
        allocate(self, f, self.ARRAYS, dict(n=max(self.ns, 1), m=max(self.nm, 1)))

    @ti.func
    def act(self, e, step, t, io: ti.template()):
        self.smooth(e, io)
        self.output(e, io)
        for j in range(self.ns):
            self.xbar[e, j] = self.xn[e, j]

    @ti.func
    def record(self, e, rec: ti.template(), slot, offset):
        for i in range(self.nm):
            for j in range(self.ns):
                rec[e, slot, offset + i * self.ns + j] = self.C[e, i, j]
            rec[e, slot, offset + self.nm * self.ns + i] = self.h[e, i]


@ti.data_oriented
class ExternalKernel:
    """y = clip(a + y_inner, -1, 1): a is written by the host between launches (an RL policy),
    y_inner the motor output of an optional inner controller kernel acting first (else 0)."""

    ARRAYS = (("action", "m", ti.f64, "io"),)

    def __init__(self, ns, nm, inner=None):
        self.ns, self.nm, self.inner = ns, nm, inner
        self.has_inner = inner is not None

    def allocate(self, f):
        if self.has_inner:
            self.inner.allocate(f)
        allocate(self, f, self.ARRAYS, dict(m=max(self.nm, 1)))

    @ti.func
    def act(self, e, step, t, io: ti.template()):
        if ti.static(self.has_inner):
            self.inner.act(e, step, t, io)
        for i in range(self.nm):
            y = self.action[e, i]
            if ti.static(self.has_inner):
                y = y + io.y[e, i]
            io.y[e, i] = ti.min(1.0, ti.max(-1.0, y))

    @ti.func
    def record(self, e, rec: ti.template(), slot, offset):
        if ti.static(self.has_inner):
            self.inner.record(e, rec, slot, offset)
