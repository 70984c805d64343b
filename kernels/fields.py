"""Field allocation for one batch: Model (constant), State (the trajectory), IO (sensors and
motor commands), Scratch (recomputed every substep).

Every per-env field is indexed f[e, ...] with the env first. The memory layout is a
switch: env-major on CPU (each thread walks its own env's memory), env-fastest on GPU
(coalesced). All fields of a batch live in one SNode tree
that `Fields.destroy` frees.
"""
import taichi as ti

from . import spatial as sp
from .momentum import totals_t


@ti.data_oriented
class Group:
    """A named bundle of fields (attribute access works inside kernels)."""

    def names(self):
        return [k for k in vars(self) if not k.startswith("_")]


class EnvLoop:
    """How the one parallel loop maps its iterations to envs.

    Taichi 1.7.4 splits a CPU range-for at compile time into one contiguous chunk per thread,
    of at least 512 iterations (make_cpu_multithreaded_range_for.cpp); a plain loop over
    E < 1024 envs would run on one thread. So on CPU the loop runs over threads * chunk
    iterations and thread t's chunk covers the contiguous env block [t*B, (t+1)*B) with
    B = ceil(E/threads) (contiguous, so threads do not write to the same cache lines);
    iterations past the block map to `envs` and do nothing. Each env is handled by exactly
    one iteration. On GPU: iteration i is env i."""

    MIN_CHUNK = 512

    def __init__(self, envs, gpu=False):
        self.envs = int(envs)
        self.threads = 1 if gpu else max(1, int(ti.lang.impl.current_cfg().cpu_max_num_threads))
        self.block = -(-self.envs // self.threads)
        self.chunk = self.envs if gpu else max(self.MIN_CHUNK, self.block)
        self.iterations = self.threads * self.chunk

    @ti.func
    def env(self, i):
        local = i % self.chunk
        e = (i // self.chunk) * self.block + local
        if local >= self.block:
            e = self.envs
        return ti.min(e, self.envs)


class Allocator:
    """Places fields with a leading env axis into one SNode tree (`finalize` builds it)."""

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
        m, s, io, w = self.model, self.state, self.io, self.scratch
        N = lambda n: max(int(n), 1)  # noqa: E731 (a dense of size 0 is not allowed)
        nb_, nc_, ns_, nm_, nr_ = N(nb), N(nc), N(ns), N(nm), N(nr)

        # -- Model: shared topology
        for name, n in (("parent", nb_), ("jtype", nb_), ("child_start", nb_), ("child_count", nb_),
                        ("contact_start", nb_), ("contact_count", nb_), ("act_type", nb_), ("has_limit", nb_),
                        ("motor_joint", nm_), ("sensor_kind", ns_), ("sensor_seg", ns_), ("rope_seg", nr_)):
            setattr(m, name, self.shared(ti.i32, n))
        # -- Model: per env
        for name in ("mass", "armature", "limit_lo", "limit_hi", "spring_k", "spring_c", "spring_q0",
                     "act_scale", "act_cap", "act_gain", "act_damp", "act_ki", "act_vmax", "act_center",
                     "act_halfwidth", "act_lo", "act_hi"):
            setattr(m, name, self.per_env(ti.f64, nb_))
        for name in ("joint_axis", "joint_anchor", "com"):
            setattr(m, name, self.per_env(sp.vec3, nb_))
        m.joint_rot = self.per_env(sp.mat3, nb_)
        m.inertia = self.per_env(sp.mat3, nb_)
        m.contact_pos = self.per_env(sp.vec3, nc_)
        for name in ("contact_radius", "contact_k", "contact_c", "contact_mu", "contact_slip"):
            setattr(m, name, self.per_env(ti.f64, nc_))
        m.sensor_scale = self.per_env(ti.f64, ns_)
        m.sensor_center = self.per_env(ti.f64, ns_)
        m.sensor_axis = self.per_env(sp.vec3, ns_)
        for name in ("rope_point", "rope_anchor", "rope_dims"):
            setattr(m, name, self.per_env(sp.vec3, nr_))
        for name in ("rope_k", "rope_c", "rope_rest"):
            setattr(m, name, self.per_env(ti.f64, nr_))
        for name in ("gravity", "noise", "noise_tau", "contact_layer", "slip_min", "contact_implicit", "momentum_projection",
                     "total_mass", "limit_k", "limit_c",
                     "map_gain", "map_noise", "reward_scale", "reward_center"):
            setattr(m, name, self.per_env(ti.f64))
        m.noise_steps = self.per_env(ti.i32)
        m.reward_axis = self.per_env(sp.vec3)

        # -- State: the only data that defines the trajectory
        s.base_pos = self.per_env(sp.vec3)
        s.base_quat = self.per_env(sp.vec4)
        s.base_vel = self.per_env(sp.vec6)
        s.q = self.per_env(ti.f64, nb_)
        s.qd = self.per_env(ti.f64, nb_)
        s.servo_i = self.per_env(ti.f64, nb_)
        s.noise_m = self.per_env(ti.f64, ns_)
        s.step = self.per_env(ti.i32)
        s.seed = self.per_env(ti.u32)
        s.frozen = self.per_env(ti.i32)
        s.diverged_step = self.per_env(ti.i32)
        s.world_x = self.per_env(ti.f64, N(map_n))     # the state of a map world

        # -- IO: controller input and output, joint targets
        io.x = self.per_env(ti.f64, ns_)
        io.y = self.per_env(ti.f64, nm_)
        io.target = self.per_env(ti.f64, nb_)
        io.rec = self.per_env(ti.f64, N(n_rec_slots), N(n_rec_channels))

        # -- Scratch
        w.R = self.per_env(sp.mat3, nb_)
        w.p = self.per_env(sp.vec3, nb_)
        w.com_w = self.per_env(sp.vec3, nb_)
        for name in ("S", "v", "c", "pA", "pa", "U", "a", "fext"):
            setattr(w, name, self.per_env(sp.vec6, nb_))
        w.IA = self.per_env(sp.mat6, nb_)
        w.Ia = self.per_env(sp.mat6, nb_)
        for name in ("D", "u", "tau", "dimp", "qdd", "act_tau", "act_dimp", "act_cap"):
            setattr(w, name, self.per_env(ti.f64, nb_))
        w.mom = self.per_env(totals_t, nb_)    # per-body momentum terms (kernels/momentum.py)
        w.wc = self.per_env(sp.vec6, nc_)
        w.wcI = self.per_env(sp.mat6, nc_)     # contact impedances h J^T B J (kernels/forces.py)
        io.reward = self.per_env(ti.f64)
        if extra is not None:
            extra(self)  # the controller's own state
        self.finalize()
