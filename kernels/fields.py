"""Field allocation for one batch: Model (constant), State (the trajectory), IO (sensors and
motor commands), Scratch (recomputed every substep).

Which arrays there are, their types and shapes: taichi_so/arrays.py (the one declaration
table). Every per-env field is indexed f[e, ...] with the env first. The memory layout is a
switch: env-major on CPU (each thread walks its own env's memory), env-fastest on GPU
(coalesced). All fields of a batch live in one SNode tree
that `Fields.destroy` frees.
"""
import taichi as ti

from .. import arrays
from . import spatial as sp
from .momentum import totals_t

DTYPES = {"i32": ti.i32, "u32": ti.u32, "f64": ti.f64, "vec3": sp.vec3, "vec4": sp.vec4, "vec6": sp.vec6,
          "mat3": sp.mat3, "mat6": sp.mat6, "sym6": sp.sym6, "totals": totals_t}


@ti.data_oriented
class Group:
    """A named bundle of fields (attribute access works inside kernels)."""

    def names(self):
        return [k for k in vars(self) if not k.startswith("_")]


class EnvLoop:
    """How the one parallel loop maps its iterations to envs.

    Fields are allocated for `capacity` envs (a compiled shape serves every batch of up to
    that many: taichi_so/simulation.py capacity); a launch runs the first n_envs of them, a
    kernel argument. Taichi 1.7.4 splits a CPU range-for at compile time into one contiguous
    chunk per thread, of at least 512 iterations (make_cpu_multithreaded_range_for.cpp); a
    plain loop over E < 1024 envs would run on one thread. So on CPU the loop runs over
    threads * chunk iterations (chunk fixed at compile time, enough for the capacity) and thread
    t's chunk covers the contiguous env block [t*B, (t+1)*B) with B = ceil(n_envs/threads)
    (contiguous, so threads do not write to the same cache lines); iterations past the block
    map to `capacity` and do nothing. Each env is handled by exactly one iteration. On GPU:
    iteration i is env i."""

    MIN_CHUNK = 512

    def __init__(self, capacity, gpu=False):
        self.capacity = int(capacity)
        self.threads = 1 if gpu else max(1, int(ti.lang.impl.current_cfg().cpu_max_num_threads))
        self.chunk = self.capacity if gpu else max(self.MIN_CHUNK, -(-self.capacity // self.threads))
        self.iterations = self.threads * self.chunk

    @ti.func
    def env(self, i, n_envs):
        """The env of iteration i, or `capacity` (nothing to do) for an iteration past the block."""
        block = (n_envs + self.threads - 1) // self.threads
        local = i % self.chunk
        e = (i // self.chunk) * block + local
        if local >= block or e >= n_envs:
            e = self.capacity
        return e


class Allocator:
    """Places fields with a leading env axis of `envs` (the capacity) into one SNode tree
    (`finalize` builds it)."""

    def __init__(self, envs, env_fastest=False):
        self.envs = envs
        self.env_fastest = env_fastest
        self.env_loop = EnvLoop(envs, gpu=env_fastest)
        self.fb = ti.FieldsBuilder()
        self.tree = None

    def shared(self, dtype, n):
        f = ti.field(dtype)
        self.fb.dense(ti.i, n).place(f)
        return f

    def per_env(self, dtype, *dims):
        f = dtype.field() if hasattr(dtype, "field") else ti.field(dtype)
        axes = [ti.i, ti.j, ti.k, ti.l][: 1 + len(dims)]
        if not dims:
            self.fb.dense(ti.i, self.envs).place(f)
        elif self.env_fastest:
            node = self.fb
            for ax, n in zip(axes[1:], dims):
                node = node.dense(ax, n)
            node.dense(ti.i, self.envs).place(f)
        else:
            self.fb.dense(ti.i, self.envs).dense(ti.axes(*range(1, 1 + len(dims))), dims).place(f)
        return f

    def finalize(self):
        self.tree = self.fb.finalize()

    def destroy(self):
        if self.tree is not None:
            self.tree.destroy()
            self.tree = None


@ti.data_oriented
class Fields(Allocator):
    def __init__(self, envs, nb, nc, ns, nm, nr, n_rec_slots, n_rec_channels, env_fastest=False, extra=None,
                 map_n=0):
        super().__init__(envs, env_fastest)
        self.nb, self.nc, self.ns, self.nm, self.nr, self.map_n = nb, nc, ns, nm, nr, map_n
        self.model, self.state, self.io, self.scratch = Group(), Group(), Group(), Group()
        N = lambda n: max(int(n), 1)  # noqa: E731 (a dense of size 0 is not allowed)
        sizes = dict(nb=N(nb), nc=N(nc), ns=N(ns), nm=N(nm), nr=N(nr), map=N(map_n), slots=N(n_rec_slots),
                     channels=N(n_rec_channels))
        groups = {arrays.MODEL: self.model, arrays.STATE: self.state, arrays.IO: self.io, arrays.SCRATCH: self.scratch}
        for group, name, dtype, shape, source in arrays.ARRAYS:
            dims = [sizes[d] for d in shape]
            alloc = self.shared if source == "topology" else self.per_env
            setattr(groups[group], name, alloc(DTYPES[dtype], *dims))
        if extra is not None:
            extra(self)  # the controller's own state
        self.finalize()
