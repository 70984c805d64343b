"""Controller-only replay: a recorded sensor stream through a controller kernel, no physics.

`Replayer(ctrl, envs, ns, nm, chunk, outputs)` owns its fields (its own Allocator: an io
group with x, y, reward per env, like the engine's, the controller's fields, an input chunk
(E, chunk, n) of sensors and (E, chunk) of rewards, and one output chunk per recorded state
field). `run(nt)` makes nt <= chunk controller calls per env, in the kernel's only parallel
loop (over envs), and after every call copies y and the requested state fields into slot t
of the output chunk. `outputs` names fields of the controller kernel (after allocate).
"""
import taichi as ti

from .fields import Allocator, Group


@ti.data_oriented
class Replayer:
    def __init__(self, ctrl, envs, ns, nm, chunk, outputs, env_fastest=False):
        self.ctrl = ctrl
        self.envs, self.ns, self.nm, self.chunk = int(envs), int(ns), int(nm), int(chunk)
        self.f = f = Allocator(self.envs, env_fastest)
        self.loop = f.env_loop
        self.io = io = Group()
        io.x = f.per_env(ti.f64, max(self.ns, 1))
        io.y = f.per_env(ti.f64, max(self.nm, 1))
        io.reward = f.per_env(ti.f64)
        ctrl.allocate(f)
        self.x_in = f.per_env(ti.f64, self.chunk, max(self.ns, 1))
        self.r_in = f.per_env(ti.f64, self.chunk)
        self.y_out = f.per_env(ti.f64, self.chunk, max(self.nm, 1))
        self.names = []
        self.src, self.dst = [], []
        for name in outputs:
            src = getattr(ctrl, name)
            self.names.append(name)
            self.src.append(src)
            self.dst.append(f.per_env(src.dtype, self.chunk, *src.shape[1:]))
        f.finalize()

    def output(self, name):
        return self.y_out if name == "y" else self.dst[self.names.index(name)]

    @ti.func
    def copy_out(self, e, t, dst: ti.template(), src: ti.template()):
        if ti.static(len(src.shape) == 1):
            dst[e, t] = src[e]
        elif ti.static(len(src.shape) == 2):
            for i in range(src.shape[1]):
                dst[e, t, i] = src[e, i]
        else:
            for i in range(src.shape[1]):
                for j in range(src.shape[2]):
                    dst[e, t, i, j] = src[e, i, j]

    @ti.kernel
    def run(self, nt: ti.i32):
        for it in range(self.loop.iterations):          # the only parallel loop: one env per iteration
            e = self.loop.env(it, self.envs)
            for t in range(nt if e < self.envs else 0):
                for j in range(self.ns):
                    self.io.x[e, j] = self.x_in[e, t, j]
                self.io.reward[e] = self.r_in[e, t]
                self.ctrl.act(e, t, 0.0, self.io)
                for i in range(self.nm):
                    self.y_out[e, t, i] = self.io.y[e, i]
                for k in ti.static(range(len(self.src))):
                    self.copy_out(e, t, self.dst[k], self.src[k])
