"""The fused kernel: one launch advances every env by n_ctrl control steps of n_sub substeps.

Per control step and env (serial inside the env's thread): the plant's control step (sensors,
controller and the plant's own dynamics: kernels/rigid_bodies.py, or kernels/map_world.py for
a map world), then the step counter, the divergence check (an env with a non-finite state or
motor output is frozen), recording.
The only parallel loop is over envs, and nothing in it writes another env's data. Fields hold
`capacity` envs; each launch runs the batch's first n_envs (a kernel argument), so one compiled
engine serves every batch size up to its capacity.
"""
import taichi as ti

from .. import arrays
from . import spatial as sp
from .map_world import MapWorld
from .rigid_bodies import RigidBodies
from .spatial import non_finite


@ti.data_oriented
class Engine:
    def __init__(self, fields, controller, floating: bool, map_n: int = 0, reward_kind: int = -1,
                 reward_seg: int = 0):
        self.f = fields
        self.ctrl = controller
        self.floating = bool(floating)
        self.m, self.s, self.io, self.w = fields.model, fields.state, fields.io, fields.scratch
        self.capacity, self.nb, self.ns, self.nm, self.nr = fields.envs, fields.nb, fields.ns, fields.nm, fields.nr
        base, self.n_rec_base = arrays.record_offsets(self.nb, self.ns, self.nm)   # controller channels follow
        for name, offset, _ in base:                 # record row offsets (compile-time constants): rec_q, ...
            setattr(self, "rec_" + name, offset)
        self.map_n = map_n
        self.plant = (MapWorld(fields, controller, map_n) if map_n else
                      RigidBodies(fields, controller, floating, reward_kind, reward_seg))
        self.loop = fields.env_loop

    @ti.func
    def diverged(self, e, s: ti.template()):
        """The plant's state or the controller's output (tanh(nan), before the clipped motors
        hide it) is not finite."""
        bad = self.plant.diverged(e, s)
        for i in range(self.nm):
            bad = bad or non_finite(self.io.y[e, i])
        return bad

    @ti.func
    def write_record(self, e, slot, s: ti.template(), io: ti.template()):
        """The engine's channels of record row `slot` (taichi_so/arrays.py RECORD_BASE), then the controller's."""
        nb, ns, nm = ti.static(self.nb, self.ns, self.nm)
        p, v = s.base_pos[e], s.base_vel[e]
        om, lin = sp.top(v), sp.bottom(v)
        for i in ti.static(range(3)):
            io.rec[e, slot, self.rec_base_pos + i] = p[i]
            io.rec[e, slot, self.rec_base_vel + i] = lin[i]
            io.rec[e, slot, self.rec_base_angvel + i] = om[i]
        for i in ti.static(range(4)):
            io.rec[e, slot, self.rec_base_quat + i] = s.base_quat[e][i]
        for b in range(1, nb):
            io.rec[e, slot, self.rec_q + b - 1] = s.q[e, b]
            io.rec[e, slot, self.rec_qd + b - 1] = s.qd[e, b]
        for i in range(ns):
            io.rec[e, slot, self.rec_x + i] = io.x[e, i]
        for i in range(nm):
            io.rec[e, slot, self.rec_y + i] = io.y[e, i]
        self.ctrl.record(e, io.rec, slot, self.n_rec_base)

    @ti.func
    def advance_env(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(),
                    n_ctrl, n_sub, dt, step0, record_every):
        slot = 0
        fresh = 0          # Scratch holds the current state's kinematics (kept from the last substep)
        for t in range(n_ctrl):
            if s.frozen[e] == 0:
                fresh = self.plant.control_step(e, m, s, io, w, dt, n_sub, fresh)
                s.step[e] = s.step[e] + 1
                if self.diverged(e, s):
                    s.frozen[e] = 1
                    s.diverged_step[e] = s.step[e]
            if record_every > 0 and (step0 + t + 1) % record_every == 0:
                self.write_record(e, slot, s, io)
                slot += 1

    @ti.kernel
    def advance(self, n_ctrl: ti.i32, n_sub: ti.i32, dt: ti.f64, step0: ti.i32, record_every: ti.i32,
                n_envs: ti.i32):
        for i in range(self.loop.iterations):          # the only parallel loop: one env per iteration
            e = self.loop.env(i, n_envs)
            if e < n_envs:
                self.advance_env(e, self.m, self.s, self.io, self.w, n_ctrl, n_sub, dt, step0, record_every)

    @ti.kernel
    def read_record(self, out: ti.types.ndarray(dtype=ti.f64, ndim=3), n_envs: ti.i32, n_rows: ti.i32):
        """The first n_rows record rows of the first n_envs envs into out (n_envs x n_rows x
        channels): only what the run recorded crosses to the host, not the whole buffer."""
        for e, t in ti.ndrange(n_envs, n_rows):
            for c in range(out.shape[2]):
                out[e, t, c] = self.io.rec[e, t, c]

    @ti.kernel
    def observe(self, n_envs: ti.i32):
        """io.x and io.reward of the current state as the next control step will sense them
        (nothing of the state changes): what an RL interface returns between launches."""
        for i in range(self.loop.iterations):
            e = self.loop.env(i, n_envs)
            if e < n_envs:
                self.plant.observe(e, self.m, self.s, self.io, self.w)

    @ti.kernel
    def accelerations(self, h: ti.f64, n_envs: ti.i32):
        """qdd and the base acceleration for the current state and io.target, without integrating
        (into State a and Scratch qdd; Simulation.accelerations puts State a back); for tests
        against independent dynamics."""
        for i in range(self.loop.iterations):
            e = self.loop.env(i, n_envs)
            if e < n_envs:
                self.plant.dynamics(e, self.m, self.s, self.io, self.w, h)
